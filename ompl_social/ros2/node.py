"""The ROS 2 node: people and odometry in; groups, social costmap, plan, goal and cmd_vel out.

:class:`SocialNavNode` runs the project's one cruise policy
(:class:`~ompl_social.cruising.OnlineCruise`) on live ROS 2 inputs, the way the MAVLink
bridge (:mod:`ompl_social.hardware.bridge`) does on motion capture:

* a **planner worker** thread calls :meth:`OnlineCruise.step` with the newest robot and people
  poses whenever it is free, then publishes what the step perceived and decided (markers,
  costmap, plan, goal, status);
* the **control timer** (``control_rate``, 10 Hz) never waits for it: it tracks the current
  sub-path with :func:`~ompl_social.cruising.pursuit.pure_pursuit` and the
  :class:`~ompl_social.cruising.pursuit.SetpointShaper`, and publishes one Twist per tick;
* **watchdogs**: people older than ``people_timeout``, odometry older than ``odom_timeout``
  or a planner silent for ``planner_timeout`` make every tick publish a zero Twist until the
  inputs are fresh again.

Frames follow REP 103 / 105. People arrive as a geometry_msgs/PoseArray (one pose per person,
ids by order, see the ``people_ids`` parameter) in ``map_frame`` or ``odom_frame``; the
robot's nav_msgs/Odometry in either; a pose in ``odom_frame`` is put in the map by the fixed
``odom_in_map`` pose (no TF lookup). Twist is in the body frame (x forward, z yaw rate).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
import math
import signal
import threading
import time
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseArray, PoseStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from ompl_social.arrays import wrap_angle
from ompl_social.cruising.online import OnlineCruise
from ompl_social.cruising.options import CruiseOptions
from ompl_social.cruising.policy import Command, CommandKind
from ompl_social.cruising.pursuit import STOP, PursuitConfig, SetpointShaper, pure_pursuit
from ompl_social.cruising.records import FailureKind
from ompl_social.model.geometry import Polygon
from ompl_social.ros2 import messages as m
from ompl_social.ros2.carry import carried_path
from ompl_social.ros2.config import PARAMETERS, NodeConfig, Ros2Error
from ompl_social.scene.loader import load_scenario
from ompl_social.scene.scenario import Scenario

__all__ = ["SocialNavNode", "to_ros", "grid_obstacles", "TOPICS"]

log = logging.getLogger(__name__)

#: Topic names (relative: a namespace or a remapping applies) and their types.
TOPICS = {
    "people": "geometry_msgs/msg/PoseArray",
    "odom": "nav_msgs/msg/Odometry",
    "map": "nav_msgs/msg/OccupancyGrid",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "social_markers": "visualization_msgs/msg/MarkerArray",
    "social_goal": "geometry_msgs/msg/PoseStamped",
    "social_plan": "nav_msgs/msg/Path",
    "social_costmap": "nav_msgs/msg/OccupancyGrid",
    "social_status": "std_msgs/msg/String",
}

_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST)


def to_ros(cls: Any, value: dict[str, Any]) -> Any:
    """An rclpy message of class ``cls`` filled from a dict of :mod:`~ompl_social.ros2.messages`.
    """
    msg = cls()
    for name, spec in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True):
        if name not in value:
            continue
        v = value[name]
        if isinstance(v, dict):
            setattr(msg, name, to_ros(type(getattr(msg, name)), v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            elem = _message_class(spec.value_type)
            setattr(msg, name, [to_ros(elem, e) for e in v])
        else:
            setattr(msg, name, v)
    return msg


_CLASSES: dict[tuple[str, ...], Any] = {}


def _message_class(t: Any) -> Any:
    key = (*t.namespaces, t.name)
    if key not in _CLASSES:
        mod = importlib.import_module(".".join(t.namespaces))
        _CLASSES[key] = getattr(mod, t.name)
    return _CLASSES[key]


def grid_obstacles(msg: OccupancyGrid, threshold: int, max_cells: int = 4000
                   ) -> tuple[Polygon, ...]:
    """Occupied cells of a map (value >= ``threshold``) as rectangles, one per run of
    occupied cells in a row; rows are merged by twos, fours... until at most ``max_cells``
    runs remain. The map's origin may be rotated about z."""
    w, h, res = int(msg.info.width), int(msg.info.height), float(msg.info.resolution)
    if w * h == 0 or not res > 0 or len(msg.data) != w * h:
        return ()
    occ = np.asarray(msg.data, dtype=np.int16).reshape(h, w) >= threshold
    o = msg.info.origin
    yaw = m.yaw_of(o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w)
    c, s = math.cos(yaw), math.sin(yaw)
    step = 1
    while True:
        rows = occ if step == 1 else np.logical_or.reduceat(occ, np.arange(0, h, step), axis=0)
        runs = _runs(rows)
        if len(runs) <= max_cells:
            break
        step *= 2
    out = []
    for r, j0, j1 in runs:
        x0, x1 = j0 * res, j1 * res
        y0, y1 = r * step * res, min(h, (r + 1) * step) * res
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        out.append(Polygon(tuple((o.position.x + c * x - s * y, o.position.y + s * x + c * y)
                                 for x, y in corners)))
    return tuple(out)


def _runs(rows: np.ndarray) -> list[tuple[int, int, int]]:
    out: list[tuple[int, int, int]] = []
    for r, row in enumerate(rows):
        padded = np.concatenate([[False], row, [False]]).astype(np.int8)
        d = np.diff(padded)
        out.extend((r, int(a), int(b)) for a, b in zip(np.flatnonzero(d == 1),
                                                      np.flatnonzero(d == -1), strict=True))
    return out


class SocialNavNode(Node):
    """The node (see the module docstring). ROS parameters: :data:`PARAMETERS`.

    Parameters
    ----------
    name : str
        Node name.
    scenario : Scenario, optional
        Overrides the ``scenario`` parameter (tests, embedding).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``parameter_overrides``, ``namespace``...).
    """

    def __init__(self, name: str = "ompl_social", scenario: Scenario | None = None,
                 **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        for pname, (default, text) in PARAMETERS.items():
            self.declare_parameter(pname, default, ParameterDescriptor(
                description=text, dynamic_typing=True))
        values = {p: self.get_parameter(p).value for p in PARAMETERS}
        self.config = cfg = NodeConfig.from_values(values)
        self.scenario = scenario if scenario is not None else load_scenario(cfg.scenario)
        opts = CruiseOptions(planner=cfg.planner,
                             plan_time=max(cfg.plan_time, 2.0) if cfg.plan_iterations
                             else cfg.plan_time,
                             improve_time=0.01 if not cfg.plan_iterations else None,
                             plan_iterations=cfg.plan_iterations or None, seed=cfg.seed,
                             reach_tolerance=cfg.reach_tolerance,
                             replan_period=cfg.replan_period, max_time=1e9, max_cycles=10**6)
        self.cruise = OnlineCruise(self.scenario, options=opts)
        self.pursuit = PursuitConfig(max_speed=cfg.max_speed, max_yaw_rate=cfg.max_yaw_rate,
                                     max_accel=cfg.max_accel, max_yaw_accel=cfg.max_yaw_accel,
                                     lookahead=cfg.lookahead)
        self.shaper = SetpointShaper(self.pursuit)
        self.recorder = None
        if cfg.mcap:
            from ompl_social.ros2.mcap import McapRecorder

            self.recorder = McapRecorder(cfg.mcap)
        self._t0 = self._now()
        if self.recorder is not None:
            self.recorder.metadata("ompl_social", {
                "scenario": self.scenario.source, "name": self.scenario.name,
                "start": repr(self._t0), "map_frame": cfg.map_frame})
        self._robot: tuple[float, np.ndarray] | None = None
        self._people: tuple[float, dict[str, np.ndarray]] | None = None
        self._map_obstacles: tuple[Polygon, ...] | None = None
        self.command: Command | None = None
        self.answered_at: float | None = None
        self.planner_errors = 0
        self.rejected: dict[str, int] = {}
        self.state: str = "starting"
        self.reason: str | None = "waiting for people and odometry"
        self._last_tick: float | None = None
        self._last_publish = -math.inf
        self._goal_key: tuple[float, float] | None = None
        #: the tracked path of the command issued at [0] when it drives on past its end
        self._carry: tuple[float, np.ndarray | None] = (-math.inf, None)
        self._cond = threading.Condition()
        self._pending: tuple[np.ndarray, dict[str, np.ndarray], float] | None = None
        self._stop = False
        self._make_topics()
        self._worker = threading.Thread(target=self._work, name="planner", daemon=True)
        self._worker.start()
        self.create_timer(1.0 / cfg.control_rate, self._tick)
        self.get_logger().info(
            f"scenario {self.scenario.name}: {len(self.scenario.ids)} people, planner "
            f"{cfg.planner}, drive {'on' if cfg.drive else 'off'}")

    # -- set-up -------------------------------------------------------------------------
    def _make_topics(self) -> None:
        self.create_subscription(PoseArray, "people", self._on_people, qos_profile_sensor_data)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.create_subscription(OccupancyGrid, "map", self._on_map, _LATCHED)
        self.pub_markers = self.create_publisher(MarkerArray, "social_markers", 10)
        self.pub_goal = self.create_publisher(PoseStamped, "social_goal", 10)
        self.pub_plan = self.create_publisher(Path, "social_plan", 10)
        self.pub_costmap = self.create_publisher(OccupancyGrid, "social_costmap", _LATCHED)
        self.pub_status = self.create_publisher(String, "social_status", 10)
        self.pub_cmd = self.create_publisher(Twist, "cmd_vel", 10) if self.config.drive \
            else None

    def _now(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    def _to_map(self, frame: str, x: float, y: float, yaw: float) -> np.ndarray | None:
        cfg = self.config
        if frame == cfg.map_frame:
            return np.array([x, y, yaw])
        if frame == cfg.odom_frame:
            ox, oy, oth = cfg.odom_in_map
            c, s = math.cos(oth), math.sin(oth)
            return np.array([ox + c * x - s * y, oy + s * x + c * y,
                             wrap_angle(yaw + oth)])
        return None

    def _reject(self, what: str, why: str) -> None:
        n = self.rejected[what] = self.rejected.get(what, 0) + 1
        if n == 1 or n % 100 == 0:
            self.get_logger().warning(f"{what} rejected ({n} so far): {why}")

    # -- inputs -------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        pose = self._to_map(msg.header.frame_id, p.x, p.y, m.yaw_of(q.x, q.y, q.z, q.w))
        if pose is None:
            self._reject("odometry", f"frame {msg.header.frame_id!r} is neither "
                                     f"{self.config.map_frame!r} nor {self.config.odom_frame!r}")
            return
        if not np.all(np.isfinite(pose)):
            self._reject("odometry", "non-finite pose")
            return
        now = self._now()
        self._robot = (now, pose)
        if self.recorder is not None:
            self.recorder.write("/odom", m.odometry(pose, self.config.map_frame,
                                                    self.config.base_frame, now), now)

    def _on_people(self, msg: PoseArray) -> None:
        rows = []
        for p in msg.poses:
            q = p.orientation
            row = self._to_map(msg.header.frame_id, p.position.x, p.position.y,
                               m.yaw_of(q.x, q.y, q.z, q.w))
            if row is None:
                self._reject("people", f"frame {msg.header.frame_id!r} is neither "
                                       f"{self.config.map_frame!r} nor "
                                       f"{self.config.odom_frame!r}")
                return
            rows.append(row)
        arr = np.array(rows, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(arr)):
            self._reject("people", "non-finite pose")
            return
        ids = self._ids(len(arr))
        now = self._now()
        self._people = (now, dict(zip(ids, arr, strict=True)))
        if self.recorder is not None:
            self.recorder.write("/people", m.pose_array(arr, self.config.map_frame, now), now)

    def _ids(self, n: int) -> tuple[str, ...]:
        given = self.config.people_ids
        if len(given) == n:
            return given
        if given:
            self._reject("people ids", f"{n} poses for {len(given)} people_ids; using indices")
        elif len(self.scenario.ids) == n:
            return self.scenario.ids
        return tuple(f"person{i}" for i in range(n))

    def _on_map(self, msg: OccupancyGrid) -> None:
        if msg.header.frame_id not in ("", self.config.map_frame):
            self._reject("map", f"frame {msg.header.frame_id!r} is not "
                                f"{self.config.map_frame!r}")
            return
        obstacles = grid_obstacles(msg, self.config.occupied_threshold)
        with self._cond:
            self._map_obstacles = obstacles
        self.get_logger().info(f"map {msg.info.width}x{msg.info.height}: {len(obstacles)} "
                               "obstacle rectangles")

    # -- planner worker -----------------------------------------------------------------
    def _work(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait(0.5)
                if self._stop:
                    return
                assert self._pending is not None
                robot, people, t = self._pending
                self._pending = None
                obstacles, self._map_obstacles = self._map_obstacles, None
            if obstacles is not None:
                sc = self.cruise.scenario
                self.cruise.scenario = dataclasses.replace(
                    sc, obstacles=self.scenario.obstacles + obstacles)
            try:
                cmd = self.cruise.step(robot, people, t - self._t0)
            except Exception as exc:  # no answer: the stale watchdog acts
                self.planner_errors += 1
                self.get_logger().warning(f"planner failed: {type(exc).__name__}: {exc}")
                continue
            if cmd.issued != self._carry[0] and self.cruise.scene is not None:
                self._carry = (cmd.issued, carried_path(cmd, self.cruise.scene,
                                                        self.config.subgoal_carry))
            self.command, self.answered_at = cmd, self._now()
            try:
                self._publish_outputs(cmd)
            except Exception as exc:  # keep planning; outputs are best effort
                self.get_logger().warning(f"publishing failed: {type(exc).__name__}: {exc}")

    def _publish_outputs(self, cmd: Command) -> None:
        cfg, now = self.config, self._now()
        frame = cfg.map_frame
        if cmd.kind is CommandKind.FOLLOW and cmd.path is not None:
            self._emit(self.pub_plan, Path, "/social_plan",
                       m.path(cmd.path, frame, now, cmd.heading), now)
        if cmd.oop is not None:
            key = (round(float(cmd.oop.position[0]), 3), round(float(cmd.oop.position[1]), 3))
            if key != self._goal_key:
                self._goal_key = key
                self._emit(self.pub_goal, PoseStamped, "/social_goal", m.goal(cmd.oop, frame,
                                                                              now), now)
        scene = self.cruise.scene
        if scene is not None and now - self._last_publish >= 1.0 / cfg.publish_rate:
            self._last_publish = now
            self._emit(self.pub_markers, MarkerArray, "/social_markers",
                       m.markers(scene, frame, now), now)
            self._emit(self.pub_costmap, OccupancyGrid, "/social_costmap",
                       m.costmap(scene, frame, now, cfg.costmap_resolution), now)
            self._emit(self.pub_status, String, "/social_status",
                       {"data": json.dumps(self.status())}, now)

    def _emit(self, pub: Any, cls: Any, topic: str, value: dict[str, Any], t: float) -> None:
        pub.publish(to_ros(cls, value))
        if self.recorder is not None:
            self.recorder.write(topic, value, t)

    def status(self) -> dict[str, Any]:
        """State, reason, current command, target, groups, visits (arrivals: time on the node
        clock, group, OOP, required heading, A_r of eq 25) and counters."""
        c = self.cruise
        cmd = self.command
        return {"state": self.state, "reason": self.reason,
                "command": None if cmd is None else str(cmd.kind),
                "target": None if c.target is None else "+".join(c.target),
                "groups": [] if c.scene is None else [
                    "+".join(sorted(c.scene.scenario.ids[i] for i in c.scene.members(k)))
                    for k in range(c.scene.n_groups)],
                "visited": ["+".join(k) for k in c.visited],
                "oops_visited": [list(p) for p in c.oops_visited],
                "arrivals": [{"t": a.time + self._t0, "group": "+".join(a.group),
                              "oop": list(a.oop), "heading": a.heading,
                              "arrive_rate": round(a.arrive_rate, 4), "visited": a.visited}
                             for a in c.arrivals],
                "plans": len(c.plans), "plans_failed": sum(not r.solved for r in c.plans),
                "failures": [{"t": round(f.time + self._t0, 3), "kind": str(f.kind),
                              "group": "+".join(f.group), "message": f.message}
                             for f in c.failures[-20:]],
                "given_up": sorted({"+".join(f.group) for f in c.failures
                                     if f.kind is FailureKind.GIVEN_UP}),
                "planner_errors": self.planner_errors, "rejected": dict(self.rejected)}

    # -- control loop -------------------------------------------------------------------
    def _fault(self, now: float) -> str | None:
        cfg = self.config
        if self._robot is None:
            return "no odometry yet"
        if now - self._robot[0] > cfg.odom_timeout:
            return f"odometry stale (> {cfg.odom_timeout:g} s)"
        if self._people is None:
            return "no people yet"
        if now - self._people[0] > cfg.people_timeout:
            return f"people stale (> {cfg.people_timeout:g} s)"
        since = self.answered_at if self.answered_at is not None else self._t0
        if now - since > cfg.planner_timeout:
            return f"planner silent for > {cfg.planner_timeout:g} s"
        return None

    def _tick(self) -> None:
        now = self._now()
        dt = now - self._last_tick if self._last_tick is not None else 1.0 / \
            self.config.control_rate
        self._last_tick = now
        robot, people = self._robot, self._people
        if robot is not None and people is not None \
                and now - robot[0] <= self.config.odom_timeout \
                and now - people[0] <= self.config.people_timeout:
            with self._cond:
                self._pending = (robot[1].copy(), dict(people[1]), now)
                self._cond.notify()
        fault = self._fault(now)
        sp = STOP
        if fault is not None:
            if self.state != "stopped" or self.reason != fault:
                if self.state in ("driving", "done"):
                    self.get_logger().warning(f"stopping the base: {fault}")
                self.state, self.reason = "stopped", fault
            sp = self.shaper.stop()
        else:
            cmd = self.command
            if cmd is not None and cmd.kind is CommandKind.FOLLOW and cmd.path is not None:
                self.state, self.reason = "driving", None
                assert robot is not None
                x, y, th = (float(v) for v in robot[1])
                sp = self.shaper.shape(pure_pursuit(self._tracked(cmd), (x, y, th),
                                                    self.pursuit, cmd.heading), max(dt, 1e-3))
            else:
                kind = "planning" if cmd is None else str(cmd.kind)
                self.state = "done" if cmd is not None and cmd.kind is CommandKind.END \
                    else "waiting"
                self.reason = kind
                sp = self.shaper.stop()
        if self.pub_cmd is not None:
            value = m.twist(sp.forward, sp.yaw_rate)
            self.pub_cmd.publish(to_ros(Twist, value))
            if self.recorder is not None:
                self.recorder.write("/cmd_vel", value, now)

    def _tracked(self, cmd: Command) -> np.ndarray:
        """The path to track: the command's remaining sub-path, carried on past an
        intermediate sub-goal by ``subgoal_carry`` when that was free (ros2/carry.py)."""
        assert cmd.path is not None
        issued, carried = self._carry
        if carried is None or issued != cmd.issued:
            return cmd.path
        return np.vstack([cmd.path, carried[-1:]])

    def close(self) -> None:
        """Stop the worker, send a last zero Twist and close the recording."""
        with self._cond:
            self._stop = True
            self._cond.notify()
        self._worker.join(timeout=5.0)
        if self.pub_cmd is not None and rclpy.ok():
            self.pub_cmd.publish(Twist())
        if self.recorder is not None:
            now = self._now()
            if self.pub_cmd is not None:
                self.recorder.write("/cmd_vel", m.twist(0.0, 0.0), now)
            self.recorder.write("/social_status", {"data": json.dumps(self.status())}, now)
            self.recorder.close()


def run_node(parameters: dict[str, Any] | None = None, ros_args: list[str] | None = None,
             duration: float | None = None) -> dict[str, Any]:
    """Spin a :class:`SocialNavNode` until Ctrl-C (or ``duration`` s); returns its status.

    ``ros_args`` are ROS command-line arguments (what follows ``--ros-args``: ``-p
    name:=value``, ``-r from:=to``, ``--params-file f.yaml``); ``parameters`` override them.
    """
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    overrides = [Parameter(k, value=v) for k, v in (parameters or {}).items()]
    # SIGINT (Ctrl-C) and SIGTERM raise KeyboardInterrupt here, so the node stops its worker,
    # sends a zero Twist and closes the recording before the context goes away (SIGINT is
    # set explicitly: a process started in the background inherits it ignored)
    rclpy.init(args=["ompl-social", "--ros-args", *(ros_args or [])],
               signal_handler_options=SignalHandlerOptions.NO)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.default_int_handler)
    node: SocialNavNode | None = None
    try:
        node = SocialNavNode(parameter_overrides=overrides)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        t_end = None if duration is None else time.monotonic() + duration
        try:
            while rclpy.ok() and (t_end is None or time.monotonic() < t_end):
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return node.status()
    except rclpy.exceptions.ParameterException as exc:
        raise Ros2Error(str(exc)) from None
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
