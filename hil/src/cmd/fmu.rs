//! `hil fmu export`: the plant of a scenario as an FMI 2.0 co-simulation FMU (the `fmu`
//! crate writes it; its binary is `libf16_fmu.so`, built beside `hil`).

use crate::args::FmuExportArgs;
use crate::error::CliError;
use crate::prepare::resolve_scenario;
use std::process::ExitCode;

/// `hil fmu export`.
pub fn export(a: &FmuExportArgs) -> Result<ExitCode, CliError> {
    let s = resolve_scenario(&a.scenario, None, &Default::default())?;
    let binary = crate::children::binary_dir()
        .map(|d| d.join(format!("lib{}.so", fmu::MODEL_IDENTIFIER)))
        .or_else(|_| {
            std::env::current_exe()
                .map(|e| e.with_file_name(format!("lib{}.so", fmu::MODEL_IDENTIFIER)))
        })
        .map_err(CliError::failed)?;
    fmu::export(&s, &binary, &a.out).map_err(|e| match e {
        fmu::ExportError::Trim(_) => CliError::usage(e.to_string()),
        _ => CliError::failed(e.to_string()),
    })?;
    runtime::say!(
        "wrote {} (FMI 2.0 co-simulation: the F-16 of {}, step {} s; inputs throttle, elevator_cmd_deg, aileron_cmd_deg, rudder_cmd_deg)",
        a.out.display(),
        s.name,
        s.base_period_s()
    );
    Ok(ExitCode::SUCCESS)
}
