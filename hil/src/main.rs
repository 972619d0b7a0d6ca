//! `hil`: the single command users type. Parses arguments and hands over to the library.

use clap::{CommandFactory, FromArgMatches};

fn main() -> std::process::ExitCode {
    // The version names what the build links (iceoryx2, rerun), which only a run can ask.
    let version: &'static str = Box::leak(hil::version::line().into_boxed_str());
    let matches = hil::args::Cli::command().version(version).get_matches();
    match hil::args::Cli::from_arg_matches(&matches) {
        Ok(cli) => hil::dispatch::run(cli),
        Err(e) => e.exit(),
    }
}
