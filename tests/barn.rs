//! BARN: the worlds imported by `planner import barn` at test time (nothing converted from them
//! is kept in the repository), checked against an independent reading of the files, run, and
//! benchmarked; the malformed-SDF corpus. The 50 worlds of the data folder (`APF_DATA`, else
//! `../shared/barn/`) when it is there, else the three shipped in `tests/data/barn/`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use stack_tests::{fixtures, full_data, hybrid_reaches, planner, report, root, scratch, skipped};

/// The 50 BARN worlds of the data folder (CI has it beside the clone), if it is there.
fn full_barn() -> Option<PathBuf> {
    full_data("barn", "world_6.world")
}

/// The BARN folder the tests import: the full 50 worlds, or the three shipped fixtures.
fn barn_dir() -> PathBuf {
    full_barn().unwrap_or_else(|| fixtures().join("barn"))
}

/// Imports every world once per test process.
fn imported() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let out = scratch("barn-import");
        let o = planner(&[
            "import",
            "barn",
            &barn_dir().display().to_string(),
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

/// Cylinder centres read independently of the importer: every `unit_cylinder` model's first
/// `<pose>` in the file, by plain text scanning (the world's models and the saved state's
/// alike), deduplicated to the millimetre.
fn independent_cylinders(world: &Path) -> BTreeSet<(i64, i64)> {
    let text = std::fs::read_to_string(world).expect("read the world");
    let mut out = BTreeSet::new();
    for chunk in text.split("<model name='unit_cylinder").skip(1) {
        let Some(pose) = chunk.split("<pose").nth(1) else {
            continue;
        };
        let inner = pose.split('>').nth(1).unwrap_or("");
        let inner = inner.split('<').next().unwrap_or("");
        let v: Vec<f64> = inner
            .split_whitespace()
            .map(|s| s.parse().expect("a number"))
            .collect();
        out.insert((
            (v[0] * 1000.0).round() as i64,
            (v[1] * 1000.0).round() as i64,
        ));
    }
    out
}

/// The circle centres of an imported scenario, to the millimetre, and their radii.
fn imported_circles(file: &Path) -> (Vec<(i64, i64)>, Vec<f64>) {
    let text = std::fs::read_to_string(file).expect("read the scenario");
    let value: toml::Table = text.parse().expect("TOML");
    let mut centres = Vec::new();
    let mut radii = Vec::new();
    for o in value["obstacle"].as_array().expect("obstacles") {
        assert_eq!(o["shape"].as_str(), Some("circle"));
        let c = o["center"].as_array().expect("centre");
        let (x, y) = (c[0].as_float().expect("x"), c[1].as_float().expect("y"));
        centres.push(((x * 1000.0).round() as i64, (y * 1000.0).round() as i64));
        radii.push(o["radius"].as_float().expect("radius"));
    }
    (centres, radii)
}

#[test]
fn every_world_imports_and_three_match_an_independent_count() {
    let out = imported();
    let worlds: Vec<_> = std::fs::read_dir(barn_dir())
        .expect("barn folder")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".world"))
        .collect();
    let expected = if full_barn().is_some() {
        50
    } else {
        skipped(
            "barn::every_world_imports",
            "imported the 3 shipped BARN worlds, not the 50 of the data folder",
        );
        3
    };
    assert_eq!(worlds.len(), expected);
    for w in &worlds {
        let name = w.file_name().to_string_lossy().replace("world_", "barn-");
        let file = out.join(name.replace(".world", ".toml"));
        assert!(file.exists(), "{} was not imported", file.display());
    }
    for n in [0, 150, 294] {
        let expected = independent_cylinders(&barn_dir().join(format!("world_{n}.world")));
        let (centres, radii) = imported_circles(&out.join(format!("barn-{n}.toml")));
        let got: BTreeSet<(i64, i64)> = centres.iter().copied().collect();
        assert_eq!(got.len(), centres.len(), "world {n}: no duplicate left");
        assert_eq!(got, expected, "world {n}: the same cylinders");
        assert!(
            (180..=365).contains(&centres.len()),
            "world {n}: {}",
            centres.len()
        );
        assert!(radii.iter().all(|r| (r - 0.075).abs() < 1e-12));
    }
    let o = planner(&["check", &out.join("barn-0.toml").display().to_string()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_task_and_the_reference_path_are_the_challenges() {
    let text = std::fs::read_to_string(imported().join("barn-0.toml")).expect("read");
    let v: toml::Table = text.parse().expect("TOML");
    let robot = v["robot"].as_table().expect("robot");
    assert_eq!(robot["start"].as_array().map(|a| a.len()), Some(2));
    assert_eq!(robot["start"][0].as_float(), Some(-2.25));
    assert_eq!(robot["start"][1].as_float(), Some(3.0));
    assert_eq!(robot["goal"][1].as_float(), Some(13.0));
    assert_eq!(robot["goal_tolerance"].as_float(), Some(1.0));
    assert_eq!(robot["max_speed"].as_float(), Some(2.0));
    assert_eq!(v["sim"]["max_time"].as_float(), Some(100.0));
    assert_eq!(v["sensor"]["range"].as_float(), Some(2.5));
    let reference = v["barn"]["reference_path"]
        .as_str()
        .expect("reference path");
    assert!(reference.ends_with("path_0.npy"), "{reference}");
}

#[test]
fn the_bench_reports_the_barn_metric_beside_dwa() {
    let out = scratch("barn-bench");
    // Three worlds are enough to check the table (the shipped ones, present in either folder);
    // docs/results.md covers all 50.
    let suite = scratch("barn-suite");
    for n in [0, 150, 294] {
        std::fs::copy(
            imported().join(format!("barn-{n}.toml")),
            suite.join(format!("barn-{n}.toml")),
        )
        .expect("copy");
    }
    let o = planner(&[
        "bench",
        "--suite",
        &suite.display().to_string(),
        "--algorithms",
        "hybrid,astar",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("results.md")).expect("results.md");
    assert!(md.contains("## BARN (3 worlds)"), "{md}");
    assert!(
        md.contains("| DWA (the organisers' runs in Gazebo, 3 of these worlds"),
        "{md}"
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let at = header
        .iter()
        .position(|h| *h == "barn_metric")
        .expect("barn_metric");
    for line in csv.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let outcome = fields[5];
        let m: f64 = fields[fields.len() - header.len() + at]
            .parse()
            .expect("a metric");
        assert!((0.0..=0.5).contains(&m), "{line}");
        assert_eq!(m > 0.0, outcome == "reached", "{line}");
    }
}

#[test]
fn hybrid_on_ten_worlds() {
    let mut reached = 0;
    let mut outcomes = Vec::new();
    let worlds: Vec<u32> = if full_barn().is_some() {
        vec![0, 30, 60, 90, 120, 150, 180, 210, 240, 270]
    } else {
        skipped(
            "barn::hybrid_on_ten_worlds",
            "ran the hybrid on the 3 shipped BARN worlds, not on ten of the 50",
        );
        vec![0, 150, 294]
    };
    for &n in &worlds {
        let file = imported().join(format!("barn-{n}.toml"));
        let o = planner(&[
            "plan",
            "--scenario",
            &file.display().to_string(),
            "--algorithm",
            "hybrid",
            "--json",
        ]);
        let r = report(&o);
        let outcome = r["outcome"].as_str().unwrap_or("?").to_string();
        assert_ne!(outcome, "timeout", "world {n}: {r}");
        if outcome == "reached" {
            reached += 1;
            assert!(r["min_clearance"].as_f64() > Some(0.0), "world {n}: {r}");
        }
        outcomes.push(format!("{n}: {outcome} ({})", r["reason"]));
    }
    assert_eq!(
        reached,
        worlds.len(),
        "{reached} of {} reached:\n{}",
        worlds.len(),
        outcomes.join("\n")
    );
}

/// Fresh BARN-like worlds (cellular-automaton fields on BARN's lattice, a seed the README's
/// runs do not use): the hybrid reaches every one with no collision.
#[test]
fn hybrid_on_fresh_barn_like_worlds() {
    let dir = scratch("barn-like");
    let o = planner(&[
        "generate",
        "barn-like",
        "--out",
        &dir.display().to_string(),
        "--count",
        "6",
        "--seed",
        "23",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Deterministic: the same seed writes the same files.
    let again = scratch("barn-like-again");
    let o = planner(&[
        "generate",
        "barn-like",
        "--out",
        &again.display().to_string(),
        "--count",
        "6",
        "--seed",
        "23",
    ]);
    assert!(o.status.success());
    for i in 0..6 {
        let name = format!("barn-like-{i:03}.toml");
        let a = std::fs::read_to_string(dir.join(&name)).expect("generated");
        assert_eq!(
            a,
            std::fs::read_to_string(again.join(&name)).expect("again")
        );
        hybrid_reaches(&dir.join(&name));
    }
}

#[test]
fn malformed_worlds_are_exit_2_naming_the_element() {
    let corpus = root().join("tests/corpus/sdf");
    let cases = [
        ("not-xml.world", "not well-formed XML"),
        ("no-world.world", "no `<world>`"),
        (
            "negative-radius.world",
            "cylinder/radius: must be a number > 0",
        ),
        (
            "pose-five-numbers.world",
            "model[crate]/pose: must be six finite numbers",
        ),
        ("box-size-text.world", "box/size: must be three numbers > 0"),
        ("missing-radius.world", "cylinder/radius: is missing"),
        (
            "obstacle-on-start.world",
            "not a valid scenario with this task",
        ),
    ];
    let out = scratch("sdf-corpus");
    for (file, needle) in cases {
        let path = corpus.join(file);
        let target = out.join(format!("{file}.toml"));
        let o = planner(&[
            "import",
            "sdf",
            &path.display().to_string(),
            "--out",
            &target.display().to_string(),
            "--start",
            "0,0",
            "--goal",
            "5,5",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains(file) && err.contains(needle), "{file}: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
        assert!(!target.exists(), "{file}: nothing is written");
    }
    // Flags are checked too.
    let o = planner(&[
        "import",
        "sdf",
        &corpus.join("negative-radius.world").display().to_string(),
        "--out",
        &out.join("x.toml").display().to_string(),
        "--start",
        "0",
        "--goal",
        "5,5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("X,Y"));
}

/// The BARN worlds imported with `--robot jackal` and `flags` into a scratch folder `name`.
fn import_jackal(name: &str, flags: &[&str]) -> PathBuf {
    let out = scratch(name);
    let (dir, to) = (barn_dir().display().to_string(), out.display().to_string());
    let mut args = vec!["import", "barn", &dir, "--out", &to, "--robot", "jackal"];
    args.extend_from_slice(flags);
    let o = planner(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// `--robot jackal`: the challenge's robot (differential drive, its footprint and limits,
/// facing +y at 20 Hz); the hybrid drives it through the shipped worlds (and, with the data
/// folder, ten of the 50) with no collision.
#[test]
fn the_jackal_drives_the_barn_worlds_with_the_hybrid() {
    let out = import_jackal("barn-jackal", &[]);
    let text = std::fs::read_to_string(out.join("barn-0.toml")).expect("read");
    let v: toml::Table = text.parse().expect("TOML");
    let robot = v["robot"].as_table().expect("robot");
    assert_eq!(robot["drive"].as_str(), Some("differential"));
    assert_eq!(robot["heading"].as_float(), Some(1.57));
    assert_eq!(robot["max_turn_rate"].as_float(), Some(4.0));
    assert!(robot.get("radius").is_none());
    assert_eq!(
        robot["footprint"].as_array().map(|a| a.len()),
        Some(4),
        "{text}"
    );
    assert_eq!(v["sim"]["dt"].as_float(), Some(0.05));
    let worlds: Vec<u32> = if full_barn().is_some() {
        vec![0, 30, 60, 90, 120, 150, 180, 210, 240, 270]
    } else {
        vec![0, 150, 294]
    };
    for n in worlds {
        hybrid_reaches(&out.join(format!("barn-{n}.toml")));
    }
}

/// `dwa` as the challenge runs it (`launch/params/barn-dwa.toml`) on two shipped worlds
/// imported with the Jackal, a laser-like sensor (occlusion) and seeded noise, two seeds each:
/// the bench writes the calibration against the organisers' Gazebo runs of the same worlds.
#[test]
fn the_bench_calibrates_dwa_against_gazebo() {
    let all = import_jackal("barn-dwa-import", &["--occlusion", "--noise-std", "0.001"]);
    let text = std::fs::read_to_string(all.join("barn-150.toml")).expect("read");
    assert!(text.contains("noise_std = 0.001"), "{text}");
    assert!(text.contains("max_reverse_speed = 2"), "{text}");
    let suite = scratch("barn-dwa-suite");
    for n in [150, 294] {
        std::fs::copy(
            all.join(format!("barn-{n}.toml")),
            suite.join(format!("barn-{n}.toml")),
        )
        .expect("copy");
    }
    let out = scratch("barn-dwa-bench");
    let o = planner(&[
        "bench",
        "--suite",
        &suite.display().to_string(),
        "--algorithms",
        "dwa",
        "--params",
        "launch/params/barn-dwa.toml",
        "--seeds",
        "2",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("results.md")).expect("results.md");
    assert!(md.contains("## Calibration: `dwa` here against"), "{md}");
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).expect("json"))
            .expect("JSON");
    assert_eq!(cal["worlds"], 2, "{cal}");
    assert_eq!(cal["runs"], 4.0, "{cal}");
    assert_eq!(cal["gazebo_runs"], 20.0, "{cal}");
    // The organisers' runs of these two worlds: all 20 reached.
    assert_eq!(cal["gazebo_success"], 1.0, "{cal}");
    let ok = cal["success"].as_f64().expect("success");
    assert!((0.0..=1.0).contains(&ok), "{cal}");
    // Every run is an honest outcome, and never a collision of the padded-footprint check
    // with nothing in the way: here both worlds are reached in every run.
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    for line in csv.lines().skip(1) {
        assert!(line.contains(",reached,"), "{line}");
    }
}
