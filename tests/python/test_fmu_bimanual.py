"""Two FMU instances, one per arm of the AR-601-like body (`robot = ar601/left`, `ar601/right`), wired through fmpy
as co-simulation users wire them: each communication step the left instance steps first, then the right one with the
left one's new outputs (its `arm.q` and motion box `arm.box_min`/`arm.box_max` into the right one's `other_arm.q`,
`other_arm.q_min`/`q_max`), then the left one gets the right one's (Gauss-Seidel, the order of
`teleglove_core::pipeline::Bimanual`: the second arm yields within a step).

The targets are the emulator's two-handed hand-over (`teleglove emulate --hands both --scenario handover`: the left
hand's and the right hand's ground truth, fingertips and tracker poses). On every step, both arms keep the collision
margin: each instance's `safety.min_distance` (every checked pair, exactly, the other arm where it stands included)
and `safety.other_arm_distance` are at least `safety.margin`, and both arms move with their hands. That they track
their hands within the single-arm goals is not met yet (`test_both_arms_track`, a strict xfail).

`calibration.mode = body` (`test_body_mode_maps_both_hands_in_one_frame`): each instance fits its arm's calibration
from its own hand only, in the body's shared frame (one map from the operator's body centre onto the body origin, one
scale), as the bridge's shared world maps both hands, so the vector between the hands is kept, scaled."""

import csv
import subprocess

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

import re

from fmu_helpers import initialized, set_values, slave, variable, vr
from node_helpers import teleglove_binary

H = 0.01
SECONDS = 8.0
SCENARIO = "handover"
FINGERS = ["thumb", "index", "middle", "ring", "little"]
N_ARM = 7
CALIBRATION = "fit"


def read_truth(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("bimanual")
    subprocess.run([str(teleglove_binary()), "emulate", "--hands", "both", "--scenario", SCENARIO, "--seconds",
                    str(SECONDS), "--rate", str(round(1 / H)), "--seed", "4", "--noiseless", "--out", str(out)],
                   check=True, capture_output=True)
    return {side: read_truth(out / side / "truth.csv") for side in ("left", "right")}


def inputs_of(row):
    """The FMU inputs (fingertip glove, tracker) of one ground-truth row."""
    values = {}
    for f in FINGERS:
        for k, axis in enumerate("xyz"):
            values[f"glove.tip.{f}[{k + 1}]"] = float(row[f"{f}_tip_{axis}_m"])
    for k, axis in enumerate("xyz"):
        values[f"tracker.position[{k + 1}]"] = float(row[f"pos_{axis}_m"])
    for k, c in enumerate("wxyz"):
        values[f"tracker.orientation[{k + 1}]"] = float(row[f"q_{c}"])
    return values


def reals(s, names):
    return np.array(s.getReal([vr(n) for n in names]))


def wire(src, dst):
    """`src`'s arm and motion box into `dst`'s other arm."""
    for out, inp in [("arm.q", "other_arm.q"), ("arm.box_min", "other_arm.q_min"), ("arm.box_max", "other_arm.q_max")]:
        names = [f"{out}[{j + 1}]" for j in range(N_ARM)]
        dst.setReal([vr(f"{inp}[{j + 1}]") for j in range(N_ARM)], list(reals(src, names)))


def run(recording, connected=True):
    params = {"robot": None, "glove.kind": "fingertips", "calibration.mode": CALIBRATION}
    arms = {}
    for side in ("left", "right"):
        params["robot"] = f"ar601/{side}"
        arms[side] = initialized(f"arm-{side}", stop=SECONDS + 1, parameters=params)
        arms[side].setBoolean([vr("other_arm.connected")], [connected])
    left, right = arms["left"], arms["right"]
    if connected:
        wire(left, right)
        wire(right, left)
    margin = left.getReal([vr("safety.margin")])[0]
    log = {side: {"min": [], "other": [], "q": [], "status": []} for side in arms}
    n = min(len(recording["left"]), len(recording["right"]))
    t = 0.0
    for k in range(n):
        for side, s in (("left", left), ("right", right)):
            set_values(s, inputs_of(recording[side][k]))
            s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            if connected:
                wire(s, right if side == "left" else left)
            d = log[side]
            d["min"].append(s.getReal([vr("safety.min_distance")])[0])
            d["other"].append(s.getReal([vr("safety.other_arm_distance")])[0])
            d["q"].append(reals(s, [f"arm.q[{j + 1}]" for j in range(N_ARM)]))
            d["status"].append(s.getInteger([vr("status")])[0])
        t += H
    for s in arms.values():
        s.terminate()
        s.freeInstance()
    return margin, {side: {k: np.array(v) for k, v in d.items()} for side, d in log.items()}


def test_the_variables_are_declared():
    assert variable("other_arm.connected").causality == "input"
    for j in range(1, N_ARM + 1):
        for name in (f"other_arm.q[{j}]", f"other_arm.q_min[{j}]", f"other_arm.q_max[{j}]"):
            assert variable(name).causality == "input"
            assert variable(name).declaredType.unit == "rad"
        for name in (f"arm.box_min[{j}]", f"arm.box_max[{j}]"):
            assert variable(name).causality == "output"
    assert variable("safety.other_arm_distance").causality == "output"


@pytest.fixture(scope="module")
def connected_run(recording):
    return run(recording)


def test_two_instances_keep_the_arms_apart(connected_run):
    margin, log = connected_run
    assert margin == pytest.approx(0.02)
    for side, d in log.items():
        print(f"{side}: smallest distance {d['min'].min() * 1e3:.1f} mm, to the other arm {d['other'].min() * 1e3:.1f} "
              f"mm; status collision_guard in {np.mean(d['status'] == 6) * 100:.0f} % of the steps")
        assert (d["min"] >= margin - 1e-9).all(), f"{side}: {np.flatnonzero(d['min'] < margin - 1e-9)[:5]}"
        assert (d["other"] >= margin - 1e-9).all(), f"{side}: {np.flatnonzero(d['other'] < margin - 1e-9)[:5]}"
        # Both arms move with their hands (the hand-over brings the hands together and apart).
        travel = np.abs(np.diff(d["q"], axis=0)).sum(axis=0).max()
        assert travel > 0.3, f"{side}: the arm hardly moved ({travel:.3f} rad)"


@pytest.mark.xfail(strict=True, reason="measured 2026-12-21: with the body's shared nominal reference configuration "
                   "as the start (the two default homes reach into each other), each arm is held at the guard's "
                   "boundary (collision_guard) in 46-58 % of the hand-over's steps and at the end (82-98 % before "
                   "bimanual's envelope change); the single-arm preset ar601/left from the default home: 0 %")
def test_both_arms_track(connected_run):
    _, log = connected_run
    for side, d in log.items():
        held = np.mean(d["status"] == 6)
        assert held < 0.5, f"{side}: held by the guard in {held * 100:.0f} % of the steps"
        assert not (d["status"][-50:] == 6).all(), f"{side}: held by the guard for the whole last half second"


def test_a_non_finite_other_arm_input_is_refused(recording):
    """A NaN for the other arm's joints is refused by the setter (fmi2Discard, the value not taken), and the arm
    goes on keeping the margin from the other arm where it was."""
    s = initialized("arm-nan", stop=SECONDS + 1, parameters={"robot": "ar601/left", "glove.kind": "fingertips"})
    s.setBoolean([vr("other_arm.connected")], [True])
    rest = s.getReal([vr(f"other_arm.q[{j + 1}]") for j in range(N_ARM)])
    with pytest.raises(FMICallException):
        s.setReal([vr("other_arm.q[2]")], [float("nan")])
    assert s.getReal([vr(f"other_arm.q[{j + 1}]") for j in range(N_ARM)]) == rest
    set_values(s, inputs_of(recording["left"][0]))
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert s.getReal([vr("safety.min_distance")])[0] >= s.getReal([vr("safety.margin")])[0] - 1e-9
    s.terminate()
    s.freeInstance()


def calibrated(mode, recording, side, seconds=0.5):
    """A `side` instance in calibration mode `mode`, stepped `seconds` of `recording` (logging events); returns its
    calibration event and the instance."""
    s = slave(f"arm-{side}-{mode}", logging_on=True)
    s.setupExperiment(startTime=0.0, stopTime=SECONDS + 1)
    set_values(s, {"robot": f"ar601/{side}", "glove.kind": "fingertips", "calibration.mode": mode})
    s.enterInitializationMode()
    s.exitInitializationMode()
    t = 0.0
    for k in range(round(seconds / H)):
        set_values(s, inputs_of(recording[side][k]))
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        t += H
    events = [m[2] for m in s.recorder.messages if "calibrat" in m[2] and "fmi2DoStep" in m[2]]
    return events, s


def numbers(text):
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", text)]


def test_body_mode_maps_both_hands_in_one_frame(recording):
    """Two instances in mode `body`, each with its own hand of the hand-over: both fit one map (the same operator
    centre, the body origin, the same scale and eyes rotation); in mode `fit` each arm maps from its own shoulder
    onto its own shoulder, two different maps."""
    maps = {}
    for mode in ("body", "fit"):
        for side in ("left", "right"):
            events, s = calibrated(mode, recording, side)
            assert not s.recorder.errors(), s.recorder.messages
            assert any("calibrated from" in e for e in events), events
            mine = [e for e in events if ("shared frame" if mode == "body" else "calibrated from") in e]
            assert len(mine) == 1, events
            maps[mode, side] = mine[0]
            s.terminate()
            s.freeInstance()
    for side in ("left", "right"):
        assert "calibration.mode = body" in maps["body", side], maps["body", side]
    left, right = (maps["body", side].split("in the shared frame of")[1] for side in ("left", "right"))
    assert numbers(left) == numbers(right), (left, right)
    centre = numbers(left.split("operator centre")[1])[:3]
    assert centre[1] == 0.0, "the body centre is midway between the operator's shoulders"
    assert numbers(left.split("body origin")[1])[:3] == [0.0, 0.0, 0.0]
    shoulders = {side: maps["fit", side].split("robot shoulder")[1] for side in ("left", "right")}
    assert numbers(shoulders["left"]) != numbers(shoulders["right"]), "one by one, each arm has its own map"


def test_body_mode_keeps_the_arms_apart(recording):
    """The connected hand-over with both instances in mode `body`: the margin holds on every step."""
    global CALIBRATION
    before, CALIBRATION = CALIBRATION, "body"
    try:
        margin, log = run(recording)
    finally:
        CALIBRATION = before
    for side, d in log.items():
        assert d["min"].min() >= margin - 1e-9, side
        assert d["other"].min() >= margin - 1e-9, side
