//! The Rust reference for the FMU tests and the cross-check artefacts: runs `teleglove_core::pipeline::Pipeline`
//! directly (not through the FMU) over an emulator recording, with the FMU's co-simulation semantics and default
//! parameters, and writes the outputs the FMU must reproduce.
//!
//! ```text
//! cargo run -p teleglove-fmu --example reference -- --sensors rec/sensors.csv --truth rec/truth.csv \
//!     --glove inertial|bend|fingertips --out ref.csv [--inputs in.csv] [--start-values sv.json] \
//!     [--robot paper|iiwa14|panda] [--calibration fit|nominal] [--hold SECONDS] [--bend-calibration DIR] \
//!     [--accuracy fmu_out.csv]
//! ```
//!
//! Semantics (those of `fmi2DoStep`, see ARCHITECTURE.md): sample `k` of the recording is the input of the
//! communication step `[k h, (k + 1) h]` with `h = 0.01 s`; it is pushed as one glove frame and one tracker pose
//! stamped `t = k h` with sequence number `k`, then the pipeline steps every control period up to `(k + 1) h`. Row 0
//! of the output is the initial state at `t = 0`. With `--glove fingertips` the glove frame holds the ground truth
//! fingertips of `truth.csv`. `--hold SECONDS` repeats the last sample for that long after the recording (an
//! importer holds its last input values), so that the fingers settle on the last frame.
//!
//! Calibration (`--calibration`, the FMU's `calibration.mode`): `fit` (the default) collects the tracker poses of
//! the first 0.1 s without handing them to the pipeline, and at the first pose after that window calibrates the
//! pipeline from them (`Pipeline::calibrate`); `nominal` uses the nominal calibration from the start.
//!
//! Bend glove: `--bend-calibration DIR` fits the bend calibration (`teleglove_core::pipeline::fit_bend_calibration`)
//! on the same glove's calibration recording, `DIR/calibration-sensors.csv` and `DIR/calibration-truth.csv`
//! (`teleglove emulate --with-calibration`), uses it, and gives its φ polynomials to the FMU as the `bend.*` start
//! values.
//!
//! `--inputs` also writes the FMU's input CSV (cross-check form: `time` and the input variables' names);
//! `--start-values` the FMU parameters of this run that differ from the defaults (JSON, for `simulate_fmu`).
//! `--emulate SCENARIO,SECONDS,SEED,GLOVE` takes the samples from the emulator in process instead of files.
//! `--cross-check DIR` writes the FMI cross-check artefacts `teleglove_in.csv`, `teleglove_ref.csv` and
//! `teleglove_ref.opt` (for the FMU's default parameters).
//! `--accuracy FILE` computes the accuracy figures from FILE (an output CSV of the FMU in the same columns as
//! `--out`) against the ground truth, as `tests/e2e/pipeline.rs` defines them, and prints them as one JSON line.

use std::{fmt::Write as _, path::PathBuf};

use teleglove_core::{
    finger::Retargeter,
    frame::{FINGER_NAMES, GloveData, GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose},
    geometry::{pose_from_parts, rotation_distance},
    glove::BendCalibration,
    hand::HandModel,
    pipeline::{Pipeline, PipelineConfig, fit_bend_calibration},
    robot::Robot,
};
use teleglove_fmu::model::BendFinger;
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GroundTruth, csv};

/// The communication step, s.
const H: f64 = 0.01;
/// The FMU's default `calibration.fit_duration`, s.
const FIT_DURATION_S: f64 = 0.1;

struct Args {
    sensors: Option<PathBuf>,
    truth: Option<PathBuf>,
    emulate: Option<String>,
    cross_check: Option<PathBuf>,
    glove: String,
    out: PathBuf,
    inputs: Option<PathBuf>,
    start_values: Option<PathBuf>,
    accuracy: Option<PathBuf>,
    robot: String,
    calibration: String,
    hold_s: f64,
    bend_calibration: Option<PathBuf>,
}

fn args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        sensors: None,
        truth: None,
        emulate: None,
        cross_check: None,
        glove: String::new(),
        out: PathBuf::new(),
        inputs: None,
        start_values: None,
        accuracy: None,
        robot: "paper".into(),
        calibration: "fit".into(),
        hold_s: 0.0,
        bend_calibration: None,
    };
    let (mut glove, mut out) = (None, None);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--sensors" => a.sensors = Some(PathBuf::from(value()?)),
            "--truth" => a.truth = Some(PathBuf::from(value()?)),
            "--glove" => glove = Some(value()?),
            "--out" => out = Some(PathBuf::from(value()?)),
            "--inputs" => a.inputs = Some(PathBuf::from(value()?)),
            "--start-values" => a.start_values = Some(PathBuf::from(value()?)),
            "--accuracy" => a.accuracy = Some(PathBuf::from(value()?)),
            "--emulate" => a.emulate = Some(value()?),
            "--cross-check" => a.cross_check = Some(PathBuf::from(value()?)),
            "--robot" => a.robot = value()?,
            "--calibration" => a.calibration = value()?,
            "--hold" => a.hold_s = value()?.parse().map_err(|e| format!("--hold: {e}"))?,
            "--bend-calibration" => a.bend_calibration = Some(PathBuf::from(value()?)),
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    if !["fit", "nominal"].contains(&a.calibration.as_str()) {
        return Err(format!("--calibration {:?} is neither fit nor nominal", a.calibration));
    }
    a.glove = glove.ok_or("--glove is required")?;
    a.out = out.ok_or("--out is required")?;
    Ok(a)
}

/// The FMU's output columns that the reference writes, in order.
fn output_names() -> Vec<String> {
    let mut names = vec!["time".to_string()];
    names.extend((1..=7).map(|j| format!("arm.q[{j}]")));
    names.extend((1..=7).map(|j| format!("arm.qd[{j}]")));
    for finger in FINGER_NAMES {
        names.extend((1..=3).map(|j| format!("hand.{finger}.q[{j}]")));
        names.extend((1..=3).map(|j| format!("hand.{finger}.qd[{j}]")));
    }
    names.push("status".into());
    names
}

fn row_values(t: f64, p: &Pipeline) -> Vec<f64> {
    let row = p.row();
    let mut v = vec![t];
    v.extend_from_slice(&row.pos[..7]);
    v.extend_from_slice(&row.vel[..7]);
    for f in 0..N_FINGERS {
        v.extend_from_slice(&row.pos[7 + f * N_PHALANGES..7 + (f + 1) * N_PHALANGES]);
        v.extend_from_slice(&row.vel[7 + f * N_PHALANGES..7 + (f + 1) * N_PHALANGES]);
    }
    v.push(f64::from(row.status.code()));
    v
}

fn write_csv(path: &PathBuf, header: &[String], rows: &[Vec<f64>]) -> std::io::Result<()> {
    let mut text = header.iter().map(|h| format!("\"{h}\"")).collect::<Vec<_>>().join(",");
    text.push('\n');
    // Booleans (0/1), ADC readings and the status are integers (FMI cross-check rules).
    let integral: Vec<bool> =
        header.iter().map(|h| h.ends_with(".valid") || h.starts_with("glove.bend.") || h == "status").collect();
    for r in rows {
        let line: Vec<String> = r
            .iter()
            .zip(&integral)
            .map(|(x, &i)| if i { format!("{}", *x as i64) } else { format!("{x:?}") })
            .collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    std::fs::write(path, text)
}

/// The glove frame the FMU builds for sample `k`: the recorded data (or the true fingertips), re-stamped.
fn frame(k: usize, glove: &str, recorded: &GloveFrame, truth: &GroundTruth) -> GloveFrame {
    let data = match glove {
        "fingertips" => GloveData::Fingertips { tips: truth.tips },
        _ => recorded.data.clone(),
    };
    GloveFrame { seq: k as u64, t: k as f64 * H, data }
}

fn pose(k: usize, recorded: &TrackerPose) -> TrackerPose {
    TrackerPose { seq: k as u64, t: k as f64 * H, ..*recorded }
}

/// The FMU's input CSV for this run (cross-check form).
fn inputs_csv(
    glove: &str,
    samples: &[(GloveFrame, TrackerPose)],
    truth: &[GroundTruth],
) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut header = vec!["time".to_string()];
    let imu_names: Vec<String> = std::iter::once("hand".to_string())
        .chain(FINGER_NAMES.iter().enumerate().flat_map(|(f, finger)| {
            let segs = if f == 0 { ["metacarpal", "proximal", "distal"] } else { ["proximal", "middle", "distal"] };
            segs.map(|s| format!("{finger}.{s}"))
        }))
        .collect();
    match glove {
        "inertial" => {
            for imu in &imu_names {
                for q in ["gyr", "acc", "mag"] {
                    header.extend((1..=3).map(|k| format!("glove.imu.{imu}.{q}[{k}]")));
                }
                header.push(format!("glove.imu.{imu}.valid"));
            }
        }
        "bend" => header.extend(FINGER_NAMES.iter().map(|f| format!("glove.bend.{f}"))),
        _ => {
            for f in FINGER_NAMES {
                header.extend((1..=3).map(|k| format!("glove.tip.{f}[{k}]")));
            }
        }
    }
    header.extend((1..=3).map(|k| format!("tracker.position[{k}]")));
    header.extend((1..=4).map(|k| format!("tracker.orientation[{k}]")));
    let mut rows = Vec::new();
    for (k, ((g, p), tr)) in samples.iter().zip(truth).enumerate() {
        let mut r = vec![k as f64 * H];
        match (&g.data, glove) {
            (GloveData::Inertial { hand, phalanges }, "inertial") => {
                let imus = std::iter::once(hand).chain(phalanges.iter().flatten());
                for imu in imus {
                    match imu {
                        Some(s) => {
                            r.extend(s.gyr.iter().chain(&s.acc).chain(&s.mag));
                            r.push(1.0);
                        }
                        None => {
                            r.extend([0.0; 9]);
                            r.push(0.0);
                        }
                    }
                }
            }
            (GloveData::Bend { readings }, "bend") => r.extend(readings.iter().map(|&x| f64::from(x))),
            _ => r.extend(tr.tips.iter().flatten()),
        }
        r.extend(p.position);
        r.extend(p.orientation);
        rows.push(r);
    }
    (header, rows)
}

fn read_outputs(path: &PathBuf) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path:?}: {e}"))?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let r: Result<Vec<f64>, _> = line.split(',').map(|c| c.trim().parse::<f64>()).collect();
        rows.push(r.map_err(|e| format!("{path:?}: {e}"))?);
    }
    Ok(rows)
}

/// What the reference run itself measured, at every control period (1 kHz), as `tests/e2e/pipeline.rs` does.
#[derive(Debug, Default)]
struct RunFigures {
    /// Tracker poses handed to the pipeline, and those whose IK converged (position residual < 0.1 mm).
    n_poses: u64,
    n_reachable: u64,
    /// Rows after the first second, and those in which an arm joint ran at 99 % of its velocity or acceleration
    /// limit.
    n_late_rows: u64,
    n_saturated: u64,
}

/// Accuracy of a run against the ground truth, defined as in `tests/e2e/pipeline.rs`: the distance between the
/// tool (forward kinematics of each output row) and the calibrated true hand target at the same instant (the truth
/// interpolated linearly), RMS over the rows after the first second; the lag is the time shift of the target
/// (0-100 ms, 1 ms steps) that minimises that RMS. Also: the tool's rotation error and the robot fingertips' φ
/// against the operator's true φ (RMS at that lag, all fingers), the largest difference of the last row's finger
/// joints to the paper's equal angles of the last sample (clamped into the finger limits), and whether the limits
/// allow tracking (every pose reachable, no arm joint at its limits in 1 % of the late rows or more).
fn accuracy(p: &Pipeline, outputs: &[Vec<f64>], truth: &[GroundTruth], run: &RunFigures) -> Result<String, String> {
    let robot = &p.config().robot;
    let targets: Vec<(f64, Option<_>)> = truth
        .iter()
        .map(|t| (t.t, pose_from_parts(t.hand_position, t.hand_orientation).map(|h| p.calibration().map(&h))))
        .collect();
    let phi_of = |r: &[f64]| -> [f64; N_FINGERS] {
        std::array::from_fn(|f| {
            let base = 15 + f * 6;
            let [dx, dy] = robot.hand.model.fingers[f].tip_in_plane([r[base], r[base + 1], r[base + 2]]);
            dx.atan2(dy)
        })
    };
    let t_skip = truth.first().map_or(0.0, |t| t.t) + 1.0;
    // The target pose, the true φ at time t: linear interpolation between samples (nearest for the rotation).
    let at = |t: f64| {
        let k = targets.partition_point(|(tk, _)| *tk <= t);
        if k == 0 || k >= targets.len() {
            return None;
        }
        let ((t0, p0), (t1, p1)) = (&targets[k - 1], &targets[k]);
        let (p0, p1) = (p0.as_ref()?, p1.as_ref()?);
        let u = (t - t0) / (t1 - t0);
        let position = p0.translation.vector + (p1.translation.vector - p0.translation.vector) * u;
        let rotation = if u < 0.5 { p0.rotation } else { p1.rotation };
        let phi: [f64; N_FINGERS] =
            std::array::from_fn(|f| truth[k - 1].phi[f] + (truth[k].phi[f] - truth[k - 1].phi[f]) * u);
        Some((position, rotation, phi))
    };
    let figures = |lag: f64| {
        let (mut se, mut se_rot, mut se_phi, mut n) = (0.0, 0.0, 0.0, 0usize);
        for r in outputs.iter().filter(|r| r[0] > t_skip) {
            let Some((position, rotation, phi)) = at(r[0] - lag) else { continue };
            let tool = robot.arm.fk(&r[1..8]);
            se += (position - tool.translation.vector).norm_squared();
            se_rot += rotation_distance(&rotation, &tool.rotation).powi(2);
            let robot_phi = phi_of(r);
            se_phi += (0..N_FINGERS).map(|f| (robot_phi[f] - phi[f]).powi(2)).sum::<f64>() / N_FINGERS as f64;
            n += 1;
        }
        let n = n.max(1) as f64;
        ((se / n).sqrt(), (se_rot / n).sqrt(), (se_phi / n).sqrt())
    };
    let rms_m = figures(0.0).0;
    let (lag_s, (rms_lag_removed_m, rot_rad, phi_rad)) = (0..=100)
        .map(|ms| (ms as f64 * 1e-3, figures(ms as f64 * 1e-3)))
        .fold((0.0, (f64::INFINITY, 0.0, 0.0)), |a, b| if b.1.0 < a.1.0 { b } else { a });
    let last_row = outputs.last().ok_or("no output rows")?;
    let last = truth.last().ok_or("no samples")?;
    let angles = Retargeter::new(&robot.hand.model)
        .and_then(|r| r.retarget(last.phi))
        .map_err(|e| format!("retargeting the last sample: {e}"))?;
    let limits = robot.hand.limits;
    let mut finger_err = 0.0f64;
    for (f, a) in angles.iter().enumerate() {
        let want = a.theta.clamp(limits.min, limits.max);
        for j in 0..N_PHALANGES {
            finger_err = finger_err.max((last_row[15 + f * 6 + j] - want).abs());
        }
    }
    let reachable = run.n_reachable as f64 / run.n_poses.max(1) as f64;
    let saturated = run.n_saturated as f64 / run.n_late_rows.max(1) as f64;
    let mut s = String::new();
    let _ = write!(
        s,
        "{{\"tool_position_rms_m\": {rms_m:?}, \"lag_s\": {lag_s:?}, \"tool_position_rms_lag_removed_m\": \
         {rms_lag_removed_m:?}, \"tool_rotation_rms_rad\": {rot_rad:?}, \"finger_phi_rms_rad\": {phi_rad:?}, \
         \"finger_error_last_rad\": {finger_err:?}, \"reachable\": {reachable:?}, \"saturated\": {saturated:?}, \
         \"limits_allow\": {}, \"rows\": {}}}",
        reachable == 1.0 && saturated < 0.01,
        outputs.len()
    );
    Ok(s)
}

/// The bend calibration fitted on the calibration recording in `dir` (frames with the true joint angles).
fn bend_calibration(dir: &std::path::Path, hand: &HandModel) -> Result<BendCalibration, String> {
    let sensors = csv::read_sensors_path(&dir.join("calibration-sensors.csv")).map_err(|e| e.to_string())?;
    let truth = csv::read_truth_path(&dir.join("calibration-truth.csv")).map_err(|e| e.to_string())?;
    let recording: Vec<_> = sensors.into_iter().zip(truth).map(|((frame, _), t)| (frame, t.joints)).collect();
    fit_bend_calibration(hand, &recording).map_err(|e| format!("bend calibration: {e}"))
}

/// A recording: the glove frame and tracker pose of every sample.
type Samples = Vec<(GloveFrame, TrackerPose)>;

/// Samples from the emulator: `SCENARIO,SECONDS,SEED,GLOVE`.
fn emulated(spec: &str) -> Result<(Samples, Vec<GroundTruth>), String> {
    let parts: Vec<&str> = spec.split(',').collect();
    let [scenario, seconds, seed, glove] = parts[..] else { return Err(format!("bad --emulate {spec:?}")) };
    let config = EmulatorConfig {
        scenario: scenario.parse().map_err(|e| format!("{e}"))?,
        glove: glove.parse().map_err(|e| format!("{e}"))?,
        seconds: seconds.parse().map_err(|e| format!("{e}"))?,
        seed: seed.parse().map_err(|e| format!("{e}"))?,
        ..Default::default()
    };
    let samples: Vec<_> = Emulator::new(config).map_err(|e| e.to_string())?.collect();
    Ok((samples.iter().map(|s| (s.frame.clone(), s.pose)).collect(), samples.into_iter().map(|s| s.truth).collect()))
}

fn main() -> Result<(), String> {
    let a = args()?;
    let (mut samples, mut truth) = match (&a.emulate, &a.sensors, &a.truth) {
        (Some(spec), _, _) => emulated(spec)?,
        (None, Some(sensors), Some(truth)) => (
            csv::read_sensors_path(sensors).map_err(|e| e.to_string())?,
            csv::read_truth_path(truth).map_err(|e| e.to_string())?,
        ),
        _ => return Err("give --sensors and --truth, or --emulate".into()),
    };
    if samples.len() != truth.len() {
        return Err(format!("{} sensor rows but {} truth rows", samples.len(), truth.len()));
    }
    let n_recorded = samples.len();
    // The held inputs after the recording: the last sample again (re-stamped when it is pushed).
    let n_hold = (a.hold_s / H).round() as usize;
    if let (Some(s), Some(t)) = (samples.last().cloned(), truth.last().cloned()) {
        samples.extend(std::iter::repeat_n(s, n_hold));
        truth.extend(std::iter::repeat_n(t, n_hold));
    }
    let robot = Robot::preset(&a.robot).map_err(|e| e.to_string())?;
    let hand = HandModel::human(0.19).map_err(|e| e.to_string())?;
    let bend = a.bend_calibration.as_ref().map(|dir| bend_calibration(dir, &hand)).transpose()?;
    let config = PipelineConfig::calibrated(robot, hand, None, bend.clone());
    let mut pipeline = Pipeline::new(config).map_err(|e| e.to_string())?;
    let period = pipeline.control_period_s();
    let n_arm = pipeline.n_arm_joints();
    let arm_limits = pipeline.config().robot.arm.limits();
    let mut run = RunFigures::default();
    let mut window: Option<Vec<TrackerPose>> = (a.calibration == "fit").then(Vec::new);
    let mut rows = vec![row_values(0.0, &pipeline)];
    let mut ticks = 0u64;
    for (k, ((g, p), tr)) in samples.iter().zip(&truth).enumerate() {
        let _ = pipeline.push_glove(&frame(k, &a.glove, g, tr));
        let pose = pose(k, p);
        let mut push = true;
        if let Some(poses) = &mut window {
            if poses.first().is_none_or(|first| pose.t <= first.t + FIT_DURATION_S + 1e-9) {
                poses.push(pose);
                push = false;
            } else {
                pipeline.calibrate(poses).map_err(|e| format!("calibration: {e}"))?;
                window = None;
            }
        }
        if push && pipeline.push_pose(&pose).is_ok() {
            run.n_poses += 1;
            run.n_reachable += u64::from(pipeline.ik_residual()[0] < 1e-4);
        }
        let end = (k + 1) as f64 * H;
        while (ticks + 1) as f64 * period <= end + 1e-6 * period {
            let row = pipeline.step();
            ticks += 1;
            if row.t > 1.0 && k < n_recorded {
                run.n_late_rows += 1;
                let at_limit = row.vel[..n_arm].iter().zip(&row.acc[..n_arm]).zip(&arm_limits);
                run.n_saturated += u64::from(
                    at_limit.into_iter().any(|((v, a), l)| v.abs() >= 0.99 * l.max_vel || a.abs() >= 0.99 * l.max_acc),
                );
            }
        }
        rows.push(row_values(end, &pipeline));
    }
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    }
    write_csv(&a.out, &output_names(), &rows).map_err(|e| e.to_string())?;
    if let Some(path) = &a.inputs {
        let (header, rows) = inputs_csv(&a.glove, &samples, &truth);
        write_csv(path, &header, &rows).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &a.start_values {
        let mut json = format!(
            "{{\"glove.kind\": {:?}, \"robot\": {:?}, \"calibration.mode\": {:?}",
            a.glove, a.robot, a.calibration
        );
        if let Some(bend) = &bend {
            json.push_str(", \"bend.calibrated\": true");
            for (finger, poly) in FINGER_NAMES.iter().zip(&bend.phi) {
                let p = BendFinger::from_polynomial(poly);
                let _ = write!(
                    json,
                    ", \"bend.{finger}.centre\": {:?}, \"bend.{finger}.half_span\": {:?}",
                    p.centre, p.half_span
                );
                for (k, c) in p.phi.iter().enumerate() {
                    let _ = write!(json, ", \"bend.{finger}.phi[{}]\": {c:?}", k + 1);
                }
            }
        }
        json.push('}');
        std::fs::write(path, json).map_err(|e| e.to_string())?;
    }
    if let Some(dir) = &a.cross_check {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        let (header, in_rows) = inputs_csv(&a.glove, &samples, &truth);
        write_csv(&dir.join("teleglove_in.csv"), &header, &in_rows).map_err(|e| e.to_string())?;
        write_csv(&dir.join("teleglove_ref.csv"), &output_names(), &rows).map_err(|e| e.to_string())?;
        let stop = samples.len() as f64 * H;
        let opt =
            format!("StartTime, 0.0\nStopTime, {stop:?}\nStepSize, {H:?}\nRelTol, 1e-6\nOutputIntervalLength, {H:?}\n");
        std::fs::write(dir.join("teleglove_ref.opt"), opt).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &a.accuracy {
        let outputs = read_outputs(path)?;
        println!("{}", accuracy(&pipeline, &outputs, &truth[..n_recorded], &run)?);
    }
    Ok(())
}
