//! `sensor-proc`: the sensor process of the frame chain (see the library's `process` module).

fn main() -> std::process::ExitCode {
    runtime::main(runtime::Process::Sensor, sensor_proc::process::run)
}
