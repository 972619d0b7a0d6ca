//! Recording `hil sim`: the in-process chain publishes each frame on the same topics the
//! process set uses, and the same recorder process writes rerun. So a sim and a run record
//! the same entity paths the same way, and `hil` itself never links rerun.

use crate::children::{ChildArgs, ChildExit, Kid, binary_dir, spawn_child};
use crate::recording::{Recording, RecordingSummary};
use crate::sim::SimOutcome;
use frame::{FrameRecord, Process, Schedule};
use ipc::{
    Command, Delivery, Endpoint, Measurement, PlantState, Pub, RunControl, RunDomain, RunLock,
    Surfaces, Topic, Wakeup, flags,
};
use scenario::Scenario;
use std::path::Path;
use std::time::{Duration, Instant};

/// Why the recorder of a `hil sim` could not be started.
#[derive(Debug, thiserror::Error)]
pub enum FeedError {
    /// The recorder binary is missing.
    #[error(transparent)]
    Find(#[from] crate::children::FindError),
    /// The run's iceoryx2 domain or the publishers could not be set up.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
    /// The recorder could not be started.
    #[error(transparent)]
    Spawn(#[from] crate::children::SpawnError),
    /// It ended, or never subscribed, before the frames began.
    #[error("{0}")]
    Connect(String),
    /// The scenario's initial condition could not be trimmed.
    #[error("initial trim: {0}")]
    Trim(#[from] f16_model::TrimError),
}

/// The recorder of one `hil sim` run and the publishers feeding it.
pub struct SimFeed {
    domain: RunDomain,
    _lock: RunLock,
    // Ports before the endpoint: they are dropped first.
    state: Pub<PlantState>,
    measurement: Pub<Measurement>,
    command: Pub<Command>,
    surfaces: Pub<Surfaces>,
    control: Pub<RunControl>,
    _endpoint: Endpoint,
    kid: Kid,
    prev_surfaces: [f64; 4],
    dt_s: f64,
    schedule: Schedule,
}

impl SimFeed {
    /// Start the recorder for `scenario` (its resolved config at `config`) writing into
    /// `dir`, and wait until it is subscribed.
    pub fn start(
        scenario: &Scenario,
        config: &Path,
        dir: &Path,
        ipc_base: &Path,
        rec: &Recording,
    ) -> Result<Self, FeedError> {
        let bins = binary_dir()?;
        ipc::remove_stale_runs(ipc_base);
        let run_id = crate::children::random_run_id();
        let domain = RunDomain::new(run_id, ipc_base)?;
        let lock = domain.lock()?;
        // Lossless: the simulation waits for the recorder rather than dropping frames.
        let endpoint = Endpoint::open(&domain, "hil-sim", Delivery::Lossless, Wakeup::Poll)?;
        let state = endpoint.publisher(Topic::State)?;
        let measurement = endpoint.publisher(Topic::Measurement)?;
        let command = endpoint.publisher(Topic::Command)?;
        let surfaces = endpoint.publisher(Topic::Surfaces)?;
        let control = endpoint.publisher(Topic::Control)?;
        let args = ChildArgs {
            bins: &bins,
            config,
            dir,
            ipc_base,
            run_id,
        };
        let mut kid = spawn_child(&args, Process::Recorder, &rec.args())?;
        let until = Instant::now() + Duration::from_secs_f64(scenario.pipeline.connect_timeout_s);
        let subscribed = |p: (usize, usize)| p.1 >= 1;
        while !(subscribed(state.connections())
            && subscribed(measurement.connections())
            && subscribed(command.connections())
            && subscribed(surfaces.connections())
            && subscribed(control.connections()))
        {
            if let Ok(Some(s)) = kid.child.try_wait() {
                return Err(FeedError::Connect(format!(
                    "recorder {} before it connected{}",
                    ChildExit::from_status(s, false).describe(),
                    kid.last_error()
                        .map(|l| format!(": {l}"))
                        .unwrap_or_default()
                )));
            }
            if Instant::now() > until {
                let _ = kid.child.kill();
                return Err(FeedError::Connect(
                    "the recorder did not connect in time".into(),
                ));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        control.send_raw(RunControl {
            run_id,
            command: RunControl::START,
            reserved: 0,
            t0_ns: ipc::clock::monotonic_ns(),
        })?;
        let trim = scenario.trim()?;
        Ok(Self {
            domain,
            _lock: lock,
            state,
            measurement,
            command,
            surfaces,
            control,
            _endpoint: endpoint,
            kid,
            prev_surfaces: trim.control.as_array(),
            dt_s: scenario.base_period_s(),
            schedule: Schedule::of(scenario),
        })
    }

    /// Publish one frame, as the four processes would.
    pub fn frame(&mut self, r: &FrameRecord) -> std::io::Result<()> {
        let k = r.frame;
        let t = k as f64 * self.dt_s;
        let io = |e: ipc::IpcError| std::io::Error::other(e.to_string());
        let s = PlantState {
            state: r.state,
            applied_prev: self.prev_surfaces,
            ..PlantState::default()
        };
        self.state.send(s, k, t).map_err(io)?;
        let m = Measurement {
            measured: r.measured.unwrap_or(r.state),
            ..Measurement::default()
        };
        self.measurement.send(m, k, t).map_err(io)?;
        let c = match &r.controller {
            Some(o) => Command::from(o),
            None => Command {
                command: r.command.as_array(),
                ..Command::default()
            },
        };
        // The command topic as the process set fills it (see `Schedule::publishes`).
        if self.schedule.publishes(Process::Controller, k) {
            self.command.send(c, k, t).map_err(io)?;
        }
        let p = Surfaces {
            positions: r.surfaces.as_array(),
            ..Surfaces::default()
        };
        self.surfaces.send(p, k, t).map_err(io)?;
        self.prev_surfaces = r.surfaces.as_array();
        Ok(())
    }

    /// Publish the FINAL markers, stop the recorder, wait for it, and clean up. Returns what
    /// it recorded.
    pub fn finish(mut self, outcome: &SimOutcome, dir: &Path) -> RecordingSummary {
        let k = outcome.flight.frames;
        let t = k as f64 * self.dt_s;
        let fin = flags::FINAL
            | if outcome.diverged.is_some() {
                flags::DIVERGED
            } else {
                0
            };
        let s = PlantState {
            state: outcome.final_state,
            applied_prev: self.prev_surfaces,
            flags: fin,
            ..PlantState::default()
        };
        let _ = self.state.send(s, k, t);
        let _ = self.measurement.send(
            Measurement {
                flags: flags::FINAL,
                ..Measurement::default()
            },
            k,
            t,
        );
        let _ = self.command.send(
            Command {
                flags: flags::FINAL,
                ..Command::default()
            },
            k,
            t,
        );
        let _ = self.surfaces.send(
            Surfaces {
                flags: flags::FINAL,
                ..Surfaces::default()
            },
            k,
            t,
        );
        let _ = self.control.send_raw(RunControl {
            run_id: self.domain.run_id(),
            command: RunControl::STOP,
            reserved: 0,
            t0_ns: 0,
        });
        let exit = self.kid.finish(Duration::from_secs(60));
        let report = std::fs::read_to_string(dir.join("proc").join("recorder.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let domain = self.domain.clone();
        drop(self);
        domain.remove_all();
        RecordingSummary::new(&exit, report.as_ref())
    }
}
