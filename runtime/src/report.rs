//! What a process leaves in `DIR/proc/<name>.json` for the launcher: typed on both sides.

//! The types are the `rundir` crate's (the run directory's one schema); the process side
//! fills them here.

pub use rundir::run::ReportStatus;

pub use rundir::process::{
    ActuatorReport, ControllerReport, CpuTime, LinkReport, PlantReport, RecorderReport, Report,
    StageReport,
};

/// The calling process's CPU time so far.
pub fn cpu_time_of_self() -> CpuTime {
    // SAFETY: getrusage fills the zeroed struct it is given; RUSAGE_SELF is valid.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return CpuTime::default();
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    CpuTime {
        user: s(u.ru_utime),
        system: s(u.ru_stime),
    }
}
