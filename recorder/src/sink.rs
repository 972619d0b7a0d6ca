//! The `.rrd` file: rerun's own encoder on a thread of its own, like rerun's `FileSink`,
//! with two differences that were measured or needed. The compression is a choice (the
//! `FileSink` always compresses; LZ4 was 60 % of the encoding's CPU: `cargo bench -p
//! recorder`), and the first error writing the file (a full disk) is kept and reported: at
//! the next flush, and once the file is closed ([`RrdFileClosed::wait`]), where the
//! `FileSink` logs it and goes on.

use rerun::external::re_log_encoding::{EncodingOptions, rrd::Encoder};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

pub use runtime::rrd::RrdCompression as Compression;

/// Why the file could not be started.
#[derive(Debug, thiserror::Error)]
pub enum RrdFileError {
    /// The file could not be created.
    #[error("{path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The stream header could not be written.
    #[error("{path}: {message}")]
    Header {
        /// The file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
    /// The writer thread could not be started.
    #[error("starting the file writer: {0}")]
    Thread(std::io::Error),
}

enum Cmd {
    Msg(Box<LogMsg>),
    Flush(SyncSender<()>),
}

/// The first error of the writer thread, shared with the sink and the closing handle.
type FirstError = Arc<Mutex<Option<String>>>;

fn first_error(e: &FirstError) -> Option<String> {
    e.lock().unwrap_or_else(PoisonError::into_inner).clone()
}

fn keep_error(e: &FirstError, message: String) {
    let mut slot = e.lock().unwrap_or_else(PoisonError::into_inner);
    if slot.is_none() {
        *slot = Some(message);
    }
}

/// A rerun sink writing one `.rrd` file.
pub struct RrdFile {
    // Only the recorder's thread sends; the mutex is what `LogSink: Sync` asks for.
    tx: Mutex<Option<SyncSender<Cmd>>>,
    thread: Mutex<Option<std::thread::JoinHandle<()>>>,
    error: FirstError,
}

/// Why an `.rrd` file did not end complete.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloseError {
    /// Writing or closing it failed: the first error (`writing run.rrd: No space left on
    /// device`); what was written before it is readable.
    #[error("{0}")]
    Write(String),
    /// The writer did not close it within the time asked.
    #[error("the file was not closed within {0:.0} s")]
    Timeout(f64),
    /// The writer thread ended without saying how the file ended.
    #[error("the file writer stopped")]
    WriterGone,
}

/// Tells when the file is complete (footer written, file closed), and how it ended.
pub struct RrdFileClosed {
    done: Receiver<Result<(), String>>,
}

impl RrdFileClosed {
    /// Wait up to `timeout` for the file to be closed (the sink is closed when the
    /// recording stream that owns it is dropped). The error is the first one writing it.
    pub fn wait(&self, timeout: Duration) -> Result<(), CloseError> {
        match self.done.recv_timeout(timeout) {
            Ok(r) => r.map_err(CloseError::Write),
            Err(RecvTimeoutError::Timeout) => Err(CloseError::Timeout(timeout.as_secs_f64())),
            Err(RecvTimeoutError::Disconnected) => Err(CloseError::WriterGone),
        }
    }
}

impl RrdFile {
    /// Create `path` (replacing it) and start writing it, compressed as `compression` says.
    pub fn create(
        path: &Path,
        compression: Compression,
    ) -> Result<(Self, RrdFileClosed), RrdFileError> {
        let file =
            runtime::files::create_replacing(path).map_err(|source| RrdFileError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        let options = match compression {
            Compression::Off => EncodingOptions::PROTOBUF_UNCOMPRESSED,
            Compression::Lz4 => EncodingOptions::PROTOBUF_COMPRESSED,
        };
        // Buffered: with a `write` per chunk, as rerun's `FileSink` does, the same bytes
        // cost 0.06-0.13 µs more CPU a case1 frame here (`cargo bench -p recorder`, three
        // alternating pairs). A killed recorder loses up to the buffer's 1 MB besides the
        // frames it had not sent yet. The header goes through at once, so a file that
        // cannot be written fails here.
        let header_error =
            |e: rerun::external::re_log_encoding::EncodeError| RrdFileError::Header {
                path: path.to_path_buf(),
                message: e.to_string(),
            };
        let out = BufWriter::with_capacity(1 << 20, file);
        let mut encoder =
            Encoder::new_eager(rerun::build_info().version, options, out).map_err(header_error)?;
        encoder.flush_blocking().map_err(header_error)?;
        // A queue of whole chunks: a full one makes the recorder wait, as the `FileSink` does.
        let (tx, rx) = std::sync::mpsc::sync_channel::<Cmd>(256);
        let (done_tx, done) = std::sync::mpsc::sync_channel(1);
        let error: FirstError = Arc::default();
        let thread_error = error.clone();
        let name = path.display().to_string();
        let thread = std::thread::Builder::new()
            .name("rrd_writer".into())
            .spawn(move || {
                for cmd in rx {
                    match cmd {
                        Cmd::Msg(m) => {
                            if first_error(&thread_error).is_none()
                                && let Err(e) = encoder.append(&m)
                            {
                                keep_error(&thread_error, format!("writing {name}: {e}"));
                            }
                        }
                        Cmd::Flush(ack) => {
                            if first_error(&thread_error).is_none()
                                && let Err(e) = encoder.flush_blocking()
                            {
                                keep_error(&thread_error, format!("writing {name}: {e}"));
                            }
                            let _ = ack.send(());
                        }
                    }
                }
                // The sink is gone: write the footer and close the file.
                if first_error(&thread_error).is_none() {
                    let closed = encoder.finish().map_err(|e| e.to_string()).and_then(|()| {
                        encoder
                            .into_inner()
                            .map_err(|e| e.to_string())
                            .and_then(|w| w.into_inner().map_err(|e| e.error().to_string()))
                            .map(drop)
                    });
                    if let Err(e) = closed {
                        keep_error(&thread_error, format!("closing {name}: {e}"));
                    }
                }
                let _ = done_tx.send(first_error(&thread_error).map_or(Ok(()), Err));
            })
            .map_err(RrdFileError::Thread)?;
        Ok((
            Self {
                tx: Mutex::new(Some(tx)),
                thread: Mutex::new(Some(thread)),
                error,
            },
            RrdFileClosed { done },
        ))
    }

    fn send_cmd(&self, cmd: Cmd) -> bool {
        let tx = self.tx.lock().unwrap_or_else(PoisonError::into_inner);
        tx.as_ref().is_some_and(|tx| tx.send(cmd).is_ok())
    }
}

impl LogSink for RrdFile {
    fn send(&self, msg: LogMsg) {
        self.send_cmd(Cmd::Msg(Box::new(msg)));
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let (ack, flushed) = std::sync::mpsc::sync_channel(1);
        if !self.send_cmd(Cmd::Flush(ack)) {
            return Err(SinkFlushError::failed(
                first_error(&self.error).unwrap_or_else(|| "the file writer stopped".into()),
            ));
        }
        match flushed.recv_timeout(timeout) {
            Ok(()) => match first_error(&self.error) {
                None => Ok(()),
                Some(e) => Err(SinkFlushError::failed(e)),
            },
            Err(RecvTimeoutError::Timeout) => Err(SinkFlushError::Timeout),
            Err(RecvTimeoutError::Disconnected) => Err(SinkFlushError::failed(
                first_error(&self.error).unwrap_or_else(|| "the file writer stopped".into()),
            )),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

impl Drop for RrdFile {
    fn drop(&mut self) {
        // Closing the queue ends the thread, which writes the footer.
        self.tx
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(t) = self
            .thread
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
        {
            let _ = t.join();
        }
    }
}
