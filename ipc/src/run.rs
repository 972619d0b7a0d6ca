//! A run's iceoryx2 domain: its own root directory and file prefix, so two runs on one
//! machine never see each other's samples, and everything a run leaves behind can be found
//! and removed by name.
//!
//! Layout: iceoryx2's node and service files live under `<base>/<run id>/`; its shared
//! memory lives in `/dev/shm/hil<run id>_*`. The launcher holds an exclusive `flock` on
//! `<base>/<run id>.lock` for the run's lifetime: a run whose lock can be taken is dead,
//! and [`remove_stale_runs`] deletes what it left. A held `flock` is released by the
//! kernel when its holder dies, even by SIGKILL, so this needs no pid bookkeeping.
//!
//! A run that spans two hosts (the controller on another computer, over the link) has one
//! domain on each. The controller host's is named apart (`<base>/r<run id>/`,
//! `/dev/shm/hilr<run id>_*`), so both sides can also share one machine, as the tests do.

use crate::{IpcError, source};
use iceoryx2::config::Config;
use iceoryx2::prelude::*;
use std::fs::File;
use std::path::{Path as StdPath, PathBuf};

/// Default base directory of the runs' iceoryx2 files (their static configs, node
/// records, event sockets and locks). On tmpfs: iceoryx2 creates, fsyncs and removes a
/// dozen small files per port, and under `/tmp` on this project's ext4 VMs the ports of a
/// recorded `hil sim` took 20-27 ms to open instead of 9-10 ms.
pub const DEFAULT_BASE: &str = "/dev/shm/iceoryx2/hil";

/// Where shared memory segments live on Linux.
pub const SHM_DIR: &str = "/dev/shm";

pub use rundir::id::{RunId, RunIdError};

/// Which side of a run a domain belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Site {
    /// The plant host: the launcher, the plant and everything but a remote controller.
    #[default]
    Plant,
    /// The controller host of a run whose controller is on another computer.
    Controller,
}

impl Site {
    /// What names this site's files: `""` for the plant host, `"r"` for the controller host.
    fn tag(self) -> &'static str {
        match self {
            Site::Plant => "",
            Site::Controller => "r",
        }
    }
}

/// The longest Unix socket path Linux accepts (`sun_path` less its terminating NUL).
const MAX_SOCKET_PATH: usize = 107;

/// What iceoryx2 0.10 adds to a run's root for its longest socket path, beyond the
/// prefix's length difference between sites (found by trying: a longer base fails to open
/// its event services).
const SOCKET_SUFFIX: usize = 56;

/// The iceoryx2 domain of one run.
#[derive(Clone)]
pub struct RunDomain {
    run_id: RunId,
    base: PathBuf,
    site: Site,
    config: Config,
}

impl std::fmt::Debug for RunDomain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RunDomain({} in {})", self.run_id, self.base.display())
    }
}

/// File prefix of a run's shared memory on the plant host.
pub fn shm_prefix(run_id: RunId) -> String {
    format!("hil{run_id}_")
}

impl RunDomain {
    /// The plant host's domain of `run_id` under `base` (usually [`DEFAULT_BASE`]).
    pub fn new(run_id: RunId, base: &StdPath) -> Result<Self, IpcError> {
        Self::at(run_id, base, Site::Plant)
    }

    /// The domain of `run_id` under `base` on `site`.
    pub fn at(run_id: RunId, base: &StdPath, site: Site) -> Result<Self, IpcError> {
        let mut config = Config::default();
        let prefix = format!("hil{}{run_id}_", site.tag());
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| IpcError::Name {
            what: "file prefix",
            name: prefix.clone(),
            source: source(e),
        })?;
        let root = base.join(format!("{}{run_id}", site.tag()));
        // The socket file names carry the prefix too: the controller site's tag counts
        // again (found by trying: bases of 34 and 31 characters work, 35 and 32 fail).
        if root.as_os_str().len() + SOCKET_SUFFIX + 2 * site.tag().len() > MAX_SOCKET_PATH {
            return Err(IpcError::BaseTooLong {
                base: base.to_path_buf(),
                max_chars: MAX_SOCKET_PATH - SOCKET_SUFFIX - 17 - 3 * site.tag().len(),
            });
        }
        let root_str = root.to_str().ok_or_else(|| IpcError::Name {
            what: "root path (not UTF-8)",
            name: root.display().to_string(),
            source: "iceoryx2 takes UTF-8 paths only".into(),
        })?;
        let path = Path::new(root_str.as_bytes()).map_err(|e| IpcError::Name {
            what: "root path",
            name: root_str.to_string(),
            source: source(e),
        })?;
        config.global.set_root_path(&path);
        Ok(Self {
            run_id,
            base: base.to_owned(),
            site,
            config,
        })
    }

    /// The domain an `attach.json` names: its `root_path` (`<base>/<tag><run id>`) and
    /// `prefix` (`hil<tag><run id>_`). Refused unless both are what [`RunDomain::at`]
    /// makes of the same run id (a file of another version or a hand-edited one).
    pub fn from_attach(run_id: RunId, root_path: &StdPath, prefix: &str) -> Result<Self, IpcError> {
        let site = if prefix.starts_with(&format!("hil{}", Site::Controller.tag())) {
            Site::Controller
        } else {
            Site::Plant
        };
        let bad = |why: String| IpcError::Name {
            what: "attach.json's root_path and prefix",
            name: format!("{} and {prefix}", root_path.display()),
            source: why.into(),
        };
        let base = root_path
            .parent()
            .ok_or_else(|| bad("the root path has no parent".into()))?;
        let d = Self::at(run_id, base, site)?;
        if d.root() != root_path || d.prefix() != prefix {
            return Err(bad(format!(
                "run {run_id} has root {} and prefix {}",
                d.root().display(),
                d.prefix()
            )));
        }
        Ok(d)
    }

    /// The file prefix of this domain's shared memory (iceoryx2's `global.prefix`).
    pub fn prefix(&self) -> String {
        format!("hil{}{}_", self.site.tag(), self.run_id)
    }

    /// The run id.
    pub fn run_id(&self) -> RunId {
        self.run_id
    }

    /// The iceoryx2 configuration of this run.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The run's iceoryx2 directory.
    pub fn root(&self) -> PathBuf {
        self.base
            .join(format!("{}{}", self.site.tag(), self.run_id))
    }

    /// Remove what dead processes of this run left in iceoryx2 (their ports), so live
    /// publishers stop waiting for a subscriber that will never read again. Returns how
    /// many dead nodes were cleaned up.
    pub fn remove_dead_nodes(&self) -> usize {
        let mut dead = 0;
        let _ =
            iceoryx2::node::Node::<iceoryx2::service::ipc::Service>::list(&self.config, |state| {
                if let iceoryx2::node::NodeState::Dead(view) = state
                    && view.try_remove_stale_resources().is_ok()
                {
                    dead += 1;
                }
                CallbackProgression::Continue
            });
        dead
    }

    /// The names of the run's nodes that are alive (each process is one node, named after
    /// it; an external client names its own).
    pub fn alive_node_names(&self) -> Vec<String> {
        use iceoryx2::node::NodeView;
        let mut names = Vec::new();
        let _ =
            iceoryx2::node::Node::<iceoryx2::service::ipc::Service>::list(&self.config, |state| {
                if let iceoryx2::node::NodeState::Alive(view) = state
                    && let Some(d) = view.details()
                {
                    names.push(d.name().as_str().to_string());
                }
                CallbackProgression::Continue
            });
        names
    }

    /// Files of this run still present: iceoryx2's directory entries and shared memory.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let root = self.root();
        if root.exists() {
            collect_files(&root, &mut out);
            out.push(root);
        }
        let prefix = self.prefix();
        if let Ok(rd) = std::fs::read_dir(SHM_DIR) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    out.push(e.path());
                }
            }
        }
        out
    }

    /// Make every shared-memory file of this run owner-only (0600). iceoryx2 0.10 creates
    /// its data segments, configs and event sockets owner-only already, but its global
    /// management segment world-writable (0666); the processes of the run have it open, so
    /// tightening it afterwards changes nothing for them and shuts other users out.
    /// Returns the files changed.
    pub fn restrict_permissions(&self) -> usize {
        use std::os::unix::fs::PermissionsExt;
        let prefix = self.prefix();
        let mut changed = 0;
        if let Ok(rd) = std::fs::read_dir(SHM_DIR) {
            for e in rd.flatten() {
                if !e.file_name().to_string_lossy().starts_with(&prefix) {
                    continue;
                }
                if let Ok(m) = e.metadata()
                    && m.permissions().mode() & 0o077 != 0
                    && std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o600))
                        .is_ok()
                {
                    changed += 1;
                }
            }
        }
        changed
    }

    /// Remove everything of this run (call when no process of it is alive).
    pub fn remove_all(&self) -> usize {
        let files = self.leftovers();
        let n = files.len();
        let _ = std::fs::remove_dir_all(self.root());
        for f in files {
            let _ = std::fs::remove_file(&f);
        }
        let _ = std::fs::remove_file(self.lock_path());
        n
    }

    fn lock_path(&self) -> PathBuf {
        self.base
            .join(format!("{}{}.lock", self.site.tag(), self.run_id))
    }

    /// Take the run's liveness lock (held until the returned guard is dropped). Created
    /// under the base directory's clean-up lock, so a concurrent [`remove_stale_runs`]
    /// never sees a lock file that exists but is not held yet.
    pub fn lock(&self) -> Result<RunLock, IpcError> {
        std::fs::create_dir_all(&self.base).map_err(|source| IpcError::Domain {
            what: "creating",
            path: self.base.clone(),
            source,
        })?;
        let _gc = gc_lock(&self.base)?;
        let path = self.lock_path();
        let file = File::create(&path).map_err(|source| IpcError::Domain {
            what: "creating",
            path: path.clone(),
            source,
        })?;
        if !try_lock(&file) {
            return Err(IpcError::Locked {
                run_id: self.run_id,
            });
        }
        Ok(RunLock { _file: file })
    }
}

fn collect_files(dir: &StdPath, out: &mut Vec<PathBuf>) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                collect_files(&p, out);
            }
            out.push(p);
        }
    }
}

/// The base directory's clean-up lock (exclusive, blocking), held while a run takes its
/// liveness lock and while stale runs are removed.
fn gc_lock(base: &StdPath) -> Result<File, IpcError> {
    let path = base.join(".gc.lock");
    let f = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|source| IpcError::Domain {
            what: "opening",
            path: path.clone(),
            source,
        })?;
    // Released when `f` is closed (std's lock is `flock` on Linux).
    f.lock().map_err(|source| IpcError::Domain {
        what: "locking",
        path,
        source,
    })?;
    Ok(f)
}

/// Take an exclusive lock without waiting; false if another holds it.
fn try_lock(f: &File) -> bool {
    f.try_lock().is_ok()
}

/// Held by the launcher for the run's lifetime: proves the run is alive.
pub struct RunLock {
    _file: File,
}

/// What [`remove_stale_runs`] found.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct StaleReport {
    /// Dead runs removed.
    pub runs: Vec<RunId>,
    /// Files and directories removed.
    pub files: usize,
}

/// Remove the files of every run under `base` whose launcher is gone (its lock is free or
/// missing): its iceoryx2 directory, its lock file and its `/dev/shm/hil<id>_*` segments.
/// Only runs with a directory or lock under `base` are considered, so runs of another base
/// directory (another user, a test) are never touched.
pub fn remove_stale_runs(base: &StdPath) -> StaleReport {
    let mut report = StaleReport::default();
    let Ok(_gc) = gc_lock(base) else {
        return report; // no base directory yet: nothing can be stale
    };
    for (id, domain, alive) in runs_under(base) {
        if !alive {
            report.files += domain.remove_all();
            report.runs.push(id);
        }
    }
    report
}

/// The runs under `base` whose launcher is gone, without touching them (what
/// [`remove_stale_runs`] would remove; `hil doctor` reports them).
pub fn stale_runs(base: &StdPath) -> Vec<RunId> {
    runs_under(base)
        .into_iter()
        .filter(|(_, _, alive)| !alive)
        .map(|(id, _, _)| id)
        .collect()
}

/// Every run with a directory or lock under `base`: `(id, domain, launcher alive)`.
fn runs_under(base: &StdPath) -> Vec<(RunId, RunDomain, bool)> {
    let mut ids = std::collections::BTreeSet::new();
    if let Ok(rd) = std::fs::read_dir(base) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let stem = name.strip_suffix(".lock").unwrap_or(&name);
            let (site, hex) = match stem.strip_prefix('r') {
                Some(h) => (Site::Controller, h),
                None => (Site::Plant, stem),
            };
            if let Ok(id) = hex.parse::<RunId>() {
                ids.insert((id, site == Site::Controller));
            }
        }
    }
    let mut out = Vec::new();
    for (id, far) in ids {
        let site = if far { Site::Controller } else { Site::Plant };
        let Ok(domain) = RunDomain::at(id, base, site) else {
            continue;
        };
        let alive = match File::options().write(true).open(domain.lock_path()) {
            Ok(f) => !try_lock(&f), // taken: the launcher is alive
            Err(_) => false,        // no lock at all: nobody owns the files
        };
        out.push((id, domain, alive));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_base_too_long_for_the_sockets_is_refused_with_the_limit() {
        let ok = |n: usize, site| {
            RunDomain::at(RunId::new(1), StdPath::new(&"x".repeat(n)), site).is_ok()
        };
        assert!(ok(34, Site::Plant) && !ok(35, Site::Plant));
        assert!(ok(31, Site::Controller) && !ok(32, Site::Controller));
        let e =
            RunDomain::at(RunId::new(1), StdPath::new(&"x".repeat(40)), Site::Plant).unwrap_err();
        assert!(e.to_string().contains("at most 34 characters"), "{e}");
    }
}
