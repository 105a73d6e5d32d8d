//! The operator's clutch and the latched stop: one state machine, [`Clutch`], that the bridge and the FMU both
//! put between their inputs and the [`Pipeline`].
//!
//! States ([`EngageState`]):
//! - `Engaged`: the pipeline copies the operator (the start state, so a stream without clutch inputs behaves as
//!   before).
//! - `Disengaged` (the clutch is open): the arm and the fingers come to a smooth, jerk-limited stop
//!   ([`Pipeline::hold_arm`], [`Pipeline::hold_fingers`]) and hold; tracker poses are taken but not used, so the
//!   operator may move the hand freely, and glove frames are read ([`Pipeline::read_glove`]: the sensor fusion
//!   keeps running and the fist gesture is read from them) but move no finger, so the fist that disengages does
//!   not close the robot's hand. A re-engage lets the fingers follow the glove again from where they stand (they
//!   have no offset to re-anchor).
//! - `Stopped` (latched): the arm and the fingers stop as fast as their acceleration and jerk limits allow
//!   ([`Pipeline::halt`]) and stay stopped; every input is refused ([`Rejected::Stopped`]) until [`Clutch::reset`],
//!   which leaves the clutch `Disengaged`: the next engage input engages, re-anchored.
//!
//! Re-engaging re-anchors the mapping (indexing): at the first pose after the engage, the offset between where the
//! calibration maps the hand and where the tool rests is taken anew ([`AnchorMode::Position`], the default: a
//! position offset; [`AnchorMode::Pose`]: the orientation too), so the robot continues from where it stands and
//! nothing rushes towards the hand's new place. The offset is applied to the tracker pose in the operator frame
//! (the calibration is a similarity, `p_robot = r + s·E·(p − o)`, so a constant operator-frame offset `d` is the
//! robot-frame offset `s·E·d`), so the pipeline, its calibration and its joint filter are unchanged.
//!
//! Inputs: an engage flag ([`Clutch::set_engaged`], level-triggered: the glove's or the FMU's), the stop and its
//! reset ([`Clutch::latch_stop`], [`Clutch::reset`]), and an optional fist gesture for gloves without a button
//! ([`FistGesture`]: every fist held for `hold_s` toggles the clutch). The transitions are pure
//! ([`Clutch::set_engaged`] and friends return a [`Transition`]); [`Clutch::push_pose`], [`Clutch::push_glove`]
//! and [`Clutch::apply`] drive a pipeline with them.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::{Calibration, Pipeline, Rejected};
use crate::frame::{GloveFrame, TrackerPose};
use crate::geometry::{Pose, pose_from_parts};

/// Whether the pipeline copies the operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EngageState {
    /// Copying the operator.
    #[default]
    Engaged,
    /// The clutch is open: the arm holds, the operator's hand moves freely.
    Disengaged,
    /// The latched stop: everything stopped, every input refused until a reset.
    Stopped,
}

impl EngageState {
    /// The name used in statuses and on the command line: `engaged`, `disengaged`, `stopped`.
    pub fn as_str(self) -> &'static str {
        match self {
            EngageState::Engaged => "engaged",
            EngageState::Disengaged => "disengaged",
            EngageState::Stopped => "stopped",
        }
    }

    /// The number used by flat outputs (the FMU's): 0 engaged, 1 disengaged, 2 stopped.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// What a re-engage re-anchors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum AnchorMode {
    /// The position offset between the hand's mapped position and the tool's; the hand's orientation is copied
    /// as before.
    #[default]
    Position,
    /// The position and the orientation offset: the tool keeps its orientation and follows the hand's rotation
    /// from there.
    Pose,
}

/// The glove gesture that toggles the clutch: the fingers' mean flexion above `closed_rad` for `hold_s`, then
/// below `open_rad` before the next toggle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FistGesture {
    /// How long the fist is held, s.
    pub hold_s: f64,
    /// Mean finger flexion (of the pipeline's finger targets) at and above which the hand is a fist, rad.
    pub closed_rad: f64,
    /// Mean finger flexion below which the hand is open again, rad (< `closed_rad`).
    pub open_rad: f64,
}

impl Default for FistGesture {
    /// A fist (mean flexion ≥ 1.0 rad) held 0.5 s; open again below 0.6 rad.
    fn default() -> FistGesture {
        FistGesture { hold_s: 0.5, closed_rad: 1.0, open_rad: 0.6 }
    }
}

/// The clutch's settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ClutchConfig {
    pub anchor: AnchorMode,
    /// The fist gesture, or `None` (the default) for gloves with a button.
    pub gesture: Option<FistGesture>,
}

/// An input of the clutch: the engage flag, the latched stop, or its reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClutchInput {
    Engage(bool),
    Stop,
    Reset,
}

/// What an input did to the clutch; [`Clutch::apply`] does what it asks of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// Nothing changed.
    None,
    /// Engaged: the next pose re-anchors.
    Engaged,
    /// Disengaged: the arm holds.
    Disengaged,
    /// The latched stop: everything stops.
    Stopped,
    /// The stop was reset: disengaged.
    Reset,
    /// Refused: the clutch is stopped, only a reset leaves it.
    Refused,
}

/// The offset a re-engage took, in the operator frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Anchor {
    /// Added to the hand's position, m.
    pub position_m: [f64; 3],
    /// Applied (on the left) to the hand's orientation, unit quaternion `[w, x, y, z]`.
    pub rotation: [f64; 4],
}

impl Anchor {
    /// No offset.
    pub const IDENTITY: Anchor = Anchor { position_m: [0.0; 3], rotation: [1.0, 0.0, 0.0, 0.0] };

    /// The anchor that maps `hand` (operator frame) onto `tool` (robot base) through `calibration`: the position
    /// always, the orientation in [`AnchorMode::Pose`].
    pub fn between(hand: &Pose, tool: &Pose, calibration: &Calibration, mode: AnchorMode) -> Anchor {
        let eyes = quat(calibration.eyes_rotation);
        let mapped = calibration.map(hand);
        let d = eyes.inverse() * (tool.translation.vector - mapped.translation.vector) / calibration.scale;
        let rotation = match mode {
            AnchorMode::Position => UnitQuaternion::identity(),
            // E·(Q·r)·H = R_tool  ⇒  Q = E⁻¹·R_tool·H⁻¹·r⁻¹.
            AnchorMode::Pose => {
                eyes.inverse() * tool.rotation * quat(calibration.hand_to_tool).inverse() * hand.rotation.inverse()
            }
        };
        let q = rotation.quaternion();
        Anchor { position_m: d.into(), rotation: [q.w, q.i, q.j, q.k] }
    }

    /// `pose` with the offset applied. Without a rotation offset the orientation is passed on bit for bit (no
    /// renormalisation), so an engaged clutch that never re-anchored changes nothing.
    pub fn apply(&self, pose: &TrackerPose) -> TrackerPose {
        let orientation = if self.rotation == [1.0, 0.0, 0.0, 0.0] {
            pose.orientation
        } else {
            let q = (quat(self.rotation) * quat(pose.orientation)).into_inner();
            [q.w, q.i, q.j, q.k]
        };
        let p = Vector3::from(pose.position) + Vector3::from(self.position_m);
        TrackerPose { position: p.into(), orientation, ..*pose }
    }
}

fn quat(wxyz: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]))
}

/// The fist gesture's progress.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
struct GestureState {
    /// When the current fist closed (glove time, s).
    closed_since: Option<f64>,
    /// The current fist already toggled: wait for the hand to open.
    fired: bool,
}

/// The clutch and the latched stop (see the module documentation).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Clutch {
    config: ClutchConfig,
    state: EngageState,
    /// The offset in use since the last re-anchor.
    anchor: Anchor,
    /// The next pose takes the anchor anew.
    reanchor: bool,
    gesture: GestureState,
    /// Transitions so far: engages, disengages, stops.
    counts: [u64; 3],
}

impl Default for Anchor {
    fn default() -> Anchor {
        Anchor::IDENTITY
    }
}

impl Clutch {
    /// An engaged clutch with no offset.
    pub fn new(config: ClutchConfig) -> Clutch {
        Clutch { config, ..Clutch::default() }
    }

    /// The settings.
    pub fn config(&self) -> &ClutchConfig {
        &self.config
    }

    pub fn state(&self) -> EngageState {
        self.state
    }

    /// The offset in use, in the operator frame.
    pub fn anchor(&self) -> &Anchor {
        &self.anchor
    }

    /// Engages so far, disengages so far, stops so far.
    pub fn counts(&self) -> [u64; 3] {
        self.counts
    }

    /// The engage flag (level-triggered: the same value again changes nothing). Refused while stopped.
    pub fn set_engaged(&mut self, engaged: bool) -> Transition {
        match (self.state, engaged) {
            (EngageState::Stopped, _) => Transition::Refused,
            (EngageState::Engaged, false) => {
                self.state = EngageState::Disengaged;
                self.counts[1] += 1;
                Transition::Disengaged
            }
            (EngageState::Disengaged, true) => {
                self.state = EngageState::Engaged;
                self.reanchor = true;
                self.counts[0] += 1;
                Transition::Engaged
            }
            _ => Transition::None,
        }
    }

    /// The latched stop (again while stopped changes nothing).
    pub fn latch_stop(&mut self) -> Transition {
        if self.state == EngageState::Stopped {
            return Transition::None;
        }
        self.state = EngageState::Stopped;
        self.counts[2] += 1;
        self.gesture = GestureState::default();
        Transition::Stopped
    }

    /// Resets a latched stop: disengaged (the next engage input engages, re-anchored). Nothing otherwise.
    pub fn reset(&mut self) -> Transition {
        if self.state != EngageState::Stopped {
            return Transition::None;
        }
        self.state = EngageState::Disengaged;
        Transition::Reset
    }

    /// The fingers' mean flexion `flexion_rad` at glove time `t` (s), for the fist gesture (nothing without one).
    pub fn gesture(&mut self, t: f64, flexion_rad: f64) -> Transition {
        let Some(g) = self.config.gesture else {
            return Transition::None;
        };
        if !(t.is_finite() && flexion_rad.is_finite()) || self.state == EngageState::Stopped {
            return Transition::None;
        }
        if flexion_rad < g.open_rad {
            self.gesture = GestureState::default();
            return Transition::None;
        }
        if flexion_rad < g.closed_rad || self.gesture.fired {
            return Transition::None;
        }
        let since = *self.gesture.closed_since.get_or_insert(t);
        if t - since < g.hold_s {
            return Transition::None;
        }
        self.gesture.fired = true;
        let engage = self.state == EngageState::Disengaged;
        self.set_engaged(engage)
    }

    /// The pose to push for `pose`: `None` while disengaged; re-anchored onto `tool` (robot base, where the arm
    /// rests) at the first pose after an engage. Refused while stopped.
    pub fn map_pose(
        &mut self,
        pose: &TrackerPose,
        calibration: &Calibration,
        tool: &Pose,
    ) -> Result<Option<TrackerPose>, Rejected> {
        match self.state {
            EngageState::Stopped => Err(Rejected::Stopped),
            EngageState::Disengaged => Ok(None),
            EngageState::Engaged => {
                if self.reanchor {
                    let hand = pose_from_parts(pose.position, pose.orientation).ok_or(Rejected::NotUnitQuaternion)?;
                    self.anchor = Anchor::between(&hand, tool, calibration, self.config.anchor);
                    self.reanchor = false;
                }
                Ok(Some(self.anchor.apply(pose)))
            }
        }
    }

    /// Does to `pipeline` what `transition` asks: hold the arm and the fingers on a disengage, halt everything on a
    /// stop.
    pub fn apply(&self, pipeline: &mut Pipeline, transition: Transition) {
        match transition {
            Transition::Disengaged => {
                pipeline.hold_arm();
                pipeline.hold_fingers();
            }
            Transition::Stopped => pipeline.halt(),
            Transition::None | Transition::Engaged | Transition::Reset | Transition::Refused => {}
        }
    }

    /// One input ([`Clutch::set_engaged`], [`Clutch::latch_stop`] or [`Clutch::reset`]), applied to `pipeline`.
    pub fn input(&mut self, pipeline: &mut Pipeline, input: ClutchInput) -> Transition {
        let t = match input {
            ClutchInput::Engage(e) => self.set_engaged(e),
            ClutchInput::Stop => self.latch_stop(),
            ClutchInput::Reset => self.reset(),
        };
        self.apply(pipeline, t);
        t
    }

    /// [`Clutch::set_engaged`], applied to `pipeline`.
    pub fn engage(&mut self, pipeline: &mut Pipeline, engaged: bool) -> Transition {
        let t = self.set_engaged(engaged);
        self.apply(pipeline, t);
        t
    }

    /// [`Clutch::latch_stop`], applied to `pipeline`.
    pub fn stop(&mut self, pipeline: &mut Pipeline) -> Transition {
        let t = self.latch_stop();
        self.apply(pipeline, t);
        t
    }

    /// A tracker pose through the clutch into `pipeline` (not used while disengaged, refused while stopped).
    pub fn push_pose(&mut self, pipeline: &mut Pipeline, pose: &TrackerPose) -> Result<(), Rejected> {
        let tool = pipeline.config().robot.arm.fk(pipeline.arm_target());
        match self.map_pose(pose, pipeline.calibration(), &tool)? {
            Some(p) => pipeline.push_pose(&p),
            None => Ok(()),
        }
    }

    /// A glove frame through the clutch into `pipeline` (refused while stopped; read but moving no finger while
    /// disengaged), then the fist gesture on the finger targets the frame gives. Returns the gesture's
    /// transition, applied.
    pub fn push_glove(&mut self, pipeline: &mut Pipeline, frame: &GloveFrame) -> Result<Transition, Rejected> {
        let targets = match self.state {
            EngageState::Stopped => return Err(Rejected::Stopped),
            EngageState::Disengaged => pipeline.read_glove(frame)?,
            EngageState::Engaged if self.config.gesture.is_none() => {
                return pipeline.push_glove(frame).map(|()| Transition::None);
            }
            EngageState::Engaged => {
                pipeline.push_glove(frame)?;
                pipeline.finger_targets().to_vec()
            }
        };
        if self.config.gesture.is_none() {
            return Ok(Transition::None);
        }
        let flexion = targets.iter().sum::<f64>() / targets.len().max(1) as f64;
        let t = self.gesture(frame.t, flexion);
        self.apply(pipeline, t);
        Ok(t)
    }
}

#[cfg(test)]
mod tests;
