//! What the link's two threads share: per-frame times, counters, and the first fault.
//! Lock-free on the per-message path (atomics); the fault text is written once.

use runtime::report::LinkReport;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Frames remembered: more than a run's messages in flight by far.
const SLOTS: usize = 4096;

/// Per frame: two times [ns], found again by the frame number.
pub struct FrameTimes {
    slots: Vec<[AtomicU64; 3]>,
}

impl Default for FrameTimes {
    fn default() -> Self {
        Self {
            slots: (0..SLOTS)
                .map(|_| {
                    [
                        AtomicU64::new(u64::MAX),
                        AtomicU64::new(0),
                        AtomicU64::new(0),
                    ]
                })
                .collect(),
        }
    }
}

impl FrameTimes {
    /// Remember `(a, b)` for frame `k`.
    pub fn put(&self, k: u64, a: u64, b: u64) {
        let s = &self.slots[k as usize % SLOTS];
        s[0].store(u64::MAX, Ordering::Release);
        s[1].store(a, Ordering::Relaxed);
        s[2].store(b, Ordering::Relaxed);
        s[0].store(k, Ordering::Release);
    }

    /// What was remembered for frame `k`, if it still is.
    pub fn get(&self, k: u64) -> Option<(u64, u64)> {
        let s = &self.slots[k as usize % SLOTS];
        if s[0].load(Ordering::Acquire) != k {
            return None;
        }
        let v = (s[1].load(Ordering::Relaxed), s[2].load(Ordering::Relaxed));
        (s[0].load(Ordering::Acquire) == k).then_some(v)
    }
}

/// The state both threads of one side see.
#[derive(Default)]
pub struct Shared {
    /// Per-frame times.
    pub times: FrameTimes,
    /// Messages sent.
    pub sent: AtomicU64,
    /// Messages received.
    pub received: AtomicU64,
    /// Messages missing between received ones.
    pub gaps: AtomicU64,
    /// Frame samples sent (measurements or commands; the FINAL marker not counted).
    pub frames_sent: AtomicU64,
    /// Frame samples received (likewise).
    pub frames_received: AtomicU64,
    /// The FINAL marker went through the receiving thread.
    pub done: AtomicBool,
    /// Leave now (the run is over, or the other thread failed).
    pub quit: AtomicBool,
    /// Controller host: this host's controller publishes its commands.
    pub peer_ready: AtomicBool,
    faulted: AtomicBool,
    fault: Mutex<Option<String>>,
}

impl Shared {
    /// Record the first fault and tell both threads to leave.
    pub fn fail(&self, why: String) {
        if let Ok(mut f) = self.fault.lock()
            && f.is_none()
        {
            *f = Some(why);
        }
        self.faulted.store(true, Ordering::Release);
        self.quit.store(true, Ordering::Release);
    }

    /// The first fault, if any.
    pub fn fault(&self) -> Option<String> {
        if !self.faulted.load(Ordering::Acquire) {
            return None;
        }
        self.fault.lock().ok().and_then(|f| f.clone())
    }

    /// Whether to leave.
    pub fn quitting(&self) -> bool {
        self.quit.load(Ordering::Acquire)
    }

    /// The link's report for `side` ("plant" or "controller").
    pub fn report(
        &self,
        side: &str,
        endpoint: String,
        peer: Option<String>,
        tls: bool,
    ) -> LinkReport {
        LinkReport {
            side: side.into(),
            endpoint,
            peer,
            sent: self.sent.load(Ordering::Relaxed),
            received: self.received.load(Ordering::Relaxed),
            gaps: self.gaps.load(Ordering::Relaxed),
            frames_sent: self.frames_sent.load(Ordering::Relaxed),
            frames_received: self.frames_received.load(Ordering::Relaxed),
            tls,
        }
    }

    /// One more message sent; returns its sequence number.
    pub fn next_seq(&self) -> u64 {
        self.sent.fetch_add(1, Ordering::Relaxed) + 1
    }
}

/// Start the link's second thread on ports of its own (iceoryx2 ports stay on the thread
/// that opened them): `open` makes them on a fresh endpoint of `domain`, `body` runs with
/// them. Returns once the ports exist, so whoever watches the run's connections sees
/// them before the run starts.
pub fn spawn_with_ports<P>(
    domain: ipc::RunDomain,
    delivery: ipc::Delivery,
    wakeup: ipc::Wakeup,
    open: impl FnOnce(&ipc::Endpoint) -> Result<P, ipc::IpcError> + Send + 'static,
    body: impl FnOnce(P) + Send + 'static,
) -> Result<std::thread::JoinHandle<()>, String> {
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
    let handle = std::thread::Builder::new()
        .name("link-up".into())
        .spawn(move || {
            let ports = ipc::Endpoint::open(&domain, "link-proc-up", delivery, wakeup)
                .and_then(|e| open(&e).map(|p| (e, p)));
            match ports {
                Ok((_endpoint, p)) => {
                    let _ = ready_tx.send(Ok(()));
                    body(p);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(runtime::chain(&e)));
                }
            }
        })
        .map_err(|e| format!("starting the link's second thread: {e}"))?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(handle),
        Ok(Err(e)) => Err(e),
        Err(_) => Err("the link's second thread died while opening its ports".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_are_found_by_frame_until_overwritten() {
        let t = FrameTimes::default();
        t.put(5, 1, 2);
        assert_eq!(t.get(5), Some((1, 2)));
        assert_eq!(t.get(6), None);
        t.put(5 + SLOTS as u64, 3, 4);
        assert_eq!(t.get(5), None);
    }
}
