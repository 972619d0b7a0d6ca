//! A run's deadline misses as `summary.json` lists them (`deadline.misses`,
//! `deadline.causes`): each missed frame, why, and the timing its samples carried. The
//! launcher's and the recorder's monitors attribute them (`monitor::assemble`).

use serde::{Deserialize, Serialize};

/// Why a frame missed its deadline: the part of the chain its time went to. Written in
/// `summary.json` (`deadline.causes`, `misses[].cause`) as the snake_case names, which are
/// also the names of the latency measurements they point at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissCause {
    /// The plant's timer woke it late (the machine's scheduler).
    PlantWokeLate,
    /// The positions never arrived (a stage stopped?).
    NoPositions,
    /// The actuator published the positions before the deadline and they still came late:
    /// the one hop of a late frame nobody measures.
    HopActuatorPlant,
    /// The plant -> sensor hop took longest.
    HopPlantSensor,
    /// The sensor's compute took longest.
    ComputeSensor,
    /// The sensor -> controller hop took longest.
    HopSensorController,
    /// The controller's compute took longest.
    ComputeController,
    /// The controller -> actuator hop took longest.
    HopControllerActuator,
    /// The actuator's compute took longest.
    ComputeActuator,
    /// Across the link: the sensor -> link hop took longest.
    HopSensorLink,
    /// Across the link: its round trip (the network both ways and the controller host).
    Link,
    /// Across the link: the link -> actuator hop took longest.
    HopLinkActuator,
    /// The frame's plant state was lost; no timing known.
    SamplesLost,
}

impl MissCause {
    /// Its name in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            MissCause::PlantWokeLate => "plant_woke_late",
            MissCause::NoPositions => "no_positions",
            MissCause::HopActuatorPlant => "hop_actuator_plant",
            MissCause::HopPlantSensor => "hop_plant_sensor",
            MissCause::ComputeSensor => "compute_sensor",
            MissCause::HopSensorController => "hop_sensor_controller",
            MissCause::ComputeController => "compute_controller",
            MissCause::HopControllerActuator => "hop_controller_actuator",
            MissCause::ComputeActuator => "compute_actuator",
            MissCause::HopSensorLink => "hop_sensor_link",
            MissCause::Link => "link",
            MissCause::HopLinkActuator => "hop_link_actuator",
            MissCause::SamplesLost => "samples_lost",
        }
    }
}

impl std::fmt::Display for MissCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where a missed frame's time went, from the timing its samples carried.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Miss {
    /// The frame whose positions came late.
    pub frame: u64,
    /// Why it missed.
    pub cause: MissCause,
    /// One line for people: what happened, with the figure.
    pub explanation: String,
    /// Plant wake-up lateness of the frame [ns].
    pub wake_late_ns: u64,
    /// `[plant->sensor, sensor->controller, controller->actuator]` hops [ns], where known.
    pub hops_ns: [Option<u64>; 3],
    /// `[sensor, controller, actuator]` compute [ns], where known.
    pub compute_ns: [Option<u64>; 3],
    /// How long before the plant's deadline the actuator published the positions [ns]
    /// (negative: after it), where they arrived at all. The deadline is estimated as the
    /// plant's publish time of x(t_k) minus its wake-up lateness plus the frame budget.
    pub published_before_deadline_ns: Option<i64>,
}
