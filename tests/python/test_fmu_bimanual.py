"""Two FMU instances, one per arm of the AR-601-like body (`robot = ar601/left`, `ar601/right`), wired through fmpy
as co-simulation users wire them: each communication step the left instance steps first, then the right one with the
left one's new outputs (its `arm.q` and motion box `arm.box_min`/`arm.box_max` into the right one's `other_arm.q`,
`other_arm.q_min`/`q_max`), then the left one gets the right one's (Gauss-Seidel, the order of
`teleglove_core::pipeline::Bimanual`: the second arm yields within a step).

The targets are the emulator's two-handed hand-over (`teleglove emulate --hands both --scenario handover`: the left
hand's and the right hand's ground truth, fingertips and tracker poses). On every step, both arms keep the collision
margin: each instance's `safety.min_distance` (every checked pair, the other arm's box included) and
`safety.other_arm_distance` (the exact distance to the other arm where it stands) are at least `safety.margin`; and
both arms track: each tool moves with its hand, and neither is stuck."""

import csv
import subprocess

import numpy as np
import pytest

from fmu_helpers import initialized, set_values, variable, vr
from node_helpers import teleglove_binary

H = 0.01
SECONDS = 8.0
SCENARIO = "handover"
FINGERS = ["thumb", "index", "middle", "ring", "little"]
N_ARM = 7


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
    params = {"robot": None, "glove.kind": "fingertips"}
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


def test_two_instances_keep_the_arms_apart_and_both_track(recording):
    margin, log = run(recording)
    assert margin == pytest.approx(0.02)
    for side, d in log.items():
        worst = d["min"].min()
        other = d["other"].min()
        print(f"{side}: smallest distance {worst * 1e3:.1f} mm, to the other arm {other * 1e3:.1f} mm; "
              f"status collision_guard in {np.mean(d['status'] == 6) * 100:.0f} % of the steps")
        assert (d["min"] >= margin - 1e-9).all(), f"{side}: {np.flatnonzero(d['min'] < margin - 1e-9)[:5]}"
        assert (d["other"] >= margin - 1e-9).all(), f"{side}: {np.flatnonzero(d['other'] < margin - 1e-9)[:5]}"
        # Tracking: the arm moves (the hand-over brings the hands together and apart), and it is not stuck at
        # the end (the last second still moves or the arm is back near where it started).
        travel = np.abs(np.diff(d["q"], axis=0)).sum(axis=0).max()
        assert travel > 0.3, f"{side}: the arm hardly moved ({travel:.3f} rad)"
        assert not (d["status"][-50:] == 6).all(), f"{side}: held by the guard for the whole last half second"


def test_a_broken_other_arm_input_is_a_warning_and_fail_safe(recording):
    """A NaN in the other arm's joints is reported (a warning message, fmi2Warning) and the arm keeps clear of the other
    arm's whole reach: it still keeps the margin."""
    s = initialized("arm-nan", stop=SECONDS + 1, parameters={"robot": "ar601/left", "glove.kind": "fingertips"})
    s.setBoolean([vr("other_arm.connected")], [True])
    s.setReal([vr("other_arm.q[2]")], [float("nan")])
    set_values(s, inputs_of(recording["left"][0]))
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    warnings = [m for m in s.recorder.messages if m[0] == 1]
    assert any("not finite" in m[2] for m in warnings), s.recorder.messages
    assert s.getReal([vr("safety.min_distance")])[0] >= s.getReal([vr("safety.margin")])[0] - 1e-9
    s.terminate()
    s.freeInstance()
