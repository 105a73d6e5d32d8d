"""fmpy.simulate_fmu against the Rust pipeline and the emulator's ground truth.

For every emulator scenario and glove kind, the FMU fed with the emulator's samples gives the same outputs (to 1e-9)
as `teleglove_core::pipeline::Pipeline` run directly on the same samples (`fmu/examples/reference.rs`), with the
FMU's default parameters (calibration fitted on the first 0.1 s, as `teleglove plan` does). Through the FMU, the
tracking accuracy of the pipeline issue is measured as `tests/e2e/pipeline.rs` measures it and asserted where the
robot's limits allow it.

The emulator recording comes from `teleglove emulate`; the reference writes the FMU's input CSV (the recording in the
FMU's variable names, cross-check form), the reference output CSV and the start values of the run."""

import csv
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import FMU, ROOT, TARGET, model_description
from node_helpers import prebuilt, teleglove_binary

H = 0.01
SECONDS = 2.0
SCENARIOS = ["open-close", "pinch", "point", "wave", "reach-grasp", "random"]
# The FMU's glove kinds; fingertips runs take the emulator's true fingertips (from a bend recording's truth file).
GLOVES = ["inertial", "bend", "fingertips"]
RESULTS = TARGET / "fmu-accuracy"


@pytest.fixture(scope="module")
def tools():
    """The emulator CLI and the reference example, built by `cargo xtask test` before the tests."""
    reference = prebuilt("TELEGLOVE_REFERENCE", TARGET / "debug" / "examples" / "reference",
                         "cargo build -p teleglove-fmu --example reference")
    return teleglove_binary(), reference


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def structured(header, data):
    types = {v.name: v.type for v in model_description().modelVariables}
    dtype = [("time", "f8")]
    for name in header[1:]:
        dtype.append((name, {"Real": "f8", "Integer": "i4", "Boolean": "?"}[types[name]]))
    arr = np.zeros(len(data), dtype=dtype)
    for i, name in enumerate(header):
        arr[name] = data[:, i]
    return arr


def run_case(tools, scenario, glove, tmp_path, seconds=SECONDS, seed=3, robot="paper", hold=0.0, extra=None):
    """Emulates, runs the reference and simulates the FMU on the same inputs."""
    emulate, reference = tools
    rec = tmp_path / "rec"
    emu_glove = "bend" if glove == "fingertips" else glove
    # A bend recording comes with the same glove's calibration recording, from which the reference fits the bend
    # calibration that it uses and hands to the FMU as its bend.* start values.
    calibration = ["--with-calibration"] if emu_glove == "bend" else []
    subprocess.run([str(emulate), "emulate", "--scenario", scenario, "--glove", emu_glove, "--seconds", str(seconds),
                    "--rate", "100", "--seed", str(seed), "--out", str(rec)] + calibration,
                   check=True, capture_output=True)
    ref, inputs, sv = tmp_path / "ref.csv", tmp_path / "in.csv", tmp_path / "start_values.json"
    base = [str(reference), "--sensors", str(rec / "sensors.csv"), "--truth", str(rec / "truth.csv"),
            "--glove", glove, "--robot", robot, "--hold", str(hold)]
    if glove == "bend":
        base += ["--bend-calibration", str(rec)]
    subprocess.run(base + ["--out", str(ref), "--inputs", str(inputs), "--start-values", str(sv)], check=True)
    in_header, in_data = read_csv(inputs)
    ref_header, ref_data = read_csv(ref)
    n = len(in_data)
    result = simulate_fmu(
        str(FMU),
        start_time=0.0,
        stop_time=n * H,
        output_interval=H,
        start_values={**json.loads(sv.read_text()), **(extra or {})},
        input=structured(in_header, in_data),
        output=ref_header[1:] + ["rejected", "safety.min_distance"],
    )
    return base, ref_header, ref_data, result


def assert_equal_to_reference(result, header, ref, what):
    """The FMU's outputs equal the reference's to 1e-9; returns the largest difference."""
    assert len(result) == len(ref), "one output row per communication point, t = 0 included"
    assert np.array_equal(result["time"], ref[:, 0])
    worst = 0.0
    for i, name in enumerate(header[1:], start=1):
        diff = np.max(np.abs(result[name].astype(float) - ref[:, i]))
        assert diff <= 1e-9, f"{what}: {name} differs by {diff}"
        worst = max(worst, diff)
    return worst


def accuracy(base, header, result, tmp_path):
    """The accuracy figures of the FMU's outputs against the ground truth (computed by the reference)."""
    out = tmp_path / "fmu_out.csv"
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in result:
            w.writerow([repr(float(row[name])) for name in header])
    figures = subprocess.run(base + ["--out", str(tmp_path / "ref2.csv"), "--accuracy", str(out)],
                             check=True, capture_output=True, text=True).stdout
    return json.loads(figures.strip().splitlines()[-1])


@pytest.mark.parametrize("glove", GLOVES)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_simulate_fmu_equals_the_rust_pipeline(tools, scenario, glove, tmp_path):
    base, header, ref, result = run_case(tools, scenario, glove, tmp_path)
    worst = assert_equal_to_reference(result, header, ref, f"{scenario}/{glove}")
    assert np.all(result["safety.min_distance"] >= MARGIN_M - 1e-9), "the guard is on by default"
    # The run is not trivial: the arm moves (every glove kind drives the tracker pose) and the fingers follow.
    assert np.ptp(result["arm.q[1]"]) > 1e-3
    assert np.ptp(result["hand.index.q[1]"]) > 1e-3, "the fingers follow the glove"
    assert result["rejected"][-1] == 0, "no glove frame or pose was rejected"
    figures = accuracy(base, header, result, tmp_path)
    figures.update(scenario=scenario, glove=glove, max_abs_diff_vs_rust=worst)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{scenario}-{glove}.json").write_text(json.dumps(figures))
    assert all(np.isfinite(v) for v in figures.values() if isinstance(v, float))


# Where the pipeline issue's end-to-end test (`tests/e2e/pipeline.rs`, seed 1, 6 s, its `QUALIFYING`) finds that
# the limits allow tracking (session 3: the exact IK of the noise-free target path converges everywhere and stays
# within 90 % of the joints' velocity, acceleration and jerk limits). Through the FMU the reference's own criterion
# (every pose reachable, no arm joint at 99 % of its velocity or acceleration limit) must hold on them, so that
# the goal below is asserted on them and not skipped.
WITHIN_LIMITS = {("paper", "open-close"), ("paper", "pinch"), ("iiwa14", "open-close"), ("iiwa14", "pinch"),
                 ("iiwa14", "point")}
# Runs the limits allow where the FMU's online fit (`calibration.mode = fit`: the arm holds the nominal
# calibration's reference configuration during the 0.1 s window, then moves to the fitted one while the hand
# already moves) leaves the arm catching up after the first second: iiwa14/random measured 8.3 mm RMS (2 ms lag)
# through the FMU against 3.8 mm in the pipeline's test, which starts at the fitted reference configuration; the
# error falls from 21 mm (1-1.5 s) to 12 mm (1.5-2 s) and 2-4 mm after 2.5 s. The 5 mm goal is not met through the
# FMU there (reported in BENCHMARKS.md, "Tracking accuracy through the FMU"). Since the collision guard is on by
# default (session 6) the calibration's reference configuration keeps 45 mm from the table, and from there the
# random path needs 1.58 times the acceleration share the pipeline's test allows (it left `QUALIFYING` and
# `WITHIN_LIMITS`); through the FMU it measured 12.7 mm RMS and 22 ms of lag. The bound below guards that figure
# against getting worse; it is not the goal.
CATCHING_UP = {("iiwa14", "random")}


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("robot", ["paper", "iiwa14"])
def test_tracking_accuracy_through_the_fmu(tools, robot, scenario, tmp_path):
    """The pipeline issue's figures through the FMU with its defaults: 6 s of the emulator (seed 1, as the
    pipeline's end-to-end test), the true fingertips as the glove, then 0.5 s of held inputs. Where the limits
    allow, the tool follows the scaled operator target within 5 mm RMS and 20 ms of lag; everywhere, the fingers
    rest on the paper's equal angles of the last frame."""
    base, header, ref, result = run_case(tools, scenario, "fingertips", tmp_path, seconds=6.0, seed=1, robot=robot,
                                         hold=0.5)
    assert_equal_to_reference(result, header, ref, f"{robot}/{scenario}")
    m = accuracy(base, header, result, tmp_path)
    m.update(robot=robot, scenario=scenario)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"tracking-{robot}-{scenario}.json").write_text(json.dumps(m))
    assert m["finger_error_last_rad"] < 1e-9, m
    if (robot, scenario) in WITHIN_LIMITS:
        assert m["limits_allow"], f"{robot}/{scenario}: the limits should allow tracking: {m}"
    if (robot, scenario) in CATCHING_UP:
        # Not the goal: a guard on the shortfall that BENCHMARKS.md reports (measured 12.7 mm, 22 ms with the
        # guard on; 8.3 mm, 2 ms before).
        assert m["tool_position_rms_m"] <= 15e-3, m
        assert m["lag_s"] <= 0.030, m
    elif m["limits_allow"]:
        assert m["tool_position_rms_m"] <= 5e-3, m
        assert m["lag_s"] <= 0.020, m


# The collision guard's margin (the FMU's `safety.margin` default), m.
MARGIN_M = 0.02


@pytest.mark.parametrize("robot", ["iiwa14", "panda"])
def test_table_push_stays_above_the_margin_through_the_fmu(tools, robot, tmp_path):
    """The safety issue's attack `table-push` (the operator's hand pressed down through the table) through fmpy:
    with the guard on (`safety.scene = default`: the preset's scene, the table at the base) every commanded row
    keeps at least the margin from the table and from the robot's own body, and the guard visibly acts (status 6,
    collision_guard)."""
    base, header, ref, result = run_case(tools, "table-push", "inertial", tmp_path, seconds=4.0, robot=robot,
                                         extra={"safety.scene": "default"})
    distance = result["safety.min_distance"].astype(float)
    assert np.all(distance >= 0), "the guard is on for a preset with a collision model"
    assert distance.min() >= MARGIN_M - 1e-9, f"a commanded row came {distance.min() * 1e3:.2f} mm from a body"
    assert np.any(result["status"] == 6), "the attack reached the boundary and the guard held the arm there"
    assert distance.min() < MARGIN_M + 0.02, "the tool is held at the boundary, not stuck far from it"
