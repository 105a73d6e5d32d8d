//! The Rust reference for the FMU tests and the cross-check artefacts: runs `teleglove_core::pipeline::Pipeline`
//! directly (not through the FMU) over an emulator recording, with the FMU's co-simulation semantics, and writes
//! the outputs the FMU must reproduce.
//!
//! ```text
//! cargo run -p teleglove-fmu --example reference -- --sensors rec/sensors.csv --truth rec/truth.csv \
//!     --glove inertial|bend|fingertips --out ref.csv [--inputs in.csv] [--accuracy fmu_out.csv]
//! ```
//!
//! Semantics (those of `fmi2DoStep`, see ARCHITECTURE.md): sample `k` of the recording is the input of the
//! communication step `[k h, (k + 1) h]` with `h = 0.01 s`; it is pushed as one glove frame and one tracker pose
//! stamped `t = k h` with sequence number `k`, then the pipeline steps every control period up to `(k + 1) h`. Row 0
//! of the output is the initial state at `t = 0`. With `--glove fingertips` the glove frame holds the ground truth
//! fingertips of `truth.csv`.
//!
//! `--inputs` also writes the FMU's input CSV (cross-check form: `time` and the input variables' names).
//! `--emulate SCENARIO,SECONDS,SEED,GLOVE` takes the samples from the emulator in process instead of files.
//! `--cross-check DIR` writes the FMI cross-check artefacts `teleglove_in.csv`, `teleglove_ref.csv` and
//! `teleglove_ref.opt` (for the FMU's default parameters).
//! `--fit-calibration FILE` fits the operator-to-robot calibration on the first 0.2 s of tracker poses (the
//! operator holding still) against the robot's home pose, uses it, and writes it to FILE as the FMU's
//! `calibration.*` start values (JSON).
//! `--accuracy FILE` computes the accuracy figures from FILE (an output CSV of the FMU in the same columns as
//! `--out`) against the ground truth, and prints them as one JSON line.

use std::{fmt::Write as _, path::PathBuf};

use teleglove_core::{
    frame::{FINGER_NAMES, GloveData, GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose},
    geometry::{pose_from_parts, rotation_distance},
    hand::HandModel,
    pipeline::{Calibration, Pipeline, PipelineConfig, default_home, robot_reference},
    robot::Robot,
};
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GroundTruth, csv};

/// The communication step, s.
const H: f64 = 0.01;

struct Args {
    sensors: Option<PathBuf>,
    truth: Option<PathBuf>,
    emulate: Option<String>,
    cross_check: Option<PathBuf>,
    glove: String,
    out: PathBuf,
    inputs: Option<PathBuf>,
    accuracy: Option<PathBuf>,
    calibration: Option<PathBuf>,
}

fn args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let (mut sensors, mut truth, mut glove, mut out, mut inputs, mut accuracy) = (None, None, None, None, None, None);
    let mut calibration = None;
    let (mut emulate, mut cross_check) = (None, None);
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--sensors" => sensors = Some(PathBuf::from(value()?)),
            "--truth" => truth = Some(PathBuf::from(value()?)),
            "--glove" => glove = Some(value()?),
            "--out" => out = Some(PathBuf::from(value()?)),
            "--inputs" => inputs = Some(PathBuf::from(value()?)),
            "--accuracy" => accuracy = Some(PathBuf::from(value()?)),
            "--fit-calibration" => calibration = Some(PathBuf::from(value()?)),
            "--emulate" => emulate = Some(value()?),
            "--cross-check" => cross_check = Some(PathBuf::from(value()?)),
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    Ok(Args {
        sensors,
        truth,
        emulate,
        cross_check,
        glove: glove.ok_or("--glove is required")?,
        out: out.ok_or("--out is required")?,
        inputs,
        accuracy,
        calibration,
    })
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

/// Accuracy of a run against the ground truth: the tool's position against the calibrated true hand target
/// (RMS at the lag that minimises it, lag searched over 0..=20 communication steps), and the robot fingertips'
/// polar angles against the operator's true φ (RMS over all fingers, same lag).
fn accuracy(p: &Pipeline, outputs: &[Vec<f64>], truth: &[GroundTruth]) -> String {
    let robot = &p.config().robot;
    let targets: Vec<_> = truth
        .iter()
        .map(|t| pose_from_parts(t.hand_position, t.hand_orientation).map(|h| p.calibration().map(&h)))
        .collect();
    let tools: Vec<_> = outputs.iter().map(|r| robot.arm.fk(&r[1..8])).collect();
    let phis: Vec<[f64; N_FINGERS]> = outputs
        .iter()
        .map(|r| {
            std::array::from_fn(|f| {
                let base = 15 + f * 6;
                let [dx, dy] = robot.hand.model.fingers[f].tip_in_plane([r[base], r[base + 1], r[base + 2]]);
                dx.atan2(dy)
            })
        })
        .collect();
    let mut best = (f64::INFINITY, 0usize, 0.0, 0.0);
    for lag in 0..=20usize {
        let (mut se, mut se_rot, mut se_phi, mut n) = (0.0, 0.0, 0.0, 0usize);
        // Output row k + 1 reflects sample k; with a lag, row k + 1 + lag is compared with sample k.
        for (k, target) in targets.iter().enumerate() {
            let (Some(target), Some(tool)) = (target, tools.get(k + 1 + lag)) else { continue };
            se += (target.translation.vector - tool.translation.vector).norm_squared();
            se_rot += rotation_distance(&target.rotation, &tool.rotation).powi(2);
            let phi = &phis[k + 1 + lag];
            se_phi += (0..N_FINGERS).map(|f| (phi[f] - truth[k].phi[f]).powi(2)).sum::<f64>() / N_FINGERS as f64;
            n += 1;
        }
        let n = n.max(1) as f64;
        let rms = (se / n).sqrt();
        if rms < best.0 {
            best = (rms, lag, (se_rot / n).sqrt(), (se_phi / n).sqrt());
        }
    }
    let mut s = String::new();
    let _ = write!(
        s,
        "{{\"tool_position_rms_m\": {:?}, \"lag_s\": {:?}, \"tool_rotation_rms_rad\": {:?}, \"finger_phi_rms_rad\": {:?}, \
         \"rows\": {}}}",
        best.0,
        best.1 as f64 * H,
        best.2,
        best.3,
        outputs.len()
    );
    s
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
    let (samples, truth) = match (&a.emulate, &a.sensors, &a.truth) {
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
    let robot = Robot::preset("paper").map_err(|e| e.to_string())?;
    let hand = HandModel::human(0.19).map_err(|e| e.to_string())?;
    let mut config = PipelineConfig::new(robot, hand);
    if let Some(path) = &a.calibration {
        let home = default_home(&config.robot.arm.limits());
        let still: Vec<TrackerPose> = samples.iter().take(20).map(|(_, p)| *p).collect();
        let c = Calibration::fit(&still, &config.operator, &robot_reference(&config.robot, &home))
            .map_err(|e| format!("calibration: {e}"))?;
        let mut json = String::from("{\"calibration.nominal\": false");
        let fields: [(&str, &[f64]); 5] = [
            ("eyes_rotation", &c.eyes_rotation),
            ("operator_shoulder", &c.operator_shoulder),
            ("robot_shoulder", &c.robot_shoulder),
            ("scale", std::slice::from_ref(&c.scale)),
            ("hand_to_tool", &c.hand_to_tool),
        ];
        for (name, values) in fields {
            if values.len() == 1 {
                let _ = write!(json, ", \"calibration.{name}\": {:?}", values[0]);
            } else {
                for (k, v) in values.iter().enumerate() {
                    let _ = write!(json, ", \"calibration.{name}[{}]\": {v:?}", k + 1);
                }
            }
        }
        json.push('}');
        std::fs::write(path, json).map_err(|e| e.to_string())?;
        config.calibration = Some(c);
    }
    let mut pipeline = Pipeline::new(config).map_err(|e| e.to_string())?;
    let period = pipeline.control_period_s();
    let mut rows = vec![row_values(0.0, &pipeline)];
    let mut ticks = 0u64;
    for (k, ((g, p), tr)) in samples.iter().zip(&truth).enumerate() {
        let _ = pipeline.push_glove(&frame(k, &a.glove, g, tr));
        let _ = pipeline.push_pose(&pose(k, p));
        let end = (k + 1) as f64 * H;
        while (ticks + 1) as f64 * period <= end + 1e-6 * period {
            pipeline.step();
            ticks += 1;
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
        println!("{}", accuracy(&pipeline, &outputs, &truth));
    }
    Ok(())
}
