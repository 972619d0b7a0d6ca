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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Observer, Rebuilder, Rebuilt};

    #[derive(Default)]
    struct Frames(Vec<Rebuilt>);

    impl Observer for Frames {
        fn frame(&mut self, f: &Rebuilt) {
            self.0.push(*f);
        }
    }

    /// What the recorder rebuilds from `hil sim`'s batches is what `hil sim` ran, frame for
    /// frame: the controller's output on controller frames only (the controller-rate
    /// series have a row per controller frame), the command in force on the others.
    #[test]
    fn batches_unpack_to_the_frames_that_were_packed() {
        let mut s = scenario::builtin("case1").expect("case1");
        s.duration_s = 1.0;
        let schedule = Schedule::of(&s);
        let trim = s.trim().expect("trim");
        let mut sent = Vec::new();
        sim::simulate(&s, |r| {
            sent.push(*r);
            Ok(())
        })
        .expect("simulated");
        let mut packer = SimPacker::new(7, schedule, s.base_period_s(), trim.control.as_array());
        let mut rb = Rebuilder::new(&schedule);
        let mut got = Frames::default();
        for (i, r) in sent.iter().enumerate() {
            if packer.push(r, 1_000 + i as u64) || i + 1 == sent.len() {
                rb.sim_frames(packer.batch(), &mut got);
                rb.rebuild(&mut got);
                packer.clear();
            }
        }
        rb.close();
        rb.rebuild(&mut got);
        assert_eq!(got.0.len(), sent.len());
        let controller_frames = got.0.iter().filter(|f| f.record.controller.is_some());
        assert_eq!(
            controller_frames.count() as u64,
            sent.len() as u64 / schedule.decimation
        );
        for (g, r) in got.0.iter().zip(&sent) {
            assert_eq!(g.record, *r, "frame {}", r.frame);
        }
    }
}
