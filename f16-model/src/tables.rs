//! The embedded aerodynamic and engine tables and their interpolation.
//!
//! Every table uses uniform breakpoints and piecewise-linear interpolation in each variable;
//! outside the grid the end segment is extended (nothing is clamped), exactly as the
//! original Stevens & Lewis code does with its index arithmetic.

#![allow(missing_docs)] // the generated constants carry their own one-line docs

/// A uniform breakpoint axis: `x0, x0 + dx, ..., x0 + (n - 1) dx`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// First breakpoint.
    pub x0: f64,
    /// Spacing.
    pub dx: f64,
    /// Number of breakpoints (at least 2).
    pub n: usize,
}

impl Axis {
    /// Cell index `k` (kept one cell inside the ends) and fractional position within it.
    /// The fraction is below 0 or above 1 outside the grid: that is the extrapolation.
    #[inline(always)]
    pub fn locate(&self, x: f64) -> (usize, f64) {
        let s = (x - self.x0) / self.dx;
        // `as isize` saturates and maps NaN to 0; the NaN then propagates through `frac`.
        let k = (s.floor() as isize).clamp(0, self.n as isize - 2) as usize;
        (k, s - k as f64)
    }

    /// Last breakpoint.
    pub fn last(&self) -> f64 {
        self.x0 + self.dx * (self.n - 1) as f64
    }
}

include!(concat!(env!("OUT_DIR"), "/tables.rs"));

/// Linear interpolation with end-segment extrapolation in a 1-D table.
#[inline(always)]
pub fn interp1(axis: Axis, table: &[f64], x: f64) -> f64 {
    let (k, f) = axis.locate(x);
    table[k] + f * (table[k + 1] - table[k])
}

/// Bilinear interpolation with end-segment extrapolation; `table[row][col]`.
#[inline(always)]
pub fn interp2<const C: usize>(rows: Axis, cols: Axis, table: &[[f64; C]], r: f64, c: f64) -> f64 {
    let (i, fr) = rows.locate(r);
    let (j, fc) = cols.locate(c);
    let v = table[i][j] + fc * (table[i][j + 1] - table[i][j]);
    let w = table[i + 1][j] + fc * (table[i + 1][j + 1] - table[i + 1][j]);
    v + fr * (w - v)
}

/// CX(alpha, elevator), basic X-force coefficient.
#[inline]
pub fn cx(alpha_deg: f64, elevator_deg: f64) -> f64 {
    interp2(CX_ROWS, CX_COLS, &CX, elevator_deg, alpha_deg)
}

/// Cm(alpha, elevator), basic pitching moment about the reference cg.
#[inline]
pub fn cm(alpha_deg: f64, elevator_deg: f64) -> f64 {
    interp2(CM_ROWS, CM_COLS, &CM, elevator_deg, alpha_deg)
}

/// CZ0(alpha): the Z-force table at zero sideslip and elevator.
#[inline]
pub fn cz0(alpha_deg: f64) -> f64 {
    interp1(CZ0_ALPHA, &CZ0, alpha_deg)
}

/// Cl(alpha, beta): odd in beta, looked up with |beta|.
#[inline]
pub fn cl(alpha_deg: f64, beta_deg: f64) -> f64 {
    odd_in_beta(
        interp2(CL_ROWS, CL_COLS, &CL, beta_deg.abs(), alpha_deg),
        beta_deg,
    )
}

/// Cn(alpha, beta): odd in beta, looked up with |beta|.
#[inline]
pub fn cn(alpha_deg: f64, beta_deg: f64) -> f64 {
    odd_in_beta(
        interp2(CN_ROWS, CN_COLS, &CN, beta_deg.abs(), alpha_deg),
        beta_deg,
    )
}

/// `sign(beta) * value`, with sign(0) = 0 as in the original code (the tables are zero there).
#[inline(always)]
fn odd_in_beta(value: f64, beta_deg: f64) -> f64 {
    if beta_deg > 0.0 {
        value
    } else if beta_deg < 0.0 {
        -value
    } else if beta_deg == 0.0 {
        0.0
    } else {
        f64::NAN
    }
}

/// Rolling moment per unit normalised aileron.
#[inline]
pub fn dlda(alpha_deg: f64, beta_deg: f64) -> f64 {
    interp2(DLDA_ROWS, DLDA_COLS, &DLDA, beta_deg, alpha_deg)
}

/// Rolling moment per unit normalised rudder.
#[inline]
pub fn dldr(alpha_deg: f64, beta_deg: f64) -> f64 {
    interp2(DLDR_ROWS, DLDR_COLS, &DLDR, beta_deg, alpha_deg)
}

/// Yawing moment per unit normalised aileron.
#[inline]
pub fn dnda(alpha_deg: f64, beta_deg: f64) -> f64 {
    interp2(DNDA_ROWS, DNDA_COLS, &DNDA, beta_deg, alpha_deg)
}

/// Yawing moment per unit normalised rudder.
#[inline]
pub fn dndr(alpha_deg: f64, beta_deg: f64) -> f64 {
    interp2(DNDR_ROWS, DNDR_COLS, &DNDR, beta_deg, alpha_deg)
}

/// The damping table with the two known book typos either kept or corrected.
pub fn damping_table(corrected: bool) -> [[f64; 12]; 9] {
    let mut t = DAMP;
    if corrected {
        for (row, col, value) in DAMP_CORRECTIONS {
            t[row][col] = value;
        }
    }
    t
}

/// The nine rate derivatives `[CXq, CYr, CYp, CZq, Clr, Clp, Cmq, Cnr, Cnp]` at alpha.
#[inline]
pub fn damping(table: &[[f64; 12]; 9], alpha_deg: f64) -> [f64; 9] {
    let (k, f) = DAMP_COLS.locate(alpha_deg);
    let mut d = [0.0; 9];
    for (out, row) in d.iter_mut().zip(table) {
        *out = row[k] + f * (row[k + 1] - row[k]);
    }
    d
}

/// Idle, military and maximum thrust [lbf] at (Mach, altitude).
#[inline]
pub fn thrust_levels(mach: f64, altitude_ft: f64) -> (f64, f64, f64) {
    // All three share one grid: locate once.
    let (i, fr) = THRUST_IDLE_ROWS.locate(mach);
    let (j, fc) = THRUST_IDLE_COLS.locate(altitude_ft);
    let bil = |t: &[[f64; 6]; 6]| {
        let v = t[i][j] + fc * (t[i][j + 1] - t[i][j]);
        let w = t[i + 1][j] + fc * (t[i + 1][j + 1] - t[i + 1][j]);
        v + fr * (w - v)
    };
    (bil(&THRUST_IDLE), bil(&THRUST_MIL), bil(&THRUST_MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_points_are_reproduced_exactly() {
        assert_eq!(cx(-10.0, -24.0), -0.099);
        assert_eq!(cx(45.0, 24.0), 0.04);
        assert_eq!(cx(20.0, 0.0), 0.128);
        assert_eq!(cm(30.0, 12.0), -0.087);
        assert_eq!(cz0(35.0), -2.12);
        assert_eq!(cl(25.0, 30.0), -0.079);
        assert_eq!(cn(-10.0, 5.0), 0.018);
        assert_eq!(dlda(20.0, -30.0), -0.082);
        assert_eq!(dldr(30.0, -10.0), -0.002);
        assert_eq!(dnda(35.0, -20.0), 0.015);
        assert_eq!(dndr(45.0, 30.0), -0.01);
        let d = damping(&damping_table(false), 40.0);
        assert_eq!(
            d,
            [1.83, -0.493, 0.298, -38.3, 0.447, -0.12, -6.6, -1.02, 0.24]
        );
    }

    #[test]
    fn mid_cells_are_linear_in_each_axis() {
        // Halfway in alpha between -10 and -5 at elevator -24: mean of the two entries.
        assert!((cx(-7.5, -24.0) - 0.5 * (-0.099 + -0.081)).abs() < 1e-15);
        // Bilinear centre of the first cell = mean of its four corners.
        let c = 0.25 * (-0.099 + -0.081 + -0.048 + -0.038);
        assert!((cx(-7.5, -18.0) - c).abs() < 1e-15);
        // Quarter point in elevator along alpha = 0.
        let e = -0.081 + 0.25 * (-0.04 - -0.081);
        assert!((cx(0.0, -21.0) - e).abs() < 1e-15);
        assert!((cz0(2.5) - 0.5 * (-0.1 + -0.416)).abs() < 1e-15);
    }

    #[test]
    fn outside_the_grid_the_end_segment_is_extended() {
        // alpha = -15: one step below -10 continues the -10..-5 slope.
        let slope = 0.241 - 0.77;
        assert!((cz0(-15.0) - (0.77 - slope)).abs() < 1e-14);
        // alpha = 50 continues the 40..45 slope.
        assert!((cz0(50.0) - (-2.229 + (-2.229 - -2.248))).abs() < 1e-14);
        // elevator beyond +24 deg extends the 12..24 segment.
        let e24 = cm(0.0, 24.0);
        let e12 = cm(0.0, 12.0);
        assert!((cm(0.0, 25.0) - (e24 + (e24 - e12) / 12.0)).abs() < 1e-15);
        // beta below -30 in the signed tables: linear, not a fall-off (beta = -40, -50).
        let m30 = dlda(0.0, -30.0);
        let m20 = dlda(0.0, -20.0);
        assert!((dlda(0.0, -40.0) - (m30 + (m30 - m20))).abs() < 1e-15);
        assert!((dlda(0.0, -50.0) - (m30 + 2.0 * (m30 - m20))).abs() < 1e-15);
        // |beta| above 30 in Cl.
        let b30 = cl(0.0, 30.0);
        let b25 = cl(0.0, 25.0);
        assert!((cl(0.0, 35.0) - (b30 + (b30 - b25))).abs() < 1e-15);
        // Thrust below sea level and above Mach 1.
        let (_, mil0, _) = thrust_levels(0.0, 0.0);
        let (_, mil1, _) = thrust_levels(0.0, 10000.0);
        let (_, milm, _) = thrust_levels(0.0, -10000.0);
        assert!((milm - (mil0 + (mil0 - mil1))).abs() < 1e-9);
    }

    #[test]
    fn cl_and_cn_are_odd_in_beta() {
        for alpha in [-12.0, -3.0, 7.0, 22.5, 41.0, 48.0] {
            for beta in [0.5, 3.0, 12.0, 29.0, 33.0] {
                assert_eq!(cl(alpha, -beta), -cl(alpha, beta));
                assert_eq!(cn(alpha, -beta), -cn(alpha, beta));
            }
            assert_eq!(cl(alpha, 0.0), 0.0);
            assert_eq!(cn(alpha, 0.0), 0.0);
        }
        assert!(cl(10.0, f64::NAN).is_nan());
    }

    #[test]
    fn damping_corrections_are_behind_the_switch() {
        let printed = damping_table(false);
        let fixed = damping_table(true);
        assert_eq!(printed[2][11], -2.27);
        assert_eq!(fixed[2][11], -0.227);
        assert_eq!(printed[6][1], -0.54);
        assert_eq!(fixed[6][1], -5.4);
        let changed = printed
            .iter()
            .flatten()
            .zip(fixed.iter().flatten())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(changed, 2);
    }

    #[test]
    fn nan_propagates_instead_of_indexing_out_of_range() {
        assert!(cx(f64::NAN, 0.0).is_nan());
        assert!(cz0(f64::INFINITY).is_nan() || cz0(f64::INFINITY).is_infinite());
    }
}
