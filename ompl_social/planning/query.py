"""VMD-RRT* on OMPL: planning scene, validity checking, planners and the ``plan`` query.

References
----------
Mu et al., Section II.C.2 (Algorithm 1, eqs 20-24). The free space is the map minus the
obstacles' reactive boundaries B_k, the social gaze spaces S_SGS and each person's
personal disc, all grown by the robot radius (DESIGN.md section 5). The target group's own
gaze space is *not* grown and is open (radius R_k - ``gaze_tol``), so its OOP, which lies
on the gaze circle, is reachable; the goal region is the disc of radius ``goal_radius``
around the OOP.

OMPL glue (DESIGN.md section 5, measured with the OMPL 2.0.1 nanobind bindings):

* Python overrides of ``setup``/``setProblemDefinition``/``solve`` on a subclass of
  ``og.InformedRRTstar`` never reach C++ (probed: none is called by ``SimpleSetup`` or
  ``ompl.tools.Benchmark``), but those of an ``ob.Planner`` subclass do. So
  :class:`VMDRRTstar` is an ``ob.Planner`` that runs an inner ``og.InformedRRTstar`` (or
  ``og.RRTstar``) on a clone of its problem definition carrying the
  :class:`~ompl_social.objectives.vmd.VMDObjective`, and hands the solution back to the
  outer problem definition. It therefore works in any ``SimpleSetup`` and in
  ``ompl.tools.Benchmark`` next to built-in planners whatever objective they optimise.
* ``RNG.setSeed`` re-seeds OMPL's seed generator even after sampling started (it logs an
  error, which we silence): every planner made after it samples deterministically.
* ``SpaceInformation.freeState`` on a state from ``allocState`` crashes (Python owns it).
"""

from __future__ import annotations

import contextlib
import logging
import math
import time as _time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from ompl_social.errors import PlanningError
from ompl_social.model.geometry import Circle, Polygon, segment_point_distance
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.objectives.vmd import CostGrid, VMDObjective, kappa

if TYPE_CHECKING:
    from ompl_social.scene.analysis import SceneAnalysis
    from ompl_social.scene.scenario import Scenario

__all__ = [
    "PlanningScene",
    "SocialValidityChecker",
    "SocialMotionValidator",
    "VMDRRTstar",
    "PLANNERS",
    "planner_names",
    "make_planner",
    "resolve_planner_name",
    "PlanResult",
    "plan",
    "plan_path",
    "parse_goal",
    "build_setup",
    "path_array",
    "seed_ompl",
    "quiet_ompl",
]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------------------
# Planning scene
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PlanningScene:
    """Everything a plan query needs, precomputed for fast scalar checks.

    Forbidden sets are stored already grown by the robot radius: a state (x, y) is valid
    when the robot's disc there lies inside the map, and the point is outside every disc
    (``dist >= R``, so the boundary is free) and farther than ``grow`` from every polygon.

    Attributes
    ----------
    bounds : tuple of float
        (xmin, ymin, xmax, ymax) of the map (the state space bounds).
    robot_radius : float
    discs : tuple of (x, y, R)
        Every disc: grown circle obstacles, gaze spaces, personal discs.
    disc_labels : tuple of str
        What each disc is ("obstacles[2]", "gaze space of G2", "personal disc of p4").
    polygons : tuple of (vertices, grow)
        Polygon obstacles (vertices tuple of (x, y)) and margin + robot radius.
    polygon_labels : tuple of str
    people : ndarray of shape (n, 2)
        Positions of the people (for distance reports).
    gaze : tuple of (x, y, R, group)
        Raw (ungrown) gaze discs, for "length inside any gaze space" reports.
    field : ProxemicsField
    params : SocialParams
    target : int or None
        Target group label whose gaze disc is open and ungrown.
    oops : tuple of ndarray (2,) or None
        Best OOP of each group (None when it has none).
    cost_grid : CostGrid
        Field grid for :class:`~ompl_social.objectives.vmd.VMDObjective` (shared by the
        scenes of one analysis).
    """

    bounds: tuple[float, float, float, float]
    robot_radius: float
    discs: tuple[tuple[float, float, float], ...]
    disc_labels: tuple[str, ...]
    polygons: tuple[tuple[tuple[tuple[float, float], ...], float], ...]
    polygon_labels: tuple[str, ...]
    people: FloatArray
    gaze: tuple[tuple[float, float, float, int], ...]
    field: ProxemicsField
    params: SocialParams
    target: int | None = None
    oops: tuple[FloatArray | None, ...] = ()
    cost_grid: CostGrid | None = None
    gaze_tol: float = 1e-3
    clear_res: float = 0.1
    obstacles: tuple[Any, ...] = ()
    labels: tuple[int, ...] = ()
    _clear: list[float] = field(default_factory=list, repr=False)
    _cnx: int = 0
    _cny: int = 0
    _polys: tuple[Any, ...] = field(default=(), repr=False)

    # --- construction ----------------------------------------------------------------
    @classmethod
    def from_analysis(cls, analysis: SceneAnalysis, target: int | None = None, *,
                      gaze_tol: float = 1e-3, cost_grid: CostGrid | None = None,
                      clear_res: float = 0.1) -> PlanningScene:
        """Build the scene of ``analysis`` (``analyse_scene``) for a query towards ``target``.

        ``target`` is a group label (0-based) whose gaze space is left open; None for a
        free (x, y) goal, where every gaze space is forbidden.
        """
        sc = analysis.scenario
        n_groups = analysis.n_groups
        if target is not None and not 0 <= target < n_groups:
            raise PlanningError(f"unknown group G{target + 1}; the scene has groups "
                                f"G1..G{n_groups}")
        oops = tuple(c[0].position.copy() if c else None for c in analysis.oops)
        gaze = tuple((float(g.centre[0]), float(g.centre[1]), float(g.radius), int(g.group))
                     for g in analysis.gaze_spaces)
        if cost_grid is None:
            cost_grid = CostGrid.build(analysis.field, sc.bounds)
        return cls._build(
            bounds=tuple(float(b) for b in sc.bounds), robot_radius=float(sc.robot.radius),
            obstacles=sc.obstacles, people=np.asarray(analysis.poses[:, :2], dtype=float),
            ids=sc.ids if len(sc.ids) == len(analysis.poses) else
            tuple(f"person {i}" for i in range(len(analysis.poses))),
            gaze=gaze, field=analysis.field, params=analysis.params, target=target,
            oops=oops, cost_grid=cost_grid, gaze_tol=gaze_tol, clear_res=clear_res,
            labels=tuple(int(v) for v in analysis.labels))

    @classmethod
    def _build(cls, *, bounds, robot_radius, obstacles, people, ids, gaze, field, params,
               target, oops, cost_grid, gaze_tol, clear_res,
               labels=()) -> PlanningScene:  # noqa: ANN001
        rr = robot_radius
        discs: list[tuple[float, float, float]] = []
        dl: list[str] = []
        polys: list[tuple[tuple[tuple[float, float], ...], float]] = []
        pl: list[str] = []
        for i, o in enumerate(obstacles):
            if isinstance(o, Circle):
                discs.append((o.x, o.y, o.radius + o.margin + rr))
                dl.append(f"obstacles[{i}]")
            elif isinstance(o, Polygon):
                polys.append((tuple((float(x), float(y)) for x, y in o.vertices), o.margin + rr))
                pl.append(f"obstacles[{i}]")
        for x, y, r, g in gaze:
            if g == target:
                discs.append((x, y, r - gaze_tol))
            else:
                discs.append((x, y, r + rr))
            dl.append(f"gaze space of G{g + 1}")
        pr = params.personal_radius + rr
        for (x, y), pid in zip(people.tolist(), ids, strict=True):
            discs.append((x, y, pr))
            dl.append(f"personal disc of {pid}")
        scene = cls(bounds=bounds, robot_radius=rr, discs=tuple(discs), disc_labels=tuple(dl),
                    polygons=tuple(polys), polygon_labels=tuple(pl), people=people, gaze=gaze,
                    field=field, params=params, target=target, oops=oops,
                    cost_grid=cost_grid, gaze_tol=gaze_tol, clear_res=clear_res,
                    obstacles=tuple(obstacles), labels=tuple(labels))
        object.__setattr__(scene, "_polys", tuple(_poly_edges(v) for v, _ in polys))
        scene._build_clearance_grid()
        return scene

    def with_target(self, target: int | None) -> PlanningScene:
        """The same scene for a query towards another group (the cost grid is shared)."""
        if target == self.target:
            return self
        n = len(self.oops)
        if target is not None and not 0 <= target < n:
            raise PlanningError(f"unknown group G{target + 1}; the scene has groups G1..G{n}")
        ids = tuple(lbl.removeprefix("personal disc of ") for lbl in self.disc_labels
                    if lbl.startswith("personal disc of "))
        return PlanningScene._build(
            bounds=self.bounds, robot_radius=self.robot_radius, obstacles=self.obstacles,
            people=self.people, ids=ids, gaze=self.gaze, field=self.field, params=self.params,
            target=target, oops=self.oops, cost_grid=self.cost_grid, gaze_tol=self.gaze_tol,
            clear_res=self.clear_res, labels=self.labels)

    def _build_clearance_grid(self) -> None:
        xmin, ymin, xmax, ymax = self.bounds
        h = self.clear_res
        nx = max(1, int(math.ceil((xmax - xmin) / h)))
        ny = max(1, int(math.ceil((ymax - ymin) / h)))
        cx = xmin + h * (np.arange(nx) + 0.5)
        cy = ymin + h * (np.arange(ny) + 0.5)
        gx, gy = np.meshgrid(cx, cy)
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        c = self.clearance_many(pts, exact=False, pad=2 * h)
        object.__setattr__(self, "_clear", c.tolist())
        object.__setattr__(self, "_cnx", nx)
        object.__setattr__(self, "_cny", ny)

    # --- vectorised queries (numpy) ---------------------------------------------------
    def clearance_many(self, points: ArrayLike, exact: bool = True,
                       pad: float = 0.0) -> FloatArray:
        """Signed clearance of the robot centre at ``points`` (m, 2); >= 0 where valid.

        With ``exact=False`` a polygon's term is exact only within ``pad`` of its grown
        bounding box and a lower bound (> ``pad``) elsewhere: cheap, and enough for the
        validity grid's fast paths.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        xmin, ymin, xmax, ymax = self.bounds
        rr = self.robot_radius
        c = np.minimum.reduce([p[:, 0] - xmin - rr, xmax - rr - p[:, 0],
                               p[:, 1] - ymin - rr, ymax - rr - p[:, 1]])
        if self.discs:
            d = np.asarray(self.discs)
            dist = np.hypot(p[:, None, 0] - d[None, :, 0], p[:, None, 1] - d[None, :, 1])
            c = np.minimum(c, (dist - d[None, :, 2]).min(axis=1))
        for (verts, grow) in self.polygons:
            if exact:
                c = np.minimum(c, Polygon(verts).signed_distance(p) - grow)
                continue
            v = np.asarray(verts)
            lo = v.min(axis=0)
            hi = v.max(axis=0)
            ddx = np.maximum(np.maximum(lo[0] - p[:, 0], p[:, 0] - hi[0]), 0.0)
            ddy = np.maximum(np.maximum(lo[1] - p[:, 1], p[:, 1] - hi[1]), 0.0)
            bound = np.hypot(ddx, ddy) - grow
            near = bound <= pad
            if np.any(near):
                bound[near] = Polygon(verts).signed_distance(p[near]) - grow
            c = np.minimum(c, bound)
        return c

    # --- scalar queries (hot path of the OMPL callbacks) -------------------------------
    def clearance(self, x: float, y: float) -> float:
        """Exact signed clearance of the robot centre at (x, y); >= 0 where valid."""
        xmin, ymin, xmax, ymax = self.bounds
        rr = self.robot_radius
        c = min(x - xmin - rr, xmax - rr - x, y - ymin - rr, ymax - rr - y)
        for cx, cy, r in self.discs:
            d = math.hypot(x - cx, y - cy) - r
            if d < c:
                c = d
        for edges, (_, grow) in zip(self._polys, self.polygons, strict=True):
            d = _poly_signed_distance(edges, x, y) - grow
            if d < c:
                c = d
        return c

    def is_valid(self, x: float, y: float) -> bool:
        """Whether the robot centre may be at (x, y) (grid fast path, exact otherwise)."""
        h = self.clear_res
        ix = int((x - self.bounds[0]) / h)
        iy = int((y - self.bounds[1]) / h)
        if 0 <= ix < self._cnx and 0 <= iy < self._cny:
            c = self._clear[iy * self._cnx + ix]
            hd = 0.7072 * h
            if c > hd:
                return True
            if c < -hd:
                return False
        return self.clearance(x, y) >= 0.0

    def segment_valid(self, x1: float, y1: float, x2: float, y2: float) -> bool:
        """Exact check of the straight motion (x1, y1) -> (x2, y2) for the robot disc."""
        dx = x2 - x1
        dy = y2 - y1
        half = 0.5 * math.sqrt(dx * dx + dy * dy)
        h = self.clear_res
        ix = int((x1 + 0.5 * dx - self.bounds[0]) / h)
        iy = int((y1 + 0.5 * dy - self.bounds[1]) / h)
        if 0 <= ix < self._cnx and 0 <= iy < self._cny:
            # the clearance is 1-Lipschitz: the disc of radius ``half`` around the midpoint
            # (it holds the whole segment, endpoints included) is free when the midpoint's
            # cell-centre clearance exceeds half + the cell's half-diagonal
            if self._clear[iy * self._cnx + ix] - 0.7072 * h >= half:
                return True
        if not (self.is_valid(x1, y1) and self.is_valid(x2, y2)):
            return False
        # endpoints are in the (convex) shrunk map, so the segment is
        lo_x = min(x1, x2)
        hi_x = max(x1, x2)
        lo_y = min(y1, y2)
        hi_y = max(y1, y2)
        for cx, cy, r in self.discs:
            if cx < lo_x - r or cx > hi_x + r or cy < lo_y - r or cy > hi_y + r:
                continue
            if _seg_point_dist(x1, y1, x2, y2, cx, cy) < r:
                return False
        for edges, (_, grow) in zip(self._polys, self.polygons, strict=True):
            bx0, by0, bx1, by1 = edges[1]
            if hi_x < bx0 - grow or lo_x > bx1 + grow or hi_y < by0 - grow or lo_y > by1 + grow:
                continue
            for ax, ay, bx, by in edges[0]:
                if _seg_seg_dist(x1, y1, x2, y2, ax, ay, bx, by) < grow:
                    return False
        return True

    def blocked_by(self, x: float, y: float) -> str | None:
        """What makes (x, y) invalid ("outside the map", "gaze space of G2", ...), or None."""
        xmin, ymin, xmax, ymax = self.bounds
        rr = self.robot_radius
        if min(x - xmin - rr, xmax - rr - x, y - ymin - rr, ymax - rr - y) < 0:
            return "outside the map (robot radius included)"
        for (cx, cy, r), lbl in zip(self.discs, self.disc_labels, strict=True):
            if math.hypot(x - cx, y - cy) < r:
                return lbl
        for edges, (_, grow), lbl in zip(self._polys, self.polygons, self.polygon_labels,
                                         strict=True):
            if _poly_signed_distance(edges, x, y) < grow:
                return lbl
        return None

    # --- reports ---------------------------------------------------------------------
    def min_person_distance(self, path: ArrayLike, others_only: bool = False) -> float:
        """Smallest distance from the polyline ``path`` (k, 2) to any person (m).

        With ``others_only``, members of the target group (whom the robot approaches on
        purpose) are left out.
        """
        p = np.asarray(path, dtype=float).reshape(-1, 2)
        people = self.people
        if others_only and self.target is not None and len(self.labels) == len(people):
            people = people[np.asarray(self.labels) != self.target]
        if len(people) == 0:
            return math.inf
        if len(p) == 1:
            return float(np.min(np.hypot(*(people - p[0]).T)))
        d = segment_point_distance(p[None, :-1], p[None, 1:], people[:, None, :])
        return float(d.min())

    def length_in_gaze(self, path: ArrayLike, include_target: bool = False,
                       step: float = 0.01) -> float:
        """Length (m) of ``path`` whose points lie strictly inside any raw gaze disc."""
        p = np.asarray(path, dtype=float).reshape(-1, 2)
        gz = [(x, y, r) for x, y, r, g in self.gaze if include_target or g != self.target]
        if len(p) < 2 or not gz:
            return 0.0
        total = 0.0
        for a, b in zip(p[:-1], p[1:], strict=True):
            seg = float(np.linalg.norm(b - a))
            if seg == 0:
                continue
            n = max(1, int(math.ceil(seg / step)))
            t = (np.arange(n) + 0.5) / n
            pts = a + t[:, None] * (b - a)
            inside = np.zeros(n, dtype=bool)
            for x, y, r in gz:
                inside |= np.hypot(pts[:, 0] - x, pts[:, 1] - y) < r - self.gaze_tol
            total += seg * float(inside.mean())
        return total


def _poly_edges(verts: tuple[tuple[float, float], ...]) -> tuple[Any, ...]:
    v = list(verts)
    edges = tuple((v[i][0], v[i][1], v[(i + 1) % len(v)][0], v[(i + 1) % len(v)][1])
                  for i in range(len(v)))
    xs = [a[0] for a in v]
    ys = [a[1] for a in v]
    return (edges, (min(xs), min(ys), max(xs), max(ys)))


def _seg_point_dist(x1: float, y1: float, x2: float, y2: float, px: float, py: float) -> float:
    dx = x2 - x1
    dy = y2 - y1
    den = dx * dx + dy * dy
    if den == 0.0:
        return math.hypot(px - x1, py - y1)
    t = ((px - x1) * dx + (py - y1) * dy) / den
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    return math.hypot(px - x1 - t * dx, py - y1 - t * dy)


def _seg_seg_dist(ax: float, ay: float, bx: float, by: float, cx: float, cy: float,
                  dx: float, dy: float) -> float:
    """Distance between segments AB and CD (0 when they cross)."""
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return 0.0
    return min(_seg_point_dist(ax, ay, bx, by, cx, cy), _seg_point_dist(ax, ay, bx, by, dx, dy),
               _seg_point_dist(cx, cy, dx, dy, ax, ay), _seg_point_dist(cx, cy, dx, dy, bx, by))


def _poly_signed_distance(poly: tuple[Any, ...], x: float, y: float) -> float:
    edges = poly[0]
    d = math.inf
    inside = False
    for ax, ay, bx, by in edges:
        e = _seg_point_dist(ax, ay, bx, by, x, y)
        if e < d:
            d = e
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return -d if inside else d


# ----------------------------------------------------------------------------------------
# OMPL validity checking
# ----------------------------------------------------------------------------------------


class SocialValidityChecker(ob.StateValidityChecker):
    """State validity for a :class:`PlanningScene` (2-D real-vector states)."""

    def __init__(self, si: ob.SpaceInformation, scene: PlanningScene) -> None:
        super().__init__(si)
        self.scene = scene

    def isValid(self, state: ob.State) -> bool:  # noqa: N802
        return self.scene.is_valid(state[0], state[1])

    def clearance(self, state: ob.State) -> float:
        return self.scene.clearance(state[0], state[1])


class SocialMotionValidator(ob.MotionValidator):
    """Exact straight-segment check of the robot disc against a :class:`PlanningScene`."""

    def __init__(self, si: ob.SpaceInformation, scene: PlanningScene) -> None:
        super().__init__(si)
        self.scene = scene

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802
        return self.scene.segment_valid(s1[0], s1[1], s2[0], s2[1])


# ----------------------------------------------------------------------------------------
# The VMD-RRT* planner
# ----------------------------------------------------------------------------------------


#: VMD-RRT*'s default steering range (m): short edges keep the edge integrals cheap and
#: accurate (measured on ``default``: more iterations/s than OMPL's 0.2 x diagonal).
DEFAULT_RANGE = 1.5

#: Piece length (m) of the edge integrals VMD-RRT* optimises (reported costs,
#: :class:`PlanResult` and the benchmark, use ``plan_path(spacing=)``, 0.1 m).
DEFAULT_PLAN_SPACING = 0.1


class VMDRRTstar(ob.Planner):
    """VMD-RRT* (Algorithm 1) as an OMPL planner: (Informed)RRT* with the VMD objective.

    Drop-in: use it in ``SimpleSetup.setPlanner`` or ``ompl.tools.Benchmark.addPlanner``
    like a built-in planner. Whatever objective the problem definition carries, this
    planner optimises :class:`~ompl_social.objectives.vmd.VMDObjective` (on a clone of the
    problem definition) and hands its solution back.

    Parameters
    ----------
    si : ob.SpaceInformation
        2-D real-vector space information.
    field : ProxemicsField
        The scene field V_gC.
    params : SocialParams, optional
        Cost weights (defaults to ``field.params``).
    informed : bool
        InformedRRTstar (direct ellipse sampling, pruning) when True, plain RRTstar else.
    grid : CostGrid, optional
        Precomputed field grid (see :class:`~ompl_social.objectives.vmd.CostGrid`).
    range : float
        RRT* steering range (m); 0 lets OMPL choose (0.2 x the map's diagonal).
    spacing : float
        Longest piece (m) of the edge integrals it optimises (:data:`DEFAULT_PLAN_SPACING`).
    knearest : bool
        k-nearest rewiring (OMPL's default) instead of the r-disc whose radius is capped
        by ``range``; the r-disc keeps edges short, so each ``motionCost`` is cheap.
    name : str, optional
        Defaults to "VMDRRTstar" / "VMDRRTstar-uninformed".

    Notes
    -----
    ``getPlannerData`` is not overridden (DESIGN.md 5): call :meth:`tree` for the tree.
    """

    def __init__(self, si: ob.SpaceInformation, field: ProxemicsField,
                 params: SocialParams | None = None, *, informed: bool = True,
                 grid: CostGrid | None = None, range: float = DEFAULT_RANGE,
                 spacing: float = DEFAULT_PLAN_SPACING, knearest: bool = False,
                 name: str | None = None) -> None:
        super().__init__(si, name or ("VMDRRTstar" if informed else "VMDRRTstar-uninformed"))
        self._si = si
        self.field = field
        self.params = params or field.params
        self.informed = informed
        self._grid = grid
        self._range = float(range)
        self._spacing = float(spacing)
        self._knearest = bool(knearest)
        self._objective: VMDObjective | None = None
        self._inner: Any = None
        self._inner_pdef: Any = None

    # --- OMPL planner interface (Python overrides reach C++ for ob.Planner) ----------
    def setup(self) -> None:
        super().setup()
        self._ensure_inner()

    def clear(self) -> None:
        super().clear()
        if self._inner is not None:
            self._inner.clear()
        self._inner_pdef = None

    def solve(self, ptc: Any) -> ob.PlannerStatus:
        self._ensure_inner()
        pdef = self.getProblemDefinition()
        if self._inner_pdef is None:
            goal = pdef.getGoal()
            try:
                gs = goal.getState()
                self._objective.goal = (gs[0], gs[1], goal.getThreshold())
            except AttributeError:  # not a GoalState: no solution heuristic
                self._objective.goal = None
            self._inner_pdef = pdef.clone()
            self._inner_pdef.clearSolutionPaths()
            self._inner_pdef.setOptimizationObjective(self._objective)
            self._inner.setProblemDefinition(self._inner_pdef)
            self._inner.setup()
        status = self._inner.solve(ptc)
        ipd = self._inner_pdef
        if ipd.hasSolution():
            pdef.addSolutionPath(ipd.getSolutionPath(), ipd.hasApproximateSolution(),
                                 ipd.getSolutionDifference(), self.getName())
        return status

    # --- extras ----------------------------------------------------------------------
    @property
    def objective(self) -> VMDObjective:
        self._ensure_inner()
        assert self._objective is not None
        return self._objective

    @property
    def inner(self) -> Any:
        """The inner ``og.InformedRRTstar`` / ``og.RRTstar``."""
        self._ensure_inner()
        return self._inner

    def numIterations(self) -> int:  # noqa: N802
        return int(self._inner.numIterations()) if self._inner is not None else 0

    def bestCost(self) -> ob.Cost:  # noqa: N802
        """Best VMD cost so far (OMPL's view of it); infinite before a solution."""
        if self._inner is None:
            return ob.Cost(math.inf)
        return self._inner.bestCost()

    def tree(self, data: ob.PlannerData) -> None:
        """Fill ``data`` with the inner planner's tree."""
        if self._inner is not None:
            self._inner.getPlannerData(data)

    def release(self) -> None:
        """Drop the inner planner, its problem definition and the objective."""
        if self._inner is not None:
            self._inner.clear()
        self._inner_pdef = None
        self._inner = None
        self._objective = None

    def _ensure_inner(self) -> None:
        if self._inner is not None:
            return
        si = self._si
        self._objective = VMDObjective(si, self.field, self.params, grid=self._grid,
                                       spacing=self._spacing)
        inner = og.InformedRRTstar(si) if self.informed else og.RRTstar(si)
        if self._range > 0:
            inner.setRange(self._range)
        inner.setKNearest(self._knearest)
        self._inner = inner


# ----------------------------------------------------------------------------------------
# Registry
# ----------------------------------------------------------------------------------------

PlannerFactory = Callable[[ob.SpaceInformation, PlanningScene, dict[str, Any]], ob.Planner]


def _builtin(cls: Any) -> PlannerFactory:
    def make(si: ob.SpaceInformation, scene: PlanningScene, opts: dict[str, Any]) -> ob.Planner:
        p = cls(si)
        rng = opts.get("range", 0.0)
        if rng and hasattr(p, "setRange"):
            p.setRange(rng)
        return p
    make.__doc__ = "one of OMPL's planners (optimises the problem's objective: path length)"
    return make


def _vmd(informed: bool) -> PlannerFactory:
    def make(si: ob.SpaceInformation, scene: PlanningScene, opts: dict[str, Any]) -> ob.Planner:
        return VMDRRTstar(si, scene.field, scene.params, informed=informed,
                          grid=scene.cost_grid, range=opts.get("range") or DEFAULT_RANGE,
                          spacing=opts.get("spacing") or DEFAULT_PLAN_SPACING)
    make.__doc__ = ("VMD-RRT*: InformedRRTstar with the VMD objective" if informed
                    else "RRTstar with the VMD objective, no informed sampling")
    return make


#: Planners by name (the CLI, the benchmark and the tests use it). Built-ins optimise path
#: length; the VMD planners the VMD objective. PRM/PRM* are left out (they deadlock with a
#: Python objective, DESIGN.md 5).
PLANNERS: dict[str, PlannerFactory] = {
    "RRT": _builtin(og.RRT),
    "RRTConnect": _builtin(og.RRTConnect),
    "RRTstar": _builtin(og.RRTstar),
    "InformedRRTstar": _builtin(og.InformedRRTstar),
    "SORRTstar": _builtin(og.SORRTstar),
    "BITstar": _builtin(lambda si: og.BITstar(si, "BITstar")),
    "FMT": _builtin(og.FMT),
    "KPIECE1": _builtin(og.KPIECE1),
    "VMDRRTstar": _vmd(True),
    "VMDRRTstar-uninformed": _vmd(False),
}

#: Names whose planners optimise the VMD objective.
VMD_PLANNERS = ("VMDRRTstar", "VMDRRTstar-uninformed")


def planner_names() -> tuple[str, ...]:
    return tuple(PLANNERS)


def resolve_planner_name(name: str) -> str:
    """The registry's spelling of ``name`` (case-insensitive); PlanningError if unknown."""
    for k in PLANNERS:
        if k.lower() == str(name).lower():
            return k
    raise PlanningError(f"unknown planner {name!r}; accepted: {', '.join(PLANNERS)}")


def make_planner(name: str, si: ob.SpaceInformation, scene: PlanningScene,
                 **opts: Any) -> ob.Planner:
    """Instantiate planner ``name`` (case-insensitive) for ``si`` and ``scene``."""
    return PLANNERS[resolve_planner_name(name)](si, scene, opts)


# ----------------------------------------------------------------------------------------
# Seeds and OMPL's console
# ----------------------------------------------------------------------------------------


@contextlib.contextmanager
def quiet_ompl(level: Any = None) -> Iterator[None]:
    """Temporarily set OMPL's log level (default: errors only... or none)."""
    old = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE if level is None else level)
    try:
        yield
    finally:
        ou.setLogLevel(old)


def seed_ompl(seed: int) -> None:
    """Re-seed OMPL's RNG seed generator: planners made afterwards sample deterministically.

    OMPL logs "Random number generation already started" when it was used before; the
    re-seeding still takes effect (probed), so the message is silenced. Seed 0 is mapped
    to 2**31 - 1 (OMPL rejects 0).
    """
    s = int(seed) % (2**32)
    if s == 0:
        s = 2**31 - 1
    old = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(s)
    finally:
        ou.setLogLevel(old)


# ----------------------------------------------------------------------------------------
# Queries
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of one planning query.

    Attributes
    ----------
    path : ndarray of shape (k, 2)
        Waypoints from the start to the goal region.
    cost : float
        VMD cost of ``path`` (eqs 20-24, DESIGN.md 5; whatever the planner optimised).
    terms : tuple of float
        (dis, dir, mag) terms of ``cost``.
    length : float
        Euclidean length of ``path`` (m).
    solve_time : float
        Wall time spent in ``solve`` (s).
    first_solution_time : float
        Time to the first exact solution (s), NaN if unknown.
    vertices : int
        Vertices in the planner's graph.
    iterations : int
        Planner iterations (0 when the planner does not count them).
    status : str
        OMPL's planner status ("Exact solution", ...).
    planner : str
        Registry name of the planner.
    goal : ndarray of shape (2,)
    goal_group : int or None
        Target group label, when the goal is a group's OOP.
    seed : int
    tree : tuple of ndarray, optional
        (vertices (v, 2), edges (e, 2, 2)) when requested.
    """

    path: FloatArray
    cost: float
    terms: tuple[float, float, float]
    length: float
    solve_time: float
    first_solution_time: float
    vertices: int
    iterations: int
    status: str
    planner: str
    goal: FloatArray
    goal_group: int | None
    seed: int
    start: FloatArray = field(default_factory=lambda: np.zeros(2))
    min_person_distance: float = math.nan
    min_other_distance: float = math.nan
    gaze_length: float = 0.0
    tree: tuple[FloatArray, FloatArray] | None = None

    @property
    def dis(self) -> float:
        return self.terms[0]

    @property
    def dir(self) -> float:
        return self.terms[1]

    @property
    def mag(self) -> float:
        return self.terms[2]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "planner": self.planner, "status": self.status, "seed": self.seed,
            "start": self.start.tolist(), "goal": self.goal.tolist(),
            "goal_group": None if self.goal_group is None else f"G{self.goal_group + 1}",
            "cost": self.cost, "cost_terms": {"dis": self.terms[0], "dir": self.terms[1],
                                              "mag": self.terms[2]},
            "length": self.length, "solve_time": self.solve_time,
            "first_solution_time": self.first_solution_time, "vertices": self.vertices,
            "iterations": self.iterations, "min_person_distance": self.min_person_distance,
            "min_other_distance": self.min_other_distance,
            "gaze_length": self.gaze_length, "path": self.path.tolist(),
        }


def parse_goal(goal: Any, n_groups: int) -> tuple[int | None, tuple[float, float] | None]:
    """A goal as (group label, None) for an int / "G3", or (None, (x, y)) for a point.

    Strings "G3" / "g3" / "3" name groups (1-based in strings, 0-based as int); "x,y" a
    point. PlanningError names what was wrong.
    """
    if isinstance(goal, (int, np.integer)) and not isinstance(goal, bool):
        k = int(goal)
        if not 0 <= k < n_groups:
            raise PlanningError(f"unknown group label {k}; labels are 0..{n_groups - 1} "
                                f"(G1..G{n_groups})")
        return k, None
    if isinstance(goal, str):
        s = goal.strip()
        if "," in s:
            try:
                x, y = (float(v) for v in s.split(","))
            except ValueError:
                raise PlanningError(f"bad goal {goal!r}; expected a group (G1..G{n_groups}) "
                                    "or a point X,Y") from None
            return None, (x, y)
        t = s[1:] if s[:1] in "Gg" else s
        if t.isdigit() and 1 <= int(t) <= n_groups:
            return int(t) - 1, None
        accepted = (f"G1..G{n_groups} or a point X,Y" if n_groups
                    else "a point X,Y (this scene has no groups)")
        raise PlanningError(f"unknown group {goal!r}; accepted: {accepted}")
    try:
        x, y = (float(v) for v in goal)
    except (TypeError, ValueError):
        raise PlanningError(f"bad goal {goal!r}; expected a group (int label or 'G3') or "
                            "(x, y)") from None
    return None, (x, y)


def build_setup(scene: PlanningScene, start: tuple[float, float], goal: tuple[float, float],
                goal_radius: float = 0.1) -> og.SimpleSetup:
    """A ``SimpleSetup`` on the map's 2-D box with the scene's checker and validator.

    The goal is the disc of radius ``goal_radius`` around ``goal`` (an ``ob.GoalState``,
    which the informed samplers need). No objective and no planner are set.
    """
    xmin, ymin, xmax, ymax = scene.bounds
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, xmin)
    bounds.setLow(1, ymin)
    bounds.setHigh(0, xmax)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(SocialValidityChecker(si, scene))
    si.setMotionValidator(SocialMotionValidator(si, scene))
    s = si.allocState()
    s[0], s[1] = float(start[0]), float(start[1])
    g = si.allocState()
    g[0], g[1] = float(goal[0]), float(goal[1])
    ss.setStartAndGoalStates(s, g, goal_radius)
    return ss


def path_array(path: Any) -> FloatArray:
    """States of an ``og.PathGeometric`` as ndarray of shape (k, 2)."""
    return np.array([[path.getState(i)[0], path.getState(i)[1]]
                     for i in range(path.getStateCount())]).reshape(-1, 2)


def plan_path(scene: PlanningScene | SceneAnalysis, start: ArrayLike, goal: ArrayLike | None = None,
              *, planner: str = "VMDRRTstar", time: float = 1.0, seed: int = 0,
              goal_radius: float = 0.1, improve_time: float | None = None,
              iterations: int | None = None, steer_range: float = 0.0, spacing: float = 0.1,
              plan_spacing: float | None = None,
              with_tree: bool = False, simplify: bool = False) -> PlanResult:
    """Plan from ``start`` (x, y) to ``goal`` (x, y; default: the target group's OOP).

    The low-level query the cruise loop calls at every sub-goal: ``scene`` is reused
    (validity grids and the field's cost grid are precomputed once).

    Parameters
    ----------
    scene : PlanningScene or SceneAnalysis
        An analysis is turned into a scene without a target.
    start, goal : array_like of shape (2,)
    planner : str
        A :data:`PLANNERS` name (case-insensitive).
    time : float
        Time budget (s).
    seed : int
        OMPL seed: the same seed gives the same path.
    goal_radius : float
        Radius (m) of the goal disc.
    improve_time : float, optional
        Stop this long (s) after the first solution (0: at the first solution).
    iterations : int, optional
        Stop after this many termination checks (about one per iteration), for
        reproducible budgets independent of the machine's speed.
    steer_range : float
        Steering range (m); 0 lets OMPL choose.
    spacing : float
        Longest piece (m) of the edge integrals of the reported VMD cost and of those
        VMD-RRT* optimises.
    plan_spacing : float, optional
        Longest piece (m) of the integrals VMD-RRT* optimises, when it should differ from
        ``spacing`` (0.2 m: ~15 % more iterations/s, ~0.3 % higher VMD cost of the returned
        paths, docs/planning.md).
    with_tree : bool
        Also return the planner's tree.
    simplify : bool
        Shortcut the path with OMPL's simplifier (only for path-length planners).

    Raises
    ------
    PlanningError
        Unknown planner; start or goal not in free space (naming what contains it); no
        solution within the budget (with the reason).
    """
    if not isinstance(scene, PlanningScene):
        scene = PlanningScene.from_analysis(scene)
    name = resolve_planner_name(planner)
    sx, sy = (float(v) for v in np.asarray(start, dtype=float).reshape(2))
    if goal is None:
        if scene.target is None or scene.oops[scene.target] is None:
            raise PlanningError("no goal given and the scene has no target group with an OOP")
        gx, gy = (float(v) for v in scene.oops[scene.target])
    else:
        gx, gy = (float(v) for v in np.asarray(goal, dtype=float).reshape(2))
    if not (math.isfinite(time) and time > 0):
        raise PlanningError(f"time budget must be > 0 s, got {time}")
    what = scene.blocked_by(sx, sy)
    if what is not None:
        raise PlanningError(f"start ({sx:.2f}, {sy:.2f}) is not in free space: {what}")
    what = scene.blocked_by(gx, gy)
    if what is not None:
        tgt = "" if scene.target is None else f" (target G{scene.target + 1})"
        raise PlanningError(f"goal ({gx:.2f}, {gy:.2f}){tgt} is unreachable: inside {what}"
                            if not what.startswith("outside") else
                            f"goal ({gx:.2f}, {gy:.2f}){tgt} is unreachable: {what}")

    seed_ompl(seed)
    ss = build_setup(scene, (sx, sy), (gx, gy), goal_radius)
    si = ss.getSpaceInformation()
    length_obj = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(length_obj)
    p = make_planner(name, si, scene, range=steer_range,
                     spacing=spacing if plan_spacing is None else plan_spacing)
    ss.setPlanner(p)
    try:
        with quiet_ompl(ou.LogLevel.LOG_ERROR):
            ss.setup()
            inner = p.inner if isinstance(p, VMDRRTstar) else p
            state = {"t_first": math.nan, "n": 0}
            t0 = _time.perf_counter()
            deadline = t0 + time
            best = getattr(inner, "bestCost", None)
            ipdef = None if isinstance(p, VMDRRTstar) else ss.getProblemDefinition()

            def done() -> bool:
                now = _time.perf_counter()
                state["n"] += 1
                if now >= deadline:
                    return True
                if iterations is not None and state["n"] > iterations:
                    return True
                if math.isnan(state["t_first"]):
                    has = (math.isfinite(best().value()) if best is not None
                           else ipdef.hasExactSolution() if ipdef is not None else False)
                    if has:
                        state["t_first"] = now
                    else:
                        return False
                return improve_time is not None and now - state["t_first"] >= improve_time

            status = ss.solve(ob.PlannerTerminationCondition(done))
            solve_time = _time.perf_counter() - t0
            sname = str(status)
            if not ss.haveExactSolutionPath():
                reason = ("the goal is walled off or not reached in time"
                          if "Approximate" in sname or "Timeout" in sname or "timeout" in sname
                          else sname)
                raise PlanningError(
                    f"{name} found no path from ({sx:.2f}, {sy:.2f}) to ({gx:.2f}, {gy:.2f}) "
                    f"in {time:g} s: {reason} (status: {sname})")
            if simplify and name not in VMD_PLANNERS:
                ss.simplifySolution()
            path = path_array(ss.getSolutionPath())
            pd = ob.PlannerData(si)
            if isinstance(p, VMDRRTstar):
                p.tree(pd)
            else:
                p.getPlannerData(pd)
            nv = pd.numVertices()
            tree = _tree_arrays(pd) if with_tree else None
            iters = int(inner.numIterations()) if hasattr(inner, "numIterations") else 0
            del pd
    finally:
        if isinstance(p, VMDRRTstar):
            p.release()
        ss.clear()
        del ss, p, length_obj, si
    vmd = VMDCostModel.for_scene(scene, spacing)
    terms = vmd.path_terms(path)
    first = state["t_first"] - t0 if not math.isnan(state["t_first"]) else math.nan
    return PlanResult(
        path=path, cost=float(sum(terms)), terms=terms,
        length=float(np.sum(np.hypot(*np.diff(path, axis=0).T))), solve_time=solve_time,
        first_solution_time=first, vertices=int(nv), iterations=iters, status=sname,
        planner=name, goal=np.array([gx, gy]), goal_group=scene.target, seed=int(seed),
        start=np.array([sx, sy]), min_person_distance=scene.min_person_distance(path),
        min_other_distance=scene.min_person_distance(path, others_only=True),
        gaze_length=scene.length_in_gaze(path), tree=tree)


class VMDCostModel:
    """VMD cost of polylines without OMPL objects (same sums as the objective)."""

    def __init__(self, grid: CostGrid, params: SocialParams, spacing: float = 0.1) -> None:
        self.grid = grid
        self.params = params
        self.spacing = spacing
        self.kappa = kappa(params)

    @classmethod
    def for_scene(cls, scene: PlanningScene, spacing: float = 0.1) -> VMDCostModel:
        grid = scene.cost_grid or CostGrid.build(scene.field, scene.bounds)
        return cls(grid, scene.params, spacing)

    def path_terms(self, path: ArrayLike) -> tuple[float, float, float]:
        from ompl_social.objectives.vmd import path_cost_terms

        return path_cost_terms(self.grid, self.params, path, self.spacing)

    def path_cost(self, path: ArrayLike) -> float:
        return float(sum(self.path_terms(path)))


def _tree_arrays(pd: ob.PlannerData) -> tuple[FloatArray, FloatArray]:
    n = pd.numVertices()
    verts = np.array([[pd.getVertex(i).getState()[0], pd.getVertex(i).getState()[1]]
                      for i in range(n)]).reshape(-1, 2)
    edges = []
    for i in range(n):
        for j in pd.getEdges(i):
            edges.append((verts[i], verts[j]))
    return verts, np.array(edges).reshape(-1, 2, 2)


def plan(scenario: Scenario | str, goal: Any, planner: str = "vmdrrtstar", time: float = 1.0,
         seed: int = 0, *, t: float = 0.0, start: ArrayLike | None = None,
         analysis: SceneAnalysis | None = None, **kw: Any) -> PlanResult:
    """Plan for ``scenario`` (a Scenario or a built-in name / file) towards ``goal``.

    ``goal`` is a group (int label, 0-based, or "G3") — the target is its best OOP and its
    gaze space is left open — or a point (x, y). ``start`` defaults to the robot. Other
    keywords go to :func:`plan_path`.

    Examples
    --------
    >>> r = plan("default", "G1", time=0.2, seed=1)   # doctest: +SKIP
    >>> r.status
    'Exact solution'
    """
    from ompl_social.scene.analysis import analyse_scene
    from ompl_social.scene.scenario import load_scenario

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    resolve_planner_name(planner)
    an = analysis if analysis is not None else analyse_scene(sc, t=t)
    group, point = parse_goal(goal, an.n_groups)
    if group is not None and not an.oops[group]:
        raise PlanningError(f"group G{group + 1} has no admissible observation position")
    scene = PlanningScene.from_analysis(an, target=group)
    st = np.asarray(start, dtype=float)[:2] if start is not None else sc.robot_pose[:2]
    return plan_path(scene, st, point, planner=planner, time=time, seed=seed, **kw)
