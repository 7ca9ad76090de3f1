//! Every outcome, each from a scenario built to produce it; parameters override per run.

use stack_tests::{planner, report, scratch};

const OPEN: &str = r#"name = "t"
[world]
min = [0.0, 0.0]
max = [20.0, 20.0]
[robot]
start = [2.0, 10.0]
goal = [18.0, 10.0]
radius = 0.25
"#;

fn run(
    name: &str,
    text: &str,
    algorithm: &str,
    extra: &[&str],
) -> (Option<i32>, serde_json::Value) {
    let dir = scratch(name);
    let path = dir.join("s.toml");
    std::fs::write(&path, text).expect("write scenario");
    let path = path.display().to_string();
    let mut args = vec![
        "plan",
        "--scenario",
        &path,
        "--algorithm",
        algorithm,
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = planner(&args);
    (out.status.code(), report(&out))
}

#[test]
fn reached_in_open_space_along_the_straight_line() {
    let (code, r) = run("reached", OPEN, "apf", &[]);
    assert_eq!((code, r["outcome"].as_str()), (Some(0), Some("reached")));
    let len = r["path_length"].as_f64().expect("length");
    assert!((15.9..16.01).contains(&len), "{len}");
}

#[test]
fn timeout_when_max_time_passes() {
    let text = format!("{OPEN}[sim]\nmax_time = 2.0\n");
    let (code, r) = run("timeout", &text, "contour", &[]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(1), Some("timeout")),
        "{r}"
    );
    assert_eq!(r["iterations"], 40);
}

#[test]
fn collision_is_reported_honestly() {
    // A fast disc rams the robot head-on; T-APF cannot get out of the way.
    let text = format!(
        "{OPEN}[[obstacle]]\nshape = \"circle\"\ncenter = [12.0, 10.0]\nradius = 0.8\nvelocity = [-6.0, 0.0]\n"
    );
    let (code, r) = run("collision", &text, "apf", &[]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(1), Some("collision")),
        "{r}"
    );
    assert!(r["min_clearance"].as_f64().expect("clearance") < 0.0);
}

#[test]
fn unreachable_when_the_goal_is_walled_in() {
    let mut text = OPEN.to_string();
    for (c, he) in [
        ("[18.0, 12.0]", "[2.0, 0.3]"),
        ("[18.0, 8.0]", "[2.0, 0.3]"),
        ("[16.0, 10.0]", "[0.3, 2.3]"),
    ] {
        text += &format!("[[obstacle]]\nshape = \"rect\"\ncenter = {c}\nhalf_extents = {he}\n");
    }
    // The box is closed by the right wall of the world: no way in.
    let text = text
        .replace("max = [20.0, 20.0]", "max = [19.7, 20.0]")
        .replace("goal = [18.0, 10.0]", "goal = [18.5, 10.0]");
    let (code, r) = run("unreachable", &text, "hybrid", &[]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(1), Some("unreachable")),
        "{r}"
    );
    // Contour tracing finds its contour closed both ways, down to 3 cm of clearance: no way
    // on for the method, which is not a proof (its exit test is local), so a local minimum.
    let (code, r) = run("unreachable-contour", &text, "contour", &[]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(1), Some("local_minimum")),
        "{r}"
    );
    assert!(
        r["reason"]
            .as_str()
            .is_some_and(|s| s.contains("closed on itself in both directions")),
        "{r}"
    );
}

#[test]
fn contour_tracing_traces_closer_through_a_gap_its_contour_closes() {
    // The goal in a box whose one opening, 0.6 m wide, is off the direct line: the contour at
    // `contour_offset` (0.35 m) closes round the box; traced again closer, it enters.
    let mut text = OPEN.replace("max = [20.0, 20.0]", "max = [24.0, 20.0]");
    text = text.replace("goal = [18.0, 10.0]", "goal = [17.5, 10.0]");
    for (c, he) in [
        ("[17.5, 12.0]", "[1.8, 0.3]"),
        ("[17.5, 8.0]", "[1.8, 0.3]"),
        ("[19.0, 10.0]", "[0.3, 1.7]"),
        ("[16.0, 11.9]", "[0.3, 0.4]"),
        ("[16.0, 9.3]", "[0.3, 1.6]"),
    ] {
        text += &format!("[[obstacle]]\nshape = \"rect\"\ncenter = {c}\nhalf_extents = {he}\n");
    }
    let (code, r) = run("contour-gap", &text, "contour", &["--events"]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(0), Some("reached")),
        "{r}"
    );
}

#[test]
fn local_minimum_when_the_escape_budget_is_spent() {
    let text = std::fs::read_to_string(
        stack_tests::root().join("launch/scenarios/local-minima/u-trap.toml"),
    )
    .expect("u-trap");
    // B-APF's chained targets belong to the escape of their minimum: one escape leaves the
    // U trap; with none allowed, its first minimum ends the run.
    let (code, r) = run("budget", &text, "b-apf", &["--set", "max_escapes=0"]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(1), Some("local_minimum")),
        "{r}"
    );
}

#[test]
fn parameter_overrides_change_the_run_and_bad_ones_exit_2() {
    let (_, a) = run("params-a", OPEN, "apf", &[]);
    let (_, b) = run("params-b", OPEN, "apf", &["--set", "force_to_speed=0.2"]);
    assert!(
        b["iterations"].as_u64() > a["iterations"].as_u64(),
        "slower with a smaller gain"
    );
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/local-minima/u-trap.toml",
        "--algorithm",
        "apf",
        "--set",
        "rho0=-1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`rho0`: must be a finite number > 0"));
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/local-minima/u-trap.toml",
        "--algorithm",
        "nope",
    ]);
    assert_eq!(out.status.code(), Some(2));
    // clap names the flag, the value and every algorithm.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("invalid value 'nope' for '--algorithm <NAME>'") && err.contains("hybrid"),
        "{err}"
    );
}
