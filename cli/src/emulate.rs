//! `teleglove emulate`: writes an emulated glove recording (sensors and ground truth) as CSV files.

use std::path::{Path, PathBuf};

use anyhow::Context;
use teleglove_core::hand::HandModel;
use teleglove_glove_emulator::{
    Emulator, EmulatorConfig, Gap, GloveKind, Magnet, Scenario,
    csv::{SensorWriter, TruthWriter},
};

/// Arguments of `teleglove emulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// What the operator does: open-close, pinch, point, wave, reach-grasp, random or calibration.
    #[arg(long, default_value = "open-close")]
    pub scenario: Scenario,
    /// Which glove: inertial (16 IMUs) or bend (5 flex sensors).
    #[arg(long, default_value = "inertial")]
    pub glove: GloveKind,
    /// Duration, s (default: the scenario's own duration).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Sample rate of the glove and the tracker, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Seed of every random choice; the same seed gives the same files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Add a magnet near the hand that disturbs the magnetometers.
    #[arg(long)]
    pub magnetic_disturbance: bool,
    /// Probability that an IMU reading (inertial) or a whole frame (bend) is lost, in [0, 1).
    #[arg(long, default_value_t = 0.0)]
    pub dropout_rate: f64,
    /// Magnetometer output rate, Hz (the BNO055 in NDOF mode: 20); frames in between repeat the last reading.
    #[arg(long)]
    pub mag_rate: Option<f64>,
    /// A gap without samples: start and length, s (e.g. `--gap 3,0.5`).
    #[arg(long, value_name = "START,SECONDS", value_parser = parse_gap)]
    pub gap: Option<Gap>,
    /// Standard deviation of each IMU's mounting error per axis, degrees.
    #[arg(long, default_value_t = 0.0)]
    pub mount_error_deg: f64,
    /// Perfect sensors and tracker: no noise, bias, spread or hysteresis.
    #[arg(long)]
    pub noiseless: bool,
    /// The operator's hand length (wrist crease to middle fingertip), m.
    #[arg(long, default_value_t = teleglove_glove_emulator::DEFAULT_HAND_LENGTH_M)]
    pub hand_length: f64,
    /// Also write the same glove's calibration recording (flat hand, fist) as calibration-sensors.csv and
    /// calibration-truth.csv.
    #[arg(long)]
    pub with_calibration: bool,
    /// Output directory (created if missing): sensors.csv and truth.csv.
    #[arg(long, required_unless_present = "publish")]
    pub out: Option<PathBuf>,
    /// Stream the samples over Zenoh at their real rate instead of writing files
    /// (teleglove/<operator>/<hand>/glove and .../pose).
    #[arg(long)]
    pub publish: bool,
    #[command(flatten)]
    pub publish_args: crate::net::PublishArgs,
}

/// Parses `START,SECONDS` (s).
fn parse_gap(text: &str) -> Result<Gap, String> {
    let parse = |v: &str| v.trim().parse::<f64>().map_err(|e| format!("{v:?}: {e}"));
    match text.split_once(',') {
        Some((start, len)) => Ok(Gap { start_s: parse(start)?, seconds: parse(len)? }),
        None => Err(format!("expected START,SECONDS in seconds, got {text:?}")),
    }
}

impl Args {
    /// The emulator configuration of every hand these arguments play: the hand's name and its emulator (one
    /// hand, or with `--hands both` the left and the right).
    pub fn configs(&self) -> anyhow::Result<Vec<(String, EmulatorConfig)>> {
        let base = self.config()?;
        Ok(self
            .publish_args
            .hands()
            .into_iter()
            .map(|(name, side)| (name, EmulatorConfig { side, ..base.clone() }))
            .collect())
    }

    /// The emulator configuration these arguments describe, for the first hand they play (`--hand`, `--side`).
    pub fn config(&self) -> anyhow::Result<EmulatorConfig> {
        let hand = HandModel::human(self.hand_length).context("--hand-length")?;
        let mut config = EmulatorConfig {
            seconds: self.seconds.unwrap_or(self.scenario.default_seconds()),
            rate_hz: self.rate,
            magnetic_disturbance: self.magnetic_disturbance.then(Magnet::default),
            dropout_rate: self.dropout_rate,
            mag_rate_hz: self.mag_rate,
            gap: self.gap,
            mount_error_rad: self.mount_error_deg.to_radians(),
            hand,
            side: self.publish_args.hands()[0].1,
            ..EmulatorConfig::new(self.scenario, self.glove, self.seed)
        };
        if self.noiseless {
            config = config.noiseless();
        }
        Ok(config)
    }
}

/// Writes one recording; returns the number of samples written.
fn write_recording(emulator: Emulator, sensors: &Path, truth: &Path) -> anyhow::Result<usize> {
    let glove = emulator.config().glove;
    let mut sensor_out =
        SensorWriter::create(sensors, glove).with_context(|| format!("cannot create {}", sensors.display()))?;
    let mut truth_out = TruthWriter::create(truth).with_context(|| format!("cannot create {}", truth.display()))?;
    let mut n = 0;
    for sample in emulator {
        sensor_out.write(&sample.frame, &sample.pose).with_context(|| format!("writing {}", sensors.display()))?;
        truth_out.write(&sample.truth).with_context(|| format!("writing {}", truth.display()))?;
        n += 1;
    }
    sensor_out.flush()?;
    truth_out.flush()?;
    Ok(n)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let configs = args.configs()?;
    if args.publish {
        return crate::net::publish(configs, args.hand_length, &args.publish_args);
    }
    let root = args.out.clone().context("--out is required unless --publish")?;
    let both = configs.len() > 1;
    // Every hand's settings are checked before anything is created.
    let emulators = configs
        .iter()
        .map(|(_, c)| Emulator::new(c.clone()).context("invalid emulator settings"))
        .collect::<anyhow::Result<Vec<_>>>()?;
    for ((name, config), emulator) in configs.iter().zip(emulators) {
        // Two hands: one directory each, named after the hand.
        let out = if both { root.join(name) } else { root.clone() };
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
        let total = emulator.n_samples();
        let (sensors, truth) = (out.join("sensors.csv"), out.join("truth.csv"));
        let n = write_recording(emulator, &sensors, &truth)?;
        println!(
            "{} glove, {} hand, scenario {}, {} s at {} Hz, seed {}: {n} of {total} samples written to {} and {}",
            config.glove,
            config.side,
            config.scenario,
            config.seconds,
            config.rate_hz,
            config.seed,
            sensors.display(),
            truth.display()
        );
        if args.with_calibration {
            let (sensors, truth) = (out.join("calibration-sensors.csv"), out.join("calibration-truth.csv"));
            let n = write_recording(Emulator::calibration(config)?, &sensors, &truth)?;
            println!("calibration: {n} samples written to {} and {}", sensors.display(), truth.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::Parser;
    use teleglove_glove_emulator::{
        Side,
        csv::{read_sensors_path, read_truth_path},
    };

    use super::*;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    /// The command writes exactly what the in-process emulator produces, and the reader gets it back.
    #[test]
    fn files_hold_the_emulated_samples() {
        let dir = std::env::temp_dir().join(format!("teleglove-emulate-test-{}", std::process::id()));
        let out = dir.to_str().unwrap();
        let cli = Cli::parse_from([
            "emulate",
            "--scenario",
            "pinch",
            "--glove",
            "bend",
            "--seconds",
            "0.5",
            "--rate",
            "50",
            "--seed",
            "9",
            "--dropout-rate",
            "0.1",
            "--with-calibration",
            "--out",
            out,
        ]);
        let config = cli.args.config().unwrap();
        run(cli.args).unwrap();
        let want: Vec<_> = Emulator::new(config.clone()).unwrap().collect();
        let sensors = read_sensors_path(&dir.join("sensors.csv")).unwrap();
        let truth = read_truth_path(&dir.join("truth.csv")).unwrap();
        assert!(!want.is_empty() && want.len() < 25, "{} samples", want.len());
        assert_eq!(sensors.len(), want.len());
        for ((s, (frame, pose)), tr) in want.iter().zip(&sensors).zip(&truth) {
            assert_eq!((&s.frame, &s.pose, &s.truth), (frame, pose, tr));
        }
        let cal = read_sensors_path(&dir.join("calibration-sensors.csv")).unwrap();
        assert_eq!(cal.len(), Emulator::calibration(&config).unwrap().count());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `--hand left|right` plays that hand (the right mirrors the scenario: the hand's y changes sign), `--side`
    /// overrides the name, and `--hands both` writes one directory per hand, the right the left's mirror image.
    #[test]
    fn the_hand_names_the_side_and_both_hands_mirror() {
        let side =
            |argv: &[&str]| Cli::parse_from([&["emulate", "--out", "x"], argv].concat()).args.config().unwrap().side;
        assert_eq!(side(&[]), Side::Left, "no --hand: the left hand plays, on the default key");
        assert_eq!(side(&["--hand", "left"]), Side::Left);
        assert_eq!(side(&["--hand", "right"]), Side::Right);
        assert_eq!(side(&["--hand", "glove2"]), Side::Left);
        assert_eq!(side(&["--hand", "glove2", "--side", "right"]), Side::Right);
        assert_eq!(side(&["--hand", "right", "--side", "left"]), Side::Left);
        assert!(Cli::try_parse_from(["emulate", "--out", "x", "--hands", "both", "--hand", "left"]).is_err());

        let dir = std::env::temp_dir().join(format!("teleglove-emulate-both-{}", std::process::id()));
        let out = dir.to_str().unwrap();
        let argv =
            ["emulate", "--scenario", "reach-grasp", "--seconds", "1", "--noiseless", "--hands", "both", "--out", out];
        let cli = Cli::parse_from(argv);
        let configs = cli.args.configs().unwrap();
        assert_eq!(
            configs.iter().map(|(n, c)| (n.as_str(), c.side)).collect::<Vec<_>>(),
            [("left", Side::Left), ("right", Side::Right)]
        );
        run(cli.args).unwrap();
        let left = read_truth_path(&dir.join("left/truth.csv")).unwrap();
        let right = read_truth_path(&dir.join("right/truth.csv")).unwrap();
        assert_eq!(left.len(), right.len());
        assert!(left.len() > 50);
        let mut moved = 0.0_f64;
        for (l, r) in left.iter().zip(&right) {
            let (a, b) = (l.hand_position, r.hand_position);
            assert!(
                (a[0] - b[0]).abs() < 1e-12 && (a[1] + b[1]).abs() < 1e-12 && (a[2] - b[2]).abs() < 1e-12,
                "{a:?} vs {b:?}"
            );
            let d: f64 = (0..3).map(|k| (a[k] - left[0].hand_position[k]).powi(2)).sum();
            moved = moved.max(d.sqrt());
        }
        assert!(moved > 0.01 && left[0].hand_position[1].abs() > 0.01, "the hands move, off the body's midline");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(Cli::try_parse_from(["emulate", "--scenario", "fist", "--out", "x"]).is_err());
        assert!(Cli::try_parse_from(["emulate", "--glove", "cyber", "--out", "x"]).is_err());
        assert!(Cli::try_parse_from(["emulate", "--gap", "1", "--out", "x"]).is_err());
        // Invalid settings fail before anything is created.
        let never = std::env::temp_dir().join(format!("teleglove-emulate-never-{}", std::process::id()));
        let cli = Cli::parse_from(["emulate", "--rate=-5", "--out", never.to_str().unwrap()]);
        assert!(run(cli.args).is_err());
        assert!(!never.exists());
        let cli = Cli::parse_from(["emulate", "--hand-length", "0", "--out", "x"]);
        assert!(cli.args.config().is_err());
    }
}
