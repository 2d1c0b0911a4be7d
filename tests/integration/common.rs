//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Path of the built `raffaello` binary.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_raffaello"))
}

/// Run the binary with `args` in `dir`.
pub fn run_in(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("failed to start raffaello")
}

/// `map-at` of leg 1.1 of the demo mission (`m.csv`) at a fixed x at 1/2000 (no optimisation:
/// fast); the caller adds `--out` and the rest.
pub const DEMO_LEG_1_1_AT_X: [&str; 10] = [
    "map-at", "m.csv", "--leg", "1.1", "--x", "2.58", "0.00145", "0.2", "--scale", "1/2000",
];
