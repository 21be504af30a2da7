"""Sweeps for the paper's Tables II and III."""

from __future__ import annotations

import csv
import io
import subprocess
import sys

import numpy as np
import pytest

from ompl_social.cruising import CruiseOptions
from ompl_social.experiments.tables import (
    Trial,
    aggregate,
    table2,
    table2_markdown,
    table3_markdown,
    trials_csv,
)

#: 1500 iterations find every plan of sta6_dyn0 for any seed (at 300, seed 14 gave a group
#: up at r_rob = 1.9 m)
REPRO = CruiseOptions(plan_iterations=1500, plan_time=5.0)


def _trial(**kw):
    base = dict(scenario="s", r_rob=1.9, planner="VMDRRTstar", seed=0, success=True,
                planning_time=1.0, path_length=30.0, vertices=1000, min_distance=0.9,
                gaze_entries=0, arrivals=4, plans=20, duration=60.0, wall_time=3.0,
                end_reason="done", n_static=6, n_moving=1)
    base.update(kw)
    return Trial(**base)


def test_aggregate_statistics():
    ts = [_trial(seed=0, path_length=20.0, vertices=100, planning_time=1.0),
          _trial(seed=1, path_length=30.0, vertices=300, planning_time=2.0, success=False),
          _trial(seed=2, path_length=40.0, vertices=200, planning_time=3.0, r_rob=2.3)]
    rows = {r["r_rob"]: r for r in aggregate(ts, ("r_rob",))}
    r = rows[1.9]
    assert r["n"] == 2 and r["successes"] == 1
    assert r["length_mean"] == pytest.approx(25.0)
    assert r["length_std"] == pytest.approx(np.std([20, 30], ddof=1))
    assert r["nodes_mean"] == pytest.approx(200.0)
    assert r["time_median"] == pytest.approx(1.5)
    assert rows[2.3]["n"] == 1 and rows[2.3]["length_std"] == 0.0


def test_markdown_layouts():
    ts = [_trial(scenario=s, r_rob=r, seed=i, n_static=ns, n_moving=nm)
          for r in (1.5, 1.9) for s, ns, nm in (("a", 6, 0), ("b", 6, 2)) for i in range(2)]
    md = table2_markdown(ts)
    assert "n_Sta: 6, n_Dyna: 0 (a)" in md and "n_Sta: 6, n_Dyna: 2 (b)" in md
    assert "| r_rob = 1.5 m | Success Rate | 2/2 | 2/2 |" in md
    assert md.count("Path Length (m)") == 2 and "30.00±0.00" in md
    md3 = table3_markdown([_trial(planner=p, seed=i) for p in ("RRT", "VMDRRTstar")
                           for i in range(3)])
    assert "| RRT | 3/3 | 1.00±0.00 | 30.00±0.00 | 1000±0 |" in md3
    rows = list(csv.DictReader(io.StringIO(trials_csv(ts))))
    assert len(rows) == 8 and rows[0]["scenario"] == "a"


def test_real_sweep_in_worker_processes():
    done = []
    ts = table2(["sta6_dyn0"], [1.9, 2.7], trials=1, options=REPRO, workers=2,
                progress=lambda d, n: done.append((d, n)))
    assert [t.r_rob for t in ts] == [1.9, 2.7]  # task order, whatever finishes first
    assert done[-1] == (2, 2)
    for t in ts:
        assert t.success and t.vertices > 0 and t.path_length > 10
        assert t.n_static == 6 and t.n_moving == 0
    # same seed, same planner budget in another process: the same cruise
    again = table2(["sta6_dyn0"], [1.9], trials=1, options=REPRO, workers=1)
    assert again[0].path_length == pytest.approx(ts[0].path_length)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ompl_social", *args], capture_output=True,
                          text=True, timeout=600)


@pytest.mark.parametrize("args, msg", [
    (["table2", "--trials", "0", "--out", "x"],
     "argument --trials: expected an integer in [1, 1000000]"),
    (["table2", "--scenarios", "nope", "--out", "x"], "not a built-in scenario"),
    (["table2", "--r-rob=-1", "--out", "x"], "argument --r-rob: expected a number in (0, 100] m"),
    (["table3", "--planners", "foo", "--out", "x"], "unknown planner"),
])
def test_cli_bad_input(args, msg):
    p = _cli(*args)
    assert p.returncode == 2 and msg in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_cli_table3_small(tmp_path):
    p = _cli("table3", "--scenario", "sta6_dyn0", "--planners", "RRT", "VMDRRTstar",
             "--trials", "1", "--workers", "2", "--iterations", "300",
             "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    md = (tmp_path / "table3.md").read_text()
    assert "| RRT |" in md and "| VMDRRTstar |" in md
    rows = list(csv.DictReader((tmp_path / "table3.csv").open()))
    assert {r["planner"] for r in rows} == {"RRT", "VMDRRTstar"}
    assert "leaked" not in p.stderr and "Traceback" not in p.stderr
