//! `controller-proc`: the controller process of the frame chain (see the library's `process` module).

fn main() -> std::process::ExitCode {
    runtime::main(runtime::Process::Controller, controller_proc::process::run)
}
