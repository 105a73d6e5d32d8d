//! The demo's orchestration: everything at once on one embedded Zenoh peer session, the emulated glove streams
//! that feed it, its summary and plot, and the instruments it shares with the capacity benchmark.
//!
//! - [`job`]: the glove emulator, the bridge, the simulated robot and the recorder in one process, then a
//!   [`job::DemoSummary`] (`teleglove demo`).
//! - [`emulated`]: the glove emulator's recording as the glove publisher's stream (`teleglove emulate --publish`,
//!   the benchmark's gloves).
//! - [`instrument`]: stall probes and frame fates, to tell what the machine did from what the nodes did.
//!
//! The node library (`teleglove-zenoh-bridge`) knows nothing of the emulator; this crate is where the two meet.

pub mod emulated;
pub mod instrument;
pub mod job;
mod plot;

/// Errors of the demo.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Node(#[from] teleglove_zenoh_bridge::Error),
    #[error("emulator: {0}")]
    Emulator(#[from] teleglove_glove_emulator::EmulatorError),
    #[error("pipeline: {0}")]
    Pipeline(#[from] teleglove_core::pipeline::PipelineError),
    #[error("{path}: {source}")]
    Io { path: std::path::PathBuf, source: std::io::Error },
    #[error("demo: {0}")]
    Config(String),
    #[error("plot {path}: {message}")]
    Plot { path: std::path::PathBuf, message: String },
}

impl From<teleglove_zenoh_bridge::zenoh::Error> for Error {
    fn from(e: teleglove_zenoh_bridge::zenoh::Error) -> Error {
        Error::Node(e.into())
    }
}
