"""Group clustering: social relevance, spatial confidence and graph connectivity.

References
----------
Mu et al., Section II.A, eqs 1-6; groups are the connected components of the graph whose
edges are the pairs with spatial confidence at least ``a_thres`` (Section II.A.3, Fig. 3).
"""

from __future__ import annotations

from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from .params import SocialParams

__all__ = [
    "social_relevance",
    "spatial_confidence",
    "cluster_groups",
    "ClusterKind",
    "cluster_kinds",
    "canonical_labels",
]


def _as_poses(poses: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(poses, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"poses must have shape (n, 3) of x, y, heading; got {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = int(np.argwhere(~np.isfinite(p))[0, 0])
        raise ValueError(f"poses must be finite; row {bad} is {p[bad].tolist()}")
    return p


def social_relevance(poses: ArrayLike, params: SocialParams | None = None) -> NDArray[np.float64]:
    """Social relevance S_R of every pair, eq 3 (with I^2 folded into ``a``, eq 5).

    Parameters
    ----------
    poses : array_like of shape (n, 3)
        x, y (m) and heading (rad) of each person.

    Returns
    -------
    ndarray of shape (n, n)
        ``(psi(cos thA) + c)(psi(cos thB) + c) / |Delta|^2``; ``inf`` on the diagonal and
        for coincident people.

    Examples
    --------
    Two people 1 m apart facing each other: ``(1 + c)^2 / 1``.

    >>> import numpy as np
    >>> sr = social_relevance(np.array([[0, 0, 0], [1, 0, np.pi]]))
    >>> round(float(sr[0, 1]), 6)
    1.181569
    """
    params = params or SocialParams()
    p = _as_poses(poses)
    delta = p[None, :, :2] - p[:, None, :2]  # delta[i, j] = p_j - p_i
    dist2 = np.einsum("ijk,ijk->ij", delta, delta)
    heading = np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.sqrt(dist2)
        # cos thA for the ordered pair (i, j): i's heading against i->j
        cos_a = np.einsum("ik,ijk->ij", heading, delta) / dist
        psi = np.maximum(np.nan_to_num(cos_a, nan=0.0), 0.0)  # eq 2
        # thB of the pair is j's heading against j->i, i.e. cos_a transposed
        sr = (psi + params.c) * (psi.T + params.c) / dist2
    sr[dist2 == 0] = np.inf
    return sr


def spatial_confidence(poses: ArrayLike, params: SocialParams | None = None) -> NDArray[np.float64]:
    """Spatial confidence matrix H of eq 6, entries eta_ij of eq 5.

    ``eta = 1 - exp(-a * S_R^b)``; symmetric, with ones on the diagonal.

    Parameters
    ----------
    poses : array_like of shape (n, 3)
    params : SocialParams, optional

    Returns
    -------
    ndarray of shape (n, n)
    """
    params = params or SocialParams()
    sr = social_relevance(poses, params)
    with np.errstate(over="ignore"):
        return 1.0 - np.exp(-params.a * np.power(sr, params.b))


def canonical_labels(labels: ArrayLike) -> NDArray[np.int64]:
    """Relabel so groups are numbered 0, 1, ... in order of their first member."""
    lab = np.asarray(labels)
    _, first, inverse = np.unique(lab, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    return order[inverse].astype(np.int64)


def _components(adjacency: NDArray[np.bool_]) -> NDArray[np.int64]:
    n = adjacency.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    _, labels = connected_components(csr_matrix(adjacency), directed=False)
    return canonical_labels(labels)


def cluster_groups(
    poses: ArrayLike,
    params: SocialParams | None = None,
    *,
    threshold: float | None = None,
) -> NDArray[np.int64]:
    """Cluster people into groups, Section II.A.3.

    Edges with ``eta_ij < a_thres`` are cut (the cut set C); the groups are the connected
    components of what remains (scipy.sparse.csgraph, equivalent to the paper's DFS).
    Singletons are groups of one.

    Parameters
    ----------
    poses : array_like of shape (n, 3)
        x, y (m) and heading (rad).
    params : SocialParams, optional
    threshold : float, optional
        Overrides ``params.a_thres``. The comparison is inclusive: ``eta == a_thres`` joins.

    Returns
    -------
    ndarray of shape (n,)
        Integer labels, 0 for the group of person 0, then in order of first member.

    Examples
    --------
    >>> import numpy as np
    >>> cluster_groups(np.array([[0, 0, 0], [1, 0, np.pi], [5, 5, 0]])).tolist()
    [0, 0, 1]
    """
    params = params or SocialParams()
    thr = params.a_thres if threshold is None else float(threshold)
    eta = spatial_confidence(poses, params)
    return _components(eta >= thr)


class ClusterKind(str, Enum):
    """The paper's four kinds of cluster (Section II.A, Fig. 1)."""

    STATIC_INDIVIDUAL = "static individual"
    DYNAMIC_INDIVIDUAL = "dynamic individual"
    STATIC_GROUP = "static group"
    DYNAMIC_GROUP = "dynamic group"


def cluster_kinds(
    labels: ArrayLike, velocities: ArrayLike, params: SocialParams | None = None
) -> dict[int, ClusterKind]:
    """Kind of each cluster from its size and its members' mean speed.

    A cluster is dynamic when its members' mean speed is at least ``params.static_speed``.

    Parameters
    ----------
    labels : array_like of shape (n,)
    velocities : array_like of shape (n, 2)
        m/s.

    Returns
    -------
    dict
        label -> ClusterKind.
    """
    params = params or SocialParams()
    lab = np.asarray(labels)
    v = np.asarray(velocities, dtype=float).reshape(-1, 2)
    if len(v) != len(lab):
        raise ValueError(f"velocities has {len(v)} rows for {len(lab)} labels")
    speed = np.hypot(v[:, 0], v[:, 1])
    out: dict[int, ClusterKind] = {}
    for g in np.unique(lab):
        members = lab == g
        moving = speed[members].mean() >= params.static_speed
        single = members.sum() == 1
        if single:
            out[int(g)] = ClusterKind.DYNAMIC_INDIVIDUAL if moving else ClusterKind.STATIC_INDIVIDUAL
        else:
            out[int(g)] = ClusterKind.DYNAMIC_GROUP if moving else ClusterKind.STATIC_GROUP
    return out
