//! Global planning: the exact A* against the MovingAI benchmark, the A*-based planners on the
//! shipped suites, moving obstacles, and the Table 2 experiment.

use stack_tests::{planner, report, root, scratch};

const MAPS: [&str; 3] = [
    "dao/arena2.map",
    "room/8room_000.map",
    "random/random512-10-0.map",
];

#[test]
fn movingai_reproduces_every_optimal_length_of_the_shipped_maps() {
    for m in MAPS {
        let map = format!("launch/movingai/{m}");
        let scen = format!("{map}.scen");
        let out = planner(&["movingai", "--map", &map, "--scen", &scen, "--json"]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{m}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r = report(&out);
        let keys: Vec<&String> = r.as_object().expect("object").keys().collect();
        assert_eq!(
            keys,
            [
                "max_abs_error",
                "mean_us",
                "mismatches",
                "preprocess_ms",
                "problems"
            ],
            "{m}"
        );
        assert_eq!(r["mismatches"], 0, "{m}: {r}");
        assert!(r["problems"].as_u64() >= Some(900), "{m}: {r}");
        assert!(r["max_abs_error"].as_f64() < Some(1e-4), "{m}: {r}");
        assert!(r["mean_us"].as_f64() > Some(0.0), "{m}: {r}");
    }
}

#[test]
fn movingai_exits_1_on_a_mismatch_and_2_on_a_bad_file() {
    let dir = scratch("movingai-bad");
    let map = root().join("launch/movingai/dao/arena2.map");
    let text = std::fs::read_to_string(format!("{}.scen", map.display())).expect("scen");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    // Line 3 (a problem) claims a length 1 m shorter than the truth.
    let mut f: Vec<String> = lines[2].split('\t').map(str::to_string).collect();
    let wrong = f[8].parse::<f64>().expect("length") - 1.0;
    f[8] = format!("{wrong:.8}");
    lines[2] = f.join("\t");
    let bad = dir.join("wrong.map.scen");
    std::fs::write(&bad, lines.join("\n")).expect("write");
    let out = planner(&[
        "movingai",
        "--map",
        &map.display().to_string(),
        "--scen",
        &bad.display().to_string(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1), "a mismatch exits 1");
    assert_eq!(report(&out)["mismatches"], 1);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mismatch: problem 2 expects"), "{err}");

    // A .scen naming another map is bad input: exit 2, the file and line named.
    let other = dir.join("other.map.scen");
    std::fs::write(&other, text.replace("arena2.map", "arena3.map")).expect("write");
    let out = planner(&[
        "movingai",
        "--map",
        &map.display().to_string(),
        "--scen",
        &other.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("other.map.scen:2") && err.contains("names map `arena3.map`"),
        "{err}"
    );
    // The malformed maps of the corpus: exit 2, the map named, no panic.
    for entry in std::fs::read_dir(root().join("tests/corpus/maps")).expect("map corpus") {
        let bad_map = entry.expect("entry").path();
        let out = planner(&[
            "movingai",
            "--map",
            &bad_map.display().to_string(),
            "--scen",
            &other.display().to_string(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {err}", bad_map.display());
        assert!(
            err.contains(&bad_map.display().to_string()) && !err.contains("panicked"),
            "{err}"
        );
    }
    // A missing map: exit 2.
    let out = planner(&[
        "movingai",
        "--map",
        "no/such.map",
        "--scen",
        &other.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such.map"));
}

fn plan(path: &str, algorithm: &str, extra: &[&str]) -> (Option<i32>, serde_json::Value) {
    let mut args = vec![
        "plan",
        "--scenario",
        path,
        "--algorithm",
        algorithm,
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = planner(&args);
    (out.status.code(), report(&out))
}

/// The true shortest length to the goal region (`planner optimal` minus the tolerance).
fn optimal(path: &str) -> f64 {
    let s = planner::world::Scenario::load(&root().join(path)).expect("scenario");
    s.optimal_bound().expect("reachable")
}

#[test]
fn every_global_planner_reports_the_same_keys() {
    let (_, reference) = plan(
        "launch/scenarios/local-minima/fig1-collinear.toml",
        "apf",
        &[],
    );
    let keys = |v: &serde_json::Value| -> Vec<String> {
        v.as_object().expect("object").keys().cloned().collect()
    };
    for a in ["astar", "fusion", "fusion-dd", "fusion-lookahead", "hybrid"] {
        let (_, r) = plan("launch/scenarios/local-minima/fig1-collinear.toml", a, &[]);
        assert_eq!(keys(&r), keys(&reference), "{a}");
        assert_eq!(r["algorithm"], a);
    }
}

#[test]
fn the_hybrid_reaches_every_shipped_scene_near_the_true_shortest_path() {
    let mut scenes = Vec::new();
    for suite in ["local-minima", "movingai", "dynamic"] {
        let dir = root().join("launch/scenarios").join(suite);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("suite")
            .map(|e| e.expect("entry").path())
            .collect();
        files.sort();
        scenes.extend(files.into_iter().map(|f| (suite, f)));
    }
    assert!(scenes.len() >= 15, "{scenes:?}");
    for (suite, file) in scenes {
        let rel = file
            .strip_prefix(root())
            .expect("inside")
            .display()
            .to_string();
        let (code, r) = plan(&rel, "hybrid", &[]);
        assert_eq!(
            (code, r["outcome"].as_str()),
            (Some(0), Some("reached")),
            "{rel}: {r}"
        );
        assert!(r["min_clearance"].as_f64() > Some(0.0), "{rel}: {r}");
        let ratio = r["path_length"].as_f64().expect("length") / optimal(&rel);
        // Never shorter than physically possible; within 5 % on static scenes.
        assert!(
            ratio >= 1.0 - 1e-6,
            "{rel}: ratio {ratio} below the optimum"
        );
        if suite != "dynamic" {
            assert!(ratio <= 1.05, "{rel}: ratio {ratio}");
        }
    }
}

#[test]
fn deviation_and_blocked_paths_make_fusion_dd_replan() {
    // The wall beyond the sensor's range is seen late: blocked path, replan, reached.
    let (code, r) = plan(
        "launch/scenarios/dynamic/hidden-wall.toml",
        "fusion-dd",
        &[],
    );
    assert_eq!(code, Some(0), "{r}");
    assert!(r["replans"].as_u64() >= Some(1), "{r}");
    // Ju et al.'s fusion as published (no escape) plans once and is trapped by the same
    // wall; with `fusion_escape` (the default) it re-runs the fused algorithm where it is
    // stuck, since no point of its old plan is in sight, and reaches.
    let (code, r) = plan(
        "launch/scenarios/dynamic/hidden-wall.toml",
        "fusion",
        &["--set", "fusion_escape=false"],
    );
    assert_eq!((code, r["replans"].as_u64()), (Some(1), Some(0)), "{r}");
    assert_eq!(r["outcome"], "local_minimum");
    let (code, r) = plan("launch/scenarios/dynamic/hidden-wall.toml", "fusion", &[]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(0), Some("reached")),
        "{r}"
    );
    assert_eq!(r["replans"].as_u64(), Some(1), "{r}");
    // A head-on mover pushes the robot off its path: eq. 11 replans.
    let (code, r) = plan("launch/scenarios/dynamic/head-on.toml", "fusion-dd", &[]);
    assert_eq!(code, Some(0), "{r}");
    assert!(r["replans"].as_u64() >= Some(2), "{r}");
}

#[test]
fn a_planner_that_ignores_movers_reports_its_collision() {
    // The A* baseline follows its path blindly: the crossing disc hits it, and it says so.
    let (code, r) = plan("launch/scenarios/dynamic/crossing.toml", "astar", &[]);
    assert_eq!(code, Some(1));
    assert_eq!(r["outcome"], "collision", "{r}");
    assert!(r["min_clearance"].as_f64() <= Some(0.0));
    // Without movers the same baseline reaches the goal on its key points.
    let (code, r) = plan("launch/scenarios/local-minima/u-trap.toml", "astar", &[]);
    assert_eq!(
        (code, r["outcome"].as_str()),
        (Some(0), Some("reached")),
        "{r}"
    );
}

#[test]
fn the_grid15_suite_is_what_its_generator_writes() {
    let dir = scratch("grid15");
    let out = planner(&[
        "generate",
        "grid15",
        "--out",
        &dir.display().to_string(),
        "--count",
        "100",
        "--seed",
        "1",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for i in 0..100 {
        let name = format!("grid15-{i:03}.toml");
        let shipped = std::fs::read_to_string(root().join("launch/scenarios/grid15").join(&name))
            .expect("shipped");
        let fresh = std::fs::read_to_string(dir.join(&name)).expect("generated");
        assert_eq!(shipped, fresh, "{name} differs from the generator's output");
    }
    let out = planner(&["generate", "grid16", "--out", &dir.display().to_string()]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn the_table2_experiment_runs_from_one_command() {
    let out = planner(&[
        "compare",
        "--suite",
        "launch/scenarios/grid15",
        "--algorithms",
        "astar,apf,fusion,fusion-lookahead,fusion-dd,hybrid",
        "--params",
        "launch/params/grid15.toml",
        "--summary",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = text.lines().skip(2).collect();
    assert_eq!(rows.len(), 6, "{text}");
    let hybrid = rows
        .iter()
        .find(|r| r.starts_with("| hybrid |"))
        .expect("hybrid row");
    assert!(hybrid.contains("| 100 | 100 (100 %) | 0 |"), "{hybrid}");
    // Ratios to the optimum are at least 1 for every algorithm that reached the goal.
    for row in &rows {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        if let Ok(ratio) = cells[6].parse::<f64>() {
            assert!(ratio >= 1.0, "{row}");
        }
    }
}
