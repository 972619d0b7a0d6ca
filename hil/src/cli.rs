//! Command-line interface of `hil`.
//!
//! Exit codes: 0 success, 1 a run or computation failed, 2 bad input (arguments or files).

use clap::{Args, Parser, Subcommand};
use std::process::ExitCode;

/// Hardware-in-the-loop style F-16 flight-control simulation.
#[derive(Debug, Parser)]
#[command(name = "hil", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Tools for debugging the flight model: state derivatives and trim.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Run a scenario in one process (the reference the process set must reproduce).
    Sim(SimArgs),
}

/// Which scenario to run.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// A built-in scenario (case1, case2, case3, high_alpha_35, high_alpha_40, delay_50ms,
    /// delay_100ms, sensor_noise). Default: case1.
    #[arg(long, value_name = "NAME", conflicts_with = "config")]
    pub scenario: Option<String>,
    /// A scenario file (see scenarios/reference.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<std::path::PathBuf>,
}

/// Networks on or off, overriding the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NnArg {
    /// Networks adapt online.
    On,
    /// Nominal backstepping only.
    Off,
}

/// `hil sim`
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Scenario selection.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Override the scenario's `controller.nn`.
    #[arg(long, value_enum)]
    pub nn: Option<NnArg>,
    /// Output directory (default: out/<scenario>/sim).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Also run with the networks off and report both.
    #[arg(long)]
    pub compare_baseline: bool,
}

/// `hil model ...`
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Print the 13 state derivatives for a state and control.
    Derivs(DerivsArgs),
    /// Trim for straight-and-level flight or a steady coordinated turn.
    Trim(TrimArgs),
}

/// Model variant options shared by the model tools.
#[derive(Debug, Clone, Args)]
pub struct ModelArgs {
    /// Centre of gravity, fraction of the mean chord.
    #[arg(long, default_value_t = 0.35, allow_hyphen_values = true)]
    pub xcg: f64,
    /// Use exact inertia expressions instead of the rounded c1..c9 of the published listing.
    #[arg(long)]
    pub exact_inertia: bool,
    /// Correct the two known damping-table typos (CYp at 45 deg, Cmq at -5 deg).
    #[arg(long)]
    pub corrected_damping: bool,
}

/// `hil model derivs`
#[derive(Debug, Args)]
pub struct DerivsArgs {
    /// 13 comma-separated states: Vt,alpha,beta,phi,theta,psi,p,q,r,north,east,altitude,power
    /// (ft/s, rad, rad/s, ft, percent).
    #[arg(long, allow_hyphen_values = true, value_name = "V1,...,V13")]
    pub state: String,
    /// 4 comma-separated controls: throttle (0..1), elevator, aileron, rudder (deg).
    #[arg(long, allow_hyphen_values = true, value_name = "T,E,A,R")]
    pub control: String,
    /// Model variant.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `hil model trim`
#[derive(Debug, Args)]
pub struct TrimArgs {
    /// True airspeed [ft/s].
    #[arg(long, allow_hyphen_values = true)]
    pub vt: f64,
    /// Altitude [ft].
    #[arg(long, allow_hyphen_values = true)]
    pub alt: f64,
    /// Turn rate [rad/s]; 0 (default) trims straight-and-level flight.
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_name = "RAD_S"
    )]
    pub turn_rate: f64,
    /// Model variant.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// A failure, classified by exit code.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: one line naming the argument or file; exit code 2.
    Usage(String),
    /// The command ran and failed; exit code 1.
    Failed(anyhow::Error),
}

impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        CliError::Failed(e)
    }
}

/// Run a parsed command line and map the outcome to an exit code.
pub fn run(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Model(ModelCommand::Derivs(a)) => crate::model_cmd::derivs(&a),
        Command::Model(ModelCommand::Trim(a)) => crate::model_cmd::trim(&a),
        Command::Sim(a) => crate::sim_cmd::sim(&a),
    };
    match result {
        Ok(code) => code,
        Err(CliError::Usage(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(CliError::Failed(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
