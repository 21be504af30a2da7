"""Hostile scenario files: every one is a located one-line ScenarioError (or a valid scene),
never another exception, a hang or a huge message."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ompl_social.errors import ScenarioError
from ompl_social.scene.loader import load_scenario

GOOD = """\
name: t
map: {bounds: [0, 0, 10, 10]}
robot: {x: 1.0, y: 1.0, radius: 0.25}
people:
  - {id: a, x: 5.0, y: 5.0, heading: 0}
"""

BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
    f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
    f"*{chr(97 + i)}]\n" for i in range(8)) + "map: {bounds: *i}\n"


def _load(tmp_path, text: str | bytes):
    path = tmp_path / "s.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return load_scenario(str(path))


@pytest.mark.parametrize("text, needles", [
    ("? [1, 2]\n: 3\n" + GOOD, ["s.yaml:1:", "mapping key"]),
    (GOOD.replace("x: 1.0, y: 1.0", "x: " + "9" * 400 + ", y: 1.0"),
     ["robot.x", "finite number"]),
    (GOOD.replace("[0, 0, 10, 10]", "[-1.0e+308, 0, 1.0e+308, 10]"), ["map.bounds", "at most"]),
    (GOOD.replace("[0, 0, 10, 10]", "[0, 0, 100000, 100000]"), ["map.bounds", "at most"]),
    (BOMB, ["expands to more than"]),
    (GOOD + "params_file: .\n", ["params_file", "folder"]),
    (GOOD.replace("x: 1.0, y: 1.0, radius: 0.25", "x: 0.05, y: 0.05, radius: 0.25"),
     ["robot", "disc"]),
    (GOOD.replace("radius: 0.25", "radius: 50"), ["robot", "disc"]),
    (GOOD.replace("heading: 0}", "heading: 0, waypoints: [{t: 5, x: 50, y: 5}]}"),
     ["people[0].waypoints[0]", "outside the map"]),
])
def test_hostile_file_is_a_located_one_line_error(tmp_path, text, needles):
    with pytest.raises(ScenarioError) as exc:
        _load(tmp_path, text)
    msg = str(exc.value)
    assert "\n" not in msg and len(msg) < 400
    assert msg.startswith(str(tmp_path / "s.yaml")) or "params_file" in msg
    for n in needles:
        assert n in msg, msg


def test_non_utf8_file_names_the_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"s\.yaml: not UTF-8 text"):
        _load(tmp_path, GOOD.encode() + b"# \xff\xfe\n")


def test_yaml11_exponent_without_dot_is_a_number(tmp_path):
    sc = _load(tmp_path, GOOD.replace("radius: 0.25", "radius: 1e-1"))
    assert sc.robot.radius == pytest.approx(0.1)


def test_a_person_who_starts_walking_later_needs_no_heading(tmp_path):
    sc = _load(tmp_path, GOOD.replace("heading: 0}", "waypoints: [{t: 5, x: 5, y: 8}]}"))
    assert sc.people[0].heading == pytest.approx(math.pi / 2)  # towards the waypoint
    assert sc.poses(2.5)[0, :2].tolist() == pytest.approx([5.0, 6.5])


def test_cli_alias_bomb_is_one_line_exit_2(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(BOMB)
    p = subprocess.run([sys.executable, "-m", "ompl_social", "show", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "expands" in p.stderr and "Traceback" not in p.stderr


_scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(),
                     st.text(max_size=8), st.just("1e-1"), st.just(10 ** 400))
_values = st.recursive(_scalars, lambda c: st.one_of(
    st.lists(c, max_size=4), st.dictionaries(st.sampled_from(
        ["name", "map", "bounds", "robot", "people", "x", "y", "heading", "radius", "id",
         "waypoints", "t", "velocity", "obstacles", "circle", "params", "angle_unit"]), c,
        max_size=5)), max_leaves=20)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(doc=st.dictionaries(st.sampled_from(["name", "map", "robot", "people", "params",
                                            "obstacles", "angle_unit"]), _values))
def test_any_document_is_a_scene_or_a_scenario_error(tmp_path, doc):
    try:
        _load(tmp_path, yaml.safe_dump(doc))
    except ScenarioError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 600


@pytest.mark.parametrize("text, needles", [
    ("!!python/object/apply:os.system ['echo owned']\n", ["s.yaml:1", "constructor"]),
    (GOOD.replace("x: 5.0", "x: !!python/name:os.system"), ["s.yaml:5", "constructor"]),
    (GOOD.replace("x: 5.0", "x: !!binary aGk="), ["people[0].x", "expected a number"]),
    (GOOD.replace("x: 5.0", "x: 2024-01-01"), ["people[0].x", "expected a number"]),
    (GOOD.replace("x: 5.0", "x: !!set {a}"), ["people[0].x", "expected a number"]),
    (GOOD.replace("x: 5.0", "x: !local 5"), ["s.yaml:5", "constructor"]),
    ("b: &b {x: 5, y: 5}\n" + GOOD.replace("{id: a, x: 5.0, y: 5.0,", "{<<: *b, id: a,"),
     ["s.yaml:6", "merge"]),
    (GOOD.replace("x: 5.0", "x: *undefined"), ["s.yaml:5", "undefined alias"]),
    ("a: &a [*a]\n", ["s.yaml:1", "recursive"]),
    (GOOD + "---\n" + GOOD, ["s.yaml:6", "another document"]),
    ("~\n", ["s.yaml:1", "expected a mapping"]),
    (GOOD.replace("heading: 0", "heading: 1e400"), ["people[0].heading", "finite"]),
    (GOOD.replace("heading: 0", "heading: -.inf"), ["people[0].heading", "finite"]),
    (GOOD.replace("id: a", "id: " + "8" * 4400), ["s.yaml:5", "4400 characters"]),
    (GOOD.replace("radius: 0.25", "radius: [0.25]"), ["robot.radius", "a list"]),
    (GOOD + "obstacles: [{circle: {x: 1e10, y: 0, radius: 1}}]\n",
     ["obstacles[0].circle.x", "at most 1e+09"]),
])
def test_yaml_oddities_are_located_one_line_errors(tmp_path, text, needles):
    with pytest.raises(ScenarioError) as exc:
        _load(tmp_path, text)
    msg = str(exc.value)
    assert "\n" not in msg and len(msg) < 400 and msg.startswith(str(tmp_path / "s.yaml"))
    for n in needles:
        assert n in msg, msg
