"""Pose sources: frame conventions, sample rejection, UDP / replay / motioncapture inputs."""

from __future__ import annotations

import json
import math
import os
import socket
import threading
import time

import numpy as np
import pytest
from hw_helpers import HANG, wait_until
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_social.errors import OmplSocialError
from ompl_social.hardware.errors import BridgeError
from ompl_social.hardware.mocap import MotionCapturePoseSource
from ompl_social.hardware.pose_source import MAX_BODIES, MAX_NAME
from ompl_social.hardware.poses import ReplayPoseSource, UdpPoseSource, open_pose_source
from ompl_social.hardware.samples import FrameConvention, SampleValidator


def test_bridge_error_is_the_projects_base_error():
    assert issubclass(BridgeError, OmplSocialError)


@pytest.mark.parametrize(("axes", "pos", "yaw", "expected"), [
    ("enu", (1.0, 2.0, 0.5), 0.3, (1.0, 2.0, 0.3)),
    ("flu", (1.0, 2.0), 0.3, (1.0, 2.0, 0.3)),
    # NED: x north, y east, yaw clockwise from north -> ENU heading pi/2 - yaw
    ("ned", (2.0, 1.0, -0.5), 0.3, (1.0, 2.0, math.pi / 2 - 0.3)),
    # Y-up (Motive): ground is x-z, world north = -z; yaw about +y turns x towards -z
    ("yup", (1.0, 0.4, -2.0), 0.3, (1.0, 2.0, 0.3)),
])
def test_frame_conventions_with_yaw(axes, pos, yaw, expected):
    got = FrameConvention(axes=axes).to_world(pos, yaw=yaw)
    assert np.allclose(got, expected, atol=1e-9)


def test_millimetres_offset_and_yaw_offset():
    fc = FrameConvention(units="mm", offset=(10.0, -1.0), yaw_offset=math.pi / 2)
    x, y, h = fc.to_world((1500.0, 250.0, 0.0), yaw=0.0)
    assert (x, y) == pytest.approx((11.5, -0.75))
    assert h == pytest.approx(math.pi / 2)


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.sampled_from(["enu", "ned", "yup"]))
def test_quaternion_and_yaw_agree(yaw, axes):
    """A rotation by yaw about the source's up axis, as a quaternion, gives the same heading."""
    fc = FrameConvention(axes=axes)
    up = {"enu": (0, 0, 1), "ned": (0, 0, 1), "yup": (0, 1, 0)}[axes]
    q = [math.cos(yaw / 2)] + [math.sin(yaw / 2) * u for u in up]
    a = fc.to_world((1.0, 2.0, 3.0), yaw=yaw)
    b = fc.to_world((1.0, 2.0, 3.0), quaternion=q)
    assert np.allclose(a[:2], b[:2])
    assert math.cos(a[2] - b[2]) == pytest.approx(1.0)


def test_bad_frame_settings_raise_bridge_error():
    with pytest.raises(BridgeError, match="axes"):
        FrameConvention(axes="xyz")
    with pytest.raises(BridgeError, match="units"):
        FrameConvention(units="cm")


def _send(port: int, payload: bytes | dict) -> None:
    data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(data, ("127.0.0.1", port))


def _frame(t, bodies):
    return {"t": t, "bodies": bodies}


def test_udp_source_accepts_good_and_counts_every_bad_sample():
    with UdpPoseSource("127.0.0.1", 0, validator=SampleValidator(max_age=0.5)) as src:
        now = time.time()
        good = _frame(now, [{"name": "robot", "x": 1.0, "y": 2.0, "yaw": 0.1},
                            {"name": "p1", "x": 3.0, "y": 4.0, "q": [1, 0, 0, 0]}])
        _send(src.port, good)
        assert wait_until(lambda: src.snapshot().accepted == 2)
        _send(src.port, b"not json {")                                             # malformed
        _send(src.port, _frame(now + 0.01, [{"name": "robot", "x": "1", "y": 2, "yaw": 0}]))
        _send(src.port, b'{"t": %f, "bodies": [{"name": "robot", "x": NaN, "y": 2, "yaw": 0}]}'
              % (now + 0.02))                                                      # NaN
        _send(src.port, _frame(now - 0.2, [{"name": "p1", "x": 3.5, "y": 4, "yaw": 0}]))
        _send(src.port, _frame(now - 5.0, [{"name": "p2", "x": 3.5, "y": 4, "yaw": 0}]))
        _send(src.port, _frame(now + 0.03, [{"name": "robot", "x": 1e9, "y": 2, "yaw": 0}]))
        _send(src.port, _frame(now + 0.04, [{"name": "robot", "x": 1.0, "y": 2.0}]))  # no yaw
        expected = {"malformed": 3, "nan": 1, "out_of_order": 1, "stale": 1,
                    "out_of_range": 1}
        assert wait_until(lambda: src.snapshot().rejected == expected), \
            src.snapshot().rejected
        snap = src.snapshot()
        assert snap.accepted == 2
        assert (snap.robot.x, snap.robot.y, snap.robot.heading) == pytest.approx((1.0, 2.0, 0.1))
        assert set(snap.people) == {"p1"} and snap.people["p1"].x == 3.0
        assert snap.people_array().shape == (1, 3)


def test_hostile_datagrams_are_counted_and_the_receiver_lives_on():
    with UdpPoseSource("127.0.0.1", 0, validator=SampleValidator(max_age=0.5)) as src:
        now = time.time()
        _send(src.port, _frame(now, [{"name": "robot", "x": 1.0, "y": 2.0, "yaw": 0.0}]))
        assert wait_until(lambda: src.snapshot().accepted == 1)
        _send(src.port, b'{"t": %f, "bodies": [{"name": "robot", "x": %s, "y": 2, "yaw": 0}]}'
              % (now + 0.01, b"9" * 400))                                 # 400-digit number
        _send(src.port, b"[" * 30_000 + b"]" * 30_000)                    # nested 30 000 deep
        _send(src.port, _frame(now + 0.02, [{"name": "robot", "x": 51.0, "y": 2.0, "yaw": 0}]))
        # a valid pose after all of them is still received
        _send(src.port, _frame(now + 0.1, [{"name": "robot", "x": 1.05, "y": 2.0, "yaw": 0}]))
        assert wait_until(lambda: src.snapshot().accepted == 2), src.snapshot()
        snap = src.snapshot()
        assert snap.rejected == {"out_of_range": 1, "malformed": 1, "jump": 1}
        assert snap.robot.x == pytest.approx(1.05) and src.error is None


def test_a_sender_inventing_names_cannot_grow_the_store():
    src = UdpPoseSource("127.0.0.1", 0, validator=SampleValidator(max_age=None))
    try:
        now = time.time()
        src._ingest_bytes(json.dumps(_frame(now, [{"name": "robot", "x": 0, "y": 0, "yaw": 0}]))
                          .encode())
        for k in range(3):  # 1500 new names in three datagrams, never a real crowd
            bodies = [{"name": f"p{k}-{i}", "x": 1, "y": 1, "yaw": 0} for i in range(500)]
            src._ingest_bytes(json.dumps(_frame(now + 0.01 * k, bodies)).encode())
        src._ingest_bytes(json.dumps(_frame(now, [{"name": "n" * (MAX_NAME + 1), "x": 0,
                                                   "y": 0, "yaw": 0}])).encode())
        src._ingest_bytes(b"\xff\xfe\x00{" * 100)  # not UTF-8, not JSON
        snap = src.snapshot()
        assert len(snap.people) == MAX_BODIES - 1 and snap.robot is not None
        assert snap.rejected == {"too_many_bodies": 1500 - (MAX_BODIES - 1), "malformed": 2}
    finally:
        src.close()


def test_replay_csv_in_real_time_with_bad_rows(tmp_path):
    f = tmp_path / "poses.csv"
    f.write_text("t,name,x,y,yaw\n0.0,robot,0,0,0\n0.1,robot,0.1,0,0\nbad,robot,0,0,0\n"
                 "0.2,robot,nan,0,0\n0.3,robot,0.3,0,0\n0.3,p1,1,1,0\n")
    src = ReplayPoseSource(f)
    t0 = time.monotonic()
    with src:
        assert src.finished.wait(HANG)
    elapsed = time.monotonic() - t0
    snap = src.snapshot()
    assert elapsed >= 0.29  # replayed at the file's pace: its rows span 0.3 s
    assert snap.robot.x == pytest.approx(0.3)
    assert snap.accepted == 4
    assert snap.rejected == {"malformed": 1, "nan": 1}


def test_replay_jsonl_with_frame_convention(tmp_path):
    f = tmp_path / "poses.jsonl"
    # 1 m in 0.3 s between the two poses: a walk, not a jump
    lines = [_frame(10.0, [{"name": "robot", "x": 1000, "y": 0, "z": -2000, "yaw": 0.0}]),
             "garbage",
             _frame(10.3, [{"name": "robot", "x": 1000, "y": 0, "z": -3000, "yaw": 0.0}])]
    f.write_text("\n".join(x if isinstance(x, str) else json.dumps(x) for x in lines) + "\n")
    src = ReplayPoseSource(f, frame=FrameConvention(axes="yup", units="mm"))
    with src:
        assert src.finished.wait(HANG)
    snap = src.snapshot()
    assert (snap.robot.x, snap.robot.y) == pytest.approx((1.0, 3.0))
    assert snap.rejected == {"malformed": 1}


@pytest.mark.parametrize("name, content, needle", [
    ("poses.csv", "time,body,x,y\n", "CSV header lacks ['name', 't', 'yaw']"),
    ("poses.csv", "t,name,x,y,yaw\nbad,robot,0,0,0\n", "no row with a readable time"),
    ("poses.csv", "t,name,x,y,yaw\n0," + "r" * 200_000 + ",0,0,0\n", ":2: not a valid CSV row"),
    ("poses.jsonl", "garbage\n[" * 3 + "\n", "no row with a readable time"),
    ("poses.jsonl", b"\xff\xfe{}\n", "not UTF-8 text (byte 0)"),
    ("poses.jsonl", "[" * 30_000 + "]" * 30_000 + "\n{\"t\": 1" + "0" * 400 + "}\n",
     "no row with a readable time"),
])
def test_a_bad_replay_file_is_one_error_when_opened(tmp_path, name, content, needle):
    f = tmp_path / name
    if isinstance(content, bytes):
        f.write_bytes(content)
    else:
        f.write_text(content)
    with pytest.raises(BridgeError) as e:
        ReplayPoseSource(f)
    assert needle in str(e.value) and str(f) in str(e.value) and "\n" not in str(e.value)


def test_a_replay_path_that_is_not_a_regular_file_is_refused(tmp_path):
    fifo = tmp_path / "poses.jsonl"
    os.mkfifo(fifo)  # no writer: reading it would block forever
    for path, needle in ((fifo, "named pipe"), ("/dev/zero", "character device"),
                         (tmp_path, "folder"), (tmp_path / "none.csv", "file not found")):
        with pytest.raises(BridgeError, match=needle):
            ReplayPoseSource(path)


def test_motioncapture_mock_backend_through_worker_process():
    # mock backend: a body "robot" at (1000, 2000, 0) mm rotated 90 degrees about z
    s = math.sqrt(0.5)
    src = MotionCapturePoseSource(
        "mock", f"robot(1000,2000,0,{s},0,0,{s});p1(0,500,0,1,0,0,0)",
        frame=FrameConvention(units="mm"))
    with src:
        assert wait_until(lambda: src.snapshot().accepted > 4), src.error
        snap = src.snapshot()
    assert (snap.robot.x, snap.robot.y) == pytest.approx((1.0, 2.0), abs=1e-5)
    assert snap.robot.heading == pytest.approx(math.pi / 2, abs=1e-4)
    assert snap.people["p1"].y == pytest.approx(0.5)
    assert snap.rejected == {}


def test_vicon_without_server_does_not_block_and_reads_as_stale():
    """libmotioncapture's Vicon connect blocks forever holding the GIL: the worker process
    keeps the caller free, the source reports no pose (robot age inf), close() returns."""
    src = MotionCapturePoseSource("vicon", "127.0.0.1")
    src.start()
    # the worker process is up, blocked in its connect with its own GIL held, and this
    # process goes on running Python code meanwhile (a busy loop needs this process's GIL)
    assert wait_until(lambda: src._proc is not None and src._proc.is_alive())
    assert sum(math.sqrt(i) for i in range(200_000)) > 0
    assert math.isinf(src.snapshot().robot_age())
    assert not src.connected.is_set()
    closer = threading.Thread(target=src.close, daemon=True)
    closer.start()
    closer.join(HANG)  # a guard: close() kills the blocked worker and returns
    assert not closer.is_alive() and not src._proc.is_alive()


@pytest.mark.parametrize("spec", ["udp:nope", "tcp:1.2.3.4:5", "replay:", "vicon:", "foo"])
def test_open_pose_source_rejects_bad_specs(spec):
    with pytest.raises(BridgeError, match="expected udp:HOST:PORT"):
        open_pose_source(spec)


def test_open_pose_source_builds_each_kind(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("t,name,x,y,yaw\n0,robot,0,0,0\n")
    src = open_pose_source("udp:127.0.0.1:0")
    assert isinstance(src, UdpPoseSource)
    src.close()
    assert isinstance(open_pose_source(f"replay:{f}"), ReplayPoseSource)
    assert isinstance(open_pose_source("mock:robot(0,0,0,1,0,0,0)"), MotionCapturePoseSource)
    with pytest.raises(BridgeError, match="missing.csv: file not found"):
        open_pose_source(f"replay:{tmp_path / 'missing.csv'}")


def test_udp_port_out_of_range_is_a_clear_error():
    with pytest.raises(BridgeError, match="expected an integer in 0..65535"):
        UdpPoseSource("127.0.0.1", 99999)


def test_estop_port_out_of_range_is_a_clear_error():
    from ompl_social.hardware.safety import EStop, UdpEStopListener

    with pytest.raises(BridgeError, match="e-stop udp port 99999"):
        UdpEStopListener(EStop(), "127.0.0.1", 99999)
