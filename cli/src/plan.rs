//! `teleglove plan`: runs the copy-control pipeline offline over a glove recording and writes the joint trajectory.
//!
//! Input: a sensor file in the emulator's CSV format (`teleglove emulate` writes one; see
//! `teleglove_glove_emulator::csv`): glove frames and tracker poses with their time stamps.
//!
//! A bend-glove recording needs the glove's bend calibration (`--bend-calibration FILE`):
//! - a calibration recording, `calibration-sensors.csv` (what `teleglove emulate --with-calibration` writes), with
//!   the operator's joint angles during it in the truth file beside it (`calibration-truth.csv`: the name with
//!   `sensors` replaced by `truth`); the polynomials are fitted on it (`pipeline::fit_bend_calibration`);
//! - or a fitted calibration, a JSON file of `glove::BendCalibration` (`--save-bend-calibration` writes one).
//!
//! Without the option, a bend recording is calibrated from `calibration-sensors.csv` in the recording's
//! directory when it is there (the command says so), and is refused otherwise.
//!
//! Output, `trajectory.csv`: a header row, then one row per control period from the first input's time stamp
//! (row 0 is the initial state) until `--tail` seconds after the last input. Columns: `t_s` (s), then for every arm
//! joint and then every finger joint (`thumb_cmc, thumb_mcp, thumb_ip, index_mcp, index_pip, index_dip, ...,
//! little_dip`) the three columns `<joint>_pos` (rad), `<joint>_vel` (rad/s), `<joint>_acc` (rad/s²), and last
//! `status`: `waiting` (no input yet), `tracking`, `limited` (a target was clamped into the joint limits),
//! `rejected` (a bad input was dropped since the previous row), `unreachable` (the hand is out of the arm's
//! reach: closest reachable pose) or `stale` (no good input for the stale timeout: stopping or stopped). Numbers
//! are written in Rust's shortest round-trip form. Every row is checked against the safety invariants before it is
//! written; a violation is an error.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use teleglove_core::frame::{GloveData, TrackerPose};
use teleglove_core::glove::BendCalibration;
use teleglove_core::hand::HandModel;
use teleglove_core::pipeline::invariants::{InvariantChecker, Tolerance};
use teleglove_core::pipeline::{FingerMode, Pipeline, PipelineConfig, RowStatus};

/// Arguments of `teleglove plan`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The glove recording: a sensor CSV file in the emulator's format, or an MCAP recording (`teleglove record`,
    /// the demo's `session.mcap`: its glove frames paired with its poses).
    #[arg(long)]
    pub glove: PathBuf,
    /// The robot: a preset (paper, iiwa14, panda), a robot file (`*.toml`) or a URDF (`*.urdf`, with
    /// `--base-link` and `--tip-link`).
    #[arg(long, default_value = "paper")]
    pub robot: String,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// The operator's hand file (TOML, as hands/human-default.toml); default: the emulator's human hand.
    #[arg(long)]
    pub hand: Option<PathBuf>,
    /// Where to write the trajectory CSV.
    #[arg(long)]
    pub out: PathBuf,
    /// A saved calibration (`teleglove calibrate`): its mapping and bend polynomials instead of the online fit.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Also draw the joint positions against time into this PNG file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Control rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub control_rate: f64,
    /// Finger method: paper (equal joint angles keeping the fingertip's polar angle) or per-joint.
    #[arg(long, default_value = "paper", value_parser = ["paper", "per-joint"])]
    pub fingers: String,
    /// Stop the robot after this long without a good input, s.
    #[arg(long, default_value_t = 0.1)]
    pub stale_timeout: f64,
    /// The expected glove and tracker rate, Hz (the pipeline's input period is its inverse); default: from the
    /// median time between the recording's frames. `bridge --input-rate` is the same setting.
    #[arg(long)]
    pub input_rate: Option<f64>,
    /// Calibrate from the first this many seconds of the recording: the operator's shoulder maps onto the
    /// robot's, and the operator's pose then onto a reference configuration with margin in every direction,
    /// where the robot starts (0: the nominal calibration, an outstretched arm palm down).
    #[arg(long, default_value_t = 0.1)]
    pub calibrate_s: f64,
    /// Keep planning this long after the last input (to show the stop), s.
    #[arg(long, default_value_t = 0.5)]
    pub tail: f64,
    /// The bend glove's calibration: a calibration recording (`calibration-sensors.csv`, with
    /// `calibration-truth.csv` beside it) or a fitted calibration (JSON). Default for a bend recording:
    /// `calibration-sensors.csv` next to it.
    #[arg(long)]
    pub bend_calibration: Option<PathBuf>,
    /// Also write the bend calibration in use to this JSON file (reusable with --bend-calibration).
    #[arg(long)]
    pub save_bend_calibration: Option<PathBuf>,
    #[command(flatten)]
    pub guard: crate::guard_args::GuardArgs,
}

/// The bend calibration for a recording: from `--bend-calibration`, or `calibration-sensors.csv` beside a bend
/// recording; `None` for other gloves without the option.
fn bend_calibration(args: &Args, hand: &HandModel, bend_recording: bool) -> anyhow::Result<Option<BendCalibration>> {
    let path = match &args.bend_calibration {
        Some(path) => path.clone(),
        None if bend_recording => {
            let beside = args.glove.with_file_name("calibration-sensors.csv");
            if !beside.is_file() {
                bail!(
                    "{} is a bend-glove recording and needs its bend calibration: give --bend-calibration FILE (a \
                     calibration recording, as `teleglove emulate --with-calibration` writes, or a JSON calibration)",
                    args.glove.display()
                );
            }
            println!("bend calibration fitted on {} (the recording beside the glove file)", beside.display());
            beside
        }
        None => return Ok(None),
    };
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let bend: BendCalibration =
            serde_json::from_str(&text).with_context(|| format!("bend calibration {}", path.display()))?;
        return Ok(Some(bend));
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    if !name.contains("sensors") {
        bail!(
            "--bend-calibration {}: expected a `*sensors*.csv` calibration recording or a .json file",
            path.display()
        );
    }
    Ok(Some(crate::calibrate::fit_bend(&path, hand)?))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.control_rate.is_finite() && args.control_rate > 0.0) {
        bail!("--control-rate must be positive, got {}", args.control_rate);
    }
    if !(args.tail.is_finite() && args.tail >= 0.0) {
        bail!("--tail must be finite and not negative, got {}", args.tail);
    }
    let robot = args.links.load(&args.robot)?;
    let operator_hand = match &args.hand {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            HandModel::from_toml_str(&text).with_context(|| format!("hand file {}", path.display()))?
        }
        None => HandModel::human(teleglove_glove_emulator::DEFAULT_HAND_LENGTH_M)?,
    };
    let samples = if args.glove.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap")) {
        crate::replay::samples(&args.glove)?
    } else {
        teleglove_glove_emulator::csv::read_sensors_path(&args.glove)
            .with_context(|| format!("cannot read the glove recording {}", args.glove.display()))?
    };
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        bail!("{} holds no samples", args.glove.display());
    };
    let (t_first, t_last) = (first.0.t, last.0.t);
    if !(t_first.is_finite() && t_last.is_finite() && t_last >= t_first) {
        bail!("the recording's time stamps are not finite and increasing ({t_first} s .. {t_last} s)");
    }

    let bend_recording = matches!(first.0.data, GloveData::Bend { .. });
    let saved = args.calibration.as_ref().map(|p| crate::calibrate::load(p, &robot)).transpose()?;
    let bend = match saved.as_ref().and_then(|s| s.bend.clone()) {
        Some(bend) => Some(bend),
        None => bend_calibration(&args, &operator_hand, bend_recording)?,
    };
    if let (Some(bend), Some(path)) = (&bend, &args.save_bend_calibration) {
        std::fs::write(path, serde_json::to_string_pretty(bend)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("bend calibration written to {}", path.display());
    }
    let safety = args.guard.safety(&robot)?;
    let mut config =
        PipelineConfig::calibrated(robot, operator_hand, saved.as_ref().map(|s| s.calibration.clone()), bend);
    config.safety = safety;
    config.control_period_s = 1.0 / args.control_rate;
    config.start_time_s = t_first;
    config.stale_timeout_s = args.stale_timeout;
    config.finger_mode = if args.fingers == "per-joint" { FingerMode::PerJoint } else { FingerMode::Paper };
    config.input_period_s = match args.input_rate {
        Some(hz) if hz.is_finite() && hz > 0.0 => 1.0 / hz,
        Some(hz) => bail!("--input-rate must be positive, got {hz}"),
        None => median_period(&samples.iter().map(|s| s.0.t).collect::<Vec<_>>()).unwrap_or(0.01),
    };
    if args.calibrate_s > 0.0 && saved.is_none() {
        let reference: Vec<TrackerPose> =
            samples.iter().take_while(|s| s.1.t <= t_first + args.calibrate_s).map(|s| s.1).collect();
        config
            .fit_calibration(&reference)
            .with_context(|| format!("cannot calibrate from the first {} s of the recording", args.calibrate_s))?;
    }
    let mut pipeline = Pipeline::new(config).context("cannot build the pipeline")?;

    let mut out = csv::Writer::from_path(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut header = vec!["t_s".to_string()];
    for name in pipeline.joint_names() {
        header.extend([format!("{name}_pos"), format!("{name}_vel"), format!("{name}_acc")]);
    }
    header.push("status".into());
    out.write_record(&header)?;

    let mut checker = InvariantChecker::new(pipeline.joint_limits(), pipeline.control_period_s(), Tolerance::default());
    // With a guard, every row is also checked against the collision margin, and the workspace is printed.
    let margin = pipeline.config().safety.as_ref().map(|s| s.safety_margin_m);
    if let (Some(model), Some(margin)) = (pipeline.collision_model().cloned(), margin) {
        println!(
            "collision guard: margin {margin} m, {} checked pairs, workspace {:?}",
            model.n_pairs(),
            pipeline.workspace()
        );
        checker = checker.with_collision(model, margin);
    }
    let n_rows = ((t_last - t_first + args.tail) * args.control_rate).ceil() as u64;
    let progress = indicatif::ProgressBar::new(n_rows);
    progress.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} rows ({eta} left)")
            .expect("the progress template is valid"),
    );
    let mut plot = args.plot.as_ref().map(|_| PlotData::new(pipeline.joint_names(), pipeline.n_arm_joints()));
    let mut status_counts = [0u64; RowStatus::ALL.len()];
    let mut record: Vec<String> = Vec::with_capacity(header.len());
    let mut next_sample = 0;
    let mut n_rejected_inputs = 0u64;
    let mut min_manipulability = f64::INFINITY;
    for row_idx in 0..=n_rows {
        if row_idx > 0 {
            // Every input stamped up to this period's end is pushed before the period is stepped.
            let now = pipeline.time_s() + pipeline.control_period_s();
            while next_sample < samples.len() && samples[next_sample].0.t <= now + 1e-9 {
                let (frame, pose) = &samples[next_sample];
                n_rejected_inputs += u64::from(pipeline.push_glove(frame).is_err());
                n_rejected_inputs += u64::from(pipeline.push_pose(pose).is_err());
                next_sample += 1;
            }
            pipeline.step();
            progress.inc(1);
        }
        let row = pipeline.row();
        checker
            .check(row.t, &row.pos, &row.vel, &row.acc)
            .with_context(|| format!("safety invariant broken at t = {} s", row.t))?;
        status_counts[usize::from(row.status.code())] += 1;
        min_manipulability = min_manipulability.min(pipeline.manipulability());
        let row = pipeline.row();
        record.clear();
        record.push(row.t.to_string());
        for idx in 0..row.pos.len() {
            record.extend([row.pos[idx].to_string(), row.vel[idx].to_string(), row.acc[idx].to_string()]);
        }
        record.push(row.status.as_str().to_string());
        out.write_record(&record)?;
        if let Some(plot) = &mut plot {
            plot.push(row.t, &row.pos);
        }
    }
    out.flush()?;
    progress.finish_and_clear();

    let stats = pipeline.stats();
    println!(
        "{} rows ({:.3} s at {} Hz) for {} joints written to {}",
        n_rows + 1,
        n_rows as f64 / args.control_rate,
        args.control_rate,
        pipeline.joint_names().len(),
        args.out.display()
    );
    println!(
        "inputs: {} samples; glove frames accepted {} rejected {}; tracker poses accepted {} rejected {} \
         (unreachable {}); stale stops {}",
        samples.len(),
        stats.n_glove_frames,
        stats.n_glove_rejected,
        stats.n_poses,
        stats.n_poses_rejected,
        stats.n_unreachable,
        stats.n_stale_stops
    );
    let summary: Vec<String> =
        RowStatus::ALL.iter().zip(status_counts).map(|(s, c)| format!("{} {c}", s.as_str())).collect();
    println!("row status: {}", summary.join(", "));
    println!(
        "safety invariants held on every row (largest |jerk| / limit {:.3}); arm plans {} (refused {}), finger \
         plans {} (refused {})",
        checker.max_jerk_ratio(),
        stats.arm.n_plans,
        stats.arm.n_refused_plans,
        stats.fingers.n_plans,
        stats.fingers.n_refused_plans
    );
    println!(
        "smallest manipulability of the commanded arm configurations: {min_manipulability:.3e} (√det(J Jᵀ), the \
         linear rows over the arm's reach; 0 at a singular configuration)"
    );
    if n_rejected_inputs > 0 {
        tracing::warn!("{n_rejected_inputs} inputs were rejected; the rows with status `rejected` follow them");
    }
    if let (Some(plot), Some(path)) = (plot, &args.plot) {
        plot.draw(path).with_context(|| format!("cannot draw {}", path.display()))?;
        println!("plot written to {}", path.display());
    }
    Ok(())
}

/// The median of the positive differences of consecutive time stamps, s.
fn median_period(t: &[f64]) -> Option<f64> {
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|d| d.is_finite() && *d > 0.0).collect();
    if dt.is_empty() {
        return None;
    }
    dt.sort_by(f64::total_cmp);
    Some(dt[dt.len() / 2])
}

/// The positions to draw, thinned to at most [`PlotData::MAX_POINTS`] per joint.
struct PlotData {
    names: Vec<String>,
    n_arm: usize,
    t: Vec<f64>,
    pos: Vec<Vec<f64>>,
    n_seen: u64,
}

impl PlotData {
    const MAX_POINTS: u64 = 4000;
    fn new(names: &[String], n_arm: usize) -> PlotData {
        PlotData { names: names.to_vec(), n_arm, t: Vec::new(), pos: vec![Vec::new(); names.len()], n_seen: 0 }
    }

    fn stride(&self) -> u64 {
        let mut stride = 1;
        while self.n_seen / stride >= Self::MAX_POINTS * 2 {
            stride *= 2;
        }
        stride
    }

    fn push(&mut self, t: f64, pos: &[f64]) {
        let stride = self.stride();
        if self.n_seen.is_multiple_of(stride) {
            if self.t.len() as u64 >= 2 * Self::MAX_POINTS {
                let keep = |v: &mut Vec<f64>| {
                    let thinned: Vec<f64> = v.iter().step_by(2).copied().collect();
                    *v = thinned;
                };
                keep(&mut self.t);
                self.pos.iter_mut().for_each(keep);
            }
            self.t.push(t);
            for (series, q) in self.pos.iter_mut().zip(pos) {
                series.push(*q);
            }
        }
        self.n_seen += 1;
    }

    fn draw(&self, path: &Path) -> anyhow::Result<()> {
        use plotters::prelude::*;
        // The font is embedded, so text renders the same with or without system fonts.
        plotters::style::register_font("sans-serif", FontStyle::Normal, include_bytes!("../assets/DejaVuSans.ttf"))
            .map_err(|_| anyhow::anyhow!("the embedded font cannot be loaded"))?;
        let root = BitMapBackend::new(path, (1400, 1000)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically(500);
        let t0 = *self.t.first().unwrap_or(&0.0);
        let t1 = self.t.last().copied().unwrap_or(1.0).max(t0 + 1e-3);
        let groups = [("arm joints", 0..self.n_arm, &top), ("finger joints", self.n_arm..self.names.len(), &bottom)];
        for (title, range, area) in groups {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for series in &self.pos[range.clone()] {
                for q in series {
                    lo = lo.min(*q);
                    hi = hi.max(*q);
                }
            }
            if !(lo.is_finite() && hi.is_finite()) {
                (lo, hi) = (-1.0, 1.0);
            }
            let pad = 0.05 * (hi - lo).max(0.1);
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{title}: position (rad) against time (s)"), ("sans-serif", 22))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
            chart.configure_mesh().x_desc("t (s)").y_desc("rad").label_style(("sans-serif", 15)).draw()?;
            for (k, idx) in range.enumerate() {
                let color = Palette99::pick(k).to_rgba();
                let name = &self.names[idx];
                let series = self.t.iter().zip(&self.pos[idx]).map(|(t, q)| (*t, *q));
                chart
                    .draw_series(LineSeries::new(series, color.stroke_width(2)))?
                    .label(name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use teleglove_glove_emulator::csv::{SensorWriter, TruthWriter};
    use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario};

    use super::*;

    fn write(emulator: Emulator, sensors: &Path, truth: &Path, glove: GloveKind) {
        let mut s = SensorWriter::create(sensors, glove).unwrap();
        let mut t = TruthWriter::create(truth).unwrap();
        for sample in emulator {
            s.write(&sample.frame, &sample.pose).unwrap();
            t.write(&sample.truth).unwrap();
        }
        s.flush().unwrap();
        t.flush().unwrap();
    }

    fn args(dir: &Path, out: &str) -> Args {
        Args {
            glove: dir.join("sensors.csv"),
            robot: "iiwa14".into(),
            links: Default::default(),
            hand: None,
            out: dir.join(out),
            plot: None,
            control_rate: 1000.0,
            input_rate: None,
            fingers: "paper".into(),
            stale_timeout: 0.1,
            calibrate_s: 0.1,
            tail: 0.1,
            bend_calibration: None,
            save_bend_calibration: None,
            calibration: None,
            guard: crate::guard_args::GuardArgs { no_guard: false, scene: None },
        }
    }

    fn statuses(path: &Path) -> Vec<String> {
        let mut reader = csv::Reader::from_path(path).unwrap();
        reader.records().map(|r| r.unwrap().iter().next_back().unwrap().to_string()).collect()
    }

    /// A bend recording plans with the calibration recording beside it (no frame rejected), is refused without one,
    /// and the saved JSON calibration gives the same trajectory.
    #[test]
    fn bend_recording_plans_with_its_calibration() {
        let dir = std::env::temp_dir().join(format!("teleglove-plan-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let config = EmulatorConfig { seconds: 1.0, ..EmulatorConfig::new(Scenario::OpenClose, GloveKind::Bend, 3) };
        write(Emulator::new(config.clone()).unwrap(), &dir.join("sensors.csv"), &dir.join("truth.csv"), config.glove);

        let err = run(args(&dir, "none.csv")).unwrap_err();
        assert!(format!("{err:#}").contains("--bend-calibration"), "{err:#}");

        write(
            Emulator::calibration(&config).unwrap(),
            &dir.join("calibration-sensors.csv"),
            &dir.join("calibration-truth.csv"),
            config.glove,
        );
        let mut a = args(&dir, "fitted.csv");
        a.save_bend_calibration = Some(dir.join("bend.json"));
        run(a).unwrap();
        let rows = statuses(&dir.join("fitted.csv"));
        assert!(rows.len() > 1000, "{} rows", rows.len());
        assert!(rows.iter().all(|s| s != "rejected"), "a bend frame was rejected");
        assert!(rows.iter().filter(|s| *s == "tracking").count() > 900);

        let mut a = args(&dir, "json.csv");
        a.bend_calibration = Some(dir.join("bend.json"));
        run(a).unwrap();
        let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
        assert_eq!(read("fitted.csv"), read("json.csv"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
