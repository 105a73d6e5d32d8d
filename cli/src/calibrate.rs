//! `teleglove calibrate`: one operator's calibration fitted from a calibration recording, into a versioned JSON
//! file (`teleglove_core::pipeline::SavedCalibration`) that `bridge --calibration` and `plan --calibration` load.
//!
//! The recording is a directory as `teleglove emulate --with-calibration --out DIR` writes it (or its
//! `sensors.csv`): the workspace mapping is fitted on the tracker poses of its first `--hold` seconds (the operator
//! holding still, as the online fit does), and for a bend glove the polynomials on `calibration-sensors.csv` with
//! `calibration-truth.csv` beside it.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use teleglove_core::{
    frame::{GloveData, GloveFrame, N_FINGERS, N_PHALANGES, TrackerPose},
    glove::BendCalibration,
    hand::HandModel,
    pipeline::{PipelineConfig, SavedCalibration, fit_bend_calibration},
    robot::Robot,
};

/// Arguments of `teleglove calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The calibration recording: a directory with `sensors.csv` (and, for a bend glove,
    /// `calibration-sensors.csv` and `calibration-truth.csv`), or a sensor CSV file.
    #[arg(long)]
    pub recording: PathBuf,
    /// The operator's name (kept in the file).
    #[arg(long)]
    pub operator: String,
    /// The robot the mapping is for: a preset (paper, iiwa14, panda), a robot file or a URDF.
    #[arg(long, default_value = "paper")]
    pub robot: String,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// The operator's hand length, m.
    #[arg(long, default_value_t = teleglove_glove_emulator::DEFAULT_HAND_LENGTH_M)]
    pub hand_length: f64,
    /// How long the operator holds still at the start of the recording, s (the poses the mapping is fitted on).
    #[arg(long, default_value_t = 0.1)]
    pub hold: f64,
    /// The file to write.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let robot = args.links.load(&args.robot)?;
    let hand = HandModel::human(args.hand_length).context("--hand-length")?;
    let sensors = if args.recording.is_dir() { args.recording.join("sensors.csv") } else { args.recording.clone() };
    let samples = teleglove_glove_emulator::csv::read_sensors_path(&sensors)
        .with_context(|| format!("cannot read the recording {}", sensors.display()))?;
    let Some(first) = samples.first() else { bail!("{} holds no samples", sensors.display()) };
    let bend = match first.0.data {
        GloveData::Bend { .. } => {
            let path = sensors.with_file_name("calibration-sensors.csv");
            Some(fit_bend(&path, &hand).with_context(|| {
                format!("a bend glove needs its calibration recording {} (emulate --with-calibration)", path.display())
            })?)
        }
        _ => None,
    };
    let t0 = first.1.t;
    let reference: Vec<TrackerPose> = samples.iter().take_while(|s| s.1.t <= t0 + args.hold).map(|s| s.1).collect();
    let mut config = PipelineConfig::calibrated(robot.clone(), hand, None, bend.clone());
    let calibration = config
        .fit_calibration(&reference)
        .with_context(|| format!("cannot fit the mapping on the first {} s of {}", args.hold, sensors.display()))?
        .clone();
    let saved = SavedCalibration::new(&args.operator, &robot, args.hand_length, calibration, bend);
    std::fs::write(&args.out, serde_json::to_string_pretty(&saved)?)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    tracing::info!(
        operator = %args.operator,
        robot = %robot.name,
        "calibration fitted on {} tracker poses (scale {:.4}){}, written to {}",
        reference.len(),
        saved.calibration.scale,
        if saved.bend.is_some() { " with the bend polynomials" } else { "" },
        args.out.display()
    );
    println!("{}", serde_json::json!({ "out": args.out, "operator": args.operator, "robot": robot.name }));
    Ok(())
}

/// A calibration file for `robot`: read, parsed, and checked (version first, so that a file of another version
/// says so rather than failing to parse), by the core's one loader (`SavedCalibration::from_json`, which the FMU's
/// `calibration.file` uses too).
pub fn load(path: &Path, robot: &Robot) -> anyhow::Result<SavedCalibration> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    SavedCalibration::from_json(&text, robot).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// The bend polynomials fitted on a calibration recording (`*sensors*.csv`, with the joint angles in the truth
/// file beside it).
pub fn fit_bend(path: &Path, hand: &HandModel) -> anyhow::Result<BendCalibration> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    let truth_path = path.with_file_name(name.replacen("sensors", "truth", 1));
    let sensors = teleglove_glove_emulator::csv::read_sensors_path(path)
        .with_context(|| format!("cannot read the calibration recording {}", path.display()))?;
    let truth = teleglove_glove_emulator::csv::read_truth_path(&truth_path).with_context(|| {
        format!("cannot read {} (the joint angles during the calibration recording)", truth_path.display())
    })?;
    if sensors.len() != truth.len() {
        bail!("{} has {} rows but {} has {}", path.display(), sensors.len(), truth_path.display(), truth.len());
    }
    let recording: Vec<(GloveFrame, [[f64; N_PHALANGES]; N_FINGERS])> =
        sensors.into_iter().zip(truth).map(|((frame, _), truth)| (frame, truth.joints)).collect();
    fit_bend_calibration(hand, &recording)
        .with_context(|| format!("cannot fit the bend calibration on {}", path.display()))
}
