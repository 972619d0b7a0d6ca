//! `actuator-proc`: the actuator process of the frame chain (see the library's `process` module).

fn main() -> std::process::ExitCode {
    runtime::main(runtime::Process::Actuator, actuator_proc::process::run)
}
