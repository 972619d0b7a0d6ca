//! The `recorder` binary's own argument handling.

#[test]
fn rejects_bad_arguments_with_exit_code_2() {
    runtime::testing::rejects_bad_arguments(env!("CARGO_BIN_EXE_recorder"), "recorder");
}
