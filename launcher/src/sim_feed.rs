//! Recording `hil sim`: the in-process chain publishes its frames, each as the four chain
//! topics carry it, in batches of [`SimFrames::CAPACITY`] (one loan per batch: four per
//! frame cost the simulation half again its own time), and the same recorder process
//! unpacks them into the run's assembler and writes rerun. So a sim and a run record the
//! same entity paths the same way, and `hil` itself never links rerun. The run's end (the
//! FINAL markers) travels on the chain topics, as in a run.

use crate::children::{Kid, binary_dir, spawn_child};
use crate::recording::{Recording, RecordingSummary};
use frame::{FrameRecord, Process, Schedule};
use ipc::{
    Command, Delivery, Endpoint, Measurement, PlantState, Pub, RunControl, RunDomain, RunLock,
    SimFrames, Surfaces, Topic, flags,
};
use monitor::SimPacker;
use scenario::Scenario;
use sim::SimOutcome;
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
    Trim(f16_model::TrimError),
}

/// The trim's error is in the message, not a source: a chain prints it once.
impl From<f16_model::TrimError> for FeedError {
    fn from(e: f16_model::TrimError) -> Self {
        Self::Trim(e)
    }
}

/// The publishers of the frames: the batches, and the chain topics for the FINAL markers.
struct FramePubs {
    sim: Pub<SimFrames>,
    state: Pub<PlantState>,
    measurement: Pub<Measurement>,
    command: Pub<Command>,
    surfaces: Pub<Surfaces>,
}

impl FramePubs {
    /// Whether a subscriber (the recorder's) is still on any of them.
    fn read_by_someone(&self) -> bool {
        [
            self.sim.connections(),
            self.state.connections(),
            self.measurement.connections(),
            self.command.connections(),
            self.surfaces.connections(),
        ]
        .iter()
        .any(|c| c.1 > 0)
    }
}

/// The recorder of one `hil sim` run and the publishers feeding it.
pub struct SimFeed {
    domain: RunDomain,
    _lock: RunLock,
    // Ports before the endpoint: they are dropped first. `None` once the recorder has
    // read every frame and they are gone.
    frames: Option<FramePubs>,
    /// The batch being filled.
    packer: SimPacker,
    control: Pub<RunControl>,
    _endpoint: Endpoint,
    kid: Kid,
    dt_s: f64,
    /// The FINAL markers and STOP are sent.
    ended: bool,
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
        let args = runtime::ProcessArgs {
            lossless: true,
            ..runtime::ProcessArgs::new(config.into(), run_id, dir.into(), ipc_base.into())
        };
        let started = Self::connect(scenario, rec, (&bins, &args), &domain, lock);
        if started.is_err() {
            // What the ports and a recorder that failed at start-up left (its global
            // management segment stayed in /dev/shm).
            domain.remove_all();
        }
        started
    }

    /// [`SimFeed::start`] once the run's domain is held: the recorder started with `args`.
    fn connect(
        scenario: &Scenario,
        rec: &Recording,
        (bins, args): (&Path, &runtime::ProcessArgs),
        domain: &RunDomain,
        lock: RunLock,
    ) -> Result<Self, FeedError> {
        let run_id = domain.run_id();
        // Lossless: the simulation waits for the recorder rather than dropping frames. The
        // run's own wake-up policy, as the launcher's: the recorder sleeps on its control
        // topic until START, and with no wake-up it saw START only at the end of its 20 ms
        // wait, while the frames it was not reading yet filled its queue and stopped the
        // simulation (a recorded case1 `hil sim` took 20 ms longer). Its frame topics have
        // no listener (the recorder polls them), so their notifications cost nothing.
        let endpoint = Endpoint::open(
            domain,
            "hil-sim",
            Delivery::Lossless,
            runtime::wakeup(scenario),
        )?;
        let sim = endpoint.publisher(Topic::SimFrames)?;
        let state = endpoint.publisher(Topic::State)?;
        let measurement = endpoint.publisher(Topic::Measurement)?;
        let command = endpoint.publisher(Topic::Command)?;
        let surfaces = endpoint.publisher(Topic::Surfaces)?;
        let control = endpoint.publisher(Topic::Control)?;
        let mut kid = spawn_child(bins, args, Process::Recorder, &rec.args())?;
        let until = Instant::now() + Duration::from_secs_f64(scenario.pipeline.connect_timeout_s);
        let subscribed = |p: (usize, usize)| p.1 >= 1;
        while !(subscribed(sim.connections())
            && subscribed(state.connections())
            && subscribed(measurement.connections())
            && subscribed(command.connections())
            && subscribed(surfaces.connections())
            && subscribed(control.connections()))
        {
            if let Ok(Some(s)) = kid.child.try_wait() {
                return Err(FeedError::Connect(format!(
                    "recorder {} before it connected{}",
                    crate::children::exit_of(s, false).describe(),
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
            run_id: run_id.get(),
            command: RunControl::START,
            reserved: 0,
            t0_ns: ipc::clock::monotonic_ns(),
        })?;
        let trim = scenario.trim()?;
        Ok(Self {
            domain: domain.clone(),
            _lock: lock,
            frames: Some(FramePubs {
                sim,
                state,
                measurement,
                command,
                surfaces,
            }),
            packer: SimPacker::new(
                run_id.get(),
                Schedule::of(scenario),
                scenario.base_period_s(),
                trim.control.as_array(),
            ),
            control,
            _endpoint: endpoint,
            kid,
            dt_s: scenario.base_period_s(),
            ended: false,
        })
    }

    /// Add one frame to the batch, as the four processes would publish it; a full batch
    /// is sent.
    pub fn frame(&mut self, r: &FrameRecord) -> std::io::Result<()> {
        if self.packer.push(r, ipc::clock::monotonic_ns()) {
            self.send_batch()?;
        }
        Ok(())
    }

    /// Send the batch (if it holds a frame) and start the next.
    fn send_batch(&mut self) -> std::io::Result<()> {
        let b = self.packer.batch();
        if b.count == 0 {
            return Ok(());
        }
        let (k, t) = (b.states[0].header.frame, b.states[0].header.sim_time_s);
        let Some(f) = &self.frames else {
            return Err(std::io::Error::other("the frame publishers are gone"));
        };
        f.sim
            .send_ref(b, k, t)
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        self.packer.clear();
        Ok(())
    }

    /// Send the last frames and the FINAL markers, and tell the recorder to stop: it closes
    /// its file while the caller goes on (its summary, a baseline run); [`SimFeed::finish`]
    /// then waits for it.
    pub fn end_frames(&mut self, outcome: &SimOutcome) {
        if self.ended {
            return;
        }
        self.ended = true;
        // The last frames before the FINAL markers (the recorder's monitor relies on it).
        let _ = self.send_batch();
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
            applied_prev: self.packer.prev_surfaces(),
            flags: fin,
            ..PlantState::default()
        };
        if let Some(f) = &self.frames {
            let _ = f.state.send(s, k, t);
            let _ = f.measurement.send(
                Measurement {
                    flags: flags::FINAL,
                    ..Measurement::default()
                },
                k,
                t,
            );
            let _ = f.command.send(
                Command {
                    flags: flags::FINAL,
                    ..Command::default()
                },
                k,
                t,
            );
            let _ = f.surfaces.send(
                Surfaces {
                    flags: flags::FINAL,
                    ..Surfaces::default()
                },
                k,
                t,
            );
        }
        let _ = self.control.send_raw(RunControl {
            run_id: self.domain.run_id().get(),
            command: RunControl::STOP,
            reserved: 0,
            t0_ns: 0,
        });
    }

    /// Wait for the recorder (after [`SimFeed::end_frames`], which this calls if it was
    /// not), and clean up. Returns what it recorded, and why the recording failed when it
    /// did (the recorder's own error, a full disk say).
    pub fn finish(
        mut self,
        outcome: &SimOutcome,
        dir: &Path,
    ) -> (RecordingSummary, Option<String>) {
        self.end_frames(outcome);
        // The recorder lets go of the frame topics once it has read them all, and then
        // closes its file: the publishers are torn down meanwhile (six ports took 3-6 ms
        // after its exit). The control topic stays until it exits.
        let until = Instant::now() + Duration::from_secs(60);
        while self.frames.as_ref().is_some_and(FramePubs::read_by_someone)
            && matches!(self.kid.child.try_wait(), Ok(None))
            && Instant::now() < until
        {
            std::thread::sleep(Duration::from_micros(100));
        }
        self.frames = None;
        let exit = self
            .kid
            .finish(until.saturating_duration_since(Instant::now()));
        let report: Option<runtime::Report> =
            std::fs::read_to_string(dir.join("proc").join("recorder.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok());
        let failed = match (&exit, &report) {
            (e, Some(r))
                if e.exit_code == Some(0) && r.status == runtime::ReportStatus::Completed =>
            {
                None
            }
            (e, r) => Some(format!(
                "recorder {}: {}",
                e.describe(),
                r.as_ref()
                    .and_then(|r| r.error.clone())
                    .or_else(|| self.kid.last_error())
                    .unwrap_or_else(|| "no report".into())
            )),
        };
        let domain = self.domain.clone();
        drop(self);
        domain.remove_all();
        (
            crate::recording::recording_summary(&exit, report.as_ref()),
            failed,
        )
    }
}
