"""fmpy.simulate_fmu against the Rust pipeline: for every emulator scenario and glove kind, the FMU fed with the
emulator's samples gives the same outputs (to 1e-9) as `teleglove_core::pipeline::Pipeline` run directly on the same
samples (`fmu/examples/reference.rs`), and its accuracy figures against the emulator's ground truth are recorded.

The emulator recording comes from `teleglove emulate`; the reference writes the FMU's input CSV (the recording in the
FMU's variable names, cross-check form), the reference output CSV and a fitted calibration (start values)."""

import csv
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import FMU, ROOT, TARGET, model_description

H = 0.01
SECONDS = 2.0
SCENARIOS = ["open-close", "pinch", "point", "wave", "reach-grasp", "random"]
# The FMU's glove kinds; fingertips runs take the emulator's true fingertips (from a bend recording's truth file).
GLOVES = ["inertial", "bend", "fingertips"]
RESULTS = TARGET / "fmu-accuracy"


def cargo():
    return os.environ.get("CARGO", "cargo")


@pytest.fixture(scope="module")
def tools():
    """The emulator CLI and the reference example, built once."""
    subprocess.run([cargo(), "build", "-q", "-p", "teleglove", "-p", "teleglove-fmu", "--example", "reference"],
                   cwd=ROOT, check=True)
    return TARGET / "debug" / "teleglove", TARGET / "debug" / "examples" / "reference"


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


def run_case(tools, scenario, glove, tmp_path):
    emulate, reference = tools
    rec = tmp_path / "rec"
    emu_glove = "bend" if glove == "fingertips" else glove
    subprocess.run([str(emulate), "emulate", "--scenario", scenario, "--glove", emu_glove, "--seconds", str(SECONDS),
                    "--rate", "100", "--seed", "3", "--out", str(rec)], check=True, capture_output=True)
    ref, inputs, cal = tmp_path / "ref.csv", tmp_path / "in.csv", tmp_path / "cal.json"
    subprocess.run([str(reference), "--sensors", str(rec / "sensors.csv"), "--truth", str(rec / "truth.csv"),
                    "--glove", glove, "--out", str(ref), "--inputs", str(inputs), "--fit-calibration", str(cal)],
                   check=True)
    in_header, in_data = read_csv(inputs)
    ref_header, ref_data = read_csv(ref)
    start_values = {"glove.kind": glove}
    start_values.update(json.loads(cal.read_text()))
    n = len(in_data)
    result = simulate_fmu(
        str(FMU),
        start_time=0.0,
        stop_time=n * H,
        output_interval=H,
        start_values=start_values,
        input=structured(in_header, in_data),
        output=ref_header[1:],
    )
    return rec, reference, ref_header, ref_data, result


@pytest.mark.parametrize("glove", GLOVES)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_simulate_fmu_equals_the_rust_pipeline(tools, scenario, glove, tmp_path):
    rec, reference, header, ref, result = run_case(tools, scenario, glove, tmp_path)
    assert len(result) == len(ref), "one output row per communication point, t = 0 included"
    assert np.array_equal(result["time"], ref[:, 0])
    worst = 0.0
    for i, name in enumerate(header[1:], start=1):
        diff = np.max(np.abs(result[name].astype(float) - ref[:, i]))
        assert diff <= 1e-9, f"{scenario}/{glove}: {name} differs by {diff}"
        worst = max(worst, diff)
    # The run is not trivial: the arm moves (every glove kind drives the tracker pose).
    assert np.ptp(result["arm.q[1]"]) > 1e-3
    if glove == "fingertips":
        assert np.ptp(result["hand.index.q[1]"]) > 1e-3, "the fingers follow the fingertips"
    # Accuracy of the FMU's own outputs against the ground truth.
    out = tmp_path / "fmu_out.csv"
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in result:
            w.writerow([repr(float(row[name])) for name in header])
    figures = subprocess.run([str(reference), "--sensors", str(rec / "sensors.csv"), "--truth", str(rec / "truth.csv"),
                              "--glove", glove, "--out", str(tmp_path / "ref2.csv"), "--accuracy", str(out),
                              "--fit-calibration", str(tmp_path / "cal2.json")],
                             check=True, capture_output=True, text=True).stdout
    figures = json.loads(figures.strip().splitlines()[-1])
    figures.update(scenario=scenario, glove=glove, max_abs_diff_vs_rust=worst)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{scenario}-{glove}.json").write_text(json.dumps(figures))
    assert all(np.isfinite(v) for v in figures.values() if isinstance(v, float))
