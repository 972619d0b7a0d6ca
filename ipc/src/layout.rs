//! The sample layouts as a public contract: each type's size, alignment, iceoryx2 type name
//! and every field's offset, read from the Rust types themselves (`hil ipc layout --json`),
//! so a binding in another language can test itself against them.

use crate::samples::*;
use crate::{Topic, flags};
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;
use std::mem::{align_of, offset_of, size_of};

/// One field of a sample.
#[derive(Debug, Clone, Serialize)]
pub struct FieldLayout {
    /// Field path (`header.frame`, `state`).
    pub name: &'static str,
    /// Byte offset from the start of the sample.
    pub offset: usize,
    /// Size in bytes.
    pub size: usize,
    /// Element type: `u32`, `u64`, `f64`.
    pub element: &'static str,
    /// Elements (1 for a scalar).
    pub count: usize,
}

/// One sample type.
#[derive(Debug, Clone, Serialize)]
pub struct TypeLayout {
    /// The Rust type.
    pub rust_name: &'static str,
    /// The iceoryx2 type name: a peer's type must carry exactly this name.
    pub type_name: &'static str,
    /// The topic's service name (and `<service>/evt`, its event); none for a type that is
    /// only part of another.
    pub service: Option<&'static str>,
    /// Size in bytes.
    pub size: usize,
    /// Alignment in bytes.
    pub align: usize,
    /// Every field, in order; they cover the type without gaps.
    pub fields: Vec<FieldLayout>,
}

macro_rules! fields {
    ($t:ty; $($name:literal => $($path:ident).+ : $elem:ident x $count:expr),+ $(,)?) => {
        vec![$(FieldLayout {
            name: $name,
            offset: offset_of!($t, $($path).+),
            size: size_of::<$elem>() * $count,
            element: stringify!($elem),
            count: $count,
        }),+]
    };
}

macro_rules! header_fields {
    ($t:ty) => {
        fields!($t;
            "header.run_id" => header.run_id: u64 x 1,
            "header.frame" => header.frame: u64 x 1,
            "header.sim_time_s" => header.sim_time_s: f64 x 1,
            "header.publish_ns" => header.publish_ns: u64 x 1,
        )
    };
}

fn layout<T: ZeroCopySend>(
    rust_name: &'static str,
    topic: Option<Topic>,
    mut fields: Vec<FieldLayout>,
    more: Vec<FieldLayout>,
) -> TypeLayout {
    fields.extend(more);
    TypeLayout {
        rust_name,
        // SAFETY: reading the type name the derive attached; it has no preconditions.
        type_name: unsafe { <T as ZeroCopySend>::type_name() },
        service: topic.map(Topic::service),
        size: size_of::<T>(),
        align: align_of::<T>(),
        fields,
    }
}

/// The layout of every sample type of a run, in chain order, then control and stats.
pub fn layouts() -> Vec<TypeLayout> {
    vec![
        layout::<PlantState>(
            "PlantState",
            Some(Topic::State),
            header_fields!(PlantState),
            fields!(PlantState;
                "state" => state: f64 x 13,
                "effectiveness" => effectiveness: f64 x 3,
                "applied_prev" => applied_prev: f64 x 4,
                "turnaround_prev_ns" => turnaround_prev_ns: u64 x 1,
                "hop_in_prev_ns" => hop_in_prev_ns: u64 x 1,
                "compute_prev_ns" => compute_prev_ns: u64 x 1,
                "wake_late_ns" => wake_late_ns: u64 x 1,
                "flags" => flags: u32 x 1,
                "misses" => misses: u32 x 1,
                "late_discarded" => late_discarded: u32 x 1,
                "rejected" => rejected: u32 x 1,
            ),
        ),
        layout::<Measurement>(
            "Measurement",
            Some(Topic::Measurement),
            header_fields!(Measurement),
            fields!(Measurement;
                "measured" => measured: f64 x 13,
                "hop_in_ns" => hop_in_ns: u64 x 1,
                "compute_ns" => compute_ns: u64 x 1,
                "flags" => flags: u32 x 1,
                "rejected" => rejected: u32 x 1,
            ),
        ),
        layout::<Command>(
            "Command",
            Some(Topic::Command),
            header_fields!(Command),
            fields!(Command;
                "command" => command: f64 x 4,
                "reference_rad" => reference_rad: f64 x 3,
                "virtual_rates_rad_s" => virtual_rates_rad_s: f64 x 3,
                "nn1_output" => nn1_output: f64 x 3,
                "nn2_output" => nn2_output: f64 x 3,
                "eps1" => eps1: f64 x 3,
                "eps2" => eps2: f64 x 3,
                "nn_norms" => nn_norms: f64 x 4,
                "condition" => condition: f64 x 2,
                "nominal1" => nominal1: f64 x 3,
                "prediction1" => prediction1: f64 x 3,
                "nominal2" => nominal2: f64 x 3,
                "prediction2" => prediction2: f64 x 3,
                "hidden_sd_units" => hidden_sd_units: f64 x 2,
                "hidden_sd_steps" => hidden_sd_steps: f64 x 2,
                "weight_change" => weight_change: f64 x 4,
                "effectiveness" => effectiveness: f64 x 3,
                "hop_in_ns" => hop_in_ns: u64 x 1,
                "compute_ns" => compute_ns: u64 x 1,
                "flags" => flags: u32 x 1,
                "saturated" => saturated: u32 x 1,
                "rejected" => rejected: u32 x 1,
                "reserved" => reserved: u32 x 1,
            ),
        ),
        layout::<Surfaces>(
            "Surfaces",
            Some(Topic::Surfaces),
            header_fields!(Surfaces),
            fields!(Surfaces;
                "positions" => positions: f64 x 4,
                "hop_in_ns" => hop_in_ns: u64 x 1,
                "compute_ns" => compute_ns: u64 x 1,
                "flags" => flags: u32 x 1,
                "rejected" => rejected: u32 x 1,
            ),
        ),
        layout::<RunControl>(
            "RunControl",
            Some(Topic::Control),
            fields!(RunControl;
                "run_id" => run_id: u64 x 1,
                "command" => command: u32 x 1,
                "reserved" => reserved: u32 x 1,
                "t0_ns" => t0_ns: u64 x 1,
            ),
            Vec::new(),
        ),
        layout::<ProcessStats>(
            "ProcessStats",
            Some(Topic::Stats),
            header_fields!(ProcessStats),
            fields!(ProcessStats;
                "process" => process: u32 x 1,
                "flags" => flags: u32 x 1,
                "frames" => frames: u64 x 1,
                "interval_ns" => interval_ns: u64 x 1,
                "misses" => misses: u64 x 1,
                "late_discarded" => late_discarded: u64 x 1,
                "rejected" => rejected: u64 x 1,
                "lines" => lines: StatLine x 4,
            ),
        ),
        layout::<LinkTiming>(
            "LinkTiming",
            Some(Topic::Link),
            header_fields!(LinkTiming),
            fields!(LinkTiming;
                "rtt_ns" => rtt_ns: u64 x 1,
                "far_ns" => far_ns: u64 x 1,
                "far_hop_in_ns" => far_hop_in_ns: u64 x 1,
                "far_compute_ns" => far_compute_ns: u64 x 1,
                "far_hop_out_ns" => far_hop_out_ns: u64 x 1,
                "hop_sensor_link_ns" => hop_sensor_link_ns: u64 x 1,
                "sent" => sent: u64 x 1,
                "received" => received: u64 x 1,
                "gaps" => gaps: u64 x 1,
                "flags" => flags: u32 x 1,
                "reserved" => reserved: u32 x 1,
            ),
        ),
        layout::<SimFrames>(
            "SimFrames",
            Some(Topic::SimFrames),
            header_fields!(SimFrames),
            fields!(SimFrames;
                "count" => count: u32 x 1,
                "flags" => flags: u32 x 1,
                "has_command" => has_command: u8 x SimFrames::CAPACITY,
                "states" => states: PlantState x SimFrames::CAPACITY,
                "measurements" => measurements: Measurement x SimFrames::CAPACITY,
                "commands" => commands: Command x SimFrames::CAPACITY,
                "surfaces" => surfaces: Surfaces x SimFrames::CAPACITY,
            ),
        ),
        layout::<StatLine>(
            "StatLine",
            None,
            fields!(StatLine;
                "measurement" => measurement: u32 x 1,
                "reserved" => reserved: u32 x 1,
                "count" => count: u64 x 1,
                "p50" => p50: u64 x 1,
                "p99" => p99: u64 x 1,
                "p999" => p999: u64 x 1,
                "max" => max: u64 x 1,
                "total_count" => total_count: u64 x 1,
                "total_p99" => total_p99: u64 x 1,
                "total_max" => total_max: u64 x 1,
            ),
            Vec::new(),
        ),
    ]
}

/// The flag bits, by name.
pub const FLAGS: [(&str, u32); 6] = [
    ("FINAL", flags::FINAL),
    ("DIVERGED", flags::DIVERGED),
    ("PREV_MISSED", flags::PREV_MISSED),
    ("FRESH", flags::FRESH),
    ("HELD", flags::HELD),
    ("COMMAND_RECEIVED", flags::COMMAND_RECEIVED),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_cover_every_type_without_gaps() {
        for t in layouts() {
            let mut at = 0;
            for f in &t.fields {
                assert_eq!(
                    f.offset, at,
                    "{}.{} starts at {}",
                    t.rust_name, f.name, f.offset
                );
                at += f.size;
            }
            assert_eq!(
                at, t.size,
                "{}: fields end at {at} of {}",
                t.rust_name, t.size
            );
            if t.service.is_some() {
                assert!(t.type_name.starts_with("hil::"), "{}", t.type_name);
            }
        }
    }

    #[test]
    fn plain_samples_round_trip_through_their_bytes() {
        let c = Command {
            command: [0.5, -2.0, 3.0, 1.0],
            flags: flags::FRESH,
            ..Command::default()
        };
        assert_eq!(Command::from_bytes(c.as_bytes()), Some(c));
        assert_eq!(c.as_bytes().len(), size_of::<Command>());
        assert_eq!(Command::from_bytes(&c.as_bytes()[1..]), None);
        let l = LinkTiming {
            rtt_ns: 7,
            ..LinkTiming::default()
        };
        assert_eq!(LinkTiming::from_bytes(l.as_bytes()), Some(l));
    }
}
