//! `teleglove demo`: glove emulator, bridge, simulated robot and recorder in one process on an embedded Zenoh
//! peer session (loopback, no router), then a summary.

use std::path::PathBuf;

use teleglove_demo::{
    emulated::FrameData,
    job::{self, DemoConfig, DemoHands},
};
use teleglove_glove_emulator::{GloveKind, Scenario};
use teleglove_zenoh_bridge::controller::PipelineSettings;

use crate::net::NetArgs;

/// Arguments of `teleglove demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Length of the glove stream, s.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// What the operator does: open-close, pinch, point, wave, reach-grasp, random (default reach-grasp; with
    /// `--hands both` the two-handed hand-over).
    #[arg(long)]
    pub scenario: Option<Scenario>,
    /// `one`: one glove (`alice/right`) on one arm (`paper/arm`); `both`: two gloves (`alice/left`, `alice/right`)
    /// on the two arms of a body (`--model ar601`, the default then: keys `ar601/left`, `ar601/right`), which the
    /// bridge keeps apart.
    #[arg(long, default_value = "one")]
    pub hands: crate::net::Hands,
    /// The emulated glove: inertial or bend.
    #[arg(long, default_value = "inertial")]
    pub glove: GloveKind,
    /// What the glove frames carry: sensors (the glove's own readings: 16 IMUs, or 5 bend sensors with
    /// `--glove bend`, fused by the bridge's pipeline), fingertips or joints (an ideal fingertip- or
    /// joint-measuring glove fed from the emulator's ground truth).
    #[arg(long, default_value = "sensors")]
    pub data: FrameData,
    /// Glove and tracker rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Control rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub control_rate: f64,
    /// The robot: a preset (paper, iiwa14, panda), a robot file (`*.toml`) or a URDF (`*.urdf`, with
    /// `--base-link` and `--tip-link`); with `--hands both` a body preset (ar601). Default: paper, or ar601 with
    /// `--hands both`.
    #[arg(long)]
    pub model: Option<String>,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// Seed of the emulator.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where the recording (session.mcap) and the plot (demo.svg) go.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Real-time (SCHED_FIFO) priority of the bridge's clock thread, 1-99; 0 leaves it to the normal scheduler.
    #[arg(long, default_value_t = teleglove_zenoh_bridge::bridge::DEFAULT_REALTIME_PRIORITY)]
    pub rt_priority: u8,
    /// Also print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub guard: crate::guard_args::GuardArgs,
    /// Put the arm's latched stop this many seconds into the glove stream (shown in the plot and the summary).
    #[arg(long)]
    pub stop_at: Option<f64>,
    #[command(flatten)]
    pub net: NetArgs,
}

/// The scenario of `demo --hands both` without `--scenario`.
const TWO_HANDED_DEFAULT: Scenario = Scenario::Handover;

pub fn run(args: Args) -> anyhow::Result<()> {
    // The embedded default: a peer on loopback that discovers nothing else, on a port the OS picks
    // (printed, so that other processes can join with -e). Any flag or config file overrides this.
    let mut net = args.net.clone();
    if net.config.is_none() {
        if net.listen.is_empty() {
            net.listen.push("tcp/127.0.0.1:0".into());
        }
        net.no_multicast_scouting = true;
    }
    net.mode.get_or_insert_with(|| "peer".into());
    let both = args.hands == crate::net::Hands::Both;
    let model = args.model.clone().unwrap_or_else(|| if both { "ar601".into() } else { "paper".into() });
    let robot = if both {
        teleglove_core::robot_source::RobotSource::Preset(model.clone())
    } else {
        args.links.source(&model)?
    };
    let session = net.open()?;
    let cfg = DemoConfig {
        seconds: args.seconds,
        scenario: args.scenario.unwrap_or(if both { TWO_HANDED_DEFAULT } else { Scenario::ReachGrasp }),
        hands: if both { DemoHands::Both } else { DemoHands::One },
        glove: args.glove,
        data: args.data,
        rate_hz: args.rate,
        seed: args.seed,
        pipeline: PipelineSettings {
            robot,
            control_rate_hz: args.control_rate,
            input_rate_hz: args.rate,
            guard: !args.guard.no_guard,
            scene: args.guard.scene()?,
            ..PipelineSettings::default()
        },
        out_dir: args.out.clone(),
        realtime_priority: (args.rt_priority > 0).then_some(args.rt_priority),
        stop_at_s: args.stop_at,
    };
    let summary = job::run(&session, &cfg)?;
    println!("{summary}");
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    }
    use teleglove_zenoh_bridge::zenoh::Wait;
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    if summary.commands_rejected > 0 {
        anyhow::bail!(
            "the robot rejected {} of its bridge's joint commands (first: {})",
            summary.commands_rejected,
            summary.first_rejection.as_deref().unwrap_or("?")
        );
    }
    if summary.limit_violations > 0 {
        anyhow::bail!("{} joint commands broke the robot's limits", summary.limit_violations);
    }
    if let Some(d) = summary.between_arms.as_ref().filter(|d| d.under_margin > 0) {
        anyhow::bail!(
            "the two arms came closer than the margin ({:.0} mm) at {} instants (smallest {:.1} mm)",
            d.margin_m * 1e3,
            d.under_margin,
            d.min_distance_m * 1e3
        );
    }
    if summary.executed_breaches > 0 {
        anyhow::bail!(
            "the simulated robot's executed motion breached its limits or the collision margin {} times (first: {})",
            summary.executed_breaches,
            summary.first_breach.as_deref().unwrap_or("?")
        );
    }
    Ok(())
}
