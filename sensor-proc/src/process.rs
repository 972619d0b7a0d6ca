//! The sensor in the process set: for each plant state, publish its measurement.

use crate::Sensor;
use f16_model::StateVector;
use ipc::{Measurement, PlantState, flags};
use latency::id;
use runtime::drive::{Shell, drive};
use runtime::{Ctx, Outcome, Process, ProcessError, StageReport};

struct SensorShell(Sensor);

impl Shell for SensorShell {
    type Model = Sensor;
    type In = PlantState;
    type Out = Measurement;
    const PROCESS: Process = Process::Sensor;
    const INPUT: &'static str = "plant state";
    const HOP_IN: u32 = id::HOP_PLANT_SENSOR;
    const COMPUTE: u32 = id::COMPUTE_SENSOR;

    fn model(&mut self) -> &mut Sensor {
        &mut self.0
    }
    fn decode(&self, s: &PlantState) -> StateVector {
        s.state
    }
    fn encode(&mut self, y: &StateVector) -> Measurement {
        Measurement {
            measured: *y,
            ..Measurement::default()
        }
    }
    fn in_force(&self, last: &Measurement) -> Measurement {
        *last
    }
    fn final_marker(&self, received: &PlantState, _last: &Measurement) -> Measurement {
        Measurement {
            flags: flags::FINAL | (received.flags & flags::DIVERGED),
            ..Measurement::default()
        }
    }
    fn set_timing(m: &mut Measurement, hop_ns: Option<u64>, compute_ns: u64, rejected: u32) {
        m.hop_in_ns = hop_ns.unwrap_or(0);
        m.compute_ns = compute_ns;
        m.rejected = rejected;
    }
    fn report(&self) -> StageReport {
        StageReport::None
    }
}

/// Run until the plant's FINAL marker, then wait for the launcher's STOP.
pub fn run(ctx: &mut Ctx) -> Result<Outcome, ProcessError> {
    let sensor = Sensor::new(&ctx.scenario);
    drive(
        ctx,
        SensorShell(sensor),
        [0.0; f16_model::N_STATES],
        Measurement::default(),
    )
}
