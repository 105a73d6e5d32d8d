//! The glove emulator's recordings as the glove publisher's stream: what the demo, `teleglove emulate
//! --publish` and the benchmark's gloves send.

use std::collections::HashMap;

use teleglove_core::frame::GloveData;
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GroundTruth};
use teleglove_zenoh_bridge::glove::GloveSample;

use crate::Error;

/// What the published glove frames carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrameData {
    /// The emulated glove's own sensor readings (IMU samples or bend readings).
    #[default]
    Sensors,
    /// A fingertip-tracking glove: the emulated operator's fingertip positions (ground truth).
    Fingertips,
    /// A joint-measuring glove: the emulated operator's joint angles (ground truth).
    Joints,
}

impl std::str::FromStr for FrameData {
    type Err = String;
    fn from_str(s: &str) -> Result<FrameData, String> {
        match s {
            "sensors" => Ok(FrameData::Sensors),
            "fingertips" => Ok(FrameData::Fingertips),
            "joints" => Ok(FrameData::Joints),
            _ => Err(format!("unknown frame data {s:?} (sensors, fingertips, joints)")),
        }
    }
}

/// The emulator's stream as glove samples, and its ground truth by sequence number.
pub fn emulated_stream(
    cfg: EmulatorConfig,
    data: FrameData,
) -> Result<(Vec<GloveSample>, HashMap<u64, GroundTruth>), Error> {
    let emulator = Emulator::new(cfg)?;
    let mut samples = Vec::new();
    let mut truth = HashMap::new();
    for s in emulator {
        let mut frame = s.frame;
        match data {
            FrameData::Fingertips => frame.data = GloveData::Fingertips { tips: s.truth.tips },
            FrameData::Joints => frame.data = GloveData::Joints { angles: s.truth.joints },
            FrameData::Sensors => {}
        }
        truth.insert(frame.seq, s.truth);
        samples.push(GloveSample { frame, pose: Some(s.pose) });
    }
    Ok((samples, truth))
}
