"""FMU state and concurrency: get/set, serialise/deserialise (also into a fresh instance and another process) continue
bit-identically; several instances in one process and in parallel threads are independent."""

import json
import math
import pathlib
import subprocess
import sys
import threading

import numpy as np
from fmpy import simulate_fmu

from fmu_helpers import FMU, initialized, model_description, set_values, slave, vr

H = 0.01
FINGERS = ["thumb", "index", "middle", "ring", "little"]


def output_vrs():
    return [v.valueReference for v in model_description().modelVariables if v.causality == "output" and v.type == "Real"]


def inputs_at(t, phase=0.0):
    """Smooth synthetic inputs: fingertips curling and a hand moving in front of the operator."""
    values = {}
    for f, finger in enumerate(FINGERS):
        bend = 0.6 * (1 - math.cos(2 * math.pi * 0.5 * t + phase + 0.3 * f))
        length = 0.09 if f == 0 else 0.17
        values[f"glove.tip.{finger}[1]"] = length * math.sin(bend) * 0.6
        values[f"glove.tip.{finger}[2]"] = length * math.cos(bend) * 0.6 + (0.0 if f == 0 else 0.05)
        values[f"glove.tip.{finger}[3]"] = 0.02 * (2 - f)
    values["tracker.position[1]"] = 0.35 + 0.05 * math.sin(2 * math.pi * 0.3 * t + phase)
    values["tracker.position[2]"] = -0.15 + 0.05 * math.cos(2 * math.pi * 0.3 * t)
    values["tracker.position[3]"] = -0.30 + 0.03 * math.sin(2 * math.pi * 0.2 * t)
    return values


def run(s, k0, n, phase=0.0):
    """Steps k0 .. k0+n-1 with the synthetic inputs; returns the Real outputs after each step."""
    rows = []
    outs = output_vrs()
    for k in range(k0, k0 + n):
        set_values(s, inputs_at(k * H, phase))
        s.doStep(k * H, H)
        rows.append(s.getReal(outs))
    return rows


def fingertip_slave(name="state"):
    return initialized(name, stop=10.0, parameters={"glove.kind": "fingertips"})


def test_get_set_state_continues_bit_identically():
    s = fingertip_slave()
    run(s, 0, 30)
    state = s.getFMUstate()
    a = run(s, 30, 40)
    s.setFMUstate(state)
    b = run(s, 30, 40)
    assert a == b
    # The continuation really moves: the test would not notice a frozen FMU otherwise.
    assert a[0] != a[-1]
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()


def test_serialised_state_restores_in_a_fresh_instance():
    s = fingertip_slave("a")
    run(s, 0, 30)
    state = s.getFMUstate()
    data = s.serializeFMUstate(state)
    a = run(s, 30, 40)
    fresh = slave("b")  # only instantiated: the state carries the mode, the time and everything else
    restored = fresh.deSerializeFMUstate(data)
    fresh.setFMUstate(restored)
    b = run(fresh, 30, 40)
    assert a == b
    for inst, st in ((s, state), (fresh, restored)):
        inst.freeFMUstate(st)
        inst.freeInstance()


def test_serialised_state_restores_in_another_process(tmp_path):
    s = fingertip_slave()
    run(s, 0, 30)
    state = s.getFMUstate()
    blob = tmp_path / "state.bin"
    blob.write_bytes(bytes(s.serializeFMUstate(state)))
    a = run(s, 30, 40)
    s.freeInstance()
    code = (
        "import sys, json; sys.path.insert(0, %r)\n"
        "import test_fmu_state as t\n"
        "from fmu_helpers import slave\n"
        "s = slave('child')\n"
        "st = s.deSerializeFMUstate(open(%r, 'rb').read())\n"
        "s.setFMUstate(st)\n"
        "rows = t.run(s, 30, 40)\n"
        "print(json.dumps([[x.hex() for x in r] for r in rows]))\n"
    ) % (str(pathlib.Path(__file__).parent), str(blob))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    b = [[float.fromhex(x) for x in r] for r in json.loads(res.stdout.strip().splitlines()[-1])]
    assert a == b


def test_corrupt_or_foreign_state_is_refused():
    s = fingertip_slave()
    run(s, 0, 5)
    data = bytearray(s.serializeFMUstate(s.getFMUstate()))
    for bad in (data[:20], bytes(len(data)), data[:-1] + bytes([data[-1] ^ 0xFF])):
        other = fingertip_slave("other")
        try:
            other.deSerializeFMUstate(bytes(bad))
            raise AssertionError("a corrupt state was accepted")
        except Exception as e:  # FMICallException
            assert getattr(e, "status", None) == 3
        assert other.recorder.errors()
        other.freeInstance()
    s.freeInstance()


def test_two_interleaved_instances_are_independent():
    a, b = fingertip_slave("a"), fingertip_slave("b")
    ra, rb = [], []
    outs = output_vrs()
    for k in range(40):
        set_values(a, inputs_at(k * H, 0.0))
        set_values(b, inputs_at(k * H, 1.5))
        a.doStep(k * H, H)
        b.doStep(k * H, H)
        ra.append(a.getReal(outs))
        rb.append(b.getReal(outs))
    solo = fingertip_slave("solo")
    assert run(solo, 0, 40) == ra
    assert ra != rb
    for s in (a, b, solo):
        s.freeInstance()


def structured_input(n, phase):
    names = list(inputs_at(0.0).keys())
    rows = [tuple([k * H] + [inputs_at(k * H, phase)[name] for name in names]) for k in range(n + 1)]
    return np.array(rows, dtype=[("time", "f8")] + [(name, "f8") for name in names])


def simulate(phase):
    return simulate_fmu(
        str(FMU),
        start_time=0.0,
        stop_time=0.5,
        output_interval=H,
        start_values={"glove.kind": "fingertips"},
        input=structured_input(50, phase),
        output=["arm.q[1]", "arm.q[4]", "hand.index.q[1]", "hand.index.phi", "status"],
    )


def test_two_threads_give_independent_correct_results():
    expected = {p: simulate(p) for p in (0.0, 1.5)}
    results = {}

    def work(p):
        results[p] = simulate(p)

    threads = [threading.Thread(target=work, args=(p,)) for p in (0.0, 1.5)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for p in (0.0, 1.5):
        assert results[p].tobytes() == expected[p].tobytes(), f"phase {p}"
    assert expected[0.0].tobytes() != expected[1.5].tobytes()


FIXTURE = pathlib.Path(__file__).parent / "fixtures" / "fmu-state-v4"


def write_fixture():
    """Writes the fixture of `test_a_state_of_an_earlier_version_loads`: a state after 30 steps of the fingertip run,
    and the Real outputs it holds. Run it once per format version, from tests/python, with the FMU of that version:
    `../../.venv/bin/python -c "import test_fmu_state as t; t.write_fixture()"`; never to make the test pass."""
    s = fingertip_slave("fixture")
    run(s, 0, 30)
    state = s.getFMUstate()
    FIXTURE.parent.mkdir(exist_ok=True)
    FIXTURE.with_suffix(".bin").write_bytes(bytes(s.serializeFMUstate(state)))
    names = [v.name for v in model_description().modelVariables if v.causality == "output" and v.type == "Real"]
    outputs = dict(zip(names, (x.hex() for x in s.getReal(output_vrs()))))
    FIXTURE.with_suffix(".json").write_text(json.dumps({"steps": 30, "h": H, "outputs": outputs}, indent=1) + "\n")
    s.freeFMUstate(state)
    s.freeInstance()


def test_a_state_of_an_earlier_version_loads():
    """A state committed by an earlier version of the FMU (format version 4) restores in this one: the outputs it
    held come back bit for bit (by name, wherever their value references moved), and the run continues from its
    time, finite, inside the limits and without a jump. Fails when a state type gains a field without
    `#[serde(default)]` or the format changes without a reader for version 4."""
    meta = json.loads(FIXTURE.with_suffix(".json").read_text())
    s = fingertip_slave("later")
    restored = s.deSerializeFMUstate(FIXTURE.with_suffix(".bin").read_bytes())
    s.setFMUstate(restored)
    s.freeFMUstate(restored)
    known = {v.name: v for v in model_description().modelVariables}
    for name, value in meta["outputs"].items():
        if name in known:
            assert s.getReal([known[name].valueReference])[0] == float.fromhex(value), name
    arm = [n for n in known if n.startswith("arm.q[")]
    assert arm, "the FMU has arm outputs"
    arm_vrs = [known[n].valueReference for n in arm]
    before = s.getReal(arm_vrs)
    for k in range(meta["steps"], meta["steps"] + 20):
        set_values(s, inputs_at(k * H))
        s.doStep(k * H, H)
        now = s.getReal(arm_vrs)
        assert all(math.isfinite(x) for x in now)
        assert max(abs(a - b) for a, b in zip(now, before)) < 3.0 * H, "no jump after the restore"
        before = now
    assert not s.recorder.errors()
    s.freeInstance()
