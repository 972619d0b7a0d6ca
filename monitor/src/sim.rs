//! `hil sim`'s frames as the four processes would have published them, packed in batches
//! ([`SimFrames`]) for the recorder: so a sim and a run are rebuilt and recorded by the
//! same code.

use frame::{FrameRecord, Process, Schedule};
use ipc::{Command, Header, Measurement, PlantState, SimFrames, Surfaces};

/// Packs frames into one batch at a time.
pub struct SimPacker {
    batch: Box<SimFrames>,
    run_id: u64,
    dt_s: f64,
    schedule: Schedule,
    /// The positions applied over the previous frame (the state's `applied_prev`).
    prev_surfaces: [f64; 4],
}

impl SimPacker {
    /// A packer for run `run_id` of `schedule`, whose base period is `dt_s` and whose
    /// surfaces start at `initial_surfaces` (the trim).
    pub fn new(run_id: u64, schedule: Schedule, dt_s: f64, initial_surfaces: [f64; 4]) -> Self {
        Self {
            batch: Box::default(),
            run_id,
            dt_s,
            schedule,
            prev_surfaces: initial_surfaces,
        }
    }

    /// Add one frame, published at `publish_ns`; returns whether the batch is now full.
    pub fn push(&mut self, r: &FrameRecord, publish_ns: u64) -> bool {
        let k = r.frame;
        let header = Header {
            run_id: self.run_id,
            frame: k,
            sim_time_s: k as f64 * self.dt_s,
            publish_ns,
        };
        let b = &mut *self.batch;
        let i = b.count as usize;
        b.states[i] = PlantState {
            header,
            state: r.state,
            applied_prev: self.prev_surfaces,
            ..PlantState::default()
        };
        b.measurements[i] = Measurement {
            header,
            measured: r.measured.unwrap_or(r.state),
            ..Measurement::default()
        };
        // The command topic as the process set fills it (see `Schedule::publishes`).
        let has_command = self.schedule.publishes(Process::Controller, k);
        b.has_command[i] = u8::from(has_command);
        b.commands[i] = if has_command {
            let c = match &r.controller {
                Some(o) => Command::from(o),
                None => Command {
                    command: r.command.as_array(),
                    ..Command::default()
                },
            };
            Command { header, ..c }
        } else {
            Command::default()
        };
        b.surfaces[i] = Surfaces {
            header,
            positions: r.surfaces.as_array(),
            ..Surfaces::default()
        };
        b.count += 1;
        self.prev_surfaces = r.surfaces.as_array();
        b.count as usize == SimFrames::CAPACITY
    }

    /// The batch being filled.
    pub fn batch(&self) -> &SimFrames {
        &self.batch
    }

    /// Start the next batch.
    pub fn clear(&mut self) {
        self.batch.count = 0;
    }

    /// The positions applied over the last frame packed.
    pub fn prev_surfaces(&self) -> [f64; 4] {
        self.prev_surfaces
    }
}
