//! Several pairs of one bridge, each with its own robot, and the shared collision world of the arms of one body.
//!
//! [`pair_factory`] makes each pair's controller from its own [`PipelineSettings`] (its robot: `--pair
//! alice/left=ar601/left --pair alice/right=ar601/right` runs the left and the right arm of the `ar601` body).

use crate::{Error, bridge::Controller, controller::PipelineSettings, keys::Pair};

/// A factory for [`crate::bridge::Bridge::start`]: each pair's controller from its own settings.
pub fn pair_factory(
    settings: Vec<(Pair, PipelineSettings)>,
) -> impl Fn(&Pair) -> Result<Box<dyn Controller>, Error> + Send + Sync {
    let factories: Vec<_> = settings.into_iter().map(|(p, s)| (p, s.factory())).collect();
    move |pair: &Pair| {
        let (_, f) = factories
            .iter()
            .find(|(p, _)| p == pair)
            .ok_or_else(|| Error::Controller { pair: pair.to_string(), message: "no settings for this pair".into() })?;
        f(pair)
    }
}

/// The arm `spec` of a body preset (`ar601/left`), as the shared world has it: the body and the arm's own links and
/// hand, without the other arms at rest that the single-arm preset [`teleglove_core::robot::Body::arm_robot`] adds
/// (in a shared world the other arms are where their commands put them). With it, the body's name and the arm's
/// name. `None` for any other robot.
pub fn body_arm(
    source: &teleglove_core::robot_source::RobotSource,
) -> Option<(teleglove_core::robot::Body, String, teleglove_core::robot::BodyArm)> {
    let teleglove_core::robot_source::RobotSource::Preset(spec) = source else { return None };
    let (body, arm) = spec.split_once('/')?;
    let body = teleglove_core::robot::Body::preset(body).ok()?;
    let arm_spec = body.arm(arm).ok()?.clone();
    Some((body, arm.to_owned(), arm_spec))
}
