//! A viewer connection that can never hold up the run: the gRPC sink runs on a
//! thread of its own behind a bounded queue. When the viewer stalls or dies, messages
//! for it are dropped and counted, and the file copy, a sink of its own, goes on.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, TrySendError};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

/// Messages (chunks) that may wait for the viewer before newer ones are dropped.
const QUEUE_MESSAGES: usize = 1024;
/// The longest a flush waits for the viewer.
pub const FLUSH_TIMEOUT: Duration = Duration::from_secs(5);

enum Work {
    Send(LogMsg),
    Flush(Duration, Sender<Result<(), SinkFlushError>>),
}

/// `inner` on its own thread.
pub struct Detached {
    tx: Sender<Work>,
    dropped: Arc<AtomicU64>,
}

impl Detached {
    pub fn new(inner: impl LogSink) -> Self {
        let (tx, rx) = crossbeam_channel::bounded(QUEUE_MESSAGES);
        // Without a thread the queue's receiver is gone with the closure, and every
        // message counts as dropped: the run and its file copy go on regardless.
        let _ = std::thread::Builder::new()
            .name("vibrogrind-viewer".into())
            .spawn(move || work(&inner, &rx));
        Self {
            tx,
            dropped: Arc::new(AtomicU64::new(0)),
        }
    }

    /// The counter of messages the viewer did not get.
    pub fn dropped(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.dropped)
    }
}

fn work(inner: &impl LogSink, rx: &Receiver<Work>) {
    for job in rx {
        match job {
            Work::Send(msg) => inner.send(msg),
            Work::Flush(timeout, reply) => {
                let _ = reply.send(inner.flush_blocking(timeout));
            }
        }
    }
}

impl LogSink for Detached {
    fn send(&self, msg: LogMsg) {
        match self.tx.try_send(Work::Send(msg)) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let timeout = timeout.min(FLUSH_TIMEOUT);
        let (reply_tx, reply_rx) = crossbeam_channel::bounded(1);
        self.tx
            .send_timeout(Work::Flush(timeout, reply_tx), timeout)
            .map_err(|_| SinkFlushError::Timeout)?;
        reply_rx
            .recv_timeout(timeout)
            .map_err(|_| SinkFlushError::Timeout)?
    }
}
