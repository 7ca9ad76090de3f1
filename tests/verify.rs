//! `planner verify`: a trajectory checked against its scenario's true world from the file
//! alone. Held to what the simulator itself found, and to trajectories edited by hand.

use stack_tests::{jackal_version, planner, scratch};

/// `planner plan --trajectory` on `scene` with `algorithm`; the trajectory's path.
fn planned(scene: &str, algorithm: &str, dir: &std::path::Path) -> std::path::PathBuf {
    let csv = dir.join(format!("{algorithm}.csv"));
    let o = planner(&[
        "plan",
        "--scenario",
        scene,
        "--algorithm",
        algorithm,
        "--trajectory",
        &csv.display().to_string(),
    ]);
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    csv
}

/// `planner verify` on `scene` and the trajectory `csv`, with `extra` flags.
fn verify(scene: &str, csv: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["verify", "--scenario", scene, "--trajectory", csv];
    args.extend_from_slice(extra);
    planner(&args)
}

/// `planner verify --json`: the exit code and the verdict.
fn verified(scene: &str, csv: &std::path::Path) -> (Option<i32>, serde_json::Value) {
    let o = verify(scene, &csv.display().to_string(), &["--json"]);
    let out = String::from_utf8_lossy(&o.stdout);
    let v = serde_json::from_str(&out).unwrap_or_else(|e| {
        panic!("{e}: {out} {}", String::from_utf8_lossy(&o.stderr));
    });
    (o.status.code(), v)
}

#[test]
fn a_reached_run_passes_and_an_edited_one_is_caught() {
    let dir = scratch("verify");
    // The Jackal (a footprint, differential limits) reaching the goal past the U-trap.
    let scene = jackal_version("launch/scenarios/local-minima/u-trap.toml", &dir);
    let scene = scene.display().to_string();
    let csv = planned(&scene, "hybrid", &dir);
    let (code, v) = verified(&scene, &csv);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["passed"], true);
    assert!(v["min_clearance"].as_f64().expect("a number") > 0.0, "{v}");
    // One pose moved 5 cm sideways: no differential drive moves so.
    let text = std::fs::read_to_string(&csv).expect("trajectory");
    let mut rows: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = rows[40].split(',').map(str::to_string).collect();
    let y: f64 = cells[3].parse().expect("y");
    cells[3] = format!("{}", y + 0.05);
    rows[40] = cells.join(",");
    let slid = dir.join("slid.csv");
    std::fs::write(&slid, rows.join("\n") + "\n").expect("write");
    let (code, v) = verified(&scene, &slid);
    assert_eq!(code, Some(1), "{v}");
    let rules = v["violations"].to_string();
    assert!(rules.contains("sideways"), "{rules}");
    // The same run with the last rows cut: not at the goal.
    let cut = dir.join("cut.csv");
    std::fs::write(
        &cut,
        text.lines().take(30).collect::<Vec<_>>().join("\n") + "\n",
    )
    .expect("write");
    let (code, v) = verified(&scene, &cut);
    assert_eq!(
        (code, &v["reached"]),
        (Some(1), &serde_json::json!(false)),
        "{v}"
    );
}

#[test]
fn a_collision_the_simulator_found_is_found_from_the_file() {
    // `dwa` runs into a mover in `movers-002` (move_base's DWA predicts no mover).
    let dir = scratch("verify-collision");
    let scene = "launch/scenarios/movers/movers-002.toml";
    let csv = planned(scene, "dwa", &dir);
    let (code, v) = verified(scene, &csv);
    assert_eq!(code, Some(1), "{v}");
    assert!(v["contact"]["step"].as_u64().is_some(), "{v}");
    assert_eq!(v["min_clearance"], 0.0);
}

#[test]
fn bad_trajectory_files_are_named_with_their_line_and_column() {
    let dir = scratch("verify-bad");
    let scene = "launch/scenarios/local-minima/u-trap.toml";
    for (text, says) in [
        ("step,time,x,y\n0,0,1,1\n", "`heading`"),
        (
            "step,time,x,y,heading\n0,0,1,1,0\n1,0,1,1,0\n",
            "line 3: `time`",
        ),
        ("step,time,x,y,heading\n0,0,1,oops,0\n", "line 2: `y`"),
    ] {
        let csv = dir.join("bad.csv");
        std::fs::write(&csv, text).expect("write");
        let o = verify(scene, &csv.display().to_string(), &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("bad.csv") && err.contains(says), "{err}");
    }
    let o = verify(scene, "no-such.csv", &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such.csv"));
}
