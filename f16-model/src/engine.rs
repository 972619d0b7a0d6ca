//! Air data and the engine power-level model of the Stevens & Lewis F-16.

use crate::tables::*;

/// Mach number and dynamic pressure of the model's simple air-data law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirData {
    /// Mach number.
    pub mach: f64,
    /// Dynamic pressure [lbf/ft^2].
    pub qbar_psf: f64,
    /// Air density [slug/ft^3].
    pub rho_slug_ft3: f64,
}

/// The model's own atmosphere (not ISA): density keeps the same power law above the
/// tropopause, only the temperature switches. Published numbers need exactly this.
#[inline]
pub fn air_data(vt_ft_s: f64, altitude_ft: f64) -> AirData {
    let tfac = 1.0 - TEMP_COEFF_PER_FT * altitude_ft;
    let t = if altitude_ft >= TROPOPAUSE_FT {
        T_ABOVE_TROPOPAUSE_RANKINE
    } else {
        T0_RANKINE * tfac
    };
    let rho = RHO0_SLUG_FT3 * tfac.powf(DENSITY_EXPONENT);
    AirData {
        mach: vt_ft_s / (GAMMA_AIR * GAS_CONSTANT * t).sqrt(),
        qbar_psf: 0.5 * rho * vt_ft_s * vt_ft_s,
        rho_slug_ft3: rho,
    }
}

/// Commanded power [percent] for a throttle setting in 0..1 (the "tgear" gearing).
#[inline]
pub fn commanded_power_pct(throttle: f64) -> f64 {
    if throttle <= TGEAR_BREAK {
        TGEAR_LOW_SLOPE * throttle
    } else {
        TGEAR_HIGH_SLOPE * throttle + TGEAR_HIGH_OFFSET
    }
}

/// Reciprocal time constant of the power lag [1/s] for a power difference [percent].
#[inline]
fn rtau(dp: f64) -> f64 {
    if dp <= RTAU_DP_SMALL {
        RTAU_RATE_SMALL
    } else if dp >= RTAU_DP_LARGE {
        RTAU_RATE_LARGE
    } else {
        RTAU_INTERCEPT + RTAU_SLOPE * dp
    }
}

/// Rate of the power state [percent/s]: the four-branch lag with afterburner lighting and
/// cancelling (`>=` at the 50 % boundaries, as in the book).
#[inline]
pub fn power_rate_pct_s(power_pct: f64, commanded_pct: f64) -> f64 {
    let th = POWER_THRESHOLD_PCT;
    let (target, k) = if commanded_pct >= th {
        if power_pct >= th {
            (commanded_pct, AFTERBURNER_RATE)
        } else {
            let t = TARGET_LIGHTING_PCT;
            (t, rtau(t - power_pct))
        }
    } else if power_pct >= th {
        (TARGET_CANCELLING_PCT, AFTERBURNER_RATE)
    } else {
        (commanded_pct, rtau(commanded_pct - power_pct))
    };
    k * (target - power_pct)
}

/// Engine thrust [lbf] at power [percent], altitude [ft] and Mach.
#[inline]
pub fn thrust_lbf(power_pct: f64, altitude_ft: f64, mach: f64) -> f64 {
    let (idle, mil, max) = thrust_levels(mach, altitude_ft);
    if power_pct < THRUST_SPLIT_PCT {
        idle + (mil - idle) * power_pct * THRUST_BLEND_PER_PCT
    } else {
        mil + (max - mil) * (power_pct - THRUST_SPLIT_PCT) * THRUST_BLEND_PER_PCT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gearing_is_continuous_near_military_and_full_at_one() {
        assert!((commanded_power_pct(1.0) - 100.0).abs() < 1e-12);
        let lo = commanded_power_pct(0.77);
        let hi = commanded_power_pct(0.770_000_1);
        assert!((lo - 50.0).abs() < 0.01 && (hi - lo).abs() < 0.01);
    }

    #[test]
    fn power_lag_branches() {
        // Below 50 %: first-order towards the command with rtau(1) = 1/s.
        assert!((power_rate_pct_s(20.0, 30.0) - 10.0).abs() < 1e-12);
        // Lighting: command in afterburner, power below: target 60 %.
        let r = power_rate_pct_s(40.0, 80.0);
        assert!((r - rtau(20.0) * 20.0).abs() < 1e-12);
        // Cancelling: command below 50 %, power above: target 40 % at 5/s.
        assert!((power_rate_pct_s(60.0, 30.0) - 5.0 * -20.0).abs() < 1e-12);
        // Both above: 5/s towards the command.
        assert!((power_rate_pct_s(70.0, 90.0) - 100.0).abs() < 1e-12);
    }

    #[test]
    fn thrust_blends_idle_military_maximum() {
        // Sea level, Mach 0: idle 1060, military 12680, maximum 20000.
        assert!((thrust_lbf(0.0, 0.0, 0.0) - 1060.0).abs() < 1e-9);
        assert!((thrust_lbf(50.0, 0.0, 0.0) - 12680.0).abs() < 1e-9);
        assert!((thrust_lbf(100.0, 0.0, 0.0) - 20000.0).abs() < 1e-9);
        assert!((thrust_lbf(25.0, 0.0, 0.0) - 0.5 * (1060.0 + 12680.0)).abs() < 1e-9);
    }

    #[test]
    fn density_keeps_its_law_above_the_tropopause() {
        let a = air_data(500.0, 40000.0);
        let tfac: f64 = 1.0 - 0.703e-5 * 40000.0;
        assert!((a.rho_slug_ft3 - 2.377e-3 * tfac.powf(4.14)).abs() < 1e-15);
        assert!((a.mach - 500.0 / (1.4f64 * 1716.3 * 390.0).sqrt()).abs() < 1e-12);
    }
}
