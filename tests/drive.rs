//! Differential drive through the real binary: the shipped local-minimum scenes with the
//! Jackal's footprint and limits, every planner driving it through the tracking law, each
//! trajectory held to the unicycle independently (every row to the next by the closed-form
//! arc of its own heading and twist), and the stack: a lockstep run over the bus equal to
//! `planner plan`.

use stack_tests::{
    hybrid_reaches, jackal_version, plan_json, planner, report, scratch, start_stack,
};

/// The closed-form unicycle: the pose after `t` from (x, y, heading) at twist (v, omega).
fn arc(x: f64, y: f64, h: f64, v: f64, w: f64, t: f64) -> (f64, f64, f64) {
    if w.abs() < 1e-9 {
        return (x + v * t * h.cos(), y + v * t * h.sin(), h + w * t);
    }
    let e = h + w * t;
    (
        x + v / w * (e.sin() - h.sin()),
        y + v / w * (h.cos() - e.cos()),
        e,
    )
}

#[test]
fn every_planner_drives_the_jackal_through_the_local_minimum_scenes() {
    let dir = scratch("drive-jackal");
    let mut table = Vec::new();
    for scene in [
        "launch/scenarios/local-minima/u-trap.toml",
        "launch/scenarios/local-minima/fig1-collinear.toml",
        "launch/scenarios/local-minima/fig4-pocket.toml",
    ] {
        let file = jackal_version(scene, &dir);
        let f = file.display().to_string();
        for algorithm in [
            "apf",
            "b-apf",
            "im-apf",
            "li-vtp",
            "contour",
            "fusion",
            "fusion-dd",
            "hybrid",
            "dwa",
        ] {
            // The peer, once: it plans with navfn at every step (a few seconds per scene here).
            if algorithm == "dwa" && !scene.ends_with("u-trap.toml") {
                continue;
            }
            let csv = dir.join(format!("{algorithm}.csv"));
            let out = planner(&[
                "plan",
                "--scenario",
                &f,
                "--algorithm",
                algorithm,
                "--json",
                "--trajectory",
                &csv.display().to_string(),
            ]);
            let r = report(&out);
            let outcome = r["outcome"].as_str().unwrap_or_default().to_string();
            table.push(format!("{scene} {algorithm}: {outcome} ({})", r["reason"]));
            // An honest end, and never into an obstacle: the footprint swept along each arc.
            assert_ne!(outcome, "collision", "{scene} {algorithm}: {r}");
            assert_eq!(
                out.status.code(),
                Some(if outcome == "reached" { 0 } else { 1 }),
                "{r}"
            );
            if algorithm == "hybrid" || algorithm == "dwa" {
                assert_eq!(outcome, "reached", "{scene}: {r}");
            }
            // The trajectory is the unicycle's: each row reaches the next by its own arc, the
            // twist within the limits and no reversing.
            let text = std::fs::read_to_string(&csv).expect("trajectory");
            let mut lines = text.lines();
            assert_eq!(
                lines.next(),
                Some("step,time,x,y,vx,vy,mode,heading,v,omega")
            );
            let rows: Vec<Vec<String>> = lines
                .map(|l| l.split(',').map(str::to_string).collect())
                .collect();
            let num = |row: &[String], i: usize| row[i].parse::<f64>().expect("a number");
            for pair in rows.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let (v, w) = (num(a, 8), num(a, 9));
                assert!((-1e-12..=2.0 + 1e-12).contains(&v), "{a:?}");
                assert!(w.abs() <= 4.0 + 1e-12, "{a:?}");
                let (x, y, h) = arc(num(a, 2), num(a, 3), num(a, 7), v, w, 0.05);
                let ended_early = b[6] == "end";
                if !ended_early {
                    assert!(
                        (x - num(b, 2)).abs() < 1e-9 && (y - num(b, 3)).abs() < 1e-9,
                        "{scene} {algorithm}: {a:?} -> {b:?}"
                    );
                    assert!((h - num(b, 7)).abs() < 1e-9, "{a:?} -> {b:?}");
                }
                // The velocity columns are the forward speed along the heading.
                let (vx, vy) = (num(a, 4), num(a, 5));
                let hh = num(a, 7);
                assert!((vx - v * hh.cos()).abs() < 1e-9 && (vy - v * hh.sin()).abs() < 1e-9);
            }
        }
    }
    println!("{}", table.join("\n"));
}

/// A lockstep stack run of a differential robot (twists on the bus, the pose carrying the
/// heading and the twist, `sensor-sim` applying the limits) equals `planner plan` bit for bit,
/// for a field planner, the hybrid and `dwa`.
#[test]
fn a_differential_lockstep_stack_equals_planner_plan_bit_for_bit() {
    use launch::StackOptions;
    use planner::Algorithm;
    let dir = scratch("drive-stack");
    for (scene, algorithm) in [
        (
            "launch/scenarios/local-minima/u-trap.toml",
            Algorithm::Contour,
        ),
        ("launch/scenarios/dynamic/crossing.toml", Algorithm::Hybrid),
        // The peer over the bus too: its own twists, its plan recorded.
        ("launch/scenarios/local-minima/u-trap.toml", Algorithm::Dwa),
    ] {
        let file = jackal_version(scene, &dir);
        let run = dir.join(format!("run-{}", algorithm.name()));
        let mut stack = start_stack(StackOptions::scenario(&file, algorithm).run_dir(&run));
        let done = stack
            .wait(std::time::Duration::from_secs(120))
            .expect("the run ends");
        assert_eq!(done.exit_code(), 0, "{scene}: {:?}", done.summary_lines());
        let inproc = dir.join(format!("in-process-{}.csv", algorithm.name()));
        let plan = plan_json(&file, algorithm.name(), Some(&inproc));
        assert_eq!(plan.status.code(), Some(0), "{}", report(&plan));
        let a = std::fs::read_to_string(&inproc).expect("in-process trajectory");
        let b = std::fs::read_to_string(run.join("trajectory.csv")).expect("stack trajectory");
        assert!(a.lines().count() > 100, "{scene}: a real run");
        assert!(
            a == b,
            "{scene} {}: the trajectories differ",
            algorithm.name()
        );
        // Both recordings draw the footprint: the planner's at every step it planned, the
        // viewer bridge's at the poses it read.
        let planned = stack_tests::read_rrd(&run.join("planner.rrd"));
        assert_eq!(
            stack_tests::rrd_step_rows(&planned, "/planner/footprint"),
            done.report.iterations,
            "{planned}"
        );
        let bridged = stack_tests::read_rrd(&run.join("world.rrd"));
        assert!(
            bridged["entities"]["/world/robot/footprint"].as_u64() > Some(0),
            "{bridged}"
        );
        // The robot turned: headings vary and turn rates are not all zero.
        assert!(
            a.lines()
                .skip(1)
                .any(|l| l.split(',').nth(9).is_some_and(|w| w != "0")),
            "{scene}: it turned"
        );
    }
}

/// The generated differential suite (traps, clutter, near-goal and movers, with rectangular
/// footprints of several sizes and limits, a seed used nowhere else): the hybrid reaches every
/// scene with no collision, and the generator writes the same files for the same seed.
#[test]
fn the_hybrid_reaches_a_fresh_differential_suite() {
    let dir = scratch("drive-suite");
    let generate = |out: &std::path::Path| {
        let o = planner(&[
            "generate",
            "differential",
            "--out",
            &out.display().to_string(),
            "--count",
            "12",
            "--seed",
            "37",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    generate(&dir);
    let again = scratch("drive-suite-again");
    generate(&again);
    for i in 0..12 {
        let name = format!("differential-{i:03}.toml");
        let text = std::fs::read_to_string(dir.join(&name)).expect("generated");
        assert_eq!(
            text,
            std::fs::read_to_string(again.join(&name)).expect("again")
        );
        assert!(text.contains("drive = \"differential\""), "{text}");
        hybrid_reaches(&dir.join(&name));
    }
}

/// The recordings of a differential robot: its footprint drawn at every step, in the planner's
/// file and the viewer bridge's alike, read back with the official rerun-sdk reader.
#[test]
fn the_recordings_draw_the_footprint_at_every_step() {
    use stack_tests::{read_rrd, rrd_step_rows};
    let dir = scratch("drive-rrd");
    let file = jackal_version("launch/scenarios/local-minima/fig1-collinear.toml", &dir);
    let rrd = dir.join("plan.rrd");
    let out = planner(&[
        "plan",
        "--scenario",
        &file.display().to_string(),
        "--algorithm",
        "hybrid",
        "--json",
        "--rrd",
        &rrd.display().to_string(),
    ]);
    let steps = report(&out)["iterations"].as_u64().expect("iterations");
    let r = read_rrd(&rrd);
    assert_eq!(rrd_step_rows(&r, "/planner/footprint"), steps, "{r}");
    assert_eq!(rrd_step_rows(&r, "/planner/pose"), steps, "{r}");
}
