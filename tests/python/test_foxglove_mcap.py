"""A recording opens in Foxglove with the robot to see: the recorder's MCAP file holds, beside the raw FlatBuffers
channels, `foxglove.FrameTransforms` (protobuf) on `/tf`, joint states (JSON) on `/<robot>/<arm>/joint_states` and
the collision scene (`foxglove.SceneUpdate`, protobuf) on `/<robot>/<arm>/collision`.

Real `record`, `bridge` and `emulate --publish` processes on loopback; the file is read back with the `mcap`
package, the transforms decoded with protobuf from the schema stored in the file itself, and each joint state
compared with the raw FlatBuffers command of the same sequence number.
"""

import json
import sys
import time

import pytest
from foxglove_helpers import check_scene, check_tree, message_class, moving_shapes, z_angle
from mcap.reader import make_reader
from node_helpers import ROOT, free_port, interrupt, spawn

sys.path.insert(0, str(ROOT / "zenoh-bridge" / "python"))
from teleglove.wire import JointCommand, Message  # noqa: E402

RECORDING_RATE_HZ = 100.0
SECONDS = 2.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("foxglove") / "session.mcap"
    port = free_port()
    net = ["--no-multicast-scouting"]
    client = ["-m", "client", "-e", f"tcp/127.0.0.1:{port}", *net]
    procs = [spawn(["router", "-l", f"tcp/127.0.0.1:{port}", *net])]
    try:
        time.sleep(0.5)
        rec = spawn(["record", "--out", str(out), "--view-model", "paper", *client])
        procs.append(rec)
        bridge = spawn(["bridge", "--pair", "alice/right=paper/arm", *client])
        procs.append(bridge)
        time.sleep(1.5)
        glove = spawn(["emulate", "--publish", "--operator", "alice", "--hand", "right", "--data", "fingertips",
                       "--scenario", "open-close", "--seconds", str(SECONDS), "--seed", "6", *client])
        procs.append(glove)
        glove.communicate(timeout=60)
        assert glove.returncode == 0
        time.sleep(0.5)
        interrupt(bridge)
        summary = interrupt(rec)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    return out, summary


def read_all(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages())
    return summary, messages


def test_foxglove_channels_and_schemas(recording):
    path, _ = recording
    summary, _ = read_all(path)
    schemas = {s.id: s for s in summary.schemas.values()}
    channels = {c.topic: c for c in summary.channels.values()}
    tf, js = channels["/tf"], channels["/paper/arm/joint_states"]
    assert tf.message_encoding == "protobuf"
    assert (schemas[tf.schema_id].name, schemas[tf.schema_id].encoding) == ("foxglove.FrameTransforms", "protobuf")
    assert js.message_encoding == "json"
    assert (schemas[js.schema_id].name, schemas[js.schema_id].encoding) == ("teleglove.JointState", "jsonschema")
    assert json.loads(schemas[js.schema_id].data)["title"] == "teleglove.JointState"
    # The raw channels are still there, with their FlatBuffers schema.
    raw = channels["teleglove/paper/arm/command"]
    assert raw.message_encoding == "flatbuffer" and schemas[raw.schema_id].name == "teleglove.wire.Message"


def test_transforms_decode_by_their_own_schema_and_follow_the_commands(recording):
    path, _ = recording
    summary, messages = read_all(path)
    schemas = {s.id: s for s in summary.schemas.values()}
    tf_channel = next(c for c in summary.channels.values() if c.topic == "/tf")
    FrameTransforms = message_class("foxglove.FrameTransforms", schemas[tf_channel.schema_id].data)
    commands, states, tfs = {}, [], []
    for schema, channel, message in messages:
        if channel.topic == "teleglove/paper/arm/command":
            m = Message.Message.GetRootAs(message.data, 0)
            c = JointCommand.JointCommand()
            c.Init(m.Body().Bytes, m.Body().Pos)
            commands[c.Seq()] = ([c.Positions(i) for i in range(c.PositionsLength())], c.T())
        elif channel.topic == "/paper/arm/joint_states":
            states.append((message.log_time, json.loads(message.data)))
        elif channel.topic == "/tf":
            tfs.append((message.log_time, FrameTransforms.FromString(message.data)))
    assert len(tfs) == len(states) > 0
    # One in every 1/RECORDING_RATE_HZ of controller time.
    ts = [js["t"] for _, js in states]
    steps = [b - a for a, b in zip(ts, ts[1:])]
    assert min(steps) >= 1.0 / RECORDING_RATE_HZ - 1e-6, min(steps)
    assert len(commands) > 5 * len(states)
    matched = 0
    for (log_time, js), (tf_time, tf) in zip(states, tfs):
        assert log_time == tf_time
        check_tree(tf.transforms)
        frames = {t.child_frame_id: t for t in tf.transforms}
        assert len(frames) == 36
        if js["seq"] in commands:
            q, t = commands[js["seq"]]
            assert js["position"] == q and js["t"] == t
            matched += 1
        for k, name in enumerate(["thumb", "index", "middle", "ring", "little"]):
            assert abs(z_angle(frames[f"paper/arm/{name}_1"].rotation) + js["position"][7 + 3 * k]) < 1e-9
    # Commands are a latest-value stream: the recorder may miss some under load, not most.
    assert matched >= 0.5 * len(states), (matched, len(states))


def test_the_collision_scene_is_recorded_beside_the_frames(recording):
    path, _ = recording
    summary, messages = read_all(path)
    schemas = {s.id: s for s in summary.schemas.values()}
    channel = next(c for c in summary.channels.values() if c.topic == "/paper/arm/collision")
    schema = schemas[channel.schema_id]
    assert (channel.message_encoding, schema.name, schema.encoding) == ("protobuf", "foxglove.SceneUpdate", "protobuf")
    SceneUpdate = message_class("foxglove.SceneUpdate", schema.data)
    updates = [(m.log_time, SceneUpdate.FromString(m.data)) for _, c, m in messages if c.topic == channel.topic]
    tf_times = [m.log_time for _, c, m in messages if c.topic == "/tf"]
    # One scene per shown command: the same decimation and log times as the frames.
    assert [t for t, _ in updates] == tf_times and updates
    n_links = moving_shapes(ROOT / "robots" / "paper.toml")
    distances = [check_scene(u, n_links) for _, u in updates]
    assert min(distances) >= 0.020 - 1e-9, min(distances)
