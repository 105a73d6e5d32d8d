//! Opening a Zenoh session from zenoh's usual options (`-m`, `-e`, `-l`, `-c`, `--no-multicast-scouting`).

use std::path::PathBuf;

use crate::Error;

/// The batches each link may queue at the real-time priority, which carries the glove frames and the joint
/// commands; zenoh's default is 2, its maximum 16. A link whose sending thread is held up for a moment (this
/// 2-core VM deschedules a virtual CPU for tens of milliseconds when both are busy) fills two 64 KiB batches of
/// commands in about 10 ms at 20 pairs of 1 kHz: after that the commands' Drop publisher drops and a glove's Block
/// publisher blocks. Sixteen ride out about 80 ms. Zenoh allocates a batch only when it is needed, so an idle link
/// costs nothing more.
pub const REAL_TIME_QUEUE_BATCHES: usize = 16;
const REAL_TIME_QUEUE_KEY: &str = "transport/link/tx/queue/size/real_time";
const ZENOH_REAL_TIME_QUEUE: &str = "2";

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
    /// The zenoh configuration these options describe, with teleglove's one change to zenoh's defaults: each
    /// link may queue [`REAL_TIME_QUEUE_BATCHES`] batches at the real-time priority (unless the file sets a value
    /// other than zenoh's default).
    pub fn to_config(&self) -> Result<zenoh::Config, Error> {
        let mut cfg = match &self.config {
            Some(path) => {
                zenoh::Config::from_file(path).map_err(|source| Error::ConfigFile { path: path.clone(), source })?
            }
            None => zenoh::Config::default(),
        };
        let queue_is_default = cfg.get_json(REAL_TIME_QUEUE_KEY).is_ok_and(|v| v.trim() == ZENOH_REAL_TIME_QUEUE);
        let mut set = |key: &str, value: String| {
            cfg.insert_json5(key, &value).map_err(|source| Error::ConfigKey {
                key: key.into(),
                value: value.clone(),
                source,
            })
        };
        if queue_is_default {
            set(REAL_TIME_QUEUE_KEY, REAL_TIME_QUEUE_BATCHES.to_string())?;
        }
        if let Some(mode) = &self.mode {
            if !["peer", "client", "router"].contains(&mode.as_str()) {
                return Err(Error::Mode { mode: mode.clone() });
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
        .map_err(|source| Error::Start { what: "signal runtime", source })?;
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .map_err(|source| Error::Start { what: "SIGTERM listener", source })?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn real_time_queue(cfg: &zenoh::Config) -> String {
        cfg.get_json(REAL_TIME_QUEUE_KEY).expect("the key exists").trim().to_owned()
    }

    #[test]
    fn the_real_time_queue_is_raised_unless_the_file_sets_it() {
        let cfg = SessionOptions::default().to_config().expect("default options");
        assert_eq!(real_time_queue(&cfg), REAL_TIME_QUEUE_BATCHES.to_string());

        let dir = std::env::temp_dir().join(format!("teleglove-session-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("queue.json5");
        std::fs::write(&path, "{ transport: { link: { tx: { queue: { size: { real_time: 4 } } } } } }").expect("write");
        let cfg = SessionOptions { config: Some(path), ..SessionOptions::default() }.to_config().expect("file");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(real_time_queue(&cfg), "4", "a value the file sets is kept");
    }
}
