//! `hil replay --controller external`: the launcher's side of an open-loop replay through
//! a controller of the user's. This process stands in for the sensor: it opens a run
//! domain of its own, writes `attach.json` (the same contract as `hil run --controller
//! external`, in lockstep), publishes each recorded measurement of a controller step and
//! waits for the command the attached client answers it with. The plant does not fly.

use crate::result::LaunchError;
use ipc::{
    Command, Delivery, Endpoint, IpcError, Measurement, Pub, RunDomain, Sub, Topic, Wakeup, flags,
};
use scenario::Scenario;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Why a controller step of an external controller failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// The command is out of range or not a number (which channel and why).
    #[error("the external controller sent a bad command: {0}")]
    BadCommand(String),
    /// Its command publisher is gone.
    #[error("the external controller left (its command publisher is gone)")]
    Left,
    /// No command for the frame within the watchdog time [s].
    #[error("the external controller sent no command within {0:.1} s")]
    Timeout(f64),
    /// A signal asked to stop.
    #[error("stopped by a signal")]
    Stopped,
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Why no controller could be fed.
#[derive(Debug, thiserror::Error)]
pub enum FeedError {
    /// The attach file could not be written, or the scenario not trimmed.
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// The domain or its ports could not be set up.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Nobody attached in time.
    #[error("no external controller attached within {timeout_s:.1} s (attach to {})", dir.display())]
    NoController {
        /// The attach timeout [s].
        timeout_s: f64,
        /// The directory of the attach file.
        dir: PathBuf,
    },
    /// A signal asked to stop.
    #[error("stopped by a signal while waiting for an external controller")]
    Stopped,
}

struct Ports {
    measurements: Pub<Measurement>,
    commands: Sub<Command>,
    _endpoint: Endpoint,
}

/// A run domain with an external controller attached, fed measurements one step at a time.
/// Dropping it closes its ports and removes the domain.
pub struct ExternalFeed {
    ports: Option<Ports>,
    domain: RunDomain,
    dt_s: f64,
    step_timeout: Duration,
    /// The controller's node name, once attached.
    pub name: Option<String>,
}

impl ExternalFeed {
    /// Open a domain under `ipc_base`, write `dir/attach.json` for `scenario` (lockstep,
    /// external controller; `config` is the scenario file it names) and wait up to the
    /// scenario's `pipeline.attach_timeout_s` for a client.
    pub fn attach(
        scenario: &Scenario,
        config: &Path,
        dir: &Path,
        ipc_base: &Path,
    ) -> Result<Self, FeedError> {
        crate::attach::remove_stale(dir);
        let run_id = crate::children::random_run_id();
        let domain = RunDomain::new(run_id, ipc_base)?;
        let endpoint = Endpoint::open(&domain, "hil-replay", Delivery::Lossless, Wakeup::Event)?;
        let measurements = endpoint.publisher::<Measurement>(Topic::Measurement)?;
        let commands = endpoint.subscriber::<Command>(Topic::Command, ipc::qos::MAX_BUFFER)?;
        let mut feed = Self {
            ports: Some(Ports {
                measurements,
                commands,
                _endpoint: endpoint,
            }),
            domain,
            dt_s: scenario.base_period_s(),
            step_timeout: Duration::from_secs_f64(scenario.pipeline.watchdog_s),
            name: None,
        };
        crate::attach::write(&feed.domain, scenario, config, dir)?;
        // stderr: `hil replay --json` keeps stdout for the JSON.
        eprintln!("{}", crate::attach::how_to_attach(scenario, dir));
        let until = Instant::now() + Duration::from_secs_f64(scenario.pipeline.attach_timeout_s);
        loop {
            let p = feed.ports();
            if p.measurements.connections().1 > 0 && p.commands.connections().0 > 0 {
                break;
            }
            if runtime::signals::stop_requested() {
                return Err(FeedError::Stopped);
            }
            if Instant::now() > until {
                return Err(FeedError::NoController {
                    timeout_s: scenario.pipeline.attach_timeout_s,
                    dir: dir.to_owned(),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        feed.name = feed
            .domain
            .alive_node_names()
            .into_iter()
            .find(|n| n != "hil-replay");
        Ok(feed)
    }

    fn ports(&self) -> &Ports {
        // Some until drop.
        self.ports.as_ref().unwrap_or_else(|| unreachable!())
    }

    /// One controller step: the measurement `y` of frame `frame` out, the client's command
    /// for it back (a bad one, or none within the watchdog time, is the error).
    pub fn step(&mut self, frame: u64, y: &[f64; 13]) -> Result<[f64; 4], StepError> {
        let m = Measurement {
            measured: *y,
            ..Measurement::default()
        };
        let p = self.ports();
        p.measurements.send(m, frame, frame as f64 * self.dt_s)?;
        let until = Instant::now() + self.step_timeout;
        loop {
            while let Some(c) = p.commands.try_recv()? {
                if c.header.run_id != self.domain.run_id().get() || c.header.frame != frame {
                    continue;
                }
                if let Some(what) =
                    crate::watch::check_command(&c.command, &f16_model::CONTROL_LIMITS.range)
                {
                    return Err(StepError::BadCommand(what));
                }
                return Ok(c.command);
            }
            if p.commands.connections().0 == 0 {
                return Err(StepError::Left);
            }
            if Instant::now() > until {
                return Err(StepError::Timeout(self.step_timeout.as_secs_f64()));
            }
            if runtime::signals::stop_requested() {
                return Err(StepError::Stopped);
            }
            p.commands.wait(Duration::from_millis(50))?;
        }
    }

    /// The end: the FINAL marker out (the client forwards it and leaves); waits up to 1 s
    /// for the client's FINAL, so that it leaves cleanly. The domain goes with `self`.
    pub fn finish(self, last_frame: u64) {
        let p = self.ports();
        let fin = Measurement {
            flags: flags::FINAL,
            ..Measurement::default()
        };
        let k = last_frame + 1;
        if p.measurements.send(fin, k, k as f64 * self.dt_s).is_ok() {
            let until = Instant::now() + Duration::from_secs(1);
            'wait: while Instant::now() < until {
                while let Ok(Some(c)) = p.commands.try_recv() {
                    if c.flags & flags::FINAL != 0 {
                        break 'wait;
                    }
                }
                let _ = p.commands.wait(Duration::from_millis(20));
            }
        }
    }
}

impl Drop for ExternalFeed {
    fn drop(&mut self) {
        // The ports close first, then whatever the run created goes.
        self.ports = None;
        self.domain.remove_dead_nodes();
        self.domain.remove_all();
    }
}
