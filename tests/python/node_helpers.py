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


def prebuilt(var: str, default: pathlib.Path, build: str) -> pathlib.Path:
    """An artefact the tests run but never build (no test runs cargo): `$var`, else `default` when it exists."""
    path = pathlib.Path(os.environ[var]) if os.environ.get(var) else default
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: `cargo xtask test` builds it before the tests; "
                                f"to run pytest alone, `{build}` first (or set {var})")
    return path


TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def teleglove_binary() -> pathlib.Path:
    """`$TELEGLOVE_BIN` (set by `cargo xtask test`), or the debug build of `teleglove`."""
    return prebuilt("TELEGLOVE_BIN", TARGET / "debug" / "teleglove", "cargo build -p teleglove --bin teleglove")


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
