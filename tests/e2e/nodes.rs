//! `teleglove` node processes for the ecosystem tests (ROS 2 through the bridge, the secured deployment): the
//! binary, started with arguments, its stdout collected, stopped by SIGINT and its final JSON line read back.
//!
//! The binary (shared by every node test and the `ik` CLI test) is built before the tests, never by them:
//! `$TELEGLOVE_BIN`, or the debug build in the target directory ([`teleglove`]).

use std::{
    io::{BufRead, BufReader},
    net::TcpListener,
    path::PathBuf,
    process::{Child, Command, Stdio},
    sync::{Arc, Mutex, OnceLock},
    time::{Duration, Instant},
};

/// The `teleglove` binary: `$TELEGLOVE_BIN` (`cargo xtask test` builds it before the tests and sets it), or the
/// debug build in this test's target directory.
pub fn teleglove() -> &'static PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        // target/<profile>/deps/e2e-<hash> -> target/<profile>
        let profile_dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>").to_path_buf();
        prebuilt("TELEGLOVE_BIN", profile_dir.join("teleglove"), "cargo build -p teleglove --bin teleglove")
    })
}

/// An artefact the tests run but never build themselves (no test runs cargo): the path in the environment variable
/// `var`, else `default` when it exists. Panics with what to run when neither is there.
pub fn prebuilt(var: &str, default: PathBuf, build: &str) -> PathBuf {
    let path = std::env::var_os(var).map(PathBuf::from).unwrap_or(default);
    assert!(
        path.exists(),
        "{} does not exist: `cargo xtask test` builds it before the tests; to run the tests alone, `{build}` first \
         (or set {var})",
        path.display()
    );
    path
}

/// A free loopback TCP port (the OS picks it; the listener is closed at once).
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").expect("bind").local_addr().expect("address").port()
}

/// Turns string slices into arguments.
pub fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// One node process, its stdout collected line by line.
pub struct Node {
    name: String,
    child: Child,
    stdout: Arc<Mutex<Vec<String>>>,
}

impl Node {
    /// Starts `teleglove <args>`.
    pub fn spawn(name: &str, args: &[String]) -> Node {
        Node::spawn_in(name, args, None)
    }

    /// Starts `teleglove <args>` in directory `cwd` (relative paths in its configuration are resolved there).
    pub fn spawn_in(name: &str, args: &[String], cwd: Option<&std::path::Path>) -> Node {
        let mut cmd = Command::new(teleglove());
        if let Some(dir) = cwd {
            cmd.current_dir(dir);
        }
        let mut child = cmd
            .args(args)
            // `TELEGLOVE_NODE_LOG` (a tracing filter) makes the nodes say more when a test is being investigated.
            .env("RUST_LOG", std::env::var("TELEGLOVE_NODE_LOG").unwrap_or_else(|_| "warn".into()))
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        let stdout = Arc::new(Mutex::new(Vec::new()));
        let pipe = child.stdout.take().expect("stdout");
        let lines = stdout.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                lines.lock().expect("lines").push(line);
            }
        });
        Node { name: name.into(), child, stdout }
    }

    /// Whether the process still runs.
    pub fn is_running(&mut self) -> bool {
        self.child.try_wait().expect("try_wait").is_none()
    }

    /// Waits for the process to end by itself (bounded), and returns its final JSON line.
    pub fn wait_json(mut self, within: Duration) -> serde_json::Value {
        let deadline = Instant::now() + within;
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                assert!(status.success(), "{} exited with {status}", self.name);
                break;
            }
            assert!(Instant::now() < deadline, "{} did not finish within {within:?}", self.name);
            std::thread::sleep(Duration::from_millis(50));
        }
        // Let the reader thread take the last lines.
        std::thread::sleep(Duration::from_millis(100));
        let lines = self.stdout.lock().expect("lines").clone();
        let last = lines
            .iter()
            .rev()
            .find(|l| l.starts_with('{'))
            .unwrap_or_else(|| panic!("{}: no JSON line in {lines:?}", self.name));
        serde_json::from_str(last).expect("JSON line")
    }

    /// The name the node was started with.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sends a signal (`kill`'s argument, e.g. `-KILL`).
    pub fn signal(&self, sig: &str) {
        let _ = Command::new("kill").args([sig, &self.child.id().to_string()]).status();
    }

    /// Waits for the process to end, whatever its status (after a `signal`).
    pub fn wait(&mut self) {
        let _ = self.child.wait();
    }

    /// Ctrl-C, then the final JSON line.
    pub fn interrupt(self) -> serde_json::Value {
        self.signal("-INT");
        self.wait_json(Duration::from_secs(20))
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        if self.is_running() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The multi-process tests run one at a time: each starts several node processes (a bridge stepping at 1 kHz among
/// them), and on a 2-core machine two such tests at once starve each other's bridges of CPU, so frames and
/// commands pile up and their timing assertions fail. A test holds the guard for its whole run.
pub fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    // A test that failed while holding it poisons it; the next one still runs alone.
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}
