"""The Python example (examples/python/teleglove_client.py) against a real `teleglove bridge` process.

The bridge listens on a loopback port with the ROS 2 profile on (`--ros2 rmw-zenoh`). The example runs as a user
runs it (its own process, no PYTHONPATH: it finds the generated FlatBuffers code in the checkout), publishes 3 s of
glove frames and tracker poses and prints what commands it received. Meanwhile this test, as a ROS 2 robot on
rmw_zenoh would, subscribes to the JointState key and decodes the CDR with `rosbags`, an independent implementation.
"""

import json
import math
import subprocess
import sys
import threading

import pytest
from node_helpers import ROOT, client_session, free_port, interrupt, query_json, spawn
from rosbags.typesys import Stores, get_typestore

EXAMPLE = ROOT / "examples" / "python" / "teleglove_client.py"
# The key a ROS 2 Jazzy node on rmw_zenoh subscribes to for /joint_commands; the hash is recomputed below.
JOINT_STATE_KEY = "0/joint_commands/sensor_msgs::msg::dds_::JointState_/" + get_typestore(
    Stores.ROS2_JAZZY).hash_rihs01("sensor_msgs/msg/JointState")
JAZZY = get_typestore(Stores.ROS2_JAZZY)
SECONDS = 3.0
RATE = 100.0


@pytest.fixture(scope="module")
def run():
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    bridge = spawn(["bridge", "--pair", "alice/right=paper/arm", "--ros2", "rmw-zenoh", "-m", "peer",
                    "-l", endpoint, "--no-multicast-scouting"])
    try:
        session = client_session(endpoint)
        try:
            states, lock = [], threading.Lock()

            def on_state(sample):
                with lock:
                    states.append((bytes(sample.payload.to_bytes()), bytes(sample.attachment.to_bytes())))

            sub = session.declare_subscriber(JOINT_STATE_KEY, on_state)
            config = query_json(session, "teleglove/paper/arm/config")
            example = subprocess.run(
                [sys.executable, str(EXAMPLE), "-e", endpoint, "--seconds", str(SECONDS), "--rate", str(RATE)],
                capture_output=True, text=True, timeout=60, cwd="/",
            )
            assert example.returncode == 0, example.stderr
            sub.undeclare()
        finally:
            session.close()
        summary = interrupt(bridge)
    finally:
        if bridge.poll() is None:
            bridge.kill()
    out = json.loads(example.stdout.strip().splitlines()[-1])
    with lock:
        got = list(states)
    return out, summary, config, got


def test_the_bridge_gets_every_frame_and_pose(run):
    out, bridge, _, _ = run
    frames = int(SECONDS * RATE)
    assert out["frames"] == frames
    counters = bridge["pairs"][0]["counters"]
    assert counters["glove_frames"] == frames, counters
    assert counters["poses"] == frames, counters
    assert counters["rejected"] == 0 and counters["bad_messages"] == 0, counters


def test_the_example_receives_commands_inside_the_limits(run):
    out, bridge, config, _ = run
    sent = bridge["pairs"][0]["counters"]["commands"]
    last = out["last"]
    # The bridge commands once per control period (1 kHz), several times per glove frame; while the example
    # listens it hears most of them, each once (commands are a latest-value stream: they may be dropped under
    # congestion, by design, and this machine is loaded).
    assert sent > out["frames"], (sent, out["frames"])
    span = last["seq"] - out["first_seq"] + 1
    assert out["distinct_seqs"] == out["commands"] >= 0.5 * span, (out["commands"], span)
    joints = config["joints"]
    assert len(last["positions"]) == len(joints)
    for q, j in zip(last["positions"], joints):
        assert math.isfinite(q) and j["min_rad"] <= q <= j["max_rad"], (q, j)
    # The last command reflects the last frame.
    assert last["glove_seq"] == out["frames"] - 1
    # The fingers followed the closing hand: the last frame (t = 2.99 s) is nearly open, and some finger joint
    # moved well away from zero during the run.
    assert out["max_abs_position"] > 0.1


def test_the_example_reads_the_latency_per_stage_from_the_status(run):
    out, bridge, _, _ = run
    status = out["status"]
    assert status is not None and status["engage"] == "engaged", status
    lat = status["latency"]
    stages = ["received", "fused", "planned", "command_put"]
    # The example's frames carry its own wall clock, the bridge's clock on this machine: every frame is trusted.
    assert lat["untrusted_sent"] == 0 and 0 < lat["window"] <= status["glove_frames"], lat
    previous = 0.0
    for name in stages:
        s = lat[name]
        assert s["n"] == lat["window"], (name, lat)
        assert math.isfinite(s["p50_us"]) and math.isfinite(s["p99_us"]), (name, s)
        assert previous <= s["p50_us"] <= s["p99_us"], (name, previous, lat)
        previous = s["p50_us"]
    # No robot runs in this test: nothing reported its receive times.
    assert lat["robot_received"]["n"] == 0, lat
    assert lat["in_bridge"]["p50_us"] <= lat["command_put"]["p50_us"], lat


def test_rosbags_decodes_the_bridges_joint_states(run):
    _, bridge, config, states = run
    names = [j["name"] for j in config["joints"]]
    sent = bridge["pairs"][0]["counters"]["commands"]
    assert 0 < len(states) <= sent, (len(states), sent)
    seqs = []
    for payload, attachment in states:
        msg = JAZZY.deserialize_cdr(payload, "sensor_msgs/msg/JointState")
        assert list(msg.name) == names
        assert len(msg.position) == len(names) and len(msg.velocity) == len(names)
        for q, j in zip(msg.position, config["joints"]):
            assert j["min_rad"] <= q <= j["max_rad"], (q, j)
        assert msg.header.stamp.sec > 1_700_000_000  # Wall-clock stamps (ns since the Unix epoch).
        assert len(attachment) == 33
        seqs.append(int.from_bytes(attachment[:8], "little", signed=True))
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), "rmw_zenoh sequence numbers must increase"
    # While this subscriber listened it got most of them (latest-value stream, as rmw_zenoh's best effort).
    assert len(seqs) >= 0.5 * (seqs[-1] - seqs[0] + 1), (len(seqs), seqs[0], seqs[-1])


def test_the_clutch_from_python_holds_the_arm_and_reengages():
    """The example opens the clutch at 1 s and closes it at 2 s: the arm holds in between (once stopped), then
    moves on; the bridge's status says engaged again."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    bridge = spawn(["bridge", "--pair", "alice/right=paper/arm", "-m", "peer", "-l", endpoint,
                    "--no-multicast-scouting"])
    try:
        example = subprocess.run(
            [sys.executable, str(EXAMPLE), "-e", endpoint, "--seconds", "3", "--disengage-at", "1.0",
             "--engage-at", "2.0"],
            capture_output=True, text=True, timeout=60, cwd="/",
        )
        assert example.returncode == 0, example.stderr
        summary = interrupt(bridge)
    finally:
        if bridge.poll() is None:
            bridge.kill()
    out = json.loads(example.stdout.strip().splitlines()[-1])
    rows = out["arm"]
    held = [r[1:] for r in rows if 1.5 <= r[0] < 1.95]
    after = [r[1:] for r in rows if 2.3 <= r[0] < 2.9]
    assert len(held) > 200 and len(after) > 200, (len(held), len(after))
    spread = lambda rs: max(abs(a - b) for r in rs for a, b in zip(r, rs[0]))
    assert spread(held) < 1e-9, "the arm holds while disengaged"
    assert spread(after) > 1e-3, "and follows the circling hand again once engaged"
    pair = next(p for p in summary["pairs"] if p["pair"] == "alice/right=paper/arm")
    assert pair["counters"]["rejected"] == 0
