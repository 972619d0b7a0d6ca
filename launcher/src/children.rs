//! The launcher's children: finding their binaries, starting them, noticing how they
//! ended, and stopping them.

use ipc::RunId;
use runtime::{Process, ProcessArgs};

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub use rundir::run::ChildExit;

/// How a child ended, from the status `wait` gave; `stopped` when the launcher signalled
/// it.
pub fn exit_of(s: ExitStatus, stopped: bool) -> ChildExit {
    ChildExit {
        exit_code: s.code(),
        signal: s.signal().map(|n| runtime::signals::name(n).to_string()),
        stopped_by_launcher: stopped,
    }
}

/// Why a child could not be started.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    /// Its log file could not be created (the system's error is the source).
    #[error("creating {}", path.display())]
    Log {
        /// The log file (or its directory).
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The binary could not be executed (the system's error is the source).
    #[error("starting {}", binary.display())]
    Exec {
        /// The binary.
        binary: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
}

/// Why the process binaries could not be found.
#[derive(Debug, thiserror::Error)]
pub enum FindError {
    /// A binary is in none of the places looked in.
    #[error(
        "cannot find {binary}{}; {}",
        if dir.as_os_str().is_empty() { String::new() } else { format!(" in {}", dir.display()) },
        if *binary == "link-proc" {
            "build it with `cargo build --release` (or `-p link-proc`; or install it: `cargo install --locked --path link-proc`)"
        } else {
            "build the workspace with `cargo build --release`, or install with `cargo install --locked --path hil`"
        }
    )]
    Missing {
        /// The binary's name.
        binary: &'static str,
        /// Where it was looked for.
        dir: PathBuf,
    },
    /// No place holds every process binary.
    #[error(
        "cannot find the process binaries ({wanted}); looked in: {looked}. Install them beside hil with `cargo install --locked --path hil`, put them on PATH, or set HIL_BIN_DIR"
    )]
    NoSet {
        /// The binaries needed.
        wanted: String,
        /// Each place and what it lacked.
        looked: String,
    },
    /// The launcher's own executable could not be located.
    #[error("locating the hil executable: {0}")]
    Locate(std::io::Error),
}

/// A started child process.
pub struct Kid {
    /// Which process.
    pub name: Process,
    /// The child.
    pub child: Child,
    /// How it ended, once it has.
    pub exit: Option<ChildExit>,
    log: PathBuf,
}

/// A fresh random run id (never 0).
pub fn random_run_id() -> RunId {
    let mut b = [0u8; 8];
    if getrandom::fill(&mut b).is_err() {
        let t = ipc::clock::monotonic_ns() ^ (u64::from(std::process::id()) << 32);
        b = t.to_le_bytes();
    }
    RunId::new(u64::from_le_bytes(b) | 1)
}

/// Where the process binaries are: the first place that holds all of them (a run never
/// mixes binaries of two builds), among `HIL_BIN_DIR` when set (an explicit choice wins
/// over a search; tests and programs embedding the launcher use it), the directory of the
/// running executable (a build, or `cargo install`), then each `PATH` entry.
pub fn binary_dir() -> Result<PathBuf, FindError> {
    let mut places = Vec::new();
    if let Some(d) = std::env::var_os("HIL_BIN_DIR") {
        places.push((PathBuf::from(d), "HIL_BIN_DIR"));
    }
    match std::env::current_exe() {
        Ok(exe) => places.push((
            exe.parent().map(Path::to_owned).unwrap_or_default(),
            "beside hil",
        )),
        Err(e) if places.is_empty() && std::env::var_os("PATH").is_none() => {
            return Err(FindError::Locate(e));
        }
        Err(_) => {}
    }
    if let Some(path) = std::env::var_os("PATH") {
        places.extend(std::env::split_paths(&path).map(|p| (p, "PATH")));
    }
    let wanted: Vec<Process> = Process::CHAIN
        .iter()
        .chain(&[Process::Recorder])
        .copied()
        .collect();
    let mut looked = Vec::new();
    for (dir, why) in places {
        let missing: Vec<&str> = wanted
            .iter()
            .map(|p| p.binary())
            .filter(|b| !dir.join(b).is_file())
            .collect();
        if missing.is_empty() {
            return Ok(dir);
        }
        // Name the places that hold some of the set (PATH entries without any are noise).
        if missing.len() < wanted.len() || why != "PATH" {
            looked.push(format!(
                "{} ({why}: no {})",
                dir.display(),
                missing.join(", ")
            ));
        }
    }
    if looked.is_empty() {
        looked.push("nowhere with any of them".into());
    }
    Err(FindError::NoSet {
        wanted: wanted
            .iter()
            .map(|p| p.binary())
            .collect::<Vec<_>>()
            .join(", "),
        looked: looked.join("; "),
    })
}

/// Check that `p`'s binary is in `dir` (the link's is built only on request).
pub fn require(dir: &Path, p: Process) -> Result<(), FindError> {
    if dir.join(p.binary()).is_file() {
        return Ok(());
    }
    Err(FindError::Missing {
        binary: p.binary(),
        dir: dir.to_owned(),
    })
}

/// Start process `name` of a run from the binaries in `bins`, with the run's `args` and
/// `extra` (the process's own), its output going to `DIR/logs/<binary>.log`, in a process
/// group of its own (a Ctrl-C reaches the launcher only, which stops the children in
/// order).
pub fn spawn_child(
    bins: &Path,
    args: &ProcessArgs,
    name: Process,
    extra: &[std::ffi::OsString],
) -> Result<Kid, SpawnError> {
    let logs = args.out.join("logs");
    std::fs::create_dir_all(&logs).map_err(|source| SpawnError::Log {
        path: logs.clone(),
        source,
    })?;
    let log = logs.join(format!("{}.log", name.binary()));
    let log_err = |source| SpawnError::Log {
        path: log.clone(),
        source,
    };
    let out = runtime::files::create_replacing(&log).map_err(log_err)?;
    let err = out.try_clone().map_err(log_err)?;
    let binary = bins.join(name.binary());
    let child = std::process::Command::new(&binary)
        .args(args.to_args())
        .args(extra)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .process_group(0)
        .spawn()
        .map_err(|source| SpawnError::Exec { binary, source })?;
    Ok(Kid {
        name,
        child,
        exit: None,
        log,
    })
}

/// A child's exit as a file descriptor to sleep on (`pidfd_open`, Linux 5.3).
struct ExitWatch(std::os::fd::OwnedFd);

impl ExitWatch {
    /// `None` where the kernel has no pidfd: the caller then polls.
    fn open(pid: u32) -> Option<Self> {
        // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
        let fd = i32::try_from(fd).ok().filter(|fd| *fd >= 0)?;
        // SAFETY: the descriptor was just returned to us and nothing else owns it.
        Some(Self(unsafe { std::os::fd::FromRawFd::from_raw_fd(fd) }))
    }

    /// Sleep until the process has exited or `timeout` passed.
    fn wait(&self, timeout: Duration) {
        let mut pfd = libc::pollfd {
            fd: std::os::fd::AsRawFd::as_raw_fd(&self.0),
            events: libc::POLLIN,
            revents: 0,
        };
        let ts = libc::timespec {
            tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: one valid pollfd and a valid timespec; an error or EINTR just returns.
        unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    }
}

impl Kid {
    /// Wait for the child to end by itself for up to `timeout`, then kill it.
    pub fn finish(&mut self, timeout: Duration) -> ChildExit {
        let until = Instant::now() + timeout;
        // Woken by the exit itself (a pidfd), where the kernel has them: a recorded `hil
        // sim` waits for its recorder, and the sleeps below (doubling to 5 ms) came 2-7 ms
        // after its exit. Without: short sleeps first, since a child that is closing its
        // files exits within milliseconds.
        let exited = ExitWatch::open(self.child.id());
        let mut nap = Duration::from_micros(100);
        loop {
            if let Ok(Some(s)) = self.child.try_wait() {
                return exit_of(s, false);
            }
            if let Some(w) = &exited {
                w.wait(until.saturating_duration_since(Instant::now()));
                if let Ok(Some(s)) = self.child.try_wait() {
                    return exit_of(s, false);
                }
            }
            if Instant::now() > until {
                let _ = self.child.kill();
                return match self.child.wait() {
                    Ok(s) => exit_of(s, true),
                    Err(_) => ChildExit {
                        exit_code: None,
                        signal: None,
                        stopped_by_launcher: true,
                    },
                };
            }
            std::thread::sleep(nap);
            nap = (nap * 2).min(Duration::from_millis(5));
        }
    }

    fn term(&self) {
        // SAFETY: signalling our own child by pid.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
    }

    fn kill_and_reap(&mut self) {
        let _ = self.child.kill();
        if let Ok(s) = self.child.wait() {
            self.exit = Some(exit_of(s, true));
        }
    }

    /// The child's last `error:` line in its log, if it wrote one.
    pub fn last_error(&self) -> Option<String> {
        let text = std::fs::read_to_string(&self.log).ok()?;
        text.lines()
            .rev()
            .find(|l| l.starts_with("error:"))
            .map(|l| l.trim_start_matches("error: ").to_string())
    }
}

/// The children of a run.
pub struct Children(pub Vec<Kid>);

impl Children {
    /// The first child that ended on its own since the last call, with how.
    pub fn check(&mut self) -> Option<(Process, ChildExit)> {
        for k in self.0.iter_mut().filter(|k| k.exit.is_none()) {
            if let Ok(Some(s)) = k.child.try_wait() {
                let e = exit_of(s, false);
                k.exit = Some(e.clone());
                return Some((k.name, e));
            }
        }
        None
    }

    /// What each chain stage's process is doing now, in chain order (`None` for one the
    /// launcher did not start, such as an external controller, or that has ended). The
    /// controller slot is the link's on a run with the controller on another host.
    pub fn chain_states(&self) -> [Option<monitor::stall::ProcState>; 4] {
        std::array::from_fn(|i| {
            let slot = Process::CHAIN[i];
            self.0
                .iter()
                .find(|k| {
                    k.name == slot || (slot == Process::Controller && k.name == Process::Link)
                })
                .filter(|k| k.exit.is_none())
                .and_then(|k| monitor::stall::ProcState::of_pid(k.child.id()))
        })
    }

    /// `name`'s last error line, as ": <line>" (empty when it wrote none).
    pub fn detail(&self, name: Process) -> String {
        self.0
            .iter()
            .find(|k| k.name == name)
            .and_then(Kid::last_error)
            .map(|l| format!(": {l}"))
            .unwrap_or_default()
    }

    /// Wait for everyone to leave on their own (after STOP) for `grace`: SIGTERM whoever is
    /// still running halfway, SIGKILL at the end, and reap everyone.
    pub fn stop_all(&mut self, grace: Duration) {
        let until = Instant::now() + grace;
        let mut termed = false;
        loop {
            let mut running = 0;
            for k in self.0.iter_mut().filter(|k| k.exit.is_none()) {
                match k.child.try_wait() {
                    Ok(Some(s)) => k.exit = Some(exit_of(s, termed)),
                    _ => running += 1,
                }
            }
            if running == 0 {
                return;
            }
            if !termed && Instant::now() + grace / 2 > until {
                self.0
                    .iter()
                    .filter(|k| k.exit.is_none())
                    .for_each(Kid::term);
                termed = true;
            }
            if Instant::now() > until {
                self.0
                    .iter_mut()
                    .filter(|k| k.exit.is_none())
                    .for_each(Kid::kill_and_reap);
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Stop every child quickly (an abort): SIGTERM now, SIGKILL after `grace` (the
    /// recorder gets longer, to flush and close its file).
    pub fn abort_all(&mut self, grace: Duration) {
        self.0
            .iter()
            .filter(|k| k.exit.is_none())
            .for_each(Kid::term);
        let start = Instant::now();
        let allowed = |k: &Kid| {
            if k.name == Process::Recorder {
                grace * 20
            } else {
                grace
            }
        };
        while self
            .0
            .iter()
            .any(|k| k.exit.is_none() && start.elapsed() < allowed(k))
        {
            for k in self.0.iter_mut().filter(|k| k.exit.is_none()) {
                if let Ok(Some(s)) = k.child.try_wait() {
                    k.exit = Some(exit_of(s, true));
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        self.0
            .iter_mut()
            .filter(|k| k.exit.is_none())
            .for_each(Kid::kill_and_reap);
    }
}
