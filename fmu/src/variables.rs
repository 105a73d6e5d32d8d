//! The variable table: the one source of truth for every FMI variable of the FMU.
//!
//! [`table()`] lists every variable once, with its name, value reference, type, causality, variability, initial,
//! start value, declared type (unit, display unit, range) and description. The getters and setters of
//! [`crate::instance::Instance`] index it, [`crate::description`] renders `modelDescription.xml` from it and
//! [`crate::docs`] renders `documentation/index.html` from it. [`Layout`] records where each quantity of the model
//! lives, so the model adapter never spells a value reference.
//!
//! Value references are per base type (FMI 2.0 §2.2.7): Real variable `vr` is stored at `reals[vr]`, Integer
//! variable `vr` at `integers[vr]`, and so on.

use std::sync::LazyLock;

use teleglove_core::frame::{FINGER_NAMES, N_FINGERS, N_IMUS, N_PHALANGES};

/// Number of arm joints every robot of this FMU has (the paper's 7-DOF arm: shoulder 3, elbow 1, wrist 3).
pub const N_ARM: usize = 7;
/// Number of finger joints of the robot hand: five fingers, three flexion joints each.
pub const N_FINGER_JOINTS: usize = N_FINGERS * N_PHALANGES;
/// Number of coefficients of a bend polynomial parameter (degrees up to `teleglove_core::bend::MAX_DEGREE`).
pub const N_BEND_COEFFS: usize = teleglove_core::bend::MAX_DEGREE + 1;

/// The phalanx names of a long finger, proximal first.
pub const PHALANX_NAMES: [&str; N_PHALANGES] = ["proximal", "middle", "distal"];
/// The thumb's segment names (the glove's IMUs sit on the metacarpal, proximal and distal segments).
pub const THUMB_SEGMENT_NAMES: [&str; N_PHALANGES] = ["metacarpal", "proximal", "distal"];

/// The FMI base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Real,
    Integer,
    Boolean,
    String,
}

/// FMI 2.0 causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
    Independent,
}

/// FMI 2.0 variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 initial attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Calculated,
}

/// A start value.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    None,
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// A unit of the `UnitDefinitions` section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    /// Exponents of the SI base units kg, m, s, A, rad.
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub rad: i32,
    /// `BaseUnit_value = factor * Unit_value`.
    pub factor: f64,
    /// A display unit: name and factor (`display = factor * value`).
    pub display: Option<(&'static str, f64)>,
}

const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// Every unit the FMU uses.
pub const UNITS: &[Unit] = &[
    Unit { name: "rad", kg: 0, m: 0, s: 0, a: 0, rad: 1, factor: 1.0, display: Some(("deg", DEG_PER_RAD)) },
    Unit { name: "rad/s", kg: 0, m: 0, s: -1, a: 0, rad: 1, factor: 1.0, display: Some(("deg/s", DEG_PER_RAD)) },
    Unit { name: "m", kg: 0, m: 1, s: 0, a: 0, rad: 0, factor: 1.0, display: Some(("mm", 1000.0)) },
    Unit { name: "s", kg: 0, m: 0, s: 1, a: 0, rad: 0, factor: 1.0, display: Some(("ms", 1000.0)) },
    Unit { name: "m/s2", kg: 0, m: 1, s: -2, a: 0, rad: 0, factor: 1.0, display: None },
    // Tesla is kg s^-2 A^-1; the IMU reports µT.
    Unit { name: "uT", kg: 1, m: 0, s: -2, a: -1, rad: 0, factor: 1e-6, display: None },
    Unit { name: "1", kg: 0, m: 0, s: 0, a: 0, rad: 0, factor: 1.0, display: None },
];

/// A declared type of the `TypeDefinitions` section: quantity, unit and the valid range of its variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeclaredType {
    pub name: &'static str,
    pub base: Type,
    pub quantity: Option<&'static str>,
    pub unit: Option<&'static str>,
    pub display_unit: Option<&'static str>,
    /// Inclusive range; values outside are rejected by the setters.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

const fn real(
    name: &'static str,
    quantity: &'static str,
    unit: &'static str,
    display: Option<&'static str>,
    min: Option<f64>,
    max: Option<f64>,
) -> DeclaredType {
    DeclaredType { name, base: Type::Real, quantity: Some(quantity), unit: Some(unit), display_unit: display, min, max }
}

/// Every declared type the FMU uses.
pub mod types {
    use super::{DeclaredType, Type, real};

    pub const ANGLE: DeclaredType = real("Angle", "Angle", "rad", Some("deg"), None, None);
    pub const ANGULAR_VELOCITY: DeclaredType =
        real("AngularVelocity", "AngularVelocity", "rad/s", Some("deg/s"), None, None);
    pub const LENGTH: DeclaredType = real("Length", "Length", "m", Some("mm"), None, None);
    pub const ACCELERATION: DeclaredType = real("Acceleration", "Acceleration", "m/s2", None, None, None);
    pub const MAGNETIC_FIELD: DeclaredType = real("MagneticField", "MagneticFluxDensity", "uT", None, None, None);
    pub const QUATERNION: DeclaredType = real("QuaternionComponent", "Dimensionless", "1", None, Some(-1.0), Some(1.0));
    pub const HAND_LENGTH: DeclaredType = real("HandLength", "Length", "m", Some("mm"), Some(0.1), Some(0.3));
    pub const CONTROL_PERIOD: DeclaredType = real("ControlPeriod", "Time", "s", Some("ms"), Some(1e-4), Some(0.1));
    pub const SCALE: DeclaredType = real("Scale", "Dimensionless", "1", None, Some(0.1), Some(10.0));
    pub const LIMIT_FRACTION: DeclaredType = real("LimitFraction", "Dimensionless", "1", None, Some(0.01), Some(1.0));
    pub const TIME: DeclaredType = real("Time", "Time", "s", None, None, None);
    pub const INPUT_PERIOD: DeclaredType = real("InputPeriod", "Time", "s", Some("ms"), Some(1e-4), Some(10.0));
    pub const CALIBRATION_DURATION: DeclaredType =
        real("CalibrationDuration", "Time", "s", Some("ms"), Some(0.0), Some(10.0));
    pub const ARM_LENGTH: DeclaredType = real("ArmLength", "Length", "m", Some("mm"), Some(0.2), Some(1.5));
    /// A (fractional) ADC reading or distance of readings of the bend glove, counts.
    pub const ADC_COUNTS: DeclaredType = DeclaredType {
        name: "AdcCounts",
        base: Type::Real,
        quantity: None,
        unit: None,
        display_unit: None,
        min: Some(0.0),
        max: Some(1023.0),
    };
    pub const ADC_READING: DeclaredType = DeclaredType {
        name: "AdcReading",
        base: Type::Integer,
        quantity: None,
        unit: None,
        display_unit: None,
        min: Some(0.0),
        max: Some(1023.0),
    };

    /// All of them, in the order of the `TypeDefinitions` section.
    pub const ALL: &[DeclaredType] = &[
        ANGLE,
        ANGULAR_VELOCITY,
        LENGTH,
        ACCELERATION,
        MAGNETIC_FIELD,
        QUATERNION,
        HAND_LENGTH,
        CONTROL_PERIOD,
        SCALE,
        LIMIT_FRACTION,
        TIME,
        INPUT_PERIOD,
        CALIBRATION_DURATION,
        ARM_LENGTH,
        ADC_COUNTS,
        ADC_READING,
    ];
}

/// One FMI scalar variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Structured name (`variableNamingConvention="structured"`).
    pub name: String,
    /// Value reference, unique per base type.
    pub vr: u32,
    pub ty: Type,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` where FMI forbids the attribute (inputs, the independent variable).
    pub initial: Option<Initial>,
    pub start: Start,
    pub declared_type: Option<DeclaredType>,
    pub description: String,
}

impl Variable {
    /// The inclusive range a value must lie in (from the declared type).
    pub fn range(&self) -> (Option<f64>, Option<f64>) {
        self.declared_type.map_or((None, None), |t| (t.min, t.max))
    }

    /// The unit's name, if any.
    pub fn unit(&self) -> Option<&'static str> {
        self.declared_type.and_then(|t| t.unit)
    }
}

/// The value references of the inputs of one IMU.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ImuVrs {
    /// Real: angular rate, rad/s.
    pub gyr: [u32; 3],
    /// Real: specific force, m/s².
    pub acc: [u32; 3],
    /// Real: magnetic field, µT.
    pub mag: [u32; 3],
    /// Boolean: whether the sample is present in this frame.
    pub valid: u32,
}

/// Where each quantity of the model lives: value references by base type.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Layout {
    /// Real: the independent variable.
    pub time: u32,
    // Inputs.
    /// The hand IMU first, then `phalanges[finger][phalanx]` in finger-major order.
    pub imu: Vec<ImuVrs>,
    /// Integer: bend readings per finger.
    pub bend: [u32; N_FINGERS],
    /// Real: fingertip positions per finger in the hand frame, m.
    pub tip: [[u32; 3]; N_FINGERS],
    /// Real: hand position in the operator frame, m.
    pub tracker_position: [u32; 3],
    /// Real: hand orientation in the operator frame, quaternion `[w, x, y, z]`.
    pub tracker_orientation: [u32; 4],
    // Parameters.
    /// String: robot preset or file name.
    pub robot: u32,
    /// String: glove kind.
    pub glove_kind: u32,
    /// Real: operator hand length, m.
    pub operator_hand_length: u32,
    /// String: operator hand file name.
    pub operator_hand_file: u32,
    /// String: robot hand file name.
    pub robot_hand_file: u32,
    /// String: how the calibration is found: `fit`, `nominal`, `explicit` or `body` ([`CALIBRATION_MODES`]).
    pub calibration_mode: u32,
    /// String: a saved operator calibration (`teleglove calibrate`): a path (relative: in the resources), a
    /// `file:` URI, or the file's JSON itself; empty: `calibration_mode` decides.
    pub calibration_file: u32,
    /// Real: how long the operator holds still at the start for `fit`, s.
    pub calibration_fit_duration: u32,
    /// Real: the operator's arm length, shoulder to palm centre outstretched, m (for `fit` and `nominal`).
    pub calibration_operator_arm_length: u32,
    /// Real: rotation from the operator frame to the robot base, quaternion `[w, x, y, z]`.
    pub calibration_eyes_rotation: [u32; 4],
    /// Real: the operator's shoulder in the operator frame, m.
    pub calibration_operator_shoulder: [u32; 3],
    /// Real: the robot's shoulder in the robot base frame, m.
    pub calibration_robot_shoulder: [u32; 3],
    /// Real: workspace scale, robot arm length over operator arm length.
    pub calibration_scale: u32,
    /// Real: rotation from the operator's hand frame to the robot's tool frame, quaternion `[w, x, y, z]`.
    pub calibration_hand_to_tool: [u32; 4],
    /// Real: fraction of the robot's velocity limits used.
    pub velocity_scale: u32,
    /// Real: fraction of the robot's acceleration and jerk limits used.
    pub acceleration_scale: u32,
    /// Real: control period, s.
    pub control_period: u32,
    /// Real: expected period of the tracker poses, s.
    pub input_period: u32,
    /// Real: time without a good input after which the robot stops, s.
    pub stale_timeout: u32,
    /// Boolean: whether the bend polynomials below are given.
    pub bend_calibrated: u32,
    /// Real: per finger, the reading mapped to `u = 0`, ADC counts.
    pub bend_centre: [u32; N_FINGERS],
    /// Real: per finger, the reading distance mapped to `u = 1`, ADC counts.
    pub bend_half_span: [u32; N_FINGERS],
    /// Real: per finger, the coefficients `c_0 ..= c_5` of φ(u), rad.
    pub bend_phi: [[u32; N_BEND_COEFFS]; N_FINGERS],
    // Outputs.
    /// Real: arm joint positions, rad.
    pub arm_q: [u32; N_ARM],
    /// Real: arm joint velocities, rad/s.
    pub arm_qd: [u32; N_ARM],
    /// Real: finger joint positions `[finger][phalanx]`, rad.
    pub finger_q: [[u32; N_PHALANGES]; N_FINGERS],
    /// Real: finger joint velocities, rad/s.
    pub finger_qd: [[u32; N_PHALANGES]; N_FINGERS],
    /// Real: the operator's fingertip polar angle φ per finger, rad.
    pub phi: [u32; N_FINGERS],
    /// Integer: the pipeline status code.
    pub status: u32,
    /// Boolean: whether the arm target was reached.
    pub reachable: u32,
    /// Real: IK position residual, m.
    pub position_residual: u32,
    /// Real: IK rotation residual, rad.
    pub rotation_residual: u32,
    /// Integer: number of rejected glove frames and tracker poses so far.
    pub rejected: u32,
    /// String: the collision scene of the guard: `default`, `none` or a scene file.
    pub safety_scene: u32,
    /// Real: the guard's safety margin, m.
    pub safety_margin: u32,
    /// Real: the smallest distance between two checked bodies at the commanded row, m (-1 without a guard).
    pub min_distance: u32,
    // The clutch and the latched stop (`teleglove_core::pipeline::engage`), last so that older value references
    // keep their numbers.
    /// Boolean input: the operator engages (true) or disengages (false).
    pub clutch_engaged: u32,
    /// Boolean input: true latches the stop.
    pub stop: u32,
    /// Boolean input: true (with `stop` false) releases a latched stop.
    pub stop_reset: u32,
    /// String parameter: what a re-engage re-anchors, `position` or `pose`.
    pub clutch_anchor: u32,
    /// Real parameter: the fist gesture's hold time, s (0: no gesture).
    pub clutch_fist_hold: u32,
    /// Integer output: 0 engaged, 1 disengaged, 2 stopped.
    pub clutch_state: u32,
    // The other arm of a two-arm body (`robot = "ar601/left"`: the right arm), last so that older value references
    // keep their numbers.
    /// Boolean input: whether `other_arm_q_min`/`_max` carry the other arm's joints (false: it stands at rest).
    pub other_arm_connected: u32,
    /// Real inputs: the other arm's commanded joint positions (its `arm.q` outputs), rad.
    pub other_arm_q: [u32; N_ARM],
    /// Real inputs: the lowest and highest position of each of the other arm's joints until the next
    /// communication point (its `arm.box_min`/`arm.box_max` outputs), rad.
    pub other_arm_q_min: [u32; N_ARM],
    pub other_arm_q_max: [u32; N_ARM],
    /// Real outputs: this arm's motion box, the lowest and highest position of each joint while its current plan
    /// stands (`Pipeline::motion_box`), rad.
    pub arm_box_min: [u32; N_ARM],
    pub arm_box_max: [u32; N_ARM],
    /// Real output: the smallest distance between this arm at the commanded row and the other arm at
    /// `other_arm_q`, m (-1 for a robot without another arm or without a guard).
    pub other_arm_distance: u32,
}

/// The variable table: every variable in `ModelVariables` order, and the layout.
#[derive(Debug, Clone)]
pub struct VariableTable {
    pub vars: Vec<Variable>,
    pub layout: Layout,
    /// `by_vr[type][vr]` is the variable's index in `vars`.
    by_vr: [Vec<usize>; 4],
}

impl VariableTable {
    /// The variable with this base type and value reference.
    pub fn get(&self, ty: Type, vr: u32) -> Option<&Variable> {
        self.by_vr[ty as usize].get(vr as usize).map(|&i| &self.vars[i])
    }

    /// How many variables of this base type there are (value references are `0..count`).
    pub fn count(&self, ty: Type) -> usize {
        self.by_vr[ty as usize].len()
    }

    /// The variable with this name.
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.vars.iter().find(|v| v.name == name)
    }

    /// The 1-based `ModelVariables` index of every output, in order.
    pub fn output_indices(&self) -> Vec<u32> {
        self.vars
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output)
            .map(|(i, _)| i as u32 + 1)
            .collect()
    }

    /// The 1-based indices of the initial unknowns: outputs with `initial="calculated"` (FMI 2.0 §2.2.8; this FMU
    /// has no calculated parameters and no exposed states).
    pub fn initial_unknown_indices(&self) -> Vec<u32> {
        self.vars
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output && v.initial == Some(Initial::Calculated))
            .map(|(i, _)| i as u32 + 1)
            .collect()
    }
}

/// Default parameter values that the table's start values come from.
pub mod defaults {
    /// The robot preset.
    pub const ROBOT: &str = "paper";
    /// The collision scene: the robot preset's (the guard is on by default; "none" opts out).
    pub const SAFETY_SCENE: &str = "default";
    /// The collision guard's margin, m.
    pub const SAFETY_MARGIN_M: f64 = 0.02;
    /// The glove kind.
    pub const GLOVE_KIND: &str = "inertial";
    /// Operator hand length, m.
    pub const OPERATOR_HAND_LENGTH_M: f64 = 0.19;
    /// Control period, s.
    pub const CONTROL_PERIOD_S: f64 = 0.001;
    /// Default tracker position of the hand in the operator frame, m: in front of and below the eyes.
    pub const TRACKER_POSITION_M: [f64; 3] = [0.35, -0.15, -0.30];
    /// Expected tracker period, s.
    pub const INPUT_PERIOD_S: f64 = 0.01;
    /// Stale-input timeout, s.
    pub const STALE_TIMEOUT_S: f64 = 0.1;
    /// The operator's shoulder in the operator frame, m (the gloved left arm: below and left of the eyes), as
    /// `teleglove_core::pipeline::calibration::NOMINAL_OPERATOR_SHOULDER`.
    pub const OPERATOR_SHOULDER_M: [f64; 3] = teleglove_core::pipeline::calibration::NOMINAL_OPERATOR_SHOULDER;
    /// The robot's shoulder in its base frame, m, for an explicit calibration.
    pub const ROBOT_SHOULDER_M: [f64; 3] = [0.0, 0.0, 0.36];
    /// The calibration mode: fitted at the start, as `teleglove plan` does by default.
    pub const CALIBRATION_MODE: &str = "fit";
    /// How long the operator holds still at the start for the fitted calibration, s: `teleglove plan`'s
    /// `--calibrate-s` default.
    pub const CALIBRATION_FIT_DURATION_S: f64 = 0.1;
    /// The operator's arm length, m, as `teleglove_core::pipeline::calibration::NOMINAL_OPERATOR_ARM_M`.
    pub const OPERATOR_ARM_M: f64 = teleglove_core::pipeline::calibration::NOMINAL_OPERATOR_ARM_M;
    /// The bend polynomials' centre, ADC counts: with [`BEND_HALF_SPAN`], `u` runs from -1 to 1 over 0..=1023.
    pub const BEND_CENTRE: f64 = 511.5;
    /// The bend polynomials' half span, ADC counts.
    pub const BEND_HALF_SPAN: f64 = 511.5;
}

/// The glove kinds the `glove.kind` parameter accepts.
pub const GLOVE_KINDS: [&str; 3] = ["inertial", "bend", "fingertips"];

/// The calibration modes the `calibration.mode` parameter accepts.
pub const CALIBRATION_MODES: [&str; 4] = ["fit", "nominal", "explicit", "body"];

/// The variable table, built once per process (immutable data, no mutable global state).
pub fn table() -> &'static VariableTable {
    static TABLE: LazyLock<VariableTable> = LazyLock::new(build);
    &TABLE
}

struct Builder {
    vars: Vec<Variable>,
    next_vr: [u32; 4],
}

impl Builder {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        name: impl Into<String>,
        ty: Type,
        causality: Causality,
        variability: Variability,
        initial: Option<Initial>,
        start: Start,
        declared_type: Option<DeclaredType>,
        description: impl Into<String>,
    ) -> u32 {
        let vr = self.next_vr[ty as usize];
        self.next_vr[ty as usize] += 1;
        self.vars.push(Variable {
            name: name.into(),
            vr,
            ty,
            causality,
            variability,
            initial,
            start,
            declared_type,
            description: description.into(),
        });
        vr
    }

    fn real_input(&mut self, name: impl Into<String>, start: f64, t: DeclaredType, desc: impl Into<String>) -> u32 {
        self.push(name, Type::Real, Causality::Input, Variability::Continuous, None, Start::Real(start), Some(t), desc)
    }

    fn real_param(
        &mut self,
        name: impl Into<String>,
        start: f64,
        t: Option<DeclaredType>,
        desc: impl Into<String>,
    ) -> u32 {
        self.push(
            name,
            Type::Real,
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            Start::Real(start),
            t,
            desc,
        )
    }

    fn string_param(&mut self, name: &str, start: &str, desc: impl Into<String>) -> u32 {
        self.push(
            name,
            Type::String,
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            Start::String(start.into()),
            None,
            desc,
        )
    }

    fn real_output(&mut self, name: impl Into<String>, t: DeclaredType, desc: impl Into<String>) -> u32 {
        self.push(
            name,
            Type::Real,
            Causality::Output,
            Variability::Continuous,
            Some(Initial::Calculated),
            Start::None,
            Some(t),
            desc,
        )
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn build() -> VariableTable {
    let mut b = Builder { vars: Vec::new(), next_vr: [0; 4] };
    let mut l = Layout { time: 0, ..Layout::default() };
    l.time = b.push(
        "time",
        Type::Real,
        Causality::Independent,
        Variability::Continuous,
        None,
        Start::None,
        Some(types::TIME),
        "Simulation time, s.",
    );

    // Inputs: the inertial glove.
    let mut imu_names = vec![("hand".to_string(), "the IMU on the back of the hand".to_string())];
    for (f, finger) in FINGER_NAMES.iter().enumerate() {
        for phalanx in if f == 0 { THUMB_SEGMENT_NAMES } else { PHALANX_NAMES } {
            imu_names.push((format!("{finger}.{phalanx}"), format!("the IMU on the {finger}'s {phalanx} segment")));
        }
    }
    debug_assert_eq!(imu_names.len(), N_IMUS);
    for (name, what) in &imu_names {
        let mut vrs = ImuVrs::default();
        let gravity = [0.0, 0.0, 9.81];
        let field = [20.0, 0.0, -40.0];
        for (k, axis) in AXES.iter().enumerate() {
            vrs.gyr[k] = b.real_input(
                format!("glove.imu.{name}.gyr[{}]", k + 1),
                0.0,
                types::ANGULAR_VELOCITY,
                format!("Inertial glove: angular rate of {what} about its {axis} axis, rad/s."),
            );
        }
        for (k, axis) in AXES.iter().enumerate() {
            vrs.acc[k] = b.real_input(
                format!("glove.imu.{name}.acc[{}]", k + 1),
                gravity[k],
                types::ACCELERATION,
                format!("Inertial glove: specific force (gravity and motion) of {what} along its {axis} axis, m/s2."),
            );
        }
        for (k, axis) in AXES.iter().enumerate() {
            vrs.mag[k] = b.real_input(
                format!("glove.imu.{name}.mag[{}]", k + 1),
                field[k],
                types::MAGNETIC_FIELD,
                format!("Inertial glove: magnetic field at {what} along its {axis} axis, uT."),
            );
        }
        vrs.valid = b.push(
            format!("glove.imu.{name}.valid"),
            Type::Boolean,
            Causality::Input,
            Variability::Discrete,
            None,
            Start::Boolean(true),
            None,
            format!("Inertial glove: whether {what} delivered this sample (false marks a dropout)."),
        );
        l.imu.push(vrs);
    }

    // Inputs: the bend glove.
    for (f, finger) in FINGER_NAMES.iter().enumerate() {
        l.bend[f] = b.push(
            format!("glove.bend.{finger}"),
            Type::Integer,
            Causality::Input,
            Variability::Discrete,
            None,
            Start::Integer(0),
            Some(types::ADC_READING),
            format!("Bend glove: the {finger}'s flex-sensor reading, 10-bit ADC counts 0..1023 (0 = straight)."),
        );
    }

    // Inputs: pre-computed fingertips.
    let straight_tips = straight_fingertips();
    for (f, finger) in FINGER_NAMES.iter().enumerate() {
        for (k, axis) in AXES.iter().enumerate() {
            l.tip[f][k] = b.real_input(
                format!("glove.tip.{finger}[{}]", k + 1),
                straight_tips[f][k],
                types::LENGTH,
                format!("Fingertip glove: the {finger}'s fingertip {axis} coordinate in the hand frame, m."),
            );
        }
    }

    // Inputs: the tracker.
    for (k, axis) in AXES.iter().enumerate() {
        l.tracker_position[k] = b.real_input(
            format!("tracker.position[{}]", k + 1),
            defaults::TRACKER_POSITION_M[k],
            types::LENGTH,
            format!("VR tracker: hand centre {axis} coordinate in the operator frame (x forward, y left, z up), m."),
        );
    }
    for (k, c) in ["w", "x", "y", "z"].iter().enumerate() {
        l.tracker_orientation[k] = b.real_input(
            format!("tracker.orientation[{}]", k + 1),
            if k == 0 { 1.0 } else { 0.0 },
            types::QUATERNION,
            format!("VR tracker: hand orientation in the operator frame, unit quaternion component {c} (w, x, y, z)."),
        );
    }

    // Parameters.
    l.robot = b.string_param(
        "robot",
        defaults::ROBOT,
        "Robot: a preset name (paper, iiwa14, panda) or a robot file *.toml (a relative path is in the FMU's resources, e.g. robots/paper.toml).",
    );
    l.glove_kind = b.string_param(
        "glove.kind",
        defaults::GLOVE_KIND,
        "Which glove inputs are used: inertial (glove.imu.*), bend (glove.bend.*) or fingertips (glove.tip.*).",
    );
    l.operator_hand_length = b.real_param(
        "hand.operator.length",
        defaults::OPERATOR_HAND_LENGTH_M,
        Some(types::HAND_LENGTH),
        "Operator's hand length (wrist crease to middle fingertip), m; scales the default human hand model.",
    );
    l.operator_hand_file = b.string_param(
        "hand.operator.file",
        "",
        "Operator hand model: empty for the human model scaled by hand.operator.length, or the name of a file \
         resources/hands/<name>.toml.",
    );
    l.robot_hand_file = b.string_param(
        "hand.robot.file",
        "",
        "Robot hand model: empty for the robot file's own hand, or the name of a file resources/hands/<name>.toml.",
    );
    l.calibration_mode = b.string_param(
        "calibration.mode",
        defaults::CALIBRATION_MODE,
        "Operator-to-robot calibration: fit (the default, as teleglove plan does: the operator holds still for \
         calibration.fit_duration at the start, the arm holds its home pose meanwhile, and the mean tracker pose of \
         that time then maps onto the tool of the calibration's reference configuration, near home with margin to \
         the limits, which the arm moves to smoothly), nominal (the same for an outstretched arm, palm down; no \
         wait), explicit (calibration.eyes_rotation, robot_shoulder, scale and hand_to_tool as \
         given) or body (an arm of a two-arm body, robot = ar601/left or ar601/right: fitted as fit, but both \
         hands in one shared body frame, as the bridge's shared world maps them: one map from the operator's body \
         centre, midway between calibration.operator_shoulder and its mirror image, onto the body's origin, with \
         one scale for both arms, so two instances, one per arm, keep the vector between the hands, scaled).",
    );
    l.calibration_file = b.string_param(
        "calibration.file",
        "",
        "A saved operator calibration, as teleglove calibrate writes it (and bridge --calibration reads it): \
         a file path (relative: in the FMU's resources), a file: URI, or the file's JSON text itself \
         (starting with {). It gives the workspace mapping, the reference configuration the arm starts at, \
         the hand length (unless hand.operator.file is set) and, for a bend glove, the polynomials (unless \
         bend.calibrated is set), and calibration.mode is then not used. A file of another format version or \
         for another robot is an error at fmi2ExitInitializationMode. Empty (the default): calibration.mode \
         decides (fit: the online fit).",
    );
    l.calibration_fit_duration = b.real_param(
        "calibration.fit_duration",
        defaults::CALIBRATION_FIT_DURATION_S,
        Some(types::CALIBRATION_DURATION),
        "Calibration (mode fit): the tracker poses of this long after the first one are the reference pose; the \
         hand may move at most 5 cm meanwhile (otherwise a warning, and the nominal calibration), s.",
    );
    let quaternion = |b: &mut Builder, name: &str, what: &str| -> [u32; 4] {
        std::array::from_fn(|k| {
            b.real_param(
                format!("{name}[{}]", k + 1),
                if k == 0 { 1.0 } else { 0.0 },
                Some(types::QUATERNION),
                format!("Calibration: {what}, unit quaternion component {} (w, x, y, z).", ["w", "x", "y", "z"][k]),
            )
        })
    };
    let point = |b: &mut Builder, name: &str, what: &str, start: [f64; 3]| -> [u32; 3] {
        std::array::from_fn(|k| {
            b.real_param(
                format!("{name}[{}]", k + 1),
                start[k],
                Some(types::LENGTH),
                format!("Calibration: {what}, {} coordinate, m.", AXES[k]),
            )
        })
    };
    l.calibration_eyes_rotation = quaternion(
        &mut b,
        "calibration.eyes_rotation",
        "(mode explicit) rotation from the operator frame to the robot base",
    );
    l.calibration_operator_shoulder = point(
        &mut b,
        "calibration.operator_shoulder",
        "the operator's shoulder (of the gloved arm) in the operator frame, in every mode",
        defaults::OPERATOR_SHOULDER_M,
    );
    l.calibration_operator_arm_length = b.real_param(
        "calibration.operator_arm_length",
        defaults::OPERATOR_ARM_M,
        Some(types::ARM_LENGTH),
        "Calibration (modes fit and nominal): the operator's arm length, shoulder to palm centre outstretched; the \
         workspace scale is the robot's arm length over it, m.",
    );
    l.calibration_robot_shoulder = point(
        &mut b,
        "calibration.robot_shoulder",
        "(mode explicit) the robot's shoulder in the robot base frame",
        defaults::ROBOT_SHOULDER_M,
    );
    l.calibration_scale = b.real_param(
        "calibration.scale",
        1.0,
        Some(types::SCALE),
        "Calibration (mode explicit): workspace scale, robot arm length over operator arm length.",
    );
    l.calibration_hand_to_tool = quaternion(
        &mut b,
        "calibration.hand_to_tool",
        "(mode explicit) rotation from the operator's hand frame to the robot's tool frame",
    );
    l.velocity_scale = b.real_param(
        "limits.velocity_scale",
        1.0,
        Some(types::LIMIT_FRACTION),
        "Limits: fraction of the robot's joint velocity limits the trajectory may use.",
    );
    l.acceleration_scale = b.real_param(
        "limits.acceleration_scale",
        1.0,
        Some(types::LIMIT_FRACTION),
        "Limits: fraction of the robot's joint acceleration and jerk limits the trajectory may use.",
    );
    l.control_period = b.real_param(
        "control_period",
        defaults::CONTROL_PERIOD_S,
        Some(types::CONTROL_PERIOD),
        "Control period of the pipeline, s: fmi2DoStep runs one pipeline step at every multiple of it.",
    );
    l.input_period = b.real_param(
        "input_period",
        defaults::INPUT_PERIOD_S,
        Some(types::INPUT_PERIOD),
        "Expected period of the tracker poses, s: the arm's tracking horizon and how long it coasts between poses.",
    );
    l.stale_timeout = b.real_param(
        "stale_timeout",
        defaults::STALE_TIMEOUT_S,
        Some(types::INPUT_PERIOD),
        "An input stream that sends nothing good for this long brings the robot to a smooth stop, s.",
    );
    l.bend_calibrated = b.push(
        "bend.calibrated",
        Type::Boolean,
        Causality::Parameter,
        Variability::Fixed,
        Some(Initial::Exact),
        Start::Boolean(false),
        None,
        "Bend glove: true when the bend.<finger>.* polynomials are given (needed for glove.kind = bend, whose \
         frames are otherwise rejected: fmi2ExitInitializationMode then fails).",
    );
    for (f, finger) in FINGER_NAMES.iter().enumerate() {
        l.bend_centre[f] = b.real_param(
            format!("bend.{finger}.centre"),
            defaults::BEND_CENTRE,
            Some(types::ADC_COUNTS),
            format!(
                "Bend glove: the {finger}'s polynomial phi(u) takes u = (reading - centre) / half_span; the reading \
                 mapped to u = 0, ADC counts."
            ),
        );
        l.bend_half_span[f] = b.real_param(
            format!("bend.{finger}.half_span"),
            defaults::BEND_HALF_SPAN,
            Some(types::ADC_COUNTS),
            format!("Bend glove: the {finger}'s reading distance mapped to u = 1 (positive), ADC counts."),
        );
        l.bend_phi[f] = std::array::from_fn(|k| {
            b.real_param(
                format!("bend.{finger}.phi[{}]", k + 1),
                0.0,
                Some(types::ANGLE),
                format!(
                    "Bend glove: coefficient c_{k} of the {finger}'s calibrated polynomial phi = c_0 + c_1 u + ... + \
                     c_5 u^5, the fingertip polar angle (formula 1) for a reading, rad."
                ),
            )
        });
    }

    l.safety_scene = b.string_param(
        "safety.scene",
        defaults::SAFETY_SCENE,
        "Collision guard (on by default): default (the robot preset's scene, robots/<name>.scene.toml, with the robot's own body; no \
         guard for a robot without a collision model), none (no guard), or a scene file *.toml (a relative path is \
         in the FMU's resources). With a guard no commanded row brings two checked bodies closer than \
         safety.margin.",
    );
    l.safety_margin = b.real_param(
        "safety.margin",
        defaults::SAFETY_MARGIN_M,
        Some(types::LENGTH),
        "Collision guard: the smallest distance allowed between two checked bodies, m.",
    );

    // Outputs.
    for j in 0..N_ARM {
        l.arm_q[j] = b.real_output(
            format!("arm.q[{}]", j + 1),
            types::ANGLE,
            format!("Commanded position of arm joint {} (shoulder 1-3, elbow 4, wrist 5-7), rad.", j + 1),
        );
    }
    for j in 0..N_ARM {
        l.arm_qd[j] = b.real_output(
            format!("arm.qd[{}]", j + 1),
            types::ANGULAR_VELOCITY,
            format!("Commanded velocity of arm joint {}, rad/s.", j + 1),
        );
    }
    let joint_names = [["CMC", "MCP", "IP"], ["MCP", "PIP", "DIP"]];
    for (f, finger) in FINGER_NAMES.iter().enumerate() {
        let names = if f == 0 { joint_names[0] } else { joint_names[1] };
        for (p, joint) in names.iter().enumerate() {
            l.finger_q[f][p] = b.real_output(
                format!("hand.{finger}.q[{}]", p + 1),
                types::ANGLE,
                format!("Commanded flexion of the robot {finger}'s {joint} joint, rad."),
            );
        }
        for (p, joint) in names.iter().enumerate() {
            l.finger_qd[f][p] = b.real_output(
                format!("hand.{finger}.qd[{}]", p + 1),
                types::ANGULAR_VELOCITY,
                format!("Commanded flexion velocity of the robot {finger}'s {joint} joint, rad/s."),
            );
        }
    }
    for (f, finger) in FINGER_NAMES.iter().enumerate() {
        l.phi[f] = b.real_output(
            format!("hand.{finger}.phi"),
            types::ANGLE,
            format!(
                "Polar angle phi = atan2(D_x, D_y) of the robot {finger}'s tip at its commanded joints (formula 1), \
                 which follows the operator's, rad."
            ),
        );
    }
    l.status = b.push(
        "status",
        Type::Integer,
        Causality::Output,
        Variability::Discrete,
        Some(Initial::Calculated),
        Start::None,
        None,
        "Pipeline status of the last step: 0 = waiting (no input yet, holding the home pose), 1 = tracking, \
         2 = limited (a target was clamped into the joint limits), 3 = rejected (an input was rejected; going on to \
         the last good target), 4 = unreachable (following the closest reachable pose), 5 = stale (an input stream \
         stopped; stopping smoothly), 6 = collision_guard (the collision guard holds the arm at the margin's \
         boundary), 7 = workspace_limited (the hand target was clamped into the guard's workspace).",
    );
    l.reachable = b.push(
        "reachable",
        Type::Boolean,
        Causality::Output,
        Variability::Discrete,
        Some(Initial::Calculated),
        Start::None,
        None,
        "Whether the arm's joint target reaches the hand target: position residual <= 1 mm and rotation residual \
         <= 0.01 rad.",
    );
    l.position_residual = b.real_output(
        "ik.position_residual",
        types::LENGTH,
        "Distance between the tool position at the arm's joint target and the hand target, m.",
    );
    l.rotation_residual = b.real_output(
        "ik.rotation_residual",
        types::ANGLE,
        "Angle between the tool orientation at the arm's joint target and the hand target, rad.",
    );
    l.rejected = b.push(
        "rejected",
        Type::Integer,
        Causality::Output,
        Variability::Discrete,
        Some(Initial::Calculated),
        Start::None,
        None,
        "Number of glove frames and tracker poses the pipeline rejected so far (non-finite or out of range).",
    );
    l.min_distance = b.real_output(
        "safety.min_distance",
        types::LENGTH,
        "Collision guard: the smallest distance between two checked bodies (links, hand, body, scene; for an arm \
         of a two-arm body also the other arm at other_arm.q, exactly) at the commanded row, m; -1 without a guard \
         (safety.scene = none).",
    );

    clutch_variables(&mut b, &mut l);
    other_arm_variables(&mut b, &mut l);

    let mut by_vr: [Vec<usize>; 4] = Default::default();
    for (i, v) in b.vars.iter().enumerate() {
        let list = &mut by_vr[v.ty as usize];
        debug_assert_eq!(list.len(), v.vr as usize);
        list.push(i);
    }
    VariableTable { vars: b.vars, layout: l, by_vr }
}

/// The clutch's and the latched stop's inputs, parameters and output (see `teleglove_core::pipeline::engage`).
fn clutch_variables(b: &mut Builder, l: &mut Layout) {
    l.clutch_engaged = b.push(
        "clutch.engaged",
        Type::Boolean,
        Causality::Input,
        Variability::Discrete,
        None,
        Start::Boolean(true),
        None,
        "The operator's clutch: true copies the operator; false disengages (the arm comes to a smooth stop and \
         holds, the hand moves freely). The next true re-anchors the mapping: the robot continues from where it \
         stands (clutch.anchor).",
    );
    l.stop = b.push(
        "stop",
        Type::Boolean,
        Causality::Input,
        Variability::Discrete,
        None,
        Start::Boolean(false),
        None,
        "The latched stop: true stops the arm and the fingers as fast as their acceleration and jerk limits allow \
         and keeps them stopped, refusing every input, until stop_reset (setting stop back to false does not \
         release it).",
    );
    l.stop_reset = b.push(
        "stop_reset",
        Type::Boolean,
        Causality::Input,
        Variability::Discrete,
        None,
        Start::Boolean(false),
        None,
        "true (with stop false) releases a latched stop: the clutch is then disengaged until clutch.engaged \
         engages it (set it false and true again, or it engages at the next step when already true).",
    );
    l.clutch_anchor = b.string_param(
        "clutch.anchor",
        "position",
        "What a re-engage re-anchors: position (the offset between the mapped hand and the tool position) or pose \
         (the orientation too).",
    );
    l.clutch_fist_hold = b.real_param(
        "clutch.fist_hold",
        0.0,
        Some(types::CALIBRATION_DURATION),
        "The glove gesture that toggles the clutch (for gloves without a button): a fist (mean finger flexion >= \
         1 rad) held this long, s; 0 turns the gesture off.",
    );
    l.clutch_state = b.push(
        "clutch.state",
        Type::Integer,
        Causality::Output,
        Variability::Discrete,
        Some(Initial::Calculated),
        Start::None,
        None,
        "The clutch: 0 = engaged (copying the operator), 1 = disengaged (the arm holds), 2 = stopped (the latched \
         stop: every input refused until stop_reset).",
    );
}

/// The other arm of a two-arm body: its joints as inputs (wired from the other arm's FMU instance's motion box
/// outputs), this arm's motion box and the distance to the other arm as outputs.
fn other_arm_variables(b: &mut Builder, l: &mut Layout) {
    l.other_arm_connected = b.push(
        "other_arm.connected",
        Type::Boolean,
        Causality::Input,
        Variability::Discrete,
        None,
        Start::Boolean(false),
        None,
        "For an arm of a two-arm body (robot = ar601/left or ar601/right): true takes the other arm from \
         other_arm.q, other_arm.q_min and other_arm.q_max (wire them from the other arm's instance's arm.q, \
         arm.box_min and arm.box_max), and the guard keeps the margin from it wherever it is in the joint box \
         spanned by q_min, q_max and q; false: the other arm stands at its rest configuration (the body file's). \
         Ignored for a single-arm robot.",
    );
    for j in 0..N_ARM {
        l.other_arm_q[j] = b.real_input(
            format!("other_arm.q[{}]", j + 1),
            0.0,
            types::ANGLE,
            format!(
                "With other_arm.connected: the other arm's commanded position of joint {} (its arm.q[{}]), rad.",
                j + 1,
                j + 1
            ),
        );
    }
    for (bound, word) in [("min", "lowest"), ("max", "highest")] {
        for j in 0..N_ARM {
            let vr = b.real_input(
                format!("other_arm.q_{bound}[{}]", j + 1),
                0.0,
                types::ANGLE,
                format!(
                    "With other_arm.connected: the {word} position of the other arm's joint {} until the next \
                     communication point (its arm.box_{bound}[{}]; its arm.q[{}] for a plain position), rad.",
                    j + 1,
                    j + 1,
                    j + 1
                ),
            );
            if bound == "min" {
                l.other_arm_q_min[j] = vr;
            } else {
                l.other_arm_q_max[j] = vr;
            }
        }
    }
    for (bound, word) in [("min", "lowest"), ("max", "highest")] {
        for j in 0..N_ARM {
            let vr = b.real_output(
                format!("arm.box_{bound}[{}]", j + 1),
                types::ANGLE,
                format!(
                    "This arm's motion box: the {word} position arm joint {} takes while the current plan stands, \
                     its stop included (wire to the other arm's other_arm.q_{bound}[{}]), rad.",
                    j + 1,
                    j + 1
                ),
            );
            if bound == "min" {
                l.arm_box_min[j] = vr;
            } else {
                l.arm_box_max[j] = vr;
            }
        }
    }
    l.other_arm_distance = b.real_output(
        "safety.other_arm_distance",
        types::LENGTH,
        "For an arm of a two-arm body: the smallest distance between this arm's links and hand at the commanded \
         row and the other arm's at other_arm.q (at rest while not connected), m; -1 for a single-arm robot or \
         without a guard.",
    );
}

/// Fingertips of the straight default human hand, m, for the start values of `glove.tip.*`.
fn straight_fingertips() -> [[f64; 3]; N_FINGERS] {
    crate::model::straight_fingertips(defaults::OPERATOR_HAND_LENGTH_M)
}
