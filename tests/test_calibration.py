"""Calibration: blocked split, threshold fit, parameter files."""

from __future__ import annotations

import numpy as np
import pytest
from support import DATA

from ompl_social.errors import DataError
from ompl_social.experiments.calibration import (
    calibrate,
    read_params_file,
    split_frames,
    write_params_file,
)
from ompl_social.experiments.evaluation import read_frames
from ompl_social.model.params import SocialParams


def test_split_is_blocked_disjoint_and_seeded():
    train, test = split_frames(100, 0.3, seed=4, blocks=10)
    assert len(test) == 30 and len(train) == 70
    assert set(train).isdisjoint(test) and set(train) | set(test) == set(range(100))
    # contiguous blocks of 10: every test index's block is entirely in the test set
    assert all(set(range(b * 10, b * 10 + 10)) <= set(test) for b in set(test // 10))
    again = split_frames(100, 0.3, seed=4, blocks=10)
    assert np.array_equal(again[1], test)
    assert not np.array_equal(split_frames(100, 0.3, seed=5, blocks=10)[1], test)
    assert len(split_frames(10, 0.0)[1]) == 0
    with pytest.raises(ValueError):
        split_frames(10, 1.0)


def test_threshold_fit_on_cocktail_party():
    frames, _, _ = read_frames(DATA / "cocktail_party.csv")
    res = calibrate(frames, "paper", seed=0)
    assert res.method == "paper" and res.objective == "gcff"
    assert set(res.overrides) == {"a_thres"}
    assert 0.55 <= res.overrides["a_thres"] <= 0.9  # the plateau of data/README's analysis
    assert res.train.f1 >= res.default_train.f1 - 1e-9
    assert res.test is not None and res.test.f1 >= 0.75
    assert res.n_train + res.n_test == len(frames)


def test_calibrate_rejects_bad_requests():
    frames, _, _ = read_frames(DATA / "cocktail_party.csv")
    with pytest.raises(ValueError, match="cannot fit"):
        calibrate(frames[:20], fit=("alpha",))
    with pytest.raises(DataError, match="velocities"):
        calibrate(frames[:20], method="motion")
    with pytest.raises(ValueError, match="do not affect"):
        calibrate(frames[:20], method="paper", fit=("a_thres", "motion_speed"))


def test_several_fields_with_differential_evolution():
    frames, _, _ = read_frames(DATA / "cocktail_party.csv")
    frames = frames[:80]
    res = calibrate(frames, fit=("a_thres", "c"), test_fraction=0.25, maxiter=3, seed=1)
    assert set(res.overrides) == {"a_thres", "c"}
    # never worse on the training frames than where it started
    assert res.train.f1 >= res.default_train.f1 - 1e-9


def test_params_file_round_trip(tmp_path):
    path = tmp_path / "p.yaml"
    write_params_file(path, {"a_thres": 0.65, "motion_speed": 0.4}, "fitted\nsecond line")
    text = path.read_text()
    assert text.startswith("# fitted\n# second line\n")
    p = read_params_file(path)
    assert (p.a_thres, p.motion_speed) == (0.65, 0.4)
    assert p.a == SocialParams().a


@pytest.mark.parametrize("text, match", [
    ("a_thres: high\n", "expected a number"),
    ("bogus: 1\n", "unknown SocialParams field"),
    ("- 1\n- 2\n", "mapping"),
    ("a_thres: 1.5\n", "a_thres must be in"),
    ("a_thres: [\n", "not valid YAML"),
])
def test_bad_params_file(tmp_path, text, match):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(DataError, match=match):
        read_params_file(path)


def test_missing_params_file(tmp_path):
    with pytest.raises(DataError, match="file not found"):
        read_params_file(tmp_path / "none.yaml")


def test_calibrate_default_is_auto_and_fformation_has_nothing_to_fit():
    frames, _, _ = read_frames(DATA / "eth_ucy_zara01.csv")
    res = calibrate(frames[:120], seed=0, blocks=4, test_fraction=0.25)
    assert res.method == "auto" and res.objective == "micro"
    assert res.train.micro_f1 >= res.default_train.micro_f1 - 1e-9
    with pytest.raises(DataError, match="nothing to fit"):
        calibrate(frames[:20], method="fformation")
    with pytest.raises(DataError, match="time of every frame"):
        calibrate(frames[:20], method="tracks")
