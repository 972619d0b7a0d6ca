//! Recording `hil sim`: the in-process loop publishes each frame on the same topics the
//! process set uses, and the same recorder process writes rerun. So a sim and a run record
//! the same entity paths the same way, and `hil` itself never links rerun.

use crate::launcher::{ChildExit, Kid, Recording, binary_dir, spawn_child};
use crate::sim::SimOutcome;
use ipc::{
    Command, Delivery, Endpoint, Measurement, PlantState, Pub, RunControl, RunDomain, RunLock,
    Surfaces, Topic, Wakeup, flags,
};
use report::metrics::FrameRecord;
use scenario::Scenario;
use std::path::Path;
use std::time::{Duration, Instant};

/// The recorder of one `hil sim` run and the publishers feeding it.
pub struct SimRecorder {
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
    /// Frames between published commands ([`scenario::Scenario::command_step`]).
    command_step: u64,
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

impl SimRecorder {
    /// Start the recorder for `scenario` (its resolved config at `config`) writing into
    /// `dir`, and wait until it is subscribed.
    pub fn start(
        scenario: &Scenario,
        config: &Path,
        dir: &Path,
        ipc_base: &Path,
        rec: &Recording,
    ) -> Result<Self, String> {
        let bins = binary_dir().map_err(err)?;
        ipc::remove_stale_runs(ipc_base);
        let run_id = crate::launcher::random_run_id();
        let domain = RunDomain::new(run_id, ipc_base).map_err(err)?;
        let lock = domain.lock().map_err(err)?;
        // Lossless: the simulation waits for the recorder rather than dropping frames.
        let endpoint =
            Endpoint::open(&domain, "hil-sim", Delivery::Lossless, Wakeup::Poll).map_err(err)?;
        let state = endpoint.publisher(Topic::State).map_err(err)?;
        let measurement = endpoint.publisher(Topic::Measurement).map_err(err)?;
        let command = endpoint.publisher(Topic::Command).map_err(err)?;
        let surfaces = endpoint.publisher(Topic::Surfaces).map_err(err)?;
        let control = endpoint.publisher(Topic::Control).map_err(err)?;
        let mut kid = spawn_child(
            &bins,
            "recorder",
            config,
            dir,
            ipc_base,
            run_id,
            &rec.args(),
        )?;
        let until = Instant::now() + Duration::from_secs_f64(scenario.pipeline.connect_timeout_s);
        let subscribed = |p: (usize, usize)| p.1 >= 1;
        while !(subscribed(state.connections())
            && subscribed(measurement.connections())
            && subscribed(command.connections())
            && subscribed(surfaces.connections())
            && subscribed(control.connections()))
        {
            if let Ok(Some(s)) = kid.child.try_wait() {
                return Err(format!(
                    "recorder {} before it connected",
                    ChildExit::from_status(s, false).describe()
                ));
            }
            if Instant::now() > until {
                let _ = kid.child.kill();
                return Err("the recorder did not connect in time".into());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        control
            .send_raw(RunControl {
                run_id,
                command: RunControl::START,
                reserved: 0,
                t0_ns: ipc::clock::monotonic_ns(),
            })
            .map_err(err)?;
        let trim = scenario.trim().map_err(err)?;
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
            command_step: scenario.command_step(),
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
        let mut c = Command {
            command: r.command.as_array(),
            ..Command::default()
        };
        if let Some(o) = &r.controller {
            c.reference_rad = o.reference_rad;
            c.virtual_rates_rad_s = o.virtual_rates_rad_s;
            c.nn1_output = o.nn1_output;
            c.nn2_output = o.nn2_output;
            c.eps1 = o.eps1;
            c.eps2 = o.eps2;
            c.nn_norms = o.nn_norms;
            c.condition = o.condition;
            c.flags = flags::FRESH | if o.held { flags::HELD } else { 0 };
        }
        // The command topic as the process set fills it (see `Scenario::command_step`).
        if k.is_multiple_of(self.command_step) {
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

    /// Publish the FINAL markers, stop the recorder, wait for it, and clean up. Returns its
    /// exit and report.
    pub fn finish(
        mut self,
        outcome: &SimOutcome,
        dir: &Path,
    ) -> (ChildExit, Option<serde_json::Value>) {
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
        (exit, report)
    }
}
