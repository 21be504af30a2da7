"""OOPs and gaze spaces (eqs 13-19, 25): hand values, residuals, invariances, filters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_social import (
    OOP,
    SocialParams,
    analyse_scene,
    arrive_rate,
    damping,
    gaze_centre,
    load_scenario,
    observation_positions,
)
from ompl_social.model.observation import gaze_points, oop_residual


def rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def test_eq_14_15_16_damping():
    p = SocialParams()
    group = np.array([[0.0, 0.0], [2.0, 0.0]])
    xi = damping([1.0, 1.0], group, p)
    # angles from members to O: 45 and 135 deg -> circular mean 90 deg, Arg = 270 deg
    amp = p.beta * math.exp(-2) / 2
    assert xi == pytest.approx(amp * np.array([math.cos(1.5 * math.pi), math.sin(1.5 * math.pi)]))
    assert np.linalg.norm(xi) == pytest.approx(abs(amp))
    # circular, not arithmetic, mean: angles 170 and -170 deg average to 180 deg
    g2 = np.array([[1.0, -math.tan(math.radians(10))], [1.0, math.tan(math.radians(10))]])
    xi2 = damping([0.0, 0.0], g2, SocialParams(beta=-1.0))
    ang = math.atan2(xi2[1], xi2[0])  # direction of the vector: Arg + pi (beta < 0) = 180 deg
    assert abs(math.remainder(ang - math.pi, 2 * math.pi)) < 1e-9


def test_eq_17_18_19_gaze():
    p = SocialParams(gaze_r=0.05)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, math.pi / 2]])
    assert gaze_points(poses, p) == pytest.approx(np.array([[0.05, 0.0], [1.0, 0.05]]))
    assert gaze_centre(poses, p) == pytest.approx([0.525, 0.025])


def test_eq_25_arrive_rate():
    o = OOP(0, (0,), np.array([1.0, 0.0]), math.pi, np.zeros(2), 1.0, 0.0, np.zeros(2))
    assert arrive_rate([1.0, 0.0, math.pi], o) == pytest.approx(1.0)
    expected = math.exp(-(0.1**2 + 0.2**2 + math.sin(0.1) ** 2))
    assert arrive_rate([1.1, 0.2, math.pi + 0.1], o) == pytest.approx(expected)
    # sin^2 is pi-periodic: facing away scores like facing the group (as eq 25 is printed)
    assert arrive_rate([1.0, 0.0, 0.0], o) == pytest.approx(1.0)
    assert arrive_rate([1.0, 0.0, math.pi / 2], o) == pytest.approx(math.exp(-1))


def test_lone_person_oop_closed_form_and_social_distance():
    p = SocialParams()
    person = np.array([[2.0, 3.0, math.radians(30)]])
    (cands,) = observation_positions(person, [0], p)
    assert len(cands) == 1
    c = cands[0]
    # on the axis: |V| = 2|alpha| / (d/L)^3 = |beta| e^-1  =>  d = L (2|alpha| e / |beta|)^(1/3)
    d = p.length_scale * (2 * abs(p.alpha) * math.e / abs(p.beta)) ** (1 / 3)
    expected = person[0, :2] + d * np.array([math.cos(person[0, 2]), math.sin(person[0, 2])])
    assert c.position == pytest.approx(expected, abs=1e-9)
    assert 1.0 <= d <= 1.5
    # the robot faces the person
    assert abs(math.remainder(c.heading - (person[0, 2] + math.pi), 2 * math.pi)) < 1e-9
    assert c.gaze_radius == pytest.approx(d - p.gaze_r)
    assert c.residual < 1e-9
    # the paper's literal values put it 4.7 m ahead (docs/design.md, "Length scale")
    (lit,) = observation_positions(person, [0], SocialParams.paper_literal())
    assert np.linalg.norm(lit[0].position - person[0, :2]) == pytest.approx(4.71, abs=0.01)


def test_every_builtin_oop_solves_eq_13_and_is_admissible():
    for name in ("default", "sta6_dyn0", "sta10_dyn0", "sta6_dyn1", "sta6_dyn2"):
        sc = load_scenario(name)
        a = analyse_scene(sc)
        assert all(a.oops), f"{name}: a group has no OOP"
        for k, cands in enumerate(a.oops):
            members = a.members(k)
            for c in cands:
                res = oop_residual(c.position, a.poses[members], a.params)
                assert np.linalg.norm(res) < 1e-8
                assert np.linalg.norm(res) == pytest.approx(c.residual, abs=1e-10)
                d = np.hypot(*(a.poses[:, :2] - c.position).T)
                assert d.min() >= a.params.personal_radius + sc.robot.radius
                assert sc.in_bounds(c.position[None, :], pad=sc.robot.radius)[0]
                for g in a.gaze_spaces:
                    if g.group != k:
                        assert np.linalg.norm(c.position - g.centre) >= g.radius
            # ranked by distance from the robot
            dist = [np.linalg.norm(c.position - sc.robot_pose[:2]) for c in cands]
            assert dist == sorted(dist)


def test_ranking_follows_the_robot():
    poses = np.array([[0.0, 0.0, 0.0], [1.4, 0.0, math.pi]])
    below = observation_positions(poses, [0, 0], robot=[0.7, -5.0])[0]
    above = observation_positions(poses, [0, 0], robot=[0.7, 5.0])[0]
    assert len(below) == len(above) == 2
    assert below[0].position[1] < 0 < above[0].position[1]


def test_obstacle_filter_removes_candidates():
    sc = load_scenario("default")
    a = analyse_scene(sc)
    # G1 (p1, p2) has two roots, below and above the pair; put an obstacle on the lower one
    lower = min(a.oops[0], key=lambda c: c.position[1])
    from dataclasses import replace

    from ompl_social import Circle

    blocked = replace(sc, obstacles=sc.obstacles + (Circle(*lower.position, 0.3, 0.1),))
    b = analyse_scene(blocked)
    assert all(np.linalg.norm(c.position - lower.position) > 1e-6 for c in b.oops[0])
    assert len(b.oops[0]) == len(a.oops[0]) - 1


@given(angle=st.floats(-math.pi, math.pi), dx=st.floats(-4, 4), dy=st.floats(-4, 4),
       seed=st.integers(0, 2**16))
@settings(max_examples=25, deadline=None)
def test_oops_rotate_translate_and_permute_with_the_scene(angle, dx, dy, seed):
    poses = np.array([[0.0, 0.0, 0.2], [1.3, 0.1, math.pi + 0.1], [5.0, 1.0, 2.0],
                      [5.2, -2.0, 0.0]])
    labels = np.array([0, 0, 1, 2])
    robot = np.array([2.0, -3.0])
    R = rot(angle)
    perm = np.random.default_rng(seed).permutation(len(poses))
    moved = poses.copy()
    moved[:, :2] = poses[:, :2] @ R.T + [dx, dy]
    moved[:, 2] += angle
    # relabel groups in the permuted order (group ids follow the first member)
    lab_p = labels[perm]
    _, first = np.unique(lab_p, return_index=True)
    remap = {int(lab_p[i]): k for k, i in enumerate(sorted(first))}
    lab_p = np.array([remap[int(v)] for v in lab_p])
    a = observation_positions(poses, labels, robot=robot)
    b = observation_positions(moved[perm], lab_p, robot=robot @ R.T + [dx, dy])
    for g in range(3):
        gb = remap[g]
        assert len(a[g]) == len(b[gb])
        for ca, cb in zip(a[g], b[gb], strict=True):
            assert cb.position == pytest.approx(ca.position @ R.T + [dx, dy], abs=1e-6)
            assert abs(math.remainder(cb.heading - ca.heading - angle, 2 * math.pi)) < 1e-6
            assert cb.gaze_radius == pytest.approx(ca.gaze_radius, abs=1e-6)
            assert sorted(perm[list(cb.members)].tolist()) == list(ca.members)


def test_mutual_gaze_conflict_keeps_every_group_observable():
    """At t = 60 s on `default`, seen from (12.1, 11.1), G2's nearest candidate and m2's only
    OOP lie in each other's gaze spaces; G2 has alternatives, so it gives way."""
    sc = load_scenario("default")
    robot = np.array([12.1, 11.1, 0.0])
    a = analyse_scene(sc, t=60.0, robot=robot)
    b = analyse_scene(sc, t=60.0, robot=robot)
    assert all(a.oops), [len(c) for c in a.oops]
    for ca, cb in zip(a.oops, b.oops, strict=True):
        assert [c.position.tolist() for c in ca] == [c.position.tolist() for c in cb]
    best = [c[0] for c in a.oops]
    for k, cands in enumerate(a.oops):
        for c in cands:
            for j, other in enumerate(best):
                if j != k:
                    assert np.linalg.norm(c.position - other.gaze_centre) >= (
                        other.gaze_radius + sc.robot.radius)


_SHAPES = ("point", "near_point", "row", "same_way", "free")


@st.composite
def _groups(draw):
    """One group of 1-7 people in a degenerate or a free shape (SocialParams.oop_reach)."""
    n = draw(st.integers(1, 7))
    shape = draw(st.sampled_from(_SHAPES))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    c = rng.uniform(-5, 5, 2)
    if shape == "point":
        xy = np.repeat(c[None, :], n, axis=0)
    elif shape == "near_point":
        xy = c + rng.normal(0, draw(st.sampled_from([1e-9, 1e-4, 0.01, 0.1])), (n, 2))
    elif shape == "row":
        xy = c + np.outer(np.arange(n) * draw(st.floats(0.0, 1.5)), [1.0, 0.3])
    else:
        xy = c + rng.uniform(-1.5, 1.5, (n, 2))
    same = shape == "same_way" or draw(st.booleans())
    heading = np.full(n, rng.uniform(-np.pi, np.pi)) if same else rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([xy, heading])


@pytest.mark.parametrize("reach", [2.0, SocialParams().oop_reach])
@given(poses=_groups())
@settings(max_examples=80, deadline=None)
def test_any_group_has_oops_within_reach_and_a_bounded_gaze_radius(reach, poses):
    # reach 2 m cuts real roots (pairs face to face: 1.8 m; groups of four: up to 5.5 m)
    p = SocialParams(oop_reach=reach)
    (cands,) = observation_positions(poses, np.zeros(len(poses), dtype=int), p)
    xy = poses[:, :2]
    diameter = float(np.max(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))))
    for c in cands:
        gap = float(np.min(np.hypot(*(xy - c.position).T)))
        assert p.personal_radius < gap <= p.oop_reach + 1e-9
        assert c.gaze_radius <= diameter + p.gaze_r + p.oop_reach + 1e-9
        assert np.all(np.isfinite(c.position)) and math.isfinite(c.heading)


def test_five_people_at_one_point_have_no_far_oop():
    for headings in ([0.0] * 5, [0.0, 1.0, 2.0, 3.0, 4.0], [0.3] * 3):
        poses = np.array([[5.0, 5.0, h] for h in headings])
        (cands,) = observation_positions(poses, np.zeros(len(poses), dtype=int))
        assert all(np.hypot(*(c.position - 5.0)) <= SocialParams().oop_reach for c in cands)
    # a reach shorter than the lone person's root (1.18 m ahead) leaves no OOP at all
    lone = observation_positions([[0.0, 0.0, 0.0]], [0], SocialParams(oop_reach=1.0))
    assert lone == [[]]
    with pytest.raises(ValueError, match="oop_reach must exceed personal_radius"):
        SocialParams(oop_reach=0.3)
