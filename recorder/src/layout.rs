//! The recording's series, written once: each group is an entity path, its series' names
//! and the function that fills its values from what a frame provides, so a path, its
//! legend and its values cannot drift apart. [`crate::ENTITIES`] documents them for people
//! (a test holds it against these tables).

use f16_model::{Control, RAD_TO_DEG, StateVector, idx};
use frame::ControlOutput;
use report::oscillation::WindowPeak;

/// Series logged together as the instances of one entity's rows. Every row of every
/// entity carries a 16-byte row id and three 8-byte times: logged one series per entity,
/// that was 40 bytes of overhead per 8-byte value (grouped: the recorder's user CPU per
/// case1 run 0.14-0.15 s -> 0.06-0.09 s).
pub(crate) struct Group<I: ?Sized> {
    /// The entity path.
    pub path: &'static str,
    /// Its series, in instance order (the viewer's legend).
    pub names: &'static [&'static str],
    /// Writes `names.len()` values, in that order.
    pub fill: fn(&I, &mut [f64]),
}

/// A [`Group`] in one line of the tables below.
macro_rules! group {
    ($path:expr, $names:expr, $fill:expr $(,)?) => {
        Group {
            path: $path,
            names: $names,
            fill: $fill,
        }
    };
}

const TRACKING: &[&str] = &["state", "reference", "measured"];
const SURFACE: &[&str] = &["commanded", "actual"];
/// Elevator, aileron, rudder: the names of per-surface series.
pub(crate) const SURFACES: &[&str] = &["elevator", "aileron", "rudder"];

/// What a base frame's groups read.
pub(crate) struct BaseFrame {
    /// True state x(t_k).
    pub state: StateVector,
    /// The filtered reference in force [deg].
    pub reference_deg: [f64; 3],
    /// The sensor's alpha, beta, phi [deg] (NaN where unknown).
    pub measured_deg: [f64; 3],
    /// The command in force.
    pub command: Control,
    /// The positions applied.
    pub surfaces: Control,
    /// |rate| of each surface's position over the frame before [deg/s].
    pub abs_rate_deg_s: [f64; 3],
}

impl BaseFrame {
    fn deg(&self, i: usize) -> f64 {
        self.state[i] * RAD_TO_DEG
    }

    fn tracking(&self, channel: usize, state: usize, v: &mut [f64]) {
        v.copy_from_slice(&[
            self.deg(state),
            self.reference_deg[channel],
            self.measured_deg[channel],
        ]);
    }
}

/// Every base frame.
pub(crate) static FRAME_GROUPS: [Group<BaseFrame>; 13] = [
    group!("tracking/alpha_deg", TRACKING, |f, v| f.tracking(
        0,
        idx::ALPHA_RAD,
        v
    )),
    group!("tracking/beta_deg", TRACKING, |f, v| f.tracking(
        1,
        idx::BETA_RAD,
        v
    )),
    group!("tracking/phi_deg", TRACKING, |f, v| f.tracking(
        2,
        idx::PHI_RAD,
        v
    )),
    group!("surfaces/elevator_deg", SURFACE, |f, v| v.copy_from_slice(
        &[f.command.elevator_deg, f.surfaces.elevator_deg]
    )),
    group!("surfaces/aileron_deg", SURFACE, |f, v| v.copy_from_slice(
        &[f.command.aileron_deg, f.surfaces.aileron_deg]
    )),
    group!("surfaces/rudder_deg", SURFACE, |f, v| v.copy_from_slice(&[
        f.command.rudder_deg,
        f.surfaces.rudder_deg
    ])),
    group!("rates/state_deg_s", &["p", "q", "r"], |f, v| {
        v.copy_from_slice(&[
            f.deg(idx::P_RAD_S),
            f.deg(idx::Q_RAD_S),
            f.deg(idx::R_RAD_S),
        ])
    }),
    group!("flight/vt_ft_s", &["Vt"], |f, v| v[0] =
        f.state[idx::VT_FT_S]),
    group!("flight/altitude_ft", &["altitude"], |f, v| v[0] =
        f.state[idx::ALTITUDE_FT]),
    group!("flight/theta_deg", &["theta"], |f, v| v[0] =
        f.deg(idx::THETA_RAD)),
    group!("flight/throttle", &["throttle"], |f, v| v[0] =
        f.command.throttle),
    group!("flight/power_pct", &["power"], |f, v| v[0] =
        f.state[idx::POWER_PCT]),
    group!("surfaces/abs_rate_deg_s", SURFACES, |f, v| v
        .copy_from_slice(&f.abs_rate_deg_s)),
];

/// What a controller frame's groups read.
pub(crate) struct ControllerFrame {
    /// The law's output and telemetry.
    pub output: ControlOutput,
    /// The running modelling error `[CX, CY, CZ, Cl, Cm, Cn]` [%].
    pub ame_pct: [f64; 6],
    /// |command rate| since the last controller step over the rate limit, per surface.
    pub command_rate_over_limit: [f64; 3],
}

/// Every controller frame.
pub(crate) static CTRL_GROUPS: [Group<ControllerFrame>; 12] = [
    group!(
        "controller/reference_deg",
        &["alpha", "beta", "phi"],
        |c, v| {
            for (v, x) in v.iter_mut().zip(c.output.reference_rad) {
                *v = x * RAD_TO_DEG;
            }
        }
    ),
    group!(
        "rates/virtual_deg_s",
        &["p virtual", "q virtual", "r virtual"],
        |c, v| {
            for (v, x) in v.iter_mut().zip(c.output.virtual_rates_rad_s) {
                *v = x * RAD_TO_DEG;
            }
        }
    ),
    group!("nn/norm", &["w1", "v1", "w2", "v2"], |c, v| v
        .copy_from_slice(&c.output.nn_norms)),
    group!("nn/eps1", &["alpha_rad", "beta_rad", "phi_rad"], |c, v| v
        .copy_from_slice(&c.output.eps1)),
    group!("nn/eps2", &["p_rad_s", "q_rad_s", "r_rad_s"], |c, v| v
        .copy_from_slice(&c.output.eps2)),
    group!("ame/slow", &["CX_pct", "CY_pct", "CZ_pct"], |c, v| v
        .copy_from_slice(&c.ame_pct[..3])),
    group!("ame/fast", &["Cl_pct", "Cm_pct", "Cn_pct"], |c, v| v
        .copy_from_slice(&c.ame_pct[3..])),
    group!("nn/hidden_sd_units", &["nn1", "nn2"], |c, v| v
        .copy_from_slice(&c.output.hidden_sd_units)),
    group!("nn/hidden_sd_steps", &["nn1", "nn2"], |c, v| v
        .copy_from_slice(&c.output.hidden_sd_steps)),
    group!("nn/change_rel", &["w1", "v1", "w2", "v2"], |c, v| v
        .copy_from_slice(&c.output.weight_change)),
    group!(
        "controller/fast_estimator/effectiveness",
        &["elevator", "aileron", "rudder"],
        |c, v| v.copy_from_slice(&c.output.effectiveness)
    ),
    group!("surfaces/command_rate_over_limit", SURFACES, |c, v| v
        .copy_from_slice(&c.command_rate_over_limit)),
];

/// Every oscillation-detector window (all three surfaces' detectors complete one at the
/// same frame): elevator, aileron, rudder.
pub(crate) static WINDOW_GROUPS: [Group<[WindowPeak; 3]>; 2] = [
    group!("surfaces/oscillation/amplitude_deg", SURFACES, |w, v| {
        for (v, p) in v.iter_mut().zip(w) {
            *v = p.amplitude_deg;
        }
    }),
    group!("surfaces/oscillation/frequency_hz", SURFACES, |w, v| {
        for (v, p) in v.iter_mut().zip(w) {
            *v = p.frequency_hz;
        }
    }),
];

/// Every group's path and names, for the legends logged once.
pub(crate) fn all() -> impl Iterator<Item = (&'static str, &'static [&'static str])> {
    let frame = FRAME_GROUPS.iter().map(|g| (g.path, g.names));
    let ctrl = CTRL_GROUPS.iter().map(|g| (g.path, g.names));
    let windows = WINDOW_GROUPS.iter().map(|g| (g.path, g.names));
    frame.chain(ctrl).chain(windows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Expand `a/{b,c}_deg` into `a/b_deg`, `a/c_deg` (one brace group at most).
    fn expand(pattern: &str) -> Vec<String> {
        match (pattern.find('{'), pattern.find('}')) {
            (Some(a), Some(b)) => pattern[a + 1..b]
                .split(',')
                .map(|alt| format!("{}{alt}{}", &pattern[..a], &pattern[b + 1..]))
                .collect(),
            _ => vec![pattern.to_string()],
        }
    }

    /// `a [x, y], b/{c,d}` into `a [x, y]` and `b/{c,d}`: commas outside brackets and braces.
    fn entries(line: &str) -> Vec<&str> {
        let (mut out, mut depth, mut start) = (Vec::new(), 0, 0);
        for (i, ch) in line.char_indices() {
            match ch {
                '[' | '{' => depth += 1,
                ']' | '}' => depth -= 1,
                ',' if depth == 0 => {
                    out.push(line[start..i].trim());
                    start = i + 1;
                }
                _ => {}
            }
        }
        out.push(line[start..].trim());
        out
    }

    /// Every group the recorder logs is documented in ENTITIES with its series in order.
    #[test]
    fn every_group_is_in_the_entity_list_with_its_series() {
        let documented: Vec<(String, Option<String>)> = crate::ENTITIES
            .iter()
            .flat_map(|(p, _)| entries(p))
            .flat_map(|p| {
                let (path, series) = match p.split_once(" [") {
                    Some((path, s)) => (path, Some(s.trim_end_matches(']').to_string())),
                    None => (p, None),
                };
                expand(path).into_iter().map(move |e| (e, series.clone()))
            })
            .collect();
        for (path, names) in all() {
            let entry = documented.iter().find(|(p, _)| p == path);
            let Some((_, series)) = entry else {
                panic!("{path} is not in ENTITIES");
            };
            if let Some(s) = series {
                assert_eq!(s.as_str(), names.join(", "), "{path}");
            }
        }
    }
}
