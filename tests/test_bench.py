"""The benchmark runner: OMPL logs and databases with the social run properties, table."""

from __future__ import annotations

import sqlite3
import subprocess
import sys

from ompl_social.experiments.benchmark import run_benchmark


def test_run_benchmark_writes_log_db_and_table(tmp_path):
    out = tmp_path / "b"
    done = []
    res = run_benchmark(["default"], ["RRT", "VMDRRTstar", "BITstar"], runs=2, time=0.2,
                        out_dir=str(out), progress=lambda d, n: done.append((d, n)))
    # every run reported (BITstar's two at once, when its child process ends)
    assert done == [(1, 6), (2, 6), (3, 6), (4, 6), (6, 6)]
    recs = res["default"]
    assert [r["planner"] for r in recs].count("VMDRRTstar") == 2
    assert {r["planner"] for r in recs} == {"RRT", "VMDRRTstar", "BITstar"}
    log = (out / "default.log").read_text()
    assert log.startswith("OMPL version")
    assert "3 planners" in log
    for prop in ("vmd cost REAL", "min person distance REAL", "gaze length REAL",
                 "social success BOOLEAN"):
        assert prop in log
    con = sqlite3.connect(out / "default.db")
    rows = con.execute(
        "SELECT plannerConfigs.name, runs.vmd_cost, runs.graph_states, runs.solved "
        "FROM runs JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id").fetchall()
    con.close()
    assert len(rows) == 6
    names = {r[0] for r in rows}
    # OMPL's BITstar names itself kBITstar in its default k-nearest mode
    assert names == {"geometric_RRT", "geometric_VMDRRTstar", "geometric_kBITstar"}
    for name, cost, states, solved in rows:
        assert solved == 1 and cost is not None and cost > 0
        assert states is not None and states > 0, name
    table = (out / "table.md").read_text()
    assert "| Algorithm | Time (s) | Path Length (m) | Node | VMD cost |" in table
    assert "| VMDRRTstar |" in table and "| BITstar |" in table


def test_bench_cli(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ompl_social", "bench", "--scenarios",
                          "sta6_dyn0", "--planners", "rrtstar", "vmdrrtstar", "--runs", "1",
                          "--time", "0.1", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "leaked" not in out.stderr
    assert "| VMDRRTstar |" in out.stdout
    assert (tmp_path / "sta6_dyn0.db").exists()


def test_bench_cli_bad_planner(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ompl_social", "bench", "--planners", "nope",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert "unknown planner 'nope'" in out.stderr
