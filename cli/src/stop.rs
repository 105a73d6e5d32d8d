//! `teleglove stop`: the latched stop of one robot arm, or (`--reset`) its release.
//!
//! Puts a `StopRequest` on `teleglove/<robot>/<arm>/stop` (Block, RealTime priority) and asks the bridge pair's
//! status queryable until it reports the state asked for (`stopped`, or after `--reset` `disengaged`), putting the
//! request again every 200 ms meanwhile (a repeated stop or reset changes nothing). Fails when no bridge confirms
//! within `--timeout`.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use teleglove_zenoh_bridge::{
    keys::RobotArm,
    wire::{self, Body, EngageState, Kind, Message, StopRequest},
    zenoh::{
        Wait,
        qos::{CongestionControl, Priority},
    },
};

use crate::net::NetArgs;

/// Arguments of `teleglove stop`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The robot arm to stop, as <robot>/<arm>.
    #[arg(long)]
    pub arm: RobotArm,
    /// Release the latched stop instead (the pair is then disengaged until the operator engages).
    #[arg(long)]
    pub reset: bool,
    /// Who asks (shown in the bridge's log and status).
    #[arg(long, default_value = "teleglove stop")]
    pub by: String,
    /// Give up when no bridge confirmed within this many seconds.
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
    #[command(flatten)]
    pub net: NetArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let session = args.net.open()?;
    let publisher = session
        .declare_publisher(args.arm.stop())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .wait()
        .map_err(|e| anyhow::anyhow!("declaring the stop publisher: {e}"))?;
    let want = if args.reset { EngageState::Disengaged } else { EngageState::Stopped };
    let deadline = Instant::now() + Duration::from_secs_f64(args.timeout.max(0.0));
    let started = Instant::now();
    let mut seq = 0;
    let confirmed = loop {
        let request = StopRequest { seq, reset: args.reset, by: args.by.clone() };
        seq += 1;
        let payload = wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Stop(request) });
        publisher.put(payload).wait().map_err(|e| anyhow::anyhow!("putting the stop request: {e}"))?;
        if let Some(state) = bridge_state(&session, &args.arm)?
            && (state == want || (args.reset && state == EngageState::Engaged))
        {
            break Some(state);
        }
        if Instant::now() >= deadline {
            break None;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    let Some(state) = confirmed else {
        bail!("no bridge for {} confirmed the {} within {} s", args.arm, what(args.reset), args.timeout);
    };
    let ms = started.elapsed().as_secs_f64() * 1e3;
    tracing::info!(arm = %args.arm, "{} confirmed after {ms:.0} ms: the pair is {}", what(args.reset), state.as_str());
    println!("{}", serde_json::json!({ "arm": args.arm.to_string(), "state": state.as_str(), "confirmed_ms": ms }));
    Ok(())
}

fn what(reset: bool) -> &'static str {
    if reset { "reset" } else { "latched stop" }
}

/// The clutch state the arm's bridge pair reports, or `None` when no bridge answers.
fn bridge_state(
    session: &teleglove_zenoh_bridge::zenoh::Session,
    arm: &RobotArm,
) -> anyhow::Result<Option<EngageState>> {
    let replies = session
        .get(arm.status())
        .timeout(Duration::from_millis(500))
        .wait()
        .map_err(|e| anyhow::anyhow!("querying {}: {e}", arm.status()))?;
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let msg = wire::decode_kind(&sample.payload().to_bytes(), Kind::Status).context("the bridge's status")?;
        if let Body::Status(s) = msg.body {
            return Ok(Some(s.engage));
        }
    }
    Ok(None)
}
