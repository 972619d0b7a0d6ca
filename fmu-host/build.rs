//! The FMI logger is a C variadic function: it is written in C (`src/logger.c`), which
//! formats the message and hands the text to Rust.
fn main() {
    println!("cargo:rerun-if-changed=src/logger.c");
    cc::Build::new()
        .file("src/logger.c")
        .compile("fmu_host_logger");
}
