"""The FMU's calibration.file parameter through fmpy: a saved operator calibration, as `teleglove calibrate` writes
it (and `bridge --calibration` reads it), gives the arm's mapping and the reference configuration it starts at,
from a path, a file: URI or the JSON itself; a file of another version or for another robot fails cleanly at
fmi2ExitInitializationMode (fmi2Error and a logged message). Empty, the default, leaves calibration.mode (the
online fit) in charge."""

import json

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_helpers import Recorder, initialized, set_values, variable, vr

H = 0.01
ERROR = 3
ARM_Q = [f"arm.q[{j}]" for j in range(1, 8)]
FINGER_Q = [f"hand.{f}.q[{k}]" for f in ("thumb", "index", "middle", "ring", "little") for k in (1, 2, 3)]


def start(name):
    return float(variable(name).start)


def explicit_values():
    """The explicit calibration's parameters at their start values, as the FMU's variables name them."""
    names = ([f"calibration.eyes_rotation[{k}]" for k in range(1, 5)]
             + [f"calibration.robot_shoulder[{k}]" for k in range(1, 4)]
             + ["calibration.scale"]
             + [f"calibration.hand_to_tool[{k}]" for k in range(1, 5)]
             + [f"calibration.operator_shoulder[{k}]" for k in range(1, 4)])
    return {n: start(n) for n in names}


def saved_file(reference_q=None, version=1, robot="paper"):
    """A SavedCalibration (the JSON of `teleglove calibrate`) holding the explicit calibration's values."""
    v = explicit_values()
    pick = lambda name, n: [v[f"calibration.{name}[{k}]"] for k in range(1, n + 1)]  # noqa: E731
    return {
        "version": version,
        "operator": "alice",
        "robot": robot,
        "hand_length_m": start("hand.operator.length"),
        "calibration": {
            "eyes_rotation": pick("eyes_rotation", 4),
            "operator_shoulder": pick("operator_shoulder", 3),
            "robot_shoulder": pick("robot_shoulder", 3),
            "scale": v["calibration.scale"],
            "hand_to_tool": pick("hand_to_tool", 4),
            "reference_q": reference_q,
        },
        "bend": None,
    }


BASE = {"glove.kind": "fingertips"}


def run(parameters, steps=150):
    """The outputs before the first step and after each step, the hand moving along the operator's y."""
    s = initialized("calibration", stop=10.0, parameters={**BASE, **parameters})
    names = ARM_Q + FINGER_Q
    refs = [vr(n) for n in names]
    rows = [s.getReal(refs)]
    for k in range(steps):
        t = k * H
        set_values(s, {"tracker.position[1]": 0.35, "tracker.position[2]": -0.15 + 0.2 * t,
                       "tracker.position[3]": -0.3})
        s.doStep(t, H)
        rows.append(s.getReal(refs))
    s.terminate()
    s.freeInstance()
    return np.array(rows)


def test_the_parameter_is_a_string_defaulting_to_empty():
    v = variable("calibration.file")
    assert (v.type, v.causality, v.variability, v.start) == ("String", "parameter", "fixed", "")
    assert "teleglove calibrate" in v.description


def test_a_file_gives_the_same_commands_as_the_same_calibration_by_parameters(tmp_path):
    path = tmp_path / "alice.json"
    path.write_text(json.dumps(saved_file()))
    explicit = run({"calibration.mode": "explicit", **explicit_values()})
    # By path, by file: URI and inline; calibration.mode stays at its default (fit): the file replaces it.
    for spec in (str(path), path.as_uri(), json.dumps(saved_file())):
        from_file = run({"calibration.file": spec})
        assert np.array_equal(from_file, explicit), spec[:40]
    # And the online fit (the default without a file) holds the arm at home meanwhile: another trajectory.
    fit = run({})
    assert np.max(np.abs(fit[1:, :7] - explicit[1:, :7])) > 1e-3


def test_the_arm_starts_at_the_files_reference_configuration(tmp_path):
    explicit = run({"calibration.mode": "explicit", **explicit_values()}, steps=60)
    # A configuration the arm reached under that calibration: the file names it as its reference.
    reference = [float(q) for q in explicit[60, :7]]
    path = tmp_path / "alice.json"
    path.write_text(json.dumps(saved_file(reference_q=reference)))
    from_file = run({"calibration.file": str(path)}, steps=60)
    assert list(from_file[0, :7]) == reference, "the arm starts at the file's reference"
    assert np.max(np.abs(explicit[0, :7] - np.array(reference))) > 1e-3, "not where it starts without one"


BAD = {
    "another version": (lambda p: saved_file(version=2), "format version 2, this build reads version 1"),
    "another robot": (lambda p: saved_file(robot="panda"), 'is for robot "panda", not "paper"'),
    "not JSON": (lambda p: "{ this is not json", "not a calibration file"),
    "no such file": (lambda p: None, "cannot read"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_file_fails_cleanly_at_exit_initialization(tmp_path, case):
    content, expected = BAD[case]
    path = tmp_path / "bad.json"
    value = content(path)
    if value is not None:
        path.write_text(value if isinstance(value, str) else json.dumps(value))
    recorder = Recorder()
    with pytest.raises(FMICallException) as e:
        initialized("bad-calibration", parameters={**BASE, "calibration.file": str(path)}, recorder=recorder)
    assert e.value.status == ERROR, case
    errors = recorder.errors()
    assert errors and all(m[1] == "logStatusError" for m in errors), recorder.messages
    assert any(expected in m[2] and "calibration.file" in m[2] for m in errors), (case, errors)


def test_a_remote_file_uri_is_refused():
    recorder = Recorder()
    with pytest.raises(FMICallException) as e:
        initialized("remote", parameters={**BASE, "calibration.file": "file://elsewhere/alice.json"},
                    recorder=recorder)
    assert e.value.status == ERROR
    assert any("not a local file: URI" in m[2] for m in recorder.errors()), recorder.messages
