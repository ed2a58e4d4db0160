"""Speech warped along a video time map: dynmodel's WSOLA against the TSM anchors (issue #13).

Quality, on every clip and map (smooth maps with local stretch 0.5-2.5, and a constant x1.5
where the constant-rate methods apply): duration exact to the sample; clicks (3 ms bursts added
at known frames) within 10 ms of their mapped time; median f0 (pyin) within 2 % of the original
carried through the map (the median of the per-frame ratios; the ratio of the medians is shown
too); share of frames voiced in both within 50 cents (>= 80 % asked), and of those where the
source's f0 is steady to 50 cents over what the output frame hears; share of the frames voiced
in the original that stay voiced (>= 85 %: an output joined out of phase loses its periodicity).
See ``tests/rendering/audio_quality.py`` for how each is measured.

Methods:
- ``dynmodel``: :func:`dynmodel.rendering.warp_audio`, window and search from the voice.
- ``dynmodel-psola``: ``warp_audio(method="psola")``, TD-PSOLA (YIN pitch marks) for the
  voiced parts sped up (local stretch < 0.8), WSOLA elsewhere; ``psola-voiced``: the same with
  TD-PSOLA in every voiced part.
- ``dynmodel-fixed``: the former fixed defaults (32 ms window, 5 ms tolerance, overlap 4), in
  today's code (so with the transient handling, which the former code did not have).
- ``pytsmod-wsola``: pytsmod 0.3 WSOLA, the same anchor points (one per output window),
  window, hop and tolerance as ``dynmodel``.
- ``rubberband``: the Rubber Band command-line program (Debian ``rubberband-cli``) with
  ``--timemap`` (one key frame per video frame) and ``-D`` for the total length; ``-3`` for
  the R3 engine. Its output length is measured as it comes, then cut/padded for the other checks.
- ``pv-locked``: a phase vocoder with identity phase locking (Laroche & Dolson 1999) along the
  time map, everywhere (``benchmarks/phase_vocoder.py``, window four periods of the lowest f0,
  hop an eighth of it); ``pv-pinned``: the same with the frames around each transient (found
  as ``warp_audio`` finds them) read at rate 1 from reset phases; ``wsola+pv``: the vocoder
  only in the voiced parts sped up (local stretch < 0.8), dynmodel's WSOLA elsewhere and around
  transients; ``pv-compressed``: the vocoder wherever the map speeds up (stretch < 1, voiced or
  not), WSOLA elsewhere and around transients.
- ``librosa-pv`` (phase vocoder, ``librosa.effects.time_stretch``) and ``pytsmod-tdpsola``
  (pitch marks from pyin): a constant rate only, so only on the constant map.

Speed: the same 44.1 kHz GRID clip along the issue's map, methods interleaved, equal repeats,
best of N; times under a shared machine are noisy: compare the ratios.

    python benchmarks/bench_audio.py                  # quality table + speed
    python benchmarks/bench_audio.py --speed-only
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dynmodel.io import media  # noqa: E402
from dynmodel.io.media import Audio  # noqa: E402
from dynmodel.rendering.audio import sample_time_map, warp_audio  # noqa: E402
from tests.rendering import audio_quality as Q  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import phase_vocoder as PV  # noqa: E402

FPS = 25.0
CLIPS = {
    "GRID m bbaf2n": Q.GRID_AUDIO / "bbaf2n.wav",
    "GRID m pwij3p": Q.GRID_AUDIO / "pwij3p.wav",
    "GRID f brbk7n": Q.GRID_AUDIO / "brbk7n.wav",
    "GRID f lwbsza": Q.GRID_AUDIO / "lwbsza.wav",
    "espeak m3 p20": Q.ESPEAK / "king_en_m3_p20.wav",
    "espeak f3": Q.ESPEAK / "king_en_f3.wav",
}
CONSTANT = "constant x1.5"
#: share of the frames voiced in the original (through the map) that stay voiced (pyin)
VOICED_KEPT = 0.85


def anchors(tm, fps, rate, n_out, step):
    """2 x n anchor points (source sample, output sample), every ``step`` output samples."""
    out = np.append(np.arange(0, n_out, step), n_out - 1)
    return np.stack([sample_time_map(tm, fps, rate, n_out)[out], out])


def run_pytsmod_wsola(audio, tm, params):
    import pytsmod

    rate = audio.rate
    n_out = int(round(len(tm) / FPS * rate))
    n_win = int(round(params["wsola_window_s"] * rate)) // 2 * 2
    tol = int(round(params["wsola_tolerance_s"] * rate))
    hop = n_win // params["wsola_overlap"]
    s = anchors(tm, FPS, rate, n_out, hop)
    y = pytsmod.wsola(audio.samples.astype(np.float64), s, win_size=n_win, syn_hop_size=hop,
                      tolerance=tol)
    return Audio(np.asarray(y, np.float32).ravel(), rate)


def run_rubberband(audio, tm, fine=False):
    rate = audio.rate
    n_out = int(round(len(tm) / FPS * rate))
    with tempfile.TemporaryDirectory() as tmp:
        src, dst, mapfile = Path(tmp) / "in.wav", Path(tmp) / "out.wav", Path(tmp) / "map.txt"
        media.write_wav(src, audio)
        src_samples = np.asarray(tm) * rate / FPS
        out_samples = np.arange(len(tm)) * rate / FPS
        keep = src_samples < audio.samples.shape[0]
        np.savetxt(mapfile, np.stack([src_samples[keep], out_samples[keep]], 1).round().astype(int),
                   fmt="%d")
        cmd = ["rubberband", "-q", "-M", str(mapfile), "-D", f"{n_out / rate:.6f}", str(src), str(dst)]
        if fine:
            cmd.insert(1, "-3")
        subprocess.run(cmd, check=True, capture_output=True)
        return media.read_audio(dst)


def run_librosa_pv(audio, factor):
    import librosa

    y = librosa.effects.time_stretch(audio.samples.astype(np.float32), rate=1 / factor)
    return Audio(y.astype(np.float32), audio.rate)


def run_tdpsola(audio, factor, source_pitch):
    import pytsmod

    f0 = np.nan_to_num(source_pitch[0], nan=0.0)
    hop = int(round(Q.HOP * audio.rate / Q.PYIN_RATE))
    y = pytsmod.tdpsola(audio.samples.astype(np.float64), audio.rate, f0, alpha=factor,
                        p_hop_size=hop, p_win_size=int(round(1024 * audio.rate / Q.PYIN_RATE)))
    return Audio(np.asarray(y, np.float32).ravel(), audio.rate)


def psola_everywhere(audio, tm):
    """``method="psola"`` with TD-PSOLA in every voiced part, not only where sped up."""
    from dynmodel.rendering import audio as A

    below, A.PSOLA_BELOW = A.PSOLA_BELOW, None
    try:
        return warp_audio(audio, tm, FPS, method="psola")
    finally:
        A.PSOLA_BELOW = below


def fit_length(out: Audio, n: int) -> Audio:
    x = out.samples[:n]
    return Audio(np.pad(x, (0, n - x.shape[0])), out.rate) if x.shape[0] < n else Audio(x, out.rate)


def methods(has_rubberband):
    m = {
        "dynmodel": lambda a, tm, p: warp_audio(a, tm, FPS),
        "dynmodel-psola": lambda a, tm, p: warp_audio(a, tm, FPS, method="psola"),
        "psola-voiced": lambda a, tm, p: psola_everywhere(a, tm),
        "dynmodel-fixed": lambda a, tm, p: warp_audio(a, tm, FPS, window=0.032, tolerance=0.005,
                                                    overlap=4),
        "pytsmod-wsola": lambda a, tm, p: run_pytsmod_wsola(a, tm, p),
        "pv-locked": lambda a, tm, p: PV.warp_everywhere(a, tm, FPS),
        "pv-pinned": lambda a, tm, p: PV.warp_everywhere(a, tm, FPS, pin_transients=True),
        "wsola+pv": lambda a, tm, p: PV.warp_hybrid(a, tm, FPS),
        "pv-compressed": lambda a, tm, p: PV.warp_hybrid(a, tm, FPS, below=1.0, voiced_only=False),
    }
    if has_rubberband:
        m["rubberband"] = lambda a, tm, p: run_rubberband(a, tm)
        m["rubberband-R3"] = lambda a, tm, p: run_rubberband(a, tm, fine=True)
    return m


def quality(args, has_rubberband):
    rng = np.random.default_rng(0)
    maps = dict(Q.STRETCHES)
    maps[CONSTANT] = lambda u: np.full_like(u, 1.5)
    print(f"{'clip':15s} {'map':27s} {'method':15s} {'len ok':>6s} {'clicks ms':>9s} "
          f"{'f0 %':>6s} {'rom %':>6s} {'<50c %':>6s} {'steady':>6s} {'kept %':>6s}")
    fails = {}
    for clip, path in CLIPS.items():
        audio = Q.load_clip(path)
        n_src = int(audio.duration * FPS)
        pitch = Q._pyin(audio.samples.astype(float), audio.rate)
        frames = Q.click_frames(n_src)
        clicked = Q.with_clicks(audio, FPS, frames, np.random.default_rng(rng.integers(1 << 31)))
        for name, stretch in maps.items():
            tm = Q.map_from_stretch(n_src, stretch)
            n_out = int(round(len(tm) / FPS * audio.rate))
            params = warp_audio(audio, tm, FPS).attrs
            runs = {k: (lambda f=f: f(audio, tm, params), lambda f=f: f(clicked, tm, params))
                    for k, f in methods(has_rubberband).items()}
            if name == CONSTANT:
                runs["librosa-pv"] = (lambda: run_librosa_pv(audio, 1.5),
                                      lambda: run_librosa_pv(clicked, 1.5))
                runs["pytsmod-tdpsola"] = (lambda: run_tdpsola(audio, 1.5, pitch),
                                           lambda: run_tdpsola(clicked, 1.5, pitch))
            for method, (plain, with_clicks) in runs.items():
                out = plain()
                exact = out.samples.shape[0] == n_out
                out = fit_length(out, n_out)
                r = Q.pitch_agreement(audio, out, tm, FPS, source_pitch=pitch)
                try:
                    click = 1000 * Q.click_errors(fit_length(with_clicks(), n_out), tm, FPS, frames).max()
                except AssertionError:
                    click = float("nan")  # a click lost or doubled
                ok = (exact and click < 10 and abs(r["median_f0_change"]) < 0.02
                      and r["within_50_cents"] >= 0.8 and r["voiced_kept"] >= VOICED_KEPT)
                fails.setdefault(method, []).append(not ok)
                steady = (f"{100 * r['within_50_cents_steady']:6.1f}" if r["n_steady"] >= 20
                          else f"{'n<20':>6s}")
                print(f"{clip:15s} {name:27s} {method:15s} {str(exact):>6s} {click:9.1f} "
                      f"{100 * r['median_f0_change']:+6.1f} {100 * r['ratio_of_medians']:+6.1f} "
                      f"{100 * r['within_50_cents']:6.1f} {steady} {100 * r['voiced_kept']:6.1f}"
                      f"{'' if ok else '  x'}", flush=True)
    print("\ncases failing any check (x above), per method:")
    for method, f in fails.items():
        print(f"  {method:15s} {sum(f)} / {len(f)}")


def speed(args, has_rubberband):
    path = Path(__file__).resolve().parents[1] / "dynmodel" / "data" / "grid" / "video" / "bbaf2n.mpg"
    audio = media.read_audio(path)  # 44.1 kHz as recorded
    tm = Q.map_from_stretch(int(audio.duration * FPS), Q.STRETCHES["issue 13 (x1.3, 0.93-2.2)"])
    seconds_out = len(tm) / FPS
    params = warp_audio(audio, tm, FPS).attrs  # also compiles the kernels
    run = methods(has_rubberband)
    run.pop("dynmodel-fixed")
    run.pop("psola-voiced")
    run["pytsmod-wsola"](audio, tm, params)
    best = {k: np.inf for k in run}
    for _ in range(args.repeat):  # interleaved: each round runs every method once
        for k, f in run.items():
            t0 = time.perf_counter()
            f(audio, tm, params)
            best[k] = min(best[k], time.perf_counter() - t0)
    print(f"\nspeed: {path.name} at {audio.rate} Hz, {seconds_out:.2f} s out, best of {args.repeat} "
          f"(window {params['wsola_window_s'] * 1000:.1f} ms, tolerance "
          f"{params['wsola_tolerance_s'] * 1000:.1f} ms, overlap {params['wsola_overlap']})")
    print(f"{'method':15s} {'x real time':>12s} {'time / dynmodel':>16s}")
    for k, t in best.items():
        note = "  (incl. WAV files, process start)" if k.startswith("rubberband") else ""
        print(f"{k:15s} {seconds_out / t:12.1f} {t / best['dynmodel']:16.2f}{note}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--speed-only", action="store_true")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # librosa's pyin and resampling warnings
    has_rubberband = shutil.which("rubberband") is not None
    if not has_rubberband:
        print("rubberband not found (apt-get install rubberband-cli): its rows are left out")
    if not args.speed_only:
        quality(args, has_rubberband)
    speed(args, has_rubberband)


if __name__ == "__main__":
    main()
