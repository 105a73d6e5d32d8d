"""Running `teleglove` node processes from pytest: the binary cargo builds, free ports, final JSON lines."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import socket
import subprocess
import time

import zenoh

ROOT = pathlib.Path(__file__).resolve().parents[2]


def teleglove_binary() -> pathlib.Path:
    """`$TELEGLOVE_BIN`, or the debug build of `teleglove` (built here if needed, a no-op when it is current)."""
    if os.environ.get("TELEGLOVE_BIN"):
        return pathlib.Path(os.environ["TELEGLOVE_BIN"])
    cargo = os.environ.get("CARGO", "cargo")
    subprocess.run([cargo, "build", "--quiet", "-p", "teleglove", "--bin", "teleglove"], cwd=ROOT, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "debug" / "teleglove"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(args: list[str], **kw) -> subprocess.Popen:
    """Starts `teleglove <args>` with its stdout captured."""
    env = dict(os.environ, RUST_LOG=os.environ.get("RUST_LOG", "warn"))
    return subprocess.Popen([str(teleglove_binary()), *args], stdout=subprocess.PIPE, text=True, env=env, **kw)


def interrupt(proc: subprocess.Popen, timeout: float = 30) -> dict:
    """Ctrl-C, then the process's last JSON line."""
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, stdout
    return json.loads([line for line in stdout.splitlines() if line.startswith("{")][-1])


def client_session(endpoint: str, deadline_s: float = 20) -> zenoh.Session:
    """A Zenoh client of `endpoint`, retried until the node listening there is up."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    deadline = time.time() + deadline_s
    while True:
        try:
            return zenoh.open(conf)
        except Exception:
            if time.time() > deadline:
                raise
            time.sleep(0.2)


def query_json(session: zenoh.Session, key: str, timeout: float = 5) -> dict:
    """The first reply to a query on `key`, parsed as JSON."""
    for reply in session.get(key, timeout=timeout):
        if reply.ok is not None:
            return json.loads(bytes(reply.ok.payload.to_bytes()))
    raise AssertionError(f"no reply on {key}")
