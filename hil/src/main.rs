//! `hil`: the single command users type. Parses arguments and hands over to the library.

use clap::Parser;

fn main() -> std::process::ExitCode {
    hil::dispatch::run(hil::args::Cli::parse())
}
