//! The laser (`[sensor] kind = "laser"`) through the real binaries: every planner runs on its
//! scans, the stack carries them on `apf/scan` and plans on them as `planner plan` does, bit
//! for bit, and bad laser tables are refused naming the field and the rule.

use stack_tests::{
    hybrid_reaches, hybrid_reaches_with, jackal_version, laser_version, plan_json, planner, report,
    scratch, start_stack,
};

/// Every planner, `dwa` included, runs on the laser's scans alone, with the Jackal, among
/// movers, and all but the two that plan a whole costmap every step (`astar` and `dwa`, minutes
/// in a debug build) in a trap: each ends with an honest outcome, and none but `dwa` collides.
/// (`dwa` is move_base's, which predicts no mover: a mover may run into it where it stands,
/// and whether the crossing disc does depends on the step it gets there; it is held to an
/// honest outcome only, as in the `movers` tables.)
#[test]
fn every_planner_runs_on_the_laser_with_no_collision() {
    let dir = scratch("laser-planners");
    for scene in [
        "launch/scenarios/local-minima/u-trap.toml",
        "launch/scenarios/dynamic/crossing.toml",
    ] {
        let file = laser_version(&jackal_version(scene, &dir));
        for algorithm in planner::Algorithm::ALL {
            use planner::Algorithm::{AStar, Dwa};
            if scene.ends_with("u-trap.toml") && matches!(algorithm, AStar | Dwa) {
                continue;
            }
            let out = plan_json(&file, algorithm.name(), None);
            let r = report(&out);
            let outcome = r["outcome"].as_str().unwrap_or("?").to_string();
            if algorithm != Dwa {
                assert_ne!(outcome, "collision", "{scene} {}: {r}", algorithm.name());
            }
            assert_ne!(outcome, "failed", "{scene} {}: {r}", algorithm.name());
            // An honest exit: 0 only when reached.
            assert_eq!(
                out.status.code() == Some(0),
                outcome == "reached",
                "{scene} {}: {r}",
                algorithm.name()
            );
            if algorithm == planner::Algorithm::Hybrid {
                assert_eq!(outcome, "reached", "{scene}: {r}");
            }
        }
    }
}

/// The Jackal on the laser, wedged in a BARN-like world (`planner generate barn-like --robot
/// jackal --seed 6161`, world 33) within centimetres of the posts, where no straight step of
/// any heading keeps the shield's margin: the hybrid hands the tracking law the way it wants,
/// and the law turns and manoeuvres out, where a robot told to stand stood until it had spent
/// every escape (`local_minimum`).
#[test]
fn the_hybrid_turns_out_of_a_wedge_no_straight_step_leaves() {
    let dir = scratch("laser-wedge");
    let args = ["barn-like", "--robot", "jackal", "--seed", "6161"];
    let file = generated_on_laser(&dir, &args, 33);
    hybrid_reaches_with(&file, &["--params", "launch/params/barn-jackal.toml"]);
}

/// A differential robot that turns at 1.5 rad/s, on the laser, standing in the lane of a
/// mover of 0.75 m coming at it (`planner generate differential --seed 101`, scene 67): the
/// hybrid predicts each velocity it weighs as the robot would drive it, turning first, so it
/// does not take a way round the mover's front that it cannot turn onto in time (it did, and
/// was hit side-on).
#[test]
fn the_hybrid_predicts_a_slow_turning_robot_out_of_a_movers_way() {
    let dir = scratch("laser-mover-lane");
    let file = generated_on_laser(&dir, &["differential", "--seed", "101"], 67);
    hybrid_reaches(&file);
}

/// A differential robot on the laser passing a mover that turns back at the end of its line
/// (`planner generate differential --seed 111`, scene 63): the hybrid keeps a margin from the
/// mover's prediction that grows with the time ahead, and is not caught by the turn (it
/// followed the mover's wake at 2 m/s and was hit when it came back).
#[test]
fn the_hybrid_keeps_a_growing_margin_from_a_mover_that_may_turn_back() {
    let dir = scratch("laser-mover-turn");
    hybrid_reaches(&generated_on_laser(
        &dir,
        &["differential", "--seed", "111"],
        63,
    ));
}

/// A holonomic robot on the laser among movers (`planner generate movers --seed 291`, scene
/// 17), two of which its tracker takes for one wide disc around it: backing out of that disc's
/// way must not take it into the post beside it (it did, at full speed, and hit the post).
#[test]
fn backing_out_of_a_movers_way_keeps_off_what_stands() {
    let dir = scratch("laser-back-off");
    hybrid_reaches(&generated_on_laser(&dir, &["movers", "--seed", "291"], 17));
}

/// A head-on mover that `b-apf` passes in its first 5 s on the laser turns at the world's edge
/// and comes up behind the robot as it slows at its goal, 20 s later (`planner generate
/// movers --seed 308`, scene 83): its track, out of view since, is kept and predicted back,
/// and the robot is not hit from behind (with the track dropped after 10 s it was, and so
/// were four more planners).
#[test]
fn a_mover_passed_long_before_is_expected_from_behind() {
    let dir = scratch("laser-blind");
    let file = generated_on_laser(&dir, &["movers", "--seed", "308"], 83);
    let r = report(&planner(&[
        "plan",
        "--scenario",
        &file.display().to_string(),
        "--algorithm",
        "b-apf",
        "--json",
    ]));
    assert_eq!(r["outcome"], "reached", "{r}");
    assert!(r["min_clearance"].as_f64() > Some(0.0), "{r}");
}

/// The Jackal on the laser with `fusion`, in front of a post in a BARN-like world (`planner
/// generate barn-like --robot jackal --seed 7373`, world 17), where the step guard stops every
/// straight step (the footprint as it stands, swept along it): the tracking law is handed the
/// way the field wants and turns onto it, where a robot told to stand stayed until
/// `max_escapes`.
#[test]
fn fusion_turns_where_the_step_guard_stops_a_straight_step() {
    let dir = scratch("laser-guard");
    let args = ["barn-like", "--robot", "jackal", "--seed", "7373"];
    let file = generated_on_laser(&dir, &args, 17);
    let r = report(&planner(&[
        "plan",
        "--scenario",
        &file.display().to_string(),
        "--algorithm",
        "fusion",
        "--params",
        "launch/params/barn-jackal.toml",
        "--json",
    ]));
    assert_eq!(r["outcome"], "reached", "{r}");
    assert!(r["min_clearance"].as_f64() > Some(0.0), "{r}");
}

/// Scene `index` of the suite `planner generate ARGS` writes into `dir`, with the laser of the
/// defaults (the challenge's) in place of its `[sensor]` table, as `dir/laser.toml`.
fn generated_on_laser(dir: &std::path::Path, args: &[&str], index: usize) -> std::path::PathBuf {
    let (count, out) = ((index + 1).to_string(), dir.display().to_string());
    let mut all = vec!["generate"];
    all.extend_from_slice(args);
    all.extend(["--count", &count, "--out", &out]);
    let o = planner(&all);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = format!("{}-{index:03}.toml", args[0]);
    let text = std::fs::read_to_string(dir.join(&name)).expect("generated");
    let start = text.find("[sensor]\n").expect("a [sensor] table");
    let end = text[start..]
        .find("\n\n")
        .map_or(text.len(), |i| start + i + 1);
    let laser = format!(
        "{}[sensor]\nkind = \"laser\"\n{}",
        &text[..start],
        &text[end..]
    );
    let file = dir.join("laser.toml");
    std::fs::write(&file, laser).expect("write");
    file
}

/// A lockstep stack with a laser (`sensor-sim` casting the scans and publishing them on
/// `apf/scan`, the planner building its layer and tracks from them) equals `planner plan`
/// bit for bit, and the viewer bridge draws the scans.
#[test]
fn a_laser_lockstep_stack_equals_planner_plan_bit_for_bit() {
    use launch::StackOptions;
    use planner::Algorithm;
    let dir = scratch("laser-stack");
    for (scene, algorithm) in [
        ("launch/scenarios/dynamic/crossing.toml", Algorithm::Hybrid),
        (
            "launch/scenarios/local-minima/u-trap.toml",
            Algorithm::ImApf,
        ),
    ] {
        let file = laser_version(&jackal_version(scene, &dir));
        let run = dir.join(format!("run-{}", algorithm.name()));
        let mut stack = start_stack(StackOptions::scenario(&file, algorithm).run_dir(&run));
        let done = stack
            .wait(std::time::Duration::from_secs(120))
            .expect("the run ends");
        let inproc = dir.join(format!("in-process-{}.csv", algorithm.name()));
        let plan = plan_json(&file, algorithm.name(), Some(&inproc));
        let r = report(&plan);
        assert_eq!(
            done.report.outcome.label(),
            r["outcome"].as_str().unwrap_or("?"),
            "{scene}: {:?} {r}",
            done.summary_lines()
        );
        let a = std::fs::read_to_string(&inproc).expect("in-process trajectory");
        let b = std::fs::read_to_string(run.join("trajectory.csv")).expect("stack trajectory");
        assert!(a.lines().count() > 50, "{scene}: a real run");
        // A restarted planner (a step longer than the hang watch's 5 s) starts afresh: say so.
        assert!(
            a == b,
            "{scene} {}: the trajectories differ: {:?}",
            algorithm.name(),
            done.summary_lines()
        );
        // The viewer bridge draws each scan the bus carried, in the map frame.
        let bridged = stack_tests::read_rrd(&run.join("world.rrd"));
        let scans = stack_tests::rrd_step_rows(&bridged, "/world/scan");
        assert!(
            scans as usize >= a.lines().count() / 2,
            "{scene}: {scans} scans drawn: {bridged}"
        );
    }
}

/// `planner plan --scenario FILE --algorithm hybrid --rrd RRD` with `extra` arguments.
fn hybrid_recorded(
    file: &std::path::Path,
    rrd: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    let (f, r) = (file.display().to_string(), rrd.display().to_string());
    let mut args = vec![
        "plan",
        "--scenario",
        &f,
        "--algorithm",
        "hybrid",
        "--rrd",
        &r,
    ];
    args.extend_from_slice(extra);
    planner(&args)
}

/// `planner plan --rrd --record-rays`: the scan as points every step, the beams of the steps
/// asked for only, the costmap image under the map and the difference from the known map.
#[test]
fn a_laser_recording_has_the_scan_the_rays_asked_for_and_the_costmap() {
    let dir = scratch("laser-record");
    let file = laser_version(&jackal_version(
        "launch/scenarios/dynamic/crossing.toml",
        &dir,
    ));
    let rrd = dir.join("laser.rrd");
    let out = hybrid_recorded(&file, &rrd, &["--record-rays", "5,40"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = stack_tests::read_rrd(&rrd);
    assert!(
        stack_tests::rrd_step_rows(&rec, "/planner/scan") > 50,
        "{rec}"
    );
    assert_eq!(
        stack_tests::rrd_step_rows(&rec, "/planner/scan/rays"),
        2,
        "{rec}"
    );
    assert!(
        stack_tests::rrd_step_rows(&rec, "/planner/costmap") > 5,
        "{rec}"
    );
}

/// A known map whose middle door is shown closed, open in truth: `planner plan` with the
/// hybrid clears the door's cells by ray tracing, says so in a replan and in the recording
/// (`planner/map_diff/cleared`), and reaches the goal through it.
#[test]
fn a_door_the_map_shows_closed_is_cleared_in_the_plan_and_the_recording() {
    let dir = scratch("laser-open-door");
    // 10 x 6 m at 0.1 m cells; the wall at x = 5.0..5.2 over the spans of y given.
    let map = |name: &str, wall: &[(f64, f64)]| {
        let mut pgm = b"P5\n100 60\n255\n".to_vec();
        for iy in (0..60).rev() {
            for ix in 0..100 {
                let (x, y) = ((ix as f64 + 0.5) * 0.1, (iy as f64 + 0.5) * 0.1);
                let wall = (5.0..5.2).contains(&x) && wall.iter().any(|&(a, b)| y > a && y < b);
                pgm.push(if wall { 0 } else { 254 });
            }
        }
        std::fs::write(dir.join(format!("{name}.pgm")), pgm).expect("pgm");
        std::fs::write(
            dir.join(format!("{name}.yaml")),
            format!("image: {name}.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"),
        )
        .expect("yaml");
    };
    map("known", &[(0.0, 5.0)]);
    map("truth", &[(0.0, 2.5), (3.5, 5.0)]);
    let file = dir.join("open-door.toml");
    std::fs::write(
        &file,
        "name = \"open-door\"\n[robot]\nstart = [1.0, 3.0]\ngoal = [9.0, 3.0]\nradius = 0.2\nmax_speed = 1.0\n[sim]\nmax_time = 60.0\n[map]\nros = \"known.yaml\"\n[world]\nros = \"truth.yaml\"\n[sensor]\nkind = \"laser\"\n",
    )
    .expect("toml");
    let rrd = dir.join("open-door.rrd");
    let out = hybrid_recorded(&file, &rrd, &["--json"]);
    let report = report(&out);
    assert_eq!(report["outcome"], "reached", "{report}");
    assert!(report["replans"].as_u64().unwrap_or(0) >= 1, "{report}");
    let rec = stack_tests::read_rrd(&rrd);
    assert!(
        stack_tests::rrd_step_rows(&rec, "/planner/map_diff/cleared") > 0,
        "{rec}"
    );
    let events = rec["text"].as_array().cloned().unwrap_or_default();
    assert!(
        events
            .iter()
            .any(|t| t.as_str().is_some_and(|t| t.contains("map cleared"))),
        "{events:?}"
    );
}

/// Bad laser tables: each refused before anything runs, naming the file, the field and the
/// rule, with a non-zero exit.
#[test]
fn bad_laser_tables_name_the_field_and_the_rule() {
    let dir = scratch("laser-bad");
    let good = laser_version(&jackal_version(
        "launch/scenarios/local-minima/u-trap.toml",
        &dir,
    ));
    let text = std::fs::read_to_string(&good).expect("scene");
    for (from, to, field, rule) in [
        (
            "kind = \"laser\"",
            "kind = \"sonar\"",
            "sensor.kind",
            "must be \"shapes\" or \"laser\"",
        ),
        ("beams = 720", "beams = 5000", "sensor.beams", "1 to 2048"),
        (
            "fov_deg = 270",
            "fov_deg = 400",
            "sensor.fov_deg",
            "(0, 360]",
        ),
        (
            "range = 30.0",
            "range = 0.05",
            "sensor.range",
            "exceed range_min",
        ),
        (
            "noise_std = 0.001",
            "noise_std = -1.0",
            "sensor.noise_std",
            ">= 0",
        ),
        (
            "kind = \"laser\"",
            "kind = \"laser\"\nocclusion = true",
            "sensor.occlusion",
            "never sees behind",
        ),
        (
            "kind = \"laser\"",
            "kind = \"shapes\"",
            "sensor.beams",
            "a laser's key",
        ),
    ] {
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, text.replacen(from, to, 1)).expect("write");
        let out = planner(&[
            "plan",
            "--scenario",
            &bad.display().to_string(),
            "--algorithm",
            "hybrid",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{to}: {err}");
        assert!(
            err.contains("bad.toml") && err.contains(field) && err.contains(rule),
            "{to}: {err}"
        );
    }
}
