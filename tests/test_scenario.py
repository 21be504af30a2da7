"""Scenario loading: built-ins, schema, moving people and every kind of bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ompl_social import Circle, Polygon, ScenarioError, builtin_scenarios, load_scenario

GOOD = """\
name: tiny
angle_unit: deg
map:
  bounds: [0, 0, 10, 8]
obstacles:
  - circle: {x: 5, y: 4, radius: 0.5}
    margin: 0.2
  - polygon: [[1, 1], [2, 1], [2, 2]]
  - rectangle: {x: 7, y: 6, width: 1, height: 1}
robot: {x: 1, y: 6, heading: 90, radius: 0.3}
people:
  - {id: a, x: 3, y: 3, heading: 0}
  - {id: b, x: 4, y: 3, heading: 180}
  - id: w
    x: 8
    y: 2
    waypoints:
      - {t: 0, x: 8, y: 2}
      - {t: 10, x: 8, y: 4}
      - {t: 20, x: 6, y: 4, heading: -90}
  - {id: v, x: 1, y: 4, velocity: [0.5, 0]}
params:
  a_thres: 0.5
"""


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_builtins_load_and_match_table_ii():
    names = builtin_scenarios()
    for n in ("default", "sta6_dyn0", "sta10_dyn0", "sta6_dyn1", "sta6_dyn2"):
        assert n in names
    counts = {"sta6_dyn0": (6, 0), "sta10_dyn0": (10, 0), "sta6_dyn1": (6, 1),
              "sta6_dyn2": (6, 2), "default": (8, 2)}
    for n, (n_static, n_moving) in counts.items():
        sc = load_scenario(n)
        moving = sum(p.moving for p in sc.people)
        assert (len(sc.people) - moving, moving) == (n_static, n_moving), n
        assert sc.size == (14.0, 14.0)
        assert sc.obstacles


def test_good_file_parses(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    assert sc.name == "tiny"
    assert sc.bounds == (0, 0, 10, 8)
    assert isinstance(sc.obstacles[0], Circle) and sc.obstacles[0].margin == 0.2
    assert isinstance(sc.obstacles[1], Polygon) and isinstance(sc.obstacles[2], Polygon)
    assert sc.robot.heading == pytest.approx(math.pi / 2)
    assert sc.robot.radius == 0.3
    assert sc.people[1].heading == pytest.approx(math.pi)
    assert sc.params.a_thres == 0.5
    assert sc.ids == ("a", "b", "w", "v")


def test_waypoints_and_velocity_move_people(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    p0 = sc.poses(0.0)
    assert p0[2, :2].tolist() == [8, 2]
    p5 = sc.poses(5.0)
    assert p5[2, :2] == pytest.approx([8, 3])
    assert p5[2, 2] == pytest.approx(math.pi / 2)  # faces along the motion
    assert sc.velocities(5.0)[2] == pytest.approx([0, 0.2])
    p30 = sc.poses(30.0)
    assert p30[2].tolist() == pytest.approx([6, 4, -math.pi / 2])  # stands at the end
    assert sc.velocities(30.0)[2].tolist() == [0, 0]
    # constant velocity, stopped by the map wall
    assert sc.poses(2.0)[3, :2] == pytest.approx([2, 4])
    assert sc.poses(100.0)[3, 0] == pytest.approx(10.0)
    # static people never move
    assert np.array_equal(sc.poses(7.0)[:2], p0[:2])


@pytest.mark.parametrize(
    ("old", "new", "field", "line", "needle"),
    [
        ("  bounds: [0, 0, 10, 8]", "  bounds: [0, 0, 10, 8]\n  colour: red", "map.colour", 5,
         "unknown key 'colour'"),
        ("{id: a, x: 3, y: 3, heading: 0}", "{id: a, x: three, y: 3, heading: 0}",
         "people[0].x", 12, "expected a number"),
        ("{id: a, x: 3, y: 3, heading: 0}", "{id: a, x: .nan, y: 3, heading: 0}",
         "people[0].x", 12, "finite"),
        ("{id: b, x: 4, y: 3, heading: 180}", "{id: a, x: 4, y: 3, heading: 180}",
         "people[1].id", 13, "duplicate person id 'a'"),
        ("{id: a, x: 3, y: 3, heading: 0}", "{id: a, x: 5, y: 4.2, heading: 0}",
         "people[0]", 12, "inside an obstacle"),
        ("{id: a, x: 3, y: 3, heading: 0}", "{id: a, x: 30, y: 3, heading: 0}",
         "people[0]", 12, "outside the map"),
        ("angle_unit: deg", "angle_unit: gradians", "angle_unit", 2, "'rad' or 'deg'"),
        ("  a_thres: 0.5", "  a_thresh: 0.5", "params.a_thresh", 23, "unknown key"),
        ("  a_thres: 0.5", "  a_thres: 1.5", "params", 23, "a_thres must be in (0, 1)"),
        ("radius: 0.5}", "radius: -1}", "obstacles[0].circle.radius", 6, "> 0"),
        ("      - {t: 10, x: 8, y: 4}", "      - {t: 0, x: 8, y: 4}",
         "people[2].waypoints[1].t", 19, "must increase"),
        ("      - {t: 20, x: 6, y: 4, heading: -90}", "      - {t: 20, x: 60, y: 4}",
         "people[2].waypoints[2]", 20, "outside the map"),
        ("robot: {x: 1, y: 6, heading: 90, radius: 0.3}", "robot: {x: 5, y: 4}", "robot", 10,
         "overlaps an obstacle"),
        ("robot: {x: 1, y: 6, heading: 90, radius: 0.3}", "robot: [1, 6]", "robot", 10,
         "expected a mapping"),
        ("{id: v, x: 1, y: 4, velocity: [0.5, 0]}", "{id: v, x: 1, y: 4, velocity: [0.5]}",
         "people[3].velocity", 21, "expected a list [x, y]"),
    ],
)
def test_bad_input_names_file_field_and_line(tmp_path, old, new, field, line, needle):
    assert old in GOOD
    text = GOOD.replace(old, new, 1)
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    msg = str(err)
    assert needle in msg
    assert err.field == field
    assert err.line == line, (err.line, text.splitlines()[line - 1])
    assert msg.startswith(f"{path}:{line}: {field}: "), msg
    assert "\n" not in msg


#: One key per line, so that every field of a person, the robot and a polygon has a line
#: of its own.
BLOCK = """\
map:
  bounds: [0, 0, 10, 8]
robot:
  x: 1
  y: 6
people:
  - id: a
    x: 3
    y: 3
    heading: 0
  - id: b
    x: 4
    y: 3
    heading: 180
obstacles:
  - polygon:
      - [6, 1]
      - [7, 1]
      - [7, 2]
    margin: 0.1
"""


@pytest.mark.parametrize(
    ("old", "new", "field", "line", "needle"),
    [
        ("    y: 3\n    heading: 180", "    y: three\n    heading: 180", "people[1].y", 13,
         "expected a number"),
        ("    heading: 0\n", "    heading: north\n", "people[0].heading", 10,
         "expected a number"),
        ("      - [7, 1]", "      - [7, x]", "obstacles[0].polygon[1][1]", 18,
         "expected a number"),
        ("      - [7, 2]", "      - [7, 2, 3]", "obstacles[0].polygon[2]", 19,
         "expected a list [x, y]"),
        ("    margin: 0.1", "    margin: -0.1", "obstacles[0].margin", 20, ">= 0"),
        ("  y: 6\n", "  y: .inf\n", "robot.y", 5, "finite"),
        ("  x: 1\n", "  x: 1\n  x: 2\n", "x", 5, "duplicate key 'x'"),
        ("  - id: b\n", "  - id: b\n    speed: 1\n", "people[1].speed", 12, "unknown key"),
        ("    x: 3\n    y: 3\n    heading: 0\n", "    x: 3\n    y: 3\n", "people[0]", 7,
         "missing required key 'heading'"),
    ],
)
def test_bad_block_file_reports_the_line_of_the_field(tmp_path, old, new, field, line, needle):
    assert load_scenario(write(tmp_path, BLOCK, "good.yaml")).ids == ("a", "b")
    assert BLOCK.count(old) == 1
    text = BLOCK.replace(old, new)
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert needle in str(err)
    assert (err.field, err.line) == (field, line), text.splitlines()[line - 1]
    assert str(err).startswith(f"{path}:{line}: {field}: ")


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="not a built-in scenario"):
        load_scenario("no_such_builtin")
    p = write(tmp_path, "name: x\nmap:\n  bounds: [0, 0, 1, 1\nrobot: {x: 0, y: 0}\n")
    with pytest.raises(ScenarioError, match="not valid YAML") as info:
        load_scenario(p)
    assert info.value.line == 4  # where the parser finds the list unclosed
    assert str(info.value).startswith(f"{p}:4: not valid YAML")


def test_params_file_is_included(tmp_path):
    write(tmp_path, "a_thres: 0.42\nr_rob: 2.3\n", "params.yaml")
    text = GOOD.replace("params:\n  a_thres: 0.5\n", "params_file: params.yaml\n")
    sc = load_scenario(write(tmp_path, text))
    assert sc.params.a_thres == 0.42 and sc.params.r_rob == 2.3
    params = write(tmp_path, "a_thres: 0.42\nnot_a_param: 1\n", "params.yaml")
    with pytest.raises(ScenarioError, match="not_a_param") as info:
        load_scenario(tmp_path / "s.yaml")
    # located in the included file, not in the scenario
    assert (info.value.source, info.value.line, info.value.field) == (str(params), 2,
                                                                      "not_a_param")


def test_cli_bad_scenario_exits_2_with_one_line(tmp_path, cli):
    path = write(tmp_path, GOOD.replace("{id: b,", "{id: a,"))
    r = cli("show", str(path))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "duplicate person id" in lines[0] and str(path) in lines[0]
    assert "Traceback" not in r.stderr
    r = cli("show", str(tmp_path / "missing.yaml"))
    assert r.returncode == 2 and "file not found" in r.stderr


def test_scene_time_must_be_finite_and_non_negative(cli):
    sc = load_scenario("default")
    for bad in (float("nan"), -1.0, float("inf")):
        with pytest.raises(ValueError, match="scene time"):
            sc.poses(bad)
    r = cli("show", "default", "--at", "nan")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "argument --at: expected a number in [0, 1e+09] s, got 'nan'" in r.stderr
