//! `hil model derivs` and `hil model trim`.

use crate::args::{DerivsArgs, ModelArgs, TrimArgs};
use crate::error::CliError;
use crate::numfmt::sig;
use f16_model::{
    AeroAdjust, CONTROL_LIMITS, CONTROL_NAMES, Control, F16, InertiaForm, ModelOptions, N_STATES,
    RESIDUAL_NAMES, STATE_NAMES, TrimError, TrimSpec, idx,
};
use serde_json::json;
use std::process::ExitCode;

fn model(args: &ModelArgs) -> Result<F16, CliError> {
    if !(args.xcg.is_finite() && (0.0..=1.0).contains(&args.xcg)) {
        return Err(CliError::Usage(format!(
            "--xcg: {} is outside the allowed range [0, 1] (fraction of the mean chord)",
            args.xcg
        )));
    }
    Ok(F16::new(ModelOptions {
        xcg: args.xcg,
        inertia: if args.exact_inertia {
            InertiaForm::Exact
        } else {
            InertiaForm::Rounded
        },
        corrected_damping: args.corrected_damping,
    }))
}

/// Parse exactly `N` finite comma-separated numbers for argument `arg`.
/// `values` (clap split them at the commas and parsed each) as exactly `N` finite
/// numbers, or a one-line error naming `arg` and the element.
fn parse_list<const N: usize>(arg: &str, values: &[f64]) -> Result<[f64; N], CliError> {
    let out: [f64; N] = values.try_into().map_err(|_| {
        CliError::Usage(format!(
            "{arg}: expected {N} comma-separated numbers, got {}",
            values.len()
        ))
    })?;
    if let Some(i) = out.iter().position(|v| !v.is_finite()) {
        return Err(CliError::Usage(format!(
            "{arg}: element {} is {}; only finite numbers are allowed",
            i + 1,
            out[i]
        )));
    }
    Ok(out)
}

/// `hil model derivs`.
pub fn derivs(a: &DerivsArgs) -> Result<ExitCode, CliError> {
    let m = model(&a.model)?;
    let x: [f64; N_STATES] = parse_list("--state", &a.state)?;
    let u: [f64; 4] = parse_list("--control", &a.control)?;
    if x[idx::VT_FT_S] <= 0.0 {
        return Err(CliError::Usage(format!(
            "--state: element 1 (vt_ft_s) is {}; it must be > 0",
            x[idx::VT_FT_S]
        )));
    }
    for (i, (v, (lo, hi))) in u.iter().zip(CONTROL_LIMITS.range).enumerate() {
        if *v < lo || *v > hi {
            return Err(CliError::Usage(format!(
                "--control: element {} ({}) is {v}; allowed range [{lo}, {hi}]",
                i + 1,
                CONTROL_NAMES[i]
            )));
        }
    }
    let (xd, out) =
        m.derivatives_with_outputs(&x, &Control::from_array(u), &AeroAdjust::TRUE_AIRCRAFT);
    if let Some(i) = xd.iter().position(|v| !v.is_finite()) {
        return Err(CliError::Failed(anyhow::anyhow!(
            "the derivative of {} is not finite at this state (theta = +-90 deg is singular in the Euler form)",
            STATE_NAMES[i]
        )));
    }
    if a.json {
        let c = out.coefficients;
        let v = json!({
            "xdot": xd,
            "state_names": STATE_NAMES,
            "xcg": a.model.xcg,
            "inertia": if a.model.exact_inertia { "exact" } else { "rounded" },
            "corrected_damping": a.model.corrected_damping,
            "outputs": {
                "an_g": out.an_g, "alat_g": out.alat_g, "qbar_psf": out.qbar_psf,
                "mach": out.mach, "thrust_lbf": out.thrust_lbf,
                "coefficients": { "cx": c.cx, "cy": c.cy, "cz": c.cz, "cl": c.cl, "cm": c.cm, "cn": c.cn },
            },
        });
        runtime::say!("{v}");
    } else {
        runtime::say!("{:<14} {:>16}", "state", "derivative /s");
        for (name, v) in STATE_NAMES.iter().zip(xd) {
            runtime::say!("{name:<14} {:>16}", sig(v, 7));
        }
        runtime::say!(
            "an = {} g, alat = {} g, qbar = {} lbf/ft^2, Mach = {}",
            sig(out.an_g, 7),
            sig(out.alat_g, 7),
            sig(out.qbar_psf, 7),
            sig(out.mach, 7)
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `hil model trim`.
pub fn trim(a: &TrimArgs) -> Result<ExitCode, CliError> {
    let m = model(&a.model)?;
    let spec = TrimSpec {
        vt_ft_s: a.vt,
        altitude_ft: a.alt,
        turn_rate_rad_s: a.turn_rate,
    };
    let t = match f16_model::trim(&m, &spec) {
        Ok(t) => t,
        Err(TrimError::InvalidSpec { name, value, range }) => {
            let arg = match name {
                "vt_ft_s" => "--vt",
                "altitude_ft" => "--alt",
                _ => "--turn-rate",
            };
            return Err(CliError::Usage(format!(
                "{arg}: {value} is outside the allowed range {range}"
            )));
        }
        Err(e) => {
            return Err(CliError::Failed(anyhow::anyhow!(
                "trim at Vt = {} ft/s, h = {} ft, xcg = {}, turn rate = {} rad/s: {e}",
                a.vt,
                a.alt,
                a.model.xcg,
                a.turn_rate
            )));
        }
    };
    let xd = m.derivatives(&t.state, &t.control, &AeroAdjust::TRUE_AIRCRAFT);
    let accel = [
        xd[idx::VT_FT_S],
        xd[idx::ALPHA_RAD],
        xd[idx::BETA_RAD],
        xd[idx::P_RAD_S],
        xd[idx::Q_RAD_S],
        xd[idx::R_RAD_S],
    ];
    if a.json {
        let v = json!({
            "vt_ft_s": a.vt,
            "altitude_ft": a.alt,
            "turn_rate_rad_s": a.turn_rate,
            "xcg": a.model.xcg,
            "state": t.state,
            "state_names": STATE_NAMES,
            "control": t.control.as_array(),
            "control_names": CONTROL_NAMES,
            "residual": t.residual,
            "residual_definition": "Euclidean norm of the accelerations in residual_names",
            "residual_names": RESIDUAL_NAMES,
            "residual_components": accel,
            "iterations": t.iterations,
        });
        runtime::say!("{v}");
    } else {
        runtime::say!(
            "trim at Vt = {} ft/s, h = {} ft, xcg = {}, turn rate = {} rad/s",
            a.vt,
            a.alt,
            a.model.xcg,
            a.turn_rate
        );
        runtime::say!("{:<14} {:>16}", "control", "value");
        for (n, v) in CONTROL_NAMES.iter().zip(t.control.as_array()) {
            runtime::say!("{n:<14} {:>16}", sig(v, 7));
        }
        runtime::say!("{:<14} {:>16}", "state", "value");
        for (name, v) in STATE_NAMES.iter().zip(t.state) {
            runtime::say!("{name:<14} {:>16}", sig(v, 7));
        }
        runtime::say!(
            "alpha = {} deg, residual |[Vt', alpha', beta', p', q', r']| = {:.3e}",
            sig(t.state[idx::ALPHA_RAD] * f16_model::RAD_TO_DEG, 7),
            t.residual
        );
    }
    Ok(ExitCode::SUCCESS)
}
