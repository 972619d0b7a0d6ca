//! `recorder`: writes a run to rerun (see the library).

fn main() -> std::process::ExitCode {
    runtime::main_with(runtime::Process::Recorder, recorder::run)
}
