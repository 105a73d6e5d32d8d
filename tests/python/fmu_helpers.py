"""Shared helpers of the FMU tests: where the FMU is, and fmpy slaves that record the FMU's log messages."""

import atexit
import os
import pathlib
import shutil
import tempfile
from ctypes import byref

import fmpy
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi1 import calloc, free
from fmpy.logging import addLoggerProxy

ROOT = pathlib.Path(__file__).resolve().parents[2]
TARGET = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
FMU = TARGET / "dist" / "teleglove.fmu"

_md = None
_unzipdir = None


def model_description():
    global _md
    if _md is None:
        _md = fmpy.read_model_description(str(FMU))
    return _md


def unzipdir():
    """The FMU extracted once per test session."""
    global _unzipdir
    if _unzipdir is None:
        _unzipdir = fmpy.extract(str(FMU), tempfile.mkdtemp(prefix="teleglove-fmu-"))
        atexit.register(shutil.rmtree, _unzipdir, True)
    return _unzipdir


def vr(name):
    """The value reference of a variable."""
    for v in model_description().modelVariables:
        if v.name == name:
            return v.valueReference
    raise KeyError(name)


def variable(name):
    for v in model_description().modelVariables:
        if v.name == name:
            return v
    raise KeyError(name)


# fmpy's native logger proxy (`addLoggerProxy`) keeps the last Python logger it was given in a process-wide
# variable, which every later FMU instance's messages go through; so every recorder stays alive until the end.
_RECORDERS = []


class Recorder:
    """fmi2CallbackFunctions whose logger records (status, category, message)."""

    def __init__(self):
        _RECORDERS.append(self)
        self.messages = []

        def logger(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))

    def errors(self):
        return [m for m in self.messages if m[0] >= 3]


def slave(name="test", logging_on=False, recorder=None, instantiate=True):
    """A FMU2Slave, instantiated with a recording logger."""
    recorder = recorder or Recorder()
    s = FMU2Slave(
        guid=model_description().guid, unzipDirectory=unzipdir(), modelIdentifier="teleglove", instanceName=name
    )
    s.recorder = recorder
    if instantiate:
        s.instantiate(callbacks=recorder.callbacks, loggingOn=logging_on)
    return s


def initialized(name="test", start=0.0, stop=None, parameters=None, recorder=None):
    """A slave in stepComplete, after SetupExperiment, the given parameters and initialization."""
    s = slave(name, recorder=recorder)
    s.setupExperiment(startTime=start, stopTime=stop)
    set_values(s, parameters or {})
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


def set_values(s, values):
    for name, value in values.items():
        v = variable(name)
        if v.type == "Real":
            s.setReal([v.valueReference], [value])
        elif v.type == "Integer":
            s.setInteger([v.valueReference], [value])
        elif v.type == "Boolean":
            s.setBoolean([v.valueReference], [value])
        else:
            s.setString([v.valueReference], [value])


def cleanup():
    if _unzipdir is not None:
        shutil.rmtree(_unzipdir, ignore_errors=True)
