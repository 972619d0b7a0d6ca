//! Stability margins by simulation, one loop at a time: how far a gain on a surface's
//! command (at the actuator input, `actuator.<surface>.input_gain`) can rise or fall, and
//! how much transport delay that surface alone can take (`extra_delay_s`), before the run
//! departs. Each margin is a scan upward from the unperturbed loop, then a bisection
//! between the last perturbation that held and the first that departed, over in-process
//! runs (`sim::simulate`) of the whole nonlinear closed loop; "all" perturbs the three
//! surfaces together.
//!
//! Departure is not monotonic in the perturbation: case1_f16_act (no angle filter) with
//! every loop delayed limit-cycles from 45 ms and flies, badly but without a limit cycle,
//! at 100 ms, so a bisection over the whole range reported 148 ms. The scan finds the
//! first departure from below at its step ([`Scan`]: 2 dB and 10 ms unless asked for
//! finer); a departure window narrower than a step can still be missed.
//!
//! Unlike a linear analysis this needs no linearisation, and it includes the limits, the
//! adaptation and the manoeuvre; it says nothing about loops it does not break (a margin
//! of one loop is with the other two closed and unperturbed).

use scenario::Scenario;
use serde::{Deserialize, Serialize};
use sim::{SimError, SimOutcome};

use std::collections::BTreeMap;

/// Gains searched: up to +20 dB and down to -20 dB.
pub const GAIN_RANGE_DB: f64 = 20.0;
/// Resolution of a gain margin [dB].
pub const GAIN_RESOLUTION_DB: f64 = 0.25;
/// Extra delay searched, up to [s].
pub const DELAY_RANGE_S: f64 = 0.2;

/// The upward scan's steps before the bisection. A departure window narrower than a step
/// can fall between two points (sensor_noise_f16_act, every loop, limit-cycle criterion:
/// the aileron limit-cycles at +5.5 dB and not at +5 or +6); a finer step costs a run per
/// point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    /// Gain step [dB], in [[`GAIN_RESOLUTION_DB`], [`GAIN_RANGE_DB`]].
    pub gain_step_db: f64,
    /// Delay step [ms], from one base frame to the range ([`DELAY_RANGE_S`]); snapped to
    /// whole frames.
    pub delay_step_ms: f64,
}

impl Default for Scan {
    fn default() -> Self {
        Self {
            gain_step_db: 2.0,
            delay_step_ms: 10.0,
        }
    }
}

impl Scan {
    /// Points from 0 to `range` at `step` (the last one at `range`).
    fn points(range: f64, step: f64) -> usize {
        ((range / step).ceil() as usize).max(1)
    }
}

/// What counts as departing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The plant leaves its envelope.
    Divergence,
    /// The plant leaves its envelope, or a surface is in a limit cycle: the oscillation
    /// instrument's (1 Hz up to the controller's Nyquist frequency), or banging between its
    /// position limits ([`SATURATED_DEPARTURE`] of the time or more, at any frequency).
    DivergenceOrLimitCycle,
    /// Either of those, or the loop stops tracking: alpha's, beta's or phi's rms error
    /// before or after the damage over [`TRACKING_DEPARTURE`] times the unperturbed run's
    /// and over [`TRACKING_FLOOR_DEG`]. A loop that flies without a limit cycle but 70
    /// times worse (case1_f16_act with every loop 100 ms late, alpha 5.7 deg) has departed.
    Tracking,
}

/// A surface at a position limit this fraction of the run or more has departed.
pub const SATURATED_DEPARTURE: f64 = 0.5;
/// [`Criterion::Tracking`]: an rms error this many times the unperturbed run's...
pub const TRACKING_DEPARTURE: f64 = 5.0;
/// ... and at least this large [deg] (a loop that tracks to 0.02 deg may track to 0.1).
pub const TRACKING_FLOOR_DEG: f64 = 1.0;

/// rms errors `[alpha, beta, phi]` x `[before, after]` the damage [deg].
type TrackingRms = [[Option<f64>; 2]; 3];

fn tracking_rms(o: &SimOutcome) -> TrackingRms {
    let t = &o.flight.tracking;
    [t.alpha, t.beta, t.phi].map(|c| [c.rms_pre_deg, c.rms_post_deg])
}

/// A criterion with what it compares against: the unperturbed run.
#[derive(Debug, Clone, Copy)]
pub struct Judge {
    criterion: Criterion,
    reference: TrackingRms,
}

impl Judge {
    /// `criterion` against `unperturbed`, the scenario's own run.
    pub fn new(criterion: Criterion, unperturbed: &SimOutcome) -> Self {
        Self {
            criterion,
            reference: tracking_rms(unperturbed),
        }
    }

    /// Why `o` departed, if it did.
    pub fn departure(&self, o: &SimOutcome) -> Option<String> {
        if let Some(why) = self.criterion.departure(o) {
            return Some(why);
        }
        if self.criterion != Criterion::Tracking {
            return None;
        }
        let names = ["alpha", "beta", "phi"];
        let phases = ["before", "after"];
        let now = tracking_rms(o);
        for (i, name) in names.iter().enumerate() {
            for (j, phase) in phases.iter().enumerate() {
                if let (Some(r), Some(x)) = (self.reference[i][j], now[i][j])
                    && x > (TRACKING_DEPARTURE * r).max(TRACKING_FLOOR_DEG)
                {
                    return Some(format!(
                        "tracking lost: {name} {x:.2} deg rms {phase} the damage (unperturbed {r:.3})"
                    ));
                }
            }
        }
        None
    }
}

impl Criterion {
    /// Why `o` departed by divergence or a limit cycle (`Tracking` needs the unperturbed
    /// run: [`Judge`]), if it did.
    pub fn departure(self, o: &SimOutcome) -> Option<String> {
        if let Some((t, why)) = &o.diverged {
            return Some(format!("diverged at {t:.2} s ({why})"));
        }
        if self == Criterion::Divergence {
            return None;
        }
        let s = &o.flight.surfaces;
        let cycling: Vec<String> = [
            ("elevator", s.elevator),
            ("aileron", s.aileron),
            ("rudder", s.rudder),
        ]
        .iter()
        .filter_map(|(n, u)| {
            if u.oscillation.limit_cycle {
                Some(format!(
                    "{n} {:.1} deg at {:.1} Hz",
                    u.oscillation.amplitude_deg, u.oscillation.frequency_hz
                ))
            } else if u.saturated_fraction >= SATURATED_DEPARTURE {
                Some(format!(
                    "{n} at a position limit {:.0} % of the time",
                    100.0 * u.saturated_fraction
                ))
            } else {
                None
            }
        })
        .collect();
        (!cycling.is_empty()).then(|| format!("limit cycle: {}", cycling.join(", ")))
    }
}

/// A loop broken for the margins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loop {
    /// The elevator's.
    Elevator,
    /// The aileron's.
    Aileron,
    /// The rudder's.
    Rudder,
    /// All three together.
    All,
}

impl Loop {
    /// Every loop, in the order they are printed.
    pub const ALL: [Loop; 4] = [Loop::Elevator, Loop::Aileron, Loop::Rudder, Loop::All];

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Loop::Elevator => "elevator",
            Loop::Aileron => "aileron",
            Loop::Rudder => "rudder",
            Loop::All => "all",
        }
    }

    /// The surfaces it perturbs (elevator 0, aileron 1, rudder 2).
    fn surfaces(self) -> &'static [usize] {
        match self {
            Loop::Elevator => &[0],
            Loop::Aileron => &[1],
            Loop::Rudder => &[2],
            Loop::All => &[0, 1, 2],
        }
    }
}

/// One loop's margins. A margin at the end of the search range is listed in `beyond`:
/// the loop took the whole range without departing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopMargins {
    /// The largest gain above 1 that does not depart [dB].
    pub gain_margin_up_db: f64,
    /// The smallest gain below 1 that does not depart [dB] (negative).
    pub gain_margin_down_db: f64,
    /// The largest extra delay that does not depart [ms].
    pub delay_margin_ms: f64,
    /// Which margins reached the end of their search range (`gain_up`, `gain_down`,
    /// `delay`): the true margin is at least that.
    pub beyond: Vec<String>,
    /// What the first departure found beyond each margin was (`gain_up`, ... -> reason).
    pub departures: BTreeMap<String, String>,
    /// Runs it took.
    pub runs: u64,
}

/// The margins of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// What counts as departing.
    pub criterion: Criterion,
    /// The scan's steps (the defaults in results from before they were recorded).
    #[serde(default)]
    pub scan: Scan,
    /// Why the unperturbed run departs, when it does (then there are no margins).
    pub nominal_departs: Option<String>,
    /// Per loop.
    pub loops: BTreeMap<Loop, LoopMargins>,
}

/// `base` with gain `k` and extra delay `delay_s` on the surfaces of `lp`.
fn perturbed(base: &Scenario, lp: Loop, k: f64, delay_s: f64) -> Scenario {
    let mut s = base.clone();
    let a = &mut s.actuator;
    let surfaces = [&mut a.elevator, &mut a.aileron, &mut a.rudder];
    for &i in lp.surfaces() {
        surfaces[i].input_gain *= k;
        surfaces[i].extra_delay_s += delay_s;
    }
    s
}

/// Bisect between `ok` (does not depart) and `bad` (departs, for `bad_reason`), with
/// `test(x)` the departure at `x`, until `close(ok, bad)`: the last `ok` and the reason of
/// the departure closest to it.
fn bisect(
    mut ok: f64,
    mut bad: f64,
    bad_reason: String,
    mut test: impl FnMut(f64) -> Result<Option<String>, SimError>,
    mid: impl Fn(f64, f64) -> f64,
    close: impl Fn(f64, f64) -> bool,
) -> Result<(f64, String), SimError> {
    let mut reason = bad_reason;
    while !close(ok, bad) {
        let m = mid(ok, bad);
        match test(m)? {
            Some(r) => {
                bad = m;
                reason = r;
            }
            None => ok = m,
        }
    }
    Ok((ok, reason))
}

/// The first departure from below: `test` at `end / n`, `2 end / n`, ... `end` (each through
/// `snap`), then a bisection between the last point that held and the first that
/// departed. `None`: nothing up to `end` departs.
fn first_departure(
    end: f64,
    n: usize,
    mut test: impl FnMut(f64) -> Result<Option<String>, SimError>,
    snap: impl Fn(f64) -> f64,
    mid: impl Fn(f64, f64) -> f64,
    close: impl Fn(f64, f64) -> bool,
) -> Result<Option<(f64, String)>, SimError> {
    let mut ok = 0.0;
    for i in 1..=n {
        let x = snap(end * i as f64 / n as f64);
        if let Some(reason) = test(x)? {
            return bisect(ok, x, reason, test, mid, close).map(Some);
        }
        ok = x;
    }
    Ok(None)
}

/// The margins of one loop of `base` (which must not depart itself), judged by `judge`.
pub fn loop_margins(
    base: &Scenario,
    lp: Loop,
    judge: &Judge,
    scan: Scan,
) -> Result<LoopMargins, SimError> {
    let mut runs = 0u64;
    let mut test = |s: Scenario| -> Result<Option<String>, SimError> {
        runs += 1;
        Ok(judge.departure(&sim::simulate(&s, |_| Ok(()))?))
    };
    let mut m = LoopMargins {
        gain_margin_up_db: 0.0,
        gain_margin_down_db: 0.0,
        delay_margin_ms: 0.0,
        beyond: Vec::new(),
        departures: BTreeMap::new(),
        runs: 0,
    };
    let gain = |g_db: f64| 10f64.powf(g_db / 20.0);
    for (name, end) in [("gain_up", GAIN_RANGE_DB), ("gain_down", -GAIN_RANGE_DB)] {
        let at = |g_db: f64| perturbed(base, lp, gain(g_db), 0.0);
        let margin = match first_departure(
            end,
            Scan::points(GAIN_RANGE_DB, scan.gain_step_db),
            |g| test(at(g)),
            |g| g,
            |a, b| (a + b) / 2.0,
            |a, b| (a - b).abs() <= GAIN_RESOLUTION_DB,
        )? {
            None => {
                m.beyond.push(name.into());
                end
            }
            Some((ok, why)) => {
                m.departures.insert(name.into(), why);
                ok
            }
        };
        if end > 0.0 {
            m.gain_margin_up_db = margin;
        } else {
            m.gain_margin_down_db = margin;
        }
    }
    // Delay in whole base frames.
    let dt = base.base_period_s();
    let frames_max = (DELAY_RANGE_S / dt).round();
    let at = |frames: f64| perturbed(base, lp, 1.0, frames * dt);
    m.delay_margin_ms = match first_departure(
        frames_max,
        Scan::points(
            frames_max,
            (scan.delay_step_ms / (dt * 1e3)).round().max(1.0),
        ),
        |f| test(at(f)),
        f64::round,
        |a, b| ((a + b) / 2.0).floor(),
        |a, b| b - a <= 1.0,
    )? {
        None => {
            m.beyond.push("delay".into());
            frames_max * dt * 1e3
        }
        Some((ok, why)) => {
            m.departures.insert("delay".into(), why);
            ok * dt * 1e3
        }
    };
    m.runs = runs;
    Ok(m)
}

/// The margins of every loop of `base`, the loops searched on `jobs` threads.
pub fn margins(
    base: &Scenario,
    c: Criterion,
    scan: Scan,
    jobs: usize,
) -> Result<Margins, SimError> {
    let unperturbed = sim::simulate(base, |_| Ok(()))?;
    let judge = Judge::new(c, &unperturbed);
    if let Some(why) = judge.departure(&unperturbed) {
        return Ok(Margins {
            criterion: c,
            scan,
            nominal_departs: Some(why),
            loops: BTreeMap::new(),
        });
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<(Loop, Result<LoopMargins, SimError>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs.clamp(1, Loop::ALL.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&lp) = Loop::ALL.get(i) else {
                            return out;
                        };
                        out.push((lp, loop_margins(base, lp, &judge, scan)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut loops = BTreeMap::new();
    for (lp, r) in results {
        loops.insert(lp, r?);
    }
    Ok(Margins {
        criterion: c,
        scan,
        nominal_departs: None,
        loops,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn judge(s: &Scenario, c: Criterion) -> Judge {
        Judge::new(c, &sim::simulate(s, |_| Ok(())).unwrap())
    }

    /// A margin brackets the departure: at the margin the run does not depart, one step
    /// past it (a base frame of delay, the gain resolution) it does, for what it reports.
    #[test]
    fn a_margin_is_the_last_perturbation_that_does_not_depart() {
        let s = scenario::builtin("case1").unwrap();
        let j = judge(&s, Criterion::DivergenceOrLimitCycle);
        let m = loop_margins(&s, Loop::Rudder, &j, Scan::default()).unwrap();
        assert!(m.beyond.iter().all(|b| b != "delay"), "{m:?}");
        let run = |s: &Scenario| j.departure(&sim::simulate(s, |_| Ok(())).unwrap());
        let dt = s.base_period_s();
        let at = m.delay_margin_ms / 1e3;
        assert_eq!(run(&perturbed(&s, Loop::Rudder, 1.0, at)), None, "{m:?}");
        let past = run(&perturbed(&s, Loop::Rudder, 1.0, at + dt));
        assert_eq!(
            past.as_deref(),
            m.departures.get("delay").map(String::as_str)
        );
        let gain = |db: f64| 10f64.powf(db / 20.0);
        assert!(m.beyond.iter().all(|b| b != "gain_up"), "{m:?}");
        let up = m.gain_margin_up_db;
        assert_eq!(run(&perturbed(&s, Loop::Rudder, gain(up), 0.0)), None);
        assert!(
            run(&perturbed(
                &s,
                Loop::Rudder,
                gain(up + GAIN_RESOLUTION_DB),
                0.0
            ))
            .is_some()
        );
        // With the networks off the same loop takes more of both.
        let mut off = s.clone();
        off.controller.nn = scenario::NnMode::Off;
        let j_off = judge(&off, Criterion::DivergenceOrLimitCycle);
        let m_off = loop_margins(&off, Loop::Rudder, &j_off, Scan::default()).unwrap();
        assert!(
            m_off.delay_margin_ms > m.delay_margin_ms,
            "{m_off:?} vs {m:?}"
        );
        assert!(m_off.gain_margin_up_db > m.gain_margin_up_db);
    }

    /// The margin is the first departure from below, not the one a bisection over the whole
    /// range meets: with every loop of case1_f16_act delayed (INDI without the angle filter
    /// and the effectiveness estimate, as it flew when this was found), a limit cycle sets
    /// in near 45 ms while 100 ms flies without one (badly: the tracking criterion calls
    /// that a departure).
    #[test]
    fn a_margin_is_the_first_departure_from_below() {
        let mut s = scenario::builtin("case1_f16_act").unwrap();
        s.controller.actuator_aware.angle_filter_rad_s = 0.0;
        s.controller.actuator_aware.indi_estimator.kind = scenario::EstimatorKind::None;
        let unperturbed = sim::simulate(&s, |_| Ok(())).unwrap();
        let j = Judge::new(Criterion::DivergenceOrLimitCycle, &unperturbed);
        let m = loop_margins(&s, Loop::All, &j, Scan::default()).unwrap();
        let run = |s: &Scenario| j.departure(&sim::simulate(s, |_| Ok(())).unwrap());
        assert!(m.delay_margin_ms < 100.0, "{m:?}");
        let late = sim::simulate(&perturbed(&s, Loop::All, 1.0, 0.1), |_| Ok(())).unwrap();
        assert_eq!(j.departure(&late), None, "100 ms holds");
        let tracking = Judge::new(Criterion::Tracking, &unperturbed).departure(&late);
        assert!(
            tracking
                .as_deref()
                .is_some_and(|w| w.starts_with("tracking lost: alpha")),
            "{tracking:?}"
        );
        assert_eq!(
            Judge::new(Criterion::Tracking, &unperturbed).departure(&unperturbed),
            None
        );
        let at = m.delay_margin_ms / 1e3;
        assert_eq!(run(&perturbed(&s, Loop::All, 1.0, at)), None, "{m:?}");
        assert!(run(&perturbed(&s, Loop::All, 1.0, at + s.base_period_s())).is_some());
    }

    /// A window of departure narrower than the scan's step is stepped over; a scan at a
    /// step inside it finds it, and the bisection closes on its lower edge.
    #[test]
    fn a_finer_scan_finds_a_window_the_default_steps_over() {
        let window = |g: f64| -> Result<Option<String>, SimError> {
            Ok((5.2..5.8).contains(&g).then(|| "window".to_string()))
        };
        let scan = |step: f64| {
            first_departure(
                GAIN_RANGE_DB,
                Scan::points(GAIN_RANGE_DB, step),
                window,
                |g| g,
                |a, b| (a + b) / 2.0,
                |a, b| (a - b).abs() <= GAIN_RESOLUTION_DB,
            )
            .unwrap()
        };
        assert_eq!(scan(Scan::default().gain_step_db), None);
        let (ok, why) = scan(0.5).unwrap();
        assert!(
            (5.0..5.2).contains(&ok) && 5.2 - ok <= GAIN_RESOLUTION_DB,
            "{ok}"
        );
        assert_eq!(why, "window");
        assert_eq!(Scan::points(20.0, 2.0), 10);
        assert_eq!(Scan::points(20.0, 3.0), 7);
        assert_eq!(Scan::points(200.0, 10.0), 20);
    }

    /// A run that departs unperturbed has no margins, and says why.
    #[test]
    fn an_unperturbed_departure_gives_no_margins() {
        // Under the seed's law (its own, INDI, does not limit-cycle there).
        let mut s = scenario::builtin("case1_act40").unwrap();
        s.controller.law = scenario::Law::ShinKim;
        let m = margins(&s, Criterion::DivergenceOrLimitCycle, Scan::default(), 2).unwrap();
        assert!(m.loops.is_empty());
        assert!(
            m.nominal_departs
                .as_deref()
                .is_some_and(|w| w.contains("limit cycle")),
            "{m:?}"
        );
    }
}
