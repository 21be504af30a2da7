"""Every command follows one exit-status table (README.md, "Exit status";
:class:`ompl_social.errors.ExitStatus`): 0 done, 1 the task failed, 2 bad input or usage,
3 the bridge could not confirm HOLD, 130 Ctrl-C, 143 SIGTERM (bridge)."""

from __future__ import annotations

import re

from support import REPO, run_cli

from ompl_social.errors import ExitStatus

#: The map's south-east corner walled off by two walls; the robot stands outside it.
CORNER = """\
name: corner
map: {bounds: [0, 0, 8, 8]}
obstacles:
  - rectangle: {x: 5.8, y: 0.0, width: 0.2, height: 2.2}
  - rectangle: {x: 5.8, y: 2.0, width: 2.2, height: 0.2}
robot: {x: 1.0, y: 1.0}
people: []
"""


def _one_line(p, status: int, *needles: str) -> str:
    assert p.returncode == status, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def test_the_readme_table_is_the_exit_status_enum():
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Exit status\n", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \|", section, flags=re.M)
    assert [int(r) for r in rows] == [int(s) for s in ExitStatus]


def test_help_is_0_and_a_usage_error_is_2(tmp_path):
    assert run_cli("--help", cwd=tmp_path).returncode == ExitStatus.DONE
    assert run_cli("plan", "--help", cwd=tmp_path).returncode == ExitStatus.DONE
    _one_line(run_cli("plan", "default", "--bogus", cwd=tmp_path), ExitStatus.BAD_INPUT,
              "unrecognized arguments: --bogus")
    p = run_cli(cwd=tmp_path)  # no command: the help, as a usage error
    assert p.returncode == ExitStatus.BAD_INPUT and "COMMAND" in p.stdout
    assert list(tmp_path.iterdir()) == []


def test_plan_to_an_unreachable_goal_is_a_failed_task_not_bad_input(tmp_path):
    room = tmp_path / "corner.yaml"
    room.write_text(CORNER)
    out = tmp_path / "plan.json"
    # a point in the walled-off corner: in free space, but no path reaches it
    p = run_cli("plan", str(room), "--to", "7.0,1.0", "--planner", "RRTConnect", "--time",
                "0.2", "--json", str(out), cwd=tmp_path)
    _one_line(p, ExitStatus.FAILED, "ompl-social plan: failed:", "found no path")
    # a point inside a wall: named, still a failed task
    p = run_cli("plan", str(room), "--to", "5.9,1.0", "--time", "0.1", "--json", str(out),
                cwd=tmp_path)
    _one_line(p, ExitStatus.FAILED, "ompl-social plan: failed:", "obstacles[0]")
    assert not out.exists()
    # bad input: a goal that is not a group nor a point
    p = run_cli("plan", str(room), "--to", "G7", "--json", str(out), cwd=tmp_path)
    _one_line(p, ExitStatus.BAD_INPUT, "ompl-social plan: error:", "G7")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["corner.yaml"]


def test_plan_that_finds_its_path_is_0(tmp_path):
    room = tmp_path / "corner.yaml"
    room.write_text(CORNER)
    p = run_cli("plan", str(room), "--to", "2,6", "--time", "0.2", cwd=tmp_path)
    assert p.returncode == ExitStatus.DONE, p.stderr
    assert "Exact solution" in p.stdout
