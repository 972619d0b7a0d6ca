//! Futex wake-ups in the run's shared memory (`pipeline.wait = "futex"`).
//!
//! An iceoryx2 event costs three system calls per wake-up on Linux (the notifier's
//! `sendto` on the listener's Unix datagram socket, the listener's `ppoll` and `recvfrom`),
//! whether or not the listener was asleep: about 6 µs of CPU on a guest whose system call
//! costs 0.5-0.7 µs (`cargo bench -p ipc --bench sample_path`). Here each topic has an
//! event count in one shared page instead: a notify is two atomic operations, plus one
//! `FUTEX_WAKE` only when a subscriber sleeps on the topic; a sleep is one `FUTEX_WAIT`,
//! with a high-resolution timeout. The page is `/dev/shm/<prefix>wake`, so the run's
//! clean-up and leftover checks find it like iceoryx2's own files.
//!
//! The protocol (an event count): the notifier publishes the sample, increments `seq`,
//! then reads `sleepers`; the waiter reads `seq`, checks its queue, increments `sleepers`
//! and sleeps only while `seq` still has the value it read. A notify either comes after
//! the waiter read `seq` (the kernel sees `seq` changed and does not sleep, or the notifier
//! sees a sleeper and wakes it) or before it (then the sample is already in the queue the
//! waiter checks). All operations are sequentially consistent.

use crate::{IpcError, source};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

/// Slots in the page: one per topic, a cache line each.
const SLOTS: usize = 64;
const PAGE: usize = SLOTS * 64;

/// One topic's event count.
#[repr(C, align(64))]
struct Slot {
    /// Incremented by every notify.
    seq: AtomicU32,
    /// Subscribers inside `FUTEX_WAIT` (or about to be) on this topic.
    sleepers: AtomicU32,
}

/// The run's page of event counts, mapped shared.
pub(crate) struct WakeBoard {
    base: *mut Slot,
}

// SAFETY: the page is only accessed through atomics; the mapping lives as long as the board.
unsafe impl Send for WakeBoard {}
// SAFETY: as above.
unsafe impl Sync for WakeBoard {}

impl WakeBoard {
    /// Open (or create, zeroed) the page `/dev/shm/<prefix>wake`.
    pub(crate) fn open(prefix: &str) -> Result<Self, IpcError> {
        let path = format!("/{prefix}wake");
        let fail = |what: &str, e: std::io::Error| IpcError::Service {
            service: "wake page",
            source: format!("{what} /dev/shm{path}: {e}").into(),
        };
        let c_path = std::ffi::CString::new(path.clone()).map_err(|e| IpcError::Name {
            what: "wake page",
            name: path.clone(),
            source: source(e),
        })?;
        // SAFETY: a valid NUL-terminated name; the descriptor is closed below.
        let fd = unsafe { libc::shm_open(c_path.as_ptr(), libc::O_CREAT | libc::O_RDWR, 0o600) };
        if fd < 0 {
            return Err(fail("opening", std::io::Error::last_os_error()));
        }
        // Growing a new page zero-fills it; a page another process already sized keeps its
        // contents (same size, nothing truncated).
        // SAFETY: fd is a valid shared-memory descriptor.
        let sized = unsafe { libc::ftruncate(fd, PAGE as libc::off_t) };
        let err = std::io::Error::last_os_error();
        if sized != 0 {
            // SAFETY: fd is ours.
            unsafe { libc::close(fd) };
            return Err(fail("sizing", err));
        }
        // SAFETY: a fresh shared mapping of PAGE bytes of fd, which is PAGE bytes long.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                PAGE,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                fd,
                0,
            )
        };
        let err = std::io::Error::last_os_error();
        // SAFETY: fd is ours; the mapping keeps the segment.
        unsafe { libc::close(fd) };
        if base == libc::MAP_FAILED {
            return Err(fail("mapping", err));
        }
        Ok(Self { base: base.cast() })
    }

    fn slot(&self, index: usize) -> &Slot {
        // SAFETY: the index is taken modulo SLOTS, the page holds SLOTS slots, zero is a
        // valid Slot, and the mapping outlives &self.
        unsafe { &*self.base.add(index % SLOTS) }
    }

    /// The topic's count now: read it before checking the queue, then [`WakeBoard::sleep`].
    pub(crate) fn seq(&self, index: usize) -> u32 {
        self.slot(index).seq.load(Ordering::SeqCst)
    }

    /// Count a notify; wake the topic's sleepers if there are any.
    pub(crate) fn notify(&self, index: usize) -> Result<(), IpcError> {
        let s = self.slot(index);
        s.seq.fetch_add(1, Ordering::SeqCst);
        if s.sleepers.load(Ordering::SeqCst) > 0 {
            // SAFETY: a futex word in a shared mapping (not FUTEX_PRIVATE: other processes
            // wait on it); no timeout or second address for FUTEX_WAKE.
            let r = unsafe {
                libc::syscall(
                    libc::SYS_futex,
                    s.seq.as_ptr(),
                    libc::FUTEX_WAKE,
                    i32::MAX,
                    std::ptr::null::<libc::timespec>(),
                    std::ptr::null::<u32>(),
                    0u32,
                )
            };
            if r < 0 {
                return Err(IpcError::Send {
                    op: "futex wake",
                    service: "wake page",
                    source: source(std::io::Error::last_os_error()),
                });
            }
        }
        Ok(())
    }

    /// Sleep while the topic's count is still `seen`, at most `timeout`. A notify, a signal
    /// or the timeout ends it; the caller checks its queue and its stop flag either way.
    pub(crate) fn sleep(&self, index: usize, seen: u32, timeout: Duration) -> Result<(), IpcError> {
        let s = self.slot(index);
        s.sleepers.fetch_add(1, Ordering::SeqCst);
        let ts = libc::timespec {
            tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: a futex word in a shared mapping; a valid relative timeout
        // (CLOCK_MONOTONIC, a high-resolution timer).
        let r = unsafe {
            libc::syscall(
                libc::SYS_futex,
                s.seq.as_ptr(),
                libc::FUTEX_WAIT,
                seen,
                &ts as *const libc::timespec,
                std::ptr::null::<u32>(),
                0u32,
            )
        };
        let err = std::io::Error::last_os_error();
        s.sleepers.fetch_sub(1, Ordering::SeqCst);
        if r < 0 {
            match err.raw_os_error() {
                // The count moved (a notify came first), the timeout passed, or a signal.
                Some(libc::EAGAIN) | Some(libc::ETIMEDOUT) | Some(libc::EINTR) => {}
                _ => {
                    return Err(IpcError::Receive {
                        op: "futex wait",
                        service: "wake page",
                        source: source(err),
                    });
                }
            }
        }
        Ok(())
    }
}

impl Drop for WakeBoard {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `open`, unmapped once. The segment itself is removed
        // with the run's other files (RunDomain::remove_all).
        unsafe { libc::munmap(self.base.cast(), PAGE) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A notify before the sleep (the count moved) never sleeps; a notify from another
    /// thread wakes a sleeper long before its timeout; with nobody notifying, the timeout
    /// ends the sleep.
    #[test]
    fn wakes_on_notify_and_times_out_without() {
        /// Removes the test's page however the test ends.
        struct Unlink(std::ffi::CString);
        impl Drop for Unlink {
            fn drop(&mut self) {
                // SAFETY: a valid name.
                unsafe { libc::shm_unlink(self.0.as_ptr()) };
            }
        }
        let prefix = format!("hiltest{}_", std::process::id());
        let _unlink = Unlink(std::ffi::CString::new(format!("/{prefix}wake")).unwrap());
        let a = WakeBoard::open(&prefix).unwrap();
        let b = std::sync::Arc::new(WakeBoard::open(&prefix).unwrap());
        let seen = a.seq(3);
        b.notify(3).unwrap();
        let t = std::time::Instant::now();
        a.sleep(3, seen, Duration::from_secs(5)).unwrap();
        assert!(t.elapsed() < Duration::from_secs(1), "slept past a notify");

        let seen = a.seq(3);
        let b2 = b.clone();
        let waker = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(50));
            b2.notify(3).unwrap();
        });
        let t = std::time::Instant::now();
        a.sleep(3, seen, Duration::from_secs(5)).unwrap();
        waker.join().unwrap();
        assert!(t.elapsed() < Duration::from_secs(2), "not woken");

        let seen = a.seq(4);
        let t = std::time::Instant::now();
        a.sleep(4, seen, Duration::from_millis(20)).unwrap();
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "the timeout did not end the sleep"
        );
        assert_eq!(a.slot(4).sleepers.load(Ordering::SeqCst), 0);
    }
}
