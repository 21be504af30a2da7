"""The dipole proxemics field (eqs 7-12): hand values, gradient identity, invariances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ompl_social import ProxemicsField, SocialParams
from ompl_social.model.proxemics import dipole

LITERAL = SocialParams(length_scale=1.0, personal_radius=0.05)


def rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def test_eqs_7_8_hand_values():
    alpha = -615.0
    # (x, y) = (1, 1): r^5 = 2^2.5
    m = dipole([[1.0, 1.0]], alpha)[0]
    assert m[0] == pytest.approx(alpha * (2 - 1) / 2**2.5)
    assert m[1] == pytest.approx(alpha * 3 / 2**2.5)
    # (x, y) = (2, -1): 2x^2 - y^2 = 7, 3xy = -6, r^5 = 5^2.5
    m = dipole([[2.0, -1.0]], alpha)[0]
    assert m.tolist() == pytest.approx([alpha * 7 / 5**2.5, alpha * -6 / 5**2.5])


def test_person_field_is_the_rotated_dipole():
    # a person at (1, 2) facing +y: 1 m ahead is (1, 3), in their frame (1, 0) -> M = (2a, 0)
    f = ProxemicsField(np.array([[1.0, 2.0, math.pi / 2]]), LITERAL)
    v = f.at(np.array([[1.0, 3.0]]))[0]
    assert v == pytest.approx([0.0, 2 * LITERAL.alpha], abs=1e-9)
    # 2 m to the person's left is (-1, 2), in their frame (0, 2): M = (-a/8, 0) -> world (0, -a/8)
    v = f.at(np.array([[-1.0, 2.0]]))[0]
    assert v == pytest.approx([0.0, -LITERAL.alpha / 8], abs=1e-9)


def test_length_scale_evaluates_at_offset_over_L():
    p = SocialParams(length_scale=0.25, personal_radius=0.05)
    f = ProxemicsField(np.array([[0.0, 0.0, 0.0]]), p)
    # 1 m ahead = 4 model units: M = 2a / 4^3
    assert f.at(np.array([[1.0, 0.0]]))[0] == pytest.approx([2 * p.alpha / 64, 0.0])


def potential(q: np.ndarray) -> np.ndarray:
    r = np.hypot(q[..., 0], q[..., 1])
    return q[..., 0] / r**3


@given(x=st.floats(-3, 3), y=st.floats(-3, 3), th=st.floats(-math.pi, math.pi),
       L=st.sampled_from([1.0, 0.25, 0.5]))
@settings(max_examples=60, deadline=None)
def test_field_is_minus_alpha_grad_potential(x, y, th, L):
    """In the person's frame the field is -alpha * L * grad_q (x'/r'^3) with q' = q / L."""
    p = SocialParams(length_scale=L, personal_radius=0.01)
    q = np.array([x, y])
    assume(np.hypot(x, y) >= 0.3)  # the finite difference needs distance from the pole
    person = np.array([[0.4, -0.7, th]])
    world = person[0, :2] + rot(th) @ q
    v = ProxemicsField(person, p).at(world[None, :])[0]
    v_local = rot(th).T @ v
    h = 1e-6
    grad = np.array([
        (potential((q + [h, 0]) / L) - potential((q - [h, 0]) / L)) / (2 * h),
        (potential((q + [0, h]) / L) - potential((q - [0, h]) / L)) / (2 * h),
    ])
    expected = -p.alpha * L * grad
    assert v_local == pytest.approx(expected, rel=1e-5, abs=1e-6 * np.abs(expected).max())


def test_superposition_and_groups():
    poses = np.array([[0, 0, 0.3], [1.5, 0.2, 2.0], [4, 4, -1.0]])
    f = ProxemicsField(poses)
    pts = np.random.default_rng(0).uniform(-2, 6, (50, 2))
    total = sum(ProxemicsField(poses[i:i + 1]).at(pts) for i in range(3))
    assert f.at(pts) == pytest.approx(total)
    assert f.at(pts, members=[0, 1]) == pytest.approx(f.per_person(pts)[:2].sum(axis=0))
    assert f.per_person(pts).shape == (3, 50, 2)


def test_singularity_is_guarded():
    p = SocialParams()
    f = ProxemicsField(np.array([[1.0, 1.0, 0.7]]), p)
    pts = np.array([[1.0, 1.0], [1.0 + 1e-9, 1.0], [1.1, 1.05]])
    v = f.at(pts)
    assert np.all(np.isfinite(v))
    assert v[0].tolist() == [0.0, 0.0]
    # inside the personal radius the magnitude is held at its value on the circle
    edge = 1.0 + p.personal_radius
    cap = f.magnitude(np.array([[edge, 1.0]]))[0]
    assert f.magnitude(pts[1:2])[0] == pytest.approx(cap)


def test_rejects_nan():
    with pytest.raises(ValueError, match="finite"):
        ProxemicsField(np.array([[0.0, np.nan, 0.0]]))


@given(angle=st.floats(-math.pi, math.pi), dx=st.floats(-5, 5), dy=st.floats(-5, 5))
@settings(max_examples=40, deadline=None)
def test_rotating_and_translating_the_scene_transforms_the_field(angle, dx, dy):
    poses = np.array([[0, 0, 0.3], [1.5, 0.2, 2.0], [3, -1, -1.0]])
    pts = np.random.default_rng(1).uniform(-3, 4, (30, 2))
    R = rot(angle)
    moved = poses.copy()
    moved[:, :2] = poses[:, :2] @ R.T + [dx, dy]
    moved[:, 2] = poses[:, 2] + angle
    v = ProxemicsField(poses).at(pts)
    v2 = ProxemicsField(moved).at(pts @ R.T + [dx, dy])
    assert v2 == pytest.approx(v @ R.T, rel=1e-7, abs=1e-9)
