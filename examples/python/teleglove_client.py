#!/usr/bin/env python3
"""teleglove from Python: publish glove frames and tracker poses, subscribe to the robot's joint commands.

This is what an operator station written in Python does: it joins the teleglove Zenoh network (eclipse-zenoh),
publishes an operator's glove frames (here, joint angles of an opening and closing hand) and tracker poses (the
hand circling in front of the operator), and receives the joint commands a `teleglove bridge` computes from them.
Messages are the FlatBuffers wire format of `zenoh-bridge/schema/teleglove.fbs`, through the Python code flatc
generates from it (`cargo xtask codegen` writes it to `zenoh-bridge/python/teleglove/wire/`).

Run a bridge, then this example:

    cargo run -p teleglove -- bridge -l tcp/127.0.0.1:7447
    PYTHONPATH=zenoh-bridge/python python3 examples/python/teleglove_client.py -e tcp/127.0.0.1:7447

Requirements: `pip install eclipse-zenoh==1.10.2 flatbuffers==25.12.19` (both are in tests/requirements.txt).
Keys (see zenoh-bridge/src/keys.rs): the example publishes on `teleglove/<operator>/<hand>/{glove,pose}` and
subscribes to `teleglove/<robot>/<arm>/command`. With `--disengage-at S [--engage-at S2]` it also opens the clutch
on `teleglove/<operator>/<hand>/engage` at S s (the arm holds) and closes it at S2 s (the bridge re-anchors);
`stop_request` builds the latched stop for `teleglove/<robot>/<arm>/stop`. At the end it asks the bridge for the
pair's status (`teleglove/<robot>/<arm>/status`: the clutch and the latency per stage, glove sent -> received ->
fused -> planned -> command put -> robot received, µs) and prints one JSON line: what it sent and received.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import threading
import time

import flatbuffers
import zenoh

try:
    from teleglove.wire import (
        Body,
        Engage,
        GloveData,
        GloveFrame,
        Hand,
        JointCommand,
        JointsData,
        Message,
        Quat,
        Status,
        StopRequest,
        TrackerPose,
        Vec3,
        WireVersion,
    )
except ImportError:  # Run from a checkout without PYTHONPATH: use the generated code next to the schema.
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "zenoh-bridge" / "python"))
    from teleglove.wire import (
        Body,
        Engage,
        GloveData,
        GloveFrame,
        Hand,
        JointCommand,
        JointsData,
        Message,
        Quat,
        Status,
        StopRequest,
        TrackerPose,
        Vec3,
        WireVersion,
    )

#: The FlatBuffers file identifier of every teleglove message.
FILE_IDENTIFIER = b"TGLV"
#: The operator's shoulder in the operator frame (x forward, y left, z up), m, as the bridge's nominal calibration
#: assumes it; the hand circles 0.48 m in front of it, palm down, fingers forward.
SHOULDER = (0.0, 0.18, -0.2)
PALM_DOWN_WXYZ = (0.5, 0.5, 0.5, -0.5)


def _message(b: flatbuffers.Builder, body_type: int, body: int) -> bytes:
    Message.Start(b)
    Message.AddVersion(b, WireVersion.WireVersion.Current)
    Message.AddSentNs(b, time.time_ns())
    Message.AddBodyType(b, body_type)
    Message.AddBody(b, body)
    b.Finish(Message.End(b), file_identifier=FILE_IDENTIFIER)
    return bytes(b.Output())


def glove_frame(seq: int, t: float, angles: list[float]) -> bytes:
    """A glove frame carrying 15 finger joint angles (rad): thumb cmc, mcp, ip, then mcp, pip, dip of each finger."""
    b = flatbuffers.Builder(256)
    JointsData.StartAnglesVector(b, len(angles))
    for a in reversed(angles):
        b.PrependFloat64(a)
    vec = b.EndVector()
    JointsData.Start(b)
    JointsData.AddAngles(b, vec)
    data = JointsData.End(b)
    GloveFrame.Start(b)
    GloveFrame.AddSeq(b, seq)
    GloveFrame.AddT(b, t)
    GloveFrame.AddHand(b, Hand.Hand.Left)
    GloveFrame.AddDataType(b, GloveData.GloveData.JointsData)
    GloveFrame.AddData(b, data)
    return _message(b, Body.Body.GloveFrame, GloveFrame.End(b))


def tracker_pose(seq: int, t: float, position: tuple[float, float, float], wxyz: tuple[float, ...]) -> bytes:
    """The hand's pose in the operator frame: position (m) and unit quaternion [w, x, y, z]."""
    b = flatbuffers.Builder(128)
    TrackerPose.Start(b)
    TrackerPose.AddSeq(b, seq)
    TrackerPose.AddT(b, t)
    # Structs are written in place, just before the field is added.
    TrackerPose.AddPosition(b, Vec3.CreateVec3(b, *position))
    TrackerPose.AddOrientation(b, Quat.CreateQuat(b, *wxyz))
    return _message(b, Body.Body.TrackerPose, TrackerPose.End(b))


def engage(seq: int, t: float, engaged: bool) -> bytes:
    """The clutch: engaged (copy the operator) or not (the arm holds; the next engage re-anchors)."""
    b = flatbuffers.Builder(64)
    Engage.Start(b)
    Engage.AddSeq(b, seq)
    Engage.AddT(b, t)
    Engage.AddEngaged(b, engaged)
    return _message(b, Body.Body.Engage, Engage.End(b))


def stop_request(seq: int, reset: bool, by: str) -> bytes:
    """The latched stop of an arm (reset=False), or its release (reset=True)."""
    b = flatbuffers.Builder(64)
    who = b.CreateString(by)
    StopRequest.Start(b)
    StopRequest.AddSeq(b, seq)
    StopRequest.AddReset(b, reset)
    StopRequest.AddBy(b, who)
    return _message(b, Body.Body.StopRequest, StopRequest.End(b))


def decode_command(payload: bytes) -> dict | None:
    """A joint command as a dict (positions rad, velocities rad/s), or None when the payload is not one."""
    if not Message.Message.MessageBufferHasIdentifier(payload, 0):
        return None
    msg = Message.Message.GetRootAs(payload, 0)
    if msg.BodyType() != Body.Body.JointCommand:
        return None
    cmd = JointCommand.JointCommand()
    cmd.Init(msg.Body().Bytes, msg.Body().Pos)
    return {
        "seq": cmd.Seq(),
        "t": cmd.T(),
        "positions": [cmd.Positions(i) for i in range(cmd.PositionsLength())],
        "velocities": [cmd.Velocities(i) for i in range(cmd.VelocitiesLength())],
        "state": cmd.State(),
        "glove_seq": cmd.GloveSeq(),
    }


ENGAGE_STATES = ["engaged", "disengaged", "stopped"]
#: The latency stages of a status, in order (each cumulative from the glove's sent time).
LATENCY_STAGES = ["received", "fused", "planned", "command_put", "robot_received"]


def decode_status(payload: bytes) -> dict | None:
    """A bridge pair's status as a dict: the clutch (`engage`), the counters it is asked about, the
    manipulability and the latency per stage (`latency[stage] = {n, p50_us, p99_us}`), or None when the payload is
    not a status."""
    if not Message.Message.MessageBufferHasIdentifier(payload, 0):
        return None
    msg = Message.Message.GetRootAs(payload, 0)
    if msg.BodyType() != Body.Body.Status:
        return None
    st = Status.Status()
    st.Init(msg.Body().Bytes, msg.Body().Pos)
    code = st.Engage()
    out = {
        "engage": ENGAGE_STATES[code] if code < len(ENGAGE_STATES) else "stopped",
        "glove_frames": st.GloveFrames(),
        "commands": st.Commands(),
        "latency": None,
        # The newest command's manipulability and the smallest so far (dimensionless; NaN from older bridges).
        "manipulability": st.Manipulability(),
        "min_manipulability": st.MinManipulability(),
    }
    lat = st.Latency()
    if lat is not None:
        stage = lambda s: None if s is None else {"n": s.N(), "p50_us": s.P50Us(), "p99_us": s.P99Us()}  # noqa: E731
        out["latency"] = {
            "window": lat.Window(),
            "received": stage(lat.Received()),
            "fused": stage(lat.Fused()),
            "planned": stage(lat.Planned()),
            "command_put": stage(lat.CommandPut()),
            "robot_received": stage(lat.RobotReceived()),
            "in_bridge": stage(lat.InBridge()),
            "untrusted_sent": lat.UntrustedSent(),
        }
    return out


def hand_at(t: float) -> tuple[list[float], tuple[float, float, float]]:
    """Finger joint angles (rad) and hand position (m) at time t (s): the hand opens and closes once every 2 s
    while it circles (5 cm radius) in front of the shoulder."""
    closing = 0.5 * (1.0 - math.cos(math.pi * t))
    angles = [0.3 * closing] * 3 + [0.8 * closing] * 12
    x, y, z = SHOULDER
    position = (x + 0.48, y + 0.05 * math.sin(math.pi * t), z + 0.05 * (1.0 - math.cos(math.pi * t)))
    return angles, position


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-e", "--connect", action="append", default=[], help="Zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("-m", "--mode", default="client", choices=["client", "peer"])
    p.add_argument("--operator", default="alice")
    p.add_argument("--hand", default="right")
    p.add_argument("--robot", default="paper", help="the robot whose commands to receive")
    p.add_argument("--arm", default="arm")
    p.add_argument("--rate", type=float, default=100.0, help="glove and pose rate, Hz")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--disengage-at", type=float, default=None, help="open the clutch at this time, s")
    p.add_argument("--engage-at", type=float, default=None, help="close it again at this time, s")
    args = p.parse_args(argv)

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(args.mode))
    if args.connect:
        conf.insert_json5("connect/endpoints", json.dumps(args.connect))
        conf.insert_json5("scouting/multicast/enabled", "false")
    received: list[dict] = []
    lock = threading.Lock()

    def on_command(sample: zenoh.Sample) -> None:
        cmd = decode_command(bytes(sample.payload.to_bytes()))
        if cmd is not None:
            cmd["received_s"] = time.monotonic() - start
            with lock:
                received.append(cmd)

    base = f"teleglove/{args.operator}/{args.hand}"
    start = time.monotonic()
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber(f"teleglove/{args.robot}/{args.arm}/command", on_command)
        # Glove frames and poses must all arrive: they block rather than drop under congestion.
        glove = session.declare_publisher(f"{base}/glove", congestion_control=zenoh.CongestionControl.BLOCK)
        pose = session.declare_publisher(f"{base}/pose", congestion_control=zenoh.CongestionControl.BLOCK)
        clutch = session.declare_publisher(f"{base}/engage", congestion_control=zenoh.CongestionControl.BLOCK)
        clutch_at = [(at, on) for at, on in ((args.disengage_at, False), (args.engage_at, True)) if at is not None]
        time.sleep(0.5)  # Let the declarations reach the bridge.
        n = int(args.seconds * args.rate)
        start = time.monotonic()
        for seq in range(n):
            t = seq / args.rate
            # Real time: each frame leaves at its own time stamp.
            delay = start + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            while clutch_at and t >= clutch_at[0][0]:
                clutch.put(engage(len(clutch_at), t, clutch_at.pop(0)[1]))
            angles, position = hand_at(t)
            pose.put(tracker_pose(seq, t, position, PALM_DOWN_WXYZ))
            glove.put(glove_frame(seq, t, angles))
        time.sleep(0.5)  # The last commands.
        status = None
        for reply in session.get(f"teleglove/{args.robot}/{args.arm}/status", timeout=5.0):
            if reply.ok is not None:
                status = decode_status(bytes(reply.ok.payload.to_bytes()))
                break
        sub.undeclare()
        glove.undeclare()
        pose.undeclare()
        clutch.undeclare()
    with lock:
        commands = list(received)
    last = commands[-1] if commands else None
    summary = {
        "node": "python-example",
        "frames": n,
        "commands": len(commands),
        "first_seq": commands[0]["seq"] if commands else None,
        "distinct_seqs": len({c["seq"] for c in commands}),
        "last": last,
        "max_abs_position": max((abs(v) for c in commands for v in c["positions"]), default=None),
        "status": status,
    }
    if args.disengage_at is not None:
        # When each command arrived (s after the first frame) and its arm joints (rad): to see the hold.
        summary["arm"] = [[c["received_s"]] + c["positions"][:7] for c in commands]
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
