"""Seeded synthetic plazas: crowds of standing groups at a given density, for scale tests.

A plaza of ``n`` people is a square map of side ``sqrt(area_per_person * n)`` (about one
person per 12 m^2 by default) holding groups of one to four people. The members of a group
stand on a circle (an F-formation's o-space: Kendon 1990, "Conducting Interaction") facing
its centre with a little jitter; someone alone faces a random direction. Group circles keep
a free margin from each other and from the map's edge, and the robot stands in the corner
``(xmin + 1, ymin + 1)`` with a clear disc around it.

Examples
--------
>>> sc = plaza(10, seed=1)
>>> len(sc.people), sc.bounds[2] == round(math.sqrt(120.0), 6)
(10, True)
>>> plaza(10, seed=1).poses().tolist() == sc.poses().tolist()   # seeded
True
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ompl_social.errors import OmplSocialError
from ompl_social.model.params import SocialParams
from ompl_social.scene.scenario import MAX_MAP_SIDE, MAX_PEOPLE, Person, Robot, Scenario

__all__ = ["plaza", "plaza_groups", "PlazaError"]

#: Probabilities of groups of 1, 2, 3 and 4 people.
GROUP_SIZES = (0.35, 0.35, 0.2, 0.1)


class PlazaError(OmplSocialError, ValueError):
    """A plaza that cannot be generated (bad size, density or margins)."""


def _o_space_radius(size: int) -> float:
    """Radius (m) of the circle the members of a group of ``size`` stand on."""
    return 0.0 if size == 1 else 0.35 + 0.15 * size


def plaza_groups(n: int, seed: int = 0) -> list[int]:
    """Sizes of the groups of a plaza of ``n`` people (seeded; they sum to ``n``)."""
    rng = np.random.default_rng([seed, 0])
    sizes: list[int] = []
    left = n
    while left > 0:
        s = int(rng.choice(4, p=GROUP_SIZES)) + 1
        s = min(s, left)
        sizes.append(s)
        left -= s
    return sizes


def _place(radii: list[float], side: float, robot: tuple[float, float], gap: float,
           rng: np.random.Generator) -> NDArray[np.float64]:
    """Centres of discs of ``radii`` (largest first) with ``gap`` between them (rejection)."""
    centres = np.zeros((len(radii), 2))
    placed = 0
    for i, r in enumerate(radii):
        lo = r + 1.0
        for _ in range(2000):
            c = rng.uniform(lo, side - lo, size=2)
            if math.hypot(c[0] - robot[0], c[1] - robot[1]) < r + 2.5:
                continue
            if placed:
                d = np.hypot(*(centres[:placed] - c).T) - np.asarray(radii[:placed])
                if np.any(d < r + gap):
                    continue
            break
        else:
            raise PlazaError(f"plaza: no room for group {i + 1} of {len(radii)} on a "
                             f"{side:.1f} m map (lower the density)")
        centres[placed] = c
        placed += 1
    return centres


def plaza(n: int, seed: int = 0, *, area_per_person: float = 12.0, gap: float = 1.6,
          params: SocialParams | None = None) -> Scenario:
    """A seeded plaza of ``n`` standing people (module docstring).

    Parameters
    ----------
    n : int
        Number of people, >= 1.
    seed : int
        Seed of the layout.
    area_per_person : float
        Map area per person (m^2); the map's side is ``sqrt(area_per_person * n)``.
    gap : float
        Free distance (m) between any two group circles.
    params : SocialParams, optional
        Model parameters of the scenario (Table I by default).

    Raises
    ------
    PlazaError
        ``n`` or ``area_per_person`` out of range, or the groups do not fit.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_PEOPLE:
        raise PlazaError(f"plaza: number of people must be an integer in 1..{MAX_PEOPLE}, "
                         f"got {n!r}")
    if not (math.isfinite(area_per_person) and area_per_person >= 4.0):
        raise PlazaError(f"plaza: area_per_person must be a number >= 4 m^2, "
                         f"got {area_per_person!r}")
    if not (math.isfinite(gap) and gap >= 0.0):
        raise PlazaError(f"plaza: gap must be a number >= 0 m, got {gap!r}")
    side = round(math.sqrt(area_per_person * n), 6)
    if side > MAX_MAP_SIDE or n > MAX_PEOPLE:
        raise PlazaError(f"plaza: {n} people at {area_per_person:g} m^2 each need a "
                         f"{side:.0f} m map; a scene holds at most {MAX_PEOPLE} people on a "
                         f"{MAX_MAP_SIDE:g} m map")
    sizes = sorted(plaza_groups(int(n), seed), reverse=True)
    rng = np.random.default_rng([seed, 1])
    radii = [_o_space_radius(s) + (0.0 if s == 1 else 0.3) for s in sizes]
    robot = (1.0, 1.0)
    centres = _place(radii, side, robot, gap, rng)
    people: list[Person] = []
    for s, c in zip(sizes, centres, strict=True):
        r = _o_space_radius(s)
        if s == 1:
            people.append(Person(f"p{len(people) + 1}", float(c[0]), float(c[1]),
                                 float(rng.uniform(-math.pi, math.pi))))
            continue
        a0 = rng.uniform(0.0, 2 * math.pi)
        for j in range(s):
            a = a0 + 2 * math.pi * j / s + rng.normal(0.0, 0.1)
            h = math.atan2(-math.sin(a), -math.cos(a)) + rng.normal(0.0, 0.1)
            people.append(Person(f"p{len(people) + 1}", float(c[0] + r * math.cos(a)),
                                 float(c[1] + r * math.sin(a)), float(h)))
    return Scenario(f"plaza{n}", (0.0, 0.0, side, side), (), tuple(people),
                    Robot(*robot), params or SocialParams(), source=f"<plaza n={n} seed={seed}>")
