//! The recorder: everything under `teleglove/**` into an MCAP file, FlatBuffers schema embedded.
//!
//! One MCAP channel per key expression (the topic is the key), message encoding `flatbuffer`, all channels sharing
//! one schema record: `teleglove.wire.Message` with the binary schema (`.bfbs`) as data, as the MCAP registry and
//! Foxglove expect. `log_time` is the local receive time, `publish_time` the sender's `sent_ns`.
//!
//! No loss: the subscriber callback only copies the payload into an unbounded queue that a writer thread drains,
//! so zenoh's receive threads never wait for the disk; per key, sequence numbers are checked and gaps counted
//! (the summary's `missing`). Payloads that fail verification are counted and not written. [`Recorder::stop`]
//! drains the queue and finalises the file (summary and index); the CLI calls it on Ctrl-C.

use std::{
    collections::BTreeMap,
    fs::File,
    io::BufWriter,
    path::PathBuf,
    sync::mpsc::{Receiver, Sender},
    thread::JoinHandle,
    time::Duration,
};

use zenoh::{Session, Wait};

use crate::{
    Error, keys,
    stats::{RateLimited, SeqTracker},
    wire,
};

/// The recorder's settings.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// The MCAP file to write.
    pub out: PathBuf,
    /// What to record (default `teleglove/**`).
    pub key_expr: String,
    /// The recorder's name (for its liveliness token).
    pub name: String,
    /// The robot model (preset) whose Foxglove channels (`/tf`, `/<robot>/<arm>/joint_states`) are written beside
    /// the raw ones, from the commands (see [`crate::view::McapView`]); `None`: raw channels only.
    pub view_model: Option<String>,
    /// The obstacles those channels draw on `/<robot>/<arm>/collision` (a scene file's, robot base frame);
    /// `None`: the preset's scene.
    pub view_scene: Option<teleglove_core::collision::Scene>,
}

impl RecorderConfig {
    /// Records everything into `out`.
    pub fn new(out: impl Into<PathBuf>) -> RecorderConfig {
        RecorderConfig {
            out: out.into(),
            key_expr: keys::ALL.into(),
            name: "recorder".into(),
            view_model: Some("paper".into()),
            view_scene: None,
        }
    }
}

/// Per key: what was recorded.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct KeyStats {
    pub messages: u64,
    /// Sequence numbers missing between the first and the last message.
    pub missing: u64,
    pub out_of_order: u64,
    pub first_seq: Option<u64>,
    pub last_seq: Option<u64>,
}

/// What the recorder wrote.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RecordSummary {
    pub path: PathBuf,
    pub messages: u64,
    /// Payloads that failed verification (not written).
    pub invalid: u64,
    /// Sum of the per-key gaps.
    pub missing: u64,
    pub keys: BTreeMap<String, KeyStats>,
}

struct Item {
    key: String,
    payload: Vec<u8>,
    log_time: u64,
}

/// A running recorder.
#[derive(Debug)]
pub struct Recorder {
    subscriber: Option<zenoh::pubsub::Subscriber<()>>,
    token: Option<zenoh::liveliness::LivelinessToken>,
    tx: Option<Sender<Item>>,
    thread: Option<JoinHandle<Result<RecordSummary, Error>>>,
}

impl Recorder {
    /// Creates the file and subscribes.
    pub fn start(session: &Session, cfg: RecorderConfig) -> Result<Recorder, Error> {
        if let Some(dir) = cfg.out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.to_path_buf(), source })?;
        }
        let file = File::create(&cfg.out).map_err(|source| Error::Io { path: cfg.out.clone(), source })?;
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("teleglove")
            .create(BufWriter::with_capacity(1 << 20, file))?;
        let schema = writer.add_schema(wire::ROOT_TABLE, "flatbuffer", wire::BFBS)?;
        let (tx, rx) = std::sync::mpsc::channel::<Item>();
        let path = cfg.out.clone();
        let view = cfg
            .view_model
            .clone()
            .map(|m| crate::view::McapView::new(m, crate::view::RECORDING_RATE_HZ).with_scene(cfg.view_scene.clone()));
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || write_loop(writer, schema, rx, path, view))
            .map_err(|source| Error::Start { what: "recorder thread", source })?;
        let callback_tx = tx.clone();
        let subscriber = session
            .declare_subscriber(cfg.key_expr.clone())
            .callback(move |sample| {
                let item = Item {
                    key: sample.key_expr().as_str().to_owned(),
                    payload: sample.payload().to_bytes().into_owned(),
                    log_time: wire::now_ns(),
                };
                // The writer only goes away after the subscriber is undeclared.
                let _ = callback_tx.send(item);
            })
            .wait()?;
        let token = session.liveliness().declare_token(keys::recorder_alive(&cfg.name)).wait()?;
        Ok(Recorder { subscriber: Some(subscriber), token: Some(token), tx: Some(tx), thread: Some(thread) })
    }

    /// Undeclares the subscriber, writes what is queued and finalises the file.
    pub fn stop(mut self) -> Result<RecordSummary, Error> {
        if let Some(s) = self.subscriber.take()
            && let Err(e) = s.undeclare().wait()
        {
            tracing::warn!("recorder: undeclare failed: {e}");
        }
        drop(self.token.take());
        drop(self.tx.take());
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(result)) => result,
            _ => Err(Error::Panicked { what: "recorder thread" }),
        }
    }
}

fn write_loop(
    mut writer: mcap::Writer<BufWriter<File>>,
    schema: u16,
    rx: Receiver<Item>,
    path: PathBuf,
    mut view: Option<crate::view::McapView>,
) -> Result<RecordSummary, Error> {
    let mut channels: BTreeMap<String, (u16, SeqTracker, u32)> = BTreeMap::new();
    let mut summary = RecordSummary { path, ..RecordSummary::default() };
    let mut log = RateLimited::new(Duration::from_secs(1));
    let no_metadata = BTreeMap::new();
    let mut result = Ok(());
    // `recv` ends when every sender is gone: the callback's after undeclaration, and ours in `stop`.
    while let Ok(item) = rx.recv() {
        let (seq, sent_ns) = match wire::decode(&item.payload) {
            Ok(msg) => {
                if let Some(view) = &mut view
                    && let Err(e) = view.on_message(&mut writer, &item.key, &msg, item.log_time)
                {
                    result = Err(e);
                    break;
                }
                (msg.body.seq(), msg.sent_ns)
            }
            Err(e) => {
                summary.invalid += 1;
                log.log(|held| tracing::warn!(key = %item.key, held_back = held, "recorder: not recorded: {e}"));
                continue;
            }
        };
        let entry = match channels.get_mut(&item.key) {
            Some(e) => e,
            None => {
                let id = writer.add_channel(schema, &item.key, "flatbuffer", &no_metadata)?;
                channels.entry(item.key.clone()).or_insert((id, SeqTracker::default(), 0))
            }
        };
        entry.1.observe(seq);
        let header = mcap::records::MessageHeader {
            channel_id: entry.0,
            sequence: entry.2,
            log_time: item.log_time,
            publish_time: sent_ns,
        };
        entry.2 = entry.2.wrapping_add(1);
        if let Err(e) = writer.write_to_known_channel(&header, &item.payload) {
            result = Err(e);
            break;
        }
        summary.messages += 1;
    }
    let finished = writer.finish();
    result?;
    finished?;
    for (key, (_, seq, _)) in channels {
        summary.missing += seq.missing;
        summary.keys.insert(
            key,
            KeyStats {
                messages: seq.received,
                missing: seq.missing,
                out_of_order: seq.out_of_order(),
                first_seq: seq.first,
                last_seq: seq.last(),
            },
        );
    }
    Ok(summary)
}
