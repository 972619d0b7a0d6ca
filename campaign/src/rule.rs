//! Metrics of a run by name, and the pass rule over them: clauses `METRIC OP NUMBER`,
//! `METRIC` (true when non-zero) or `not METRIC`, joined by `and` and `or` (`and` binds
//! tighter). A metric a run does not have (alpha after damage in a run without damage)
//! makes its clause false.

use sim::SimOutcome;

/// Every metric a campaign row can keep.
pub const METRICS: [&str; 39] = [
    "alpha.rms_pre_deg",
    "alpha.rms_post_deg",
    "alpha.max_deg",
    "beta.rms_pre_deg",
    "beta.rms_post_deg",
    "beta.max_deg",
    "phi.rms_pre_deg",
    "phi.rms_post_deg",
    "phi.max_deg",
    "elevator.max_abs_deg",
    "elevator.rms_deg",
    "elevator.saturated_fraction",
    "elevator.rms_rate_deg_s",
    "elevator.rate_limited_fraction",
    "elevator.rms_rate_over_limit",
    "elevator.oscillation.amplitude_deg",
    "elevator.oscillation.frequency_hz",
    "elevator.oscillation.limit_cycle",
    "aileron.max_abs_deg",
    "aileron.rms_deg",
    "aileron.saturated_fraction",
    "aileron.rms_rate_deg_s",
    "aileron.rate_limited_fraction",
    "aileron.rms_rate_over_limit",
    "aileron.oscillation.amplitude_deg",
    "aileron.oscillation.frequency_hz",
    "aileron.oscillation.limit_cycle",
    "rudder.max_abs_deg",
    "rudder.rms_deg",
    "rudder.saturated_fraction",
    "rudder.rms_rate_deg_s",
    "rudder.rate_limited_fraction",
    "rudder.rms_rate_over_limit",
    "rudder.oscillation.amplitude_deg",
    "rudder.oscillation.frequency_hz",
    "rudder.oscillation.limit_cycle",
    "diverged",
    "diverged_at_s",
    "controller.held_steps",
];

/// Whether `name` is a metric.
pub fn is_metric(name: &str) -> bool {
    METRICS.contains(&name)
}

/// Metric `name` of a finished run; `None` when the run has no such figure.
pub fn metric(o: &SimOutcome, name: &str) -> Option<f64> {
    let f = &o.flight;
    let (group, field) = name.split_once('.').unwrap_or((name, ""));
    let tracking = match group {
        "alpha" => Some(&f.tracking.alpha),
        "beta" => Some(&f.tracking.beta),
        "phi" => Some(&f.tracking.phi),
        _ => None,
    };
    if let Some(t) = tracking {
        return match field {
            "rms_pre_deg" => t.rms_pre_deg,
            "rms_post_deg" => t.rms_post_deg,
            "max_deg" => Some(t.max_deg),
            _ => None,
        };
    }
    let surface = match group {
        "elevator" => Some(&f.surfaces.elevator),
        "aileron" => Some(&f.surfaces.aileron),
        "rudder" => Some(&f.surfaces.rudder),
        _ => None,
    };
    if let Some(s) = surface {
        return match field {
            "max_abs_deg" => Some(s.max_abs_deg),
            "rms_deg" => Some(s.rms_deg),
            "saturated_fraction" => Some(s.saturated_fraction),
            "rms_rate_deg_s" => Some(s.rms_rate_deg_s),
            "rate_limited_fraction" => s.rate_limited_fraction,
            "rms_rate_over_limit" => Some(s.rms_rate_over_limit),
            "oscillation.amplitude_deg" => Some(s.oscillation.amplitude_deg),
            "oscillation.frequency_hz" => Some(s.oscillation.frequency_hz),
            "oscillation.limit_cycle" => Some(if s.oscillation.limit_cycle { 1.0 } else { 0.0 }),
            _ => None,
        };
    }
    match name {
        "diverged" => Some(if o.diverged.is_some() { 1.0 } else { 0.0 }),
        "diverged_at_s" => o.diverged.as_ref().map(|d| d.0),
        "controller.held_steps" => f.controller.held_steps.map(|n| n as f64),
        _ => None,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Le,
    Lt,
    Ge,
    Gt,
    Eq,
    Ne,
}

#[derive(Debug, Clone, PartialEq)]
enum Clause {
    /// `METRIC` or `not METRIC`.
    Truthy { metric: String, negated: bool },
    /// `METRIC OP NUMBER`.
    Compare { metric: String, op: Op, value: f64 },
}

/// Why a pass rule does not parse: which word is wrong and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuleError {
    /// Nothing to parse.
    #[error("empty: e.g. `alpha.rms_post_deg <= 0.3 and not diverged`")]
    Empty,
    /// The rule ends where a metric should come.
    #[error("`{rule}`: a metric is missing at the end")]
    MissingMetric {
        /// The whole rule.
        rule: String,
    },
    /// A word where a metric should be is none.
    #[error("`{word}` is not a metric; known: {}", METRICS.join(", "))]
    UnknownMetric {
        /// The word.
        word: String,
    },
    /// A comparison without a number after it.
    #[error("`{metric} {op}`: a number must follow")]
    MissingNumber {
        /// The metric compared.
        metric: String,
        /// The comparison.
        op: String,
    },
    /// `not METRIC OP NUMBER`.
    #[error("`not {metric}` takes no comparison")]
    NegatedComparison {
        /// The metric.
        metric: String,
    },
    /// A word after a clause that is not `and` or `or`.
    #[error("`{word}`: expected `and`, `or` or the end")]
    ExpectedConnective {
        /// The word.
        word: String,
    },
}

/// A parsed pass rule: alternatives (`or`) of conjunctions (`and`) of clauses.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    any: Vec<Vec<Clause>>,
}

impl Rule {
    /// Parse a rule; the error says which word is wrong and what was expected.
    pub fn parse(text: &str) -> Result<Self, RuleError> {
        let words: Vec<&str> = text.split_whitespace().collect();
        if words.is_empty() {
            return Err(RuleError::Empty);
        }
        let mut any = vec![Vec::new()];
        let mut i = 0;
        loop {
            let mut negated = false;
            if words.get(i) == Some(&"not") {
                negated = true;
                i += 1;
            }
            let Some(m) = words.get(i) else {
                return Err(RuleError::MissingMetric { rule: text.into() });
            };
            if !is_metric(m) {
                return Err(RuleError::UnknownMetric {
                    word: m.to_string(),
                });
            }
            i += 1;
            let op = match words.get(i).copied() {
                Some("<=") => Some(Op::Le),
                Some("<") => Some(Op::Lt),
                Some(">=") => Some(Op::Ge),
                Some(">") => Some(Op::Gt),
                Some("==") => Some(Op::Eq),
                Some("!=") => Some(Op::Ne),
                _ => None,
            };
            let clause = match op {
                Some(op) if !negated => {
                    let v = words
                        .get(i + 1)
                        .and_then(|w| w.parse::<f64>().ok())
                        .ok_or_else(|| RuleError::MissingNumber {
                            metric: m.to_string(),
                            op: words[i].into(),
                        })?;
                    i += 2;
                    Clause::Compare {
                        metric: m.to_string(),
                        op,
                        value: v,
                    }
                }
                Some(_) => {
                    return Err(RuleError::NegatedComparison {
                        metric: m.to_string(),
                    });
                }
                None => Clause::Truthy {
                    metric: m.to_string(),
                    negated,
                },
            };
            if let Some(last) = any.last_mut() {
                last.push(clause);
            }
            match words.get(i).copied() {
                None => break,
                Some("and") => i += 1,
                Some("or") => {
                    any.push(Vec::new());
                    i += 1;
                }
                Some(w) => return Err(RuleError::ExpectedConnective { word: w.into() }),
            }
        }
        Ok(Self { any })
    }

    /// The metrics the rule reads, in order.
    pub fn metrics(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for c in self.any.iter().flatten() {
            let m = match c {
                Clause::Truthy { metric, .. } | Clause::Compare { metric, .. } => metric,
            };
            if !out.contains(m) {
                out.push(m.clone());
            }
        }
        out
    }

    /// Whether a run with these metrics passes.
    pub fn passes(&self, value: impl Fn(&str) -> Option<f64>) -> bool {
        self.any.iter().any(|all| {
            all.iter().all(|c| match c {
                Clause::Truthy { metric, negated } => {
                    value(metric).is_some_and(|v| (v != 0.0) != *negated)
                }
                Clause::Compare {
                    metric,
                    op,
                    value: x,
                } => value(metric).is_some_and(|v| match op {
                    Op::Le => v <= *x,
                    Op::Lt => v < *x,
                    Op::Ge => v >= *x,
                    Op::Gt => v > *x,
                    Op::Eq => v == *x,
                    Op::Ne => v != *x,
                }),
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_read_as_written() {
        let r = Rule::parse("alpha.rms_post_deg <= 0.3 and not diverged").unwrap();
        let v = |a: f64, d: f64| {
            move |m: &str| match m {
                "alpha.rms_post_deg" => Some(a),
                "diverged" => Some(d),
                _ => None,
            }
        };
        assert!(r.passes(v(0.2, 0.0)));
        assert!(!r.passes(v(0.4, 0.0)));
        assert!(!r.passes(v(0.2, 1.0)));
        assert!(!r.passes(|_| None), "a missing metric fails its clause");
        let r = Rule::parse("diverged or phi.max_deg > 5").unwrap();
        assert!(r.passes(|m| (m == "diverged").then_some(1.0)));
        assert_eq!(r.metrics(), ["diverged", "phi.max_deg"]);
    }

    #[test]
    fn bad_rules_say_what_is_wrong() {
        for (rule, want) in [
            ("alpha.rms <= 0.3", "`alpha.rms` is not a metric"),
            ("alpha.max_deg <= x", "a number must follow"),
            ("not diverged maybe", "expected `and`, `or` or the end"),
            ("diverged and", "a metric is missing"),
            ("not alpha.max_deg < 1", "takes no comparison"),
            ("", "empty"),
        ] {
            let e = Rule::parse(rule).unwrap_err().to_string();
            assert!(e.contains(want), "{rule}: {e}");
        }
    }
}
