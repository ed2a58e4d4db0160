"""Bad and unusual inputs, built from real data, through the API and the CLI (issue #14).

Every case ends in a clear error (its type, a message that names the input and says what to do,
nothing left at the output path) or in a fallback that warns with a dynmodel warning class and
records it in the result's attrs. The list of cases and their outcomes is in tests/README.md.

Real data: the bundled GRID clips and landmarks, and ``tests/data/obama2s.mp4`` (1920x1080 at
29.97 fps) with its dlib landmarks ``tests/data/obama2s_dlib68_ours.npy``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import warnings
from fractions import Fraction

import av
import numpy as np
import pandas as pd
import pytest
import xarray as xr

import dynmodel as dm
from dynmodel import data, datasets, schema
from dynmodel.cli import main
from dynmodel.exceptions import (FilledFramesWarning, IgnoredOptionWarning, QualityWarning,
                                 ResamplingWarning, recorded_warnings)
from dynmodel.io import media, store
from dynmodel.landmarks import formats
from tests.conftest import TEST_DATA

OBAMA_VIDEO = TEST_DATA / "obama2s.mp4"
OBAMA = TEST_DATA / "obama2s_dlib68_ours.npy"
OPENFACE = TEST_DATA / "openface_lbbc2a_6frames.csv"
CLIPS = ["lbbc2a", "pwij3p", "swiz3n"]


# -- helpers -------------------------------------------------------------------------------------

def grid(name="lbbc2a"):
    with np.load(data.grid_landmarks_path()) as z:
        return z[name].astype(float)


def video(name="lbbc2a"):
    return str(data.grid_video_path(name))


def nothing_left(folder, allowed=()):
    """No output and no temporary file in ``folder`` beyond ``allowed``."""
    left = sorted(p.name for p in folder.iterdir() if p.name not in allowed)
    assert left == [], f"left behind: {left}"


ADVICE = ("give", "pass", "check", "re-", "use", "drop", "leave", "fix", "choose", "write", "track", "remove",
          "swap", "multiply", "resample", "export", "allowed", "must be", "read", "build")


def raises(exc, call, *names, todo=ADVICE):
    """``call()`` raises ``exc`` with a message naming every one of ``names`` and saying what to do."""
    with pytest.raises(exc) as info:
        call()
    text = str(info.value)
    for name in names:
        assert str(name) in text, f"{name!r} not named in: {text}"
    assert any(w in text.lower() for w in todo), f"no advice in: {text}"
    return text


def cli_error(capsys, *argv, names=()):
    """The CLI ends with status 2 and ONE line ``dynmodel X: error: ...`` naming ``names``; no traceback."""
    capsys.readouterr()
    try:
        status = main([str(a) for a in argv])
    except SystemExit as exit_:  # argparse refused an argument: its usage line, then one error line
        status = exit_.code
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    lines = [x for x in err.splitlines() if x.startswith("dynmodel ")]
    errors = [x for x in lines if ": error: " in x]
    assert len(errors) == 1 and errors[0].startswith(f"dynmodel {argv[0]}: error: "), err
    for name in names:
        assert str(name) in err, f"{name!r} not named in: {err}"
    said = errors[0].split(": error: ", 1)[1].lower()
    assert any(w in said for w in ADVICE), f"no advice in: {err}"
    return err


def openface_table():
    return pd.read_csv(OPENFACE, skipinitialspace=True)


def write_csv(table, path):
    table.to_csv(path, index=False)
    return path


def trajectories_from_landmarks(names=CLIPS, fps=25.0):
    """Real trajectories: the centred mouth coordinates of GRID clips (12 modes), as a dataset."""
    seqs = {}
    for n in names:
        a = grid(n)[:, 48:54].reshape(-1, 12)
        seqs[n] = a - np.nanmean(a, axis=0)
    return datasets.trajectories_dataset(seqs, fps=fps, space="motion")


def vfr_video(path, n=20):
    """GRID frames written with uneven timestamps (every fifth step 120 ms instead of 40 ms)."""
    frames = media.read_video(video(), max_frames=n).frames
    with av.open(str(path), "w") as c:
        s = c.add_stream("libx264", rate=25)
        s.width, s.height, s.pix_fmt = 360, 288, "yuv420p"
        s.codec_context.time_base = Fraction(1, 1000)
        t = 0
        for k, img in enumerate(frames):
            f = av.VideoFrame.from_ndarray(img, format="rgb24")
            f.pts, f.time_base = t, Fraction(1, 1000)
            t += 40 if k % 5 else 120
            for p in s.encode(f):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return path


# -- 1. time is never guessed --------------------------------------------------------------------

def test_01_no_rate_anywhere_is_an_error(tmp_path):
    np.savez(tmp_path / "t.npz", lbbc2a=grid())
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "t.npz"), "t.npz", "frame rate", "lbbc2a")


def test_02_rate_read_from_the_video_29_97(tmp_path):
    ds = dm.read_landmarks(OBAMA, sources=[str(OBAMA_VIDEO)])
    assert ds.attrs["fps"] == pytest.approx(29.97) and ds["n_frames"].item() == 60


def test_03_given_fps_that_disagrees_with_the_video_names_both(tmp_path):
    raises(ValueError, lambda: dm.read_landmarks(OBAMA, fps=25, sources=[str(OBAMA_VIDEO)]),
           "25", "29.97", "obama2s.mp4")


@pytest.mark.parametrize("fps", [0, -25, float("nan"), float("inf")])
def test_04_impossible_fps_is_refused(fps):
    raises(ValueError, lambda: dm.read_landmarks(OBAMA, fps=fps), "fps")


def test_05_fps_as_text_is_refused():
    with pytest.raises(TypeError, match="'fps' must be a number"):
        dm.read_landmarks(OBAMA, fps="25")


def test_06_openface_timestamps_give_the_rate(tmp_path):
    table = openface_table()
    table["timestamp"] = (table["frame"] - 1) / 30
    ds = dm.read_landmarks(write_csv(table, tmp_path / "of.csv"))
    assert ds.attrs["fps"] == 30.0


def test_07_fps_against_openface_timestamps(tmp_path):
    table = openface_table()
    table["timestamp"] = (table["frame"] - 1) / 30
    raises(ValueError, lambda: dm.read_landmarks(write_csv(table, tmp_path / "of.csv"), fps=25), "25", "30",
           "timestamps")


def test_08_uneven_openface_timestamps_refused_or_resampled(tmp_path):
    table = openface_table()
    table["timestamp"] = [0, 0.04, 0.08, 0.2, 0.24, 0.28]
    path = write_csv(table, tmp_path / "of.csv")
    raises(ValueError, lambda: dm.read_landmarks(path), "of.csv", "variable frame rate")
    with pytest.warns(ResamplingWarning):
        ds = dm.read_landmarks(path, variable_rate="resample")
    assert ds["n_frames"].item() == 8 and any("ResamplingWarning" in w for w in recorded_warnings(ds))


def test_09_variable_frame_rate_video_refused(tmp_path):
    path = vfr_video(tmp_path / "vfr.mkv")
    assert media.probe(path).variable_frame_rate
    raises(media.MediaError, lambda: media.read_video(path), "vfr.mkv", "variable frame rate", "re-encode")
    np.save(tmp_path / "vfr.npy", grid()[:20])
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "vfr.npy", sources=[str(path)]), "vfr.mkv",
           "variable frame rate")


def test_10_variable_frame_rate_resampled_on_purpose(tmp_path):
    path = vfr_video(tmp_path / "vfr.mkv")
    with pytest.warns(ResamplingWarning):
        v = media.read_video(path, variable_rate="resample")
    np.save(tmp_path / "vfr.npy", grid()[:20])
    with pytest.warns(ResamplingWarning):
        ds = dm.read_landmarks(tmp_path / "vfr.npy", sources=[str(path)], variable_rate="resample")
    # picture and landmarks resampled the same way: 0.12 s steps filled by repeating the nearest frame
    assert len(v) == ds["n_frames"].item() == 28 and v.notes  # 1.08 s at 25 fps
    assert recorded_warnings(ds)


def test_11_cli_without_any_rate(tmp_path, capsys):
    np.savez(tmp_path / "t.npz", lbbc2a=grid())
    cli_error(capsys, "landmarks", tmp_path / "t.npz", "-o", tmp_path / "l.nc", names=("t.npz", "--fps"))
    nothing_left(tmp_path, allowed=("t.npz",))


def test_12_cli_fps_disagreeing_with_videos(tmp_path, capsys):
    (tmp_path / "v").mkdir()
    os.symlink(OBAMA_VIDEO, tmp_path / "v" / "obama.mp4")
    np.savez(tmp_path / "t.npz", obama=np.load(OBAMA))
    cli_error(capsys, "landmarks", tmp_path / "t.npz", "--videos", tmp_path / "v", "--fps", "25",
              "-o", tmp_path / "l.nc", names=("25", "29.97"))
    assert not (tmp_path / "l.nc").exists()


def test_13_mixed_rates_are_held_per_sequence(tmp_path):
    np.savez(tmp_path / "t.npz", lbbc2a=grid(), obama=np.load(OBAMA))
    ds = dm.read_landmarks(tmp_path / "t.npz", sources=[video(), str(OBAMA_VIDEO)])
    assert "fps" not in ds.attrs and datasets.frame_rates(ds) == {"lbbc2a": 25.0, "obama": 29.97}
    assert schema.check(ds, "landmarks") == []
    back = store.open_dataset(store.save_dataset(ds, tmp_path / "l.nc", kind="landmarks"))
    assert datasets.frame_rates(back) == datasets.frame_rates(ds)
    raises(ValueError, lambda: datasets.frame_rate(ds), "25", "29.97", "resample")


def test_14_aligning_different_rates_resamples_and_says_so():
    traj = trajectories_from_landmarks(fps={"lbbc2a": 25.0, "pwij3p": 25.0, "swiz3n": 30.0})
    with pytest.warns(ResamplingWarning, match="30 fps"):
        aligned = dm.align(traj, method="dtw")
    assert aligned.attrs["fps"] == 30.0
    assert any("ResamplingWarning" in w for w in recorded_warnings(aligned))


def test_15_resample_to_an_impossible_rate():
    traj = trajectories_from_landmarks(fps={"lbbc2a": 25.0, "pwij3p": 25.0, "swiz3n": 30.0})
    raises(ValueError, lambda: datasets.resample_to_rate(traj, fps=0), "fps", todo=("allowed",))


# -- 2. frames stay where they were --------------------------------------------------------------

def test_16_openface_tracking_starting_at_frame_4(tmp_path):
    table = openface_table()
    table["frame"] += 3
    table["timestamp"] += 3 / 25
    with pytest.warns(FilledFramesWarning, match="starts at frame 4"):
        ds = dm.read_landmarks(write_csv(table, tmp_path / "of.csv"))
    assert ds["n_frames"].item() == 9 and not ds["valid"].values[0, :3].any()
    assert ds["valid"].values[0, 3:].tolist() == [True, True, True, False, True, True]
    assert recorded_warnings(ds)


def test_17_two_videos_in_one_csv_without_names(tmp_path):
    table = pd.concat([openface_table(), openface_table()])
    raises(ValueError, lambda: dm.read_landmarks(write_csv(table, tmp_path / "two.csv")), "two.csv",
           "several videos")


def test_18_two_videos_in_one_csv_with_an_input_column(tmp_path):
    a, b = (pd.concat([pd.DataFrame({"input": [f"clips/{n}.mp4"] * 6}), openface_table()], axis=1)
            for n in ("first", "second"))
    ds = dm.read_landmarks(write_csv(pd.concat([a, b]), tmp_path / "two.csv"))
    assert ds["sequence"].values.tolist() == ["first", "second"]
    assert formats.sequence_names(tmp_path / "two.csv") == ["first", "second"]


def test_19_low_confidence_frames_are_missing_and_counted(tmp_path):
    table = openface_table()
    table.loc[1, "confidence"] = 0.2
    with pytest.warns(QualityWarning, match="1 frame"):
        ds = dm.read_landmarks(write_csv(table, tmp_path / "of.csv"))
    assert not ds["valid"].values[0, 1] and ds["confidence"].values[0, 1] == pytest.approx(0.2)


def test_20_landmarks_shorter_than_the_video(tmp_path):
    np.save(tmp_path / "lbbc2a.npy", grid()[:50])
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "lbbc2a.npy", sources=[video()]), "50", "75",
           "lbbc2a.mpg")


def test_21_landmarks_longer_than_the_video(tmp_path):
    np.save(tmp_path / "obama.npy", np.concatenate([np.load(OBAMA)] * 2))
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "obama.npy", sources=[str(OBAMA_VIDEO)]),
           "120", "60")


# -- 3. the layout is checked, not trusted -------------------------------------------------------

def test_22_align_on_a_transposed_dataset():
    traj = trajectories_from_landmarks().transpose("sequence", "mode", "frame")
    raises(schema.SchemaError, lambda: dm.align(traj), "dynmodel.align", "('sequence', 'mode', 'frame')")


def test_23_inf_is_refused_by_the_api_as_by_the_cli():
    traj = trajectories_from_landmarks()
    traj["trajectory"][0, 5, 0] = np.inf
    raises(schema.SchemaError, lambda: dm.align(traj), "infinite")


def test_24_align_on_an_array():
    raises(TypeError, lambda: dm.align(np.zeros((3, 75, 12))), "trajectories", "ndarray")


def test_25_models_fitted_on_the_wrong_kind():
    raises(schema.SchemaError, lambda: dm.fit_face_models(trajectories_from_landmarks()), "landmarks",
           "fit_face_models")


def test_26_nan_fps_in_a_dataset_is_refused_at_the_door():
    traj = trajectories_from_landmarks().assign_attrs(fps=float("nan"))
    raises(schema.SchemaError, lambda: dm.align(traj), "fps", "finite")


def test_27_dataset_without_any_rate():
    traj = trajectories_from_landmarks()
    del traj.attrs["fps"]
    raises(schema.SchemaError, lambda: dm.align(traj), "fps", "frame_rate")


def test_28_x_and_y_swapped(tmp_path):
    np.save(tmp_path / "lbbc2a.npy", grid()[..., ::-1])
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "lbbc2a.npy", fps=25), "swapped", "lbbc2a")


def test_29_normalised_coordinates(tmp_path):
    np.save(tmp_path / "lbbc2a.npy", grid() / [360, 288])
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "lbbc2a.npy", sources=[video()]), "normalised",
           "width")


def test_30_landmarks_outside_the_video(tmp_path):
    np.save(tmp_path / "lbbc2a.npy", grid() * 3)
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "lbbc2a.npy", sources=[video()]), "360x288")


def test_31_missing_video_of_a_sequence(tmp_path):
    np.save(tmp_path / "lbbc2a.npy", grid())
    raises(FileNotFoundError, lambda: dm.read_landmarks(tmp_path / "lbbc2a.npy",
                                                        sources=[str(tmp_path / "gone.mp4")]), "gone.mp4")


def test_32_one_source_for_two_sequences(tmp_path):
    np.savez(tmp_path / "t.npz", a=grid(), b=grid("pwij3p"))
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "t.npz", sources=[video()]), "sources", "2 sequences")


# -- 4. options that do nothing are said to do nothing ------------------------------------------

def test_33_weights_with_plain_dtw():
    with pytest.warns(IgnoredOptionWarning, match="'weights'"):
        aligned = dm.align(trajectories_from_landmarks(), method="dtw", weights=(1.0, 0.5, 0.2))
    assert any("IgnoredOptionWarning" in w for w in recorded_warnings(aligned))


def test_34_window_size_without_window():
    with pytest.warns(IgnoredOptionWarning, match="window_size"):
        dm.align(trajectories_from_landmarks(), method="dtw", window_size=5)


def test_35_cli_window_size_without_window(tmp_path):
    """Run as a user runs it (a subprocess): the warning is one line on stderr."""
    path = store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories")
    done = subprocess.run([sys.executable, "-m", "dynmodel.cli", "align", str(path), "--method", "dtw",
                           "--window-size", "5", "-o", str(tmp_path / "a.nc")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    warned = [x for x in done.stderr.splitlines() if "warning:" in x]
    assert warned == [x for x in warned if x.startswith("dynmodel align: warning: ")]
    assert any(x.startswith("dynmodel align: warning: IgnoredOptionWarning: 'window_size' 5 has no effect")
               for x in warned), done.stderr
    assert "Traceback" not in done.stderr and (tmp_path / "a.nc").exists()


def test_36_bad_variable_rate_option():
    raises(ValueError, lambda: media.read_video(video(), variable_rate="maybe"), "variable_rate", "'refuse'",
           todo=("allowed",))


# -- 5. failures are readable -------------------------------------------------------------------

def test_37_cli_corrupt_npz(tmp_path, capsys):
    good = tmp_path / "good.npz"
    np.savez(good, lbbc2a=grid())
    (tmp_path / "bad.npz").write_bytes(good.read_bytes()[:3000])
    cli_error(capsys, "landmarks", tmp_path / "bad.npz", "--fps", 25, "-o", tmp_path / "l.nc",
              names=("bad.npz", "corrupt"))
    assert not (tmp_path / "l.nc").exists()


def test_38_cli_text_file_as_npz(tmp_path, capsys):
    (tmp_path / "t.npz").write_text("frame,x\n1,2\n")
    cli_error(capsys, "landmarks", tmp_path / "t.npz", "--fps", 25, "-o", tmp_path / "l.nc", names=("t.npz",))


def test_39_npz_holding_pickled_objects(tmp_path):
    np.savez(tmp_path / "p.npz", lbbc2a=np.array([{"x": 1}], dtype=object))
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "p.npz", fps=25), "p.npz")


def test_40_cli_missing_input(tmp_path, capsys):
    cli_error(capsys, "landmarks", tmp_path / "none.npz", "--fps", 25, "-o", tmp_path / "l.nc", names=("none.npz",))


def test_41_cli_wrong_kind_of_dataset(tmp_path, capsys):
    lm = store.save_dataset(formats.load_grid_landmarks(names=CLIPS), tmp_path / "lm.nc", kind="landmarks")
    cli_error(capsys, "align", lm, "-o", tmp_path / "a.nc", names=("lm.nc", "landmarks", "trajectories"))
    assert not (tmp_path / "a.nc").exists()


def test_42_cli_existing_folder_as_output(tmp_path, capsys):
    path = store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories")
    (tmp_path / "out.nc").mkdir()
    err = cli_error(capsys, "align", path, "--method", "dtw", "-o", tmp_path / "out.nc", names=("out.nc",))
    assert "out.nc' is a folder" in err or "out.nc' is an existing folder" in err
    assert list((tmp_path / "out.nc").iterdir()) == []
    nothing_left(tmp_path, allowed=("t.nc", "out.nc"))


def test_43_cli_output_below_a_file(tmp_path, capsys):
    path = store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories")
    cli_error(capsys, "align", path, "--method", "dtw", "-o", tmp_path / "t.nc" / "a.nc", names=("t.nc",))


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in a read-only folder")
def test_44_cli_read_only_folder(tmp_path, capsys):
    path = store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories")
    (tmp_path / "ro").mkdir(mode=0o500)
    cli_error(capsys, "align", path, "--method", "dtw", "-o", tmp_path / "ro" / "a.nc", names=("ro",))


def test_45_cli_debug_shows_the_traceback(tmp_path):
    with pytest.raises(FileNotFoundError):
        main(["align", str(tmp_path / "none.nc"), "-o", str(tmp_path / "a.nc"), "--debug"])


def test_46_text_file_as_video(tmp_path):
    (tmp_path / "v.mp4").write_text("not a video")
    raises(media.MediaError, lambda: media.read_video(tmp_path / "v.mp4"), "v.mp4")


def test_47_audio_only_file_as_video(tmp_path):
    wav = media.write_wav(tmp_path / "a.wav", media.read_audio(video(), rate=16000))
    raises(media.MediaError, lambda: media.probe(wav), "a.wav", "no video stream")


def test_48_csv_with_text_in_a_number_column(tmp_path):
    table = openface_table().astype({"x_3": str})
    table.loc[2, "x_3"] = "abc"
    raises(ValueError, lambda: dm.read_landmarks(write_csv(table, tmp_path / "of.csv")), "of.csv", "x_3")


def test_49_csv_without_rows(tmp_path):
    write_csv(openface_table().iloc[:0], tmp_path / "of.csv")
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "of.csv"), "of.csv", "no rows")


def test_50_csv_that_is_not_openface(tmp_path):
    write_csv(openface_table().drop(columns=["x_7", "y_7"]), tmp_path / "of.csv")
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "of.csv"), "of.csv", "x_7",
           todo=("missing columns",))


def test_51_corrupt_dataset_file(tmp_path, capsys):
    path = store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories")
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2:len(raw) // 2 + 64] = bytes(64)
    path.write_bytes(bytes(raw))
    cli_error(capsys, "align", path, "-o", tmp_path / "a.nc", names=("t.nc", "corrupt"))


# -- 6. nothing is left behind ------------------------------------------------------------------

def test_52_stale_temporary_of_a_killed_write_is_removed(tmp_path):
    stale = tmp_path / ".t.nc.tmp-999999999-x1y2.nc"
    stale.write_bytes(b"\0" * 1000)
    store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories")
    nothing_left(tmp_path, allowed=("t.nc",))


def test_53_sigkill_mid_write_then_a_new_write_cleans_up(tmp_path):
    target = tmp_path / "t.nc"
    code = ("import time, sys\nfrom dynmodel.io.store import atomic_path\n"
            f"with atomic_path({str(target)!r}) as tmp:\n"
            "    tmp.write_bytes(b'half' * 1000); print('writing', flush=True); time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "writing"
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    assert [p.name.startswith(".t.nc.tmp-") for p in tmp_path.iterdir()] == [True]
    store.save_dataset(trajectories_from_landmarks(), target, kind="trajectories")
    nothing_left(tmp_path, allowed=("t.nc",))


def test_54_stale_zarr_temporary_is_removed(tmp_path):
    (tmp_path / ".t.zarr.tmp-999999999-abcd.zarr").mkdir()
    (tmp_path / ".t.zarr.tmp-999999999-abcd.zarr" / "chunk").write_bytes(b"x")
    store.save_dataset(trajectories_from_landmarks(), tmp_path / "t.zarr", kind="trajectories")
    nothing_left(tmp_path, allowed=("t.zarr",))


def test_55_api_save_onto_a_folder(tmp_path):
    (tmp_path / "t.nc").mkdir()
    raises(IsADirectoryError, lambda: dm.save(trajectories_from_landmarks(), tmp_path / "t.nc", kind="trajectories"),
           "t.nc", "folder")
    nothing_left(tmp_path, allowed=("t.nc",))
    assert list((tmp_path / "t.nc").iterdir()) == []


# -- 7. corrupted files are never read as data ---------------------------------------------------

def flip(raw: bytes, rng) -> bytes:
    b = bytearray(raw)
    k = int(rng.integers(len(b)))
    b[k] ^= 1 << int(rng.integers(8))
    return bytes(b)


@pytest.mark.slow
def test_56_byte_flipped_datasets_never_load_wrong_data(tmp_path):
    ref = formats.load_grid_landmarks(names=["lbbc2a"])
    path = store.save_dataset(ref, tmp_path / "lm.nc", kind="landmarks")
    good = store.open_dataset(path)
    raw = path.read_bytes()
    rng = np.random.default_rng(14)
    outcome = {"error": 0, "identical": 0, "wrong": 0}
    for i in range(200):
        mutant = tmp_path / f"m{i}.nc"
        mutant.write_bytes(flip(raw, rng))
        try:
            back = store.open_dataset(mutant)
        except ValueError as err:
            assert "m%d.nc" % i in str(err)
            outcome["error"] += 1
            continue
        try:
            xr.testing.assert_identical(back, good)
            outcome["identical"] += 1  # the flip hit unused bytes (padding, free space)
        except AssertionError:
            outcome["wrong"] += 1
        mutant.unlink()
    print("byte-flipped datasets:", outcome)
    assert outcome["wrong"] == 0, outcome
    assert outcome["error"] > 150, outcome


@pytest.mark.slow
def test_57_byte_flipped_npz_never_a_traceback_nor_wrong_data(tmp_path, capsys):
    arr = np.load(OBAMA)[:20]
    good = tmp_path / "good.npz"
    np.savez(good, obama=arr)
    raw = good.read_bytes()
    rng = np.random.default_rng(15)
    outcome = {"error": 0, "identical": 0, "wrong": 0}
    for i in range(200):
        mutant = tmp_path / f"m{i}.npz"
        mutant.write_bytes(flip(raw, rng))
        out = tmp_path / f"m{i}.nc"
        capsys.readouterr()
        status = main(["landmarks", str(mutant), "--fps", "29.97", "-o", str(out)])
        err = capsys.readouterr().err
        assert "Traceback" not in err and status in (0, 2), err
        if status == 2:
            assert f"m{i}.npz" in err and not out.exists()
            outcome["error"] += 1
            continue
        back = store.open_dataset(out)
        if np.array_equal(back["landmarks"].values[0], arr, equal_nan=True):
            outcome["identical"] += 1
        else:
            outcome["wrong"] += 1
        out.unlink()
    print("byte-flipped npz through the CLI:", outcome)
    assert outcome["wrong"] == 0, outcome


# -- 8. names and ratings -----------------------------------------------------------------------

def test_58_stimulus_ids_keep_non_ascii_names(tmp_path):
    from dynmodel.rendering.stimuli import read_plan

    (tmp_path / "plan.toml").write_text(
        '[[stimulus]]\nsequences = ["Zoë", "Zoé", "李 明"]\nmanipulation = "exaggerate"\nlevels = [1.5]\n',
        encoding="utf-8")
    ids = [s.stimulus_id for s in read_plan(tmp_path / "plan.toml").stimuli]
    assert ids == ["Zoë_exaggerate_1p5", "Zoé_exaggerate_1p5", "李_明_exaggerate_1p5"]


def test_59_plan_level_that_is_not_a_number(tmp_path):
    from dynmodel.rendering.stimuli import read_plan

    (tmp_path / "plan.toml").write_text('[[stimulus]]\nsequences = ["lbbc2a"]\nmanipulation = "exaggerate"\n'
                                        'levels = ["high"]\n')
    raises(ValueError, lambda: read_plan(tmp_path / "plan.toml"), "'level'", "'high'", "lbbc2a")


def test_60_ratings_outside_the_scale(tmp_path):
    from dynmodel import ratings

    table = ratings.simulate_ratings(n_participants=4, seed=3)
    table.loc[[2, 5, 9], "rating"] = [70, -3, 0]
    path = tmp_path / "r.csv"
    table.to_csv(path, index=False)
    text = raises(ValueError, lambda: ratings.read_ratings(path, scale=(1, 7)), "r.csv", "1..7", "[4, 7, 11]",
                  todo=("correct",))
    assert "[70.0, -3.0, 0.0]" in text


def test_61_ratings_line_numbers_count_comment_lines(tmp_path):
    from dynmodel import ratings

    table = ratings.simulate_ratings(n_participants=4, seed=3)
    table["rating"] = table["rating"].astype(object)
    table.loc[3, "rating"] = "seven"
    body = table.to_csv(index=False).splitlines()
    lines = ["# ratings of study 1", "# collected 2026-12"] + body[:3] + ["# a pause"] + body[3:]
    (tmp_path / "r.csv").write_text("\n".join(lines) + "\n")
    # row 3 is the 4th data line: 2 comments + header + 3 rows + 1 comment, then it: line 8
    assert lines[7].endswith("seven")
    raises(ValueError, lambda: ratings.read_ratings(tmp_path / "r.csv"), "[8]", todo=("line",))


def test_62_output_folders_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        with store.atomic_path(tmp_path / "set", directory=True) as tmp:
            (tmp / "a.txt").write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "set").stat().st_mode & 0o777 == 0o755


def test_63_report_lists_the_recorded_warnings(tmp_path):
    from dynmodel.report.run import report_from_folder

    traj = trajectories_from_landmarks(fps={"lbbc2a": 25.0, "pwij3p": 25.0, "swiz3n": 30.0})
    with pytest.warns(ResamplingWarning):
        aligned = dm.align(traj, method="dtw")
    store.save_dataset(aligned, tmp_path / "aligned.nc", kind="aligned")
    html = report_from_folder(tmp_path).read_text()
    assert "Provenance: warnings" in html and "aligned.nc: ResamplingWarning" in html and "lbbc2a (25 fps)" in html


def test_64_opencv_errors_are_one_line_with_advice():
    import cv2

    from dynmodel.cli import _error_line

    with pytest.raises(cv2.error) as info:
        cv2.remap(np.zeros((4, 4), np.uint8), np.zeros((40000, 2), np.float32), None, cv2.INTER_LINEAR)
    line = _error_line("models", info.value)
    assert line.startswith("dynmodel models: error: OpenCV") and "\n" not in line
    assert "check that the landmarks belong to the video" in line


def test_65_rendering_a_speaker_without_appearance_model(tmp_path):
    from dynmodel.rendering.sequence import manipulated_dataset, render_sequence

    tm = np.arange(10.0)
    ds = manipulated_dataset({"lbbc2a": np.zeros((10, 1))}, {"lbbc2a": tm}, 25.0, sources={"lbbc2a": video()},
                             manipulation="exaggerate amplitude x1.5")
    raises(ValueError, lambda: render_sequence(ds, "lbbc2a", mode="synthesis", synthesiser={"pwij3p": object()},
                                               audio=False), "'lbbc2a'", "pwij3p", todo=("fit the models",))


def test_66_short_rounded_timestamps_cannot_tell_30_from_29_97(tmp_path):
    from dynmodel.exceptions import FrameRateWarning

    table = openface_table()
    table["timestamp"] = np.round((table["frame"] - 1) / 30, 3)
    with pytest.warns(FrameRateWarning, match="cannot tell 29.97 from 30"):
        ds = dm.read_landmarks(write_csv(table, tmp_path / "of.csv"))
    assert ds.attrs["fps"] == 30.0 and recorded_warnings(ds)


def test_67_millisecond_timestamps_of_a_29_97_fps_video(tmp_path):
    table = pd.concat([openface_table()] * 15, ignore_index=True)
    table["frame"] = np.arange(1, len(table) + 1)
    table["timestamp"] = np.round((table["frame"] - 1) / (30000 / 1001), 3)
    ds = dm.read_landmarks(write_csv(table, tmp_path / "of.csv"))
    assert ds.attrs["fps"] == pytest.approx(30000 / 1001, rel=1e-9)


def test_68_inf_in_tracker_output(tmp_path):
    a = grid()
    a[10, 5, 0] = np.inf
    np.save(tmp_path / "lbbc2a.npy", a)
    raises(ValueError, lambda: dm.read_landmarks(tmp_path / "lbbc2a.npy", fps=25), "lbbc2a", "infinite",
           todo=("use nan",))
