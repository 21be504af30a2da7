"""Free space of a planning query: pure geometry, no OMPL (the callbacks are in
:mod:`ompl_social.planning.validity`).

The free space (paper Section II.C.2) is the map minus the forbidden sets, every one
already grown by the robot radius, so validity is a test of the robot's *centre*: a point
is free when it lies in the map shrunk by the robot radius, outside every disc (``dist >=
R``: the boundary is free) and farther than ``grow`` from every polygon.

:class:`FreeSpace` answers the OMPL callbacks' scalar queries in plain Python (no numpy
per call): a clearance grid, built once before the value is constructed, gives O(1)
answers away from boundaries, and exact geometry decides near them. The clearance is
1-Lipschitz, so a cell whose centre clearance exceeds the cell's half-diagonal is wholly
free (or wholly forbidden below minus that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ompl_social.arrays import FloatArray
from ompl_social.model.geometry import Polygon
from ompl_social.objectives.backend import native_module

__all__ = ["FreeSpace", "Disc", "Vertices", "Box", "PolyEdges", "HALF_DIAGONAL", "GRID_CAP",
           "poly_edges", "seg_point_dist", "seg_seg_dist", "poly_signed_distance",
           "clearance_points"]

Disc = tuple[float, float, float]
Vertices = tuple[tuple[float, float], ...]
Box = tuple[float, float, float, float]
#: A polygon's edges (ax, ay, bx, by) and its bounding box (xmin, ymin, xmax, ymax).
PolyEdges = tuple[tuple[tuple[float, float, float, float], ...], Box]

#: Half-diagonal of a unit cell (slightly rounded up): a cell of size h is within
#: ``HALF_DIAGONAL * h`` of its centre.
HALF_DIAGONAL = 0.7072


# ----------------------------------------------------------------------------------------
# Scalar geometry (hot path: plain floats)
# ----------------------------------------------------------------------------------------


def poly_edges(verts: Vertices) -> PolyEdges:
    """Edges and bounding box of the closed polygon ``verts``."""
    v = list(verts)
    n = len(v)
    edges = tuple((v[i][0], v[i][1], v[(i + 1) % n][0], v[(i + 1) % n][1]) for i in range(n))
    xs = [a[0] for a in v]
    ys = [a[1] for a in v]
    return (edges, (min(xs), min(ys), max(xs), max(ys)))


def seg_point_dist(x1: float, y1: float, x2: float, y2: float, px: float, py: float) -> float:
    """Distance from point P to segment (x1, y1)-(x2, y2)."""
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


def seg_seg_dist(ax: float, ay: float, bx: float, by: float, cx: float, cy: float,
                 dx: float, dy: float) -> float:
    """Distance between segments AB and CD (0 when they cross)."""
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return 0.0
    return min(seg_point_dist(ax, ay, bx, by, cx, cy), seg_point_dist(ax, ay, bx, by, dx, dy),
               seg_point_dist(cx, cy, dx, dy, ax, ay), seg_point_dist(cx, cy, dx, dy, bx, by))


def poly_signed_distance(poly: PolyEdges, x: float, y: float) -> float:
    """Signed distance from (x, y) to the polygon's boundary (< 0 inside; even-odd rule)."""
    d = math.inf
    inside = False
    for ax, ay, bx, by in poly[0]:
        e = seg_point_dist(ax, ay, bx, by, x, y)
        if e < d:
            d = e
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return -d if inside else d


def clearance_points(bounds: Box, robot_radius: float, discs: tuple[Disc, ...],
                     polygons: tuple[tuple[Vertices, float], ...], points: ArrayLike,
                     exact: bool = True, pad: float = 0.0) -> FloatArray:
    """Signed clearance of the robot centre at ``points`` (m, 2); >= 0 where free.

    With ``exact=False`` a polygon's term is exact only within ``pad`` of its grown
    bounding box and a lower bound (> ``pad``) elsewhere: cheap, and enough for the
    clearance grid's fast paths.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    xmin, ymin, xmax, ymax = bounds
    rr = robot_radius
    c = np.minimum.reduce([p[:, 0] - xmin - rr, xmax - rr - p[:, 0],
                           p[:, 1] - ymin - rr, ymax - rr - p[:, 1]])
    if discs:
        d = np.asarray(discs)
        dist = np.hypot(p[:, None, 0] - d[None, :, 0], p[:, None, 1] - d[None, :, 1])
        c = np.minimum(c, (dist - d[None, :, 2]).min(axis=1))
    for verts, grow in polygons:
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
    return np.asarray(c, dtype=float)


#: Clearances above this (m) are stored as this in the clearance grid: a lower bound, which
#: keeps the grid's fast paths sound, and lets each cell look only at the discs nearby.
GRID_CAP = 2.0


def _disc_clearance_grid(discs: tuple[Disc, ...], gx: FloatArray, gy: FloatArray,
                         cap: float, block: int = 32) -> FloatArray:
    """``min(cap, min_j |c - d_j| - R_j)`` at the grid points (gx, gy), flattened row-major.

    Blocks of ``block`` x ``block`` points consider only the discs (k-d tree over their
    centres) that could come within ``cap`` of the block, so the cost follows the discs
    near each block rather than all of them; the values below ``cap`` are exact.
    :meth:`FreeSpace.build` uses the native core's ``disc_clearance_grid`` instead when it
    loads: the same values bit for bit (both call libm's ``hypot``; tests), 7-17x faster.
    """
    d = np.asarray(discs, dtype=float)
    tree = cKDTree(d[:, :2])
    rmax = float(d[:, 2].max())
    out = np.full(gx.shape, cap)
    ny, nx = gx.shape
    for iy in range(0, ny, block):
        for ix in range(0, nx, block):
            bx = gx[iy:iy + block, ix:ix + block]
            by = gy[iy:iy + block, ix:ix + block]
            mid = (0.5 * (bx[0, 0] + bx[0, -1]), 0.5 * (by[0, 0] + by[-1, 0]))
            half = 0.5 * math.hypot(bx[0, -1] - bx[0, 0], by[-1, 0] - by[0, 0])
            near = tree.query_ball_point(mid, cap + rmax + half)
            if not near:
                continue
            nd = d[np.sort(np.asarray(near, dtype=np.intp))]
            dist = np.hypot(bx[..., None] - nd[:, 0], by[..., None] - nd[:, 1]) - nd[:, 2]
            out[iy:iy + block, ix:ix + block] = np.minimum(cap, dist.min(axis=-1))
    flat: FloatArray = out.ravel()
    return flat


# ----------------------------------------------------------------------------------------
# Free space
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """The map minus grown forbidden sets, with a clearance grid for fast scalar checks.

    Build it with :meth:`build` (which computes the polygon edges and the clearance grid
    first); every field is final.

    Attributes
    ----------
    bounds : tuple of float
        (xmin, ymin, xmax, ymax) of the map.
    robot_radius : float
    discs : tuple of (x, y, R)
        Forbidden discs, grown by the robot radius.
    disc_labels : tuple of str
        What each disc is ("obstacles[2]", "gaze space of G2", "personal disc of p4").
    polygons : tuple of (vertices, grow)
        Polygon obstacles and their margin + robot radius.
    polygon_labels : tuple of str
    clear_res : float
        Cell size (m) of the clearance grid.
    edges : tuple
        Each polygon's edges and bounding box (:func:`poly_edges`).
    clear : list of float
        Row-major clearance at the cell centres (a lower bound far from polygons).
    nx, ny : int
        Cells of the clearance grid along x and y.
    clear_array : ndarray
        ``clear`` as a float64 array (the native checker reads it in place).
    native : dict
        Cache of the native core's copy of this free space (planning/validity_native.py).
    """

    bounds: Box
    robot_radius: float
    discs: tuple[Disc, ...]
    disc_labels: tuple[str, ...]
    polygons: tuple[tuple[Vertices, float], ...]
    polygon_labels: tuple[str, ...]
    clear_res: float
    edges: tuple[PolyEdges, ...] = field(repr=False)
    clear: list[float] = field(repr=False)
    nx: int
    ny: int
    clear_array: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    native: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, bounds: Box, robot_radius: float, discs: tuple[Disc, ...],
              disc_labels: tuple[str, ...], polygons: tuple[tuple[Vertices, float], ...],
              polygon_labels: tuple[str, ...], clear_res: float = 0.1) -> FreeSpace:
        """The free space of these (already grown) forbidden sets, clearance grid included."""
        xmin, ymin, xmax, ymax = bounds
        h = clear_res
        nx = max(1, int(math.ceil((xmax - xmin) / h)))
        ny = max(1, int(math.ceil((ymax - ymin) / h)))
        gx, gy = np.meshgrid(xmin + h * (np.arange(nx) + 0.5), ymin + h * (np.arange(ny) + 0.5))
        centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
        clear = clearance_points(bounds, robot_radius, (), polygons, centres, exact=False,
                                 pad=2 * h)
        if discs:
            nat = native_module()
            disc_clear = (_disc_clearance_grid(discs, gx, gy, GRID_CAP) if nat is None else
                          np.asarray(nat.disc_clearance_grid(
                              np.asarray(discs, dtype=float).ravel(), xmin, ymin, h, nx, ny,
                              GRID_CAP)).reshape(gx.shape))
            clear = np.minimum(clear, disc_clear.ravel())
        return cls(bounds=bounds, robot_radius=robot_radius, discs=discs,
                   disc_labels=disc_labels, polygons=polygons, polygon_labels=polygon_labels,
                   clear_res=clear_res, edges=tuple(poly_edges(v) for v, _ in polygons),
                   clear=clear.tolist(), nx=nx, ny=ny,
                   clear_array=np.ascontiguousarray(clear, dtype=float))

    def clearance_many(self, points: ArrayLike, exact: bool = True,
                       pad: float = 0.0) -> FloatArray:
        """Signed clearance at ``points`` (m, 2), see :func:`clearance_points`."""
        return clearance_points(self.bounds, self.robot_radius, self.discs, self.polygons,
                                points, exact, pad)

    def clearance(self, x: float, y: float) -> float:
        """Exact signed clearance of the robot centre at (x, y); >= 0 where free."""
        xmin, ymin, xmax, ymax = self.bounds
        rr = self.robot_radius
        c = min(x - xmin - rr, xmax - rr - x, y - ymin - rr, ymax - rr - y)
        for cx, cy, r in self.discs:
            d = math.hypot(x - cx, y - cy) - r
            if d < c:
                c = d
        for edges, (_, grow) in zip(self.edges, self.polygons, strict=True):
            d = poly_signed_distance(edges, x, y) - grow
            if d < c:
                c = d
        return c

    def is_valid(self, x: float, y: float) -> bool:
        """Whether the robot centre may be at (x, y) (grid fast path, exact otherwise)."""
        h = self.clear_res
        ix = int((x - self.bounds[0]) / h)
        iy = int((y - self.bounds[1]) / h)
        if 0 <= ix < self.nx and 0 <= iy < self.ny:
            c = self.clear[iy * self.nx + ix]
            hd = HALF_DIAGONAL * h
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
        if 0 <= ix < self.nx and 0 <= iy < self.ny:
            # the disc of radius ``half`` around the midpoint holds the whole segment; it
            # is free when the midpoint cell's clearance exceeds half + the half-diagonal
            if self.clear[iy * self.nx + ix] - HALF_DIAGONAL * h >= half:
                return True
        if not (self.is_valid(x1, y1) and self.is_valid(x2, y2)):
            return False
        # both endpoints are in the (convex) shrunk map, so the whole segment is
        lo_x = min(x1, x2)
        hi_x = max(x1, x2)
        lo_y = min(y1, y2)
        hi_y = max(y1, y2)
        for cx, cy, r in self.discs:
            if cx < lo_x - r or cx > hi_x + r or cy < lo_y - r or cy > hi_y + r:
                continue
            if seg_point_dist(x1, y1, x2, y2, cx, cy) < r:
                return False
        for edges, (_, grow) in zip(self.edges, self.polygons, strict=True):
            bx0, by0, bx1, by1 = edges[1]
            if hi_x < bx0 - grow or lo_x > bx1 + grow or hi_y < by0 - grow or lo_y > by1 + grow:
                continue
            for ax, ay, bx, by in edges[0]:
                if seg_seg_dist(x1, y1, x2, y2, ax, ay, bx, by) < grow:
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
        for edges, (_, grow), lbl in zip(self.edges, self.polygons, self.polygon_labels,
                                         strict=True):
            if poly_signed_distance(edges, x, y) < grow:
                return lbl
        return None
