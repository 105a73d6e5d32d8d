//! `teleglove replay`: a recording's operator inputs back on their keys, with the original timing (or scaled).
//!
//! Reads an MCAP file as `teleglove record` (or the demo) writes it, and puts every message on the operator's
//! keys (`teleglove/<operator>/<hand>/{glove,pose,calibration,engage}`; another key expression with `--key-expr`)
//! at its recorded receive time (`log_time`) divided by `--speed`, Block (no loss), in the recorded order. The
//! payloads go out as recorded (verified first: a message the wire format refuses is skipped and counted), so
//! their sequence numbers and sensor time stamps are the original ones; `sent_ns` is the original publication
//! time too.

use std::{
    path::PathBuf,
    time::{Duration, Instant},
};

use anyhow::{Context, bail};
use teleglove_zenoh_bridge::{
    wire,
    zenoh::{Wait, key_expr::KeyExpr, qos::CongestionControl},
};

use crate::net::NetArgs;

/// The operator-side keys a replay puts by default.
const INPUT_KEYS: &str = "teleglove/*/*/{glove,pose,calibration,engage}";

/// Arguments of `teleglove replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The recording (MCAP).
    pub recording: PathBuf,
    /// Time scale: 2 replays twice as fast, 0.5 at half speed.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Which recorded keys to put back (a zenoh key expression).
    #[arg(long, default_value = INPUT_KEYS)]
    pub key_expr: String,
    #[command(flatten)]
    pub net: NetArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed must be positive, got {}", args.speed);
    }
    // zenoh's key expressions have no brace alternatives: the default is matched per leaf.
    let filter: Box<dyn Fn(&str) -> bool> = if args.key_expr == INPUT_KEYS {
        Box::new(|topic: &str| {
            let parts: Vec<&str> = topic.split('/').collect();
            parts.len() == 4
                && parts[0] == "teleglove"
                && parts[1] != "alive"
                && ["glove", "pose", "calibration", "engage"].contains(&parts[3])
        })
    } else {
        let ke = KeyExpr::try_from(args.key_expr.clone()).map_err(|e| anyhow::anyhow!("--key-expr: {e}"))?;
        Box::new(move |topic: &str| KeyExpr::try_from(topic).is_ok_and(|t| ke.intersects(&t)))
    };
    let bytes = std::fs::read(&args.recording).with_context(|| format!("cannot read {}", args.recording.display()))?;
    let mut messages = Vec::new();
    let mut refused = 0u64;
    for m in
        mcap::MessageStream::new(&bytes).with_context(|| format!("{} is not an MCAP file", args.recording.display()))?
    {
        let m = m.with_context(|| format!("a damaged record in {}", args.recording.display()))?;
        if !filter(&m.channel.topic) {
            continue;
        }
        if wire::decode(&m.data).is_err() {
            refused += 1;
            continue;
        }
        messages.push((m.log_time, m.channel.topic.clone(), m.data.into_owned()));
    }
    messages.sort_by_key(|(t, _, _)| *t);
    let Some(t0) = messages.first().map(|m| m.0) else {
        bail!("{} holds no message on {}", args.recording.display(), args.key_expr);
    };
    let session = args.net.open()?;
    // Let the declarations of the subscribers reach this session before the first put.
    std::thread::sleep(Duration::from_millis(500));
    let start = Instant::now();
    let mut keys = std::collections::BTreeMap::<String, u64>::new();
    for (log_time, topic, payload) in &messages {
        let due = Duration::from_secs_f64((log_time - t0) as f64 / 1e9 / args.speed);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        session
            .put(topic.as_str(), payload.clone())
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| anyhow::anyhow!("putting on {topic}: {e}"))?;
        *keys.entry(topic.clone()).or_default() += 1;
    }
    let seconds = start.elapsed().as_secs_f64();
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    tracing::info!("replayed {} messages on {} keys in {seconds:.2} s", messages.len(), keys.len());
    println!(
        "{}",
        serde_json::json!({ "node": "replay", "messages": messages.len(), "keys": keys, "refused": refused, "seconds": seconds })
    );
    Ok(())
}

/// The glove frames of a recording paired with its tracker poses (by sequence number, as the glove publisher
/// numbers them), in recorded order: what `teleglove plan --glove session.mcap` plans from. The first
/// operator hand with glove frames in the recording is taken; its sensor time stamps are the frames' own.
pub fn samples(
    path: &std::path::Path,
) -> anyhow::Result<Vec<(teleglove_core::frame::GloveFrame, teleglove_core::frame::TrackerPose)>> {
    use wire::Body;
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut operator: Option<String> = None;
    let mut frames = Vec::new();
    let mut poses = std::collections::HashMap::new();
    for m in mcap::MessageStream::new(&bytes).with_context(|| format!("{} is not an MCAP file", path.display()))? {
        let m = m.with_context(|| format!("a damaged record in {}", path.display()))?;
        let Some(prefix) = m.channel.topic.rsplit_once('/').map(|(p, _)| p.to_owned()) else { continue };
        let Ok(msg) = wire::decode(&m.data) else { continue };
        match msg.body {
            Body::Glove { frame, .. } if operator.get_or_insert_with(|| prefix.clone()) == &prefix => {
                frames.push(frame)
            }
            Body::Pose(p) => {
                poses.entry(prefix).or_insert_with(std::collections::HashMap::new).insert(p.seq, p);
            }
            _ => {}
        }
    }
    let Some(operator) = operator else { bail!("{} holds no glove frame", path.display()) };
    let poses = poses.remove(&operator).unwrap_or_default();
    Ok(frames.into_iter().filter_map(|f| poses.get(&f.seq).map(|p| (f, *p))).collect())
}
