//! The safe FMU instance: the FMI 2.0 co-simulation state machine, the variable store, stepping and the FMU state.
//!
//! Every method mirrors one FMI function, checks the state machine first (FMI 2.0 §4.2.4; an illegal call is
//! logged and returns [`Status::Error`]) and queues its log messages, which the FFI layer hands to the importer's
//! logger ([`Instance::drain_log`]). Any [`Status::Error`] moves the instance into [`Mode::Error`], from which
//! only `fmi2Reset`, `fmi2SetFMUstate`, the FMU state functions, debug reads and `fmi2FreeInstance` are allowed.

use std::{
    ffi::{CString, c_char},
    path::PathBuf,
};

use serde::{Deserialize, Serialize};
use teleglove_core::{
    frame::{GloveData, GloveFrame, ImuSample, N_FINGERS, N_PHALANGES, TrackerPose},
    pipeline::engage::{AnchorMode, ClutchConfig, ClutchInput, FistGesture},
};

use crate::{
    description::{self, LOG_CATEGORIES},
    model::{BendFinger, CalibrationChoice, CalibrationParams, GloveKind, Model, ModelParams, Outputs},
    state,
    variables::{Causality, Initial, Layout, Start, Type, Variability, Variable, table},
};

/// `fmi2Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    Pending = 5,
}

/// The states of the FMI 2.0 co-simulation state machine that an instance can be in (start/end is "no instance";
/// stepInProgress never happens because `fmi2DoStep` is synchronous).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
}

use Mode::*;

/// The states in which each group of functions is allowed (FMI 2.0 §4.2.4 table).
mod allowed {
    use super::Mode::{self, *};
    pub const SETUP_EXPERIMENT: &[Mode] = &[Instantiated];
    pub const ENTER_INIT: &[Mode] = &[Instantiated];
    pub const EXIT_INIT: &[Mode] = &[InitializationMode];
    pub const TERMINATE: &[Mode] = &[StepComplete, StepFailed];
    pub const RESET: &[Mode] =
        &[Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error];
    pub const GET: &[Mode] = &[InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error];
    pub const SET: &[Mode] = &[Instantiated, InitializationMode, StepComplete];
    pub const FMU_STATE: &[Mode] =
        &[Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error];
    pub const DO_STEP: &[Mode] = &[StepComplete];
    pub const CANCEL_STEP: &[Mode] = &[];
    pub const GET_STATUS: &[Mode] = &[StepComplete, StepFailed, Terminated];
    pub const DIRECTIONAL: &[Mode] = &[InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error];
    pub const INPUT_DERIVATIVES: &[Mode] = &[Instantiated, InitializationMode, StepComplete];
    pub const OUTPUT_DERIVATIVES: &[Mode] = &[StepComplete, StepFailed, StepCanceled, Terminated, Error];
}

/// `fmi2Type`: the only one this FMU supports.
pub const FMI2_COSIMULATION: i32 = 1;

/// One message for the importer's logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    pub status: Status,
    /// One of [`LOG_CATEGORIES`].
    pub category: &'static str,
    pub message: String,
}

/// The values of every variable, by base type and value reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Values {
    pub reals: Vec<f64>,
    pub integers: Vec<i32>,
    pub booleans: Vec<bool>,
    pub strings: Vec<String>,
}

impl Values {
    /// The start values of the table; variables without a start value are zero, false or empty.
    pub fn start() -> Self {
        let t = table();
        let mut v = Values {
            reals: vec![0.0; t.count(Type::Real)],
            integers: vec![0; t.count(Type::Integer)],
            booleans: vec![false; t.count(Type::Boolean)],
            strings: vec![String::new(); t.count(Type::String)],
        };
        for var in &t.vars {
            let i = var.vr as usize;
            match &var.start {
                Start::None => {}
                Start::Real(x) => v.reals[i] = *x,
                Start::Integer(x) => v.integers[i] = *x,
                Start::Boolean(x) => v.booleans[i] = *x,
                Start::String(x) => v.strings[i] = x.clone(),
            }
        }
        v
    }
}

/// The part of an instance that the FMU state captures: everything needed to continue, but not the instance name,
/// logger, logging settings or resource location (FMI 2.0 §2.1.8).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Core {
    pub mode: Mode,
    pub values: Values,
    /// s.
    pub start_time: f64,
    /// s.
    pub stop_time: Option<f64>,
    /// The current communication point, s.
    pub time: f64,
    /// Control periods run since the start time.
    pub ticks: u64,
    /// Glove frames pushed so far (the next frame's sequence number).
    pub frames: u64,
    /// Whether the first `fmi2DoStep` after initialization has happened.
    pub stepped: bool,
    pub model: Option<Model>,
}

impl Core {
    pub(crate) fn new() -> Self {
        Core {
            mode: Instantiated,
            values: Values::start(),
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            ticks: 0,
            frames: 0,
            stepped: false,
            model: None,
        }
    }
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    name: String,
    resources: Option<PathBuf>,
    /// Enabled flag per entry of [`LOG_CATEGORIES`].
    enabled: [bool; 6],
    pending: Vec<LogRecord>,
    /// Keeps the strings returned by `fmi2GetString` alive until the next call.
    string_out: Vec<CString>,
    core: Core,
}

/// Why `fmi2Instantiate` refuses.
/// Why the parameters do not describe a model (a string parameter outside its set).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("glove.kind {got:?} is not one of {:?}", crate::variables::GLOVE_KINDS)]
    GloveKind { got: String },
    #[error("calibration.mode {got:?} is not one of {:?}", crate::variables::CALIBRATION_MODES)]
    CalibrationMode { got: String },
    #[error("clutch.anchor {got:?} is not one of [\"position\", \"pose\"]")]
    ClutchAnchor { got: String },
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstantiateError {
    #[error("instanceName must not be empty")]
    NoName,
    #[error("fmuGUID {got:?} does not match this FMU's GUID {expected:?}")]
    WrongGuid { got: String, expected: String },
    #[error("fmuType {0} is not supported: this FMU supports only co-simulation (fmi2CoSimulation = 1)")]
    WrongType(i32),
}

/// Tolerance of time comparisons relative to the larger of 1 s and the time itself.
const TIME_EPS: f64 = 1e-9;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= TIME_EPS * 1f64.max(a.abs()).max(b.abs())
}

impl Instance {
    /// `fmi2Instantiate`.
    pub fn new(
        name: &str,
        fmu_type: i32,
        guid: &str,
        resource_location: Option<&str>,
        logging_on: bool,
    ) -> Result<Self, InstantiateError> {
        if name.is_empty() {
            return Err(InstantiateError::NoName);
        }
        if fmu_type != FMI2_COSIMULATION {
            return Err(InstantiateError::WrongType(fmu_type));
        }
        if guid != description::guid() {
            return Err(InstantiateError::WrongGuid { got: guid.into(), expected: description::guid().into() });
        }
        let resources = resource_location.and_then(crate::uri::file_uri_to_path);
        let mut enabled = [true; 6];
        enabled[cat("logEvents")] = logging_on;
        enabled[cat("logAll")] = logging_on;
        let mut inst = Instance {
            name: name.into(),
            resources,
            enabled,
            pending: Vec::new(),
            string_out: Vec::new(),
            core: Core::new(),
        };
        let where_ = inst.resources.as_ref().map_or("no resources".to_string(), |p| format!("resources at {p:?}"));
        inst.log(Status::Ok, "logEvents", format!("instantiated {:?}, {where_}", inst.name));
        Ok(inst)
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The current state-machine state.
    pub fn mode(&self) -> Mode {
        self.core.mode
    }

    /// Whether messages of this category reach the logger.
    pub fn logging(&self, category: &str) -> bool {
        LOG_CATEGORIES.iter().position(|(c, _)| *c == category).is_some_and(|i| self.enabled[i])
    }

    /// Queues a message if its category is enabled.
    pub fn log(&mut self, status: Status, category: &'static str, message: impl Into<String>) {
        if self.logging(category) {
            self.pending.push(LogRecord { status, category, message: message.into() });
        }
    }

    /// Takes the queued messages.
    pub fn drain_log(&mut self) -> Vec<LogRecord> {
        std::mem::take(&mut self.pending)
    }

    /// Logs an error and moves the instance into the error state.
    pub fn error(&mut self, message: impl Into<String>) -> Status {
        self.log(Status::Error, "logStatusError", message);
        self.core.mode = Error;
        Status::Error
    }

    /// Logs a discarded input.
    fn discard(&mut self, message: impl Into<String>) -> Status {
        self.log(Status::Discard, "logStatusDiscard", message);
        Status::Discard
    }

    fn check(&mut self, func: &str, allowed: &[Mode]) -> Result<(), Status> {
        if allowed.contains(&self.core.mode) {
            Ok(())
        } else {
            Err(self.error(format!("{func}: illegal call sequence: not allowed in state {:?}", self.core.mode)))
        }
    }

    /// `fmi2SetDebugLogging`: `categories` empty means all categories.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        if categories.is_empty() {
            self.enabled = [on; 6];
            return Status::Ok;
        }
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(name, _)| name == c) {
                Some(i) => self.enabled[i] = on,
                None => return self.error(format!("fmi2SetDebugLogging: unknown log category {c:?}")),
            }
        }
        Status::Ok
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Status {
        if let Err(s) = self.check("fmi2SetupExperiment", allowed::SETUP_EXPERIMENT) {
            return s;
        }
        if !start_time.is_finite() {
            return self.error(format!("fmi2SetupExperiment: startTime {start_time} is not finite"));
        }
        if let Some(stop) = stop_time
            && !(stop.is_finite() && stop >= start_time)
        {
            return self.error(format!("fmi2SetupExperiment: stopTime {stop} is not a finite time >= startTime"));
        }
        self.core.start_time = start_time;
        self.core.stop_time = stop_time;
        self.core.time = start_time;
        Status::Ok
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check("fmi2EnterInitializationMode", allowed::ENTER_INIT) {
            return s;
        }
        self.core.mode = InitializationMode;
        self.core.model = None;
        Status::Ok
    }

    /// `fmi2ExitInitializationMode`: builds the model from the parameters.
    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check("fmi2ExitInitializationMode", allowed::EXIT_INIT) {
            return s;
        }
        if let Err(s) = self.ensure_model() {
            return s;
        }
        self.core.mode = StepComplete;
        self.core.time = self.core.start_time;
        self.core.ticks = 0;
        self.core.frames = 0;
        self.core.stepped = false;
        self.log(Status::Ok, "logEvents", format!("initialized at t = {} s", self.core.start_time));
        Status::Ok
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.check("fmi2Terminate", allowed::TERMINATE) {
            return s;
        }
        self.core.mode = Terminated;
        Status::Ok
    }

    /// `fmi2Reset`: back to Instantiated with the start values.
    pub fn reset(&mut self) -> Status {
        if let Err(s) = self.check("fmi2Reset", allowed::RESET) {
            return s;
        }
        self.core = Core::new();
        self.log(Status::Ok, "logEvents", "reset");
        Status::Ok
    }

    /// Builds the model from the current parameters, when it is not built yet, and copies its outputs into the
    /// output variables.
    fn ensure_model(&mut self) -> Result<(), Status> {
        if self.core.model.is_some() {
            return Ok(());
        }
        let params = self.params().map_err(|e| self.error(e.to_string()))?;
        let model = Model::new(&params).map_err(|e| self.error(format!("cannot build the model: {e}")))?;
        let outputs = model.outputs().clone();
        self.core.model = Some(model);
        self.write_outputs(&outputs);
        self.write_clutch_state();
        Ok(())
    }

    fn params(&self) -> Result<ModelParams, ParamError> {
        let l = &table().layout;
        let v = &self.core.values;
        let r = |vr: u32| v.reals[vr as usize];
        let s = |vr: u32| v.strings[vr as usize].clone();
        let kind = s(l.glove_kind);
        let glove_kind = GloveKind::parse(&kind).ok_or_else(|| ParamError::GloveKind { got: kind.clone() })?;
        let mode = s(l.calibration_mode);
        let calibration = match mode.as_str() {
            "fit" => CalibrationChoice::Fit { duration_s: r(l.calibration_fit_duration) },
            "nominal" => CalibrationChoice::Nominal,
            "body" => CalibrationChoice::Body { duration_s: r(l.calibration_fit_duration) },
            "explicit" => CalibrationChoice::Explicit(CalibrationParams {
                eyes_rotation: l.calibration_eyes_rotation.map(r),
                robot_shoulder: l.calibration_robot_shoulder.map(r),
                scale: r(l.calibration_scale),
                hand_to_tool: l.calibration_hand_to_tool.map(r),
            }),
            _ => {
                return Err(ParamError::CalibrationMode { got: mode });
            }
        };
        Ok(ModelParams {
            robot: s(l.robot),
            glove_kind,
            operator_hand_length: r(l.operator_hand_length),
            operator_hand_file: s(l.operator_hand_file),
            robot_hand_file: s(l.robot_hand_file),
            calibration,
            calibration_file: s(l.calibration_file),
            operator_shoulder: l.calibration_operator_shoulder.map(r),
            operator_arm_length: r(l.calibration_operator_arm_length),
            bend: v.booleans[l.bend_calibrated as usize].then(|| {
                std::array::from_fn(|f| BendFinger {
                    centre: r(l.bend_centre[f]),
                    half_span: r(l.bend_half_span[f]),
                    phi: l.bend_phi[f].map(r),
                })
            }),
            velocity_scale: r(l.velocity_scale),
            acceleration_scale: r(l.acceleration_scale),
            control_period: r(l.control_period),
            input_period: r(l.input_period),
            stale_timeout: r(l.stale_timeout),
            start_time: self.core.start_time,
            resources: self.resources.clone(),
            safety_scene: s(l.safety_scene),
            safety_margin: r(l.safety_margin),
            clutch: self.clutch_config()?,
        })
    }

    /// The clutch's parameters: `clutch.anchor` and `clutch.fist_hold`.
    fn clutch_config(&self) -> Result<ClutchConfig, ParamError> {
        let l = &table().layout;
        let v = &self.core.values;
        let anchor = match v.strings[l.clutch_anchor as usize].as_str() {
            "position" => AnchorMode::Position,
            "pose" => AnchorMode::Pose,
            other => return Err(ParamError::ClutchAnchor { got: other.to_owned() }),
        };
        let hold_s = v.reals[l.clutch_fist_hold as usize];
        let gesture = (hold_s > 0.0).then(|| FistGesture { hold_s, ..FistGesture::default() });
        Ok(ClutchConfig { anchor, gesture })
    }

    /// The clutch inputs of this step, in order: the stop (or else its reset), then the engage flag.
    fn clutch_inputs(&self) -> Vec<ClutchInput> {
        let l = &table().layout;
        let b = |vr: u32| self.core.values.booleans[vr as usize];
        let mut inputs = Vec::with_capacity(2);
        if b(l.stop) {
            inputs.push(ClutchInput::Stop);
        } else if b(l.stop_reset) {
            inputs.push(ClutchInput::Reset);
        }
        inputs.push(ClutchInput::Engage(b(l.clutch_engaged)));
        inputs
    }

    fn write_outputs(&mut self, o: &Outputs) {
        let l = &table().layout;
        let v = &mut self.core.values;
        for j in 0..l.arm_q.len() {
            v.reals[l.arm_q[j] as usize] = o.arm_q[j];
            v.reals[l.arm_qd[j] as usize] = o.arm_qd[j];
        }
        for f in 0..N_FINGERS {
            for p in 0..N_PHALANGES {
                v.reals[l.finger_q[f][p] as usize] = o.finger_q[f][p];
                v.reals[l.finger_qd[f][p] as usize] = o.finger_qd[f][p];
            }
            v.reals[l.phi[f] as usize] = o.phi[f];
        }
        v.integers[l.status as usize] = o.status;
        v.booleans[l.reachable as usize] = o.reachable;
        v.reals[l.position_residual as usize] = o.position_residual;
        v.reals[l.rotation_residual as usize] = o.rotation_residual;
        v.integers[l.rejected as usize] = o.rejected;
        v.reals[l.min_distance as usize] = o.min_distance;
        for j in 0..l.arm_box_min.len() {
            v.reals[l.arm_box_min[j] as usize] = o.box_min[j];
            v.reals[l.arm_box_max[j] as usize] = o.box_max[j];
        }
        v.reals[l.other_arm_distance as usize] = o.other_arm_distance;
    }

    /// The other arm's `other_arm.q`, `q_min` and `q_max` when `other_arm.connected`, else `None` (at rest).
    fn other_arm_inputs(&self) -> Option<[Vec<f64>; 3]> {
        let l = &table().layout;
        let v = &self.core.values;
        let read = |vrs: &[u32]| vrs.iter().map(|&vr| v.reals[vr as usize]).collect::<Vec<f64>>();
        v.booleans[l.other_arm_connected as usize]
            .then(|| [read(&l.other_arm_q), read(&l.other_arm_q_min), read(&l.other_arm_q_max)])
    }

    fn write_clutch_state(&mut self) {
        if let Some(m) = &self.core.model {
            let state = i32::from(m.clutch_state().code());
            self.core.values.integers[table().layout.clutch_state as usize] = state;
        }
    }

    /// Checks a Get call: the state, then the value references; returns the table entries.
    fn check_get(&mut self, func: &str, ty: Type, vrs: &[u32]) -> Result<(), Status> {
        self.check(func, allowed::GET)?;
        for &vr in vrs {
            if table().get(ty, vr).is_none() {
                return Err(self.error(format!("{func}: unknown value reference {vr}")));
            }
        }
        if self.core.mode == InitializationMode {
            self.ensure_model()?;
        }
        Ok(())
    }

    /// Whether `var` may be set in the current state (FMI 2.0 §4.2.4, plus inputs in Instantiated as fmpy and
    /// the Reference FMUs do).
    fn settable(&self, var: &Variable) -> bool {
        let input = var.causality == Causality::Input;
        match self.core.mode {
            Instantiated => input || var.initial == Some(Initial::Exact),
            InitializationMode => input || var.initial == Some(Initial::Exact),
            StepComplete => input || (var.causality == Causality::Parameter && var.variability == Variability::Tunable),
            _ => false,
        }
    }

    /// Checks a Set call's state and value references; returns the variables.
    fn check_set(&mut self, func: &str, ty: Type, vrs: &[u32]) -> Result<Vec<&'static Variable>, Status> {
        self.check(func, allowed::SET)?;
        let mut vars = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            let Some(var) = table().get(ty, vr) else {
                return Err(self.error(format!("{func}: unknown value reference {vr}")));
            };
            if !self.settable(var) {
                return Err(self.error(format!(
                    "{func}: variable {:?} ({:?}, {:?}) cannot be set in state {:?}",
                    var.name, var.causality, var.variability, self.core.mode
                )));
            }
            vars.push(var);
        }
        Ok(vars)
    }

    /// Parameters changed: the model is rebuilt when next needed.
    fn parameter_changed(&mut self, var: &Variable) {
        if var.causality == Causality::Parameter {
            self.core.model = None;
        }
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        if let Err(s) = self.check_get("fmi2GetReal", Type::Real, vrs) {
            return s;
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = if vr == table().layout.time { self.core.time } else { self.core.values.reals[vr as usize] };
        }
        Status::Ok
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        if let Err(s) = self.check_get("fmi2GetInteger", Type::Integer, vrs) {
            return s;
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.core.values.integers[vr as usize];
        }
        Status::Ok
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        if let Err(s) = self.check_get("fmi2GetBoolean", Type::Boolean, vrs) {
            return s;
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.core.values.booleans[vr as usize];
        }
        Status::Ok
    }

    /// `fmi2GetString`: the pointers stay valid until the next call on this instance.
    pub fn get_string(&mut self, vrs: &[u32], out: &mut [*const c_char]) -> Status {
        if let Err(s) = self.check_get("fmi2GetString", Type::String, vrs) {
            return s;
        }
        self.string_out.clear();
        for &vr in vrs {
            // Strings cannot contain NUL: the setter rejects them.
            let s = CString::new(self.core.values.strings[vr as usize].clone()).unwrap_or_default();
            self.string_out.push(s);
        }
        for (o, s) in out.iter_mut().zip(&self.string_out) {
            *o = s.as_ptr();
        }
        Status::Ok
    }

    /// Checks a value against the variable's range. Inputs out of range are discarded, parameters are errors.
    fn check_value(&mut self, func: &str, var: &Variable, x: f64) -> Result<(), Status> {
        let (min, max) = var.range();
        let ok = x.is_finite() && min.is_none_or(|m| x >= m) && max.is_none_or(|m| x <= m);
        if ok {
            return Ok(());
        }
        let range = format!("[{}, {}]", min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
        if var.causality == Causality::Input {
            Err(self.discard(format!(
                "{func}: input {:?} = {x} is not finite or outside {range}; the previous value {} is kept",
                var.name,
                self.current_as_f64(var)
            )))
        } else {
            Err(self.error(format!("{func}: parameter {:?} = {x} is not finite or outside {range}", var.name)))
        }
    }

    fn current_as_f64(&self, var: &Variable) -> f64 {
        match var.ty {
            Type::Real => self.core.values.reals[var.vr as usize],
            Type::Integer => self.core.values.integers[var.vr as usize] as f64,
            _ => f64::NAN,
        }
    }

    /// `fmi2SetReal`. A non-finite or out-of-range input is not taken and gives `Discard`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        let vars = match self.check_set("fmi2SetReal", Type::Real, vrs) {
            Ok(v) => v,
            Err(s) => return s,
        };
        let mut status = Status::Ok;
        for (var, &x) in vars.into_iter().zip(values) {
            match self.check_value("fmi2SetReal", var, x) {
                Ok(()) => {
                    self.core.values.reals[var.vr as usize] = x;
                    self.parameter_changed(var);
                }
                Err(Status::Discard) => status = Status::Discard,
                Err(s) => return s,
            }
        }
        status
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        let vars = match self.check_set("fmi2SetInteger", Type::Integer, vrs) {
            Ok(v) => v,
            Err(s) => return s,
        };
        let mut status = Status::Ok;
        for (var, &x) in vars.into_iter().zip(values) {
            match self.check_value("fmi2SetInteger", var, x as f64) {
                Ok(()) => {
                    self.core.values.integers[var.vr as usize] = x;
                    self.parameter_changed(var);
                }
                Err(Status::Discard) => status = Status::Discard,
                Err(s) => return s,
            }
        }
        status
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        let vars = match self.check_set("fmi2SetBoolean", Type::Boolean, vrs) {
            Ok(v) => v,
            Err(s) => return s,
        };
        for (var, &x) in vars.into_iter().zip(values) {
            self.core.values.booleans[var.vr as usize] = x;
            self.parameter_changed(var);
        }
        Status::Ok
    }

    /// `fmi2SetString`. `None` stands for a NULL string pointer, which is an error.
    pub fn set_string(&mut self, vrs: &[u32], values: &[Option<&str>]) -> Status {
        let vars = match self.check_set("fmi2SetString", Type::String, vrs) {
            Ok(v) => v,
            Err(s) => return s,
        };
        let l = &table().layout;
        for (var, x) in vars.into_iter().zip(values) {
            let Some(x) = x else {
                return self.error(format!("fmi2SetString: the value for {:?} is NULL", var.name));
            };
            if var.vr == l.glove_kind && GloveKind::parse(x).is_none() {
                return self.error(format!(
                    "fmi2SetString: glove.kind {x:?} is not one of {:?}",
                    crate::variables::GLOVE_KINDS
                ));
            }
            if var.vr == l.calibration_mode && !crate::variables::CALIBRATION_MODES.contains(x) {
                return self.error(format!(
                    "fmi2SetString: calibration.mode {x:?} is not one of {:?}",
                    crate::variables::CALIBRATION_MODES
                ));
            }
            self.core.values.strings[var.vr as usize] = (*x).to_string();
            self.parameter_changed(var);
        }
        Status::Ok
    }

    /// The glove frame and tracker pose that the current inputs describe, at time `t`.
    fn input_frame(&self, t: f64, seq: u64, kind: GloveKind) -> (GloveFrame, TrackerPose) {
        let l: &Layout = &table().layout;
        let v = &self.core.values;
        let r = |vr: u32| v.reals[vr as usize];
        let data = match kind {
            GloveKind::Inertial => {
                let imu = |k: usize| {
                    let vrs = &l.imu[k];
                    v.booleans[vrs.valid as usize].then(|| ImuSample {
                        gyr: vrs.gyr.map(r),
                        acc: vrs.acc.map(r),
                        mag: vrs.mag.map(r),
                    })
                };
                GloveData::Inertial {
                    hand: imu(0),
                    phalanges: std::array::from_fn(|f| std::array::from_fn(|p| imu(1 + f * N_PHALANGES + p))),
                }
            }
            GloveKind::Bend => GloveData::Bend { readings: l.bend.map(|vr| v.integers[vr as usize]) },
            GloveKind::Fingertips => GloveData::Fingertips { tips: l.tip.map(|tip| tip.map(r)) },
        };
        let glove = GloveFrame { seq, t, data };
        let pose =
            TrackerPose { seq, t, position: l.tracker_position.map(r), orientation: l.tracker_orientation.map(r) };
        (glove, pose)
    }

    /// `fmi2DoStep`: hands the current inputs to the model as one glove frame and one tracker pose stamped
    /// `current_time`, then runs every control period `start + k * period` that falls in
    /// `(current_time, current_time + step]`.
    pub fn do_step(&mut self, current_time: f64, step: f64) -> Status {
        if let Err(s) = self.check("fmi2DoStep", allowed::DO_STEP) {
            return s;
        }
        if !(step.is_finite() && step > 0.0) {
            return self.error(format!("fmi2DoStep: communicationStepSize {step} must be finite and > 0"));
        }
        if !current_time.is_finite() || !close(current_time, self.core.time) {
            return self.error(format!(
                "fmi2DoStep: currentCommunicationPoint {current_time} s is not the current time {} s",
                self.core.time
            ));
        }
        let end = current_time + step;
        if let Some(stop) = self.core.stop_time
            && end > stop
            && !close(end, stop)
        {
            return self.error(format!("fmi2DoStep: the step to {end} s would pass stopTime {stop} s"));
        }
        let kind = match self.params() {
            Ok(p) => p.glove_kind,
            Err(e) => return self.error(e.to_string()),
        };
        let (glove, pose) = self.input_frame(current_time, self.core.frames, kind);
        self.core.frames += 1;
        let period = self.core.values.reals[table().layout.control_period as usize];
        let start = self.core.start_time;
        let inputs = self.clutch_inputs();
        let other = self.other_arm_inputs();
        let Some(model) = self.core.model.as_mut() else {
            return self.error("fmi2DoStep: the model is not built");
        };
        // The other arm of a two-arm body where its instance says it is until the next communication point.
        let mut other_warning = None;
        if model.has_other_arm() && !model.set_other_arm(other.as_ref().map(|[q, lo, hi]| [&q[..], &lo[..], &hi[..]])) {
            other_warning = Some(
                "other_arm.q, q_min, q_max: a value is not finite; the arm keeps clear of the other arm's whole \
                 reach"
                    .to_owned(),
            );
        }
        let mut clutch_events = Vec::new();
        for input in inputs {
            let before = model.clutch_state();
            model.clutch(input);
            if model.clutch_state() != before {
                clutch_events.push(format!("clutch {} ({input:?})", model.clutch_state().as_str()));
            }
        }
        let mut pushed = model.push(&glove, &pose);
        pushed.warnings.extend(other_warning);
        clutch_events.append(&mut pushed.events);
        pushed.events = clutch_events;
        // A tick at exactly the end of the step belongs to this step; the tolerance is far below one period.
        let mut outputs = None;
        while start + (self.core.ticks + 1) as f64 * period <= end + 1e-6 * period {
            outputs = Some(model.step().clone());
            self.core.ticks += 1;
        }
        if let Some(o) = outputs {
            self.write_outputs(&o);
        }
        self.write_clutch_state();
        self.core.time = end;
        self.core.stepped = true;
        for event in pushed.events {
            self.log(Status::Ok, "logEvents", format!("fmi2DoStep at t = {current_time} s: {event}"));
        }
        if pushed.warnings.is_empty() {
            Status::Ok
        } else {
            let msg = format!("fmi2DoStep at t = {current_time} s: {}", pushed.warnings.join("; "));
            self.log(Status::Warning, "logStatusWarning", msg);
            Status::Warning
        }
    }

    /// `fmi2CancelStep`: never allowed, since `fmi2DoStep` never returns `fmi2Pending`.
    pub fn cancel_step(&mut self) -> Status {
        match self.check("fmi2CancelStep", allowed::CANCEL_STEP) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    /// The `fmi2Get*Status` functions. `kind` is `fmi2StatusKind`: 0 DoStepStatus, 1 PendingStatus,
    /// 2 LastSuccessfulTime, 3 Terminated.
    pub fn get_real_status(&mut self, kind: i32, out: &mut f64) -> Status {
        if let Err(s) = self.check("fmi2GetRealStatus", allowed::GET_STATUS) {
            return s;
        }
        if kind == 2 {
            *out = self.core.time;
            Status::Ok
        } else {
            self.discard(format!("fmi2GetRealStatus: status kind {kind} has no Real value"))
        }
    }

    /// `fmi2GetBooleanStatus`: `fmi2Terminated` is always false (the FMU never asks to stop).
    pub fn get_boolean_status(&mut self, kind: i32, out: &mut bool) -> Status {
        if let Err(s) = self.check("fmi2GetBooleanStatus", allowed::GET_STATUS) {
            return s;
        }
        if kind == 3 {
            *out = false;
            Status::Ok
        } else {
            self.discard(format!("fmi2GetBooleanStatus: status kind {kind} has no Boolean value"))
        }
    }

    /// `fmi2GetStatus`, `fmi2GetIntegerStatus`, `fmi2GetStringStatus`: nothing is ever pending, so no kind has a
    /// value.
    pub fn get_other_status(&mut self, func: &str, kind: i32) -> Status {
        if let Err(s) = self.check(func, allowed::GET_STATUS) {
            return s;
        }
        self.discard(format!("{func}: status kind {kind} is not available: fmi2DoStep never returns fmi2Pending"))
    }

    /// The functions of capabilities the FMU does not have: logged, `fmi2Error`.
    pub fn unsupported(&mut self, func: &str, why: &str) -> Status {
        let allowed = match func {
            "fmi2GetDirectionalDerivative" => allowed::DIRECTIONAL,
            "fmi2SetRealInputDerivatives" => allowed::INPUT_DERIVATIVES,
            _ => allowed::OUTPUT_DERIVATIVES,
        };
        if let Err(s) = self.check(func, allowed) {
            return s;
        }
        self.error(format!("{func}: not supported: {why}"))
    }

    /// `fmi2GetFMUstate` and `fmi2SerializeFMUstate`: the state as self-contained bytes.
    pub fn get_state(&mut self, func: &str) -> Result<Vec<u8>, Status> {
        self.check(func, allowed::FMU_STATE)?;
        state::encode(&self.core, description::guid()).map_err(|e| self.error(format!("{func}: {e}")))
    }

    /// Checks that the bytes are a state of this FMU (`fmi2DeSerializeFMUstate`).
    pub fn check_state(&mut self, func: &str, bytes: &[u8]) -> Status {
        if let Err(s) = self.check(func, allowed::FMU_STATE) {
            return s;
        }
        match state::decode(bytes, description::guid()) {
            Ok(_) => Status::Ok,
            Err(e) => self.error(format!("{func}: {e}")),
        }
    }

    /// Checks the state machine for the FMU state functions that touch no state.
    pub fn check_state_call(&mut self, func: &str) -> Status {
        match self.check(func, allowed::FMU_STATE) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    /// `fmi2SetFMUstate`: restores everything the state holds, including the state-machine state and time.
    pub fn set_state(&mut self, bytes: &[u8]) -> Status {
        if let Err(s) = self.check("fmi2SetFMUstate", allowed::FMU_STATE) {
            return s;
        }
        match state::decode(bytes, description::guid()) {
            Ok(decoded) => {
                self.core = decoded.core;
                let from = match decoded.other_build {
                    Some(g) => format!(" (written by another build of this FMU, GUID {g}; variables matched by name)"),
                    None => String::new(),
                };
                let msg = format!("state restored: {:?} at t = {} s{from}", self.core.mode, self.core.time);
                self.log(Status::Ok, "logEvents", msg);
                Status::Ok
            }
            Err(e) => self.error(format!("fmi2SetFMUstate: {e}")),
        }
    }
}

fn cat(name: &str) -> usize {
    LOG_CATEGORIES.iter().position(|(c, _)| *c == name).expect("a known category")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fingertip_instance() -> Instance {
        let mut inst = Instance::new("clutch", FMI2_COSIMULATION, description::guid(), None, false).unwrap();
        assert_eq!(inst.setup_experiment(0.0, None), Status::Ok);
        let l = &table().layout;
        assert_eq!(
            inst.set_string(&[l.glove_kind, l.calibration_mode], &[Some("fingertips"), Some("nominal")]),
            Status::Ok
        );
        assert_eq!(inst.enter_initialization_mode(), Status::Ok);
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        inst
    }

    /// Steps 10 ms each from step `k0`, the hand moving along the operator's y at 0.2 m/s; returns the arm's
    /// positions and the clutch state after each step.
    fn run(inst: &mut Instance, k0: usize, n: usize) -> Vec<([f64; 7], i32)> {
        let l = &table().layout;
        (k0..k0 + n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let p = [0.35, -0.15 + 0.2 * t, -0.3];
                assert!(inst.set_real(&l.tracker_position, &p) <= Status::Warning);
                assert!(inst.do_step(t, 0.01) <= Status::Warning, "{:?}", inst.drain_log());
                let mut q = [0.0; 7];
                inst.get_real(&l.arm_q, &mut q);
                let mut state = [0];
                inst.get_integer(&[l.clutch_state], &mut state);
                (q, state[0])
            })
            .collect()
    }

    fn spread(rows: &[([f64; 7], i32)]) -> f64 {
        rows.iter().flat_map(|(q, _)| q.iter().zip(&rows[0].0).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max)
    }

    #[test]
    fn the_clutch_and_stop_inputs_hold_the_arm_and_say_so() {
        let l = &table().layout;
        let mut inst = fingertip_instance();
        let moving = run(&mut inst, 0, 100);
        assert!(moving.iter().all(|(_, s)| *s == 0));
        assert!(spread(&moving[50..]) > 1e-3, "tracking");
        // Disengaged: the arm stops within 0.5 s and holds while the hand moves on.
        inst.set_boolean(&[l.clutch_engaged], &[false]);
        let held = run(&mut inst, 100, 100);
        assert!(held.iter().all(|(_, s)| *s == 1));
        assert!(spread(&held[50..]) < 1e-12, "{}", spread(&held[50..]));
        // Engaged (the hand 20 cm away from where it was): continues from where it stands; in 200 ms the tool
        // moves no more than the mapped hand does (4 cm at the calibration's scale), plus 1 mm.
        inst.set_boolean(&[l.clutch_engaged], &[true]);
        let resumed = run(&mut inst, 200, 20);
        assert!(resumed.iter().all(|(_, s)| *s == 0));
        let model = inst.core.model.as_ref().unwrap();
        let tool = |q: &[f64; 7]| model.pipeline().config().robot.arm.fk(q).translation.vector;
        let moved = (tool(&resumed[19].0) - tool(&held[99].0)).norm();
        let hand = model.pipeline().calibration().scale * 0.2 * 0.2;
        assert!(moved <= hand + 1e-3, "the tool moved {moved} m, the mapped hand {hand} m");
        // The stop latches: setting it back to false or engaging does not release it; stop_reset does.
        inst.set_boolean(&[l.stop], &[true]);
        let stopped = run(&mut inst, 220, 50);
        inst.set_boolean(&[l.stop], &[false]);
        let still = run(&mut inst, 270, 50);
        assert!(stopped.iter().chain(&still).all(|(_, s)| *s == 2));
        assert!(spread(&still) < 1e-12);
        inst.set_boolean(&[l.clutch_engaged, l.stop_reset], &[false, true]);
        let released = run(&mut inst, 320, 5);
        assert!(released.iter().all(|(_, s)| *s == 1), "{released:?}");
    }
}
