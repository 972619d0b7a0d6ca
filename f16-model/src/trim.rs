//! Trim: straight-and-level flight and the steady coordinated level turn.
//!
//! Six unknowns `[throttle, elevator, aileron, rudder, alpha, beta]` are solved so that the
//! six accelerations `[Vt', alpha', beta', p', q', r']` vanish, with phi, theta and the body
//! rates fixed by the coordinated-turn and zero-climb constraints of Stevens & Lewis and the
//! power state at its commanded value. The solver is a box-constrained Levenberg-Marquardt:
//! every unknown stays inside its control limit or the tables' alpha and beta range, so a
//! condition that needs more than the aircraft has is reported as the limit it hits, never
//! as a number from far-extrapolated tables.

use crate::engine::commanded_power_pct;
use crate::model::{AeroAdjust, CONTROL_LIMITS, Control, F16, N_STATES, StateVector, idx};
use crate::tables::{CX_COLS, DLDA_ROWS, G_FT_S2, RAD_TO_DEG};

/// What to trim for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimSpec {
    /// True airspeed [ft/s].
    pub vt_ft_s: f64,
    /// Altitude [ft].
    pub altitude_ft: f64,
    /// Turn rate psi' [rad/s]; 0 for straight-and-level flight.
    pub turn_rate_rad_s: f64,
}

/// A trimmed flight condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// The trimmed state (north, east, psi zero).
    pub state: StateVector,
    /// The trim controls.
    pub control: Control,
    /// Euclidean norm of `[Vt', alpha', beta', p', q', r']` at the solution.
    pub residual: f64,
    /// Solver iterations used.
    pub iterations: usize,
}

impl Trim {
    /// The slow state `[alpha, beta, phi]` of the trim [rad]: where the tracked channels
    /// start, and the references before the controller's first step.
    pub fn slow_state(&self) -> [f64; 3] {
        [
            self.state[idx::ALPHA_RAD],
            self.state[idx::BETA_RAD],
            self.state[idx::PHI_RAD],
        ]
    }
}

/// The trim accelerations minimised, in residual order.
pub const RESIDUAL_NAMES: [&str; 6] = [
    "vt_dot_ft_s2",
    "alpha_dot_rad_s",
    "beta_dot_rad_s",
    "p_dot_rad_s2",
    "q_dot_rad_s2",
    "r_dot_rad_s2",
];

/// A bound an unknown sits on when the trim cannot be reached.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitHit {
    /// Unknown, with unit (`elevator_deg`, `alpha_deg`, ...).
    pub name: &'static str,
    /// The bound it sits on.
    pub bound: f64,
    /// What the bound is (control limit or table range).
    pub kind: &'static str,
}

impl std::fmt::Display for LimitHit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at its {} {}", self.name, self.kind, self.bound)
    }
}

/// Why a trim failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrimError {
    /// The request itself is out of range.
    #[error("{name} = {value} is outside the allowed range {range}")]
    InvalidSpec {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// The condition needs a control (or alpha/beta) beyond what the model allows.
    #[error(
        "no trim within the limits: {} (residual {residual:.3e} left)",
        .limits.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(", ")
    )]
    LimitReached {
        /// Unknowns pinned at a bound.
        limits: Vec<LimitHit>,
        /// Residual norm at the best point found.
        residual: f64,
    },
    /// The solver did not converge although no bound is active.
    #[error("trim did not converge (residual {residual:.3e})")]
    NotConverged {
        /// Residual norm at the best point found.
        residual: f64,
    },
}

/// Residual norm below which a trim is accepted.
pub const TRIM_TOLERANCE: f64 = 1e-10;

/// Highest angle of attack a trim may use [deg]. The aerodynamic tables end at 45 deg; like
/// Stevens & Lewis, whose level-flight trim table reaches slightly beyond that end, the
/// trim extrapolates the end segment (as the model always does) up to this limit.
pub const TRIM_ALPHA_MAX_DEG: f64 = 50.0;

const N: usize = 6;
const NAMES: [&str; N] = [
    "throttle",
    "elevator_deg",
    "aileron_deg",
    "rudder_deg",
    "alpha_deg",
    "beta_deg",
];

/// Per unknown: `(low, high, what the low bound is, what the high bound is)`.
type Bound = (f64, f64, &'static str, &'static str);

fn bounds() -> [Bound; N] {
    let l = CONTROL_LIMITS.range;
    let a = (CX_COLS.x0, CX_COLS.last());
    let b = (DLDA_ROWS.x0, DLDA_ROWS.last());
    [
        (l[0].0, l[0].1, "limit", "limit"),
        (l[1].0, l[1].1, "limit", "limit"),
        (l[2].0, l[2].1, "limit", "limit"),
        (l[3].0, l[3].1, "limit", "limit"),
        (
            a.0 / RAD_TO_DEG,
            TRIM_ALPHA_MAX_DEG.max(a.1) / RAD_TO_DEG,
            "table end",
            "trim limit (the tables end at 45 deg and are extrapolated up to it)",
        ),
        (b.0 / RAD_TO_DEG, b.1 / RAD_TO_DEG, "table end", "table end"),
    ]
}

/// Trim the model for a flight condition.
pub fn trim(model: &F16, spec: &TrimSpec) -> Result<Trim, TrimError> {
    validate(spec)?;
    let bnd = bounds();
    let mut best: Option<([f64; N], f64, usize)> = None;
    for alpha0_deg in [3.0, 8.0, 15.0, 25.0, 35.0, 44.0, 48.0] {
        let z0 = [0.3, -1.0, 0.0, 0.0, alpha0_deg / RAD_TO_DEG, 0.0];
        let (z, res, it) = solve(model, spec, z0, &bnd);
        if res <= TRIM_TOLERANCE {
            let (state, control) = condition(spec, &z);
            return Ok(Trim {
                state,
                control,
                residual: res,
                iterations: it,
            });
        }
        if best.as_ref().is_none_or(|b| res < b.1) {
            best = Some((z, res, it));
        }
    }
    let (z, residual, _) = best.expect("at least one start");
    let limits: Vec<LimitHit> = (0..N)
        .filter_map(|i| {
            let (lo, hi, lo_kind, hi_kind) = bnd[i];
            let deg = if i >= 4 { RAD_TO_DEG } else { 1.0 };
            let at = |b: f64| (z[i] - b).abs() <= 1e-9 * (1.0 + b.abs());
            if at(lo) {
                Some(LimitHit {
                    name: NAMES[i],
                    bound: lo * deg,
                    kind: lo_kind,
                })
            } else if at(hi) {
                Some(LimitHit {
                    name: NAMES[i],
                    bound: hi * deg,
                    kind: hi_kind,
                })
            } else {
                None
            }
        })
        .collect();
    if limits.is_empty() {
        Err(TrimError::NotConverged { residual })
    } else {
        Err(TrimError::LimitReached { limits, residual })
    }
}

fn validate(spec: &TrimSpec) -> Result<(), TrimError> {
    let bad = |name, value: f64, range| TrimError::InvalidSpec { name, value, range };
    if !(spec.vt_ft_s.is_finite() && spec.vt_ft_s > 0.0 && spec.vt_ft_s <= 3000.0) {
        return Err(bad("vt_ft_s", spec.vt_ft_s, "(0, 3000] ft/s"));
    }
    if !(spec.altitude_ft.is_finite() && (0.0..=50_000.0).contains(&spec.altitude_ft)) {
        return Err(bad("altitude_ft", spec.altitude_ft, "[0, 50000] ft"));
    }
    if !(spec.turn_rate_rad_s.is_finite() && spec.turn_rate_rad_s.abs() <= 1.0) {
        return Err(bad(
            "turn_rate_rad_s",
            spec.turn_rate_rad_s,
            "[-1, 1] rad/s",
        ));
    }
    Ok(())
}

/// State and controls for the unknowns, with the turn and climb constraints applied.
fn condition(spec: &TrimSpec, z: &[f64; N]) -> (StateVector, Control) {
    let [throttle, de, da, dr, alpha, beta] = *z;
    let vt = spec.vt_ft_s;
    let psid = spec.turn_rate_rad_s;
    // Coordinated turn with zero flight-path angle (b = sin(gamma)/cos(beta) = 0).
    let g = psid * vt / G_FT_S2;
    let phi = if psid == 0.0 {
        0.0
    } else {
        let a = 1.0 - g * alpha.tan() * beta.sin();
        (g * beta.cos() / (alpha.cos() * a)).atan()
    };
    // Zero rate of climb: theta = atan(b / a).
    let a = alpha.cos() * beta.cos();
    let b = phi.sin() * beta.sin() + phi.cos() * alpha.sin() * beta.cos();
    let theta = (b / a).atan();
    let mut x = [0.0; N_STATES];
    x[idx::VT_FT_S] = vt;
    x[idx::ALPHA_RAD] = alpha;
    x[idx::BETA_RAD] = beta;
    x[idx::PHI_RAD] = phi;
    x[idx::THETA_RAD] = theta;
    // `+ 0.0` keeps straight flight at +0.0 rather than -0.0 in printed output.
    x[idx::P_RAD_S] = -psid * theta.sin() + 0.0;
    x[idx::Q_RAD_S] = psid * theta.cos() * phi.sin();
    x[idx::R_RAD_S] = psid * theta.cos() * phi.cos();
    x[idx::ALTITUDE_FT] = spec.altitude_ft;
    x[idx::POWER_PCT] = commanded_power_pct(throttle);
    let u = Control {
        throttle,
        elevator_deg: de,
        aileron_deg: da,
        rudder_deg: dr,
    };
    (x, u)
}

fn residual(model: &F16, spec: &TrimSpec, z: &[f64; N]) -> [f64; N] {
    let (x, u) = condition(spec, z);
    let xd = model.derivatives(&x, &u, &AeroAdjust::TRUE_AIRCRAFT);
    [
        xd[idx::VT_FT_S],
        xd[idx::ALPHA_RAD],
        xd[idx::BETA_RAD],
        xd[idx::P_RAD_S],
        xd[idx::Q_RAD_S],
        xd[idx::R_RAD_S],
    ]
}

fn norm(r: &[f64; N]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn clamp(z: &mut [f64; N], bnd: &[Bound; N]) {
    for (v, (lo, hi, _, _)) in z.iter_mut().zip(bnd) {
        *v = v.clamp(*lo, *hi);
    }
}

/// Box-constrained Levenberg-Marquardt with Marquardt's diagonal scaling.
fn solve(
    model: &F16,
    spec: &TrimSpec,
    mut z: [f64; N],
    bnd: &[Bound; N],
) -> ([f64; N], f64, usize) {
    const STEP: [f64; N] = [1e-6, 1e-5, 1e-5, 1e-5, 1e-7, 1e-7];
    clamp(&mut z, bnd);
    let mut r = residual(model, spec, &z);
    let mut f = norm(&r);
    let mut lambda = 1e-3;
    let mut it = 0;
    while it < 200 && f > 1e-13 {
        it += 1;
        // Central-difference Jacobian, one-sided at a bound.
        let mut jac = [[0.0; N]; N];
        for j in 0..N {
            let (lo, hi, _, _) = bnd[j];
            let mut zp = z;
            let mut zm = z;
            zp[j] = (z[j] + STEP[j]).min(hi);
            zm[j] = (z[j] - STEP[j]).max(lo);
            let rp = residual(model, spec, &zp);
            let rm = residual(model, spec, &zm);
            let h = zp[j] - zm[j];
            for i in 0..N {
                jac[i][j] = (rp[i] - rm[i]) / h;
            }
        }
        // Normal equations: (J^T J + lambda diag(J^T J)) dz = -J^T r.
        let mut jtj = [[0.0; N]; N];
        let mut jtr = [0.0; N];
        for a in 0..N {
            for b in 0..N {
                jtj[a][b] = (0..N).map(|i| jac[i][a] * jac[i][b]).sum();
            }
            jtr[a] = (0..N).map(|i| jac[i][a] * r[i]).sum();
        }
        let mut improved = false;
        for _ in 0..40 {
            let mut m = jtj;
            for (a, row) in m.iter_mut().enumerate() {
                row[a] += lambda * jtj[a][a].max(1e-12);
            }
            let Some(dz) = solve_linear(m, jtr.map(|v| -v)) else {
                lambda *= 10.0;
                continue;
            };
            let mut zn = z;
            for i in 0..N {
                zn[i] += dz[i];
            }
            clamp(&mut zn, bnd);
            let rn = residual(model, spec, &zn);
            let fnew = norm(&rn);
            if fnew.is_finite() && fnew < f {
                z = zn;
                r = rn;
                f = fnew;
                lambda = (lambda * 0.1).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (z, f, it)
}

/// Gaussian elimination with partial pivoting; `None` when singular.
fn solve_linear(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for c in 0..N {
        let p = (c..N).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-300 || !a[p][c].is_finite() {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        let pivot = a[c];
        for r in c + 1..N {
            let f = a[r][c] / pivot[c];
            for (x, p) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        let s: f64 = (r + 1..N).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelOptions;

    fn model(xcg: f64) -> F16 {
        F16::new(ModelOptions {
            xcg,
            ..ModelOptions::default()
        })
    }

    /// Integrate the trim for 10 s and return the largest alpha [deg] and Vt [ft/s] drift.
    fn drift(m: &F16, t: &Trim) -> (f64, f64) {
        let mut x = t.state;
        let (mut da, mut dv) = (0.0f64, 0.0f64);
        for _ in 0..10_000 {
            x = m.rk4_step(&x, &t.control, &AeroAdjust::TRUE_AIRCRAFT, 1e-3);
            da = da.max(((x[idx::ALPHA_RAD] - t.state[idx::ALPHA_RAD]) * RAD_TO_DEG).abs());
            dv = dv.max((x[idx::VT_FT_S] - t.state[idx::VT_FT_S]).abs());
        }
        (da, dv)
    }

    #[test]
    fn level_trims_have_tiny_residual_and_hold_for_ten_seconds() {
        for (vt, alt, xcg) in [
            (502.0, 0.0, 0.35),
            (502.0, 0.0, 0.30),
            (600.0, 10_000.0, 0.35),
            (800.0, 20_000.0, 0.35),
            (300.0, 0.0, 0.35),
        ] {
            let m = model(xcg);
            let t = trim(
                &m,
                &TrimSpec {
                    vt_ft_s: vt,
                    altitude_ft: alt,
                    turn_rate_rad_s: 0.0,
                },
            )
            .unwrap();
            assert!(t.residual < 1e-10, "{vt} {alt}: residual {}", t.residual);
            assert_eq!(t.state[idx::BETA_RAD], 0.0);
            assert_eq!(t.state[idx::PHI_RAD], 0.0);
            let (da, dv) = drift(&m, &t);
            assert!(da < 0.01, "{vt} {alt} {xcg}: alpha drift {da} deg");
            assert!(dv < 0.1, "{vt} {alt} {xcg}: Vt drift {dv} ft/s");
        }
    }

    #[test]
    fn published_level_trim_at_502_ft_s() {
        // Stevens & Lewis Table 3.6-3, xcg = 0.35: throttle 0.1385, elevator -0.7588 deg,
        // alpha 2.1150 deg (0.03691 rad), printed to four or five digits.
        let t = trim(
            &model(0.35),
            &TrimSpec {
                vt_ft_s: 502.0,
                altitude_ft: 0.0,
                turn_rate_rad_s: 0.0,
            },
        )
        .unwrap();
        assert!(
            (t.control.throttle - 0.1385).abs() < 1e-4,
            "{}",
            t.control.throttle
        );
        assert!(
            (t.control.elevator_deg - -0.7588).abs() < 1e-3,
            "{}",
            t.control.elevator_deg
        );
        assert!((t.state[idx::ALPHA_RAD] - 0.03691).abs() < 1e-5);
    }

    #[test]
    fn coordinated_turn_trims_all_six_unknowns() {
        let m = model(0.35);
        let t = trim(
            &m,
            &TrimSpec {
                vt_ft_s: 502.0,
                altitude_ft: 0.0,
                turn_rate_rad_s: 0.3,
            },
        )
        .unwrap();
        assert!(t.residual < 1e-10, "residual {}", t.residual);
        // Bank about atan(psi' Vt / g) = 78 deg for a 0.3 rad/s turn at 502 ft/s.
        let phi = t.state[idx::PHI_RAD] * RAD_TO_DEG;
        assert!(phi > 70.0 && phi < 85.0, "phi {phi}");
        let xd = m.derivatives(&t.state, &t.control, &AeroAdjust::TRUE_AIRCRAFT);
        assert!((xd[idx::PSI_RAD] - 0.3).abs() < 1e-9);
        assert!(xd[idx::PHI_RAD].abs() < 1e-12 && xd[idx::THETA_RAD].abs() < 1e-12);
        assert!(
            xd[idx::ALTITUDE_FT].abs() < 1e-6,
            "climb {}",
            xd[idx::ALTITUDE_FT]
        );
        let (da, dv) = drift(&m, &t);
        assert!(da < 0.01 && dv < 0.1, "turn drift {da} deg {dv} ft/s");
    }

    #[test]
    fn the_slowest_published_trim_extrapolates_past_the_tables_end() {
        // Stevens & Lewis's level-flight trim table starts at 130 ft/s, sea level, where
        // the trim alpha lies just beyond the 45 deg end of the aerodynamic tables.
        let t = trim(
            &model(0.35),
            &TrimSpec {
                vt_ft_s: 130.0,
                altitude_ft: 0.0,
                turn_rate_rad_s: 0.0,
            },
        )
        .unwrap();
        let alpha = t.state[idx::ALPHA_RAD] * RAD_TO_DEG;
        assert!(alpha > 45.0 && alpha < TRIM_ALPHA_MAX_DEG, "{alpha}");
        assert!(t.residual <= TRIM_TOLERANCE);
        // Slower, the trim needs more than the limit and says so.
        let e = trim(
            &model(0.35),
            &TrimSpec {
                vt_ft_s: 110.0,
                altitude_ft: 0.0,
                turn_rate_rad_s: 0.0,
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("alpha_deg at its trim limit") && e.contains(" 50 "),
            "{e}"
        );
    }

    #[test]
    fn a_condition_beyond_the_elevator_reports_the_limit() {
        let e = trim(
            &model(0.35),
            &TrimSpec {
                vt_ft_s: 100.0,
                altitude_ft: 0.0,
                turn_rate_rad_s: 0.0,
            },
        )
        .unwrap_err();
        let TrimError::LimitReached { limits, .. } = &e else {
            panic!("{e}")
        };
        assert!(
            limits
                .iter()
                .any(|l| l.name == "elevator_deg" && l.bound.abs() == 25.0),
            "{e}"
        );
        assert!(e.to_string().contains("elevator_deg at its limit"), "{e}");
    }

    #[test]
    fn bad_specs_are_rejected() {
        for (vt, alt, w) in [
            (0.0, 0.0, 0.0),
            (-5.0, 0.0, 0.0),
            (f64::NAN, 0.0, 0.0),
            (500.0, -10.0, 0.0),
            (500.0, 0.0, f64::INFINITY),
        ] {
            let s = TrimSpec {
                vt_ft_s: vt,
                altitude_ft: alt,
                turn_rate_rad_s: w,
            };
            assert!(matches!(
                trim(&model(0.35), &s),
                Err(TrimError::InvalidSpec { .. })
            ));
        }
    }
}
