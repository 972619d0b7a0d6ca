//! The equations of motion: aerodynamic build-up, forces and moments, 6-DOF derivatives, RK4.

use crate::engine::{air_data, commanded_power_pct, power_rate_pct_s, thrust_lbf};
use crate::tables::{self, *};

/// Number of states.
pub const N_STATES: usize = 13;

/// The 13-element state in the model's order and units (see [`idx`]).
pub type StateVector = [f64; N_STATES];

/// Indices into a [`StateVector`]; the names carry the units.
pub mod idx {
    /// Total airspeed [ft/s].
    pub const VT_FT_S: usize = 0;
    /// Angle of attack [rad].
    pub const ALPHA_RAD: usize = 1;
    /// Sideslip [rad].
    pub const BETA_RAD: usize = 2;
    /// Roll angle [rad].
    pub const PHI_RAD: usize = 3;
    /// Pitch angle [rad].
    pub const THETA_RAD: usize = 4;
    /// Yaw angle [rad].
    pub const PSI_RAD: usize = 5;
    /// Body roll rate [rad/s].
    pub const P_RAD_S: usize = 6;
    /// Body pitch rate [rad/s].
    pub const Q_RAD_S: usize = 7;
    /// Body yaw rate [rad/s].
    pub const R_RAD_S: usize = 8;
    /// North position [ft].
    pub const NORTH_FT: usize = 9;
    /// East position [ft].
    pub const EAST_FT: usize = 10;
    /// Altitude, positive up [ft].
    pub const ALTITUDE_FT: usize = 11;
    /// Engine power level [percent].
    pub const POWER_PCT: usize = 12;
}

/// State names with units, in state order (for CSV headers, JSON and messages).
pub const STATE_NAMES: [&str; N_STATES] = [
    "vt_ft_s",
    "alpha_rad",
    "beta_rad",
    "phi_rad",
    "theta_rad",
    "psi_rad",
    "p_rad_s",
    "q_rad_s",
    "r_rad_s",
    "north_ft",
    "east_ft",
    "altitude_ft",
    "power_pct",
];

/// Control inputs as the model takes them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Control {
    /// Throttle, 0..1.
    pub throttle: f64,
    /// Elevator, positive trailing edge down [deg].
    pub elevator_deg: f64,
    /// Aileron [deg]; positive rolls left.
    pub aileron_deg: f64,
    /// Rudder [deg]; positive yaws nose left.
    pub rudder_deg: f64,
}

/// Names of the controls in [`Control::as_array`] order.
pub const CONTROL_NAMES: [&str; 4] = ["throttle", "elevator_deg", "aileron_deg", "rudder_deg"];

impl Control {
    /// `[throttle, elevator_deg, aileron_deg, rudder_deg]`.
    pub fn as_array(&self) -> [f64; 4] {
        [
            self.throttle,
            self.elevator_deg,
            self.aileron_deg,
            self.rudder_deg,
        ]
    }

    /// From `[throttle, elevator_deg, aileron_deg, rudder_deg]`.
    pub fn from_array(a: [f64; 4]) -> Self {
        Self {
            throttle: a[0],
            elevator_deg: a[1],
            aileron_deg: a[2],
            rudder_deg: a[3],
        }
    }
}

/// Position limits of the controls, from `controls.toml`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlLimits {
    /// `(min, max)` per control in [`Control::as_array`] order.
    pub range: [(f64, f64); 4],
}

/// The model's control limits.
pub const CONTROL_LIMITS: ControlLimits = ControlLimits {
    range: [
        (THROTTLE_MIN, THROTTLE_MAX),
        (ELEVATOR_MIN_DEG, ELEVATOR_MAX_DEG),
        (AILERON_MIN_DEG, AILERON_MAX_DEG),
        (RUDDER_MIN_DEG, RUDDER_MAX_DEG),
    ],
};

/// What a positive value of each control does, in [`Control::as_array`] order: the sign
/// conventions of Stevens & Lewis, which the model's tables use (checked against the
/// model's derivatives at a trim by a test). A controller written for the other
/// convention flies the wrong way; this is the text `attach.json` carries.
pub const CONTROL_SIGNS: [&str; 4] = [
    "more thrust (0 idle .. 1 full; above 0.77 the afterburner lights)",
    "trailing edge down: nose-down pitching moment (dq/dt < 0)",
    "right aileron trailing edge down (left up): rolls left (dp/dt < 0)",
    "trailing edge left: nose-left yawing moment (dr/dt < 0)",
];

/// Which inertia constants the rotational equations use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InertiaForm {
    /// The rounded c1..c9 of the older listing: reproduces the published derivatives.
    #[default]
    Rounded,
    /// The exact expressions from Ixx, Iyy, Izz, Ixz (about 2e-4 relative away).
    Exact,
}

/// Options that select a variant of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelOptions {
    /// Centre of gravity as a fraction of the mean chord.
    pub xcg: f64,
    /// Inertia constants.
    pub inertia: InertiaForm,
    /// Apply the two known damping-table typo corrections (default: as printed, so the
    /// published numbers reproduce).
    pub corrected_damping: bool,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            xcg: XCG_DEFAULT,
            inertia: InertiaForm::Rounded,
            corrected_damping: false,
        }
    }
}

/// Multiplicative adjustments of the aerodynamic build-up.
///
/// The plant uses [`AeroAdjust::TRUE_AIRCRAFT`] with damage in `effectiveness`; a
/// controller's nominal model uses `scale` for its modelling errors. Control effects are
/// built as increments over the zero-deflection value, so "effectiveness 0.5" halves what a
/// surface adds to every coefficient, tables included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroAdjust {
    /// Factors on the basic (zero-control, zero-rate) `[CX, CY, CZ, Cl, Cm, Cn]`.
    pub scale: [f64; 6],
    /// Factor on all nine rate-damping derivatives.
    pub damping: f64,
    /// Factor on all control increments (control derivatives).
    pub control: f64,
    /// Effectiveness of `[elevator, aileron, rudder]` (1 = intact).
    pub effectiveness: [f64; 3],
    /// Whether control deflections act on the force coefficients CX, CY, CZ.
    pub control_forces: bool,
}

impl AeroAdjust {
    /// The aircraft as tabulated: nothing scaled, surfaces intact.
    pub const TRUE_AIRCRAFT: Self = Self {
        scale: [1.0; 6],
        damping: 1.0,
        control: 1.0,
        effectiveness: [1.0; 3],
        control_forces: true,
    };
}

impl Default for AeroAdjust {
    fn default() -> Self {
        Self::TRUE_AIRCRAFT
    }
}

/// Total aerodynamic coefficients, rate damping and cg shift included.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AeroCoefficients {
    /// Body X force, positive forward.
    pub cx: f64,
    /// Body Y force, positive right.
    pub cy: f64,
    /// Body Z force, positive down.
    pub cz: f64,
    /// Rolling moment, positive right wing down.
    pub cl: f64,
    /// Pitching moment about xcg, positive nose up.
    pub cm: f64,
    /// Yawing moment, positive nose right.
    pub cn: f64,
}

impl AeroCoefficients {
    /// `[cx, cy, cz, cl, cm, cn]`.
    pub fn as_array(&self) -> [f64; 6] {
        [self.cx, self.cy, self.cz, self.cl, self.cm, self.cn]
    }
}

/// Quantities the derivative routine computes on the way (the book routine's outputs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// Aerodynamic coefficients used.
    pub coefficients: AeroCoefficients,
    /// Dynamic pressure [lbf/ft^2].
    pub qbar_psf: f64,
    /// Mach number.
    pub mach: f64,
    /// Thrust [lbf].
    pub thrust_lbf: f64,
    /// Normal load factor from aerodynamic forces [g].
    pub an_g: f64,
    /// Lateral load factor from aerodynamic forces [g].
    pub alat_g: f64,
}

/// The F-16 model with its selected variant; cheap to copy, no allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct F16 {
    options: ModelOptions,
    c: [f64; 9],
    damping: [[f64; 12]; 9],
}

impl Default for F16 {
    fn default() -> Self {
        Self::new(ModelOptions::default())
    }
}

impl F16 {
    /// The model for the given options.
    pub fn new(options: ModelOptions) -> Self {
        let c = match options.inertia {
            InertiaForm::Rounded => INERTIA_C_ROUNDED,
            InertiaForm::Exact => exact_inertia_constants(),
        };
        Self {
            options,
            c,
            damping: tables::damping_table(options.corrected_damping),
        }
    }

    /// The options this model was built with.
    pub fn options(&self) -> &ModelOptions {
        &self.options
    }

    /// Inertia constants c1..c9 in use.
    pub fn inertia_constants(&self) -> &[f64; 9] {
        &self.c
    }

    /// The nine rate derivatives `[CXq, CYr, CYp, CZq, Clr, Clp, Cmq, Cnr, Cnp]` at alpha.
    pub fn damping_derivatives(&self, alpha_deg: f64) -> [f64; 9] {
        tables::damping(&self.damping, alpha_deg)
    }

    /// Aerodynamic coefficients at a state and control (angles in the state in rad).
    pub fn coefficients(&self, x: &StateVector, u: &Control, adj: &AeroAdjust) -> AeroCoefficients {
        let alpha_deg = x[idx::ALPHA_RAD] * RAD_TO_DEG;
        let beta_deg = x[idx::BETA_RAD] * RAD_TO_DEG;
        let vt = x[idx::VT_FT_S];
        let tvt = 0.5 / vt;
        let rates = (
            SPAN_FT * tvt,
            CHORD_FT * x[idx::Q_RAD_S] * tvt,
            x[idx::P_RAD_S],
            x[idx::R_RAD_S],
        );
        self.build_up(alpha_deg, beta_deg, rates, u, adj)
    }

    /// Coefficient build-up. `rates = (b/2Vt, cbar q/2Vt, p, r)`.
    #[inline(always)]
    fn build_up(
        &self,
        alpha_deg: f64,
        beta_deg: f64,
        (b2v, cq, p, r): (f64, f64, f64, f64),
        u: &Control,
        adj: &AeroAdjust,
    ) -> AeroCoefficients {
        let [s_x, s_y, s_z, s_l, s_m, s_n] = adj.scale;
        let [eta_e, eta_a, eta_r] = adj.effectiveness;
        let k = adj.control;
        let kf = if adj.control_forces { k } else { 0.0 };
        let el = u.elevator_deg;
        let dail = u.aileron_deg / AILERON_NORM_DEG;
        let drdr = u.rudder_deg / RUDDER_NORM_DEG;

        // Basic coefficients at zero deflection, and the control increments.
        let cx0 = tables::cx(alpha_deg, 0.0);
        let cm0 = tables::cm(alpha_deg, 0.0);
        let dcx = tables::cx(alpha_deg, el) - cx0;
        let dcm = tables::cm(alpha_deg, el) - cm0;
        let cy_beta = CY_BETA_COEFF_PER_DEG * beta_deg;
        let dcy_a = CY_AILERON_COEFF * (u.aileron_deg / CY_AILERON_NORM_DEG);
        let dcy_r = CY_RUDDER_COEFF * (u.rudder_deg / CY_RUDDER_NORM_DEG);
        let b = beta_deg / CZ_BETA_SCALE_DEG;
        let cz_basic = tables::cz0(alpha_deg) * (1.0 - b * b);
        let dcz = CZ_ELEVATOR_COEFF * (el / CZ_ELEVATOR_NORM_DEG);
        let cl_basic = tables::cl(alpha_deg, beta_deg);
        let cn_basic = tables::cn(alpha_deg, beta_deg);
        let dcl_a = tables::dlda(alpha_deg, beta_deg) * dail;
        let dcl_r = tables::dldr(alpha_deg, beta_deg) * drdr;
        let dcn_a = tables::dnda(alpha_deg, beta_deg) * dail;
        let dcn_r = tables::dndr(alpha_deg, beta_deg) * drdr;

        let d = tables::damping(&self.damping, alpha_deg);
        let kd = adj.damping;

        let cx = s_x * cx0 + kf * eta_e * dcx + kd * cq * d[0];
        let cy =
            s_y * cy_beta + kf * (eta_a * dcy_a + eta_r * dcy_r) + kd * b2v * (d[1] * r + d[2] * p);
        let cz = s_z * cz_basic + kf * eta_e * dcz + kd * cq * d[3];
        let cl =
            s_l * cl_basic + k * (eta_a * dcl_a + eta_r * dcl_r) + kd * b2v * (d[4] * r + d[5] * p);
        let dx = XCG_REF - self.options.xcg;
        let cm = s_m * cm0 + k * eta_e * dcm + kd * cq * d[6] + cz * dx;
        let cn =
            s_n * cn_basic + k * (eta_a * dcn_a + eta_r * dcn_r) + kd * b2v * (d[7] * r + d[8] * p)
                - cy * dx * CHORD_FT / SPAN_FT;
        AeroCoefficients {
            cx,
            cy,
            cz,
            cl,
            cm,
            cn,
        }
    }

    /// The 13 state derivatives.
    #[inline]
    pub fn derivatives(&self, x: &StateVector, u: &Control, adj: &AeroAdjust) -> StateVector {
        self.derivatives_with_outputs(x, u, adj).0
    }

    /// The 13 state derivatives and the routine's intermediate outputs.
    pub fn derivatives_with_outputs(
        &self,
        x: &StateVector,
        u: &Control,
        adj: &AeroAdjust,
    ) -> (StateVector, Outputs) {
        let [c1, c2, c3, c4, c5, c6, c7, c8, c9] = self.c;
        let vt = x[idx::VT_FT_S];
        let alpha = x[idx::ALPHA_RAD];
        let beta = x[idx::BETA_RAD];
        let (phi, theta, psi) = (x[idx::PHI_RAD], x[idx::THETA_RAD], x[idx::PSI_RAD]);
        let (p, q, r) = (x[idx::P_RAD_S], x[idx::Q_RAD_S], x[idx::R_RAD_S]);
        let alt = x[idx::ALTITUDE_FT];
        let pow = x[idx::POWER_PCT];

        let ad = air_data(vt, alt);
        let mut xd = [0.0; N_STATES];

        // Engine.
        let cpow = commanded_power_pct(u.throttle);
        xd[idx::POWER_PCT] = power_rate_pct_s(pow, cpow);
        let t = thrust_lbf(pow, alt, ad.mach);

        // Aerodynamics.
        let tvt = 0.5 / vt;
        let b2v = SPAN_FT * tvt;
        let cq = CHORD_FT * q * tvt;
        let co = self.build_up(
            alpha * RAD_TO_DEG,
            beta * RAD_TO_DEG,
            (b2v, cq, p, r),
            u,
            adj,
        );

        // Translational dynamics.
        let (salp, calp) = alpha.sin_cos();
        let (sbta, cbta) = beta.sin_cos();
        let uu = vt * calp * cbta;
        let vv = vt * sbta;
        let ww = vt * salp * cbta;
        let (sth, cth) = theta.sin_cos();
        let (sph, cph) = phi.sin_cos();
        let (spsi, cpsi) = psi.sin_cos();
        let qs = ad.qbar_psf * WING_AREA_FT2;
        let qsb = qs * SPAN_FT;
        let rm = INVERSE_MASS_PER_SLUG;
        let rmqs = rm * qs;
        let gcth = G_FT_S2 * cth;
        let ax = rm * (qs * co.cx + t);
        let ay = rmqs * co.cy;
        let az = rmqs * co.cz;
        let udot = r * vv - q * ww - G_FT_S2 * sth + ax;
        let vdot = p * ww - r * uu + gcth * sph + ay;
        let wdot = q * uu - p * vv + gcth * cph + az;
        let dum = uu * uu + ww * ww;
        xd[idx::VT_FT_S] = (uu * udot + vv * vdot + ww * wdot) / vt;
        xd[idx::ALPHA_RAD] = (uu * wdot - ww * udot) / dum;
        xd[idx::BETA_RAD] = (vt * vdot - vv * xd[idx::VT_FT_S]) * cbta / dum;

        // Kinematics.
        let qsph = q * sph;
        let rcph = r * cph;
        xd[idx::PHI_RAD] = p + (sth / cth) * (qsph + rcph);
        xd[idx::THETA_RAD] = q * cph - r * sph;
        xd[idx::PSI_RAD] = (qsph + rcph) / cth;

        // Moments (engine angular momentum hx along +x).
        let roll = qsb * co.cl;
        let pitch = qs * CHORD_FT * co.cm;
        let yaw = qsb * co.cn;
        let hx = HX_SLUG_FT2_S;
        xd[idx::P_RAD_S] = (c2 * p + c1 * r + c4 * hx) * q + c3 * roll + c4 * yaw;
        xd[idx::Q_RAD_S] = (c5 * p - c7 * hx) * r + c6 * (r * r - p * p) + c7 * pitch;
        xd[idx::R_RAD_S] = (c8 * p - c2 * r + c9 * hx) * q + c4 * roll + c9 * yaw;

        // Navigation (flat earth, h up).
        let t1 = sph * cpsi;
        let t2 = cph * sth;
        let t3 = sph * spsi;
        let s1 = cth * cpsi;
        let s2 = cth * spsi;
        let s3 = t1 * sth - cph * spsi;
        let s4 = t3 * sth + cph * cpsi;
        let s5 = sph * cth;
        let s6 = t2 * cpsi + t3;
        let s7 = t2 * spsi - t1;
        let s8 = cph * cth;
        xd[idx::NORTH_FT] = uu * s1 + vv * s3 + ww * s6;
        xd[idx::EAST_FT] = uu * s2 + vv * s4 + ww * s7;
        xd[idx::ALTITUDE_FT] = uu * sth - vv * s5 - ww * s8;

        let out = Outputs {
            coefficients: co,
            qbar_psf: ad.qbar_psf,
            mach: ad.mach,
            thrust_lbf: t,
            an_g: -az / G_FT_S2,
            alat_g: ay / G_FT_S2,
        };
        (xd, out)
    }

    /// One classical fourth-order Runge-Kutta step of `dt_s` with the control held.
    #[inline]
    pub fn rk4_step(
        &self,
        x: &StateVector,
        u: &Control,
        adj: &AeroAdjust,
        dt_s: f64,
    ) -> StateVector {
        let k1 = self.derivatives(x, u, adj);
        let k2 = self.derivatives(&axpy(x, 0.5 * dt_s, &k1), u, adj);
        let k3 = self.derivatives(&axpy(x, 0.5 * dt_s, &k2), u, adj);
        let k4 = self.derivatives(&axpy(x, dt_s, &k3), u, adj);
        let mut out = *x;
        let h6 = dt_s / 6.0;
        for i in 0..N_STATES {
            out[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        out
    }

    /// Control derivatives of the moment coefficients, `d[Cl, Cm, Cn]/d[el, ail, rdr]`
    /// per degree, with only terms linear in the deflection kept. The elevator slope is the
    /// secant through the -12 and +12 deg table columns, which brackets the usual range.
    pub fn moment_control_derivatives_per_deg(
        &self,
        alpha_deg: f64,
        beta_deg: f64,
    ) -> [[f64; 3]; 3] {
        let cm_de = (tables::cm(alpha_deg, 12.0) - tables::cm(alpha_deg, -12.0)) / 24.0;
        let dx = XCG_REF - self.options.xcg;
        let cz_de = CZ_ELEVATOR_COEFF / CZ_ELEVATOR_NORM_DEG;
        [
            [
                0.0,
                tables::dlda(alpha_deg, beta_deg) / AILERON_NORM_DEG,
                tables::dldr(alpha_deg, beta_deg) / RUDDER_NORM_DEG,
            ],
            [cm_de + cz_de * dx, 0.0, 0.0],
            [
                0.0,
                tables::dnda(alpha_deg, beta_deg) / AILERON_NORM_DEG,
                tables::dndr(alpha_deg, beta_deg) / RUDDER_NORM_DEG,
            ],
        ]
    }
}

#[inline(always)]
fn axpy(x: &StateVector, a: f64, d: &StateVector) -> StateVector {
    let mut o = *x;
    for i in 0..N_STATES {
        o[i] += a * d[i];
    }
    o
}

/// c1..c9 from the inertia moments (the newer listing's exact form).
pub fn exact_inertia_constants() -> [f64; 9] {
    let (ixx, iyy, izz, ixz) = (IXX, IYY, IZZ, IXZ);
    let gam = ixx * izz - ixz * ixz;
    [
        ((iyy - izz) * izz - ixz * ixz) / gam,
        (ixx - iyy + izz) * ixz / gam,
        izz / gam,
        ixz / gam,
        (izz - ixx) / iyy,
        ixz / iyy,
        1.0 / iyy,
        (ixx * (ixx - iyy) + ixz * ixz) / gam,
        ixx / gam,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The signs [`CONTROL_SIGNS`] states, at a trimmed 500 ft/s: +1 deg of elevator,
    /// aileron, rudder give dq/dt, dp/dt, dr/dt < 0, and more throttle more power.
    #[test]
    fn the_documented_control_signs_are_the_models() {
        let m = F16::new(ModelOptions::default());
        let spec = crate::TrimSpec {
            vt_ft_s: 500.0,
            altitude_ft: 15_000.0,
            turn_rate_rad_s: 0.0,
        };
        let t = crate::trim(&m, &spec).expect("trim");
        let adj = AeroAdjust::default();
        let base = m.derivatives(&t.state, &t.control, &adj);
        let nudged = |i: usize, by: f64| {
            let mut u = t.control.as_array();
            u[i] += by;
            m.derivatives(&t.state, &Control::from_array(u), &adj)
        };
        assert!(nudged(1, 1.0)[idx::Q_RAD_S] < base[idx::Q_RAD_S]);
        assert!(nudged(2, 1.0)[idx::P_RAD_S] < base[idx::P_RAD_S]);
        assert!(nudged(3, 1.0)[idx::R_RAD_S] < base[idx::R_RAD_S]);
        assert!(nudged(0, 0.1)[idx::POWER_PCT] > base[idx::POWER_PCT]);
        assert!(CONTROL_SIGNS[1].contains("dq/dt < 0"));
        assert!(CONTROL_SIGNS[2].contains("dp/dt < 0"));
        assert!(CONTROL_SIGNS[3].contains("dr/dt < 0"));
    }

    /// Stevens & Lewis Table 3.5-2: the published state-derivative check case.
    const CHECK_X: StateVector = [
        500.0, 0.5, -0.2, -1.0, 1.0, -1.0, 0.7, -0.8, 0.9, 1000.0, 900.0, 10000.0, 90.0,
    ];
    const CHECK_U: [f64; 4] = [0.9, 20.0, -15.0, -20.0];
    const CHECK_XDOT: StateVector = [
        -75.23724, -0.8813491, -0.4759990, 2.505734, 0.3250820, 2.145926, 12.62679, 0.9649671,
        0.5809759, 342.4439, -266.7707, 248.1241, -58.68999,
    ];

    fn check_model(inertia: InertiaForm) -> StateVector {
        let m = F16::new(ModelOptions {
            xcg: 0.4,
            inertia,
            corrected_damping: false,
        });
        m.derivatives(
            &CHECK_X,
            &Control::from_array(CHECK_U),
            &AeroAdjust::TRUE_AIRCRAFT,
        )
    }

    #[test]
    fn published_check_case_to_1e6_relative() {
        let xd = check_model(InertiaForm::Rounded);
        for i in 0..N_STATES {
            let rel = (xd[i] - CHECK_XDOT[i]).abs() / CHECK_XDOT[i].abs();
            assert!(
                rel < 1e-6,
                "{}: got {}, published {}, rel {rel:e}",
                STATE_NAMES[i],
                xd[i],
                CHECK_XDOT[i]
            );
        }
    }

    #[test]
    fn exact_inertia_differs_only_in_the_angular_accelerations() {
        let xd = check_model(InertiaForm::Exact);
        for i in 0..N_STATES {
            let rel = (xd[i] - CHECK_XDOT[i]).abs() / CHECK_XDOT[i].abs();
            if (idx::P_RAD_S..=idx::R_RAD_S).contains(&i) {
                assert!(rel < 2e-3, "{}: rel {rel:e}", STATE_NAMES[i]);
            } else {
                assert!(rel < 1e-6, "{}: rel {rel:e}", STATE_NAMES[i]);
            }
        }
    }

    #[test]
    fn damping_corrections_do_not_touch_the_check_case() {
        let m = F16::new(ModelOptions {
            xcg: 0.4,
            inertia: InertiaForm::Rounded,
            corrected_damping: true,
        });
        let xd = m.derivatives(
            &CHECK_X,
            &Control::from_array(CHECK_U),
            &AeroAdjust::TRUE_AIRCRAFT,
        );
        assert_eq!(xd, check_model(InertiaForm::Rounded));
    }

    #[test]
    fn effectiveness_scales_only_the_control_increment() {
        let m = F16::default();
        let x = [
            600.0, 0.05, 0.01, 0.1, 0.05, 0.0, 0.1, 0.05, -0.02, 0.0, 0.0, 10000.0, 30.0,
        ];
        let u = Control::from_array([0.3, -4.0, 5.0, -6.0]);
        let zero = Control::from_array([0.3, 0.0, 0.0, 0.0]);
        let full = m.coefficients(&x, &u, &AeroAdjust::TRUE_AIRCRAFT);
        let none = m.coefficients(&x, &zero, &AeroAdjust::TRUE_AIRCRAFT);
        let half = AeroAdjust {
            effectiveness: [0.5; 3],
            ..AeroAdjust::TRUE_AIRCRAFT
        };
        let h = m.coefficients(&x, &u, &half).as_array();
        for ((f, n), h) in full.as_array().iter().zip(none.as_array()).zip(h) {
            let mid = 0.5 * (f + n);
            assert!((h - mid).abs() < 1e-14, "{h} vs {mid}");
        }
    }
}
