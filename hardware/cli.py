"""The ``bridge`` and ``sim-vehicle`` subcommands.

``add_bridge_parser(subparsers)`` and ``add_sim_vehicle_parser(subparsers)`` add them to
any argparse CLI (``ompl-social``; ``python -m ompl_social.hardware`` also works). Each
sets ``func``, which takes the parsed arguments and returns an exit status. User errors
raise :class:`~ompl_social.hardware.errors.BridgeError` (an ``OmplSocialError``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib.util
import logging
import math
import signal
import stat
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any, Protocol

from ompl_social.cruising.pursuit import PursuitConfig
from ompl_social.outputs import Outputs
from ompl_social.ranges import Parser, integer, real
from ompl_social.ros2.mcap import BridgeRecorder
from ompl_social.scene.loader import load_scenario
from ompl_social.scene.scenario import Scenario

from .bridge import Bridge
from .errors import BridgeError
from .mavlink_link import MavlinkLink
from .mocap import MOCAP_BACKENDS
from .navigation import CruiseNavigator, Navigator
from .pose_source import PoseSource
from .poses import open_pose_source
from .safety import EStop, KeyEStopListener, SafetyConfig, UdpEStopListener
from .samples import FrameConvention, SampleValidator
from .settings import (
    BridgeConfig,
    BridgeStatus,
    HoldOutcome,
    StopReason,
    format_status,
)
from .sim_vehicle import SimVehicle, SimVehicleConfig

__all__ = ["add_bridge_parser", "add_sim_vehicle_parser", "main"]

log = logging.getLogger(__name__)


#: What the bridge calls with each tick's status.
StatusCallback = Callable[[BridgeStatus], None]


class _Closeable(Protocol):
    def close(self) -> None: ...

#: Longest timeout (s) and run (s) the options accept: an hour, a year.
MAX_TIMEOUT, MAX_DURATION = 3600.0, 3.2e7


def _positive(hi: float, unit: str) -> Callable[[str], float]:
    return real(0, hi, lo_open=True, unit=unit)


def _seconds(hi: float = MAX_TIMEOUT) -> Callable[[str], float]:
    return real(0, hi, lo_open=True, unit="s")


def _host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        p = -1
    if not 0 < p < 65536:
        raise argparse.ArgumentTypeError(f"{text!r}: expected HOST:PORT")
    return host or "127.0.0.1", p


def _triple(text: str) -> tuple[float, float, float]:
    x, y, heading = _floats(3, "X,Y,HEADING (m, m, rad) with |X|, |Y| <= 1e4 m and "
                            "|HEADING| <= 2 pi", (1e4, 1e4, math.tau))(text)
    return x, y, heading


def _floats(n: int, what: str, most: tuple[float, ...] | None = None
            ) -> Callable[[str], tuple[float, ...]]:
    """A ``type=`` for ``n`` comma-separated finite numbers, each of magnitude <= ``most``."""
    limits = most or (1e4,) * n

    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(v) for v in text.split(","))
        except ValueError:
            vals = ()
        if len(vals) != n or not all(abs(v) <= m for v, m in zip(vals, limits, strict=True)):
            raise argparse.ArgumentTypeError(f"{text[:60]!r}: expected {what}")
        return vals
    return parse


def _rc_events(text: str) -> tuple[tuple[float, str], ...]:
    out = []
    for item in filter(None, (t.strip() for t in text.split(";"))):
        t, _, action = item.partition(":")
        try:
            when = float(t)
        except ValueError:
            when = math.nan
        action = action.strip().upper()
        if not (math.isfinite(when) and when >= 0) or action not in (
                "MANUAL", "HOLD", "GUIDED", "OFFBOARD", "DISARM"):
            raise argparse.ArgumentTypeError(
                f"{item!r}: expected T:ACTION with T >= 0 s and ACTION one of MANUAL, HOLD, "
                "GUIDED, OFFBOARD, DISARM")
        out.append((when, action))
    return tuple(out)


def add_bridge_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``bridge``: run the online cruise on live poses and stream setpoints."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "bridge", help="drive a real (or emulated) robot: live poses -> cruise -> MAVLink",
        description="Run the online cruise on live poses and send velocity setpoints over "
        "MAVLink. E-stop: SIGUSR1, a line starting with 'e' on the console, or a UDP "
        "datagram 'ESTOP' to --estop-port. Ctrl-C leaves the base stopped (HOLD).")
    p.add_argument("--connect", metavar="URL",
                   help="pymavlink connection: udpin:HOST:PORT, udpout:HOST:PORT, "
                   "tcp:HOST:PORT or /dev/ttyUSB0,57600 (not needed with --dry-run)")
    p.add_argument("--mocap", metavar="SOURCE", required=True,
                   help="udp:HOST:PORT, replay:FILE.csv|.jsonl, or BACKEND:HOST with BACKEND "
                   "vicon, optitrack, qualisys, vrpn, mock")
    p.add_argument("--scenario", metavar="SCENARIO", required=True,
                   help="scenario file or built-in name (map bounds = geofence)")
    p.add_argument("--dry-run", action="store_true", help="compute setpoints, send nothing")
    p.add_argument("--autopilot", choices=("auto", "ardupilot", "px4"), default="auto")
    p.add_argument("--robot-body", default="robot", help="mocap name of the robot's body")
    p.add_argument("--frame", choices=("enu", "flu", "ned", "yup"), default="enu",
                   help="axes of the mocap source (default enu)")
    p.add_argument("--units", choices=("m", "mm"), default="m", help="mocap length unit")
    p.add_argument("--frame-offset", type=_floats(2, "X,Y (metres, each within +-1e4)"),
                   default=(0.0, 0.0),
                   metavar="X,Y", help="world position of the mocap origin, m, added after "
                   "the axes are mapped (default 0,0)")
    p.add_argument("--yaw-offset", type=real(-math.tau, math.tau, unit="rad"), default=0.0,
                   metavar="RAD",
                   help="added to every mocap heading, rad (default 0)")
    p.add_argument("--rate", type=real(2, 100, lo_open=True, unit="Hz"), default=10.0,
                   help="setpoint rate, Hz (default 10)")
    p.add_argument("--max-speed", type=_positive(20, "m/s"), default=0.5,
                   help="m/s (default 0.5)")
    p.add_argument("--max-yaw-rate", type=_positive(20, "rad/s"), default=1.0,
                   help="rad/s (default 1.0)")
    p.add_argument("--max-accel", type=_positive(20, "m/s^2"), default=0.5,
                   help="m/s^2 (default 0.5)")
    p.add_argument("--min-turn-radius", type=real(0, 100, unit="m"), default=0.0, metavar="M",
                   help="Ackermann base: smallest turning radius, m; no turning on the spot "
                   "(default 0: a differential base)")
    p.add_argument("--mocap-timeout", type=_seconds(), default=0.5, help="s (default 0.5)")
    p.add_argument("--mocap-max-age", type=real(0, MAX_TIMEOUT, unit="s"), default=0.5,
                   help="reject UDP/replay samples stamped older than this, s (sender and "
                   "bridge share a clock); 0 disables (default 0.5)")
    p.add_argument("--planner-timeout", type=_seconds(), default=2.0, help="s (default 2)")
    p.add_argument("--vehicle-timeout", type=_seconds(), default=2.5, help="s (default 2.5)")
    p.add_argument("--people-timeout", type=_seconds(), default=1.0,
                   help="drop a person not seen for this long, s (default 1)")
    p.add_argument("--fence-margin", type=real(0, 100, unit="m"), default=0.2,
                   help="m from the map bounds")
    p.add_argument("--estop-port", type=integer(1, 65535), default=None,
                   help="listen for a UDP 'ESTOP' datagram on --estop-host:PORT")
    p.add_argument("--estop-host", default="127.0.0.1",
                   help="address the UDP e-stop listens on (default 127.0.0.1; 0.0.0.0: "
                   "every interface, for a remote e-stop box)")
    p.add_argument("--estop-disarm", action="store_true",
                   help="on an e-stop, also disarm the vehicle once it is stopped")
    p.add_argument("--any-vehicle-type", action="store_true",
                   help="drive a vehicle whose heartbeat is not MAV_TYPE_GROUND_ROVER")
    p.add_argument("--px4-setpoints", choices=("velocity", "body"), default="velocity",
                   help="PX4: world velocity vector (rovers steer along it; default) or "
                   "body speed + yaw rate")
    p.add_argument("--ekf-origin", type=_floats(3, "LAT,LON,ALT (|LAT| <= 90, |LON| <= 180 "
                                                "degrees, |ALT| <= 1e4 m)", (90, 180, 1e4)),
                   default=None,
                   metavar="LAT,LON,ALT", help="ArduPilot without GPS: send this EKF origin "
                   "(SET_GPS_GLOBAL_ORIGIN) before GUIDED")
    p.add_argument("--hold-timeout", type=_seconds(), default=5.0,
                   help="s the shutdown retries HOLD until the heartbeat reports it (default 5)")
    p.add_argument("--tlog", type=Path, default=None,
                   help="telemetry log (default runs/bridge-<time>.tlog)")
    p.add_argument("--mcap", metavar="RUN.mcap", default=None,
                   help="also record the run as ROS 2 messages in an MCAP file (odometry, "
                   "setpoints, people, groups, plans; needs the ros2 extra)")
    p.add_argument("--forward-pose", nargs="?", const="vision", default=None,
                   choices=("vision", "odometry"),
                   help="send the mocap pose to the vehicle as VISION_POSITION_ESTIMATE "
                   "(default when given) or ODOMETRY")
    p.add_argument("--planner", metavar="FILE.py:FACTORY", default=None,
                   help="planner plug-in: FACTORY(scenario) returns planner(robot, people); "
                   "default: the online cruise (ompl_social.cruising)")
    p.add_argument("--connect-timeout", type=_seconds(), default=10.0,
                   help="s to wait for the vehicle's heartbeat (default 10)")
    p.add_argument("--pose-timeout", type=_seconds(), default=5.0,
                   help="s to wait for the first robot pose (default 5)")
    p.add_argument("--no-arm", action="store_true", help="do not arm (vehicle armed by hand)")
    p.add_argument("--duration", type=_seconds(MAX_DURATION), default=None,
                   help="stop after this many s")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.set_defaults(func=run_bridge)
    return p


def add_sim_vehicle_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``sim-vehicle``: an ArduPilot-Rover-like MAVLink emulator with a mocap stream."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "sim-vehicle", help="MAVLink rover emulator that publishes its pose as mocap",
        description="Emulate an ArduPilot Rover over MAVLink (modes, arming, GUID_TIMEOUT, "
        "unicycle model, telemetry) and publish its true pose as a UDP JSON mocap stream.")
    p.add_argument("--listen", metavar="URL", default="udpin:127.0.0.1:14550",
                   help="MAVLink connection to serve (default udpin:127.0.0.1:14550)")
    p.add_argument("--mocap-to", metavar="HOST:PORT", type=_host_port, action="append",
                   default=None, help="send the mocap stream here (repeatable; default "
                   "127.0.0.1:5005)")
    p.add_argument("--scenario", default=None,
                   help="start at the scenario's robot pose and publish its people")
    p.add_argument("--start", type=_triple, default=None, metavar="X,Y,HEADING")
    p.add_argument("--guid-timeout", type=_seconds(), default=3.0, help="s (default 3)")
    p.add_argument("--robot-body", default="robot")
    p.add_argument("--mocap-rate", type=_positive(1000, "Hz"), default=30.0, help="Hz (default 30)")
    p.add_argument("--prearm-fail", action="store_true", help="refuse to arm")
    p.add_argument("--personality", choices=("rover", "copter", "px4-rover"), default="rover",
                   help="ArduPilot Rover (default), an ArduPilot copter, or a PX4 rover that "
                   "steers along the velocity vector")
    p.add_argument("--rc-events", type=_rc_events, default=(), metavar="T:ACTION;...",
                   help="act as the driver's RC at T seconds after start: ACTION is a mode "
                   "(MANUAL, HOLD, GUIDED; OFFBOARD on px4-rover) or DISARM, e.g. "
                   "'8:MANUAL;12:GUIDED'")
    p.add_argument("--needs-position", action="store_true",
                   help="refuse GUIDED and arming without an EKF origin and external "
                   "navigation, as ArduPilot does indoors without GPS")
    p.add_argument("--duration", type=_seconds(MAX_DURATION), default=None,
                   help="exit after this many s")
    p.set_defaults(func=run_sim_vehicle)
    return p


def _load_planner(spec: str | None, scenario: Scenario) -> Navigator:
    if spec is None:
        return CruiseNavigator(scenario)
    path, _, factory = spec.rpartition(":")
    if not path or not factory or not Path(path).is_file():
        raise BridgeError(f"--planner {spec!r}: expected FILE.py:FACTORY with an existing file")
    mod_spec = importlib.util.spec_from_file_location(f"_planner_{Path(path).stem}", path)
    if mod_spec is None or mod_spec.loader is None:
        raise BridgeError(f"--planner {spec!r}: cannot import {path}")
    module = importlib.util.module_from_spec(mod_spec)
    try:
        mod_spec.loader.exec_module(module)
        planner: Navigator = getattr(module, factory)(scenario)
        return planner
    except (AttributeError, ImportError, SyntaxError) as exc:
        raise BridgeError(f"--planner {spec!r}: {exc}") from exc


def _open_source(args: argparse.Namespace, frame: FrameConvention) -> PoseSource:
    """The pose source of ``--mocap`` (files and UDP streams with the age check)."""
    validator = None
    if args.mocap.split(":", 1)[0] not in MOCAP_BACKENDS:
        validator = SampleValidator(max_age=args.mocap_max_age or None)
    return open_pose_source(args.mocap, robot=args.robot_body, frame=frame,
                            validator=validator)


def _status_printer(args: argparse.Namespace, tty: bool) -> StatusCallback:
    """A status callback: one refreshed line on a terminal, a line a second otherwise."""
    last_print = [0.0]

    def show(st: BridgeStatus) -> None:
        if args.quiet or st.t - last_print[0] < (0.2 if tty else 1.0):
            return
        last_print[0] = st.t
        line = format_status(st)
        if args.dry_run:
            line = "[dry-run] " + line
        print(("\r" + line + "\x1b[K") if tty else line, end="" if tty else "\n",
              file=sys.stderr, flush=True)

    return show


#: ``bridge`` exit statuses besides 0 (done) and 2 (bad input).
EXIT_FAULT, EXIT_HOLD_UNCONFIRMED, EXIT_INTERRUPTED, EXIT_TERMINATED = 1, 3, 130, 143


def exit_status(final: BridgeStatus, estop_tripped: bool) -> int:
    """3 HOLD not confirmed, 130 Ctrl-C, 143 SIGTERM, 1 stopped by a fault (or an e-stop
    tripped at any time), 0 otherwise (done, or the run ended as asked)."""
    if final.hold is HoldOutcome.NOT_CONFIRMED:
        return EXIT_HOLD_UNCONFIRMED
    if final.reason is StopReason.INTERRUPTED:
        return EXIT_INTERRUPTED
    if final.reason is StopReason.TERMINATED:
        return EXIT_TERMINATED
    fault = final.reason is not None and final.reason.is_fault
    return EXIT_FAULT if estop_tripped or fault else 0


def _configs(args: argparse.Namespace
             ) -> tuple[PursuitConfig, SafetyConfig, BridgeConfig, FrameConvention]:
    """Tracker, safety, bridge and frame settings from the ``bridge`` arguments."""
    pursuit = PursuitConfig(max_speed=args.max_speed, max_yaw_rate=args.max_yaw_rate,
                            max_accel=args.max_accel, min_turn_radius=args.min_turn_radius)
    safety = SafetyConfig(mocap_timeout=args.mocap_timeout,
                          planner_timeout=args.planner_timeout,
                          vehicle_timeout=args.vehicle_timeout,
                          people_timeout=args.people_timeout)
    config = BridgeConfig(rate_hz=args.rate, autopilot=args.autopilot, dry_run=args.dry_run,
                          arm=not args.no_arm, forward_pose=args.forward_pose,
                          connect_timeout=args.connect_timeout, pose_timeout=args.pose_timeout,
                          vehicle_types=None if args.any_vehicle_type else (10,),
                          px4_setpoints=args.px4_setpoints, ekf_origin=args.ekf_origin,
                          estop_disarm=args.estop_disarm, hold_timeout=args.hold_timeout)
    frame = FrameConvention(axes=args.frame, units=args.units, offset=args.frame_offset,
                            yaw_offset=args.yaw_offset)
    return pursuit, safety, config, frame


def _report(final: BridgeStatus) -> None:
    """The closing lines: HOLD's outcome, then how the run ended."""
    if final.hold is not None:
        warn = final.hold is HoldOutcome.NOT_CONFIRMED
        tail = ": the vehicle may still be in GUIDED / OFFBOARD and armed" if warn else ""
        line = final.hold_message or f"HOLD {final.hold}"
        print(f"bridge: {'WARNING: ' if warn else ''}{line}{tail}", file=sys.stderr)
    print(f"bridge: {final.state}" + (f" ({final.message})" if final.message else ""),
          file=sys.stderr)


def _check_outputs(args: argparse.Namespace) -> tuple[Outputs, Path | None, str | None]:
    """The tlog (None in a dry run) and MCAP paths, checked before anything runs: never an
    input, never a folder, in a writable place."""
    # a replay source names its file after the scheme ("replay:poses.csv")
    outputs = Outputs([args.scenario, args.mocap, args.mocap.split(":", 1)[-1]])
    tlog = None if args.dry_run else (
        args.tlog or Path("runs") / time.strftime("bridge-%Y%m%d-%H%M%S.tlog"))
    if tlog is not None:
        outputs.file("--tlog", str(tlog))
    mcap = outputs.file("--mcap", args.mcap)
    for option, path in (("--tlog", tlog), ("--mcap", mcap)):
        if path is not None and Path(path).exists() and stat.S_ISFIFO(Path(path).stat().st_mode):
            # the logs stream for the whole run; opening a FIFO would wait for a reader
            raise BridgeError(f"{option} {path}: is a named pipe (FIFO); the bridge writes "
                              "its logs to regular files")
    return outputs, tlog, mcap


def _recording(show: StatusCallback, mcap_path: str | None, planner: Navigator
               ) -> tuple[StatusCallback, BridgeRecorder | None]:
    """The status callback, recording every status to ``mcap_path`` too when given."""
    if not mcap_path:
        return show, None
    recorder = BridgeRecorder(mcap_path, planner)

    def on_status(st: BridgeStatus) -> None:
        show(st)
        recorder(st)

    return on_status, recorder


def _run_recorded(bridge: Bridge, duration: float | None, recorder: BridgeRecorder | None,
                  mcap_path: str | None) -> BridgeStatus:
    """``bridge.run``, closing the MCAP recording (if any) whatever happens; a failed
    write (a full disk, ``/dev/full``) is an error unless the run already failed."""
    try:
        final = bridge.run(duration=duration)
    except BaseException:
        if recorder is not None:
            with contextlib.suppress(OSError):  # the run's own error is the one to report
                recorder.close(bridge.status)
        raise
    if recorder is not None:
        _close_output(functools.partial(recorder.close, bridge.status), "--mcap", mcap_path)
        print(f"wrote {mcap_path}", file=sys.stderr)
    return final


def _close_output(close: Callable[[], object], option: str, path: object) -> None:
    """Call ``close`` (it flushes an output file); an OSError becomes one BridgeError."""
    try:
        close()
    except OSError as exc:
        raise BridgeError(f"{option} {path}: cannot write ({exc.strerror or exc})") from None


def _close_all(closers: list[_Closeable], link: MavlinkLink | None, tlog: Path | None,
               failed: bool) -> None:
    """Close every resource, the last opened first. The link flushes the tlog: its failed
    write is reported (once every other resource is closed) unless the run already failed."""
    error: BridgeError | None = None
    for c in reversed(closers):
        try:
            _close_output(c.close, "--tlog", tlog) if c is link else c.close()
        except BridgeError as exc:
            error = error or exc
    if error is not None and not failed:
        raise error


def run_bridge(args: argparse.Namespace) -> int:
    """``bridge`` entry point; exit status as :func:`exit_status` (2: bad input)."""
    if not args.dry_run and not args.connect:
        raise BridgeError("--connect URL is required (or give --dry-run)")
    outputs, tlog, mcap_path = _check_outputs(args)
    scenario = load_scenario(args.scenario)
    outputs.add_inputs(scenario.inputs)
    planner = _load_planner(args.planner, scenario)
    pursuit, safety, config, frame = _configs(args)
    estop = EStop()
    closers: list[_Closeable] = []
    link: MavlinkLink | None = None
    ok = False
    stop_now = threading.Event()
    bridge_box: list[Bridge] = []

    def on_term(_signum: int, _frame: FrameType | None) -> None:
        stop_now.set()
        if bridge_box:
            bridge_box[0].request_stop(StopReason.TERMINATED, "terminated (SIGTERM)")

    interrupted_early = threading.Event()

    def on_int(_signum: int, _frame: FrameType | None) -> None:
        # Ctrl-C while connecting: nothing is streamed yet, abort at once. Once the setpoint
        # loop runs: a flag it reads every tick, never an exception mid-tick (which could
        # leave a lock held and the base without its stop sequence)
        stop_now.set()
        interrupted_early.set()
        if not bridge_box or not bridge_box[0].looping:
            raise KeyboardInterrupt
        bridge_box[0].interrupt()

    old = []
    if threading.current_thread() is threading.main_thread():
        old.append((signal.SIGUSR1, estop.install_signal(signal.SIGUSR1)))
        old.append((signal.SIGTERM, signal.signal(signal.SIGTERM, on_term)))
        old.append((signal.SIGINT, signal.signal(signal.SIGINT, on_int)))
    try:
        source = _open_source(args, frame)
        closers.append(source)
        source.start()
        if tlog is not None:
            link = MavlinkLink(args.connect, tlog=tlog)
            closers.append(link)
        if args.estop_port is not None:
            closers.append(UdpEStopListener(estop, args.estop_host, args.estop_port))
        if sys.stdin is not None and sys.stdin.isatty():
            KeyEStopListener(estop)
        tty = sys.stderr.isatty()
        on_status, recorder = _recording(_status_printer(args, tty), mcap_path, planner)
        bridge = Bridge(link, source, planner, bounds=scenario.bounds, pursuit=pursuit,
                        safety=safety, config=config, estop=estop,
                        geofence_margin=args.fence_margin, on_status=on_status)
        bridge_box.append(bridge)
        if interrupted_early.is_set():
            bridge.interrupt()
        elif stop_now.is_set():
            bridge.request_stop(StopReason.TERMINATED, "terminated (SIGTERM)")
        final = _run_recorded(bridge, args.duration, recorder, mcap_path)
        if tty and not args.quiet:
            print(file=sys.stderr)
        if tlog is not None:
            print(f"bridge: tlog {tlog}", file=sys.stderr)
        _report(final)
        ok = True
        return exit_status(final, estop.tripped)
    finally:
        try:
            _close_all(closers, link, tlog, failed=not ok)
        finally:
            for signum, handler in old:
                signal.signal(signum, handler)


def run_sim_vehicle(args: argparse.Namespace) -> int:
    """``sim-vehicle`` entry point: serves until Ctrl-C / SIGTERM / --duration, returns 0."""
    start = args.start
    people = None
    if args.scenario is not None:
        sc = load_scenario(args.scenario)
        if start is None:
            start = (sc.robot.x, sc.robot.y, sc.robot.heading)
        ids = sc.ids

        def people(t: float) -> list[tuple[str, float, float, float]]:
            return [(i, float(p[0]), float(p[1]), float(p[2])) for i, p in zip(ids, sc.poses(t),
                                                                                strict=True)]
    cfg = SimVehicleConfig(listen=args.listen, start=start or (0.0, 0.0, 0.0),
                           guid_timeout=args.guid_timeout, robot_name=args.robot_body,
                           mocap_hz=args.mocap_rate, prearm_ok=not args.prearm_fail,
                           personality=args.personality, needs_position=args.needs_position,
                           mocap_to=tuple(args.mocap_to or [("127.0.0.1", 5005)]))
    sim = SimVehicle(cfg, people=people)
    for when, action in args.rc_events:
        if (action == "OFFBOARD") != (args.personality == "px4-rover") and action in (
                "GUIDED", "OFFBOARD"):
            raise BridgeError(f"--rc-events {action}: not a mode of the {args.personality}")
        rc = sim.rc_disarm if action == "DISARM" else functools.partial(sim.rc_mode, action)
        timer = threading.Timer(when, rc)
        timer.daemon = True
        timer.start()
    done = threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda *_: done.set())
    sim.start()
    print(f"sim-vehicle: MAVLink on {cfg.listen}, mocap to "
          f"{', '.join(f'{h}:{p}' for h, p in cfg.mocap_to)}", file=sys.stderr, flush=True)
    try:
        done.wait(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m ompl_social.hardware {bridge,sim-vehicle} ...`` (same as ompl-social's)."""
    from ompl_social.errors import OmplSocialError

    parser = Parser(prog="python -m ompl_social.hardware")
    parser.add_argument("-v", "--verbose", action="store_true")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    add_bridge_parser(sub)
    add_sim_vehicle_parser(sub)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        return int(args.func(args))
    except OmplSocialError as exc:
        print(f"ompl-social: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
