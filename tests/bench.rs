//! `planner bench`: the suite runner researchers compare planners with.

use stack_tests::{planner, scratch};

#[test]
fn bench_writes_deterministic_results_tables_and_figures() {
    let (a, b) = (scratch("bench-a"), scratch("bench-b"));
    for out in [&a, &b] {
        let o = planner(&[
            "bench",
            "--suite",
            "launch/scenarios/local-minima",
            "--algorithms",
            "apf,contour,hybrid",
            "--out",
            &out.display().to_string(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let csv = std::fs::read_to_string(a.join("results.csv")).expect("results.csv");
    assert_eq!(
        csv,
        std::fs::read_to_string(b.join("results.csv")).expect("again"),
        "same inputs, same CSV"
    );
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    for k in [
        "scenario",
        "algorithm",
        "seed",
        "outcome",
        "path_length",
        "energy_j",
        "iterations",
        "replans",
        "optimal_length",
        "length_ratio",
    ] {
        assert!(header.contains(&k), "{k} in {header:?}");
    }
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 7 * 3, "7 scenes x 3 algorithms");
    // Outcomes are data: T-APF fails and the run still exits 0; ratios are never below 1.
    assert!(
        rows.iter()
            .any(|r| r.contains(",apf,") && r.contains(",local_minimum,"))
    );
    assert_eq!(header.last(), Some(&"last_10s_displacement"));
    for r in &rows {
        // The ratio is the third column from the end (quoted reasons may hold commas, so
        // count from the end).
        if let Some(v) = r.rsplit(',').nth(2).filter(|v| !v.is_empty()) {
            assert!(v.parse::<f64>().expect("ratio") >= 1.0 - 1e-9, "{r}");
        }
    }
    let md = std::fs::read_to_string(a.join("results.md")).expect("results.md");
    assert!(md.contains("## local-minima (7 scenarios)"), "{md}");
    assert!(md.contains("| hybrid | 7 | 7 (100 %) | 0 |"), "{md}");
    let timings = std::fs::read_to_string(a.join("timings.csv")).expect("timings");
    assert_eq!(timings.lines().count(), 1 + 21);
    let svgs = std::fs::read_dir(a.join("svg")).expect("svg").count();
    assert_eq!(svgs, 7, "one figure per scenario");
    let one = std::fs::read_to_string(a.join("svg/u-trap.svg")).expect("figure");
    assert!(
        one.starts_with("<svg")
            && one.contains("contour: reached")
            && one.contains("apf: local_minimum")
    );
    // Axes in metres, and the true shortest path dashed.
    assert!(
        one.contains(">x (m)</text>") && one.contains(">y (m)</text>"),
        "axes"
    );
    assert!(one.contains(r#"stroke-dasharray="6 4""#), "the optimum");
    // A scene with movers draws their tracks.
    let o = planner(&[
        "bench",
        "--suite",
        "launch/scenarios/dynamic",
        "--algorithms",
        "hybrid",
        "--out",
        &b.display().to_string(),
    ]);
    assert!(o.status.success());
    let crossing = std::fs::read_to_string(b.join("svg/crossing.svg")).expect("figure");
    assert!(
        crossing.contains(r#"stroke-dasharray="1 3""#),
        "mover tracks"
    );
}

#[test]
fn bench_figures_only_for_failures_and_bad_flags() {
    let out = scratch("bench-failures");
    let o = planner(&[
        "bench",
        "--suite",
        "launch/scenarios/local-minima",
        "--algorithms",
        "hybrid",
        "--svg-only-failures",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        std::fs::read_dir(out.join("svg")).expect("svg").count(),
        0,
        "hybrid reaches all: no figure"
    );
    let o = planner(&[
        "bench",
        "--suite",
        "launch/scenarios/local-minima",
        "--seeds",
        "0",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds"));
    // More seeds where nothing would vary: refused, saying why.
    let o = planner(&[
        "bench",
        "--suite",
        "launch/scenarios/local-minima",
        "--seeds",
        "3",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("no scenario of launch/scenarios/local-minima has sensor noise")
    );
    let o = planner(&[
        "bench",
        "--suite",
        "no/such/dir",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// Seeds vary the sensor noise: a noisy scene runs once per seed, with different results, a
/// noise-free one once.
#[test]
fn seeds_are_different_runs_of_the_noisy_scenes_only() {
    let suite = scratch("bench-seeds-suite");
    let root = stack_tests::root();
    let u = std::fs::read_to_string(root.join("launch/scenarios/local-minima/u-trap.toml"))
        .expect("u-trap");
    std::fs::write(
        suite.join("quiet.toml"),
        u.replace("name = \"u-trap\"", "name = \"quiet\""),
    )
    .expect("write");
    // A [sensor] table after the obstacles: noise on the reported positions.
    let noisy = format!(
        "{}\n[sensor]\nnoise_std = 0.05\n",
        u.replace("name = \"u-trap\"", "name = \"noisy\"")
    );
    std::fs::write(suite.join("noisy.toml"), noisy).expect("write");
    let out = scratch("bench-seeds");
    let o = planner(&[
        "bench",
        "--suite",
        &suite.display().to_string(),
        "--algorithms",
        "im-apf",
        "--seeds",
        "3",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let noisy: Vec<&Vec<&str>> = rows.iter().filter(|r| r[2] == "noisy").collect();
    let quiet: Vec<&Vec<&str>> = rows.iter().filter(|r| r[2] == "quiet").collect();
    assert_eq!((noisy.len(), quiet.len()), (3, 1), "{csv}");
    let seeds: std::collections::BTreeSet<&str> = noisy.iter().map(|r| r[4]).collect();
    assert_eq!(seeds.len(), 3, "three different seeds: {csv}");
    let lengths: std::collections::BTreeSet<&str> = noisy.iter().map(|r| r[7]).collect();
    assert!(lengths.len() > 1, "the noise changes the runs: {csv}");
}
