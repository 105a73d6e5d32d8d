//! Sensor processing on emulated gloves with ground truth: for every scenario and both gloves, the hand orientation,
//! finger joint and fingertip errors of `GloveProcessor` (RMS and max), asserted against the goals with the
//! margins measured here (see BENCHMARKS.md, "Sensor fusion").

// Indices mirror the notation of the checks (finger i, joint k).
#![allow(clippy::needless_range_loop)]

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use teleglove_core::{
    frame::{GloveData, N_FINGERS, N_PHALANGES},
    glove::{BendCalibration, CalibrationPose, GloveConfig, GloveProcessor, HandReading},
};
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Magnet, Sample, Scenario};

/// The scenarios an operator performs (the calibration sequence is only used to calibrate).
const SCENARIOS: [Scenario; 6] =
    [Scenario::OpenClose, Scenario::Pinch, Scenario::Point, Scenario::Wave, Scenario::ReachGrasp, Scenario::Random];
/// Seconds at the start that are not scored: the filters' and the heading alignment's start-up.
const WARM_UP_S: f64 = 1.0;
const SEED: u64 = 4;

/// Errors over one run: RMS and max of the hand orientation (deg), the finger joints (deg) and the tips (mm).
#[derive(Debug, Default)]
struct Errors {
    hand: Stat,
    joints: Stat,
    tips: Stat,
}

#[derive(Debug, Default, Clone, Copy)]
struct Stat {
    sum_sq: f64,
    n: usize,
    max: f64,
}

impl Stat {
    fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.n += 1;
        self.max = self.max.max(e);
    }
    fn rms(&self) -> f64 {
        (self.sum_sq / self.n.max(1) as f64).sqrt()
    }
}

fn quat(wxyz: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]))
}

fn score(errors: &mut Errors, sample: &Sample, reading: &HandReading) {
    if sample.truth.t < WARM_UP_S {
        return;
    }
    if let Some(q) = reading.hand_orientation {
        errors.hand.add(q.angle_to(&quat(sample.truth.hand_orientation)).to_degrees());
    }
    for i in 0..N_FINGERS {
        for k in 0..N_PHALANGES {
            errors.joints.add((reading.joints[i][k] - sample.truth.joints[i][k]).abs().to_degrees());
        }
        errors.tips.add((Vector3::from(reading.tips[i]) - Vector3::from(sample.truth.tips[i])).norm() * 1e3);
    }
}

fn run_inertial(config: EmulatorConfig) -> Errors {
    let mut processor =
        GloveProcessor::new(GloveConfig::new(config.hand, config.rate_hz)).expect("a valid configuration");
    let mut errors = Errors::default();
    for sample in Emulator::new(config).expect("a valid emulator configuration") {
        let reading = processor.process(&sample.frame).expect("emulated frames are valid");
        assert!(reading.joints.iter().flatten().chain(reading.tips.iter().flatten()).all(|v| v.is_finite()));
        score(&mut errors, &sample, &reading);
    }
    errors
}

/// Calibrates the bend glove from the emulator's calibration recording (same seed, same sensors): the mean reading
/// over the still flat hand (0.5–1.5 s), the still fist (4.5–5.5 s) and 0.1 s windows while closing and opening,
/// with the joint angles of those poses as a goniometer would measure them (the ground truth's mean).
fn bend_calibration(config: &EmulatorConfig) -> BendCalibration {
    let samples: Vec<Sample> = Emulator::calibration(config).expect("a calibration recording").collect();
    let pose = |from: f64, to: f64| {
        let picked: Vec<&Sample> = samples.iter().filter(|s| (from..to).contains(&s.truth.t)).collect();
        let frames: Vec<_> = picked.iter().map(|s| s.frame.clone()).collect();
        let mut joints = [[0.0; N_PHALANGES]; N_FINGERS];
        for s in &picked {
            for i in 0..N_FINGERS {
                for k in 0..N_PHALANGES {
                    joints[i][k] += s.truth.joints[i][k] / picked.len() as f64;
                }
            }
        }
        CalibrationPose::from_frames(&frames, joints).expect("bend frames")
    };
    // Flat hand, three poses while closing, fist, three while opening: the opening poses average out the flex
    // sensors' hysteresis, and eight poses support a cubic.
    let poses = [
        pose(0.5, 1.5),
        pose(2.45, 2.55),
        pose(2.95, 3.05),
        pose(3.45, 3.55),
        pose(4.5, 5.5),
        pose(6.45, 6.55),
        pose(6.95, 7.05),
        pose(7.45, 7.55),
    ];
    BendCalibration::fit(&config.hand, &poses, 3).expect("a calibration")
}

fn run_bend(config: EmulatorConfig) -> Errors {
    let mut glove = GloveConfig::new(config.hand, config.rate_hz);
    glove.bend = Some(bend_calibration(&config));
    let mut processor = GloveProcessor::new(glove).expect("a valid configuration");
    let mut errors = Errors::default();
    for sample in Emulator::new(config).expect("a valid emulator configuration") {
        assert!(matches!(sample.frame.data, GloveData::Bend { .. }));
        let reading = processor.process(&sample.frame).expect("emulated frames are valid");
        score(&mut errors, &sample, &reading);
    }
    errors
}

fn report(glove: &str, scenario: Scenario, e: &Errors) {
    let hand = if e.hand.n == 0 { "n/a".to_string() } else { format!("{:.2} / {:.2}", e.hand.rms(), e.hand.max) };
    eprintln!(
        "| {glove} | {scenario} | {hand} | {:.2} / {:.2} | {:.1} / {:.1} |",
        e.joints.rms(),
        e.joints.max,
        e.tips.rms(),
        e.tips.max
    );
}

#[test]
fn inertial_glove_accuracy_per_scenario() {
    eprintln!("| glove | scenario | hand orientation RMS / max (°) | joints RMS / max (°) | tips RMS / max (mm) |");
    let mut failures = Vec::new();
    for scenario in SCENARIOS {
        let e = run_inertial(EmulatorConfig::new(scenario, GloveKind::Inertial, SEED));
        report("inertial", scenario, &e);
        // The goal, 2° RMS, in every scenario. The wave starts in the middle of a fast motion, which the fusion's
        // heading fast start (`FusionConfig::mag_start_tau_s`) is for: without it 3.2° RMS.
        if e.hand.rms() > 2.0 {
            failures.push(format!("{scenario}: hand orientation RMS {:.2}°", e.hand.rms()));
        }
        if e.joints.rms() > 3.0 {
            failures.push(format!("{scenario}: joint RMS {:.2}°", e.joints.rms()));
        }
        if e.tips.rms() > 10.0 {
            failures.push(format!("{scenario}: fingertip RMS {:.1} mm", e.tips.rms()));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn bend_glove_accuracy_per_scenario() {
    eprintln!("| glove | scenario | hand orientation RMS / max (°) | joints RMS / max (°) | tips RMS / max (mm) |");
    let mut failures = Vec::new();
    for scenario in SCENARIOS {
        let e = run_bend(EmulatorConfig::new(scenario, GloveKind::Bend, SEED));
        report("bend", scenario, &e);
        if e.joints.rms() > 6.0 {
            failures.push(format!("{scenario}: joint RMS {:.2}°", e.joints.rms()));
        }
        // One flex sensor per finger measures no spread: the tips are those of the unspread finger, which the
        // wave's spread fingers show (30 mm RMS).
        if e.tips.rms() > 35.0 {
            failures.push(format!("{scenario}: fingertip RMS {:.1} mm", e.tips.rms()));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// A magnet near the hand disturbs every magnetometer: the fingers, computed from 6D orientations only, do not
/// notice, and the joint errors stay those of the undisturbed run.
#[test]
fn a_magnet_does_not_bend_the_emulated_fingers() {
    let clean = EmulatorConfig::new(Scenario::OpenClose, GloveKind::Inertial, SEED);
    let disturbed = EmulatorConfig { magnetic_disturbance: Some(Magnet::default()), ..clean.clone() };
    let (a, b) = (run_inertial(clean), run_inertial(disturbed));
    eprintln!("open-close joints RMS: clean {:.3}°, with a magnet {:.3}°", a.joints.rms(), b.joints.rms());
    assert!((a.joints.rms() - b.joints.rms()).abs() < 1e-9);
}

/// IMU dropouts (5 % of the samples of every IMU lost) leave the fingers within the goal.
#[test]
fn dropouts_keep_the_emulated_fingers_within_the_goal() {
    let config =
        EmulatorConfig { dropout_rate: 0.05, ..EmulatorConfig::new(Scenario::Random, GloveKind::Inertial, SEED) };
    let e = run_inertial(config);
    eprintln!("random with 5 % dropouts: joints RMS {:.2}° max {:.2}°", e.joints.rms(), e.joints.max);
    assert!(e.joints.rms() <= 3.0);
}
