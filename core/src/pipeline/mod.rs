//! The copy-control pipeline: glove frames and tracker poses in, a safe joint trajectory out.

pub mod calibration;
pub mod invariants;
pub mod trajectory;

#[cfg(test)]
mod tests;

pub use trajectory::{JointState, Synchronisation, TrajectoryGenerator, TrajectoryStats};
