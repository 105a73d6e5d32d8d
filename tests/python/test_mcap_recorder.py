"""The recorder's MCAP file: opens with the `mcap` package, embeds the FlatBuffers schema, holds every message.

A `teleglove record` process listens on a loopback port; this test's own Zenoh session (eclipse-zenoh) connects
to it and publishes glove frames built with the generated Python code (zenoh-bridge/python), as fast as it can,
then stops the recorder with SIGINT and reads the file back.
"""

import json
import pathlib
import signal
import subprocess
import sys
import time

import flatbuffers
import pytest
import zenoh
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "zenoh-bridge" / "python"))

from teleglove.wire import GloveData, GloveFrame, JointsData, Message, WireVersion  # noqa: E402
from teleglove.wire import Body as BodyType  # noqa: E402
from node_helpers import free_port, teleglove_binary  # noqa: E402

N_MESSAGES = 5000


def glove_message(seq: int) -> bytes:
    b = flatbuffers.Builder(512)
    JointsData.StartAnglesVector(b, 15)
    for i in reversed(range(15)):
        b.PrependFloat64(0.01 * i)
    angles = b.EndVector()
    JointsData.Start(b)
    JointsData.AddAngles(b, angles)
    data = JointsData.End(b)
    GloveFrame.Start(b)
    GloveFrame.AddSeq(b, seq)
    GloveFrame.AddT(b, seq * 1e-3)
    GloveFrame.AddDataType(b, GloveData.GloveData.JointsData)
    GloveFrame.AddData(b, data)
    frame = GloveFrame.End(b)
    Message.Start(b)
    Message.AddVersion(b, WireVersion.WireVersion.Current)
    Message.AddSentNs(b, time.time_ns())
    Message.AddBodyType(b, BodyType.Body.GloveFrame)
    Message.AddBody(b, frame)
    b.Finish(Message.End(b), file_identifier=b"TGLV")
    return bytes(b.Output())


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "session.mcap"
    port = free_port()
    rec = subprocess.Popen(
        [str(teleglove_binary()), "record", "--out", str(out), "-m", "peer", "-l", f"tcp/127.0.0.1:{port}",
         "--no-multicast-scouting"],
        stdout=subprocess.PIPE, text=True,
    )
    try:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        deadline = time.time() + 20
        session = None
        while session is None:
            try:
                session = zenoh.open(conf)
            except Exception:
                if time.time() > deadline:
                    raise
                time.sleep(0.2)
        try:
            pub = session.declare_publisher("teleglove/pytest/left/glove",
                                            congestion_control=zenoh.CongestionControl.BLOCK)
            time.sleep(1.0)  # Let the recorder's subscription reach us.
            for seq in range(N_MESSAGES):
                pub.put(glove_message(seq))
            time.sleep(1.0)
            pub.undeclare()
        finally:
            session.close()
        rec.send_signal(signal.SIGINT)
        stdout, _ = rec.communicate(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
    assert rec.returncode == 0, stdout
    summary = json.loads([line for line in stdout.splitlines() if line.startswith("{")][-1])
    return out, summary


def test_mcap_holds_every_sequence_number(recording):
    path, summary = recording
    seqs = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(topics=["teleglove/pytest/left/glove"]):
            assert channel.message_encoding == "flatbuffer"
            assert schema.encoding == "flatbuffer"
            assert schema.name == "teleglove.wire.Message"
            msg = Message.Message.GetRootAs(message.data, 0)
            assert Message.Message.MessageBufferHasIdentifier(message.data, 0)
            assert msg.BodyType() == BodyType.Body.GloveFrame
            frame = GloveFrame.GloveFrame()
            frame.Init(msg.Body().Bytes, msg.Body().Pos)
            seqs.append(frame.Seq())
            assert message.publish_time > 0 and message.log_time >= message.publish_time - 10**9
    assert sorted(seqs) == list(range(N_MESSAGES)), f"missing: {sorted(set(range(N_MESSAGES)) - set(seqs))[:20]}"
    assert summary["keys"]["teleglove/pytest/left/glove"]["missing"] == 0
    assert summary["invalid"] == 0


def test_mcap_embeds_the_committed_binary_schema(recording):
    path, _ = recording
    bfbs = (ROOT / "zenoh-bridge" / "schema" / "teleglove.bfbs").read_bytes()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "the file was not finalised (no summary section)"
        schemas = {s.name: s for s in summary.schemas.values()}
        # The raw channels' FlatBuffers schema, and the JSON schema of the derived input-stamp channel.
        assert sorted(schemas) == ["teleglove.InputStamp", "teleglove.wire.Message"]
        assert schemas["teleglove.wire.Message"].data == bfbs
        assert schemas["teleglove.InputStamp"].encoding == "jsonschema"
        assert summary.statistics.message_count >= 2 * N_MESSAGES


def test_mcap_carries_the_sensor_time_stamps_as_their_own_field(recording):
    path, _ = recording
    stamps = []
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/pytest/left/input_stamps"]):
            assert channel.message_encoding == "json"
            stamp = json.loads(message.data)
            assert (stamp["sent_ns"], stamp["received_ns"]) == (message.publish_time, message.log_time)
            stamps.append(stamp)
    assert len(stamps) == N_MESSAGES and {s["input"] for s in stamps} == {"glove"}
    # The glove frames' own time stamps (seq * 1 ms here), exactly as the frames carry them.
    assert all(s["sensor_t_s"] == s["seq"] * 1e-3 for s in stamps)
