"""Planar geometry shared by the scenario checks, the OOP filters and the validity checker.

Obstacles carry a reactive margin: the paper's reactive boundary B_k lies ``margin`` outside
the real border O_k (Section II, "J_O_k subset of J_B_k"). All functions are vectorised
over query points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_social.arrays import FloatArray

__all__ = [
    "Circle",
    "Polygon",
    "Obstacle",
    "Workspace",
    "signed_distance",
    "obstacle_clearance",
    "segment_point_distance",
]


@dataclass(frozen=True)
class Circle:
    """A disc obstacle: centre (x, y), radius and reactive margin, in metres."""

    x: float
    y: float
    radius: float
    margin: float = 0.0

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Signed distance of ``points`` (m, 2) to the real border (negative inside)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.hypot(p[:, 0] - self.x, p[:, 1] - self.y) - self.radius

    def translated(self, dx: float, dy: float) -> Circle:
        return Circle(self.x + dx, self.y + dy, self.radius, self.margin)


@dataclass(frozen=True)
class Polygon:
    """A simple polygon obstacle: vertices (k, 2) in order, and reactive margin."""

    vertices: tuple[tuple[float, float], ...]
    margin: float = 0.0

    @property
    def array(self) -> FloatArray:
        return np.asarray(self.vertices, dtype=float)

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Signed distance of ``points`` (m, 2) to the real border (negative inside).

        Examples
        --------
        >>> square = Polygon(((0, 0), (2, 0), (2, 2), (0, 2)))
        >>> square.signed_distance([[1.0, 1.0], [3.0, 1.0]]).tolist()
        [-1.0, 1.0]
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        v = self.array
        a = v
        b = np.roll(v, -1, axis=0)
        d = segment_point_distance(a[None, :, :], b[None, :, :], p[:, None, :]).min(axis=1)
        out: FloatArray = np.where(_inside_polygon(p, v), -d, d)
        return out

    def translated(self, dx: float, dy: float) -> Polygon:
        return Polygon(tuple((x + dx, y + dy) for x, y in self.vertices), self.margin)


Obstacle = Circle | Polygon


def segment_point_distance(a: ArrayLike, b: ArrayLike, p: ArrayLike) -> FloatArray:
    """Distance from points ``p`` to segments ``a``-``b`` (broadcast over leading axes)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    p = np.asarray(p, dtype=float)
    ab = b - a
    ap = p - a
    denom = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", ap, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    dist: FloatArray = np.linalg.norm(p - closest, axis=-1)
    return dist


def _inside_polygon(p: FloatArray, v: FloatArray) -> NDArray[np.bool_]:
    """Even-odd rule point-in-polygon test, vectorised over points (m, 2)."""
    x, y = p[:, 0:1], p[:, 1:2]
    x1, y1 = v[:, 0][None, :], v[:, 1][None, :]
    x2, y2 = np.roll(v[:, 0], -1)[None, :], np.roll(v[:, 1], -1)[None, :]
    crosses = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    inside: NDArray[np.bool_] = (np.count_nonzero(crosses & (x < xint), axis=1) % 2) == 1
    return inside


def signed_distance(
    points: ArrayLike, obstacles: tuple[Obstacle, ...] | list[Obstacle]
) -> FloatArray:
    """Smallest signed distance of each point (m, 2) to any obstacle's real border.

    Returns ``inf`` for every point when there are no obstacles.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.full(len(p), np.inf)
    for ob in obstacles:
        out = np.minimum(out, ob.signed_distance(p))
    return out


def obstacle_clearance(
    points: ArrayLike, obstacles: tuple[Obstacle, ...] | list[Obstacle]
) -> FloatArray:
    """Distance of each point (m, 2) outside the nearest reactive boundary B_k.

    Negative inside some B_k (the real border grown by its margin).

    Examples
    --------
    >>> disc = Circle(0.0, 0.0, radius=1.0, margin=0.5)
    >>> obstacle_clearance([[3.0, 0.0], [1.2, 0.0]], [disc]).round(6).tolist()
    [1.5, -0.3]
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.full(len(p), np.inf)
    for ob in obstacles:
        out = np.minimum(out, ob.signed_distance(p) - ob.margin)
    return out


@dataclass(frozen=True)
class Workspace:
    """Where the robot may stand: the map's bounds, its obstacles and the robot's radius.

    The part of a scene that the model's admissibility filters need (eqs 13-19: an OOP must
    hold the robot's disc), without the people or the rest of a scenario.

    Examples
    --------
    >>> ws = Workspace((0.0, 0.0, 4.0, 3.0), (Circle(2.0, 1.5, 0.5),), robot_radius=0.25)
    >>> ws.holds_robot([[0.2, 1.0], [1.0, 1.0], [2.0, 0.8]]).tolist()
    [False, True, False]
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = ()
    robot_radius: float = 0.0

    def holds_robot(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether the robot's disc at each point (m, 2) lies inside the map and clear of
        every obstacle's reactive boundary."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        r = self.robot_radius
        xmin, ymin, xmax, ymax = self.bounds
        ok: NDArray[np.bool_] = ((p[:, 0] >= xmin + r) & (p[:, 0] <= xmax - r)
                                 & (p[:, 1] >= ymin + r) & (p[:, 1] <= ymax - r))
        if self.obstacles:
            ok &= obstacle_clearance(p, self.obstacles) >= r
        return ok
