//! The run's latency from the timing fields the processes put in their samples: each
//! receiving process writes what it measured into the sample it sends on, so the real-time
//! processes never write a file; here every sample is recorded (no sampling).

use ipc::{Command, LinkTiming, Measurement, PlantState, Surfaces, flags};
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

/// A command (not the FINAL marker); the compute counts on controller frames only. With
/// the controller on another host (`remote`), the plant host's link published it: its hop
/// is sensor -> link and its compute the link's round trip (the far side's own figures
/// come in [`link`]).
pub fn controller(l: &mut Latency, c: &Command, remote: bool) {
    let k = c.header.frame;
    if remote {
        l.record(id::HOP_SENSOR_LINK, c.hop_in_ns, k);
        return;
    }
    l.record(id::HOP_SENSOR_CONTROLLER, c.hop_in_ns, k);
    if c.flags & flags::FRESH != 0 {
        l.record(id::COMPUTE_CONTROLLER, c.compute_ns, k);
    }
}

/// Surface positions (not the FINAL marker). Only positions made on receipt of a command
/// carry a controller -> actuator hop (in lockstep: controller frames); across the link,
/// the command came from the plant host's link.
pub fn actuator(l: &mut Latency, s: &Surfaces, remote: bool) {
    let k = s.header.frame;
    if s.flags & flags::COMMAND_RECEIVED != 0 {
        let hop = if remote {
            id::HOP_LINK_ACTUATOR
        } else {
            id::HOP_CONTROLLER_ACTUATOR
        };
        l.record(hop, s.hop_in_ns, k);
    }
    l.record(id::COMPUTE_ACTUATOR, s.compute_ns, k);
}

/// The link's timing of one command: the round trip on the plant host's clock, the part of
/// it spent on the wire, and the controller host's hops and compute on its own clock.
pub fn link(l: &mut Latency, t: &LinkTiming) {
    let k = t.header.frame;
    l.record(id::LINK_RTT, t.rtt_ns, k);
    l.record(id::LINK_NETWORK, t.rtt_ns.saturating_sub(t.far_ns), k);
    l.record(id::HOP_LINK_CONTROLLER, t.far_hop_in_ns, k);
    l.record(id::HOP_CONTROLLER_LINK, t.far_hop_out_ns, k);
    if t.flags & flags::FRESH != 0 {
        l.record(id::COMPUTE_CONTROLLER, t.far_compute_ns, k);
    }
}
