//! The shipped local-minimum suite: T-APF is caught, every escape reaches the goal.

use stack_tests::{planner, report};

const TRAPS: [&str; 3] = ["fig1-collinear", "fig2-offline", "u-trap"];

fn plan(scene: &str, algorithm: &str) -> (Option<i32>, serde_json::Value) {
    let path = format!("launch/scenarios/local-minima/{scene}.toml");
    let out = planner(&[
        "plan",
        "--scenario",
        &path,
        "--algorithm",
        algorithm,
        "--json",
    ]);
    (out.status.code(), report(&out))
}

#[test]
fn t_apf_is_caught_in_every_trap() {
    for scene in TRAPS {
        let (code, r) = plan(scene, "apf");
        assert_eq!(r["outcome"], "local_minimum", "{scene}: {r}");
        assert_eq!(code, Some(1), "{scene}: a failed run exits 1");
        assert!(r["local_minima"].as_u64() >= Some(1));
        assert!(
            r["final_distance"].as_f64().expect("distance") > 1.0,
            "{scene}: stopped short of the goal"
        );
    }
}

#[test]
fn every_escape_reaches_the_goal_in_every_trap_without_collision() {
    for scene in TRAPS {
        for algorithm in ["b-apf", "im-apf", "li-vtp", "contour"] {
            let (code, r) = plan(scene, algorithm);
            assert_eq!(r["outcome"], "reached", "{scene} {algorithm}: {r}");
            assert_eq!(code, Some(0));
            assert!(
                r["min_clearance"].as_f64().expect("clearance") > 0.0,
                "{scene} {algorithm}"
            );
            assert!(
                r["final_distance"].as_f64().expect("distance") <= 0.1,
                "{scene} {algorithm}: reached means within tolerance"
            );
            assert!(
                r["local_minima"].as_u64() >= Some(1),
                "{scene} {algorithm}: the trap was detected"
            );
        }
    }
}

#[test]
fn json_report_has_every_documented_key() {
    let (_, r) = plan("fig1-collinear", "contour");
    for key in [
        "scenario",
        "algorithm",
        "outcome",
        "path_length",
        "iterations",
        "sim_time",
        "energy_j",
        "min_clearance",
        "compute_s",
        "max_step_s",
        "replan_s",
        "max_replan_step_s",
        "local_minima",
        "replans",
    ] {
        assert!(r.get(key).is_some(), "missing key {key} in {r}");
    }
    assert_eq!(r["scenario"], "fig1-collinear");
    assert_eq!(r["algorithm"], "contour");
    // The path can be no shorter than the straight line (16 m).
    assert!(r["path_length"].as_f64().expect("length") > 16.0);
}

#[test]
fn runs_are_deterministic() {
    let strip = |mut v: serde_json::Value| {
        let o = v.as_object_mut().expect("object");
        o.remove("compute_s");
        o.remove("max_step_s");
        o.remove("replan_s");
        o.remove("max_replan_step_s");
        v
    };
    for algorithm in ["im-apf", "contour"] {
        let a = strip(plan("u-trap", algorithm).1);
        let b = strip(plan("u-trap", algorithm).1);
        assert_eq!(a, b, "{algorithm}");
    }
}

#[test]
fn every_shipped_scenario_is_valid_and_compare_prints_a_table() {
    let out = planner(&[
        "check",
        "launch/scenarios/local-minima/fig1-collinear.toml",
        "launch/scenarios/movingai/arena2-corner.toml",
        "launch/scenarios/dynamic/crossing.toml",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = planner(&[
        "compare",
        "--suite",
        "launch/scenarios/local-minima",
        "--algorithms",
        "apf,contour",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.lines().count() >= 2 + 2 * 7, "{table}");
    assert!(table.contains("| u-trap | contour | reached |"), "{table}");
}

#[test]
fn movingai_grid_scene_is_planned_on_the_map() {
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/movingai/arena2-corner.toml",
        "--algorithm",
        "contour",
        "--json",
    ]);
    let r = report(&out);
    assert_eq!(r["outcome"], "reached", "{r}");
    // The grid optimum is 39.2 cells: the walls force a detour longer than the 29.7 m line.
    assert!(r["path_length"].as_f64().expect("length") > 35.0, "{r}");
}
