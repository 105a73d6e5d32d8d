"""The FMU as a file and as a C API: validation, packaging rules, exported symbols, and misuse.

Every misuse case runs on a fresh instance (an fmi2Error leaves an instance unusable, FMI 2.0 §2.1.3) and must
give an error status (or fmi2Discard for bad input values) with a message through the logger, never a crash.
"""

import math
import pathlib
import shutil
import struct
import subprocess
import sys
import tomllib
import zipfile
from ctypes import byref, c_double, c_int, c_uint, c_void_p, POINTER

import fmpy
from fmpy.validation import validate_fmu
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CoSimulation, fmi2ModelExchange

from fmu_helpers import FMU, ROOT, Recorder, initialized, model_description, set_values, slave, unzipdir, variable, vr

ERROR, DISCARD = 3, 2

FMI2_CS_FUNCTIONS = sorted(
    """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance fmi2SetupExperiment
    fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger
    fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate
    fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
    fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep
    fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus fmi2GetStringStatus""".split()
)


def test_validate_fmu_finds_no_problems():
    assert validate_fmu(str(FMU)) == []


def test_fmpy_validate_cli_exits_zero():
    res = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(FMU)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_archive_follows_the_zip_rules():
    with zipfile.ZipFile(FMU) as z:
        names = z.namelist()
        assert "modelDescription.xml" in names
        assert "binaries/linux64/teleglove.so" in names
        assert "documentation/index.html" in names
        for info in z.infolist():
            assert "\\" not in info.filename
            assert not info.filename.startswith(("/", "./"))
            assert info.compress_type in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)
            assert info.flag_bits & 0x1 == 0, "no encryption"
            assert (info.external_attr >> 16) & 0o170000 != 0o120000, f"{info.filename} is a symlink"
            assert info.create_version <= 63 and info.extract_version <= 20


def test_only_the_34_fmi2_functions_are_exported():
    nm = shutil.which("nm")
    assert nm, "nm (binutils) is needed to list the exported symbols"
    so = f"{unzipdir()}/binaries/linux64/teleglove.so"
    out = subprocess.run([nm, "-D", "--defined-only", so], capture_output=True, text=True, check=True).stdout
    symbols = sorted(line.split()[-1] for line in out.splitlines() if line.strip())
    assert symbols == FMI2_CS_FUNCTIONS


def elf_section_names(path):
    """The section names of a 64-bit little-endian ELF file (the linux64 binary), read from its section headers."""
    data = pathlib.Path(path).read_bytes()
    assert data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1, "a 64-bit little-endian ELF file"
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    headers = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    strtab_offset, strtab_size = headers[shstrndx][4], headers[shstrndx][5]
    strtab = data[strtab_offset:strtab_offset + strtab_size]
    return [strtab[h[0]:strtab.index(b"\0", h[0])].decode() for h in headers]


def test_the_binary_is_stripped():
    """The packaged binary (profile `fmu`) has no debug information and no static symbol table, only the dynamic
    symbols of its exports; stripped, it is a small fraction of the 15 MB an unstripped release build had."""
    so = pathlib.Path(unzipdir()) / "binaries" / "linux64" / "teleglove.so"
    sections = elf_section_names(so)
    assert ".dynsym" in sections and ".text" in sections
    assert ".symtab" not in sections, sections
    assert not [s for s in sections if s.startswith((".debug", ".zdebug"))], sections
    assert so.stat().st_size < 5_000_000, f"{so.stat().st_size} bytes"


def test_model_structure_lists_outputs_and_initial_unknowns_exactly():
    md = model_description()
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    assert [u.variable for u in md.initialUnknowns] == [v for v in outputs if v.initial in (None, "calculated")]


def test_units_and_display_units():
    md = model_description()
    units = {u.name: u for u in md.unitDefinitions}
    assert units["rad"].displayUnits[0].name == "deg"
    assert math.isclose(units["rad"].displayUnits[0].factor, 180 / math.pi)
    assert variable("arm.q[1]").declaredType.unit == "rad"
    assert variable("arm.qd[1]").declaredType.unit == "rad/s"
    assert variable("tracker.position[1]").declaredType.unit == "m"
    assert variable("control_period").declaredType.unit == "s"
    for v in md.modelVariables:
        assert v.description, f"{v.name} has no description"


def test_version_and_platform():
    s = slave(instantiate=False)
    assert s.getVersion() == "2.0"
    assert s.getTypesPlatform() == "default"
    s.freeLibrary()


def test_a_wrong_guid_or_model_exchange_does_not_instantiate():
    for guid, kind in [("not-the-guid", fmi2CoSimulation), (model_description().guid, fmi2ModelExchange)]:
        rec = Recorder()
        s = slave(instantiate=False, recorder=rec)
        c = s.fmi2Instantiate(b"x", kind, guid.encode(), b"file:///tmp", byref(rec.callbacks), 0, 0)
        assert not c
        assert rec.errors(), "the refusal is logged"
        s.freeLibrary()


# Each case: (name, action on a fresh instance that must fail with fmi2Error). `instantiated`, `init`, `stepping`
# and `terminated` drive the instance into that state of the FMI 2.0 co-simulation state machine first.
def instantiated():
    s = slave()
    s.setupExperiment(startTime=0.0, stopTime=1.0)
    return s


def init():
    s = instantiated()
    s.enterInitializationMode()
    return s


def stepping():
    s = init()
    s.exitInitializationMode()
    return s


def terminated():
    s = stepping()
    s.doStep(0.0, 0.01)
    s.terminate()
    return s


def errored():
    s = stepping()
    with pytest.raises(FMICallException):
        s.doStep(5.0, 0.01)
    return s


q1 = lambda: vr("arm.q[1]")  # noqa: E731
period = lambda: vr("control_period")  # noqa: E731
tip = lambda: vr("glove.tip.index[1]")  # noqa: E731

ILLEGAL_CALLS = {
    # Instantiated.
    "exitInit in Instantiated": (instantiated, lambda s: s.exitInitializationMode()),
    "doStep in Instantiated": (instantiated, lambda s: s.doStep(0.0, 0.01)),
    "terminate in Instantiated": (instantiated, lambda s: s.terminate()),
    "getReal in Instantiated": (instantiated, lambda s: s.getReal([q1()])),
    "cancelStep in Instantiated": (instantiated, lambda s: s.cancelStep()),
    "getRealStatus in Instantiated": (instantiated, lambda s: s.getRealStatus(2)),
    # Initialization Mode.
    "setupExperiment in Init": (init, lambda s: s.setupExperiment(startTime=0.0)),
    "enterInit in Init": (init, lambda s: s.enterInitializationMode()),
    "doStep in Init": (init, lambda s: s.doStep(0.0, 0.01)),
    "terminate in Init": (init, lambda s: s.terminate()),
    "getBooleanStatus in Init": (init, lambda s: s.getBooleanStatus(3)),
    # stepComplete.
    "setupExperiment in stepComplete": (stepping, lambda s: s.setupExperiment(startTime=0.0)),
    "enterInit in stepComplete": (stepping, lambda s: s.enterInitializationMode()),
    "exitInit in stepComplete": (stepping, lambda s: s.exitInitializationMode()),
    "cancelStep in stepComplete": (stepping, lambda s: s.cancelStep()),
    "set fixed parameter in stepComplete": (stepping, lambda s: s.setReal([period()], [0.002])),
    # Terminated.
    "doStep in Terminated": (terminated, lambda s: s.doStep(0.01, 0.01)),
    "setReal input in Terminated": (terminated, lambda s: s.setReal([tip()], [0.01])),
    "terminate in Terminated": (terminated, lambda s: s.terminate()),
    "exitInit in Terminated": (terminated, lambda s: s.exitInitializationMode()),
    "enterInit in Terminated": (terminated, lambda s: s.enterInitializationMode()),
    # Error.
    "doStep in Error": (errored, lambda s: s.doStep(0.0, 0.01)),
    "terminate in Error": (errored, lambda s: s.terminate()),
    "setReal in Error": (errored, lambda s: s.setReal([tip()], [0.01])),
    # Arguments.
    "doStep at the wrong time": (stepping, lambda s: s.doStep(0.5, 0.01)),
    "doStep with h = 0": (stepping, lambda s: s.doStep(0.0, 0.0)),
    "doStep with h < 0": (stepping, lambda s: s.doStep(0.0, -0.01)),
    "doStep with NaN h": (stepping, lambda s: s.doStep(0.0, float("nan"))),
    "doStep past stopTime": (stepping, lambda s: s.doStep(0.0, 2.0)),
    "setReal on an output": (stepping, lambda s: s.setReal([q1()], [0.1])),
    "setReal on an output in Init": (init, lambda s: s.setReal([q1()], [0.1])),
    "setReal on time": (init, lambda s: s.setReal([vr("time")], [0.1])),
    "getReal unknown vr": (stepping, lambda s: s.getReal([100000])),
    "setReal unknown vr": (stepping, lambda s: s.setReal([100000], [1.0])),
    "getInteger unknown vr": (stepping, lambda s: s.getInteger([100000])),
    "getBoolean unknown vr": (stepping, lambda s: s.getBoolean([100000])),
    "getString unknown vr": (stepping, lambda s: s.getString([100000])),
    "setString unknown vr": (init, lambda s: s.setString([100000], ["x"])),
    "setString on a fixed parameter in stepComplete": (stepping, lambda s: s.setString([vr("robot")], ["panda"])),
    "unknown log category": (stepping, lambda s: s.setDebugLogging(True, ["logNoSuchThing"])),
    # Unsupported capabilities.
    "getDirectionalDerivative": (stepping, lambda s: s.getDirectionalDerivative([q1()], [tip()], [1.0])),
    "setRealInputDerivatives": (stepping, lambda s: s.setRealInputDerivatives([tip()], [1], [0.0])),
    "getRealOutputDerivatives": (stepping, lambda s: s.getRealOutputDerivatives([q1()], [1])),
    # Invalid parameters.
    "negative control period": (init, lambda s: s.setReal([period()], [-0.001])),
    "NaN control period": (init, lambda s: s.setReal([period()], [float("nan")])),
    "hand length out of range": (init, lambda s: s.setReal([vr("hand.operator.length")], [3.0])),
    "unknown glove kind": (init, lambda s: s.setString([vr("glove.kind")], ["telepathic"])),
    "unknown calibration mode": (init, lambda s: s.setString([vr("calibration.mode")], ["guess"])),
    "negative calibration window": (init, lambda s: s.setReal([vr("calibration.fit_duration")], [-0.1])),
    "operator arm length out of range": (init, lambda s: s.setReal([vr("calibration.operator_arm_length")], [0.0])),
    "unknown robot": (lambda: _with(init(), {"robot": "no-such-robot"}), lambda s: s.exitInitializationMode()),
    "bend glove without a calibration": (lambda: _with(init(), {"glove.kind": "bend"}),
                                         lambda s: s.exitInitializationMode()),
    "bend polynomial with zero half span": (
        lambda: _with(init(), {"glove.kind": "bend", "bend.calibrated": True, "bend.index.half_span": 0.0}),
        lambda s: s.exitInitializationMode()),
}


def _with(s, values):
    set_values(s, values)
    return s


@pytest.mark.parametrize("case", sorted(ILLEGAL_CALLS))
def test_illegal_calls_give_fmi2error_with_a_message(case):
    make, action = ILLEGAL_CALLS[case]
    s = make()
    with pytest.raises(FMICallException) as e:
        action(s)
    assert e.value.status == ERROR, case
    assert s.recorder.errors(), f"{case}: no message through the logger"
    assert all(m[1] == "logStatusError" for m in s.recorder.errors())
    # The instance can still be reset and freed after the error (FMI 2.0.5 allows fmi2Reset in the error state).
    s.reset()
    s.freeInstance()


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_inputs_are_discarded_and_lose_nothing(value):
    s = stepping()
    before = s.getReal([tip()])
    with pytest.raises(FMICallException) as e:
        s.setReal([tip()], [value])
    assert e.value.status == DISCARD
    assert any(m[1] == "logStatusDiscard" for m in s.recorder.messages)
    # The previous value is kept and the instance goes on stepping.
    assert s.getReal([tip()]) == before
    s.doStep(0.0, 0.01)
    assert all(math.isfinite(x) for x in s.getReal([q1(), vr("arm.qd[1]")]))
    s.terminate()
    s.freeInstance()


def test_out_of_range_bend_reading_is_discarded():
    s = stepping()
    with pytest.raises(FMICallException) as e:
        s.setInteger([vr("glove.bend.index")], [5000])
    assert e.value.status == DISCARD
    assert s.getInteger([vr("glove.bend.index")]) == [0]
    s.freeInstance()


def test_nvr_zero_with_null_arrays_succeeds():
    s = stepping()
    assert s.fmi2GetReal(s.component, None, 0, None) == 0
    assert s.fmi2SetReal(s.component, None, 0, None) == 0
    s.freeInstance()


def test_null_arrays_with_nvr_give_an_error():
    s = stepping()
    with pytest.raises(FMICallException) as e:
        s.fmi2GetReal(s.component, None, 1, None)
    assert e.value.status == ERROR
    assert any("must not be NULL" in m[2] for m in s.recorder.errors())
    s.freeInstance()


def test_reset_returns_to_instantiated_with_start_values():
    s = stepping()
    s.setReal([tip()], [0.0123])
    s.doStep(0.0, 0.01)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert s.getReal([tip()]) == [float(variable("glove.tip.index[1]").start)]
    s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.terminate()
    s.freeInstance()


def test_outputs_are_readable_in_initialization_mode():
    s = init()
    values = s.getReal([vr(v.name) for v in model_description().modelVariables if v.causality == "output" and v.type == "Real"])
    assert all(math.isfinite(x) for x in values)
    s.freeInstance()


def test_status_functions_after_a_step():
    s = stepping()
    s.doStep(0.0, 0.25)
    assert s.getRealStatus(2) == 0.25  # fmi2LastSuccessfulTime
    assert s.getBooleanStatus(3) is False or s.getBooleanStatus(3) == 0  # fmi2Terminated
    with pytest.raises(FMICallException) as e:
        s.getStatus(0)  # fmi2DoStepStatus: nothing is pending
    assert e.value.status == DISCARD
    s.freeInstance()


def test_debug_logging_switches_categories():
    s = stepping()
    s.setDebugLogging(True, ["logEvents", "logAll"])
    s.doStep(0.0, 0.01)
    assert any(m[1] == "logAll" for m in s.recorder.messages)
    s.setDebugLogging(False, [])
    n = len(s.recorder.messages)
    s.doStep(0.01, 0.01)
    assert len(s.recorder.messages) == n
    s.freeInstance()


def test_messages_with_percent_and_hash_arrive_verbatim():
    s = init()
    with pytest.raises(FMICallException):
        s.setString([vr("glove.kind")], ["50% #1"])
    assert any("50% ##1" in m[2] for m in s.recorder.errors()), s.recorder.errors()
    s.freeInstance()


def test_misuse_battery_in_a_subprocess_exits_cleanly():
    """Runs every illegal call in a child process: the process survives all of them and exits 0."""
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "import test_fmu as t\n"
        "from fmpy.fmi1 import FMICallException\n"
        "n = 0\n"
        "for name, (make, action) in sorted(t.ILLEGAL_CALLS.items()):\n"
        "    s = make()\n"
        "    try:\n"
        "        action(s)\n"
        "    except FMICallException as e:\n"
        "        assert e.status == 3, name\n"
        "        n += 1\n"
        "    s.freeInstance()\n"
        "print('survived', n)\n"
    ) % str(__import__("pathlib").Path(__file__).parent)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"survived {len(ILLEGAL_CALLS)}" in res.stdout


def test_cross_check_artefacts_reproduce():
    """documentation/teleglove_in.csv through the FMU with its default parameters gives teleglove_ref.csv."""
    import csv
    import io

    import numpy as np
    from fmpy import simulate_fmu

    with zipfile.ZipFile(FMU) as z:
        files = {n: z.read(n).decode() for n in z.namelist() if n.startswith("documentation/teleglove_")}
    assert set(files) == {f"documentation/teleglove_{x}" for x in ("in.csv", "ref.csv", "ref.opt")}
    opt = dict(line.split(", ") for line in files["documentation/teleglove_ref.opt"].strip().splitlines())
    rows = list(csv.reader(io.StringIO(files["documentation/teleglove_in.csv"])))
    types = {v.name: v.type for v in model_description().modelVariables}
    for name in rows[0][1:]:
        assert name in types, f"input column {name} is not a variable"
    dtype = [("time", "f8")] + [(n, {"Real": "f8", "Integer": "i4", "Boolean": "?"}[types[n]]) for n in rows[0][1:]]
    data = np.array([tuple(float(x) for x in r) for r in rows[1:]], dtype=[(n, "f8") for n, _ in dtype]).astype(dtype)
    ref = list(csv.reader(io.StringIO(files["documentation/teleglove_ref.csv"])))
    result = simulate_fmu(str(FMU), start_time=float(opt["StartTime"]), stop_time=float(opt["StopTime"]),
                          output_interval=float(opt["StepSize"]), input=data, output=ref[0][1:])
    expected = np.array([[float(x) for x in r] for r in ref[1:]])
    assert len(result) == len(expected)
    for i, name in enumerate(ref[0][1:], start=1):
        assert np.max(np.abs(result[name].astype(float) - expected[:, i])) <= 1e-9, name


def test_default_calibration_is_fitted_on_the_first_poses_and_logged():
    """`calibration.mode = fit` (the default): the arm holds its home pose while the poses of the first 0.1 s are
    collected, then the fit is logged as an event and the held hand maps onto the calibration's reference
    configuration: the arm moves there without a jump (within its velocity limits) and comes to rest with the
    tool on the hand's target."""
    s = slave(logging_on=True)
    s.setupExperiment(startTime=0.0, stopTime=4.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    arm = [vr(f"arm.q[{j}]") for j in range(1, 8)]
    home = s.getReal(arm)
    s.setReal([vr("tracker.position[1]"), vr("tracker.position[2]")], [0.45, 0.1])
    for k in range(11):
        s.doStep(k * 0.01, 0.01)
    assert s.getReal(arm) == home, "the arm holds its home pose during the calibration window"
    assert not any("calibrated from" in m[2] for m in s.recorder.messages)
    # The default robot's velocity limits, from its robot file.
    joints = tomllib.loads((ROOT / "robots" / "paper.toml").read_text())["arm"]["joints"]
    qd_max = [j["max_vel"] for j in joints]
    previous, largest_step = home, 0.0
    for k in range(11, 300):
        s.doStep(k * 0.01, 0.01)
        q = s.getReal(arm)
        largest_step = max([largest_step] + [abs(a - b) / (m * 0.01) for a, b, m in zip(q, previous, qd_max)])
        previous = q
    events = [m for m in s.recorder.messages if "calibrated from the 11 tracker poses" in m[2]]
    assert events and events[0][1] == "logEvents", s.recorder.messages
    assert max(abs(a - b) for a, b in zip(previous, home)) > 1e-3, "the arm moves to the reference configuration"
    assert largest_step <= 1.0 + 1e-9, f"a step of {largest_step} x the velocity limit"
    s.doStep(3.0, 0.01)
    assert max(abs(a - b) for a, b in zip(s.getReal(arm), previous)) < 1e-9, "the arm has come to rest"
    assert s.getReal([vr("ik.position_residual")])[0] < 1e-5, "the tool is on the hand's target"
    assert not s.recorder.errors()
    s.terminate()
    s.freeInstance()
