"""benchmarks/grouping_lofo.py: the held-out file never picks the setting; ties go to the
default; bad arguments are one line and exit 2."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ompl_social.experiments.evaluation import Frame

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "benchmarks" / "grouping_lofo.py"


def _load():
    spec = importlib.util.spec_from_file_location("grouping_lofo", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["grouping_lofo"] = mod
    spec.loader.exec_module(mod)
    return mod


lofo = _load()

D = lofo.DEFAULT
#: only the group cost varies: 4.61 / 5.99 (default) / 9.21; the rest is the default
TINY = {"stride": (D.stride,), "radius_sd": (0.4,), "angle_deg": (45.0,),
        "group_cost": (4.61, 5.99, 9.21), "spacing": (0.84,)}
#: the pair's distance: each member 0.75 m = 1.875 s_r beyond the stride from the middle
GAP = 2 * (D.stride + 0.75)


def _pair_frames(together: bool, n: int = 2) -> list[Frame]:
    """Two people facing each other GAP apart. With s_r 0.4 m each deviates by
    x = (GAP / 2 - D) / 0.4 = 1.875 from the o-space, and they join when 2 x^2 = 7.03
    < G: with G = 9.21, not with 4.61 or 5.99. ``together`` is the ground truth."""
    poses = np.array([[0.0, 0.0, 0.0], [GAP, 0.0, np.pi]])
    truth = np.array([0, 0] if together else [0, 1], dtype=np.int64)
    return [Frame(str(k), ("a", "b"), poses + [0.0, 0.1 * k, 0.0], None, truth, (2 * k, 2 * k + 1))
            for k in range(n)]


def _datasets():
    return [lofo.Dataset("A", _pair_frames(True), "gcff"),
            lofo.Dataset("B", _pair_frames(True), "gcff"),
            lofo.Dataset("C", _pair_frames(False), "gcff")]


def test_the_held_out_file_does_not_pick_its_setting():
    datasets = _datasets()
    settings = lofo.settings_of(TINY)
    scores = lofo.score_grid(datasets, settings, "auto")
    g = {s.group_cost: s for s in settings}
    # the real detector behaves as the docstring of _pair_frames says
    assert scores[g[9.21]] == (1.0, 1.0, 0.0)
    assert scores[g[4.61]] == scores[g[5.99]] == (0.0, 0.0, 1.0)
    rows = lofo.leave_one_out(scores, 3, lofo.DEFAULT, TINY)
    held_c = rows[2]
    # C's own best setting (4.61 or 5.99, score 1) differs from A and B's (9.21)
    assert held_c.picked == g[9.21]
    assert held_c.train_scores == (1.0, 1.0)
    assert held_c.held_out_score == 0.0
    assert held_c.default_score == 1.0
    # holding out A: B says 9.21, C says 4.61 or 5.99, all means 0.5: the default wins
    assert rows[0].picked == lofo.DEFAULT and rows[0].held_out_score == 0.0
    table = lofo.lofo_table(rows, ["A", "B", "C"], lofo.DEFAULT)
    assert (f"| C | {D.stride:g} m, 0.4 m, 45 deg, 9.21, 0.84 m | A 1.000, B 1.000 "
            "| **0.000** | 1.000 |") in table


def test_changing_the_held_out_scores_never_changes_the_pick():
    rng = np.random.default_rng(0)
    settings = lofo.settings_of(lofo.QUICK_GRID)
    scores = {s: tuple(rng.uniform(size=3).round(2)) for s in settings}
    picks = [r.picked for r in lofo.leave_one_out(scores, 3, lofo.DEFAULT, lofo.QUICK_GRID)]
    for k in range(3):
        shaken = {s: tuple(rng.uniform() if i == k else v for i, v in enumerate(vals))
                  for s, vals in scores.items()}
        again = lofo.leave_one_out(shaken, 3, lofo.DEFAULT, lofo.QUICK_GRID)[k]
        assert again.picked == picks[k]


def test_ties_go_to_the_fewest_grid_steps_from_the_default():
    grid = lofo.FULL_GRID
    d = lofo.DEFAULT
    below, above = grid["stride"][0], grid["stride"][2]
    one = d._replace(stride=above)                     # 1 step
    two = d._replace(stride=below, spacing=1.0)        # 2 steps
    far = d._replace(stride=below, spacing=0.0)        # 1 + 2 steps
    assert [lofo.steps_from(s, d, grid) for s in (d, one, two, far)] == [0, 1, 2, 3]
    scores = {far: (0.9, 0.9, 0.1), two: (0.9, 0.9, 0.2), one: (0.9, 0.9, 0.3),
              d: (0.8, 0.9, 0.9)}
    assert lofo.pick(scores, (0, 1), d, grid) == one
    assert lofo.pick({k: v for k, v in scores.items() if k != one}, (0, 1), d, grid) == two
    # worst-file rank: d's worst 0.8 beats every other worst; equal worsts share a rank
    assert lofo.worst_rank(scores, d) == (1, 4)
    assert lofo.worst_rank(scores, far) == (4, 4)
    assert lofo.worst_rank({**scores, two: (0.9, 0.9, 0.1)}, far) == (3, 4)
    # only `one` is >= `two` on every file and better on one
    assert lofo.dominating(scores, two) == [one]
    assert lofo.dominating(scores, d) == []
    text = lofo.scores_csv({lofo.Setting(0.6, 0.4, 45.0, 5.99, 0.84): (0.5, 0.25, 1.0)},
                           ["x", "y", "z"])
    assert text.splitlines() == ["stride,radius_sd,angle_deg,group_cost,spacing,x,y,z",
                                 "0.6,0.4,45,5.99,0.84,0.500000,0.250000,1.000000"]


def test_one_at_a_time_moves_each_constant_alone():
    moves = lofo.one_at_a_time(lofo.FULL_GRID, lofo.DEFAULT)
    assert len(moves) == 2 + 2 + 2 + 2 + 3
    for field, st in moves:
        diff = [f for f in lofo.FIELDS if getattr(st, f) != getattr(lofo.DEFAULT, f)]
        assert diff == [field]
    assert len(lofo.settings_of(lofo.FULL_GRID)) == 324
    assert lofo.DEFAULT in lofo.settings_of(lofo.QUICK_GRID)


def test_the_default_is_the_library_s_and_the_stride_axis_is_centred_on_it():
    d = lofo.DEFAULT
    assert d.params() == lofo.FFormationParams()
    assert d.angle_deg == 45.0 and d.group_cost == 5.99
    strides = lofo.FULL_GRID["stride"]
    assert strides[1] == d.stride
    assert strides == pytest.approx((d.stride - 0.1, d.stride, d.stride + 0.1))
    assert lofo.QUICK_GRID["stride"] == (d.stride, strides[2])
    assert lofo.off_grid(lofo.FULL_GRID, d) == lofo.off_grid(lofo.QUICK_GRID, d) == []
    assert lofo.off_grid(lofo.FULL_GRID, d._replace(radius_sd=0.45, spacing=0.8)) == \
        ["radius_sd", "spacing"]


@pytest.mark.parametrize("args", [["--workers", "0"], ["--method", "paper"], ["--grid"],
                                  ["--csv", "/proc/nowhere/s.csv"],
                                  ["--csv", str(REPO / "data" / "cocktail_party.csv")]])
def test_bad_arguments_are_one_line_and_exit_2(args):
    run = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 2
    assert run.stdout == ""
    assert len(run.stderr.strip().splitlines()) == 1
    assert run.stderr.startswith("grouping_lofo")
