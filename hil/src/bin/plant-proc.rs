//! `plant-proc`: the plant process of the frame chain (see the library's `process` module).

fn main() -> std::process::ExitCode {
    runtime::main(runtime::Process::Plant, plant_proc::process::run)
}
