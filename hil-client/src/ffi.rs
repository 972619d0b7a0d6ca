//! The C API (`include/hil_client.h`, `libhil_client.so`): the Rust session behind an
//! opaque pointer. Functions return 0 (or 1 for a measurement) on success and a negative
//! [`HIL_ERR_*`](HIL_ERR_ARGUMENT) code on failure; [`hil_last_error`] says why, in the
//! calling thread. No function unwinds into C: a panic is caught and reported as an error.

use crate::{Session, attach_with};
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int};
use std::time::Duration;

/// A null pointer or an argument that is not UTF-8.
pub const HIL_ERR_ARGUMENT: c_int = -1;
/// Attaching failed (no live run, another version, iceoryx2 refused).
pub const HIL_ERR_ATTACH: c_int = -2;
/// The run went away before its final marker.
pub const HIL_ERR_RUN_GONE: c_int = -3;
/// The command was refused: a channel not finite or outside its limits.
pub const HIL_ERR_COMMAND: c_int = -4;
/// The transport failed, or the run is over.
pub const HIL_ERR_IPC: c_int = -5;
/// A bug: the library panicked (the message says where).
pub const HIL_ERR_PANIC: c_int = -6;

/// `hil_measurement`: one measurement, as [`crate::Measurement`].
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HilMeasurement {
    /// Base frame index k.
    pub frame: u64,
    /// k times the base period [s].
    pub sim_time_s: f64,
    /// The 13 measured states (model order and units).
    pub measured: [f64; 13],
    /// The scenario's filtered reference `[alpha, beta, phi]` [rad] (NaN off controller
    /// frames).
    pub reference_rad: [f64; 3],
    /// The scenario's raw command `[alpha, beta, phi]` [rad].
    pub command_rad: [f64; 3],
    /// 1 on a controller frame (a command is expected), else 0.
    pub is_controller_frame: i32,
    /// 1 on the run's final marker, else 0.
    pub is_final: i32,
    /// The sensor's CLOCK_MONOTONIC publish time [ns].
    pub publish_ns: u64,
    /// The session's receive time [ns].
    pub recv_ns: u64,
}

/// `hil_session`: opaque to C.
pub struct HilSession(Session);

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn fail(code: c_int, msg: impl std::fmt::Display) -> c_int {
    let text = CString::new(msg.to_string().replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = text);
    code
}

fn guarded(f: impl FnOnce() -> c_int) -> c_int {
    // A panic leaves no session half-updated that C could use: the call fails.
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(c) => c,
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            fail(HIL_ERR_PANIC, format!("hil_client panicked: {what}"))
        }
    }
}

/// # Safety
/// `p` is null or a NUL-terminated string.
unsafe fn text<'a>(p: *const c_char, what: &str) -> Result<&'a str, c_int> {
    if p.is_null() {
        return Err(fail(HIL_ERR_ARGUMENT, format!("{what} is NULL")));
    }
    // SAFETY: the caller passes a NUL-terminated string.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| fail(HIL_ERR_ARGUMENT, format!("{what} is not UTF-8")))
}

/// Attach to the run writing into `run_dir` as `name`, waiting up to `timeout_s` seconds;
/// on success `*out` is the session (close it with [`hil_close`]).
///
/// # Safety
/// `run_dir` and `name` are NUL-terminated strings; `out` points to writable storage.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_attach_timeout(
    run_dir: *const c_char,
    name: *const c_char,
    timeout_s: f64,
    out: *mut *mut HilSession,
) -> c_int {
    guarded(|| {
        if out.is_null() {
            return fail(HIL_ERR_ARGUMENT, "out is NULL");
        }
        // SAFETY: as documented above (one at a time: the first bad one is the error).
        let dir = match unsafe { text(run_dir, "run_dir") } {
            Ok(d) => d,
            Err(c) => return c,
        };
        // SAFETY: as above.
        let name = match unsafe { text(name, "name") } {
            Ok(n) => n,
            Err(c) => return c,
        };
        if !(timeout_s.is_finite() && timeout_s >= 0.0) {
            return fail(
                HIL_ERR_ARGUMENT,
                format!("timeout_s = {timeout_s}: must be >= 0"),
            );
        }
        match attach_with(dir, name, Duration::from_secs_f64(timeout_s)) {
            Ok(s) => {
                // SAFETY: out is writable (checked non-null above).
                unsafe { *out = Box::into_raw(Box::new(HilSession(s))) };
                0
            }
            Err(e) => fail(HIL_ERR_ATTACH, e),
        }
    })
}

/// [`hil_attach_timeout`] with 30 s.
///
/// # Safety
/// As [`hil_attach_timeout`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_attach(
    run_dir: *const c_char,
    name: *const c_char,
    out: *mut *mut HilSession,
) -> c_int {
    // SAFETY: the same contract.
    unsafe { hil_attach_timeout(run_dir, name, 30.0, out) }
}

/// The next measurement into `*out`: 1 for a measurement (the final marker too, with
/// `is_final` set), 0 once the final one was returned, < 0 on error.
///
/// # Safety
/// `s` comes from [`hil_attach`] and is not closed; `out` points to writable storage.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_next(s: *mut HilSession, out: *mut HilMeasurement) -> c_int {
    guarded(|| {
        if s.is_null() || out.is_null() {
            return fail(HIL_ERR_ARGUMENT, "session or out is NULL");
        }
        // SAFETY: a live session from hil_attach, used by one thread at a time.
        let s = unsafe { &(*s).0 };
        match s.recv() {
            Ok(Some(m)) => {
                let v = HilMeasurement {
                    frame: m.frame,
                    sim_time_s: m.sim_time_s,
                    measured: m.measured,
                    reference_rad: m.reference_rad,
                    command_rad: m.command_rad,
                    is_controller_frame: i32::from(m.is_controller_frame),
                    is_final: i32::from(m.is_final),
                    publish_ns: m.publish_ns,
                    recv_ns: m.recv_ns,
                };
                // SAFETY: out is writable (checked non-null above).
                unsafe { *out = v };
                1
            }
            Ok(None) => 0,
            Err(e @ crate::RecvError::RunGone(_)) => fail(HIL_ERR_RUN_GONE, e),
            Err(e) => fail(HIL_ERR_IPC, e),
        }
    })
}

/// Send `command[4]` (`throttle, elevator_deg, aileron_deg, rudder_deg`) for controller
/// frame `frame`: 0, or [`HIL_ERR_COMMAND`] naming the channel that is not finite or
/// outside its limits (nothing is sent then).
///
/// # Safety
/// `s` comes from [`hil_attach`]; `command` points to 4 doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_send(s: *mut HilSession, frame: u64, command: *const f64) -> c_int {
    guarded(|| {
        if s.is_null() || command.is_null() {
            return fail(HIL_ERR_ARGUMENT, "session or command is NULL");
        }
        // SAFETY: as documented above.
        let (s, u) = unsafe { (&(*s).0, *(command as *const [f64; 4])) };
        match s.send(frame, u) {
            Ok(()) => 0,
            Err(e @ (crate::SendError::NonFinite { .. } | crate::SendError::OutOfRange { .. })) => {
                fail(HIL_ERR_COMMAND, e)
            }
            Err(e) => fail(HIL_ERR_IPC, e),
        }
    })
}

/// The limits of the 4 command channels into `min[4]` and `max[4]`.
///
/// # Safety
/// `s` comes from [`hil_attach`]; `min` and `max` point to 4 writable doubles each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_limits(s: *const HilSession, min: *mut f64, max: *mut f64) -> c_int {
    if s.is_null() || min.is_null() || max.is_null() {
        return fail(HIL_ERR_ARGUMENT, "session, min or max is NULL");
    }
    // SAFETY: as documented above.
    unsafe {
        for (i, (lo, hi)) in (*s).0.limits().into_iter().enumerate() {
            *min.add(i) = lo;
            *max.add(i) = hi;
        }
    }
    0
}

/// The trim command into `out[4]`.
///
/// # Safety
/// `s` comes from [`hil_attach`]; `out` points to 4 writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_trim_control(s: *const HilSession, out: *mut f64) -> c_int {
    if s.is_null() || out.is_null() {
        return fail(HIL_ERR_ARGUMENT, "session or out is NULL");
    }
    // SAFETY: as documented above.
    unsafe { *(out as *mut [f64; 4]) = (*s).0.trim_control() };
    0
}

/// The controller period [s] (NaN for a NULL session).
///
/// # Safety
/// `s` comes from [`hil_attach`] or is NULL.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_controller_period_s(s: *const HilSession) -> f64 {
    if s.is_null() {
        return f64::NAN;
    }
    // SAFETY: as documented above.
    unsafe { (*s).0.controller_period_s() }
}

/// Leave the run and free the session (NULL is ignored).
///
/// # Safety
/// `s` comes from [`hil_attach`] and is not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_close(s: *mut HilSession) {
    if !s.is_null() {
        // SAFETY: created by Box::into_raw in hil_attach_timeout.
        drop(unsafe { Box::from_raw(s) });
    }
}

/// The last error of the calling thread ("" if none); valid until its next call that fails.
#[unsafe(no_mangle)]
pub extern "C" fn hil_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The C header's sizes: `sizeof(hil_measurement)` is checked there too.
    #[test]
    fn the_measurement_struct_has_the_headers_size() {
        assert_eq!(
            std::mem::size_of::<HilMeasurement>(),
            8 * (2 + 13 + 3 + 3) + 8 + 16
        );
        assert_eq!(std::mem::align_of::<HilMeasurement>(), 8);
    }

    /// Errors come back as codes and text, not as unwinding.
    #[test]
    fn a_null_argument_is_an_error_with_a_message() {
        let mut out = std::ptr::null_mut();
        // SAFETY: NULL strings are the case under test.
        let r = unsafe { hil_attach(std::ptr::null(), std::ptr::null(), &mut out) };
        assert_eq!(r, HIL_ERR_ARGUMENT);
        // SAFETY: hil_last_error returns a NUL-terminated string.
        let msg = unsafe { CStr::from_ptr(hil_last_error()) }
            .to_str()
            .unwrap();
        assert_eq!(msg, "run_dir is NULL");
    }

    /// No run in the directory: attaching fails after the timeout, saying so.
    #[test]
    fn attaching_to_an_empty_directory_times_out_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("hil-client-none-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = CString::new(dir.to_str().unwrap()).unwrap();
        let n = CString::new("c").unwrap();
        let mut out = std::ptr::null_mut();
        // SAFETY: valid strings and out pointer.
        let r = unsafe { hil_attach_timeout(d.as_ptr(), n.as_ptr(), 0.1, &mut out) };
        assert_eq!(r, HIL_ERR_ATTACH);
        // SAFETY: as above.
        let msg = unsafe { CStr::from_ptr(hil_last_error()) }
            .to_str()
            .unwrap();
        assert!(
            msg.contains("attach.json") && msg.contains("no run"),
            "{msg}"
        );
        assert!(out.is_null());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
