//! The file sink of a recording: Rerun's `.rrd` encoder on a writer thread, with the footer's
//! memory bounded.
//!
//! Rerun's own `FileSink` (0.36.3) keeps, for the footer (the chunk manifest written when the
//! file is closed), a row of metadata per chunk in memory until the end: measured at about
//! 1 KiB per chunk here (the manifest has one padded column per timeline and component of the
//! whole recording, 54 for a QRC recording). A monitor writes one chunk per entity per window,
//! tens per second, so its memory grew without bound over a long run (35 KiB/s in a 10-minute
//! 1 kHz soak; see `docs/monitor.md`). This sink is the same encoder (same file format, same
//! LZ4 compression) but stops collecting the manifest after [`FooterPolicy::max_chunks`]
//! chunks: the footer's memory is freed, the file is closed without a footer (still a valid
//! `.rrd`, exactly what a killed writer leaves; `rerun rrd optimize` adds one), and
//! [`SinkState::footer_dropped`] says so.

use rerun::external::re_log_encoding::{Encoder, EncodingOptions};
use rerun::external::re_log_types::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// When the footer is given up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FooterPolicy {
    /// Chunks after which the footer is dropped (its memory freed); `u64::MAX`: never.
    pub max_chunks: u64,
}

impl FooterPolicy {
    /// The default bound: 20 000 chunks, about 22 MiB of manifest, which a 1 kHz QRC run
    /// (47 entities, one chunk each per 0.8 s window) reaches after about 6 minutes and a Comp1
    /// run (21 entities) after about 13.
    pub const DEFAULT_MAX_CHUNKS: u64 = 20_000;
}

impl Default for FooterPolicy {
    fn default() -> Self {
        Self {
            max_chunks: Self::DEFAULT_MAX_CHUNKS,
        }
    }
}

/// What the writer thread reports.
#[derive(Debug, Default)]
pub struct SinkState {
    footer_dropped: AtomicBool,
    error: Mutex<Option<String>>,
}

impl SinkState {
    /// Whether the footer was given up (the file will be closed without one).
    pub fn footer_dropped(&self) -> bool {
        self.footer_dropped.load(Ordering::Relaxed)
    }

    /// The first write error, if any (writing stopped there).
    pub fn error(&self) -> Option<String> {
        self.error
            .lock()
            .map(|e| e.clone())
            .unwrap_or_else(|p| p.into_inner().clone())
    }

    fn set_error(&self, e: String) {
        let mut g = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if g.is_none() {
            *g = Some(e);
        }
    }
}

enum Command {
    Send(LogMsg),
    Flush(SyncSender<Result<(), String>>),
}

/// An `.rrd` file sink whose footer memory is bounded (see the module doc).
pub struct BoundedFileSink {
    /// `None` once dropped: closing the channel ends the writer.
    tx: Option<SyncSender<Command>>,
    join: Option<JoinHandle<()>>,
    state: Arc<SinkState>,
}

impl BoundedFileSink {
    /// Creates `path` and starts the writer thread.
    pub fn new(path: &Path, policy: FooterPolicy) -> Result<Self, String> {
        let file = std::fs::File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let encoder = Encoder::new_eager(rerun::build_info().version, EncodingOptions::PROTOBUF_COMPRESSED, file)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let state = Arc::new(SinkState::default());
        // Bounded like Rerun's own sink: a writer that cannot keep up slows the sender.
        let (tx, rx) = sync_channel(1024);
        let thread_state = Arc::clone(&state);
        let target = path.display().to_string();
        let join = std::thread::Builder::new()
            .name("rrd_writer".into())
            .spawn(move || write_loop(encoder, rx, &thread_state, policy, &target))
            .map_err(|e| format!("cannot start the file writer thread: {e}"))?;
        Ok(Self {
            tx: Some(tx),
            join: Some(join),
            state,
        })
    }

    /// The writer's state, shared.
    pub fn state(&self) -> Arc<SinkState> {
        Arc::clone(&self.state)
    }
}

fn write_loop<W: std::io::Write>(
    mut encoder: Encoder<W>,
    rx: Receiver<Command>,
    state: &SinkState,
    policy: FooterPolicy,
    target: &str,
) {
    let mut failed = false;
    // Chunks (arrow messages of every store) written so far.
    let mut chunks: u64 = 0;
    while let Ok(cmd) = rx.recv() {
        match cmd {
            Command::Send(msg) => {
                if failed {
                    continue;
                }
                if matches!(msg, LogMsg::ArrowMsg(..)) {
                    chunks += 1;
                    if chunks > policy.max_chunks && !state.footer_dropped() {
                        encoder.do_not_emit_footer();
                        state.footer_dropped.store(true, Ordering::Relaxed);
                    }
                }
                if let Err(e) = encoder.append(&msg) {
                    state.set_error(format!("writing {target}: {e}"));
                    failed = true;
                }
            }
            Command::Flush(done) => {
                let r = if failed {
                    Err(state.error().unwrap_or_default())
                } else {
                    encoder.flush_blocking().map_err(|e| format!("flushing {target}: {e}"))
                };
                let _ = done.send(r);
            }
        }
    }
    if !failed && let Err(e) = encoder.finish() {
        state.set_error(format!("closing {target}: {e}"));
    }
}

impl LogSink for BoundedFileSink {
    fn send(&self, msg: LogMsg) {
        if let Some(tx) = &self.tx {
            // Fails only if the writer thread is gone (it never stops before the sink drops).
            let _ = tx.send(Command::Send(msg));
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let Some(tx) = &self.tx else {
            return Err(SinkFlushError::failed("the file writer is closed"));
        };
        let (done_tx, done_rx) = sync_channel(1);
        tx.send(Command::Flush(done_tx))
            .map_err(|_| SinkFlushError::failed("the file writer thread ended"))?;
        match done_rx.recv_timeout(timeout) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(message)) => Err(SinkFlushError::failed(message)),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err(SinkFlushError::Timeout),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                Err(SinkFlushError::failed("the file writer thread ended"))
            }
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

impl Drop for BoundedFileSink {
    fn drop(&mut self) {
        // Closing the channel ends the writer loop, which writes the footer (unless dropped).
        drop(self.tx.take());
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}
