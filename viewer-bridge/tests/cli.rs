//! `viewer-bridge` as a user starts it by hand: help, and a bad run id refused with exit code
//! 2. (Having this test also makes `cargo test --workspace` build the binary that the stack
//! tests in `tests/` start.)

use std::process::Command;

#[test]
fn help_and_bad_run_id() {
    let bin = env!("CARGO_BIN_EXE_viewer-bridge");
    let out = Command::new(bin).arg("--help").output().expect("run");
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--rrd"));
    let out = Command::new(bin)
        .args(["--run-id", "no/slashes"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("run id"));
}
