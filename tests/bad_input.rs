//! The malformed-file corpus: every file gets exit code 2 and one message naming the file, the
//! field and the rule, from every command that reads it; nothing panics.

use std::process::Command;

use stack_tests::{bin, planner, root, scratch};

/// (file, field named in the message, words of the rule)
const CORPUS: &[(&str, &str, &str)] = &[
    ("truncated.toml", "", "expected"),
    ("wrong-type.toml", "`robot.radius`", "invalid type"),
    ("unknown-field.toml", "`robot.colour`", "unknown field"),
    ("nan-radius.toml", "`robot.radius`", "finite"),
    ("inf-bound.toml", "`world.max`", "finite"),
    ("huge-number.toml", "`world.max`", "within"),
    ("zero-radius.toml", "`robot.radius`", "> 0"),
    ("start-in-collision.toml", "`robot.start`", "collision-free"),
    ("goal-in-collision.toml", "`robot.goal`", "collision-free"),
    ("non-convex.toml", "`obstacle[0].points`", "convex"),
    (
        "degenerate-polygon.toml",
        "`obstacle[0].points`",
        "degenerate",
    ),
    ("unknown-shape.toml", "`obstacle[0].shape`", "unknown shape"),
    ("empty-grid.toml", "`grid.map`", "0 rows"),
    ("map-size-mismatch.toml", "`grid.map`", "width 4"),
    ("missing-map.toml", "`grid.map`", "cannot read"),
    ("non-utf8.toml", "", "UTF-8"),
    ("bad-name.toml", "`name`", "[a-z0-9_-]+"),
    ("robot-radius-and-footprint.toml", "`robot`", "not both"),
    (
        "robot-non-convex-footprint.toml",
        "`robot.footprint`",
        "not strictly convex",
    ),
    (
        "robot-holonomic-footprint.toml",
        "`robot.footprint`",
        "drive = \"differential\"",
    ),
    ("robot-centre-outside.toml", "`robot.footprint`", "centre"),
    (
        "robot-unknown-drive.toml",
        "`robot.drive`",
        "unknown variant",
    ),
    (
        "robot-holonomic-turn-rate.toml",
        "`robot.max_turn_rate`",
        "differential",
    ),
    ("robot-negative-accel.toml", "`robot.max_accel`", "> 0"),
    (
        "robot-footprint-start-in-collision.toml",
        "`robot.start`",
        "footprint",
    ),
];

#[test]
fn every_corpus_file_is_rejected_with_file_field_and_rule() {
    let dir = root().join("tests/corpus/scenarios");
    let listed: Vec<&str> = CORPUS.iter().map(|c| c.0).collect();
    for entry in std::fs::read_dir(&dir).expect("corpus") {
        let name = entry
            .expect("entry")
            .file_name()
            .to_string_lossy()
            .into_owned();
        assert!(
            listed.contains(&name.as_str()),
            "{name} is in the corpus but not in this test"
        );
    }
    for (file, field, rule) in CORPUS {
        let path = format!("tests/corpus/scenarios/{file}");
        let run_dir = scratch(&format!("corpus-{}", file.trim_end_matches(".toml")));
        let rd = run_dir.display().to_string();
        let other = |name: &str, args: &[&str]| {
            let _ = bin("planner");
            Command::new(bin(name))
                .current_dir(root())
                .args(args)
                .output()
                .expect("run")
        };
        // Every binary that reads a scenario: planner (check, plan, bench), sensor-sim, launch.
        let runs = [
            planner(&["check", &path]),
            planner(&["plan", "--scenario", &path, "--algorithm", "apf", "--json"]),
            planner(&["plan", "--scenario", &path, "--algorithm", "contour"]),
            other(
                "sensor-sim",
                &["--scenario", &path, "--run-id", "corpus", "--run-dir", &rd],
            ),
            other("launch", &["--scenario", &path, "--run-dir", &rd]),
        ];
        for out in runs {
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{file}: {err}");
            assert!(!err.contains("panicked"), "{file} panicked: {err}");
            assert!(
                err.contains(&path),
                "{file}: the message names the file: {err}"
            );
            assert!(
                err.contains(field),
                "{file}: the message names {field}: {err}"
            );
            assert!(err.contains(rule), "{file}: the message says {rule}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{file}: one message: {err}");
            assert!(out.stdout.is_empty(), "{file}: nothing on stdout");
        }
    }
}

#[test]
fn a_missing_scenario_file_is_bad_input() {
    let out = planner(&[
        "plan",
        "--scenario",
        "no/such/file.toml",
        "--algorithm",
        "apf",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no/such/file.toml") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn bad_flags_are_bad_input() {
    assert_eq!(
        planner(&["plan", "--algorithm", "apf"]).status.code(),
        Some(2)
    );
    assert_eq!(planner(&["frobnicate"]).status.code(), Some(2));
    let help = planner(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    let text = String::from_utf8_lossy(&help.stdout);
    for a in ["apf", "b-apf", "im-apf", "li-vtp", "contour", "dwa"] {
        assert!(text.contains(a), "--help explains {a}");
    }
    // A `[dwa]` key out of range names the key and the rule.
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/local-minima/u-trap.toml",
        "--algorithm",
        "dwa",
        "--set",
        "dwa.escape_vel=0.5",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("`dwa.escape_vel`: must be"), "{err}");
    // The Jackal replaces the disc of a barn-like suite only, and things gone in truth are for
    // a stale-map suite only; nothing is written otherwise.
    let dir = scratch("generate-jackal");
    let out_dir = dir.to_str().expect("utf-8");
    for (suite, flag, value, says) in [
        ("grid15", "--robot", "jackal", "barn-like"),
        ("movers", "--removed", "2", "stale-map"),
        (
            "indoor",
            "--from",
            "tests/data/ros-maps/tb3_sandbox.yaml",
            "stale-map",
        ),
    ] {
        let out = planner(&[
            "generate", suite, flag, value, "--count", "1", "--out", out_dir,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("{flag} {value}")) && err.contains(says),
            "{err}"
        );
        assert!(!dir.join(format!("{suite}-000.toml")).exists());
    }
    // A stale-map suite on a map of one's own: a map that does not load is named, a start in
    // the map's outer wall is refused for every robot (each instance said, none written), and
    // a start without a goal is a usage error.
    let missing = planner(&[
        "generate",
        "stale-map",
        "--from",
        "no-such-map.yaml",
        "--count",
        "1",
        "--out",
        out_dir,
    ]);
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no-such-map.yaml") && err.contains("cannot read"),
        "{err}"
    );
    let walled = planner(&[
        "generate",
        "stale-map",
        "--from",
        "tests/data/ros-maps/tb3_sandbox.yaml",
        "--start=-9.95,-9.95",
        "--goal=0,0",
        "--count",
        "2",
        "--out",
        out_dir,
    ]);
    let err = String::from_utf8_lossy(&walled.stderr);
    assert_eq!(walled.status.code(), Some(1), "{err}");
    assert!(
        err.contains("instance 0 not written")
            && err.contains("instance 1 not written")
            && err.contains("no room at the start (-9.95, -9.95)"),
        "{err}"
    );
    assert!(!dir.join("stale-map-000.toml").exists());
    let half = planner(&[
        "generate",
        "stale-map",
        "--from",
        "tests/data/ros-maps/tb3_sandbox.yaml",
        "--start=0,0",
        "--out",
        out_dir,
    ]);
    let err = String::from_utf8_lossy(&half.stderr);
    assert_eq!(half.status.code(), Some(2), "{err}");
    assert!(err.contains("--goal"), "{err}");
    // A negative command timeout is refused before anything runs.
    let _ = bin("planner");
    let out = Command::new(bin("sensor-sim"))
        .current_dir(root())
        .args([
            "--scenario",
            "launch/scenarios/local-minima/u-trap.toml",
            "--run-id",
            "bad-timeout",
            "--cmd-timeout=-1",
        ])
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--cmd-timeout") && err.contains(">= 0"),
        "{err}"
    );
}
