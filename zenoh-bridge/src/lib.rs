//! teleglove's Zenoh nodes: the bridge that runs the copy-control pipeline for every operator/robot pair, the
//! glove publisher, a simulated robot and an MCAP recorder (the demo that runs them all in one process is the
//! `teleglove-demo` crate).
//!
//! - [`wire`]: the FlatBuffers wire format (schema `schema/teleglove.fbs`), verified on every receive.
//! - [`keys`]: the key-expression scheme (`teleglove/<operator>/<hand>/glove`, `teleglove/<robot>/<arm>/command`, ...).
//! - [`session`]: zenoh's usual options (`-m`, `-e`, `-l`, `-c`) to a session.
//! - [`bridge`], [`glove`], [`robot`], [`record`]: the nodes. Each takes a [`zenoh::Session`], so that the same
//!   code runs as a separate process (`teleglove bridge`, ...) or inside the demo on one shared session.
//!
//! Nodes use zenoh's blocking API from their own threads (no async runtime of ours in the control path).
//! Subscriber callbacks run on zenoh's receive threads, and what they do differs: the bridge's glove callback
//! verifies the frame and runs the pair's control step itself (push, step, encode, command put) and its pose
//! callback the IK, while the recorder's only hands the payload to its writer thread, which verifies it.

pub mod bridge;
pub mod controller;
pub mod glove;
pub mod keys;
pub mod record;
pub mod robot;
pub mod ros2;
pub mod scene;
pub mod session;
pub mod stats;
pub mod view;
pub mod wire;
pub mod world;

/// The code flatc 25.12.19 generates from `schema/teleglove.fbs` (`cargo xtask codegen`; do not edit).
///
/// FlatBuffers accessors use `unsafe` internally after the verifier has checked the buffer; this module is the
/// only place in the crate where `unsafe` appears, and our code only reaches it through verified roots
/// ([`wire::verify`]).
#[allow(unsafe_code, clippy::all, clippy::pedantic, missing_debug_implementations, unused_imports, dead_code)]
#[allow(mismatched_lifetime_syntaxes, rust_2018_idioms, non_camel_case_types, deprecated)]
#[rustfmt::skip]
#[path = "generated/teleglove_generated.rs"]
pub mod generated;

pub use session::SessionOptions;
/// The zenoh crate this library is built with (so that binaries need no second declaration).
pub use zenoh;

/// Errors of the nodes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error("zenoh: {0}")]
    Zenoh(zenoh::Error),
    #[error("invalid name {name:?}: it {reason}")]
    Name { name: String, reason: &'static str },
    #[error("the bridge needs at least one operator/robot pair")]
    NoPairs,
    #[error("the view needs at least one robot arm")]
    NoArms,
    #[error("zenoh mode must be peer, client or router, not {mode:?}")]
    Mode { mode: String },
    #[error("cannot load zenoh config {path}: {source}")]
    ConfigFile { path: std::path::PathBuf, source: zenoh::Error },
    #[error("cannot set zenoh config {key} to {value}: {source}")]
    ConfigKey { key: String, value: String, source: zenoh::Error },
    #[error("robot limits: {0}")]
    Limits(#[from] teleglove_core::limits::LimitsError),
    #[error("cannot start the {what}: {source}")]
    Start { what: &'static str, source: std::io::Error },
    #[error("the {what} panicked")]
    Panicked { what: &'static str },
    #[error("Foxglove view: {message}")]
    Foxglove { message: String },
    #[error("ROS 2 output of {pair}: {source}")]
    Ros2 { pair: String, source: crate::ros2::sink::Ros2SinkError },
    #[error("{path}: {source}")]
    Io { path: std::path::PathBuf, source: std::io::Error },
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("controller for {pair}: {message}")]
    Controller { pair: String, message: String },
    #[error(transparent)]
    Robot(#[from] teleglove_core::robot_source::LoadError),
}

/// Builds a robot from its source (preset, robot file or URDF), reading files from disk.
pub fn load_robot(source: &teleglove_core::robot_source::RobotSource) -> Result<teleglove_core::robot::Robot, Error> {
    Ok(source.load(&|p| std::fs::read_to_string(p))?)
}

impl From<zenoh::Error> for Error {
    fn from(e: zenoh::Error) -> Error {
        Error::Zenoh(e)
    }
}
