"""The live Foxglove view (`teleglove view`) as the Foxglove app sees it: a WebSocket client (the `websockets`
package, subprotocol foxglove.sdk.v1) connects to the real view process while real `router`, `bridge` and
`emulate --publish` processes run the robot; it subscribes to the advertised channels and decodes what arrives:
`foxglove.FrameTransforms` and the collision scene (`foxglove.SceneUpdate`) by the protobuf schemas the server
advertises, joint states and the bridge pair's status (the clutch, the latency per stage) as JSON. After the glove
stream `teleglove stop` latches the arm's stop, which the status channel shows.
"""

import base64
import json
import math
import struct
import time

import pytest
from foxglove_helpers import check_scene, check_tree, message_class, moving_shapes, z_angle
from node_helpers import ROOT, free_port, interrupt, spawn
from websockets.sync.client import connect

RATE_HZ = 50.0
SECONDS = 2.0
FINGERS = ["thumb", "index", "middle", "ring", "little"]


def recv_json(ws, op: str, timeout: float = 10) -> dict:
    deadline = time.time() + timeout
    while True:
        msg = json.loads(ws.recv(timeout=max(0.1, deadline - time.time())))
        if msg.get("op") == op:
            return msg


@pytest.fixture(scope="module")
def session():
    zport, wport = free_port(), free_port()
    net = ["--no-multicast-scouting"]
    client = ["-m", "client", "-e", f"tcp/127.0.0.1:{zport}", *net]
    procs = [spawn(["router", "-l", f"tcp/127.0.0.1:{zport}", *net])]
    try:
        time.sleep(0.5)
        view = spawn(["view", "--arm", "paper/arm", "--port", str(wport), "--rate", str(RATE_HZ), *client])
        procs.append(view)
        bridge = spawn(["bridge", "--pair", "alice/right=paper/arm", *client])
        procs.append(bridge)
        deadline = time.time() + 30
        while True:
            try:
                ws = connect(f"ws://127.0.0.1:{wport}", subprotocols=["foxglove.sdk.v1"], open_timeout=5)
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.2)
        with ws:
            assert ws.subprotocol == "foxglove.sdk.v1"
            info = recv_json(ws, "serverInfo")
            channels = {}
            while {"/tf", "/paper/arm/joint_states", "/paper/arm/collision", "/paper/arm/status"} - set(channels):
                for c in recv_json(ws, "advertise")["channels"]:
                    channels[c["topic"]] = c
            subs = {1: "/tf", 2: "/paper/arm/joint_states", 3: "/paper/arm/collision", 4: "/paper/arm/status"}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": sid, "channelId": channels[topic]["id"]} for sid, topic in subs.items()]}))
            time.sleep(0.5)
            glove = spawn(["emulate", "--publish", "--operator", "alice", "--hand", "right", "--data", "fingertips",
                           "--scenario", "open-close", "--seconds", str(SECONDS), "--seed", "4", *client])
            procs.append(glove)
            received = {topic: [] for topic in subs.values()}
            end = None
            while True:
                if end is None and glove.poll() is not None:
                    # The latched stop, confirmed by the bridge, then a moment for its status to reach the view.
                    stop = spawn(["stop", "--arm", "paper/arm", *client])
                    procs.append(stop)
                    assert stop.wait(timeout=30) == 0
                    end = time.time() + 1.0
                if end is not None and time.time() > end:
                    break
                try:
                    msg = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(msg, bytes) and msg[0] == 0x01:
                    sid, log_time = struct.unpack_from("<IQ", msg, 1)
                    received[subs[sid]].append((log_time, msg[13:]))
        assert glove.returncode == 0
        bridge_summary = interrupt(bridge)
        view_summary = interrupt(view)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    return info, channels, received, bridge_summary, view_summary


def test_channels_are_advertised_with_their_schemas(session):
    info, channels, _, _, _ = session
    assert info["name"] == "teleglove"
    tf = channels["/tf"]
    assert (tf["encoding"], tf["schemaName"], tf["schemaEncoding"]) == ("protobuf", "foxglove.FrameTransforms",
                                                                        "protobuf")
    js = channels["/paper/arm/joint_states"]
    assert (js["encoding"], js["schemaName"], js["schemaEncoding"]) == ("json", "teleglove.JointState", "jsonschema")
    assert json.loads(js["schema"])["required"][:2] == ["timestamp", "seq"]


def test_frames_stream_as_the_robot_moves(session):
    _, channels, received, bridge, view = session
    FrameTransforms = message_class("foxglove.FrameTransforms", base64.b64decode(channels["/tf"]["schema"]))
    tfs = [FrameTransforms.FromString(data) for _, data in received["/tf"]]
    # Decimated by controller time to RATE_HZ: about SECONDS * RATE_HZ messages, not the bridge's 1 kHz.
    assert 0.6 * SECONDS * RATE_HZ <= len(tfs) <= 1.5 * (SECONDS + 1) * RATE_HZ, len(tfs)
    assert bridge["pairs"][0]["counters"]["commands"] > 10 * len(tfs)
    assert view["shown"]["teleglove/paper/arm/command"] >= len(tfs)
    arm = ["base"] + [f"link_{i}" for i in range(1, 8)] + ["flange", "tool", "hand"]
    fingers = [f"{f}_{k}" for f in FINGERS for k in ("base", "1", "2", "3", "tip")]
    expected = {f"paper/arm/{name}" for name in arm + fingers}
    for msg in tfs:
        parent = check_tree(msg.transforms)
        assert set(parent) == expected
        assert parent["paper/arm/base"] == "world" and parent["paper/arm/index_tip"] == "paper/arm/index_3"
    # The robot moved: the index finger's first joint turned during the open-close scenario.
    angles = [z_angle(next(t for t in m.transforms if t.child_frame_id == "paper/arm/index_1").rotation)
              for m in tfs]
    assert max(angles) - min(angles) > 0.2, (min(angles), max(angles))


def test_the_status_channel_shows_the_clutch_and_the_latency(session):
    _, channels, received, bridge, view = session
    st = channels["/paper/arm/status"]
    assert (st["encoding"], st["schemaName"], st["schemaEncoding"]) == ("json", "teleglove.Status", "jsonschema")
    statuses = [(t, json.loads(d)) for t, d in received["/paper/arm/status"]]
    assert view["shown"]["teleglove/paper/arm/status"] >= len(statuses) > 0
    engage = [s["engage"] for _, s in statuses]
    # Engaged while the glove streamed (the status comes every second and on every change), then the stop.
    assert "engaged" in engage and engage[-1] == "stopped", engage
    first_stop = engage.index("stopped")
    assert all(e == "stopped" for e in engage[first_stop:]), engage
    assert all(s["stopped"] == (s["engage"] == "stopped") and s["engaged"] == (s["engage"] == "engaged")
               for _, s in statuses)
    # The latency per stage, as the Plot panel reads it: latency.<stage>.p50_us, cumulative from the glove's sent
    # time (no robot runs here, so nothing reports its receive time).
    tracking = [s for _, s in statuses if s["engage"] == "engaged" and s["latency"]["received"]["n"] > 0]
    assert tracking, statuses
    for s in tracking:
        lat = s["latency"]
        previous = 0.0
        for stage in ("received", "fused", "planned", "command_put"):
            p50 = lat[stage]["p50_us"]
            assert math.isfinite(p50) and p50 >= previous, (stage, lat)
            previous = p50
        assert lat["robot_received"]["n"] == 0 and lat["untrusted_sent"] == 0, lat
    # Each message's log time is the status's send time, as in its JSON timestamp.
    for log_time, s in statuses:
        assert s["timestamp"]["sec"] * 10**9 + s["timestamp"]["nsec"] == log_time


def test_joint_states_match_the_frames(session):
    _, channels, received, _, _ = session
    FrameTransforms = message_class("foxglove.FrameTransforms", base64.b64decode(channels["/tf"]["schema"]))
    tf_by_time = {t: FrameTransforms.FromString(d) for t, d in received["/tf"]}
    states = [(t, json.loads(d)) for t, d in received["/paper/arm/joint_states"]]
    # The two channels are logged one after the other for each command; reading stops while the view still
    # streams, so the last message of one of them may be cut off.
    both = [(t, js) for t, js in states if t in tf_by_time]
    assert len(both) >= max(len(states), len(tf_by_time)) - 1 > 0, (len(both), len(states), len(tf_by_time))
    for log_time, js in both:
        names, q = js["name"], js["position"]
        assert len(names) == len(q) == 22 and names[7] == "thumb_cmc"
        tf = {t.child_frame_id: t for t in tf_by_time[log_time].transforms}
        # Every finger joint's frame turns by minus its position about z (flexion towards the palm).
        for i, finger in enumerate(FINGERS):
            for k in range(3):
                angle = z_angle(tf[f"paper/arm/{finger}_{k + 1}"].rotation)
                assert abs(angle + q[7 + 3 * i + k]) < 1e-9, (finger, k, angle, q[7 + 3 * i + k])
        # Both carry the command's send time: the WebSocket message's log time and the JSON timestamp.
        assert js["timestamp"]["sec"] * 10**9 + js["timestamp"]["nsec"] == log_time


def test_the_collision_scene_is_drawn(session):
    _, channels, received, _, _ = session
    scene = channels["/paper/arm/collision"]
    assert (scene["encoding"], scene["schemaName"], scene["schemaEncoding"]) == ("protobuf", "foxglove.SceneUpdate",
                                                                              "protobuf")
    SceneUpdate = message_class("foxglove.SceneUpdate", base64.b64decode(scene["schema"]))
    updates = [SceneUpdate.FromString(data) for _, data in received["/paper/arm/collision"]]
    assert len(updates) >= 0.5 * len(received["/tf"]) > 0, (len(updates), len(received["/tf"]))
    n_links = moving_shapes(ROOT / "robots" / "paper.toml")
    assert n_links >= 3  # upper arm, forearm, hand
    distances = [check_scene(u, n_links) for u in updates]
    # The humanoid's own body (torso, head, pelvis, other arm) is drawn too.
    bodies = [e for e in updates[0].entities if any(m.value == "body" for m in e.metadata)]
    assert len(bodies) >= 3
    # The bridge's guard keeps the margin (20 mm) on every command shown.
    assert min(distances) >= 0.020 - 1e-9, min(distances)
