//! Where a recording goes: a file (`.rrd`), a live Rerun viewer over gRPC, or both at once
//! (the SDK's multiple sinks).
//!
//! A viewer must never stop the robot. The SDK's own gRPC sink blocks the logging thread when
//! its queue is full, which it is as soon as the viewer is not there (it keeps trying to
//! connect) or stops reading. So the live side here is [`LiveSink`]: it hands messages to a
//! thread of its own through a bounded queue and never waits; that thread feeds the SDK's
//! [`GrpcSink`]. When the viewer cannot be reached within [`CONNECT_GRACE`], goes away, or
//! falls behind, the live view is dropped with one warning, and the file recording goes on.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::time::{Duration, Instant};

use re_sdk::log::LogMsg;
use re_sdk::sink::{FileSink, GrpcSink, GrpcSinkConnectionState, LogSink, SinkFlushError};
use re_sdk::{RecordingStream, RecordingStreamBuilder};

use crate::RecordError;

/// The Rerun viewer's own gRPC address (`rerun` listens there by default).
pub const DEFAULT_CONNECT_URL: &str = re_sdk::DEFAULT_CONNECT_URL;
/// How long the viewer has to accept the connection before the live view is given up.
pub const CONNECT_GRACE: Duration = Duration::from_secs(3);
/// Messages queued for the viewer before new ones are dropped (the robot never waits).
pub const LIVE_QUEUE: usize = 4096;
/// How long the end of a run waits for the viewer to take what was sent.
pub const LIVE_FLUSH: Duration = Duration::from_secs(5);

/// A live viewer to stream to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Live {
    /// An existing viewer (or `rerun --serve-grpc` / `rerun --save`) at this URL.
    Connect(String),
    /// Start a viewer (the `rerun` command on PATH) and stream to it.
    Spawn,
}

/// Where a recording goes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Sinks {
    pub file: Option<PathBuf>,
    pub live: Option<Live>,
}

impl Sinks {
    /// A file only.
    pub fn file(path: impl Into<PathBuf>) -> Sinks {
        Sinks {
            file: Some(path.into()),
            live: None,
        }
    }

    /// Whether anything is recorded at all.
    pub fn any(&self) -> bool {
        self.file.is_some() || self.live.is_some()
    }

    /// The stream for these sinks (application `apf-stack`). A live viewer that cannot be
    /// started is a warning, not an error: the file is recorded all the same. A URL that is not
    /// a Rerun gRPC URL is an error.
    pub fn open(&self, recording_id: &str) -> Result<RecordingStream, RecordError> {
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = &self.file {
            let file = FileSink::new(path).map_err(|e| RecordError::Create {
                path: path.clone(),
                source: e.into(),
            })?;
            sinks.push(Box::new(file));
        }
        match &self.live {
            None => {}
            Some(Live::Connect(url)) => sinks.push(Box::new(LiveSink::new(url)?)),
            Some(Live::Spawn) => {
                let opts = re_sdk::SpawnOptions::default();
                match re_sdk::spawn(&opts) {
                    Ok(_) => {
                        let url = format!("rerun+http://{}/proxy", opts.connect_addr());
                        sinks.push(Box::new(LiveSink::new(&url)?));
                    }
                    Err(e) => tracing::warn!(
                        "cannot start a Rerun viewer ({e}); get it with `python3 -m pip install rerun-sdk==0.36.3`; recording to the file only"
                    ),
                }
            }
        }
        RecordingStreamBuilder::new("apf-stack")
            .recording_id(recording_id.to_string())
            .set_sinks(sinks)
            .map_err(|source| RecordError::Create {
                path: self.file.clone().unwrap_or_default(),
                source,
            })
    }
}

/// A URL that is not a Rerun gRPC proxy URL.
#[derive(Debug, thiserror::Error)]
#[error("{url:?} is not a Rerun viewer URL (rerun+http://HOST:PORT/proxy): {why}")]
pub struct BadUrl {
    pub url: String,
    pub why: String,
}

/// Checks a viewer URL (for a command line's value parser): a Rerun gRPC proxy URL.
pub fn parse_url(url: &str) -> Result<String, BadUrl> {
    proxy_uri(url).map(|_| url.to_string())
}

fn proxy_uri(url: &str) -> Result<re_sdk::external::re_uri::ProxyUri, BadUrl> {
    use re_sdk::external::re_uri::RedapUri;
    match url.parse::<RedapUri>() {
        Ok(RedapUri::Proxy(uri)) => Ok(uri),
        Ok(_) => Err(BadUrl {
            url: url.into(),
            why: "not a /proxy endpoint".into(),
        }),
        Err(e) => Err(BadUrl {
            url: url.into(),
            why: e.to_string(),
        }),
    }
}

enum Cmd {
    Msg(Box<LogMsg>),
    Flush(SyncSender<()>),
}

/// The live side of a recording: never blocks the caller (see the module doc).
#[derive(Debug)]
pub struct LiveSink {
    url: String,
    queue: SyncSender<Cmd>,
    /// Set once the live view is given up (by either side): the one warning has been said.
    off: Arc<AtomicBool>,
}

impl std::fmt::Debug for Cmd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Cmd::Msg(_) => "Msg",
            Cmd::Flush(_) => "Flush",
        })
    }
}

fn give_up(off: &AtomicBool, url: &str, why: &str) {
    if !off.swap(true, Ordering::SeqCst) {
        tracing::warn!("live viewer at {url}: {why}; live view off, the file recording goes on");
    }
}

impl LiveSink {
    /// Starts the connection to the viewer at `url` (in the background).
    pub fn new(url: &str) -> Result<LiveSink, RecordError> {
        let uri = proxy_uri(url)?;
        let (queue, rx) = std::sync::mpsc::sync_channel(LIVE_QUEUE);
        let off = Arc::new(AtomicBool::new(false));
        let (o, u) = (Arc::clone(&off), url.to_string());
        std::thread::Builder::new()
            .name("live-viewer".into())
            .spawn(move || feed(GrpcSink::new(uri), &rx, &o, &u))
            .map_err(|e| RecordError::Write(Box::new(e)))?;
        Ok(LiveSink {
            url: url.to_string(),
            queue,
            off,
        })
    }
}

/// The feeding thread: forwards while the viewer is connected; while it connects, keeps what
/// arrives (the static world comes first) for at most [`CONNECT_GRACE`].
fn feed(sink: GrpcSink, rx: &Receiver<Cmd>, off: &AtomicBool, url: &str) {
    let mut pending: Vec<Box<LogMsg>> = Vec::new();
    let mut flushes: Vec<SyncSender<()>> = Vec::new();
    loop {
        let cmd = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(c) => Some(c),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if off.load(Ordering::SeqCst) {
            // Given up: drain and drop; answer flushes at once.
            if let Some(Cmd::Flush(done)) = cmd {
                let _ = done.send(());
            }
            pending.clear();
            for done in flushes.drain(..) {
                let _ = done.send(());
            }
            continue;
        }
        match cmd {
            Some(Cmd::Msg(m)) => pending.push(m),
            Some(Cmd::Flush(done)) => flushes.push(done),
            None => {}
        }
        match sink.status() {
            GrpcSinkConnectionState::Connected => {
                for m in pending.drain(..) {
                    sink.send(*m);
                }
                if !flushes.is_empty() {
                    if let Err(e) = sink.flush_blocking(LIVE_FLUSH) {
                        give_up(off, url, &format!("the viewer did not take the data ({e})"));
                    }
                    for done in flushes.drain(..) {
                        let _ = done.send(());
                    }
                }
            }
            GrpcSinkConnectionState::Connecting { started } => {
                if started.elapsed() > CONNECT_GRACE {
                    give_up(
                        off,
                        url,
                        &format!(
                            "no viewer answered within {} s (start one with `rerun`)",
                            CONNECT_GRACE.as_secs()
                        ),
                    );
                }
            }
            GrpcSinkConnectionState::Disconnected(why) => {
                give_up(
                    off,
                    url,
                    &match why {
                        Ok(()) => "the viewer closed the connection".to_string(),
                        Err(e) => format!("the viewer went away ({e})"),
                    },
                );
            }
        }
    }
    // The recording is done. A live connection gets what is left; otherwise drop the sink on
    // this (detached) thread, where its own flush cannot hold anyone up.
    if !off.load(Ordering::SeqCst) && matches!(sink.status(), GrpcSinkConnectionState::Connected) {
        for m in pending.drain(..) {
            sink.send(*m);
        }
        let _ = sink.flush_blocking(LIVE_FLUSH);
    }
    // Its own drop may wait for a connection that never came: here, that holds up no one.
    drop(sink);
}

impl LogSink for LiveSink {
    fn send(&self, msg: LogMsg) {
        if self.off.load(Ordering::Relaxed) {
            return;
        }
        match self.queue.try_send(Cmd::Msg(Box::new(msg))) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                give_up(&self.off, &self.url, "the viewer falls behind");
            }
            Err(TrySendError::Disconnected(_)) => {
                give_up(&self.off, &self.url, "the connection thread ended");
            }
        }
    }

    /// Waits for the viewer to take what was sent, at most `LIVE_FLUSH`; never an error (a
    /// viewer that is gone must not fail the run).
    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        if self.off.load(Ordering::Relaxed) {
            return Ok(());
        }
        let (done, wait) = std::sync::mpsc::sync_channel(1);
        let deadline = Instant::now() + timeout.min(LIVE_FLUSH + CONNECT_GRACE);
        if self.queue.try_send(Cmd::Flush(done)).is_ok()
            && wait
                .recv_timeout(deadline.saturating_duration_since(Instant::now()))
                .is_err()
        {
            give_up(
                &self.off,
                &self.url,
                "the viewer did not take the data in time",
            );
        }
        Ok(())
    }
}
