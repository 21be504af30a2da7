"""Walking groups from tracks: coherent motion over a short window of recent positions.

Two pedestrians walk together when, over the last ``window`` seconds, they kept close to
each other at nearly the same velocity (same heading, same speed). For a pair seen
together in K recent frames (all within the window, the current frame included),

    m_ij = exp(-mean_k |p_i - p_j|^2 / (2 sigma_d^2) - mean_k |v_i - v_j|^2 / (2 sigma_v^2))

the coherent-motion score of :func:`ompl_social.model.grouping.motion_coherence` with the
squared distance and squared velocity difference averaged over the window instead of
taken from one frame, with the same scales (``SocialParams.motion_distance``,
``motion_speed``). As in the motion-aware rule the paper's eta, weighted by
``motion_heading_weight``, is or-ed in (from the current frame), and the pair is together
when the result reaches ``a_thres``. A stranger overtaking, or two people crossing, are
close at one instant only, so their window means are large and they stay apart; two
friends who drift apart for a moment keep their mean.

References
----------
Ge, Collins & Ruback, "Vision-based analysis of small groups in pedestrian crowds",
IEEE TPAMI 34(5), 2012 (proximity and velocity similarity accumulated along trajectories);
Yamaguchi, Berg, Ortiz & Berg, "Who are you with and where are you going?", CVPR 2011
(pairwise trajectory features: distance, speed and direction differences over time);
Solera, Calderara & Cucchiara, IEEE TPAMI 38(5), 2016.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Hashable, Sequence

import numpy as np
from numpy.typing import NDArray

from ompl_social.model.grouping import _pair_radius, _pair_scores
from ompl_social.model.neighbours import pairs_within
from ompl_social.model.params import SocialParams

__all__ = ["TrackWindow"]


class TrackWindow:
    """The last ``window`` seconds of every person's position and velocity.

    Parameters
    ----------
    window : float
        Seconds of history kept, 2.0 by default: about two walking strides (a stride lasts
        about 1.1 s at 1.3 m/s) and the time two passing strangers stay within a metre of
        each other at a relative speed of 1 m/s.

    Examples
    --------
    Two walkers abreast 1 m apart, and a third who overtakes them at twice their speed:
    in the last frame the overtaker is level with the second walker, 1 m away, yet over
    the window they stay apart.

    >>> import numpy as np
    >>> tw = TrackWindow()
    >>> for k in range(6):
    ...     t = 0.4 * k
    ...     poses = np.array([[t, 0.0, 0.0], [t, 1.0, 0.0], [2 * t - 2.0, 2.0, 0.0]])
    ...     vel = np.array([[1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    ...     pairs = tw.update(["a", "b", "c"], poses, vel, t)
    >>> pairs.tolist()
    [[0, 1]]
    """

    def __init__(self, window: float = 2.0) -> None:
        if isinstance(window, bool) or not (isinstance(window, (int, float))
                                            and math.isfinite(window) and window > 0):
            raise ValueError(f"window must be a positive number of seconds, got {window!r}")
        self.window = float(window)
        self._index: dict[Hashable, int] = {}
        # per frame: time, sorted track indices, positions and velocities in that order
        self._frames: deque[tuple[float, NDArray[np.int64], NDArray[np.float64]]] = deque()

    def _track_indices(self, ids: Sequence[Hashable]) -> NDArray[np.int64]:
        for pid in ids:
            if pid not in self._index:
                self._index[pid] = len(self._index)
        return np.array([self._index[pid] for pid in ids], dtype=np.int64)

    def update(self, ids: Sequence[Hashable], poses: NDArray[np.float64],
               velocities: NDArray[np.float64], t: float,
               params: SocialParams | None = None) -> NDArray[np.int64]:
        """Add a frame; return the pairs (rows of this frame) of walkers moving together.

        Only people at ``params.static_speed`` or faster now are considered; see the module
        docstring for the score.

        Returns
        -------
        ndarray of shape (k, 2)
            Row indices (i < j) into this frame's arrays.
        """
        params = params or SocialParams()
        idx = self._track_indices(ids)
        order = np.argsort(idx)
        data = np.hstack([poses[:, :2], velocities])[order]
        self._frames.append((float(t), idx[order], data))
        while self._frames and self._frames[0][0] < t - self.window - 1e-9:
            self._frames.popleft()
        walking = np.flatnonzero(np.hypot(velocities[:, 0], velocities[:, 1])
                                 >= params.static_speed)
        if len(walking) < 2:
            return np.zeros((0, 2), dtype=np.int64)
        # candidates: walkers now closer than twice the distance at which a one-frame
        # score can still reach a_thres (a pair drifting apart keeps its window mean)
        radius = 2.0 * _pair_radius(params, params.a_thres, "motion")
        kept = [np.zeros((0, 2), dtype=np.int64)]
        for local in pairs_within(poses[walking, :2], radius, what="walkers"):
            pairs = walking[local]
            eta = _pair_scores(poses, None, params, "paper", pairs)
            d2, dv2 = self._window_means(idx[pairs[:, 0]], idx[pairs[:, 1]])
            m = np.exp(-d2 / (2 * params.motion_distance**2)
                       - dv2 / (2 * params.motion_speed**2))
            score = 1.0 - (1.0 - params.motion_heading_weight * eta) * (1.0 - m)
            kept.append(np.sort(pairs[score >= params.a_thres], axis=1))
        keep: NDArray[np.int64] = np.concatenate(kept)
        return keep

    def _window_means(self, a: NDArray[np.int64], b: NDArray[np.int64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean squared distance and squared velocity difference of each pair (a_k, b_k)
        over the frames of the window in which both were seen."""
        sum_d2 = np.zeros(len(a))
        sum_dv2 = np.zeros(len(a))
        count = np.zeros(len(a))
        for _, tracks, data in self._frames:
            ia = np.searchsorted(tracks, a)
            ib = np.searchsorted(tracks, b)
            ia_c = np.minimum(ia, len(tracks) - 1)
            ib_c = np.minimum(ib, len(tracks) - 1)
            seen = (tracks[ia_c] == a) & (tracks[ib_c] == b)
            diff = data[ib_c] - data[ia_c]
            sum_d2 += np.where(seen, diff[:, 0] ** 2 + diff[:, 1] ** 2, 0.0)
            sum_dv2 += np.where(seen, diff[:, 2] ** 2 + diff[:, 3] ** 2, 0.0)
            count += seen
        count = np.maximum(count, 1.0)  # the current frame always holds both
        return sum_d2 / count, sum_dv2 / count
