"""Scenario files: map, obstacles, people, robot and parameter overrides.

The YAML schema is documented in ``docs/scenario.md``. Files are parsed at the edge:
:func:`load_scenario` turns a file (or a built-in name) into a frozen :class:`Scenario`;
nothing else in the library reads files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from ompl_social.errors import ScenarioError
from ompl_social.model.geometry import Circle, Obstacle, Polygon, obstacle_clearance
from ompl_social.model.params import SocialParams

__all__ = [
    "Person",
    "Robot",
    "Scenario",
    "Waypoint",
    "load_scenario",
    "builtin_scenarios",
    "parse_scenario",
]


@dataclass(frozen=True)
class Waypoint:
    """A timed waypoint: at time ``t`` (s) the person is at (x, y).

    ``heading`` (rad) is optional; when missing the person faces along the motion, or keeps
    the last heading when standing.
    """

    t: float
    x: float
    y: float
    heading: float | None = None


@dataclass(frozen=True)
class Person:
    """A person at (x, y) facing ``heading`` (rad), optionally moving.

    A person moves with constant ``velocity`` (m/s, world frame, stopping at the map's
    edge) or along timed ``waypoints``: piecewise linear from (x, y) at t = 0 through each
    waypoint, then standing at the last one; not both.
    """

    id: str
    x: float
    y: float
    heading: float
    velocity: tuple[float, float] | None = None
    waypoints: tuple[Waypoint, ...] = ()

    @property
    def moving(self) -> bool:
        return bool(self.waypoints) or (
            self.velocity is not None and math.hypot(*self.velocity) > 0
        )


@dataclass(frozen=True)
class Robot:
    """The robot's start pose (x, y in m, heading in rad) and its disc radius (m)."""

    x: float
    y: float
    heading: float = 0.0
    radius: float = 0.25


@dataclass(frozen=True)
class Scenario:
    """A social scene: rectangular map, obstacles, people, robot and model parameters.

    Attributes
    ----------
    bounds : tuple of float
        (xmin, ymin, xmax, ymax) of the map in metres.
    obstacles : tuple of Circle or Polygon
        Static obstacles with their reactive margins (the paper's B_k).
    people : tuple of Person
    robot : Robot
    params : SocialParams
        Table I defaults with the file's overrides applied.
    """

    name: str
    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...]
    people: tuple[Person, ...]
    robot: Robot
    params: SocialParams = field(default_factory=SocialParams)
    source: str = "<memory>"

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(p.id for p in self.people)

    @property
    def size(self) -> tuple[float, float]:
        xmin, ymin, xmax, ymax = self.bounds
        return (xmax - xmin, ymax - ymin)

    def poses(self, t: float = 0.0) -> NDArray[np.float64]:
        """Poses of all people at time ``t`` (s): ndarray of shape (n, 3) of x, y, heading."""
        _check_time(t)
        return np.array([_pose_at(p, t, self.bounds)[0] for p in self.people]).reshape(-1, 3)

    def velocities(self, t: float = 0.0) -> NDArray[np.float64]:
        """Velocities of all people at time ``t``: ndarray of shape (n, 2) in m/s."""
        _check_time(t)
        return np.array([_pose_at(p, t, self.bounds)[1] for p in self.people]).reshape(-1, 2)

    @property
    def robot_pose(self) -> NDArray[np.float64]:
        return np.array([self.robot.x, self.robot.y, self.robot.heading])

    def in_bounds(self, points: NDArray[np.float64], pad: float = 0.0) -> NDArray[np.bool_]:
        """Whether each point (m, 2) lies inside the map shrunk by ``pad``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        xmin, ymin, xmax, ymax = self.bounds
        return (
            (p[:, 0] >= xmin + pad)
            & (p[:, 0] <= xmax - pad)
            & (p[:, 1] >= ymin + pad)
            & (p[:, 1] <= ymax - pad)
        )


def _check_time(t: float) -> None:
    if not (isinstance(t, (int, float, np.floating)) and math.isfinite(t) and t >= 0):
        raise ValueError(f"scene time must be a finite number of seconds >= 0, got {t!r}")


def _pose_at(
    p: Person, t: float, bounds: tuple[float, float, float, float]
) -> tuple[tuple[float, float, float], tuple[float, float]]:
    if p.waypoints:
        wps = p.waypoints
        if t < wps[0].t or len(wps) == 1:
            h = wps[0].heading if wps[0].heading is not None else p.heading
            return (wps[0].x, wps[0].y, h), (0.0, 0.0)
        heading = p.heading
        for w0, w1 in zip(wps, wps[1:], strict=False):
            seg_heading = math.atan2(w1.y - w0.y, w1.x - w0.x)
            moves = (w1.x, w1.y) != (w0.x, w0.y)
            if t < w1.t:
                s = (t - w0.t) / (w1.t - w0.t)
                x = w0.x + s * (w1.x - w0.x)
                y = w0.y + s * (w1.y - w0.y)
                dt = w1.t - w0.t
                v = ((w1.x - w0.x) / dt, (w1.y - w0.y) / dt)
                if moves:
                    h = seg_heading
                else:
                    h = w0.heading if w0.heading is not None else heading
                return (x, y, h), v
            if w1.heading is not None:
                heading = w1.heading
            elif moves:
                heading = seg_heading
        last = wps[-1]
        return (last.x, last.y, heading), (0.0, 0.0)
    if p.velocity is not None and (p.velocity[0] or p.velocity[1]):
        vx, vy = p.velocity
        xmin, ymin, xmax, ymax = bounds
        x = min(max(p.x + vx * t, xmin), xmax)
        y = min(max(p.y + vy * t, ymin), ymax)
        stopped = (x != p.x + vx * t) or (y != p.y + vy * t)
        return (x, y, math.atan2(vy, vx)), ((0.0, 0.0) if stopped else (vx, vy))
    return (p.x, p.y, p.heading), (0.0, 0.0)


# ----------------------------------------------------------------------------------------
# Parsing
# ----------------------------------------------------------------------------------------


class _Map(dict):
    """A YAML mapping that remembers the line of each key."""

    line: int = 0
    lines: dict[Any, int]


class _Seq(list):
    """A YAML sequence that remembers the line of each item."""

    line: int = 0
    lines: list[int]


class _LineLoader(yaml.SafeLoader):
    pass


def _construct_map(loader: _LineLoader, node: yaml.MappingNode) -> _Map:
    out = _Map()
    out.line = node.start_mark.line + 1
    out.lines = {}
    for knode, vnode in node.value:
        key = loader.construct_object(knode, deep=True)
        if key in out:
            raise ScenarioError(
                f"duplicate key {key!r}", line=knode.start_mark.line + 1, field=str(key)
            )
        out[key] = loader.construct_object(vnode, deep=True)
        out.lines[key] = knode.start_mark.line + 1
    return out


def _construct_seq(loader: _LineLoader, node: yaml.SequenceNode) -> _Seq:
    out = _Seq(loader.construct_object(v, deep=True) for v in node.value)
    out.line = node.start_mark.line + 1
    out.lines = [v.start_mark.line + 1 for v in node.value]
    return out


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)


class _Ctx:
    """Error context: the source name and a helper to raise located errors."""

    def __init__(self, source: str, angle_unit: str = "rad") -> None:
        self.source = source
        self.angle_unit = angle_unit

    def fail(self, msg: str, path: str, line: int | None) -> ScenarioError:
        return ScenarioError(msg, source=self.source, field=path or None, line=line)


def _line_of(container: Any, key: Any) -> int | None:
    if isinstance(container, _Map):
        return container.lines.get(key, container.line)
    if isinstance(container, _Seq) and isinstance(key, int) and key < len(container.lines):
        return container.lines[key]
    return getattr(container, "line", None)


def _mapping(ctx: _Ctx, value: Any, path: str, line: int | None, keys: dict[str, bool]) -> _Map:
    """Check ``value`` is a mapping whose keys are among ``keys`` (name -> required)."""
    if not isinstance(value, dict):
        raise ctx.fail(f"expected a mapping with keys {', '.join(keys)}, got "
                       f"{type(value).__name__}", path, line)
    unknown = [k for k in value if k not in keys]
    if unknown:
        k = unknown[0]
        raise ctx.fail(
            f"unknown key {k!r}; accepted: {', '.join(keys)}",
            f"{path}.{k}" if path else str(k),
            _line_of(value, k),
        )
    missing = [k for k, req in keys.items() if req and k not in value]
    if missing:
        raise ctx.fail(f"missing required key {missing[0]!r}", path, line)
    return value  # type: ignore[return-value]


def _number(ctx: _Ctx, container: Any, key: Any, path: str, *, positive: bool = False,
            nonneg: bool = False) -> float:
    value = container[key]
    line = _line_of(container, key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(f"expected a number, got {value!r}", path, line)
    v = float(value)
    if not math.isfinite(v):
        raise ctx.fail(f"expected a finite number, got {value!r}", path, line)
    if positive and v <= 0:
        raise ctx.fail(f"expected a number > 0, got {value!r}", path, line)
    if nonneg and v < 0:
        raise ctx.fail(f"expected a number >= 0, got {value!r}", path, line)
    return v


def _angle(ctx: _Ctx, container: Any, key: Any, path: str) -> float:
    v = _number(ctx, container, key, path)
    return math.radians(v) if ctx.angle_unit == "deg" else v


def _pair(ctx: _Ctx, container: Any, key: Any, path: str) -> tuple[float, float]:
    value = container[key]
    line = _line_of(container, key)
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.fail(f"expected a list [x, y] of two numbers, got {value!r}", path, line)
    return (_number(ctx, value, 0, f"{path}[0]"), _number(ctx, value, 1, f"{path}[1]"))


def _sequence(ctx: _Ctx, container: Any, key: Any, path: str) -> _Seq:
    value = container[key]
    if not isinstance(value, list):
        raise ctx.fail(f"expected a list, got {type(value).__name__}", path,
                       _line_of(container, key))
    return value  # type: ignore[return-value]


_TOP = {"name": False, "angle_unit": False, "map": True, "obstacles": False, "people": True,
        "robot": True, "params": False, "params_file": False, "description": False}


def parse_scenario(data: Any, source: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    """Validate a parsed YAML document and build a :class:`Scenario`.

    Raises
    ------
    ScenarioError
        Naming the source, the field, the line where known, and what is accepted.
    """
    ctx = _Ctx(source)
    top = _mapping(ctx, data, "", getattr(data, "line", 1), _TOP)
    if "angle_unit" in top:
        unit = top["angle_unit"]
        if unit not in ("rad", "deg"):
            raise ctx.fail(f"expected 'rad' or 'deg', got {unit!r}", "angle_unit",
                           _line_of(top, "angle_unit"))
        ctx.angle_unit = unit
    name = top.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ctx.fail(f"expected a string, got {name!r}", "name", _line_of(top, "name"))

    m = _mapping(ctx, top["map"], "map", _line_of(top, "map"), {"bounds": True})
    bl = _sequence(ctx, m, "bounds", "map.bounds")
    if len(bl) != 4:
        raise ctx.fail("expected [xmin, ymin, xmax, ymax]", "map.bounds", _line_of(m, "bounds"))
    bounds = tuple(_number(ctx, bl, i, f"map.bounds[{i}]") for i in range(4))
    if not (bounds[2] > bounds[0] and bounds[3] > bounds[1]):
        raise ctx.fail("expected xmax > xmin and ymax > ymin", "map.bounds", _line_of(m, "bounds"))

    obstacles: list[Obstacle] = []
    if "obstacles" in top and top["obstacles"] is not None:
        for i, item in enumerate(_sequence(ctx, top, "obstacles", "obstacles")):
            obstacles.append(_parse_obstacle(ctx, item, f"obstacles[{i}]",
                                             _line_of(top["obstacles"], i)))

    robot_map = _mapping(ctx, top["robot"], "robot", _line_of(top, "robot"),
                         {"x": True, "y": True, "heading": False, "radius": False})
    robot = Robot(
        x=_number(ctx, robot_map, "x", "robot.x"),
        y=_number(ctx, robot_map, "y", "robot.y"),
        heading=_angle(ctx, robot_map, "heading", "robot.heading") if "heading" in robot_map
        else 0.0,
        radius=_number(ctx, robot_map, "radius", "robot.radius", positive=True)
        if "radius" in robot_map else 0.25,
    )

    people: list[Person] = []
    seen: dict[str, str] = {}
    plist = _sequence(ctx, top, "people", "people")
    for i, item in enumerate(plist):
        path = f"people[{i}]"
        person = _parse_person(ctx, item, path, _line_of(plist, i))
        if person.id in seen:
            raise ctx.fail(f"duplicate person id {person.id!r} (first used by {seen[person.id]})",
                           f"{path}.id", _line_of(item, "id"))
        seen[person.id] = path
        people.append(person)

    params = SocialParams()
    if "params_file" in top:
        pf = top["params_file"]
        if not isinstance(pf, str):
            raise ctx.fail(f"expected a file path, got {pf!r}", "params_file",
                           _line_of(top, "params_file"))
        ppath = (base_dir / pf) if base_dir is not None else Path(pf)
        params = _apply_params(ctx, params, _read_yaml(ppath), str(ppath), "")
    if "params" in top and top["params"] is not None:
        params = _apply_params(ctx, params, top["params"], None, "params")

    scenario = Scenario(name=name, bounds=bounds, obstacles=tuple(obstacles),
                        people=tuple(people), robot=robot, params=params, source=source)
    _check_placement(ctx, scenario, plist, robot_map)
    return scenario


def _parse_obstacle(ctx: _Ctx, item: Any, path: str, line: int | None) -> Obstacle:
    om = _mapping(ctx, item, path, line, {"circle": False, "polygon": False, "rectangle": False,
                                           "margin": False})
    kinds = [k for k in ("circle", "polygon", "rectangle") if k in om]
    if len(kinds) != 1:
        raise ctx.fail("expected exactly one of 'circle', 'polygon', 'rectangle'", path, line)
    margin = _number(ctx, om, "margin", f"{path}.margin", nonneg=True) if "margin" in om else 0.0
    kind = kinds[0]
    kpath = f"{path}.{kind}"
    if kind == "circle":
        cm = _mapping(ctx, om["circle"], kpath, _line_of(om, "circle"),
                      {"x": True, "y": True, "radius": True})
        return Circle(_number(ctx, cm, "x", f"{kpath}.x"), _number(ctx, cm, "y", f"{kpath}.y"),
                      _number(ctx, cm, "radius", f"{kpath}.radius", positive=True), margin)
    if kind == "rectangle":
        rm = _mapping(ctx, om["rectangle"], kpath, _line_of(om, "rectangle"),
                      {"x": True, "y": True, "width": True, "height": True})
        x, y = _number(ctx, rm, "x", f"{kpath}.x"), _number(ctx, rm, "y", f"{kpath}.y")
        w = _number(ctx, rm, "width", f"{kpath}.width", positive=True)
        h = _number(ctx, rm, "height", f"{kpath}.height", positive=True)
        return Polygon(((x, y), (x + w, y), (x + w, y + h), (x, y + h)), margin)
    verts = _sequence(ctx, om, "polygon", kpath)
    if len(verts) < 3:
        raise ctx.fail("a polygon needs at least 3 vertices [[x, y], ...]", kpath,
                       _line_of(om, "polygon"))
    pts = tuple(_pair(ctx, verts, i, f"{kpath}[{i}]") for i in range(len(verts)))
    arr = np.asarray(pts)
    area = 0.5 * np.sum(arr[:, 0] * np.roll(arr[:, 1], -1) - np.roll(arr[:, 0], -1) * arr[:, 1])
    if abs(area) < 1e-12:
        raise ctx.fail("polygon has zero area", kpath, _line_of(om, "polygon"))
    return Polygon(pts, margin)


def _parse_person(ctx: _Ctx, item: Any, path: str, line: int | None) -> Person:
    pm = _mapping(ctx, item, path, line, {"id": True, "x": True, "y": True, "heading": False,
                                           "velocity": False, "waypoints": False})
    pid = pm["id"]
    if isinstance(pid, bool) or not isinstance(pid, (str, int)):
        raise ctx.fail(f"expected a string or integer id, got {pid!r}", f"{path}.id",
                       _line_of(pm, "id"))
    velocity = _pair(ctx, pm, "velocity", f"{path}.velocity") if "velocity" in pm else None
    waypoints: list[Waypoint] = []
    if "waypoints" in pm:
        if velocity is not None:
            raise ctx.fail("give either 'velocity' or 'waypoints', not both", path, line)
        wl = _sequence(ctx, pm, "waypoints", f"{path}.waypoints")
        for j, w in enumerate(wl):
            wpath = f"{path}.waypoints[{j}]"
            wm = _mapping(ctx, w, wpath, _line_of(wl, j),
                          {"t": True, "x": True, "y": True, "heading": False})
            wp = Waypoint(
                t=_number(ctx, wm, "t", f"{wpath}.t", nonneg=True),
                x=_number(ctx, wm, "x", f"{wpath}.x"),
                y=_number(ctx, wm, "y", f"{wpath}.y"),
                heading=_angle(ctx, wm, "heading", f"{wpath}.heading") if "heading" in wm
                else None,
            )
            if waypoints and wp.t <= waypoints[-1].t:
                raise ctx.fail(f"waypoint times must increase (t={wp.t} after "
                               f"t={waypoints[-1].t})", f"{wpath}.t", _line_of(wm, "t"))
            waypoints.append(wp)
    if "heading" in pm:
        heading = _angle(ctx, pm, "heading", f"{path}.heading")
    elif velocity is not None and (velocity[0] or velocity[1]):
        heading = math.atan2(velocity[1], velocity[0])
    elif waypoints and waypoints[0].heading is not None:
        heading = waypoints[0].heading
    elif len(waypoints) > 1:
        heading = math.atan2(waypoints[1].y - waypoints[0].y, waypoints[1].x - waypoints[0].x)
    else:
        raise ctx.fail("missing required key 'heading' (it may be left out only for a person "
                       "who moves)", path, line)
    x = _number(ctx, pm, "x", f"{path}.x")
    y = _number(ctx, pm, "y", f"{path}.y")
    if waypoints:
        w0 = waypoints[0]
        if w0.t > 0:
            waypoints.insert(0, Waypoint(0.0, x, y, heading))
        elif math.hypot(w0.x - x, w0.y - y) > 1e-9:
            raise ctx.fail(f"the waypoint at t=0 ({w0.x:g}, {w0.y:g}) must be the person's "
                           f"position ({x:g}, {y:g}); leave it out or start later",
                           f"{path}.waypoints[0]", _line_of(pm["waypoints"], 0))
    return Person(id=str(pid), x=x, y=y, heading=heading, velocity=velocity,
                  waypoints=tuple(waypoints))


def _apply_params(ctx: _Ctx, params: SocialParams, data: Any, source: str | None,
                  path: str) -> SocialParams:
    sub = _Ctx(source or ctx.source)
    line = getattr(data, "line", None)
    names = SocialParams.field_names()
    pm = _mapping(sub, data, path, line, {n: False for n in names})
    values = {}
    for k in pm:
        values[k] = _number(sub, pm, k, f"{path}.{k}" if path else k)
    try:
        return params.with_overrides(values)
    except ValueError as exc:
        raise sub.fail(str(exc), path, line) from None


def _check_placement(ctx: _Ctx, sc: Scenario, plist: Any, robot_map: Any) -> None:
    for i, p in enumerate(sc.people):
        item = plist[i]
        pts = [(p.x, p.y)] + [(w.x, w.y) for w in p.waypoints]
        for k, pt in enumerate(pts):
            where = f"people[{i}]" if k == 0 else f"people[{i}].waypoints[{k - 1}]"
            line = _line_of(item, "x") if k == 0 else _line_of(item["waypoints"], k - 1)
            if not sc.in_bounds(np.array([pt]))[0]:
                raise ctx.fail(f"person {p.id!r} at ({pt[0]:g}, {pt[1]:g}) is outside the map "
                               f"bounds {list(sc.bounds)}", where, line)
            if sc.obstacles and obstacle_clearance(np.array([pt]), sc.obstacles)[0] < 0:
                raise ctx.fail(f"person {p.id!r} at ({pt[0]:g}, {pt[1]:g}) is inside an "
                               "obstacle's reactive boundary", where, line)
    r = sc.robot
    if not sc.in_bounds(np.array([[r.x, r.y]]))[0]:
        raise ctx.fail(f"robot at ({r.x:g}, {r.y:g}) is outside the map bounds "
                       f"{list(sc.bounds)}", "robot", _line_of(robot_map, "x"))
    if sc.obstacles and obstacle_clearance(np.array([[r.x, r.y]]), sc.obstacles)[0] < r.radius:
        raise ctx.fail(f"robot at ({r.x:g}, {r.y:g}) overlaps an obstacle's reactive boundary",
                       "robot", _line_of(robot_map, "x"))


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError("file not found", source=str(path)) from None
    except OSError as exc:
        raise ScenarioError(f"cannot read file ({exc.strerror})", source=str(path)) from None
    try:
        return yaml.load(text, Loader=_LineLoader)  # noqa: S506 - SafeLoader subclass
    except ScenarioError as exc:
        raise ScenarioError(exc.detail, source=str(path), field=exc.field, line=exc.line) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"not valid YAML: {problem}", source=str(path), line=line) from None


def builtin_scenarios() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package."""
    files = resources.files("ompl_social.scene.builtin")
    return tuple(sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".yaml")))


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a YAML file, or a built-in scenario by name.

    Parameters
    ----------
    path_or_name : str or Path
        A path to a ``.yaml`` file, or one of :func:`builtin_scenarios` (e.g. ``"default"``).

    Raises
    ------
    ScenarioError
        For a missing file, invalid YAML or an invalid scenario.

    Examples
    --------
    >>> sc = load_scenario("default")
    >>> sc.poses().shape
    (10, 3)
    """
    s = str(path_or_name)
    if s in builtin_scenarios() and not Path(s).exists():
        res = resources.files("ompl_social.scene.builtin") / f"{s}.yaml"
        with resources.as_file(res) as p:
            return parse_scenario(_read_yaml(p), source=s, base_dir=p.parent)
    path = Path(s)
    if not path.exists() and path.suffix == "":
        raise ScenarioError(
            "no such file, and not a built-in scenario "
            f"(built-ins: {', '.join(builtin_scenarios())})",
            source=s,
        )
    return parse_scenario(_read_yaml(path), source=str(path), base_dir=path.parent)
