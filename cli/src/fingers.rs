//! `teleglove fingers`: the paper's finger retargeting by hand.
//!
//! Takes five fingertip polar angles φ (degrees, thumb first) and prints, for each finger of the robot hand, the
//! equal joint angle θ' of formulas 2-3, the φ the finger reaches, and whether φ was beyond its range.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use teleglove_core::finger::{EqualAngle, Retargeter};
use teleglove_core::frame::{FINGER_NAMES, N_FINGERS};
use teleglove_core::hand::HandModel;

/// Arguments of `teleglove fingers`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Fingertip polar angles φ in degrees, thumb first: five comma-separated numbers
    /// (write `--phi-deg=-5,40,...` when the first is negative).
    #[arg(long, value_delimiter = ',', required = true, allow_negative_numbers = true)]
    pub phi_deg: Vec<f64>,
    /// The robot hand file (TOML, the format of hands/robot-default.toml); default: the built-in robot hand.
    #[arg(long, value_name = "FILE")]
    pub hand: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (hand, source) = match &args.hand {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("reading hand file {}", path.display()))?;
            let hand =
                HandModel::from_toml_str(&text).with_context(|| format!("loading hand file {}", path.display()))?;
            (hand, path.display().to_string())
        }
        None => (HandModel::robot_default(), "built-in default robot hand (hands/robot-default.toml)".to_string()),
    };
    let Ok(phi_deg) = <[f64; N_FINGERS]>::try_from(args.phi_deg.as_slice()) else {
        anyhow::bail!(
            "--phi-deg needs exactly {N_FINGERS} values (thumb, index, middle, ring, little), got {}",
            args.phi_deg.len()
        );
    };
    let retargeter = Retargeter::new(&hand).context("the robot hand is not usable")?;
    let out = retargeter.retarget(phi_deg.map(f64::to_radians)).context("retargeting the fingers")?;
    print!("{}", table(&source, &retargeter, &phi_deg, &out));
    Ok(())
}

/// The printed table.
fn table(source: &str, retargeter: &Retargeter, phi_deg: &[f64; N_FINGERS], out: &[EqualAngle; N_FINGERS]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "robot hand: {source}");
    let _ = writeln!(s, "each robot finger bends its three joints by the same angle θ' (the paper's formulas 2-3)");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:<8} {:>10} {:>10} {:>12} {:>10} {:>11} {:>11}",
        "finger", "φ (°)", "θ' (°)", "φ reached", "saturated", "θ' max (°)", "φ max (°)"
    );
    for i in 0..N_FINGERS {
        let f = &retargeter.fingers()[i];
        let _ = writeln!(
            s,
            "{:<8} {:>10.2} {:>10.2} {:>12.2} {:>10} {:>11.2} {:>11.2}",
            FINGER_NAMES[i],
            phi_deg[i],
            out[i].theta.to_degrees(),
            out[i].phi_reached.to_degrees(),
            if out[i].saturated { "yes" } else { "no" },
            f.theta_max().to_degrees(),
            f.phi_max().to_degrees(),
        );
    }
    if out.iter().any(|e| e.saturated) {
        let _ = writeln!(s);
        let _ = writeln!(s, "saturated: φ lies outside [0, φ max]; θ' is the nearer end of the finger's range.");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_lists_every_finger_and_flags_saturation() {
        let hand = HandModel::robot_default();
        let r = Retargeter::new(&hand).unwrap();
        let phi_deg = [30.0, 45.0, 60.0, 20.0, 170.0];
        let out = r.retarget(phi_deg.map(f64::to_radians)).unwrap();
        let text = table("test", &r, &phi_deg, &out);
        for name in FINGER_NAMES {
            assert!(text.contains(name), "{text}");
        }
        let little = text.lines().find(|l| l.starts_with("little")).unwrap();
        assert!(little.contains("yes"), "{little}");
        let index = text.lines().find(|l| l.starts_with("index")).unwrap();
        assert!(index.contains(" no "), "{index}");
        assert!(text.contains("saturated: φ lies outside"));
    }
}
