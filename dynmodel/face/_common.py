"""Plumbing shared by the face models: frames out of datasets, trajectories back, checks."""

from __future__ import annotations

import numpy as np
import xarray as xr
from sklearn.utils.validation import check_is_fitted

from .. import _dims as D
from .._validation import check_int, check_range
from ..datasets import frame_rates, landmarks_dataset, trajectories_dataset
from ..exceptions import NotFittedError
from ..io.models import provenance
from .procrustes import POSE_NAMES

__all__ = ["NotFittedError", "provenance"]


def check_fitted(model) -> None:
    """scikit-learn's check: a ``NotFittedError`` unless ``fit`` has set the model's ``*_`` attributes."""
    check_is_fitted(model, msg=f"This {type(model).__name__} is not fitted yet: call 'fit' before using it.")


def check_mode_params(model) -> None:
    """``n_modes`` (None or an integer >= 1, never a bool) and ``variance`` (in (0, 1]), checked
    at the start of ``fit`` before any work is done (the same rules as ``DynamicsModel``)."""
    if model.n_modes is not None:
        check_int("n_modes", model.n_modes, low=1)
    check_range("variance", model.variance, low=0, high=1, low_inclusive=False)


def check_landmarks_ds(ds, what: str = "landmarks") -> None:
    if not isinstance(ds, xr.Dataset) or "landmarks" not in ds:
        raise TypeError(f"{what!r} must be a landmarks dataset (xarray.Dataset with a 'landmarks' "
                        f"variable), got {type(ds).__name__}.")


def xy(ds: xr.Dataset) -> np.ndarray:
    """``(sequence, frame, landmark, 2)`` x, y coordinates (a z axis, if any, is dropped)."""
    return np.asarray(ds["landmarks"].sel({D.AXIS: ["x", "y"]}).values, dtype=np.float64)


def valid_mask(ds: xr.Dataset) -> np.ndarray:
    """``(sequence, frame)`` True where every x, y coordinate is finite and the frame is real."""
    coords = xy(ds)
    ok = np.isfinite(coords).all(axis=(2, 3))
    if D.VALID in ds:
        ok &= np.asarray(ds[D.VALID].values, dtype=bool)
    n = np.asarray(ds[D.N_FRAMES].values)
    ok &= np.arange(ok.shape[1])[None, :] < n[:, None]
    return ok


def valid_shapes(ds: xr.Dataset) -> np.ndarray:
    """Every valid frame's x, y shape, ``(n, landmark, 2)``; a clear error if there are too few."""
    shapes = xy(ds)[valid_mask(ds)]
    if len(shapes) < 2:
        raise ValueError(f"Invalid value for 'landmarks': at least 2 frames with every landmark present "
                         f"are needed to fit a model, got {len(shapes)}.")
    return shapes


def check_landmark_names(seen: list[str], ds: xr.Dataset) -> None:
    names = [str(n) for n in ds[D.LANDMARK_NAME].values] if D.LANDMARK_NAME in ds.coords else None
    if names is None or len(names) != len(seen) or names != list(seen):
        got = "no landmark names" if names is None else f"{len(names)} landmarks"
        raise ValueError(
            f"landmark coordinates differ from those seen in fit: the model has {len(seen)} "
            f"landmarks ({seen[:3]}...), the data have {got}"
            + (f" ({names[:3]}...)" if names else "") + "."
        )


def sequence_labels(ds: xr.Dataset) -> dict:
    out = {}
    for key in (D.SPEAKER, D.UTTERANCE, D.SOURCE):
        out[key] = [str(v) for v in ds[key].values] if key in ds.coords else None
    return out


def to_trajectories(ds: xr.Dataset, params: np.ndarray, ok: np.ndarray, space: str,
                    pose: np.ndarray | None = None, attrs: dict | None = None) -> xr.Dataset:
    """Trajectories dataset from ``params (sequence, frame, mode)``; NaN where not ``ok``."""
    params = np.where(ok[..., None], params, np.nan)
    n = np.asarray(ds[D.N_FRAMES].values)
    names = [str(s) for s in ds[D.SEQUENCE].values]
    seqs = {name: params[k, : n[k]] for k, name in enumerate(names)}
    labels = sequence_labels(ds)
    out = trajectories_dataset(seqs, fps=frame_rates(ds), space=space,
                               speakers=labels[D.SPEAKER], utterances=labels[D.UTTERANCE],
                               sources=labels[D.SOURCE], attrs=attrs)
    if pose is not None:
        pose = np.where(ok[..., None], pose, np.nan)[:, : out.sizes[D.FRAME]]
        for k, name in enumerate(POSE_NAMES):
            out[name] = ((D.SEQUENCE, D.FRAME), pose[..., k])
        out["scale"].attrs["description"] = "pose: model frame to image pixels, image = scale R(rotation) x + translation"
    return out


def trajectory_arrays(traj: xr.Dataset, n_modes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(params, ok, pose)`` arrays from a trajectories dataset; checks the number of modes."""
    if not isinstance(traj, xr.Dataset) or "trajectory" not in traj:
        raise TypeError(f"'trajectories' must be a trajectories dataset with a 'trajectory' variable, "
                        f"got {type(traj).__name__}.")
    params = np.asarray(traj["trajectory"].transpose(D.SEQUENCE, D.FRAME, D.MODE).values, dtype=np.float64)
    if params.shape[2] > n_modes:
        raise ValueError(f"Invalid value for 'trajectories': the model has {n_modes} modes, got {params.shape[2]}.")
    if params.shape[2] < n_modes:  # the missing (last) modes are at their mean, 0
        params = np.concatenate([params, np.zeros((*params.shape[:2], n_modes - params.shape[2]))], axis=2)
    ok = np.isfinite(params).all(axis=2)
    pose = None
    if all(name in traj for name in POSE_NAMES):
        pose = np.stack([np.asarray(traj[name].values, dtype=np.float64) for name in POSE_NAMES], axis=-1)
        ok &= np.isfinite(pose).all(axis=2)
    return params, ok, pose


def to_landmarks(traj: xr.Dataset, shapes: np.ndarray, ok: np.ndarray, names, regions, scheme: str,
                 attrs: dict | None = None) -> xr.Dataset:
    shapes = np.where(ok[..., None, None], shapes, np.nan)
    n = np.asarray(traj[D.N_FRAMES].values)
    seqs = {str(s): shapes[k, : n[k]] for k, s in enumerate(traj[D.SEQUENCE].values)}
    labels = sequence_labels(traj)
    return landmarks_dataset(seqs, fps=frame_rates(traj), scheme=scheme,
                             landmark_names=list(names), regions=list(regions),
                             speakers=labels[D.SPEAKER], utterances=labels[D.UTTERANCE],
                             sources=labels[D.SOURCE], attrs=attrs)


def pick_modes(explained_variance: np.ndarray, variance, n_modes) -> int:
    """Number of modes: ``n_modes`` if given, else the fewest whose variance fraction >= ``variance``."""
    available = int((explained_variance > explained_variance[0] * 1e-12).sum()) if explained_variance.size else 0
    if available == 0:
        raise ValueError("the data have no variation (every frame is the same): nothing to model.")
    if n_modes is not None:
        n_modes = check_int("n_modes", n_modes, low=1)  # True is refused, as by DynamicsModel
        if n_modes > available:
            raise ValueError(f"Invalid value for 'n_modes': the data support at most {available} modes, got {n_modes}.")
        return int(n_modes)
    variance = check_range("variance", variance, low=0, high=1, low_inclusive=False)
    ratio = np.cumsum(explained_variance[:available]) / explained_variance.sum()
    return int(min(np.searchsorted(ratio, variance - 1e-12) + 1, available))


def pca(residuals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(components (k, d), variances (k,))`` of rows already centred (no centring here).

    Uses the eigen-decomposition of the smaller Gram matrix, so that wide data (textures of
    tens of thousands of values, a few hundred frames) stay cheap.
    """
    n, d = residuals.shape
    denom = max(n - 1, 1)
    if n < d:
        gram = residuals @ residuals.T
        w, v = np.linalg.eigh(gram)
        order = np.argsort(w)[::-1]
        w, v = np.clip(w[order], 0, None), v[:, order]
        keep = w > w[0] * 1e-12 if w[0] > 0 else np.zeros_like(w, bool)
        comps = (v[:, keep].T @ residuals) / np.sqrt(w[keep])[:, None]
        return comps, w[keep] / denom
    _, s, vt = np.linalg.svd(residuals, full_matrices=False)
    keep = s > s[0] * 1e-6 if s[0] > 0 else np.zeros_like(s, bool)
    return vt[keep], s[keep] ** 2 / denom
