"""Exaggerate, reduce, average and transfer dynamics; output ready for rendering.

Manipulation works on the model's description of a sequence: its log rate ``l_k`` and its
trajectory ``x_k`` on the common time base. ``exaggerate`` replaces them by
``mean + α·(x - mean)`` -- on timing, amplitude or both, on all modes or chosen ones -- so
``α = 1`` is the sequence itself, ``α = 0`` the mean, ``α = -1`` its mirror image about the mean,
``α > 1`` exaggerates and ``0 < α < 1`` reduces. A new log rate exponentiates to a positive
rate, so every manipulated time map is strictly increasing.

The output is a ``manipulated`` dataset (``data_schema/manipulated.toml``): for every output
frame ``f`` (at the source's fps) the source time ``τ(f)`` of the sequence's own video to show
there and the (manipulated) trajectory. With a new time map ``g`` (reference frame → output
time) and the sequence's own ``h`` (reference frame → source time), ``τ = h ∘ g⁻¹``. Frames
of the source before the first and after the last aligned frame (when the alignment does not
start and end at the corners) play at their own speed. When the timing is unchanged,
``τ(f) = f`` exactly, and with the original ``trajectories`` given the output trajectory is the
source's own, exactly (and at ``α = 0`` it is the mean amplitude plus the source's own detail
between reference frames). The renderer retimes real frames at ``τ`` when ``amplitude_changed`` is
False and synthesises from the trajectory when it is True; the audio is warped by ``τ`` too.

Examples
--------
>>> import numpy as np
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> from dynmodel.dynamics import DynamicsModel
>>> aligned, trajectories = simulate_aligned(n_sequences=6, seed=4)
>>> model = DynamicsModel(n_modes=3).fit(aligned)
>>> same = exaggerate(model, aligned, "s2", 1.0, trajectories=trajectories)
>>> bool((same["time_map"].isel(sequence=0) == np.arange(same.sizes["frame"])).all())
True
>>> slow = exaggerate(model, aligned, "s2", 2.0, part="timing")
>>> bool((np.diff(slow["time_map"].values[0][: int(slow.n_frames[0])]) > 0).all())
True
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_name, check_option, check_range, check_type
from ..alignment.timemap import resample
from ..datasets import frame_rate
from ..exceptions import ExtrapolationWarning, warn
from ..schema import validate
from .model import PARTS, DynamicsModel, _check_part, _log_rate

__all__ = ["exaggerate", "mean_dynamics", "transfer_timing", "manipulated_dynamics", "source_trajectories"]


def _check_model(model):
    check_type("model", model, DynamicsModel, "a fitted DynamicsModel")
    model._check_fitted("exaggerate")


def _check_sequence(aligned, sequence, what="sequence"):
    names = [str(s) for s in aligned[D.SEQUENCE].values]
    return names.index(check_name(what, sequence, names))


def _check_alpha(alpha):
    return check_range("alpha", alpha)


def manipulated_dynamics(model, aligned, sequence, alpha, part="both", modes=None):
    """The manipulated log rate and trajectory of one sequence on the common time base.

    Returns ``(log_rate (R-1,), trajectory (R, M), log_rate_changed, amplitude_changed)``
    where the new values are ``mean + α·(x - mean)`` for the selected part; with ``modes`` only
    the deviation's projection on those modes is scaled (the rest is kept).

    Parameters
    ----------
    model : DynamicsModel
        A fitted model.
    aligned : xarray.Dataset
        The ``aligned`` dataset holding the sequence.
    sequence : str
        The sequence to manipulate.
    alpha : float
        ``mean + α·(x - mean)``.
    part : {"both", "timing", "amplitude"}
        Which part to scale.
    modes : list of int, optional
        Scale only the deviation along these modes of the model.

    Returns
    -------
    log_rate : numpy.ndarray
        ``(R - 1,)`` log rates of the manipulated time map.
    trajectory : numpy.ndarray
        ``(R, M)`` manipulated trajectory on the common time base.
    log_rate_changed, amplitude_changed : bool
        Whether each part changed.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel().fit(aligned)
    >>> log_rate, trajectory, timing_changed, amplitude_changed = manipulated_dynamics(
    ...     model, aligned, "s2", 1.5, part="amplitude")
    >>> trajectory.shape, timing_changed, amplitude_changed
    ((30, 3), False, True)
    """
    _check_model(model)
    _check_part(part)
    alpha = _check_alpha(alpha)
    x_all, h_all = model._check_same_base(aligned)
    k = _check_sequence(aligned, sequence)
    x, h = x_all[k], h_all[k]
    l = _log_rate(h)
    new_l, new_x = l.copy(), x.copy()
    timing = part in ("both", "timing")
    amplitude = part in ("both", "amplitude")
    if alpha == 1.0:
        return new_l, new_x, False, False
    if modes is None:
        if timing:  # l + (α-1)(l_seen - mean): the mean + α·(l - mean) when no rate is floored
            new_l = l + (alpha - 1.0) * (model._seen_log_rate(h) - model._mean_log_rate)
        if amplitude:
            new_x = model._mean_amplitude + alpha * (x - model._mean_amplitude)
        return new_l, new_x, timing, amplitude
    modes = np.atleast_1d(np.asarray(modes))
    allowed = model.components_[D.DYNAMICS_MODE].values.tolist()
    if modes.size == 0:
        raise ValueError(f"Invalid value for 'modes': allowed are mode numbers in {allowed}, got none.")
    for m in modes.tolist():
        check_option("modes", m, allowed)
    if timing and model.part == "amplitude" or amplitude and model.part == "timing":
        raise ValueError(
            f"Invalid value for 'part': the model describes {model.part!r} only, so its modes cannot "
            f"change {part!r}; use part={model.part!r} or modes=None."
        )
    e = model.components_.sel({D.DYNAMICS_MODE: modes}).values
    f = model._features(x[None], h[None]) - model._feature_mean
    step = (alpha - 1.0) * (f @ e.T) @ e
    d_timing, d_amplitude = model._split(step)
    if timing and d_timing is not None:
        new_l = l + d_timing[0, :-1] / model._sqrt_wi
    if amplitude and d_amplitude is not None:
        new_x = x + d_amplitude[0].reshape(x.shape) / model._sqrt_wf[:, None]
    return new_l, new_x, bool(timing and d_timing is not None), bool(amplitude and d_amplitude is not None)


def _retime(content_map, target_map, content_leads, target_leads, identity=False):
    """Source time and reference position of every output frame.

    ``content_map``: source time at each reference frame; ``target_map``: output time at each
    reference frame. Leads (frames before the first / after the last aligned frame) are kept and
    mapped linearly when both sides have them.
    """
    r = np.arange(len(content_map), dtype=float)
    H, G = np.asarray(content_map, float), np.asarray(target_map, float)
    if content_leads[0] > 0 and target_leads[0] > 0:
        r, H, G = np.r_[-1.0, r], np.r_[H[0] - content_leads[0], H], np.r_[G[0] - target_leads[0], G]
    if content_leads[1] > 0 and target_leads[1] > 0:
        r, H, G = np.r_[r, r[-1] + 1], np.r_[H, H[-1] + content_leads[1]], np.r_[G, G[-1] + target_leads[1]]
    G = G - G[0]
    t = np.arange(int(np.floor(G[-1] + 1e-9)) + 1, dtype=float)
    if identity:
        return t + H[0], np.interp(t, H - H[0], r)
    ref = np.interp(t, G, r)
    return np.interp(ref, r, H), ref


def source_trajectories(aligned, trajectories=None):
    """The sequences' own trajectories for a manipulation: given, or carried by ``aligned``.

    ``dm.align`` stores every sequence's own trajectory in the aligned dataset
    (``source_trajectory``), so every path (Python, CLI, stimulus plans) manipulates the same
    frames. Without either the call refuses: manipulating a resampled trajectory instead of the
    sequence's own frames loses detail between reference frames (a mouth peak can vanish).

    Parameters
    ----------
    aligned : xarray.Dataset
        An ``aligned`` dataset.
    trajectories : xarray.Dataset, optional
        The ``trajectories`` dataset that was aligned; when given it is used as it is.

    Returns
    -------
    xarray.Dataset
        With ``trajectory(sequence, frame, mode)`` and ``n_frames``.

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=4, seed=1)
    >>> source_trajectories(aligned)["trajectory"].dims
    ('sequence', 'frame', 'mode')
    """
    if trajectories is not None:
        return trajectories
    if "source_trajectory" not in aligned:
        raise ValueError(
            "'aligned' carries no source trajectories (it was made by an older dynmodel or by hand): "
            "pass trajectories= (the dataset given to dm.align; CLI: --trajectories FILE), or align "
            "again with dm.align, which stores them."
        )
    return xr.Dataset({"trajectory": aligned["source_trajectory"], D.N_FRAMES: aligned[D.N_FRAMES]},
                      coords={D.SEQUENCE: aligned[D.SEQUENCE].values, D.MODE: aligned[D.MODE].values})


def _source_trajectory(trajectories, aligned, sequence):
    if D.SEQUENCE not in trajectories.dims:
        raise ValueError("'trajectories' has no 'sequence' dimension; expected a trajectories dataset.")
    check_name("sequence", sequence, trajectories[D.SEQUENCE].values)
    one = trajectories["trajectory"].sel({D.SEQUENCE: sequence}).transpose(D.FRAME, D.MODE)
    n = int(trajectories[D.N_FRAMES].sel({D.SEQUENCE: sequence}))
    want = int(aligned[D.N_FRAMES].sel({D.SEQUENCE: sequence}))
    if n != want or not np.array_equal(one[D.MODE].values, aligned[D.MODE].values):
        raise ValueError(
            f"'trajectories' does not match 'aligned' for sequence {sequence!r}: {n} frames and modes "
            f"{one[D.MODE].values.tolist()} versus {want} frames and modes {aligned[D.MODE].values.tolist()}."
        )
    x = one.values[:n].astype(float)
    bad = ~np.isfinite(x).all(1)
    if bad.all():
        raise ValueError(f"sequence {sequence!r} of 'trajectories' has no valid frame.")
    if bad.any():  # fill missing detections by interpolation over the valid frames
        f = np.arange(n)
        x[bad] = np.stack([np.interp(f[bad], f[~bad], x[~bad, m]) for m in range(x.shape[1])], 1)
    return x


def _with_source_frames(out, trajectories, aligned):
    """Add the source's own parameters and head pose at every output frame's source time.

    The renderer's real-frame path (``dynmodel.rendering``) warps each real frame from these
    (its tracked shape, placed by its pose) to the manipulated trajectory. Without
    ``trajectories`` (or without poses in them) the dataset is returned as it is.
    """
    pose_names = ("scale", "rotation", "translation_x", "translation_y")
    if trajectories is None or not all(name in trajectories for name in pose_names):
        return out
    st = np.full(out["trajectory"].shape, np.nan)
    poses = np.full((*out["time_map"].shape, 4), np.nan)
    for i, name in enumerate(out["source_sequence"].values):
        n = int(out[D.N_FRAMES].values[i])
        tau = out["time_map"].values[i, :n]
        st[i, :n] = resample(_source_trajectory(trajectories, aligned, str(name)), tau)
        m = int(trajectories[D.N_FRAMES].sel({D.SEQUENCE: str(name)}))
        p = np.stack([trajectories[v].sel({D.SEQUENCE: str(name)}).values[:m] for v in pose_names], 1).astype(float)
        ok = np.isfinite(p).all(1)
        if ok.any():
            f = np.arange(m, dtype=float)
            poses[i, :n] = np.stack([np.interp(tau, f[ok], p[ok, j]) for j in range(4)], 1)
    out = out.assign(source_trajectory=((D.SEQUENCE, D.FRAME, D.MODE), st),
                     **{v: ((D.SEQUENCE, D.FRAME), poses[..., j]) for j, v in enumerate(pose_names)})
    out["source_trajectory"].attrs["description"] = "the source's own parameters at time_map (the real frame's)"
    out["scale"].attrs["description"] = "head pose of the source frame at time_map (image = scale R(rotation) x + translation)"
    return out


def _leads(h, n):
    return float(h[0]), float(n - 1 - h[-1])


def _one_output(aligned, k, new_l, new_x, timing_changed, amplitude_changed, trajectories, target=None,
                keep_duration=False):
    name = str(aligned[D.SEQUENCE].values[k])
    h = aligned["time_map"].transpose(D.SEQUENCE, D.REF_FRAME).values[k].astype(float)
    x = aligned["trajectory"].transpose(D.SEQUENCE, D.REF_FRAME, D.MODE).values[k].astype(float)
    n = int(aligned[D.N_FRAMES].values[k]) if D.N_FRAMES in aligned else int(np.floor(h[-1])) + 1
    leads = _leads(h, n)
    if target is None:
        g = h if not timing_changed else h[0] + np.r_[0.0, np.cumsum(np.exp(new_l))]
        if timing_changed and keep_duration:
            g = h[0] + (g - h[0]) * (h[-1] - h[0]) / (g[-1] - g[0])
        tau, ref = _retime(h, g, leads, leads, identity=not timing_changed)
    else:
        g, target_leads = target
        tau, ref = _retime(h, g, leads, target_leads)
    r_grid = np.arange(len(h), dtype=float)
    if trajectories is not None:
        base = resample(_source_trajectory(trajectories, aligned, name), tau)
        if amplitude_changed:
            delta = new_x - x
            base = base + np.stack([np.interp(ref, r_grid, delta[:, m]) for m in range(x.shape[1])], 1)
    else:
        base = np.stack([np.interp(ref, r_grid, new_x[:, m]) for m in range(x.shape[1])], 1)
    return tau, base


def _assemble(aligned, rows, names, sources, descriptions, amplitude_changed, space):
    n = np.array([len(t) for t, _ in rows])
    F, M = int(n.max()), rows[0][1].shape[1]
    tm = np.full((len(rows), F), np.nan)
    tr = np.full((len(rows), F, M), np.nan)
    for i, (t, x) in enumerate(rows):
        tm[i, : len(t)], tr[i, : len(t)] = t, x
    idx = [_check_sequence(aligned, s) for s in sources]
    fps = frame_rate(aligned)
    ds = xr.Dataset(
        {
            "trajectory": ((D.SEQUENCE, D.FRAME, D.MODE), tr),
            "time_map": ((D.SEQUENCE, D.FRAME), tm),
            D.N_FRAMES: ((D.SEQUENCE,), n.astype(np.int64)),
            "manipulation": ((D.SEQUENCE,), np.array(descriptions)),
            "amplitude_changed": ((D.SEQUENCE,), np.array(amplitude_changed, dtype=bool)),
            "source_sequence": ((D.SEQUENCE,), np.array(sources)),
        },
        coords={
            D.SEQUENCE: (D.SEQUENCE, np.array(names)),
            D.SPEAKER: (D.SEQUENCE, aligned[D.SPEAKER].values[idx].astype(str) if D.SPEAKER in aligned.coords else np.array(sources)),
            D.UTTERANCE: (D.SEQUENCE, aligned[D.UTTERANCE].values[idx].astype(str) if D.UTTERANCE in aligned.coords else np.array(sources)),
            D.SOURCE: (D.SEQUENCE, aligned[D.SOURCE].values[idx].astype(str) if D.SOURCE in aligned.coords else np.array(sources)),
            D.TIME: (D.FRAME, np.arange(F) / fps),
            D.MODE: (D.MODE, aligned[D.MODE].values),
        },
        attrs={"fps": fps, "space": str(space), "reference": str(aligned.attrs.get("reference", "")),
               "aligned_method": str(aligned.attrs.get("method", "")), "dynmodel_version": __version__},
    )
    ds["time_map"].attrs["description"] = "source time (fractional frame of the source video) of each output frame"
    ds["amplitude_changed"].attrs["description"] = "True: render by synthesis from the trajectory; False: retime the real frames at time_map"
    return validate(ds, "manipulated")


def _sequences(aligned, sequence):
    if sequence is None:
        return [str(s) for s in aligned[D.SEQUENCE].values]
    if isinstance(sequence, str):
        return [sequence]
    return [str(s) for s in sequence]


def exaggerate(model, aligned, sequence, alpha, part="both", modes=None, trajectories=None, keep_duration=False):
    """Exaggerate (α > 1), reduce (0 < α < 1), average (α = 0) or mirror (α = -1) dynamics.

    Parameters
    ----------
    model : DynamicsModel
        Fitted on (a dataset with the same time base as) ``aligned``.
    aligned : xarray.Dataset
        ``aligned`` dataset holding the sequence(s).
    sequence : str or list of str or None
        Sequence(s) to manipulate (None: all).
    alpha : float
        ``mean + α·(x - mean)``.
    part : {"both", "timing", "amplitude"}
    modes : list of int, optional
        Scale only the deviation along these modes of the model (default: all of it).
    trajectories : xarray.Dataset, optional
        The original ``trajectories``. By default the ones ``dm.align`` stored in ``aligned``
        (:func:`source_trajectories`; the call refuses when there are none). The output
        trajectory is the source's own resampled at the new source times (plus the amplitude
        change), exact at ``α = 1``.
    keep_duration : bool
        Rescale the manipulated timing so that the sequence lasts as long as before (only *when*
        things happen changes, not the overall speed): the stimulus keeps its audio length.

    Returns
    -------
    xarray.Dataset
        A ``manipulated`` dataset, one sequence per input, named ``<sequence>_<part>_alpha<α>``.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel().fit(aligned)
    >>> out = exaggerate(model, aligned, "s2", alpha=2.0, part="timing", trajectories=trajectories)
    >>> out.sizes["sequence"], out.trajectory.dims
    (1, ('sequence', 'frame', 'mode'))
    """
    _check_model(model)
    _check_part(part)
    alpha = _check_alpha(alpha)
    trajectories = source_trajectories(aligned, trajectories)
    rows, names, desc, amp = [], [], [], []
    chosen = _sequences(aligned, sequence)
    for s in chosen:
        k = _check_sequence(aligned, s)
        new_l, new_x, t_changed, a_changed = manipulated_dynamics(model, aligned, s, alpha, part, modes)
        rows.append(_one_output(aligned, k, new_l, new_x, t_changed, a_changed, trajectories,
                                keep_duration=keep_duration))
        names.append(f"{s}_{part}_alpha{alpha:g}")
        on = "all modes" if modes is None else "modes " + ",".join(str(int(m)) for m in np.atleast_1d(modes))
        desc.append(f"exaggerate {'timing+amplitude' if part == 'both' else part} alpha={alpha:g} ({on})"
                    + (", duration kept" if keep_duration and t_changed else ""))
        amp.append(a_changed)
    out = _assemble(aligned, rows, names, chosen, desc, amp, aligned.attrs.get("space", "unknown"))
    out = _warn_timing_extrapolation(model, aligned, chosen, names, alpha, part, modes, out)
    return validate(_with_source_frames(out, trajectories, aligned), "manipulated")


#: how far (in standard deviations of the training sequences' timing) a manipulated timing may lie
#: from the mean before :func:`exaggerate` warns; 4 as the amplitude check of the renderer
TIMING_MAX_SD = 4.0


def _timing_distance(l, mean, sd):
    """Root mean square over the reference intervals of the standardised log-rate deviation."""
    return float(np.sqrt(np.mean(((l - mean) / sd) ** 2)))


def _warn_timing_extrapolation(model, aligned, chosen, names, alpha, part, modes, out):
    """An :class:`ExtrapolationWarning` when a manipulated timing lies beyond what the model saw.

    The distance is the RMS over reference intervals of the log-rate deviation from the mean,
    in units of the training sequences' standard deviation at each interval; a training sequence
    lies at about 1. Above :data:`TIMING_MAX_SD` *and* beyond every training sequence, the
    timing is one the model has never seen (e.g. alpha=10 stretches a 3 s clip to about 36 s).
    """
    if alpha == 1.0 or part not in ("both", "timing"):
        return out
    _, h_all = model._check_same_base(aligned)
    seen = np.array([_log_rate(h) for h in h_all])
    sd = seen.std(axis=0, ddof=1)
    sd = np.maximum(sd, 0.1 * np.median(sd) + 1e-12)  # intervals where every map agrees (ends) carry no scale
    mean = model._mean_log_rate
    limit = max(TIMING_MAX_SD, max(_timing_distance(l, mean, sd) for l in seen))
    for s, name in zip(chosen, names):
        new_l = manipulated_dynamics(model, aligned, s, alpha, part, modes)[0]
        d = _timing_distance(new_l, mean, sd)
        if d > limit:
            n = int(out[D.N_FRAMES].sel({D.SEQUENCE: name}))
            src = int(aligned[D.N_FRAMES].sel({D.SEQUENCE: s}))
            out = warn(ExtrapolationWarning(
                f"sequence {name!r}: its timing lies {d:.1f} SD from the group's mean timing, beyond "
                f"{TIMING_MAX_SD:g} SD and beyond every sequence the model saw (it lasts {n} frames, the "
                f"source {src}): the model has seen no such timing; use a level closer to 1."), out,
                stacklevel=3)
    return out


def mean_dynamics(model, aligned, sequence=None, part="both", trajectories=None, keep_duration=False):
    """The mean dynamics, rendered on one sequence's face (default: the reference).

    The same as ``exaggerate(..., alpha=0)``: mean timing (the group's mean time base, of mean
    duration) and mean amplitude, shown with the frames (or appearance model) of ``sequence``.

    Parameters
    ----------
    model : DynamicsModel
        Fitted on (a dataset with the same time base as) ``aligned``.
    aligned : xarray.Dataset
        ``aligned`` dataset holding the sequence.
    sequence : str, optional
        Whose face shows the mean (default: the reference).
    part : {"both", "timing", "amplitude"}
        Which part of the dynamics is replaced by the mean.
    trajectories : xarray.Dataset, optional
        The original trajectories (so frames and pose come from the source).
    keep_duration : bool
        Keep the sequence's own length when the timing changes.

    Returns
    -------
    xarray.Dataset
        A manipulated dataset of one sequence, as :func:`exaggerate` with ``alpha=0``.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel().fit(aligned)
    >>> out = mean_dynamics(model, aligned, "s4", part="amplitude", trajectories=trajectories)
    >>> out.sizes["frame"] == int(aligned.n_frames.sel(sequence="s4"))  # timing kept
    True
    """
    _check_model(model)
    if sequence is None:
        sequence = str(aligned.attrs.get("reference", "")) or str(aligned[D.SEQUENCE].values[0])
    out = exaggerate(model, aligned, sequence, 0.0, part=part, trajectories=trajectories, keep_duration=keep_duration)
    label = {"both": "timing and amplitude", "timing": "timing", "amplitude": "amplitude"}[part]
    out["manipulation"] = ((D.SEQUENCE,), np.array([f"mean dynamics ({label}) on {sequence}"]))
    return out.assign_coords({D.SEQUENCE: [f"mean_{part}_on_{sequence}"]})


def transfer_timing(aligned, content, timing, trajectories=None):
    """Sequence ``content``'s movement played with sequence ``timing``'s timing.

    The paper's "s7 warped to s2": output frame ``f`` is ``timing``'s frame ``f``; it shows
    ``content`` at the source time ``h_content(h_timing⁻¹(f))``, so the output has ``timing``'s
    length (when both alignments start and end at the corners) and ``content``'s frames and
    audio, warped. The warp is :func:`dynmodel.alignment.common.transfer_timing`'s (through the
    common time base); this function adds the source trajectories and the fields the renderer
    reads (``amplitude_changed`` False: retime the real frames).

    **How much of the timing it carries** is how well the alignment recovers it: the transfer
    *is* the alignment (``benchmarks/bench_transfer.py``, ``dm.align`` defaults). On the 11 GRID
    clips (every ordered pair, a's forced-aligned word boundaries against b's) the boundaries
    land 1.86 frames from b's, against 5.02 for stretching a to b's length: 63 % of the timing
    difference is carried. Where the two speakers' timing differs by more than 3 frames (70
    pairs) it is 71 %, and no pair ends worse than stretching; where it differs by less (40
    pairs), the difference is within the alignment's own error and 45 % of those pairs end a
    little worse (1.59 frames against 1.86 on average). On synthetic families with known warps,
    73 % is carried (83 % with ``dm.align(..., consensus=False)``, which is better there and worse
    on real speech: ``benchmarks/README.md``). Transfer between speakers whose timing differs
    more than the alignment's error.

    Parameters
    ----------
    aligned : xarray.Dataset
    content, timing : str
        Sequence names in ``aligned``.
    trajectories : xarray.Dataset, optional
        Original trajectories (exact source values at the new source times); by default the
        ones stored in ``aligned`` (:func:`source_trajectories`; refuses when there are none).

    Returns
    -------
    xarray.Dataset
        A ``manipulated`` dataset with one sequence, ``<content>_timing_of_<timing>``.

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=4, seed=5)
    >>> out = transfer_timing(aligned, content="s2", timing="s3")
    >>> int(out.n_frames[0]) == int(aligned.n_frames.sel(sequence="s3"))
    True
    """
    from ..alignment.common import transfer_timing as _transfer_on_common_time_base

    _check_sequence(aligned, content, "content")
    _check_sequence(aligned, timing, "timing")
    validate(aligned, "aligned")
    # the warp h_content ∘ h_timing⁻¹ through the common time base is dynmodel.alignment's
    out = _transfer_on_common_time_base(aligned, content=content, timing=timing)
    trajectories = source_trajectories(aligned, trajectories)
    if trajectories is not None:
        n = int(out[D.N_FRAMES].values[0])
        tau = out["time_map"].values[0, :n]
        out["trajectory"][0, :n] = resample(_source_trajectory(trajectories, aligned, content), tau)
    out = out.assign({"amplitude_changed": ((D.SEQUENCE,), np.array([False])),
                      "source_sequence": ((D.SEQUENCE,), np.array([content])),
                      "manipulation": ((D.SEQUENCE,), np.array([f"transfer timing of {timing} onto {content}"]))})
    out["amplitude_changed"].attrs["description"] = "True: render by synthesis from the trajectory; False: retime the real frames at time_map"
    out = out.assign_coords({D.SEQUENCE: [f"{content}_timing_of_{timing}"]})
    out.attrs["reference"] = str(aligned.attrs.get("reference", ""))
    return validate(_with_source_frames(out, trajectories, aligned), "manipulated")
