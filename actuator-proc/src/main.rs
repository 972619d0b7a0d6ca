//! `actuator-proc`: the actuator process of the frame chain (see the library's `process` module).

fn main() -> std::process::ExitCode {
    runtime::main("actuator", actuator_proc::process::run)
}
