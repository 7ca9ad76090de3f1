//! `planner` as a user starts it by hand: every algorithm is listed in the help, and a bad flag
//! is exit code 2. (Having this test also makes `cargo test --workspace` build the binary that
//! the integration tests in `tests/` run; they test each subcommand in depth.)

use std::process::Command;

use planner::Algorithm;

#[test]
fn the_help_lists_every_algorithm() {
    let out = Command::new(env!("CARGO_BIN_EXE_planner"))
        .arg("--help")
        .output()
        .expect("run planner");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for a in Algorithm::ALL {
        assert!(
            text.contains(&format!("  {} ", a.name())),
            "{a} is not in the help:\n{text}"
        );
    }
}

#[test]
fn an_unknown_algorithm_is_exit_2_with_the_names() {
    let out = Command::new(env!("CARGO_BIN_EXE_planner"))
        .args(["plan", "--scenario", "x.toml", "--algorithm", "teleport"])
        .output()
        .expect("run planner");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("teleport") && err.contains("fusion-dd"),
        "{err}"
    );
}
