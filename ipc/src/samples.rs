//! The samples exchanged each frame: `#[repr(C)]`, fixed size, no pointers, so they live in
//! shared memory as they are. Every one starts with a [`Header`]. Each type name carries a
//! version: a layout change then fails loudly (`IncompatibleTypes`) instead of being read as
//! garbage by an old peer.
//!
//! Timing fields are measured by the process that receives a sample and travel downstream
//! in its own output, so the real-time processes never write a file or a histogram log:
//! the launcher turns them into histograms.

use iceoryx2::prelude::ZeroCopySend;

/// Common header of every sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Header {
    /// Run this sample belongs to (random per run, chosen by the launcher).
    pub run_id: u64,
    /// Base frame index k.
    pub frame: u64,
    /// Simulation time of the frame, k * dt [s].
    pub sim_time_s: f64,
    /// Sender's CLOCK_MONOTONIC time just before publishing [ns].
    pub publish_ns: u64,
}

/// Flag bits of [`PlantState::flags`] and the other samples' `flags`.
pub mod flags {
    /// Last sample of the run: the state is x(t_N), after the last frame; downstream
    /// processes forward it and stop.
    pub const FINAL: u32 = 1;
    /// The plant left its envelope; the run ends at this frame.
    pub const DIVERGED: u32 = 2;
    /// The previous frame missed its deadline: the plant integrated it with the positions
    /// it had before.
    pub const PREV_MISSED: u32 = 4;
    /// On a command: this frame is a controller frame and the command is fresh.
    pub const FRESH: u32 = 8;
    /// On a command: the controller held its last command (ill-conditioned G1/G2).
    pub const HELD: u32 = 16;
    /// On surface positions: made on receipt of a command for this very frame, so the
    /// sample's `hop_in_ns` is a measured controller -> actuator hop. In lockstep the
    /// controller publishes only on controller frames and the actuator steps the frames in
    /// between without waiting; those samples carry no hop.
    pub const COMMAND_RECEIVED: u32 = 32;
}

/// plant -> sensor (and the launcher, the recorder): the true state x(t_k).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hil::PlantStateV1")]
#[repr(C)]
pub struct PlantState {
    /// Header; `frame` = k.
    pub header: Header,
    /// x(t_k) in the model's order and units (ft/s, rad, rad/s, ft, percent).
    pub state: [f64; 13],
    /// Surface effectiveness `[elevator, aileron, rudder]` in force during frame k.
    pub effectiveness: [f64; 3],
    /// Surface positions the plant applied over frame k-1 `[throttle, elevator_deg,
    /// aileron_deg, rudder_deg]` (its actuator sample, or the held one after a miss).
    pub applied_prev: [f64; 4],
    /// Frame k-1: plant's publish of x(t_{k-1}) to its receipt of the frame k-1 positions
    /// [ns]; 0 when they never came (missed).
    pub turnaround_prev_ns: u64,
    /// Frame k-1: actuator -> plant hop, receive time minus the positions' publish time [ns].
    pub hop_in_prev_ns: u64,
    /// Frame k-1: plant compute time (integration and envelope check) [ns].
    pub compute_prev_ns: u64,
    /// Frame k: wake-up lateness against the absolute schedule t0 + k dt [ns] (real-time
    /// mode; 0 in lockstep).
    pub wake_late_ns: u64,
    /// Bits of [`flags`].
    pub flags: u32,
    /// Deadline misses so far.
    pub misses: u32,
    /// Late positions discarded so far.
    pub late_discarded: u32,
    /// Samples rejected so far (wrong run, frame out of order, non-finite).
    pub rejected: u32,
}

/// sensor -> controller: the measurement of x(t_k).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hil::MeasurementV1")]
#[repr(C)]
pub struct Measurement {
    /// Header; `frame` = k.
    pub header: Header,
    /// y(t_k), same order and units as the state.
    pub measured: [f64; 13],
    /// plant -> sensor hop [ns].
    pub hop_in_ns: u64,
    /// Sensor compute time [ns].
    pub compute_ns: u64,
    /// Bits of [`flags`] (FINAL forwarded).
    pub flags: u32,
    /// Samples rejected so far.
    pub rejected: u32,
}

/// controller -> actuator: the command in force for frame k, and on controller frames the
/// controller's telemetry. Published every frame in real time, on controller frames only in
/// lockstep (`Scenario::command_step`).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hil::CommandV2")]
#[repr(C)]
pub struct Command {
    /// Header; `frame` = k.
    pub header: Header,
    /// `[throttle, elevator_deg, aileron_deg, rudder_deg]`, saturated.
    pub command: [f64; 4],
    /// Filtered reference x1d(k) `[alpha, beta, phi]` [rad].
    pub reference_rad: [f64; 3],
    /// Virtual control x2d(k) `[p, q, r]` [rad/s].
    pub virtual_rates_rad_s: [f64; 3],
    /// Network 1 output [rad].
    pub nn1_output: [f64; 3],
    /// Network 2 output [rad/s].
    pub nn2_output: [f64; 3],
    /// Prediction errors eps1 [rad].
    pub eps1: [f64; 3],
    /// Prediction errors eps2 [rad/s].
    pub eps2: [f64; 3],
    /// `|W1|, |V1|, |W2|, |V2|` (Frobenius) as this step began; this and the three
    /// instruments below describe the networks as step k - 1 left them.
    pub nn_norms: [f64; 4],
    /// Condition numbers of G1 and G2.
    pub condition: [f64; 2],
    /// Nominal one-step prediction of the slow state, `F1 + G1 x2` [rad].
    pub nominal1: [f64; 3],
    /// Network 1's prediction of the next slow state [rad].
    pub prediction1: [f64; 3],
    /// Nominal part of network 2's target, `F2 + G2 u - x2d(k)` [rad/s].
    pub nominal2: [f64; 3],
    /// Network 2's prediction of `e2(k+1)` [rad/s].
    pub prediction2: [f64; 3],
    /// Hidden-layer spread across units at the previous step's pass `[nn1, nn2]`.
    pub hidden_sd_units: [f64; 2],
    /// Hidden-unit spread over the steps before this one `[nn1, nn2]`.
    pub hidden_sd_steps: [f64; 2],
    /// Relative change of `[W1, V1, W2, V2]` from their initial draws as this step began.
    pub weight_change: [f64; 4],
    /// Estimated effectiveness `[elevator, aileron, rudder]` (0: no estimator).
    pub effectiveness: [f64; 3],
    /// sensor -> controller hop [ns].
    pub hop_in_ns: u64,
    /// Controller compute time [ns].
    pub compute_ns: u64,
    /// Bits of [`flags`] (FRESH on controller frames, HELD, FINAL).
    pub flags: u32,
    /// Which of `[elevator, aileron, rudder]` saturation clipped (bit 0, 1, 2).
    pub saturated: u32,
    /// Samples rejected so far.
    pub rejected: u32,
    /// Padding to 8 bytes.
    pub reserved: u32,
}

impl From<&frame::ControlOutput> for Command {
    /// The fresh command of a controller frame, with the law's telemetry (header and
    /// timing fields left for the sender).
    fn from(o: &frame::ControlOutput) -> Self {
        Command {
            command: o.command.as_array(),
            reference_rad: o.reference_rad,
            virtual_rates_rad_s: o.virtual_rates_rad_s,
            nn1_output: o.nn1_output,
            nn2_output: o.nn2_output,
            eps1: o.eps1,
            eps2: o.eps2,
            nn_norms: o.nn_norms,
            condition: o.condition,
            nominal1: o.nominal1,
            prediction1: o.prediction1,
            nominal2: o.nominal2,
            prediction2: o.prediction2,
            hidden_sd_units: o.hidden_sd_units,
            hidden_sd_steps: o.hidden_sd_steps,
            weight_change: o.weight_change,
            effectiveness: o.effectiveness,
            flags: flags::FRESH | if o.held { flags::HELD } else { 0 },
            saturated: o
                .saturated
                .iter()
                .enumerate()
                .map(|(i, s)| u32::from(*s) << i)
                .sum(),
            ..Command::default()
        }
    }
}

impl Command {
    /// The controller's output this sample carries (the inverse of the `From` above).
    pub fn output(&self) -> frame::ControlOutput {
        frame::ControlOutput {
            command: f16_model::Control::from_array(self.command),
            reference_rad: self.reference_rad,
            virtual_rates_rad_s: self.virtual_rates_rad_s,
            nn1_output: self.nn1_output,
            nn2_output: self.nn2_output,
            eps1: self.eps1,
            eps2: self.eps2,
            nn_norms: self.nn_norms,
            condition: self.condition,
            nominal1: self.nominal1,
            prediction1: self.prediction1,
            nominal2: self.nominal2,
            prediction2: self.prediction2,
            hidden_sd_units: self.hidden_sd_units,
            hidden_sd_steps: self.hidden_sd_steps,
            weight_change: self.weight_change,
            effectiveness: self.effectiveness,
            held: self.flags & flags::HELD != 0,
            saturated: [0, 1, 2].map(|i| self.saturated & (1 << i) != 0),
        }
    }

    /// The command in force on a frame between controller frames: the same values, not
    /// fresh.
    pub fn in_force(&self) -> Self {
        Command {
            flags: self.flags & !(flags::FRESH | flags::HELD),
            ..*self
        }
    }
}

/// actuator -> plant: the surface positions for frame k.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hil::SurfacesV1")]
#[repr(C)]
pub struct Surfaces {
    /// Header; `frame` = k.
    pub header: Header,
    /// `[throttle, elevator_deg, aileron_deg, rudder_deg]` applied over frame k.
    pub positions: [f64; 4],
    /// controller -> actuator hop [ns]; 0 unless `flags` has COMMAND_RECEIVED.
    pub hop_in_ns: u64,
    /// Actuator compute time [ns].
    pub compute_ns: u64,
    /// Bits of [`flags`] (FINAL forwarded, COMMAND_RECEIVED).
    pub flags: u32,
    /// Samples rejected so far.
    pub rejected: u32,
}

/// What the launcher tells the processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("hil::RunControlV1")]
#[repr(C)]
pub struct RunControl {
    /// Run id.
    pub run_id: u64,
    /// [`RunControl::START`] or [`RunControl::STOP`].
    pub command: u32,
    /// Padding.
    pub reserved: u32,
    /// Real-time mode: CLOCK_MONOTONIC time of frame 0 [ns].
    pub t0_ns: u64,
}

impl RunControl {
    /// Start the frames (t0 given).
    pub const START: u32 = 1;
    /// Leave after the final frame (or now).
    pub const STOP: u32 = 2;
}

/// The link's own timing of one command that crossed it (plant host's link -> launcher and
/// recorder). Durations on the controller host are measured on its clock and travel as
/// durations: no time of one host is ever subtracted from the other's.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hil::LinkTimingV1")]
#[repr(C)]
pub struct LinkTiming {
    /// Header; `frame` = the command's frame, `publish_ns` on the plant host's clock.
    pub header: Header,
    /// Plant host: the link sent frame k's measurement -> it received frame k's command
    /// [ns] (the network both ways and everything on the controller host).
    pub rtt_ns: u64,
    /// Controller host: its link received the measurement -> it sent the command [ns].
    pub far_ns: u64,
    /// Controller host: its link -> the controller hop [ns].
    pub far_hop_in_ns: u64,
    /// Controller host: the controller's compute [ns].
    pub far_compute_ns: u64,
    /// Controller host: the controller -> its link hop [ns].
    pub far_hop_out_ns: u64,
    /// Plant host: the sensor -> link hop of the measurement [ns].
    pub hop_sensor_link_ns: u64,
    /// Messages the plant host's link has sent so far.
    pub sent: u64,
    /// Messages it has received so far.
    pub received: u64,
    /// Messages missing between consecutive received ones so far (sequence gaps).
    pub gaps: u64,
    /// Bits of [`flags`] (FRESH when the command is a controller frame's).
    pub flags: u32,
    /// Padding to 8 bytes.
    pub reserved: u32,
}

/// Sample types that are plain bytes: `#[repr(C)]`, every field a number or an array of
/// numbers, no padding the compiler inserts (each layout pads by hand to 8 bytes), so any
/// bit pattern of the right size is a valid value. The link sends them as their bytes.
///
/// # Safety
/// Implement only for such types (the layout tests check size and offsets).
pub unsafe trait Plain: Copy + Default + 'static {
    /// The value's bytes.
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: Plain types have no padding bytes, so every byte is initialised.
        unsafe { std::slice::from_raw_parts((self as *const Self).cast::<u8>(), size_of::<Self>()) }
    }
    /// A value from exactly `size_of::<Self>()` bytes; `None` for any other length.
    fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != size_of::<Self>() {
            return None;
        }
        let mut v = Self::default();
        // SAFETY: any bit pattern is a valid Plain value; lengths are equal; the regions
        // cannot overlap (v is a fresh local).
        unsafe {
            std::ptr::copy_nonoverlapping(
                bytes.as_ptr(),
                (&mut v as *mut Self).cast::<u8>(),
                bytes.len(),
            );
        }
        Some(v)
    }
}

// SAFETY: all four are repr(C), of u64/f64/u32 fields padded by hand to 8 bytes.
unsafe impl Plain for Measurement {}
// SAFETY: as above.
unsafe impl Plain for Command {}
// SAFETY: as above.
unsafe impl Plain for RunControl {}
// SAFETY: as above.
unsafe impl Plain for LinkTiming {}

/// `hil sim` -> recorder: up to [`SimFrames::CAPACITY`] consecutive frames in one sample,
/// each as the four chain topics carry it. One loan per batch instead of four per frame:
/// publishing each frame on its four topics cost `hil sim` half again its own time. The
/// recorder unpacks a batch into the same assembler as the topics' samples, so a
/// simulation is still rebuilt and recorded by the run's code. Internal to `hil sim` and
/// the recorder; the process set never publishes it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hil::SimFramesV1")]
#[repr(C)]
pub struct SimFrames {
    /// Header; `frame` = the first frame of the batch.
    pub header: Header,
    /// Frames used, from index 0.
    pub count: u32,
    /// [`flags::FINAL`] is never set here: the run's end travels on the chain topics.
    pub flags: u32,
    /// Per frame, 1 when the frame carries a command (a controller frame, as the
    /// controller publishes), else 0.
    pub has_command: [u8; SimFrames::CAPACITY],
    /// The plant's state of each frame.
    pub states: [PlantState; SimFrames::CAPACITY],
    /// The sensor's measurement of each frame.
    pub measurements: [Measurement; SimFrames::CAPACITY],
    /// The controller's command of each frame (read where `has_command` is 1).
    pub commands: [Command; SimFrames::CAPACITY],
    /// The actuator's positions of each frame.
    pub surfaces: [Surfaces; SimFrames::CAPACITY],
}

impl SimFrames {
    /// Frames per batch.
    pub const CAPACITY: usize = 32;
    /// The recorder's queue of batches (the service's largest, with a 30 KB sample).
    pub const BUFFER: usize = 64;
}

impl Default for SimFrames {
    fn default() -> Self {
        Self {
            header: Header::default(),
            count: 0,
            flags: 0,
            has_command: [0; Self::CAPACITY],
            states: [PlantState::default(); Self::CAPACITY],
            measurements: [Measurement::default(); Self::CAPACITY],
            commands: [Command::default(); Self::CAPACITY],
            surfaces: [Surfaces::default(); Self::CAPACITY],
        }
    }
}

/// A sample type carried on one topic.
pub trait Sample: Copy + Default + core::fmt::Debug + ZeroCopySend + 'static {
    /// The topic it travels on.
    const TOPIC: crate::Topic;
    /// Its header.
    fn header(&self) -> &Header;
    /// Its header, to stamp.
    fn header_mut(&mut self) -> &mut Header;
    /// Flags, if the type has them.
    fn flags(&self) -> u32;
    /// Whether every value a receiver acts on is finite.
    fn is_finite(&self) -> bool;
}

macro_rules! sample {
    ($t:ty, $topic:expr) => {
        sample!($t, $topic,);
    };
    ($t:ty, $topic:expr, $($field:ident),*) => {
        impl Sample for $t {
            fn is_finite(&self) -> bool {
                self.header.sim_time_s.is_finite() $(&& self.$field.iter().all(|v| v.is_finite()))*
            }
            const TOPIC: crate::Topic = $topic;
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
            fn flags(&self) -> u32 {
                self.flags
            }
        }
    };
}

sample!(
    PlantState,
    crate::Topic::State,
    state,
    effectiveness,
    applied_prev
);
sample!(Measurement, crate::Topic::Measurement, measured);
sample!(Command, crate::Topic::Command, command, reference_rad);
sample!(Surfaces, crate::Topic::Surfaces, positions);
sample!(LinkTiming, crate::Topic::Link);
sample!(SimFrames, crate::Topic::SimFrames);

/// One measurement's figures in a [`ProcessStats`] sample [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub struct StatLine {
    /// The measurement's id (`latency::MEASUREMENTS` order); `u32::MAX` marks an unused
    /// line.
    pub measurement: u32,
    /// Padding.
    pub reserved: u32,
    /// Samples in the last interval.
    pub count: u64,
    /// Interval median.
    pub p50: u64,
    /// Interval 99th percentile.
    pub p99: u64,
    /// Interval 99.9th percentile.
    pub p999: u64,
    /// Interval maximum.
    pub max: u64,
    /// Samples since the start.
    pub total_count: u64,
    /// 99th percentile since the start.
    pub total_p99: u64,
    /// Maximum since the start.
    pub total_max: u64,
}

/// Each process, once per simulated second: its running percentiles and counters.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hil::ProcessStatsV1")]
#[repr(C)]
pub struct ProcessStats {
    /// Header; `frame` = last frame handled, `sim_time_s` its time.
    pub header: Header,
    /// 0 plant, 1 sensor, 2 controller, 3 actuator.
    pub process: u32,
    /// Bits of [`flags`] (FINAL on the last one).
    pub flags: u32,
    /// Frames handled so far.
    pub frames: u64,
    /// Wall-clock length of the interval since the previous publication [ns].
    pub interval_ns: u64,
    /// Deadline misses so far (plant).
    pub misses: u64,
    /// Late samples discarded so far.
    pub late_discarded: u64,
    /// Samples rejected so far.
    pub rejected: u64,
    /// Up to four measurements of this process.
    pub lines: [StatLine; 4],
}

sample!(ProcessStats, crate::Topic::Stats);
