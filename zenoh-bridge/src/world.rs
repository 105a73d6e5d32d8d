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
