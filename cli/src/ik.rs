//! `teleglove ik`: the arm's inverse kinematics for a file of target poses.
//!
//! Input CSV: a header row `x,y,z,qw,qx,qy,qz`, then one target per row: the tool pose in the robot's base frame,
//! position in m and orientation as a quaternion (w first; normalised on load).
//!
//! Output CSV: a header row `<joint names…>,status,pos_residual_m,rot_residual_rad,solve_ns`, then per target the
//! joint values (rad), the status (`converged`, `closest_reachable`, `reconfiguring` or `failed`), the position
//! residual (m), the orientation residual (rad) and the solve time (ns). A target that is not finite gives
//! `failed`, the seed's joints and infinite residuals; the file goes on.
//!
//! `--seed mid` solves every row cold from the middle of the limits; `--seed previous` (tracking) solves each row
//! from the previous row's answer, continuity first: no joint moves more than 0.2 rad from one row to the next
//! (`ik::DEFAULT_TRACK_MAX_JUMP_RAD`); a row whose answers are all farther gives `reconfiguring` (a bounded step
//! towards an answer on another branch, when the tracked branch has ended) or, out of reach, the closest pose
//! reached continuously, `closest_reachable` (for a file of unrelated poses, use `mid`).

use std::{path::PathBuf, time::Instant};

use anyhow::{Context, bail};
use teleglove_core::{
    geometry::Pose,
    ik::{Seed, Solver},
};

/// Arguments of `teleglove ik`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The robot: a preset (paper, iiwa14, panda), a robot file (`*.toml`) or a URDF (`*.urdf`, with
    /// `--base-link` and `--tip-link`).
    #[arg(long)]
    pub robot: String,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// Target poses (CSV with header `x,y,z,qw,qx,qy,qz`; m, unit quaternion).
    #[arg(long)]
    pub poses: PathBuf,
    /// Where to write the joint values (CSV).
    #[arg(long)]
    pub out: PathBuf,
    /// `mid`: every row cold from the middle of the limits; `previous`: from the previous row's answer.
    #[arg(long, value_enum, default_value_t = SeedArg::Mid)]
    pub seed: SeedArg,
}

/// The seed of each solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SeedArg {
    /// The middle of the joint limits (cold).
    Mid,
    /// The previous row's answer (tracking).
    Previous,
}

const HEADER: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];

pub fn run(args: Args) -> anyhow::Result<()> {
    let robot = args.links.load(&args.robot)?;
    let mut solver = Solver::new(&robot.arm);
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(&args.poses)
        .with_context(|| format!("cannot read {}", args.poses.display()))?;
    let header: Vec<String> = reader.headers()?.iter().map(str::to_string).collect();
    if header != HEADER {
        bail!("{}: the header must be {}, found {}", args.poses.display(), HEADER.join(","), header.join(","));
    }
    let mut writer =
        csv::Writer::from_path(&args.out).with_context(|| format!("cannot write {}", args.out.display()))?;
    let mut out_header: Vec<String> = robot.arm.joint_names().iter().map(|s| s.to_string()).collect();
    out_header.extend(["status", "pos_residual_m", "rot_residual_rad", "solve_ns"].map(String::from));
    writer.write_record(&out_header)?;
    let (mut n, mut converged) = (0usize, 0usize);
    for (i, record) in reader.records().enumerate() {
        let line = i + 2;
        let record = record.with_context(|| format!("{}: line {line}", args.poses.display()))?;
        if record.len() != 7 {
            bail!("{}: line {line} has {} fields, expected 7", args.poses.display(), record.len());
        }
        let mut v = [0.0; 7];
        for (k, field) in record.iter().enumerate() {
            v[k] = field.parse().with_context(|| {
                format!("{}: line {line}: {} = {field:?} is not a number", args.poses.display(), HEADER[k])
            })?;
        }
        let target = Pose::from_parts(
            nalgebra::Translation3::new(v[0], v[1], v[2]),
            nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(v[3], v[4], v[5], v[6])),
        );
        let seed = match args.seed {
            SeedArg::Mid => Seed::Mid,
            SeedArg::Previous => Seed::Previous,
        };
        let t0 = Instant::now();
        let sol = solver.solve(&target, seed);
        let ns = t0.elapsed().as_nanos();
        let mut out: Vec<String> = sol.q.iter().map(|q| format!("{q:.12}")).collect();
        out.push(sol.status.as_str().to_string());
        out.push(format!("{:e}", sol.pos_residual_m));
        out.push(format!("{:e}", sol.rot_residual_rad));
        out.push(ns.to_string());
        writer.write_record(&out)?;
        n += 1;
        converged += (sol.status == teleglove_core::ik::IkStatus::Converged) as usize;
    }
    writer.flush()?;
    tracing::info!("{n} targets, {converged} converged, written to {}", args.out.display());
    Ok(())
}
