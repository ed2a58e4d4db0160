"""Retiming real frames: a video shown at fractional source times, by optical-flow interpolation.

When only the timing of a sequence changes, the most realistic stimulus is the speaker's own
frames shown at new times. A time map asks for source times between frames; the picture at
``i + a`` (``0 < a < 1``) is made from the dense optical flow between frames ``i`` and ``i + 1``
(OpenCV's DIS by default, Farnebäck as an alternative) by warping ONE real frame part of the way
along its flow (Lanczos resampling): frame ``i`` by ``a`` of the forward flow when ``a < 0.5``,
frame ``i + 1`` by ``1 - a`` of the backward flow otherwise (``blend="nearer"``, the default).
A blend of the two warped neighbours (``blend="linear"``, weights ``1 - a`` and ``a``, the textbook
interpolation) is smoother where the flow cannot explain a change (a lighting change, teeth
appearing) but blurred wherever the two are misregistered by a pixel: on the moving 1080p head of
``tests/data/obama2s.mp4`` its frames at ``a = 0.5`` keep only ~0.7 of the source's variance of
the Laplacian inside the face, the nearer frame's warp 0.93-1.0 (``benchmarks/bench_render.py``).
A stimulus must not let raters judge blur, so the default shows a real frame, moved. At integer
times the source frame comes back unchanged. The flow of each source frame pair is computed once
and cached, so a slow-down that visits a pair many times pays for it once.

Examples
--------
>>> import numpy as np
>>> from dynmodel.rendering.retime import retime_frames
>>> frames = np.zeros((3, 32, 32, 3), np.uint8)
>>> frames[:, 10:20] = np.array([0, 120, 240])[:, None, None, None]  # a band brightening
>>> out = retime_frames(frames, [0.0, 0.5, 1.0, 2.0])
>>> out.shape, int(out[1, 15, 15, 0]), bool((out[2] == frames[1]).all())
((4, 32, 32, 3), 120, True)
>>> int(retime_frames(frames, [0.5], blend="linear")[0, 15, 15, 0])   # a cross-fade of the two
60
"""

from __future__ import annotations

import cv2
import numpy as np

from .._validation import check_option

__all__ = ["FrameInterpolator", "retime_frames"]

_METHODS = ("dis", "farneback")
BLENDS = ("nearer", "linear")
_DIS_PRESETS = {"ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
                "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
                "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM}


class FrameInterpolator:
    """Frames of one video at any fractional time in ``[0, n_frames - 1]``.

    Parameters
    ----------
    frames : ndarray, uint8, (frame, height, width, 3)
        The source frames (RGB).
    method : {'dis', 'farneback'}
        Dense optical flow: OpenCV's DIS (Kroeger et al. 2016) or Farnebäck (2003).
    preset : {'ultrafast', 'fast', 'medium'}
        DIS quality preset (ignored by Farnebäck). ``'fast'`` is as good as ``'medium'`` on the
        GRID clips' held-out frames and 3.5 times faster (``benchmarks/bench_render.py``).
    blend : {'nearer', 'linear'}
        Between two frames: warp only the nearer one along the flow (sharp; the default), or
        blend both warped neighbours with weights ``1 - a`` and ``a`` (see the module docstring).

    Attributes
    ----------
    n_flows_ : int
        Number of frame pairs whose flow has been computed so far (each once).

    Examples
    --------
    >>> import numpy as np
    >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
    >>> for k in range(3):
    ...     frames[k, 12:20, 4 + 8 * k:12 + 8 * k] = 255  # a square moving 8 pixels a frame
    >>> interpolator = FrameInterpolator(frames)
    >>> halfway = interpolator.frame_at(0.5)
    >>> halfway.shape, interpolator.n_flows_
    ((32, 32, 3), 1)
    """

    def __init__(self, frames: np.ndarray, method: str = "dis", preset: str = "fast", blend: str = "nearer"):
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise ValueError("Invalid value for 'frames': expected uint8 (frame, height, width, 3), "
                             f"got {frames.dtype} {frames.shape}.")
        if len(frames) == 0:
            raise ValueError("Invalid value for 'frames': no frames.")
        check_option("method", method, _METHODS)
        check_option("preset", preset, _DIS_PRESETS)
        check_option("blend", blend, BLENDS)
        self.frames = frames
        self.blend = blend
        self.method = method
        self.preset = preset
        self._gray = None
        self._flows: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._dis = None
        h, w = frames.shape[1:3]
        self._grid_x, self._grid_y = np.meshgrid(np.arange(w, dtype=np.float32),
                                                 np.arange(h, dtype=np.float32))
        self.n_flows_ = 0

    def __len__(self) -> int:
        return len(self.frames)

    def _flow(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self.method == "dis":
            if self._dis is None:
                self._dis = cv2.DISOpticalFlow_create(_DIS_PRESETS[self.preset])
            return self._dis.calc(a, b, None)
        return cv2.calcOpticalFlowFarneback(a, b, None, pyr_scale=0.5, levels=3, winsize=15,
                                            iterations=3, poly_n=5, poly_sigma=1.2, flags=0)

    def flows(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Forward (frame i → i+1) and backward (i+1 → i) flow, computed once and cached.

        Parameters
        ----------
        i : int
            The first frame of the pair (``0 <= i < n_frames - 1``).

        Returns
        -------
        forward, backward : numpy.ndarray
            ``(height, width, 2)`` float32 displacements in pixels (x, y).

        Examples
        --------
        >>> import numpy as np
        >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
        >>> for k in range(3):
        ...     frames[k, 12:20, 4 + 8 * k:12 + 8 * k] = 255  # a square moving 8 pixels a frame
        >>> forward, backward = FrameInterpolator(frames).flows(0)
        >>> forward.shape, forward.dtype
        ((32, 32, 2), dtype('float32'))
        """
        if i not in self._flows:
            if self._gray is None:
                self._gray = [None] * len(self.frames)
            for j in (i, i + 1):
                if self._gray[j] is None:
                    self._gray[j] = cv2.cvtColor(self.frames[j], cv2.COLOR_RGB2GRAY)
            g0, g1 = self._gray[i], self._gray[i + 1]
            self._flows[i] = (self._flow(g0, g1), self._flow(g1, g0))
            self.n_flows_ += 1
        return self._flows[i]

    def _warp(self, img: np.ndarray, flow: np.ndarray, s: float) -> np.ndarray:
        map_x = self._grid_x - s * flow[..., 0]
        map_y = self._grid_y - s * flow[..., 1]
        return cv2.remap(img, map_x, map_y, interpolation=cv2.INTER_LANCZOS4,
                         borderMode=cv2.BORDER_REPLICATE)

    def sampling_at(self, t: float):
        """Where the picture at ``t`` comes from: ``(j, map_x, map_y)`` with ``frame_at(t)`` equal to
        the source frame ``j`` remapped (Lanczos, border replicated) by the maps, or ``None``.

        ``None`` for ``blend='linear'`` (two frames, no single map). The maps let a later warp
        (:func:`dynmodel.rendering.realframe.warp_frame`) compose its own with this one and resample
        the real frame once instead of twice.

        Parameters
        ----------
        t : float
            Source time in frames.

        Returns
        -------
        tuple or None
            ``(j, map_x, map_y)``: source frame index and ``(height, width)`` float32 maps (the
            identity at whole times).

        Examples
        --------
        >>> import numpy as np
        >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
        >>> for k in range(3):
        ...     frames[k, 12:20, 4 + 8 * k:12 + 8 * k] = 255  # a square moving 8 pixels a frame
        >>> interpolator = FrameInterpolator(frames)
        >>> j, map_x, map_y = interpolator.sampling_at(1.75)   # frame 2, moved back a quarter
        >>> j, map_x.shape
        (2, (32, 32))
        """
        if self.blend != "nearer":
            return None
        if not np.isfinite(t):
            raise ValueError(f"Invalid value for 't': must be finite, got {t!r}.")
        t = min(max(float(t), 0.0), len(self.frames) - 1.0)
        i = int(np.floor(t))
        a = t - i
        if a < 1e-6 or i == len(self.frames) - 1:
            return i, self._grid_x, self._grid_y
        if a > 1 - 1e-6:
            return i + 1, self._grid_x, self._grid_y
        fwd, bwd = self.flows(i)
        if a < 0.5:
            return i, self._grid_x - a * fwd[..., 0], self._grid_y - a * fwd[..., 1]
        return i + 1, self._grid_x - (1.0 - a) * bwd[..., 0], self._grid_y - (1.0 - a) * bwd[..., 1]

    def frame_at(self, t: float) -> np.ndarray:
        """The picture at source time ``t`` (fractional frames, clipped to the video).

        Between two frames, the nearer one is warped part of the way along its flow (or, with
        ``blend='linear'``, both are and the two are blended).

        Parameters
        ----------
        t : float
            Source time in frames; whole numbers give the source frames themselves.

        Returns
        -------
        numpy.ndarray
            ``(height, width, 3)`` uint8 frame.

        Examples
        --------
        >>> import numpy as np
        >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
        >>> for k in range(3):
        ...     frames[k, 12:20, 4 + 8 * k:12 + 8 * k] = 255  # a square moving 8 pixels a frame
        >>> interpolator = FrameInterpolator(frames)
        >>> bool((interpolator.frame_at(1.0) == frames[1]).all()), interpolator.frame_at(1.5).dtype
        (True, dtype('uint8'))
        """
        if not np.isfinite(t):
            raise ValueError(f"Invalid value for 't': must be finite, got {t!r}.")
        t = min(max(float(t), 0.0), len(self.frames) - 1.0)
        i = int(np.floor(t))
        a = t - i
        if a < 1e-6 or i == len(self.frames) - 1:
            return self.frames[i].copy()
        if a > 1 - 1e-6:
            return self.frames[i + 1].copy()
        fwd, bwd = self.flows(i)
        if self.blend == "nearer":  # one real frame, moved: as sharp as the source
            if a < 0.5:
                return self._warp(self.frames[i], fwd, a)
            return self._warp(self.frames[i + 1], bwd, 1.0 - a)
        w0 = self._warp(self.frames[i], fwd, a)
        w1 = self._warp(self.frames[i + 1], bwd, 1.0 - a)
        return cv2.addWeighted(w0, 1.0 - a, w1, a, 0.0)


def retime_frames(frames, source_times, method: str = "dis", preset: str = "fast",
                  interpolator: FrameInterpolator | None = None, blend: str = "nearer") -> np.ndarray:
    """Render a video at fractional source times by optical-flow frame interpolation.

    Parameters
    ----------
    frames : ndarray, uint8, (frame, height, width, 3)
        Source frames.
    source_times : array (frame,)
        Source time of every output frame, in fractional source frames (a time map row);
        NaN padding at the end is dropped. Times outside the video are clipped to it.
    method, preset : str
        See :class:`FrameInterpolator`.
    interpolator : FrameInterpolator, optional
        Reuse one (and its flow cache) across several time maps of the same source.
    blend : {'nearer', 'linear'}
        See :class:`FrameInterpolator` (ignored when ``interpolator`` is given).

    Returns
    -------
    ndarray, uint8, (frame, height, width, 3)

    Examples
    --------
    >>> import numpy as np
    >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
    >>> for k in range(3):
    ...     frames[k, 12:20, 4 + 8 * k:12 + 8 * k] = 255  # a square moving 8 pixels a frame
    >>> out = retime_frames(frames, [0.0, 0.5, 1.0, 1.5, 2.0])  # twice as slow
    >>> out.shape
    (5, 32, 32, 3)
    """
    times = np.asarray(source_times, dtype=float).ravel()
    finite = np.isfinite(times)
    n = int(np.flatnonzero(finite)[-1]) + 1 if finite.any() else 0
    if n == 0:
        raise ValueError("Invalid value for 'source_times': no finite times.")
    if not finite[:n].all():
        raise ValueError("Invalid value for 'source_times': NaN is allowed only as padding at the end.")
    interp = interpolator if interpolator is not None else FrameInterpolator(frames, method, preset, blend)
    return np.stack([interp.frame_at(t) for t in times[:n]])
