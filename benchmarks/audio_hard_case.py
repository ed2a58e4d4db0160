"""Why GRID ``bbaf2n`` sped up x0.5 misses "80 % of the frames within 50 cents" (issue #13).

The one case of the 36 in ``bench_audio.py`` that no method passes. This script shows, with
the same measure as the tests (``tests/rendering/audio_quality.py::pitch_agreement``):

1. the case frame by frame: which output frames miss, and how far the source's f0 moves over
   what each output frame's pyin window hears (``glide``, cents);
2. what an exact warp scores: WORLD (pyworld, if installed) resynthesis with the source's own
   pyin f0 carried through the map, measured against the resynthesised source (self-consistent)
   and against the real source; and WSOLA and the phase vocoder on the resynthesised voice;
3. how much the score moves with settings nobody would tune to this clip: WSOLA windows,
   searches and overlaps, and the phase vocoder's window (``phase_vocoder.py``);
4. pyin's own error on clean synthetic glides, by glide rate (a x0.5 warp doubles the rate).

    python benchmarks/audio_hard_case.py
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from dynmodel.io.media import Audio  # noqa: E402
from dynmodel.rendering.audio import sample_time_map, warp_audio  # noqa: E402
from tests.rendering import audio_quality as Q  # noqa: E402

import phase_vocoder as PV  # noqa: E402

FPS = 25.0
MAP = "fast middle x0.5"


def per_frame(original, warped, tm, pitch):
    """pitch_agreement's per-frame figures (its reference, its glide), from the same code."""
    got = Q.pitch_agreement(original, warped, tm, FPS, source_pitch=pitch)
    c = Q.frame_comparison(original, warped, tm, FPS, source_pitch=pitch)
    ref, f_out = c["f_map"], c["f_out"]
    both = c["ok_src"] & c["v_out"] & np.isfinite(ref) & np.isfinite(f_out)
    cents = 1200 * np.log2(f_out[both] / ref[both])
    assert abs(np.mean(np.abs(cents) < 50) - got["within_50_cents"]) < 1e-9, "not the test's measure"
    return np.flatnonzero(both), ref[both], f_out[both], cents, c["glide"][both], got


def show_frames(audio, out, tm, pitch, label):
    k, ref, f, cents, glide, got = per_frame(audio, out, tm, pitch)
    miss = np.abs(cents) >= 50
    print(f"\n{label}: {100 * got['within_50_cents']:.1f} % within 50 cents ({(~miss).sum()} of "
          f"{k.size}); the misses (output frame: reference, output Hz, cents, glide heard):")
    print("  " + "; ".join(f"{i}: {r:.0f}, {o:.0f}, {c:+.0f}, {g:.0f}"
                           for i, r, o, c, g in zip(k[miss], ref[miss], f[miss], cents[miss],
                                                    glide[miss])))
    for lo, hi in [(0, 270), (270, 10000)]:
        sel = (glide >= lo) & (glide < hi)
        print(f"  frames hearing a glide of {lo}-{hi if hi < 10000 else 'more'} cents: "
              f"{(~miss[sel]).sum()} of {sel.sum()} within 50 cents")


def world_resynthesis(audio, pitch):
    """A function of a time map: WORLD resynthesis of ``audio`` along it, with the source's pyin f0
    (voiced where pyin says) carried through the map and its spectral envelope and aperiodicity."""
    import pyworld

    rate = audio.rate
    x = np.asarray(audio.samples, float)
    f_src, v_src = pitch
    period = 5.0  # ms
    t_src = np.arange(0, x.size / rate, period / 1000)
    t_p = np.arange(f_src.size) * Q.HOP / Q.PYIN_RATE

    def f0_at(t, fill=False):
        log_f = np.interp(t, t_p[v_src], np.log(f_src[v_src]))
        voiced = np.interp(t, t_p, v_src.astype(float)) > 0.5
        return np.where(voiced | fill, np.exp(log_f), 0.0)

    f0_filled = f0_at(t_src, fill=True)
    sp = pyworld.cheaptrick(x, f0_filled, t_src, rate)
    ap = pyworld.d4c(x, f0_filled, t_src, rate)
    ap[f0_at(t_src) == 0] = 1.0

    def along(tm):
        n_out = int(round(len(tm) / FPS * rate))
        src = sample_time_map(tm, FPS, rate, n_out) / rate
        t_out = np.arange(0, n_out / rate, period / 1000)
        s = np.interp(t_out, np.arange(n_out) / rate, src)
        i = np.clip(np.round(s / (period / 1000)).astype(int), 0, t_src.size - 1)
        y = pyworld.synthesize(f0_at(s), np.ascontiguousarray(sp[i]), np.ascontiguousarray(ap[i]),
                               rate, period)[:n_out]
        return Audio(np.pad(y, (0, n_out - y.size)).astype(np.float32), rate)

    return along


def settings_spread(audio, tm, pitch):
    rows = []
    for overlap in (2, 4, 8):
        for window in (0.024, 0.032, 0.040, 0.048, 0.064):
            for tolerance in (0.004, 0.006, 0.008, 0.010):
                if tolerance >= window / 2:
                    continue
                out = warp_audio(audio, tm, FPS, window=window, tolerance=tolerance, overlap=overlap)
                g = Q.pitch_agreement(audio, out, tm, FPS, source_pitch=pitch)
                rows.append((overlap, window, tolerance, g["within_50_cents"], g["voiced_kept"]))
    r = np.array(rows)
    kept = r[:, 4] >= 0.85
    print(f"\nWSOLA, {len(r)} settings (overlap 2/4/8, window 24-64 ms, search 4-10 ms): within 50 "
          f"cents {100 * r[:, 3].min():.1f}-{100 * r[:, 3].max():.1f} % (median "
          f"{100 * np.median(r[:, 3]):.1f}); of the {kept.sum()} keeping >= 85 % voiced, "
          f"{(r[kept, 3] >= 0.8).sum()} reach 80 %:")
    for o, w, t, s, k in r[kept & (r[:, 3] >= 0.8)]:
        print(f"  overlap {o:.0f}, window {1000 * w:.0f} ms, search {1000 * t:.0f} ms: "
              f"{100 * s:.1f} %, kept {100 * k:.1f} %")
    n_out = int(round(len(tm) / FPS * audio.rate))
    src = sample_time_map(tm, FPS, audio.rate, n_out)
    x = np.asarray(audio.samples, float)
    lowest = warp_audio(audio, tm, FPS).attrs["lowest_f0_hz"]
    got = []
    for periods in (3.0, 3.5, 4.0, 4.5, 5.0, 6.0):
        n_fft = int(round(periods * audio.rate / lowest)) // 8 * 8
        y = Audio(PV.phase_vocoder(x, src, n_fft, n_fft // 8).astype(np.float32), audio.rate)
        g = Q.pitch_agreement(audio, y, tm, FPS, source_pitch=pitch)
        got.append(f"{periods:g} periods {100 * g['within_50_cents']:.1f} % (kept "
                   f"{100 * g['voiced_kept']:.0f})")
    print("phase vocoder with identity phase locking, everywhere, window in periods of the lowest "
          "f0, hop 1/8:\n  " + "; ".join(got))
    for label, kw in [("in the voiced parts sped up (stretch < 0.8)", {}),
                      ("wherever sped up (stretch < 1)", dict(below=1.0, voiced_only=False))]:
        out = PV.warp_hybrid(audio, tm, FPS, **kw)
        g = Q.pitch_agreement(audio, out, tm, FPS, source_pitch=pitch)
        print(f"the vocoder {label}, WSOLA elsewhere and around transients: "
              f"{100 * g['within_50_cents']:.1f} % (kept {100 * g['voiced_kept']:.0f}; vocoder "
              f"{100 * out.attrs['vocoder_share']:.0f} % of the output)")


def pyin_on_glides():
    """pyin's own error on clean harmonic glides (120 <-> 180 Hz, steady loudness) by glide rate:
    a warp that speeds speech up x0.5 doubles the rate of its glides."""
    rate = 16000
    print("\npyin on clean harmonic glides 120 <-> 180 Hz (702 cents), steady loudness: median "
          "error against the true f0 at the frame's centre, middle 60 % of the glide:")
    for cents_per_ms in (2.5, 5.0, 10.0, 14.0):
        row = []
        for up in (True, False):
            seconds = 702.0 / cents_per_ms / 1000
            t = np.arange(int((0.8 + seconds) * rate)) / rate
            lo, hi = (120.0, 180.0) if up else (180.0, 120.0)
            log_f = np.log(lo) + np.clip((t - 0.4) / seconds, 0, 1) * np.log(hi / lo)
            phase = 2 * np.pi * np.cumsum(np.exp(log_f)) / rate
            voice = sum(np.cos(k * phase) / k for k in range(1, 30))
            f, v = Q._pyin(0.3 * voice / np.abs(voice).max(), rate)
            tf = np.arange(f.size) * Q.HOP / Q.PYIN_RATE
            sel = (tf > 0.4 + 0.2 * seconds) & (tf < 0.4 + 0.8 * seconds) & v
            err = 1200 * np.log2(f[sel] / np.exp(np.interp(tf[sel], t, log_f)))
            row.append(f"{'up' if up else 'down'} {np.median(err):+.0f} cents ({sel.sum()} frames)")
        print(f"  {cents_per_ms:4.1f} cents/ms: " + ", ".join(row))


def main():
    warnings.simplefilter("ignore")
    audio = Q.load_clip(Q.GRID_AUDIO / "bbaf2n.wav")
    pitch = Q._pyin(np.asarray(audio.samples, float), audio.rate)
    tm = Q.map_from_stretch(int(audio.duration * FPS), Q.STRETCHES[MAP])
    print(f"GRID bbaf2n along {MAP!r}, pyin as in tests/rendering/audio_quality.py")
    show_frames(audio, warp_audio(audio, tm, FPS), tm, pitch, "dynmodel warp_audio (WSOLA)")
    show_frames(audio, PV.warp_everywhere(audio, tm, FPS), tm, pitch,
                "phase vocoder, identity phase locking, everywhere")
    show_frames(audio, PV.warp_everywhere(audio, tm, FPS, pin_transients=True), tm, pitch,
                "the same, transients read at rate 1 (pinned)")
    try:
        import pyworld  # noqa: F401
    except ImportError:
        print("\npyworld not installed (pip install pyworld): the exact-warp references are left out")
    else:
        along = world_resynthesis(audio, pitch)
        identity = np.arange(int(audio.duration * FPS), dtype=float)
        resynth = along(identity)
        g = Q.pitch_agreement(audio, resynth, identity, FPS, source_pitch=pitch)
        print(f"\nWORLD resynthesis, no warp, against the real source: "
              f"{100 * g['within_50_cents']:.1f} % within 50 cents (pyin's reading of the voice "
              f"is not a function of its f0 contour alone)")
        show_frames(audio, along(tm), tm, pitch, "exact warp (WORLD, the source's f0 through the "
                    "map) against the real source")
        resynth_pitch = Q._pyin(np.asarray(resynth.samples, float), resynth.rate)
        show_frames(resynth, along(tm), tm, resynth_pitch,
                    "exact warp against the resynthesised source (self-consistent)")
        show_frames(resynth, warp_audio(resynth, tm, FPS), tm, resynth_pitch,
                    "WSOLA on the resynthesised source")
        show_frames(resynth, PV.warp_everywhere(resynth, tm, FPS), tm, resynth_pitch,
                    "phase vocoder on the resynthesised source")
    settings_spread(audio, tm, pitch)
    pyin_on_glides()


if __name__ == "__main__":
    main()
