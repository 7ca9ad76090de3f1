//! `launch` as a user starts it by hand: help, and bad input refused with exit code 2 before a
//! process is started. (Having this test also makes `cargo test --workspace` build the binary
//! that the stack tests in `tests/` start.)

use std::process::Command;

fn launch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_launch"))
        .args(args)
        .output()
        .expect("run launch")
}

#[test]
fn help_names_the_launch_file() {
    let out = launch(&["--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("LAUNCH_FILE"));
}

#[test]
fn bad_flags_are_exit_2() {
    let out = launch(&["--algorithm", "teleport"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("teleport"));
    let out = launch(&["no/such/launch.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/launch.toml"));
    let out = launch(&["--run-id", "a b"]);
    assert_eq!(out.status.code(), Some(2));
}
