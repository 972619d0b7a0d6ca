//! The process binaries' own argument handling (they are `hil`'s binaries: `cargo install
//! --path hil` installs them with it).

#[test]
fn each_process_binary_rejects_bad_arguments_with_exit_code_2() {
    for (exe, name) in [
        (env!("CARGO_BIN_EXE_plant-proc"), "plant"),
        (env!("CARGO_BIN_EXE_sensor-proc"), "sensor"),
        (env!("CARGO_BIN_EXE_controller-proc"), "controller"),
        (env!("CARGO_BIN_EXE_actuator-proc"), "actuator"),
        (env!("CARGO_BIN_EXE_recorder"), "recorder"),
    ] {
        runtime::testing::rejects_bad_arguments(exe, name);
    }
}
