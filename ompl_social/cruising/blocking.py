"""Whose space seals a goal off: the cruise's diagnosis when no path is found.

In a corridor or a doorway a group can stand so that the only way on passes between its
members. Its gaze space S_SGS (eqs 17-19) and its members' personal discs are forbidden
sets of the planning scene (Section II.C.2, :mod:`ompl_social.planning.planning_scene`), so no
planner may cut through; a failed plan alone does not say whether the goal is walled off,
sealed by a group (which may leave), or merely not found in the time budget.

:class:`Reachability` answers on a grid of cell size ``res`` over the map, from the same
forbidden sets the planner uses (:func:`ompl_social.planning.planning_scene.free_space`):

* **sealed** (start and goal in different components of an *over*-approximation of the
  free space: a cell counts as free when the clearance at its centre is above
  ``-HALF_DIAGONAL * res``, which every cell holding a free point satisfies, the clearance
  being 1-Lipschitz). This is a proof that no path exists at all, whatever the planner;
* **opened by group k** (start and goal in one component of an *under*-approximation,
  cells whose centre is free, once group k's gaze space and personal discs are left out):
  a path exists but passes through k's space.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ompl_social.arrays import FloatArray
from ompl_social.scene.analysis import SceneAnalysis

__all__ = ["Reachability"]

#: 8-connectivity of grid cells.
_EIGHT = np.ones((3, 3), dtype=bool)
#: At most this many grid cells (the cell size grows on large maps).
MAX_CELLS = 250_000
#: Half-diagonal of a unit cell, rounded up (as ``planning.validity.HALF_DIAGONAL``): a
#: cell of size h lies within ``HALF_DIAGONAL * h`` of its centre.
HALF_DIAGONAL = 0.7072


@dataclass
class Reachability:
    """Connectivity of a planning query's free space, with and without each group.

    Parameters
    ----------
    analysis : SceneAnalysis
        The perception the planner was given (gaze spaces possibly relaxed,
        :func:`~ompl_social.cruising.path_planner.relax_gaze`).
    target : int
        Group label whose gaze space is open (its OOPs lie on its circle).
    start : array_like of shape (2,)
        The robot's position.
    res : float
        Grid cell size, m (larger on maps of more than :data:`MAX_CELLS` cells).
    """

    analysis: SceneAnalysis
    target: int
    start: ArrayLike
    res: float = 0.05
    _static: FloatArray = field(init=False, repr=False)
    _groups: dict[int, FloatArray] = field(init=False, repr=False)
    _components: dict[tuple[bool, int | None], NDArray[np.int32]] = field(
        init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        # importing the planning package loads OMPL: only when a diagnosis is made
        from ompl_social.planning.free_space import clearance_points
        from ompl_social.planning.planning_scene import free_space

        an = self.analysis
        sc = an.scenario
        x0, y0, x1, y1 = (float(v) for v in sc.bounds)
        self.res = max(self.res, float(np.sqrt((x1 - x0) * (y1 - y0) / MAX_CELLS)))
        h = self.res
        self.nx, self.ny = max(1, int(np.ceil((x1 - x0) / h))), max(1, int(np.ceil((y1 - y0) / h)))
        self.origin = np.array([x0, y0])
        gx, gy = np.meshgrid(x0 + h * (np.arange(self.nx) + 0.5),
                             y0 + h * (np.arange(self.ny) + 0.5))
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        n = len(an.poses)
        ids = tuple(sc.ids) if len(sc.ids) == n else tuple(f"person {i}" for i in range(n))
        gaze = tuple((float(g.centre[0]), float(g.centre[1]), float(g.radius), int(g.group))
                     for g in an.gaze_spaces)
        fs = free_space((x0, y0, x1, y1), float(sc.robot.radius), tuple(sc.obstacles),
                        np.asarray(an.poses[:, :2], dtype=float), ids, gaze, an.params,
                        self.target, clear_res=max(h, 0.1))
        owner = _disc_owners(fs.disc_labels, ids, an.labels)
        static = tuple(d for d, g in zip(fs.discs, owner, strict=True) if g is None)
        # polygons exact near their boxes (a lower bound above 2 h elsewhere: same cells)
        self._static = clearance_points(fs.bounds, fs.robot_radius, static, fs.polygons, pts,
                                        exact=False, pad=2 * h).reshape(self.ny, self.nx)
        self._groups = {}
        for g in sorted({g for g in owner if g is not None}):
            d = np.array([d for d, o in zip(fs.discs, owner, strict=True) if o == g])
            dist = np.hypot(pts[:, None, 0] - d[None, :, 0], pts[:, None, 1] - d[None, :, 1])
            self._groups[g] = (dist - d[None, :, 2]).min(axis=1).reshape(self.ny, self.nx)

    # -- queries ------------------------------------------------------------------------

    def sealed(self, goal: ArrayLike) -> bool:
        """Whether no path at all joins the start to ``goal`` (a proof, not a sample)."""
        return not self._joined(goal, lenient=True, without=None)

    def opened_by(self, goal: ArrayLike) -> tuple[int, ...]:
        """Groups (labels, not the target) each of whose spaces alone seals ``goal`` off:
        leaving that group out joins start and goal. Empty when the goal is not sealed, or
        only obstacles (or several groups together) seal it."""
        if not self.sealed(goal):
            return ()
        return tuple(g for g in self._groups if g != self.target
                     and self._joined(goal, lenient=False, without=g))

    def blockers(self, goals: list[FloatArray]) -> tuple[int, ...]:
        """Groups that seal every one of ``goals`` that any group seals, when each goal is
        sealed (nothing else reachable); empty when some goal is not sealed or none is
        sealed by a group (walled off)."""
        found: list[int] = []
        for goal in goals:
            if not self.sealed(goal):
                return ()
            found.extend(g for g in self.opened_by(goal) if g not in found)
        return tuple(found)

    # -- the grid -----------------------------------------------------------------------

    def _free(self, lenient: bool, without: int | None) -> NDArray[np.bool_]:
        tol = -HALF_DIAGONAL * self.res if lenient else 0.0
        free = self._static >= tol
        for g, c in self._groups.items():
            if g != without:
                free &= c >= tol
        return free

    def _labels(self, lenient: bool, without: int | None) -> NDArray[np.int32]:
        key = (lenient, without)
        if key not in self._components:
            lab, _ = ndimage.label(self._free(lenient, without), structure=_EIGHT)
            self._components[key] = np.asarray(lab, dtype=np.int32)
        return self._components[key]

    def _near(self, lab: NDArray[np.int32], xy: ArrayLike, reach: float) -> set[int]:
        """Component labels of the free cells within ``reach`` (m) of ``xy``."""
        p = (np.asarray(xy, dtype=float).reshape(2) - self.origin) / self.res - 0.5
        k = int(np.ceil(reach / self.res))
        i0, j0 = int(round(p[1])), int(round(p[0]))
        rows = slice(max(i0 - k, 0), min(i0 + k + 1, self.ny))
        cols = slice(max(j0 - k, 0), min(j0 + k + 1, self.nx))
        ii, jj = np.mgrid[rows, cols]
        near = np.hypot(ii - p[1], jj - p[0]) * self.res <= reach
        vals = lab[rows, cols][near]
        return set(vals[vals > 0].tolist())

    def _joined(self, goal: ArrayLike, lenient: bool, without: int | None) -> bool:
        lab = self._labels(lenient, without)
        # the cell holding a point (lenient), or free cells next to it (strict); the start
        # may be a little inside a forbidden margin (the planner steps out first)
        reach = self.res if lenient else 2.0 * self.res
        start = self._near(lab, self.start, max(reach, 0.25))
        return bool(start & self._near(lab, goal, reach))


def _disc_owners(labels: tuple[str, ...], ids: tuple[str, ...], groups: ArrayLike
                 ) -> list[int | None]:
    """Group label owning each forbidden disc (its gaze space, its members' personal
    discs), None for obstacles; from the labels of
    :func:`~ompl_social.planning.planning_scene.free_space`."""
    person_group = {pid: int(g) for pid, g in zip(ids, np.asarray(groups).tolist(), strict=True)}
    out: list[int | None] = []
    for lab in labels:
        if lab.startswith("gaze space of G"):
            out.append(int(lab.removeprefix("gaze space of G")) - 1)
        elif lab.startswith("personal disc of "):
            out.append(person_group.get(lab.removeprefix("personal disc of ")))
        else:
            out.append(None)
    return out
