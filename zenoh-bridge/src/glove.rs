//! The glove publisher: a stream of glove frames and tracker poses onto Zenoh, paced at its real rate.
//!
//! Glove frames and poses are published with Block and RealTime, not express: every frame is wanted (the
//! bridge counts gaps, and the recording must hold every frame), they are small and at most 1 kHz, so blocking
//! the sender for the moment a congested link needs is the right trade; RealTime keeps the latency low. Not
//! express, because zenoh sends a message at once on an idle link anyway, and under back-pressure batching lets
//! frames share a batch instead of blocking the sender after two (see the bridge's command publisher). The first version used Drop and lost frames whenever the machine was starved of CPU for
//! more than zenoh's 1 ms `wait_before_drop` (seen in the multi-process tests on a loaded 2-core machine).

use std::time::{Duration, Instant};

use teleglove_core::frame::{GloveFrame, TrackerPose};
use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use crate::{
    Error,
    keys::OperatorHand,
    wire::{self, Body, Calibration, Message, Side},
};

/// One step of the stream: a glove frame and, when the tracker has one, a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct GloveSample {
    pub frame: GloveFrame,
    pub pose: Option<TrackerPose>,
}

/// The publisher's settings.
#[derive(Debug, Clone)]
pub struct PublishConfig {
    pub source: OperatorHand,
    pub side: Side,
    /// Sent once at the start (and answered to nobody: it is a plain put).
    pub calibration: Option<Calibration>,
    /// Pace the stream by the frames' time stamps (`false`: as fast as possible).
    pub real_time: bool,
}

/// What was published.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PublishSummary {
    pub frames: u64,
    pub poses: u64,
    /// Wall time, s.
    pub seconds: f64,
    /// Largest lateness against the schedule, s.
    pub max_late_s: f64,
}

/// A declared glove publisher.
#[derive(Debug)]
pub struct GlovePublisher {
    cfg: PublishConfig,
    glove: zenoh::pubsub::Publisher<'static>,
    pose: zenoh::pubsub::Publisher<'static>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl GlovePublisher {
    /// Declares the publishers and the liveliness token, and sends the calibration.
    pub fn new(session: &Session, cfg: PublishConfig) -> Result<GlovePublisher, Error> {
        let declare = |key: String| {
            session
                .declare_publisher(key)
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(false)
                .wait()
        };
        let glove = declare(cfg.source.glove())?;
        let pose = declare(cfg.source.pose())?;
        let token = session.liveliness().declare_token(cfg.source.alive()).wait()?;
        if let Some(c) = &cfg.calibration {
            // The calibration must arrive: a blocking put on its own key.
            let msg = Message { sent_ns: wire::now_ns(), body: Body::Calibration(c.clone()) };
            session
                .put(cfg.source.calibration(), wire::encode(&msg))
                .congestion_control(CongestionControl::Block)
                .wait()?;
        }
        Ok(GlovePublisher { cfg, glove, pose, _token: token })
    }

    /// Publishes one sample now.
    pub fn publish(&self, sample: &GloveSample) -> Result<(), Error> {
        if let Some(p) = &sample.pose {
            self.pose.put(wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Pose(*p) })).wait()?;
        }
        let body = Body::Glove { frame: sample.frame.clone(), side: self.cfg.side };
        self.glove.put(wire::encode(&Message { sent_ns: wire::now_ns(), body })).wait()?;
        Ok(())
    }

    /// Publishes a whole stream, paced by the frames' time stamps, until it ends or `keep_going` says no.
    pub fn run(
        &self,
        samples: impl IntoIterator<Item = GloveSample>,
        keep_going: impl Fn() -> bool,
    ) -> Result<PublishSummary, Error> {
        let start = Instant::now();
        let mut t_first = None;
        let mut summary = PublishSummary::default();
        for sample in samples {
            if !keep_going() {
                break;
            }
            if self.cfg.real_time {
                let t0 = *t_first.get_or_insert(sample.frame.t);
                let due = start + Duration::from_secs_f64((sample.frame.t - t0).max(0.0));
                let now = Instant::now();
                if due > now {
                    std::thread::sleep(due - now);
                } else {
                    summary.max_late_s = summary.max_late_s.max((now - due).as_secs_f64());
                }
            }
            self.publish(&sample)?;
            summary.frames += 1;
            summary.poses += u64::from(sample.pose.is_some());
        }
        summary.seconds = start.elapsed().as_secs_f64();
        Ok(summary)
    }
}
