"""Group clustering: eqs 1-6 (paper method) and the motion-aware pair score."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from support import DATA

from ompl_social.experiments.evaluation import read_frames, score_frames
from ompl_social.model.grouping import (
    ClusterKind,
    canonical_labels,
    cluster_groups,
    cluster_kinds,
    motion_coherence,
    pair_confidence,
    social_relevance,
    spatial_confidence,
)
from ompl_social.model.params import SocialParams

P = SocialParams()


def eta_of(sr: float) -> float:
    return 1.0 - math.exp(-P.a * sr**P.b)


# --- eq 3 and eq 5 by hand -------------------------------------------------------------

def test_facing_each_other_one_metre():
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, np.pi]])
    sr = social_relevance(poses)
    assert sr[0, 1] == pytest.approx((1 + P.c) ** 2)
    assert sr[1, 0] == pytest.approx(sr[0, 1])
    assert spatial_confidence(poses)[0, 1] == pytest.approx(eta_of((1 + P.c) ** 2))
    assert eta_of((1 + P.c) ** 2) > P.a_thres
    assert cluster_groups(poses, method="paper").tolist() == [0, 0]


@pytest.mark.parametrize("d", [1.0, 2.0])
def test_perpendicular_headings_give_c_squared(d):
    # both look along +y, standing side by side on the x axis: cos thA = cos thB = 0
    poses = np.array([[0.0, 0.0, np.pi / 2], [d, 0.0, np.pi / 2]])
    assert social_relevance(poses)[0, 1] == pytest.approx(P.c**2 / d**2)


@pytest.mark.parametrize("d", [0.5, 1.0, 3.0])
def test_back_to_back_gives_c_squared_over_d_squared(d):
    poses = np.array([[0.0, 0.0, np.pi], [d, 0.0, 0.0]])
    sr = social_relevance(poses)[0, 1]
    assert sr == pytest.approx(P.c**2 / d**2)
    assert spatial_confidence(poses)[0, 1] == pytest.approx(eta_of(P.c**2 / d**2))
    assert cluster_groups(poses, method="paper").tolist() == [0, 1]


def test_one_facing_the_others_back():
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])  # 0 looks at 1's back
    assert social_relevance(poses)[0, 1] == pytest.approx((1 + P.c) * P.c / 4)


def test_oblique_heading_uses_cosine():
    th = np.pi / 3  # cos = 1/2
    poses = np.array([[0.0, 0.0, th], [1.5, 0.0, np.pi]])
    assert social_relevance(poses)[0, 1] == pytest.approx((0.5 + P.c) * (1 + P.c) / 1.5**2)


def test_threshold_is_inclusive():
    poses = np.array([[0.0, 0.0, 0.3], [1.7, 0.2, 2.9]])
    eta = float(spatial_confidence(poses)[0, 1])
    assert cluster_groups(poses, threshold=eta, method="paper").tolist() == [0, 0]
    assert cluster_groups(poses, threshold=np.nextafter(eta, 1.0),
                          method="paper").tolist() == [0, 1]


def test_chain_connects_through_components():
    # 0-1 and 1-2 face each other, 0 and 2 do not: one group by connectivity (Fig. 3)
    poses = np.array([[0.0, 0.0, 0.0], [0.8, 0.4, 3 * np.pi / 4], [-0.2, 1.5, -0.5]])
    eta = spatial_confidence(poses)
    assert eta[0, 2] < P.a_thres <= min(eta[0, 1], eta[1, 2])
    assert cluster_groups(poses, method="paper").tolist() == [0, 0, 0]


def test_empty_and_single():
    assert cluster_groups(np.zeros((0, 3))).tolist() == []
    assert cluster_groups([[1.0, 2.0, 0.0]]).tolist() == [0]


def test_input_not_modified():
    rng = np.random.default_rng(3)
    poses = rng.uniform(-3, 3, (7, 3))
    vel = rng.uniform(-1, 1, (7, 2))
    p0, v0 = poses.copy(), vel.copy()
    cluster_groups(poses, velocities=vel)
    pair_confidence(poses, velocities=vel)
    cluster_groups(poses)
    assert np.array_equal(poses, p0) and np.array_equal(vel, v0)


@pytest.mark.parametrize("bad", [np.zeros((3, 2)), np.zeros(3), np.zeros((2, 3, 1)),
                                 [[0.0, 0.0, np.nan], [1.0, 0.0, 0.0]],
                                 [[0.0, np.inf, 0.0]]])
def test_bad_poses_raise(bad):
    with pytest.raises(ValueError):
        cluster_groups(bad)


def test_bad_velocities_and_methods_raise():
    poses = np.zeros((2, 3))
    poses[1, 0] = 1.0
    with pytest.raises(ValueError, match="shape"):
        cluster_groups(poses, velocities=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        cluster_groups(poses, velocities=[[0.0, np.nan], [0.0, 0.0]])
    with pytest.raises(ValueError, match="needs velocities"):
        cluster_groups(poses, method="motion")
    with pytest.raises(ValueError, match="unknown clustering method"):
        cluster_groups(poses, method="dbscan")


def test_canonical_labels():
    assert canonical_labels([7, 7, 3, 9, 3]).tolist() == [0, 0, 1, 2, 1]


def test_cluster_kinds():
    kinds = cluster_kinds([0, 0, 1, 2], [[1, 0], [1, 0], [0, 0], [0.5, 0]])
    assert kinds == {0: ClusterKind.DYNAMIC_GROUP, 1: ClusterKind.STATIC_INDIVIDUAL,
                     2: ClusterKind.DYNAMIC_INDIVIDUAL}


# --- motion-aware method -------------------------------------------------------------

def test_motion_coherence_by_hand():
    poses = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    vel = [[1.0, 0.0], [1.0, 0.5]]
    m = motion_coherence(poses, vel)
    expect = math.exp(-1 / (2 * P.motion_distance**2) - 0.25 / (2 * P.motion_speed**2))
    assert m[0, 1] == pytest.approx(expect) and m[1, 0] == pytest.approx(expect)
    eta = spatial_confidence(poses)[0, 1]
    w = P.motion_heading_weight
    assert pair_confidence(poses, velocities=vel)[0, 1] == pytest.approx(
        1 - (1 - w * eta) * (1 - expect))


def test_walking_abreast_joined_only_by_motion():
    # friends walking side by side, 0.8 m apart, same velocity: the paper never joins them
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.8, 0.0]])
    vel = np.array([[1.2, 0.0], [1.2, 0.0]])
    assert cluster_groups(poses, method="paper").tolist() == [0, 1]
    assert cluster_groups(poses, velocities=vel, method="motion").tolist() == [0, 0]
    assert cluster_groups(poses, velocities=vel).tolist() == [0, 0]  # default (auto)
    assert cluster_groups(poses, velocities=vel, method="paper").tolist() == [0, 1]


def test_walkers_passing_in_opposite_directions_stay_apart():
    # strangers passing 1 m apart, looking straight at each other's path
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.3, np.pi]])
    vel = np.array([[1.2, 0.0], [-1.2, 0.0]])
    assert cluster_groups(poses, method="paper").tolist() == [0, 0]  # eqs 1-6 join them
    assert cluster_groups(poses, velocities=vel).tolist() == [0, 1]


def test_static_member_keeps_paper_confidence_exactly():
    rng = np.random.default_rng(11)
    poses = rng.uniform(-2, 2, (9, 3))
    vel = rng.uniform(-1.5, 1.5, (9, 2))
    vel[:4] *= 0.05  # four people standing still
    speed = np.hypot(vel[:, 0], vel[:, 1])
    static = speed < P.static_speed
    assert static.sum() >= 4
    eta = spatial_confidence(poses)
    eta_m = pair_confidence(poses, velocities=vel)
    mask = static[:, None] | static[None, :]
    assert np.array_equal(eta_m[mask], eta[mask])


_coord = st.floats(-5, 5, allow_nan=False, allow_infinity=False)
_angle = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)


@st.composite
def scenes(draw, moving=True):
    n = draw(st.integers(2, 8))
    poses = np.array([[draw(_coord), draw(_coord), draw(_angle)] for _ in range(n)])
    vmax = 1.5 if moving else P.static_speed * 0.99 / math.sqrt(2)
    v = st.floats(-vmax, vmax, allow_nan=False, allow_infinity=False)
    vel = np.array([[draw(v), draw(v)] for _ in range(n)])
    return poses, vel


def _away_from_threshold(eta: np.ndarray, thr: float, tol: float = 1e-7) -> bool:
    off = ~np.eye(len(eta), dtype=bool)
    return bool(np.all(np.abs(eta[off] - thr) > tol))


@settings(max_examples=60, deadline=None)
@given(scenes(moving=False))
def test_static_people_labels_identical_to_paper(scene):
    poses, vel = scene
    assert np.array_equal(cluster_groups(poses, velocities=vel, method="motion"),
                          cluster_groups(poses, method="paper"))


@settings(max_examples=60, deadline=None)
@given(scenes(), st.randoms(use_true_random=False), st.sampled_from(["paper", "motion"]))
def test_permuting_people_permutes_labels(scene, rnd, method):
    poses, vel = scene
    perm = np.array(rnd.sample(range(len(poses)), len(poses)))
    lab = cluster_groups(poses, velocities=vel, method=method)
    lab_p = cluster_groups(poses[perm], velocities=vel[perm], method=method)
    assert np.array_equal(lab_p, canonical_labels(lab[perm]))


@settings(max_examples=60, deadline=None)
@given(scenes(), _angle, _coord, _coord, st.sampled_from(["paper", "motion"]))
def test_rotating_and_translating_leaves_labels(scene, phi, tx, ty, method):
    poses, vel = scene
    eta = pair_confidence(poses, velocities=vel, method=method)
    assume(_away_from_threshold(eta, P.a_thres))
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s], [s, c]])
    moved = poses.copy()
    moved[:, :2] = poses[:, :2] @ rot.T + [tx, ty]
    moved[:, 2] = poses[:, 2] + phi
    assert np.array_equal(cluster_groups(moved, velocities=vel @ rot.T, method=method),
                          cluster_groups(poses, velocities=vel, method=method))


# --- real recordings -----------------------------------------------------------------

def _labels(name, method, params=P):
    frames, _, _ = read_frames(DATA / name)
    pred = [cluster_groups(f.poses, params, velocities=f.velocities, method=method)
            for f in frames]
    return [f.groups for f in frames], pred


def test_cocktail_party_paper_method_f1():
    truth, pred = _labels("cocktail_party.csv", "paper")
    s = score_frames(truth, pred, 2 / 3)
    assert s.f1 >= 0.75
    assert s.frames == 320


def test_zara01_motion_method_micro_f1():
    truth, pred = _labels("eth_ucy_zara01.csv", "motion")
    assert score_frames(truth, pred, 2 / 3).micro_f1 >= 0.85
    truth, pred = _labels("eth_ucy_zara01.csv", "paper")
    # the paper's rule alone misses people walking side by side
    assert score_frames(truth, pred, 2 / 3).micro_f1 < 0.6


def test_seq_hotel_motion_method_micro_f1():
    # a second street scene, not used to choose the motion defaults
    truth, pred = _labels("eth_ucy_seq_hotel.csv", "motion")
    s = score_frames(truth, pred, 2 / 3)
    assert s.frames == 1168
    assert s.micro_f1 >= 0.75
    truth, pred = _labels("eth_ucy_seq_hotel.csv", "paper")
    assert score_frames(truth, pred, 2 / 3).micro_f1 < 0.3


@pytest.mark.parametrize("bad", [float("nan"), 2.0, -0.1, float("inf")])
def test_a_threshold_outside_the_score_range_is_refused(bad):
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, np.pi]])
    with pytest.raises(ValueError, match=r"threshold must be a number in \[0, 1\]"):
        cluster_groups(poses, threshold=bad, method="paper")
