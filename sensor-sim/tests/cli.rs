//! `sensor-sim` as a user starts it by hand: help, and bad input refused with exit code 2
//! before anything is opened. (Having this test also makes `cargo test --workspace` build the
//! binary that the stack tests in `tests/` start.)

use std::process::Command;

fn sensor_sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sensor-sim"))
        .args(args)
        .output()
        .expect("run sensor-sim")
}

#[test]
fn help_names_the_modes() {
    let out = sensor_sim(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("lockstep") && text.contains("realtime"),
        "{text}"
    );
}

#[test]
fn bad_input_is_exit_2_naming_the_rule() {
    let out = sensor_sim(&["--scenario", "no/such.toml", "--run-id", "cli-test"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no/such.toml"), "{err}");
    let out = sensor_sim(&["--scenario", "x.toml", "--run-id", "bad id"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("run id"));
}
