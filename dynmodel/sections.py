"""Report sections of a run: the figures and tables of each pipeline stage, for a RunRecord.

``dynmodel demo`` and the scripts in ``analyses/`` record their reports with these, so that a
figure looks the same wherever a study makes it. Each function takes a
:class:`dynmodel.report.run.RunRecord` and the stage's results and adds a section's items.
(Unlike :mod:`dynmodel.report`, which draws from files alone, this module sits on top of the
pipeline: it may call the stages, e.g. to refit a timing-only model for a figure.)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["record_face_space", "record_alignment", "record_dynamics", "record_stimuli", "record_sync",
           "face_box"]


def record_face_space(record, models, landmarks, speakers) -> None:
    """Motion-space modes, one speaker's appearance modes and reconstructions, held-out PSNR."""
    from .face import synthesis
    from .face.evaluation import heldout_reconstruction
    from .report.figures import face as face_figures

    speaker = speakers[0]
    aam = models.appearance[speaker]
    record.figure("Face space", face_figures.shape_modes_figure(models.motion),
                  "The first modes of the shared motion space (every speaker's own mean removed) at "
                  "±2 standard deviations: the same mode is the same movement for every speaker.",
                  name="motion_modes")
    record.figure("Face space", face_figures.appearance_modes_figure(aam),
                  f"The first appearance modes (shape and texture together) of {speaker}'s model at "
                  "−2, 0 and +2 standard deviations.", name="appearance_modes")
    idx, originals, recon = synthesis.reconstruct(aam, landmarks, sequence=speaker)
    record.figure("Face space", face_figures.reconstruction_figure(originals, recon, idx),
                  f"Original (top) and model-reconstructed (bottom) frames of {speaker}.",
                  name="reconstruction")
    held = heldout_reconstruction(landmarks.sel(sequence=list(speakers)), every=5)
    record.table("Face space", held.reset_index().rename(columns={"index": "speaker"}),
                 "Reconstruction of frames the models did not see: every 5th frame was left out of a "
                 "refit of each speaker's appearance model (PSNR in dB; higher is better).",
                 name="heldout_psnr")


def record_alignment(record, trajectories, aligned) -> None:
    """Mode 1 before and after alignment, the alignment graph, the time maps and the paths table."""
    from .report.figures import timebase

    record.figure("Alignment", timebase.mode_before_after_figure(trajectories, aligned, mode=1),
                  "First motion mode of every sequence before (top) and after (bottom) alignment.",
                  name="mode1_before_after")
    record.figure("Alignment", timebase.graph_paths_figure(aligned),
                  "The alignment graph: nodes are sequences, edge widths their alignment costs; the "
                  "highlighted edges are the paths each sequence takes to the reference.", name="graph")
    record.figure("Alignment", timebase.time_maps_figure(aligned),
                  "Time maps: the source frame shown at each frame of the common time base.", name="time_maps")
    table = pd.DataFrame({
        "sequence": aligned["sequence"].values.astype(str),
        "frames": aligned["n_frames"].values,
        "path to the reference": aligned["path"].values.astype(str),
        "alignment cost": aligned["cost"].values,
        "frozen frames, raw path (%)": 100 * aligned["frozen_fraction"].values,
        **({"frozen frames, time map (%)": 100 * aligned["map_frozen_fraction"].values}
           if "map_frozen_fraction" in aligned else {}),
    })
    record.table("Alignment", table, f"Paths through the alignment graph to the reference "
                 f"{aligned.attrs.get('reference')} ({aligned.attrs.get('method')}).", name="alignment")


def record_word_timing(record, aligned) -> None:
    """Word boundaries of two bundled GRID clips before and after alignment (GRID clips only).

    The clips are the reference and the clip whose words lie farthest from the reference's on
    their own frames; the caption gives the mean error over every ordered pair, with linear
    stretching for comparison.
    """
    from .alignment.timemap import linear_time_map
    from .alignment.word_timing import boundary_errors, grid_sentence, word_boundaries
    from .io.media import read_audio
    from .report.figures.word_timing import word_timing_figure

    bounds = word_boundaries()
    names = [str(n) for n in aligned["sequence"].values]
    sources = [str(s) for s in aligned["source"].values] if "source" in aligned.coords else []
    if len(names) < 2 or any(n not in bounds for n in names) or len(sources) != len(names):
        return  # not the bundled GRID clips: no word timing to show
    ref = str(aligned.attrs["reference"])
    other = max((n for n in names if n != ref), key=lambda n: np.abs(bounds[n] - bounds[ref]).mean())
    waves = {n: read_audio(src, rate=16000).samples for n, src in zip(names, sources) if n in (ref, other)}
    err = float(np.nanmean(boundary_errors(aligned, bounds).values))
    n_ref = aligned.sizes["ref_frame"]
    linear = aligned.copy()
    linear["time_map"] = (("sequence", "ref_frame"),
                          np.stack([linear_time_map(n_ref, int(n)) for n in aligned["n_frames"].values]))
    lin = float(np.nanmean(boundary_errors(linear, bounds).values))
    record.figure("Alignment", word_timing_figure(waves, 16000, bounds, {n: grid_sentence(n) for n in (ref, other)},
                                                  aligned, (ref, other)),
                  f"Word boundaries (forced alignment of each clip's own audio) of the reference {ref} and of "
                  f"{other}, the clip whose words lie farthest from the reference's: over the waveforms (top), "
                  f"joined boundary by boundary on their own frames (bottom left) and on the common time base "
                  f"(bottom right). Over all {len(names) * (len(names) - 1)} ordered pairs this alignment "
                  f"misplaces a word boundary by {err:.2f} frames on average; linear stretching by {lin:.2f}.",
                  name="word_timing")


def record_dynamics(record, dynamics, aligned) -> None:
    """Mean dynamics with the first timing and amplitude modes, the modes table, typicality."""
    from .dynamics import DynamicsModel
    from .report.figures import dynamics as dynamics_figures

    typ = dynamics.typicality
    table = typ.to_dataframe()
    sd = 2.0  # the caption below says what the figure draws, from the same values
    timing = DynamicsModel(part="timing").fit(aligned).mode_curves(sd=(-sd, 0.0, sd))
    amplitude = DynamicsModel(part="amplitude").fit(aligned).mode_curves(sd=(-sd, 0.0, sd))
    flagged = typ.atypical()
    record.figure("Dynamics", dynamics_figures.dynamics_figure(
        timing, amplitude, table, fps=float(aligned.attrs["fps"]), aligned_time_maps=aligned["time_map"]),
        f"Left: the mean timing (black) and the first timing mode at −{sd:g} and +{sd:g} standard "
        f"deviations (blue, red), over the time maps of all {len(table)} sequences (grey). Middle: the "
        f"mean amplitude of face-space mode 1 and the first amplitude mode at ±{sd:g} standard "
        f"deviations. Right: each sequence's leave-one-out Mahalanobis distance, labelled with its "
        f"typicality p-value and, in brackets, the corrected p-value; red bars are atypical at "
        f"{100 * typ.level:g} % ({', '.join(flagged) if flagged else 'none'}).",
        name="dynamics")
    record.table("Dynamics", dynamics.model.modes_table().reset_index(), "Modes of the joint model of timing and amplitude.",
                 name="dynamics_modes")
    record.text("Summary", typicality_sentence(typ, aligned))
    record.text("Dynamics", typ.method())  # which null and step pattern judged: the report says so
    words = "in plain words"
    numbers = table.drop(columns=[words]) if words in table else table
    record.table("Dynamics", numbers.reset_index(), "Typicality of every speaker's dynamics, judged by a model "
                 "fitted without that speaker (leave-one-out), corrected for testing many. Highlighted rows "
                 "are atypical; what each result can and cannot tell is in the next table.", name="typicality",
                 flag_column=typ.flag_column)
    if words in table:  # its own table: as a column of the wide one it wrapped every row into a tall block
        record.table("Dynamics", table[[words, typ.flag_column]].reset_index(),
                     "Each speaker's typicality in plain words.", name="typicality_in_plain_words",
                     flag_column=typ.flag_column)


def typicality_sentence(typ, aligned=None) -> str:
    """The typicality verdict in plain words, from the same table as the report's.

    Examples
    --------
    >>> import pandas as pd
    >>> from types import SimpleNamespace
    >>> typ = SimpleNamespace(table=pd.DataFrame({"atypical at 5 %": [False, True]}, index=["a", "b"]),
    ...                       level=0.05, correction="holm", atypical=lambda: ["b"])
    >>> print(typicality_sentence(typ))
    1 of 2 sequences has atypical dynamics at the 5 % level (Holm-corrected): b.
    """
    n = len(typ.table)
    what = "sequences"
    if aligned is not None and "speaker" in aligned.coords and len(set(aligned["speaker"].values.astype(str))) == n:
        what = "speakers"
    corr = {"holm": "Holm-corrected", "bonferroni": "Bonferroni-corrected",
            "fdr_bh": "Benjamini-Hochberg false discovery rate", "none": "uncorrected"}.get(typ.correction, typ.correction)
    flagged = typ.atypical()
    if not flagged:
        return (f"No {what[:-1]}'s dynamics are atypical at the {100 * typ.level:g} % level "
                f"({corr}, {n} {what}).")
    verb = "has" if len(flagged) == 1 else "have"
    return (f"{len(flagged)} of {n} {what} {verb} atypical dynamics at the {100 * typ.level:g} % level "
            f"({corr}): {', '.join(flagged)}.")


def face_box(landmarks, sequence: str, margin: float = 0.25) -> tuple[slice, slice]:
    """Rows and columns of the frame around a sequence's face (all its frames' landmarks)."""
    xy = landmarks["landmarks"].sel(sequence=sequence).values.reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    dx, dy = margin * (x1 - x0), margin * (y1 - y0)
    return slice(max(int(y0 - dy), 0), int(y1 + dy)), slice(max(int(x0 - dx), 0), int(x1 + dx))


def record_stimuli(record, out, manifest, landmarks) -> None:
    """Links to every stimulus (with a poster frame) and a contact sheet per source sequence.

    ``out`` is the folder holding the stimulus set in ``out/stimuli``.
    """
    from .io import media
    from .report.figures import stimuli as stimulus_figures

    entries = []
    for sequence, part in manifest.groupby("source_sequence", sort=False):
        source = str(landmarks["source"].sel(sequence=sequence).values)
        rows = {f"{sequence} original": media.read_video(source).frames}
        for _, row in part.iterrows():
            frames = media.read_video(out / "stimuli" / row["video_file"]).frames
            rows[str(row["stimulus_id"])] = frames
            entries.append((str(row["stimulus_id"]), out / "stimuli" / row["video_file"], frames[len(frames) // 2]))
        record.figure("Stimuli", stimulus_figures.contact_sheet(rows, n_columns=8, crop=face_box(landmarks, sequence)),
                      f"Frames of {sequence}'s stimuli beside the original, cropped to the face and sampled "
                      "evenly over each video (so a column is the same fraction of every video).",
                      name=f"contact_{sequence}")
    record.videos("Stimuli", entries)


def record_mouth_opening(record, out, manifest, models) -> None:
    """One figure per source sequence: its mouth opening over time against each stimulus's.

    The opening (inner lips 62-66 of dlib's 68 points, pixels) is measured on the shapes each frame was drawn at:
    the source's tracked shape (its parameters at the frame's source time, placed by that frame's
    head pose) and the manipulated shape, so the figure shows exactly the change the renderer made.
    """
    from . import api
    from .io.store import open_dataset
    from .rendering.sync import mouth_opening
    from .report.figures.mouth import mouth_opening_figure

    synth = api.synthesiser(models)
    poses = ("scale", "rotation", "translation_x", "translation_y")
    for sequence, part in manifest.groupby("source_sequence", sort=False):
        curves = {}
        for _, row in part.iterrows():
            ds = open_dataset(out / "stimuli" / row["dataset_file"], kind="manipulated")
            face = getattr(synth.get(str(row["speaker"])), "face_warp", None)
            if face is None or not all(v in ds for v in ("source_trajectory", *poses)) or \
                    face.model.shape_model_.mean_.shape[0] != 68:
                continue
            n = int(ds["n_frames"].values[0])
            pose = np.stack([ds[v].values[0, :n] for v in poses], 1)
            fps = float(ds.attrs["fps"])
            open_of = lambda var: mouth_opening(np.stack([face.image_shape(p, q) for p, q in
                                                          zip(ds[var].values[0, :n], pose)]))
            if "source" not in curves and str(row["level"]) in ("1", "1.0"):
                curves["source"] = (ds["time_map"].values[0, :n] / fps, open_of("source_trajectory"))
            label = (f"{row['manipulation']} {row['level']}".strip() + f" (largest change "
                     f"{row['largest_mouth_change_px']} px, {row['largest_timing_change_ms']:.0f} ms)")
            curves[label] = (np.arange(n) / fps, open_of("trajectory"))
        if curves:
            record.figure("Stimuli", mouth_opening_figure(curves, title=f"{sequence}: mouth opening"),
                          f"Mouth opening of {sequence} (inner lips, pixels) over time: the source (black) and "
                          "each stimulus, measured on the shape each frame was drawn at. The legend gives the "
                          "largest change of the opening from the source frame shown, and the largest shift "
                          "in time of any frame (also in manifest.csv).", name=f"mouth_{sequence}")


def sync_sentence(table: pd.DataFrame, fps: float) -> str:
    """Audio-video sync of a set of stimuli in plain words, from the sync table's lags.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"lag before (frames)": [0.2, -0.5], "lag after (frames)": [0.1, -0.75],
    ...                   "change in lag (frames)": [-0.1, -0.25]})
    >>> sync_sentence(t, 25.0)
    'Audio and mouth stay within 30 ms of each other in every stimulus (source clips: within 20 ms); manipulating changed the lag by at most 10 ms.'
    """
    ms = 1000.0 / fps
    after = float(np.nanmax(np.abs(table["lag after (frames)"]))) * ms
    before = float(np.nanmax(np.abs(table["lag before (frames)"]))) * ms
    change = float(np.nanmax(np.abs(table["change in lag (frames)"]))) * ms
    return (f"Audio and mouth stay within {after:.0f} ms of each other in every stimulus (source clips: "
            f"within {before:.0f} ms); manipulating changed the lag by at most {change:.0f} ms.")


def record_sync(record, out, manifest, landmarks) -> pd.DataFrame:
    """Lag between mouth opening and speech envelope before and after each manipulation.

    The stimulus's frames are the source's frames at the time map, so its mouth is the source's
    mouth at the mapped times; its speech is the rendered WAV. Two measurements make the sync:

    - the *speech displacement*: the lag of the stimulus's speech envelope behind the source's
      envelope carried through the time map (same kind of signal on both sides, so the
      cross-correlation is sharp): how far the audio warp put the speech from where the time map
      says it belongs;
    - the mouth-speech lag of the stimulus: mouth and speech carried through the time map, plus
      that displacement.

    The direct cross-correlation of the mouth with the rendered speech is not used: mouth opening
    and speech envelope correlate broadly, and on strongly warped clips its peak jumps by several
    frames between nearly equal maxima although the speech sits where it should (both measured
    in the demo: the displacement stayed within 0.1 frame where the direct estimate jumped to the
    ±5-frame edge of its search).

    Returns the table (also recorded): a change of lag within ±1 frame means the speech stayed in
    sync with the face.
    """
    from .io import media
    from .io.store import open_dataset
    from .rendering import sync
    from .report.figures import stimuli as stimulus_figures

    rows = []
    fps = float(landmarks.attrs["fps"])
    for _, row in manifest.iterrows():
        seq = str(row["source_sequence"])
        source = str(landmarks["source"].sel(sequence=seq).values)
        n = int(landmarks["n_frames"].sel(sequence=seq))
        mouth_before = sync.mouth_opening(landmarks["landmarks"].sel(sequence=seq).values[:n])
        speech_before = sync.speech_envelope(media.read_audio(source), fps, n_frames=n)
        lag_before = sync.envelope_lag(mouth_before, speech_before)
        dataset = out / "stimuli" / row["dataset_file"]
        manipulated = open_dataset(dataset, kind="manipulated")
        tm = manipulated["time_map"].values[0]
        tm = tm[np.isfinite(tm)]
        # the mouth of the stimulus: the source's mouth at the mapped source times
        mouth_after = np.interp(tm, np.arange(n), mouth_before)
        speech_mapped = np.interp(tm, np.arange(n), speech_before)  # where the speech belongs
        speech_after = sync.speech_envelope(media.read_audio(out / "stimuli" / row["video_file"]), fps,
                                            n_frames=len(tm))
        displacement = sync.envelope_lag(speech_mapped, speech_after)
        lag_after = sync.envelope_lag(mouth_after, speech_mapped) + displacement
        rows.append({"stimulus": row["stimulus_id"], "lag before (frames)": lag_before,
                     "speech displacement (frames)": displacement,
                     "lag after (frames)": lag_after, "change in lag (frames)": lag_after - lag_before})
        if row["manipulation"] == "transfer":
            record.figure("Sync", stimulus_figures.sync_figure(
                mouth_before, speech_before, mouth_after, speech_after, fps, lag_before=lag_before,
                lag_after=lag_after, time_map=tm, title=f"{row['stimulus_id']}: mouth and speech"),
                "Mouth opening and speech envelope of the source clip (top) and of the stimulus with "
                "another speaker's timing (middle), whose time map is at the bottom.", name=f"sync_{row['stimulus_id']}")
    table = pd.DataFrame(rows)
    if len(table):
        record.text("Summary", sync_sentence(table, fps))
        record.text("Sync", sync_sentence(table, fps))
    record.table("Sync", table, f"Lag of the speech envelope behind the mouth opening, in frames of "
                 f"{1000 / fps:.0f} ms (positive: the sound follows the mouth), in the source clip and in "
                 "each stimulus; the speech displacement is how far the rendered speech lies from where "
                 "the time map puts the source's speech. A change within ±1 frame means the speech stayed "
                 "in sync with the face.",
                 name="sync")
    return table
