//! The failure classes beyond the survey's own suites (issue 12): goals near obstacles, a
//! fast robot among thin walls, the deviation of Fig. 8, fast movers (section 4.3), and no run
//! that stands still until `max_time`.

use std::collections::HashMap;

use stack_tests::{planner, scratch};

/// One row of `results.csv`, by column name (quoted fields may hold commas).
fn rows(csv: &str) -> Vec<HashMap<String, String>> {
    let split = |line: &str| {
        let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
        let mut chars = line.chars().peekable();
        while let Some(c) = chars.next() {
            match c {
                '"' if quoted && chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                '"' => quoted = !quoted,
                ',' if !quoted => fields.push(std::mem::take(&mut field)),
                c => field.push(c),
            }
        }
        fields.push(field);
        fields
    };
    let mut lines = csv.lines();
    let header = split(lines.next().expect("a header"));
    lines
        .map(|l| {
            let f = split(l);
            assert_eq!(f.len(), header.len(), "{l}");
            header.iter().cloned().zip(f).collect()
        })
        .collect()
}

fn bench(suite: &str, extra: &[&str], name: &str) -> Vec<HashMap<String, String>> {
    let out = scratch(name);
    let out_s = out.display().to_string();
    let mut args = vec!["bench", "--suite", suite, "--out", &out_s];
    args.extend_from_slice(extra);
    let o = planner(&args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    rows(&std::fs::read_to_string(out.join("results.csv")).expect("results.csv"))
}

/// Every row of a bench reached its goal.
fn all_reached(rows: &[HashMap<String, String>]) {
    for r in rows {
        assert_eq!(
            r["outcome"], "reached",
            "{} {}: {}",
            r["scenario"], r["algorithm"], r["reason"]
        );
    }
}

/// `planner generate SUITE --out DIR --count N --seed S`, which must succeed.
fn generate(suite: &str, dir: &std::path::Path, count: u32, seed: u64) {
    generate_with(suite, dir, count, seed, &[]);
}

/// [`generate`] with `extra` flags.
fn generate_with(suite: &str, dir: &std::path::Path, count: u32, seed: u64, extra: &[&str]) {
    let (out, count, seed) = (
        dir.display().to_string(),
        count.to_string(),
        seed.to_string(),
    );
    let mut args = vec![
        "generate", suite, "--out", &out, "--count", &count, "--seed", &seed,
    ];
    args.extend_from_slice(extra);
    let o = planner(&args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "generate {suite}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn count(rows: &[HashMap<String, String>], suite: &str, algorithm: &str, outcome: &str) -> usize {
    rows.iter()
        .filter(|r| r["suite"] == suite && r["algorithm"] == algorithm && r["outcome"] == outcome)
        .count()
}

#[test]
fn every_shipped_suite_with_every_algorithm_ends_honestly() {
    let rows = bench("launch/scenarios", &[], "classes-all");
    assert!(rows.len() > 2000, "{} runs", rows.len());
    // No silent stall: a run that times out was still moving in its last 10 s.
    for r in &rows {
        if r["outcome"] == "timeout" {
            let moved: f64 = r["last_10s_displacement"].parse().expect("a number");
            assert!(
                moved >= 0.1,
                "{} {}: timed out having moved {moved:.3} m in its last 10 s",
                r["file"],
                r["algorithm"]
            );
        }
    }
    for suite in ["near-goal", "fast-thin", "deviation", "movers"] {
        let n = rows
            .iter()
            .filter(|r| r["suite"] == suite && r["algorithm"] == "hybrid")
            .count();
        assert!(n >= 20, "{suite}: {n} instances");
        assert_eq!(
            count(&rows, suite, "hybrid", "reached"),
            n,
            "{suite}: hybrid"
        );
    }
    // The step guard: no algorithm but the blind A* baseline runs into a thin wall.
    for r in rows
        .iter()
        .filter(|r| r["suite"] == "fast-thin" && r["algorithm"] != "astar")
    {
        assert_ne!(
            r["outcome"], "collision",
            "{} {}",
            r["file"], r["algorithm"]
        );
    }
    // Section 4.3 among fast movers: no local planner (with the predicted speed cap) and not
    // the hybrid is hit.
    for r in rows.iter().filter(|r| {
        r["suite"] == "movers"
            && ["apf", "b-apf", "im-apf", "li-vtp", "contour", "hybrid"]
                .contains(&r["algorithm"].as_str())
    }) {
        assert_ne!(
            r["outcome"], "collision",
            "{} {}",
            r["file"], r["algorithm"]
        );
    }
    // T-APF at goals near obstacles: caught as a local minimum, never a timeout.
    let apf: Vec<_> = rows
        .iter()
        .filter(|r| r["suite"] == "near-goal" && r["algorithm"] == "apf")
        .collect();
    assert!(
        apf.iter().all(|r| r["outcome"] == "local_minimum"),
        "{apf:?}"
    );
    // Issue 12's acceptance: every improved planner reaches at least 97 % of each class
    // suite (goals within rho0 of obstacles with Ge and Cui's remedy, fast robots among thin
    // walls, Fig. 8's deviation, clutter).
    for suite in ["near-goal", "fast-thin", "deviation", "clutter"] {
        for a in [
            "b-apf",
            "im-apf",
            "li-vtp",
            "contour",
            "fusion",
            "fusion-dd",
            "hybrid",
        ] {
            let n = rows
                .iter()
                .filter(|r| r["suite"] == suite && r["algorithm"] == a)
                .count();
            assert!(n >= 20, "{suite}: {n} instances");
            let reached = count(&rows, suite, a, "reached");
            let floor = (97 * n).div_ceil(100);
            assert!(reached >= floor, "{a}: {reached} of {n} {suite} scenes");
        }
    }
}

#[test]
fn eq11_alone_makes_fusion_dd_reach_more_deviation_scenes_than_fusion() {
    // Ju et al.'s fusion as the survey has it: no waypoint escape (with it, `fusion` finds
    // its way back to the plan by itself, 29 of 30), and no slowing beside the bar on the
    // predicted clearance (with it the push is too soft to matter: 9 and 9).
    let rows = bench(
        "launch/scenarios/deviation",
        &[
            "--algorithms",
            "fusion,fusion-dd",
            "--set",
            "replan_blocked=false",
            "--set",
            "fusion_escape=false",
            "--set",
            "followers_predict_movers=false",
        ],
        "classes-deviation",
    );
    let plain = count(&rows, "deviation", "fusion", "reached");
    let dd = count(&rows, "deviation", "fusion-dd", "reached");
    // Measured: 12 against 6.
    assert!(dd >= plain + 3, "fusion-dd {dd} vs fusion {plain}");
    // The replans are deviation replans (eq. 11), not blocked-path ones (nor the stuck
    // replans of `fusion_escape`, switched off here to see eq. 11 alone).
    let o = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/deviation/deviation-000.toml",
        "--algorithm",
        "fusion-dd",
        "--set",
        "replan_blocked=false",
        "--set",
        "fusion_escape=false",
        "--events",
    ]);
    let events = String::from_utf8_lossy(&o.stderr);
    let reasons: Vec<&str> = events
        .lines()
        .filter(|l| l.contains("\"event\":\"replanned\""))
        .map(|l| {
            let at = l.find("\"reason\":{\"reason\":\"").expect("a reason") + 20;
            let rest = &l[at..];
            &rest[..rest.find('"').expect("closing quote")]
        })
        .collect();
    assert_eq!(reasons.first(), Some(&"start"), "{events}");
    assert!(reasons.contains(&"deviation"), "{reasons:?}");
    assert!(
        reasons.iter().all(|r| *r == "start" || *r == "deviation"),
        "{reasons:?}"
    );
}

#[test]
fn the_class_generators_are_deterministic() {
    for suite in ["near-goal", "fast-thin", "deviation", "movers"] {
        let (a, b) = (
            scratch(&format!("gen-{suite}-a")),
            scratch(&format!("gen-{suite}-b")),
        );
        for out in [&a, &b] {
            let o = planner(&[
                "generate",
                suite,
                "--out",
                &out.display().to_string(),
                "--count",
                "3",
                "--seed",
                "1",
            ]);
            assert_eq!(o.status.code(), Some(0), "{suite}");
        }
        for i in 0..3 {
            let f = format!("{suite}-{i:03}.toml");
            let x = std::fs::read_to_string(a.join(&f)).expect("written");
            assert_eq!(x, std::fs::read_to_string(b.join(&f)).expect("again"));
            // The shipped suite is the seed-1 set of the generator.
            let shipped = std::fs::read_to_string(
                stack_tests::root().join(format!("launch/scenarios/{suite}/{f}")),
            )
            .expect("shipped");
            assert_eq!(x, shipped, "{suite} {f}: regenerate with planner generate");
        }
    }
}

fn mean(rows: &[HashMap<String, String>], column: &str) -> f64 {
    rows.iter()
        .map(|r| r[column].parse::<f64>().expect("a number"))
        .sum::<f64>()
        / rows.len().max(1) as f64
}

#[test]
fn section_4_3_slows_the_local_planners_near_movers_and_keeps_more_margin() {
    let local = ["--algorithms", "apf,b-apf,im-apf,li-vtp,contour"];
    let on = bench("launch/scenarios/movers", &local, "movers-cap-on");
    let off = bench(
        "launch/scenarios/movers",
        &[&local[..], &["--set", "slow_min=1"]].concat(),
        "movers-cap-off",
    );
    assert_eq!(on.len(), 150);
    for r in on.iter().chain(&off) {
        assert_ne!(
            r["outcome"], "collision",
            "{} {}",
            r["file"], r["algorithm"]
        );
    }
    // The cap slows the robot (longer runs) where slowing gains clearance (more of it).
    let (c_on, c_off) = (mean(&on, "min_clearance"), mean(&off, "min_clearance"));
    let (t_on, t_off) = (mean(&on, "sim_time"), mean(&off, "sim_time"));
    assert!(
        c_on > c_off + 0.03,
        "mean least clearance {c_on:.3} with the cap, {c_off:.3} without"
    );
    assert!(
        t_on > t_off,
        "mean time {t_on:.1} s with the cap, {t_off:.1} s without"
    );
}

#[test]
fn followers_predict_movers_keeps_the_fusions_farther_from_movers() {
    let fusions = ["--algorithms", "fusion,fusion-dd"];
    let present = bench(
        "launch/scenarios/movers",
        &[&fusions[..], &["--set", "followers_predict_movers=false"]].concat(),
        "movers-followers-present",
    );
    // The default predicts.
    let predicted = bench(
        "launch/scenarios/movers",
        &fusions,
        "movers-followers-predicted",
    );
    // The shield near movers keeps both clear of them (before it, 15 collisions of 60 runs
    // with the clearance now); the prediction keeps more margin. Measured on the shipped
    // seed-1 set: a mean least clearance of 0.49 m against 0.30 m.
    for r in present.iter().chain(&predicted) {
        assert_ne!(
            r["outcome"], "collision",
            "{} {}",
            r["file"], r["algorithm"]
        );
    }
    let (p, n) = (
        mean(&predicted, "min_clearance"),
        mean(&present, "min_clearance"),
    );
    assert!(
        p > n + 0.1,
        "mean least clearance {p:.3} predicted, {n:.3} with the clearance now"
    );
}

#[test]
fn the_fusion_escape_takes_the_fusions_out_of_field_minima() {
    let fusions = ["--algorithms", "fusion,fusion-dd"];
    let with = bench("launch/scenarios/grid15", &fusions, "grid15-fusion-escape");
    let without = bench(
        "launch/scenarios/grid15",
        &[&fusions[..], &["--set", "fusion_escape=false"]].concat(),
        "grid15-no-fusion-escape",
    );
    // Measured on the shipped 100 (defaults, whose rho0 makes the one-cell corridors field
    // minima): 100 each with the escape, 86 each without.
    for algorithm in ["fusion", "fusion-dd"] {
        let (a, b) = (
            count(&with, "grid15", algorithm, "reached"),
            count(&without, "grid15", algorithm, "reached"),
        );
        assert!(
            a >= 95 && a >= b + 8,
            "{algorithm}: {a} with the escape, {b} without"
        );
    }
    // Without it a minimum ends the run as the survey's fusion does; with it, the run shows
    // the waypoint taken as a virtual target.
    assert!(
        without
            .iter()
            .filter(|r| r["outcome"] == "local_minimum")
            .all(|r| r["reason"].contains("has no escape"))
    );
    let o = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/grid15/grid15-001.toml",
        "--algorithm",
        "fusion-dd",
        "--events",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let events = String::from_utf8_lossy(&o.stderr);
    assert!(
        events
            .lines()
            .any(|l| l.contains("virtual-target-placed") && l.contains("in straight sight")),
        "{events}"
    );
}

#[test]
fn the_hybrid_keeps_clear_of_the_pushing_bar_on_a_fresh_deviation_set() {
    // Seed 303's deviation set: before the shield swept each step relative to each mover, the
    // bar grazed the hybrid by 3 mm in two of its 30 runs.
    let dir = scratch("deviation-303");
    generate("deviation", &dir, 30, 303);
    let rows = bench(
        &dir.display().to_string(),
        &["--algorithms", "hybrid"],
        "deviation-303-bench",
    );
    assert_eq!(rows.len(), 30);
    assert!(
        rows.iter().all(|r| r["outcome"] == "reached"),
        "{:?}",
        rows.iter()
            .filter(|r| r["outcome"] != "reached")
            .map(|r| (&r["scenario"], &r["outcome"], &r["reason"]))
            .collect::<Vec<_>>()
    );
}

#[test]
fn tight_goals_end_honestly_and_every_improved_planner_gets_in() {
    // 12 tight-goal scenes of seed 5 (goals with 0.01-0.10 m to spare): T-APF ends each as
    // `local_minimum` (never `timeout`), nothing collides, and every improved planner
    // reaches all 12 (contour 11 before it took the approach at such goals; the
    // virtual-target planners 6 of 12 before the corridor kept the goal's own clearance and
    // the approach targets, the fusions fewer before their plans entered such goals from in
    // front).
    let dir = scratch("tight-goal-5");
    generate("tight-goal", &dir, 12, 5);
    let rows = bench(
        &dir.display().to_string(),
        &[
            "--algorithms",
            "apf,b-apf,im-apf,li-vtp,contour,fusion,fusion-dd,hybrid",
        ],
        "tight-goal-5-bench",
    );
    let suite = rows[0]["suite"].clone();
    assert_eq!(count(&rows, &suite, "apf", "local_minimum"), 12);
    assert!(rows.iter().all(|r| r["outcome"] != "collision"));
    for a in [
        "b-apf",
        "im-apf",
        "li-vtp",
        "contour",
        "fusion",
        "fusion-dd",
        "hybrid",
    ] {
        let reached = count(&rows, &suite, a, "reached");
        assert_eq!(reached, 12, "{a}: {reached} of 12");
    }
}

#[test]
fn goals_in_roomy_niches_of_a_fresh_near_goal_seed_are_reached() {
    // 20 near-goal scenes of seed 77, not the shipped seed: its niches leave the goal
    // 0.16-0.4 m, more than `risk_margin`, and B-APF's targets circled three of them until
    // the timeout, IM-APF's chained boundary targets one (17 and 19 of 20), before the virtual-target planners took the approach at any goal within `rho0` of an
    // obstacle. Every local escape planner reaches all 20, with no collision.
    let dir = scratch("near-goal-77");
    generate("near-goal", &dir, 20, 77);
    let rows = bench(
        &dir.display().to_string(),
        &["--algorithms", "b-apf,im-apf,li-vtp,contour"],
        "near-goal-77-bench",
    );
    let suite = rows[0]["suite"].clone();
    for a in ["b-apf", "im-apf", "li-vtp", "contour"] {
        let reached = count(&rows, &suite, a, "reached");
        assert_eq!(
            reached,
            20,
            "{a}: {reached} of 20: {:?}",
            rows.iter()
                .filter(|r| r["algorithm"] == a && r["outcome"] != "reached")
                .map(|r| (&r["scenario"], &r["outcome"], &r["reason"]))
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn indoor_buildings_are_reached_through_their_doorways_and_never_called_unreachable() {
    // Six generated buildings (ROS maps at 0.05 and 0.1 m, doorways from 0.6 m, robots of
    // six sizes): the A*-based planners plan on the maps' cells with the costmap; none says
    // `unreachable` of these reachable tasks (the generator proves each for the robot's
    // covering disc), nothing collides, the hybrid and fusion-dd reach all six.
    let dir = scratch("indoor-2");
    generate("indoor", &dir, 6, 2);
    for i in 0..6 {
        for ext in ["toml", "yaml", "pgm"] {
            assert!(dir.join(format!("indoor-{i:03}.{ext}")).is_file());
        }
    }
    let rows = bench(
        &dir.display().to_string(),
        &["--algorithms", "astar,fusion,fusion-dd,hybrid"],
        "indoor-2-bench",
    );
    assert_eq!(rows.len(), 24);
    assert!(
        rows.iter()
            .all(|r| r["outcome"] != "collision" && r["outcome"] != "unreachable"),
        "{:?}",
        rows.iter()
            .map(|r| (&r["algorithm"], &r["scenario"], &r["outcome"]))
            .collect::<Vec<_>>()
    );
    let suite = rows[0]["suite"].clone();
    assert_eq!(count(&rows, &suite, "hybrid", "reached"), 6);
    assert_eq!(count(&rows, &suite, "fusion-dd", "reached"), 6);
}

#[test]
fn a_stale_map_drawn_on_nav2_s_sandbox_is_reached_by_the_hybrid_and_fusion_dd() {
    // `planner generate stale-map --from`: two instances on the TurtleBot3 sandbox (Nav2's
    // map, shipped), things the map lacks across the way, the laser; the hybrid and
    // fusion-dd reach both with no collision against the truth.
    let dir = scratch("stale-map-from-sandbox");
    let sandbox = ["--from", "tests/data/ros-maps/tb3_sandbox.yaml"];
    generate_with("stale-map", &dir, 2, 1, &sandbox);
    let rows = bench(
        &dir.display().to_string(),
        &["--algorithms", "fusion-dd,hybrid"],
        "stale-map-from-sandbox-bench",
    );
    assert_eq!(rows.len(), 4);
    all_reached(&rows);
}

#[test]
fn out_of_date_maps_are_reached_by_the_hybrid_and_fusion_dd() {
    // Three `stale-map` buildings of seed 5 (furniture and closed doors the known map lacks,
    // seen only by the laser): the hybrid and fusion-dd reach all three with no collision
    // against the true building. In the third, fusion-dd's straight lines to plan points led
    // back into the same minimum in front of furniture until `max_escapes`; a second minimum
    // at one place now escapes along the plan itself.
    let dir = scratch("stale-map-5");
    generate("stale-map", &dir, 3, 5);
    let rows = bench(
        &dir.display().to_string(),
        &["--algorithms", "fusion-dd,hybrid"],
        "stale-map-5-bench",
    );
    assert_eq!(rows.len(), 6);
    all_reached(&rows);
}
