//! Run a parsed command line and map its outcome to an exit code.

use crate::args::{BenchCommand, Cli, Command, IpcCommand, ModelCommand};
use crate::cmd;
use crate::error::CliError;
use std::process::ExitCode;

/// Run `cli`: 0 success, 1 a run or computation failed, 2 bad input.
pub fn run(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Model(ModelCommand::Derivs(a)) => cmd::model::derivs(&a),
        Command::Model(ModelCommand::Trim(a)) => cmd::model::trim(&a),
        Command::Sim(a) => cmd::sim::sim(&a),
        Command::Run(a) => cmd::run::run(&a),
        Command::Controller(a) => cmd::controller::controller(&a),
        Command::Bench(a) => match &a.command {
            BenchCommand::Pipeline(p) => cmd::bench::pipeline(p),
            BenchCommand::Transport(t) => cmd::transport::transport(t),
            BenchCommand::Realtime(r) => cmd::rtbench::realtime(r),
            BenchCommand::Pong(p) => cmd::transport::pong(p),
            BenchCommand::RingNode(r) => cmd::ring::node(r),
            BenchCommand::Sweep(s) => cmd::sweep::bench(s),
        },
        Command::Ipc(IpcCommand::Layout(a)) => cmd::wire::layout(&a),
        Command::Plot(a) => cmd::plot::plot(&a),
        Command::Sweep(a) => cmd::sweep::sweep(&a),
        Command::Doctor(a) => cmd::doctor::doctor(&a),
        Command::Margins(a) => cmd::margins::margins(&a),
        Command::Replay(a) => cmd::replay::replay(&a),
        Command::Diff(a) => cmd::replay::diff(&a),
        Command::Fmu(crate::args::FmuCommand::Export(a)) => cmd::fmu::export(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            match &e {
                CliError::Usage(msg) => runtime::complain!("error: {msg}"),
                CliError::Failed(e) => runtime::complain!("error: {e:#}"),
            }
            ExitCode::from(e.exit_code())
        }
    }
}
