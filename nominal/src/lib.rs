//! The controller's nominal model (`controller.md` sections 1, 2 and 7): the same F-16 with
//! multiplicative errors per coefficient, no control effect on forces, and control moments
//! linear in the deflections. It yields the discrete affine form
//! `x1(k+1) = F1 + G1 x2`, `x2(k+1) = F2 + G2 u` at the measured state.
//!
//! A crate of its own so that the law (`controller-proc`) and the flight metrics
//! (`report`, model errors) share it without one depending on the other.
#![warn(missing_docs)]

use f16_model::engine::air_data;
use f16_model::tables::{CHORD_FT, SPAN_FT, WING_AREA_FT2};
use f16_model::{AeroAdjust, Control, F16, RAD_TO_DEG, StateVector, idx};
use nalgebra::{Matrix3, Vector3};
use scenario::Scenario;

/// The discrete-time affine model at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    /// `x1 + T f1(x)`.
    pub f1: Vector3<f64>,
    /// `T g1(x)`.
    pub g1: Matrix3<f64>,
    /// `x2 + T f2(x)`.
    pub f2: Vector3<f64>,
    /// `T g2(x)`, per radian of deflection.
    pub g2: Matrix3<f64>,
}

/// Nominal aircraft of the controller.
#[derive(Debug, Clone)]
pub struct NominalModel {
    model: F16,
    adj: AeroAdjust,
    control_scale: f64,
    throttle: f64,
    c_i: Matrix3<f64>,
}

impl NominalModel {
    /// The nominal model of a scenario, with the throttle held at `throttle`.
    pub fn new(scenario: &Scenario, throttle: f64) -> Self {
        let e = &scenario.model_error;
        let model = F16::new(scenario.model_options());
        let c = *model.inertia_constants();
        // [p', q', r'] = C_I [L, M, N]: c3, c4, c7, c9 of Stevens & Lewis.
        let c_i = Matrix3::new(c[2], 0.0, c[3], 0.0, c[6], 0.0, c[3], 0.0, c[8]);
        Self {
            model,
            adj: AeroAdjust {
                scale: [
                    1.0 + e.cx,
                    1.0 + e.cy,
                    1.0 + e.cz,
                    1.0 + e.cl,
                    1.0 + e.cm,
                    1.0 + e.cn,
                ],
                damping: 1.0 + e.damping,
                control: 1.0 + e.control,
                effectiveness: [1.0; 3],
                control_forces: false,
            },
            control_scale: 1.0 + e.control,
            throttle,
            c_i,
        }
    }

    fn zero_control(&self) -> Control {
        Control {
            throttle: self.throttle,
            ..Control::default()
        }
    }

    /// `d[Cl, Cm, Cn]/d[de, da, dr]` per radian, modelling error included.
    pub fn control_matrix_per_rad(&self, y: &StateVector) -> Matrix3<f64> {
        let b = self.model.moment_control_derivatives_per_deg(
            y[idx::ALPHA_RAD] * RAD_TO_DEG,
            y[idx::BETA_RAD] * RAD_TO_DEG,
        );
        Matrix3::from_fn(|i, j| b[i][j] * RAD_TO_DEG * self.control_scale)
    }

    /// The affine discrete model at measured state `y` for period `t_s`.
    pub fn affine(&self, y: &StateVector, t_s: f64) -> Affine {
        self.affine_and_rates(y, t_s).0
    }

    /// [`NominalModel::affine`] and the nominal state derivatives at zero deflection (for
    /// propagating the states the affine model does not cover).
    pub fn affine_and_rates(&self, y: &StateVector, t_s: f64) -> (Affine, StateVector) {
        let xd = self.model.derivatives(y, &self.zero_control(), &self.adj);
        let (a, b, ph, th) = (
            y[idx::ALPHA_RAD],
            y[idx::BETA_RAD],
            y[idx::PHI_RAD],
            y[idx::THETA_RAD],
        );
        let (sa, ca) = a.sin_cos();
        let tb = b.tan();
        let (sp, cp) = ph.sin_cos();
        let tt = th.tan();
        #[rustfmt::skip]
        let g1 = Matrix3::new(
            -ca * tb, 1.0, -sa * tb,
            sa, 0.0, -ca,
            1.0, sp * tt, cp * tt,
        );
        let x1 = Vector3::new(a, b, ph);
        let x2 = Vector3::new(y[idx::P_RAD_S], y[idx::Q_RAD_S], y[idx::R_RAD_S]);
        let x1dot = Vector3::new(xd[idx::ALPHA_RAD], xd[idx::BETA_RAD], xd[idx::PHI_RAD]);
        let f1 = x1dot - g1 * x2;
        let f2 = Vector3::new(xd[idx::P_RAD_S], xd[idx::Q_RAD_S], xd[idx::R_RAD_S]);
        let qs = air_data(y[idx::VT_FT_S], y[idx::ALTITUDE_FT]).qbar_psf * WING_AREA_FT2;
        let geom = Matrix3::from_diagonal(&Vector3::new(SPAN_FT, CHORD_FT, SPAN_FT));
        let g2 = self.c_i * geom * self.control_matrix_per_rad(y) * qs;
        let affine = Affine {
            f1: x1 + f1 * t_s,
            g1: g1 * t_s,
            f2: x2 + f2 * t_s,
            g2: g2 * t_s,
        };
        (affine, xd)
    }

    /// Nominal `[CX, CY, CZ, Cl, Cm, Cn]` at a state and surface positions: the basic and
    /// damping terms with their errors, forces without control, moments linear in the
    /// deflections. For the AME report.
    pub fn coefficients(&self, x: &StateVector, u: &Control) -> [f64; 6] {
        let mut c = self
            .model
            .coefficients(x, &self.zero_control(), &self.adj)
            .as_array();
        let b = self.control_matrix_per_rad(x);
        let u_rad = Vector3::new(u.elevator_deg, u.aileron_deg, u.rudder_deg) / RAD_TO_DEG;
        let dm = b * u_rad;
        c[3] += dm[0];
        c[4] += dm[1];
        c[5] += dm[2];
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_error_the_affine_model_predicts_the_true_rates() {
        // case3 has no modelling error: the nominal x1', x2' at zero control equal the true
        // ones, and G2 u adds the linearised control moment.
        let s = scenario::builtin("case3").unwrap();
        let trim = s.trim().unwrap();
        let nm = NominalModel::new(&s, trim.control.throttle);
        let mut y = trim.state;
        y[idx::P_RAD_S] = 0.1;
        y[idx::Q_RAD_S] = 0.05;
        let t = 0.01;
        let a = nm.affine(&y, t);
        let truth = F16::new(s.model_options());
        let zero = Control {
            throttle: trim.control.throttle,
            ..Control::default()
        };
        let xd = truth.derivatives(
            &y,
            &zero,
            &AeroAdjust {
                control_forces: false,
                ..AeroAdjust::TRUE_AIRCRAFT
            },
        );
        let x1_next = Vector3::new(
            y[idx::ALPHA_RAD] + t * xd[idx::ALPHA_RAD],
            y[idx::BETA_RAD] + t * xd[idx::BETA_RAD],
            y[idx::PHI_RAD] + t * xd[idx::PHI_RAD],
        );
        let x2 = Vector3::new(y[idx::P_RAD_S], y[idx::Q_RAD_S], y[idx::R_RAD_S]);
        assert!((a.f1 + a.g1 * x2 - x1_next).norm() < 1e-12);
        // Control moment: a small aileron deflection through G2 vs the true moment change.
        let du_deg = 1.0;
        let with = Control {
            aileron_deg: du_deg,
            ..zero
        };
        let xd_u = truth.derivatives(&y, &with, &AeroAdjust::TRUE_AIRCRAFT);
        let xd_0 = truth.derivatives(&y, &zero, &AeroAdjust::TRUE_AIRCRAFT);
        let dp_true = (xd_u[idx::P_RAD_S] - xd_0[idx::P_RAD_S]) * t;
        let dp_model = (a.g2 * Vector3::new(0.0, du_deg / RAD_TO_DEG, 0.0))[0];
        assert!(
            ((dp_model - dp_true) / dp_true).abs() < 0.05,
            "{dp_model} vs {dp_true}"
        );
    }

    #[test]
    fn modelling_errors_scale_the_nominal_coefficients() {
        let s = scenario::builtin("case1").unwrap();
        let trim = s.trim().unwrap();
        let nm = NominalModel::new(&s, trim.control.throttle);
        let truth = F16::new(s.model_options());
        let mut x = trim.state;
        x[idx::Q_RAD_S] = 0.0;
        let zero = Control::default();
        let c_nom = nm.coefficients(&x, &zero);
        let c_true = truth
            .coefficients(&x, &zero, &AeroAdjust::TRUE_AIRCRAFT)
            .as_array();
        // At q = p = r = 0 there is no damping term: CX is exactly 1.2 times the truth.
        assert!((c_nom[0] - 1.2 * c_true[0]).abs() < 1e-12);
        assert!((c_nom[2] - 0.8 * c_true[2]).abs() < 1e-12);
    }
}
