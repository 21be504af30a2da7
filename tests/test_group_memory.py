"""Group detection in bounded memory: no n x n matrix in cluster_groups, pairs
listed in chunks, a clear refusal beyond a documented size."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ompl_social.model import neighbours
from ompl_social.model.grouping import (
    DENSE_MAX,
    candidate_pairs,
    canonical_labels,
    cluster_groups,
    pair_confidence,
    spatial_confidence,
)
from ompl_social.model.neighbours import Components, count_pairs, pairs_within
from ompl_social.model.params import SocialParams


def crowd(n: int, density: float = 0.12, seed: int = 0, walking: float = 0.3):
    """n people uniformly at ``density`` per m^2, a fraction walking at ~1 m/s."""
    rng = np.random.default_rng(seed)
    side = np.sqrt(n / density)
    p = np.column_stack([rng.uniform(0, side, n), rng.uniform(0, side, n),
                         rng.uniform(-np.pi, np.pi, n)])
    v = np.zeros((n, 2))
    walk = rng.random(n) < walking
    v[walk] = rng.normal(0.0, 0.8, (int(walk.sum()), 2))
    return p, v


def dense_labels(p, v, method, thr):
    eta = pair_confidence(p, SocialParams(), velocities=v, method=method)
    _, lab = connected_components(csr_matrix(eta >= thr), directed=False)
    return canonical_labels(lab)


@pytest.mark.parametrize("method", ["paper", "motion"])
@pytest.mark.parametrize("thr", [0.3, 0.7, 0.95])
def test_chunked_pairs_give_the_dense_labels(monkeypatch, method, thr):
    p, v = crowd(400, density=0.5, seed=1)
    want = dense_labels(p, v, method, thr)
    assert len(np.unique(want)) < len(p)  # some groups: the comparison means something
    got = cluster_groups(p, velocities=v, method=method, threshold=thr)
    np.testing.assert_array_equal(got, want)
    monkeypatch.setattr(neighbours, "CHUNK_PAIRS", 37)  # many chunks, each a few pairs
    np.testing.assert_array_equal(
        cluster_groups(p, velocities=v, method=method, threshold=thr), want)


def test_fformations_and_auto_do_not_depend_on_the_chunk_size(monkeypatch):
    p, v = crowd(600, density=0.4, seed=2)
    whole = [cluster_groups(p, method="fformation"), cluster_groups(p, velocities=v)]
    monkeypatch.setattr(neighbours, "CHUNK_PAIRS", 50)
    chunked = [cluster_groups(p, method="fformation"), cluster_groups(p, velocities=v)]
    for a, b in zip(whole, chunked, strict=True):
        np.testing.assert_array_equal(a, b)


def test_pairs_within_lists_every_pair_once_in_chunks():
    xy = crowd(500, density=1.0, seed=3)[0][:, :2]
    want = {tuple(r) for r in cKDTree(xy).query_pairs(2.0, output_type="ndarray").tolist()}
    chunks = list(pairs_within(xy, 2.0, chunk=100))
    assert len(chunks) > 5
    got = np.concatenate(chunks)
    assert np.all(got[:, 0] < got[:, 1])
    assert len(got) == len(want) == count_pairs(cKDTree(xy), 2.0)
    assert {tuple(r) for r in got.tolist()} == want


def test_components_accumulate_over_chunks():
    comps = Components(6)
    comps.add(np.array([[4, 5]]))
    comps.add(np.array([[0, 4], [2, 3]]))
    comps.add(np.zeros((0, 2), dtype=np.int64))
    assert comps.labels().tolist() == [0, 1, 2, 2, 0, 0]


def test_twenty_thousand_people_without_an_n_by_n_matrix():
    p, v = crowd(20_000)
    tracemalloc.start()
    try:
        for method in ("auto", "paper", "motion", "fformation"):
            lab = cluster_groups(p, velocities=v, method=method)
            assert lab.shape == (20_000,) and 1 < len(np.unique(lab)) < 20_000
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # one n x n float64 matrix of 20 000 people is 3.2 GB
    assert peak < 200 * 2**20, f"peak {peak / 2**20:.0f} MiB"


def test_a_threshold_of_zero_is_one_group_without_listing_pairs():
    p, v = crowd(100_000)
    assert cluster_groups(p, method="paper", threshold=0.0).max() == 0
    assert cluster_groups(p, velocities=v, method="motion", threshold=0.0).max() == 0


def test_too_many_pairs_are_refused_before_listing_them(monkeypatch):
    p, v = crowd(30_000)
    # a threshold near 0 makes everyone within ~330 m a candidate: ~3e8 pairs
    with pytest.raises(ValueError, match=r"30000 people have .* pairs within .* m"):
        cluster_groups(p, method="paper", threshold=0.001)
    monkeypatch.setattr(neighbours, "MAX_PAIRS", 100)
    with pytest.raises(ValueError, match="more than 1e\\+02"):
        cluster_groups(crowd(300)[0], method="fformation")


def test_dense_matrices_refuse_large_frames():
    p, v = crowd(DENSE_MAX + 1)
    with pytest.raises(ValueError, match="n x n .* at most 5000 people"):
        spatial_confidence(p)
    with pytest.raises(ValueError, match="cluster_groups or candidate_pairs"):
        pair_confidence(p, velocities=v, method="motion")


def test_candidate_pairs_hold_every_edge_of_the_dense_matrix():
    p, v = crowd(300, density=0.5, seed=4)
    eta = pair_confidence(p, velocities=v, method="motion")
    pairs, scores = candidate_pairs(p, velocities=v, method="motion", threshold=0.2)
    np.testing.assert_allclose(scores, eta[pairs[:, 0], pairs[:, 1]])
    for thr in (0.2, 0.5, 0.9):
        dense = {(i, j) for i, j in zip(*np.nonzero(np.triu(eta >= thr, 1)), strict=True)}
        assert {tuple(r) for r in pairs[scores >= thr].tolist()} == dense
