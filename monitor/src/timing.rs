//! The run's latency from the timing fields the processes put in their samples: each
//! receiving process writes what it measured into the sample it sends on, so the real-time
//! processes never write a file; here every sample is recorded (no sampling).

use ipc::{Command, Measurement, PlantState, Surfaces, flags};
use latency::{Latency, id};

/// A plant state: carries frame k-1's hop, turnaround and compute, and frame k's wake-up
/// lateness (real time). The first state has no previous frame.
pub fn plant(l: &mut Latency, s: &PlantState, realtime: bool) {
    let k = s.header.frame;
    if k > 0 {
        if s.flags & flags::PREV_MISSED == 0 {
            l.record(id::HOP_ACTUATOR_PLANT, s.hop_in_prev_ns, k - 1);
            l.record(id::TURNAROUND, s.turnaround_prev_ns, k - 1);
        }
        l.record(id::COMPUTE_PLANT, s.compute_prev_ns, k - 1);
    }
    if realtime && s.flags & flags::FINAL == 0 {
        l.record(id::WAKE_LATE_PLANT, s.wake_late_ns, k);
    }
}

/// A measurement (not the FINAL marker).
pub fn sensor(l: &mut Latency, m: &Measurement) {
    let k = m.header.frame;
    l.record(id::HOP_PLANT_SENSOR, m.hop_in_ns, k);
    l.record(id::COMPUTE_SENSOR, m.compute_ns, k);
}

/// A command (not the FINAL marker); the compute counts on controller frames only.
pub fn controller(l: &mut Latency, c: &Command) {
    let k = c.header.frame;
    l.record(id::HOP_SENSOR_CONTROLLER, c.hop_in_ns, k);
    if c.flags & flags::FRESH != 0 {
        l.record(id::COMPUTE_CONTROLLER, c.compute_ns, k);
    }
}

/// Surface positions (not the FINAL marker). Only positions made on receipt of a command
/// carry a controller -> actuator hop (in lockstep: controller frames).
pub fn actuator(l: &mut Latency, s: &Surfaces) {
    let k = s.header.frame;
    if s.flags & flags::COMMAND_RECEIVED != 0 {
        l.record(id::HOP_CONTROLLER_ACTUATOR, s.hop_in_ns, k);
    }
    l.record(id::COMPUTE_ACTUATOR, s.compute_ns, k);
}
