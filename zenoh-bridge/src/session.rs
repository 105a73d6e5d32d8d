//! Opening a Zenoh session from zenoh's usual options (`-m`, `-e`, `-l`, `-c`, `--no-multicast-scouting`).

use std::path::PathBuf;

use crate::Error;

/// How a node joins the network. The fields map onto zenoh's configuration as the zenoh examples do:
/// `mode` → `mode`, `connect` → `connect/endpoints`, `listen` → `listen/endpoints`,
/// `no_multicast_scouting` → `scouting/multicast/enabled: false`; the file, when given, is read first.
#[derive(Debug, Clone, Default)]
pub struct SessionOptions {
    /// `peer`, `client` or `router`; zenoh's default (or the file's) when `None`.
    pub mode: Option<String>,
    /// Endpoints to connect to, e.g. `tcp/127.0.0.1:7447`.
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// A zenoh JSON5 configuration file.
    pub config: Option<PathBuf>,
    /// Turns multicast scouting off (tests and the demo do, so that nothing else on the LAN is discovered).
    pub no_multicast_scouting: bool,
}

impl SessionOptions {
    /// The zenoh configuration these options describe.
    pub fn to_config(&self) -> Result<zenoh::Config, Error> {
        let mut cfg = match &self.config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| Error::Config(format!("cannot load zenoh config {}: {e}", path.display())))?,
            None => zenoh::Config::default(),
        };
        let mut set = |key: &str, value: String| {
            cfg.insert_json5(key, &value).map_err(|e| Error::Config(format!("cannot set {key} to {value}: {e}")))
        };
        if let Some(mode) = &self.mode {
            if !["peer", "client", "router"].contains(&mode.as_str()) {
                return Err(Error::Config(format!("mode must be peer, client or router, not {mode:?}")));
            }
            set("mode", format!("{mode:?}"))?;
        }
        if !self.connect.is_empty() {
            set("connect/endpoints", serde_json::to_string(&self.connect).expect("strings serialise"))?;
        }
        if !self.listen.is_empty() {
            set("listen/endpoints", serde_json::to_string(&self.listen).expect("strings serialise"))?;
        }
        if self.no_multicast_scouting {
            set("scouting/multicast/enabled", "false".into())?;
        }
        Ok(cfg)
    }

    /// Opens the session (blocking).
    pub fn open(&self) -> Result<zenoh::Session, Error> {
        use zenoh::Wait;
        let cfg = self.to_config()?;
        zenoh::open(cfg).wait().map_err(Error::Zenoh)
    }
}

/// Blocks until Ctrl-C (SIGINT) or SIGTERM, or until `timeout` passes; returns whether a signal came.
///
/// Runs its own small single-threaded tokio runtime that only waits for signals: zenoh is never called from it
/// (zenoh's blocking API panics inside a current-thread runtime).
pub fn wait_for_signal(timeout: Option<std::time::Duration>) -> Result<bool, Error> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| Error::Config(format!("cannot start the signal runtime: {e}")))?;
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .map_err(|e| Error::Config(format!("cannot listen for SIGTERM: {e}")))?;
        let sleep = async {
            match timeout {
                Some(t) => tokio::time::sleep(t).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => Ok(true),
            _ = term.recv() => Ok(true),
            _ = sleep => Ok(false),
        }
    })
}
