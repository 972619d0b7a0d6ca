//! Comparing one signal of two runs sample by sample: the largest differences, and the
//! first sample over the signal's tolerance.

use serde::Serialize;
use std::collections::BTreeMap;

/// Absolute tolerances per signal (a `trajectory.csv` column name): 0, bit for bit, unless
/// given. A replay of the same build and scenario is exact, so 0 is the default that
/// catches every change; a tolerance is a decision the user states.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tolerances {
    every: f64,
    per_signal: BTreeMap<String, f64>,
}

/// Why a `--tol SIGNAL=ABS` is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToleranceError {
    /// Not of the form `SIGNAL=ABS`.
    #[error(
        "--tol {spec}: expected SIGNAL=ABS (SIGNAL a trajectory.csv column, or * for every signal)"
    )]
    Syntax {
        /// What was given.
        spec: String,
    },
    /// The value is not a finite number >= 0.
    #[error("--tol {spec}: `{value}` is not a tolerance: give a finite number >= 0")]
    Value {
        /// What was given.
        spec: String,
        /// Its value part.
        value: String,
    },
    /// No such signal among those compared.
    #[error("--tol {spec}: no signal `{signal}`; the signals are: {allowed}")]
    Unknown {
        /// What was given.
        spec: String,
        /// Its signal part.
        signal: String,
        /// The signals compared, comma-separated.
        allowed: String,
    },
}

impl Tolerances {
    /// Parse `SIGNAL=ABS` specs against the signals compared (`*=ABS`: every signal not
    /// named otherwise), in order: a later spec of the same signal wins.
    pub fn parse(specs: &[String], signals: &[String]) -> Result<Self, ToleranceError> {
        let mut t = Tolerances::default();
        for spec in specs {
            let Some((signal, value)) = spec.split_once('=') else {
                return Err(ToleranceError::Syntax { spec: spec.clone() });
            };
            let (signal, value) = (signal.trim(), value.trim());
            let abs: f64 = match value.parse() {
                Ok(v) if f64::is_finite(v) && v >= 0.0 => v,
                _ => {
                    return Err(ToleranceError::Value {
                        spec: spec.clone(),
                        value: value.into(),
                    });
                }
            };
            if signal == "*" {
                t.every = abs;
            } else if signals.iter().any(|s| s == signal) {
                t.per_signal.insert(signal.into(), abs);
            } else {
                return Err(ToleranceError::Unknown {
                    spec: spec.clone(),
                    signal: signal.into(),
                    allowed: signals.join(", "),
                });
            }
        }
        Ok(t)
    }

    /// The tolerance of `signal`.
    pub fn of(&self, signal: &str) -> f64 {
        self.per_signal.get(signal).copied().unwrap_or(self.every)
    }
}

/// One sample of a signal in both runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pair {
    /// Base frame k.
    pub frame: u64,
    /// Its time, k dt [s].
    pub t_s: f64,
    /// The value recorded (replay) or of the first run (diff).
    pub expected: f64,
    /// The value replayed (replay) or of the second run (diff).
    pub actual: f64,
}

/// How one signal compared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalDiff {
    /// The signal: its `trajectory.csv` column.
    pub signal: String,
    /// Its absolute tolerance.
    pub tolerance_abs: f64,
    /// Samples compared.
    pub compared: u64,
    /// Samples that differ at all.
    pub differing: u64,
    /// Samples over the tolerance.
    pub over_tolerance: u64,
    /// Largest |actual - expected| (infinite where one side is NaN and the other not).
    pub max_abs: f64,
    /// Largest |actual - expected| / max(|actual|, |expected|).
    pub max_rel: f64,
    /// The sample of `max_abs` (null when nothing differs).
    pub max_at: Option<Pair>,
    /// The first sample over the tolerance (null when none is).
    pub first_over: Option<Pair>,
}

impl SignalDiff {
    /// A signal with nothing compared yet.
    pub fn new(signal: impl Into<String>, tolerance_abs: f64) -> Self {
        Self {
            signal: signal.into(),
            tolerance_abs,
            compared: 0,
            differing: 0,
            over_tolerance: 0,
            max_abs: 0.0,
            max_rel: 0.0,
            max_at: None,
            first_over: None,
        }
    }

    /// Compare one more sample (in frame order). Both NaN is equal: neither run has it.
    pub fn push(&mut self, p: Pair) {
        self.compared += 1;
        let (a, b) = (p.expected, p.actual);
        let same = a.to_bits() == b.to_bits() || a == b || (a.is_nan() && b.is_nan());
        if same {
            return;
        }
        self.differing += 1;
        let abs = if a.is_nan() || b.is_nan() {
            f64::INFINITY
        } else {
            (b - a).abs()
        };
        let rel = abs / a.abs().max(b.abs());
        if abs > self.max_abs || self.max_at.is_none() {
            self.max_abs = abs;
            self.max_at = Some(p);
        }
        if rel > self.max_rel || rel.is_nan() {
            self.max_rel = if rel.is_nan() { f64::INFINITY } else { rel };
        }
        if abs > self.tolerance_abs {
            self.over_tolerance += 1;
            self.first_over.get_or_insert(p);
        }
    }
}

/// The earliest sample over tolerance among `signals`, with its signal.
pub fn first_divergence(signals: &[SignalDiff]) -> Option<(&str, Pair)> {
    signals
        .iter()
        .filter_map(|s| s.first_over.map(|p| (s.signal.as_str(), p)))
        .min_by_key(|(_, p)| p.frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(frame: u64, expected: f64, actual: f64) -> Pair {
        Pair {
            frame,
            t_s: frame as f64 * 0.001,
            expected,
            actual,
        }
    }

    #[test]
    fn differences_are_measured_and_the_first_over_tolerance_kept() {
        let mut d = SignalDiff::new("elevator_cmd_deg", 0.01);
        d.push(pair(0, 1.0, 1.0));
        d.push(pair(1, 1.0, 1.005));
        d.push(pair(2, 2.0, 2.5));
        d.push(pair(3, 0.0, -1.0));
        d.push(pair(4, f64::NAN, f64::NAN));
        assert_eq!((d.compared, d.differing, d.over_tolerance), (5, 3, 2));
        assert_eq!(d.max_abs, 1.0);
        assert_eq!(d.max_at.unwrap().frame, 3);
        assert_eq!(d.max_rel, 1.0);
        assert_eq!(d.first_over.unwrap().frame, 2);
        let mut nan = SignalDiff::new("x", 1e9);
        nan.push(pair(7, 1.0, f64::NAN));
        assert_eq!(nan.max_abs, f64::INFINITY);
        assert_eq!(nan.first_over.unwrap().frame, 7);
        let exact = SignalDiff::new("y", 0.0);
        assert_eq!(
            first_divergence(&[exact, d.clone(), nan]).unwrap().1.frame,
            2
        );
    }

    #[test]
    fn tolerances_name_a_signal_or_every_one() {
        let signals = ["a".to_string(), "b".to_string()];
        let t = Tolerances::parse(&["*=0.5".into(), "b=1e-9".into()], &signals).unwrap();
        assert_eq!((t.of("a"), t.of("b")), (0.5, 1e-9));
        assert_eq!(Tolerances::default().of("a"), 0.0);
        let e = Tolerances::parse(&["c=1".into()], &signals).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--tol c=1: no signal `c`; the signals are: a, b"
        );
        let e = Tolerances::parse(&["a=-1".into()], &signals).unwrap_err();
        assert!(e.to_string().contains("give a finite number >= 0"), "{e}");
        let e = Tolerances::parse(&["a".into()], &signals).unwrap_err();
        assert!(matches!(e, ToleranceError::Syntax { .. }), "{e}");
    }
}
