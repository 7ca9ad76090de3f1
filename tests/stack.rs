//! The process stack, driven as a user drives it: `launch` starting the real `sensor-sim`,
//! `planner run` and `viewer-bridge` over iceoryx2, each run on its own prefix.

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

use launch::StackOptions;
use planner::Algorithm;
use planner::ids::RunId;
use planner::sim::Outcome;
use stack_tests::{
    bin, launch_cmd, planner, realtime_stack, report, root, scratch, start_stack, write_launch_file,
};

fn launch(args: &[&str]) -> Output {
    // Every binary the launcher starts is built beside it.
    let _ = bin("planner");
    Command::new(bin("launch"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("run launch")
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary is JSON")
}

fn keys(v: &serde_json::Value) -> Vec<String> {
    v.as_object().expect("object").keys().cloned().collect()
}

#[test]
fn the_embedded_default_reaches_the_goal_with_every_process_clean() {
    let dir = scratch("launch-default");
    let d = dir.display().to_string();
    let out = launch(&["--run-dir", &d]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("reached") && stdout.contains("ended cleanly"),
        "{stdout}"
    );
    let s = summary(&dir);
    assert_eq!(s["outcome"], "reached");
    // The same keys as `planner plan --json`.
    let plan = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/dynamic/crossing.toml",
        "--algorithm",
        "hybrid",
        "--json",
    ]);
    assert_eq!(keys(&s), keys(&report(&plan)));
    for f in [
        "trajectory.csv",
        "world.rrd",
        "planner.log",
        "sensor-sim.log",
        "viewer-bridge.log",
        "scenario.toml",
    ] {
        let len = std::fs::metadata(dir.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0 || f.ends_with(".log"), "{f} missing or empty");
        assert!(dir.join(f).exists(), "{f}");
    }
}

/// Lockstep over the bus and `planner plan` in-process: the same trajectory, bit for bit.
#[test]
fn lockstep_runs_equal_planner_plan_bit_for_bit() {
    let cases = [
        ("launch/scenarios/dynamic/crossing.toml", Algorithm::Hybrid),
        (
            "launch/scenarios/dynamic/hidden-wall.toml",
            Algorithm::FusionDd,
        ),
        (
            "launch/scenarios/local-minima/u-trap.toml",
            Algorithm::Contour,
        ),
        (
            "launch/scenarios/local-minima/fig4-pocket.toml",
            Algorithm::ImApf,
        ),
        (
            "launch/scenarios/movingai/arena2-detour.toml",
            Algorithm::Hybrid,
        ),
    ];
    for (scene, algorithm) in cases {
        let dir = scratch(&format!("bitwise-{}", algorithm.name()));
        // The launch library, as another project's integration test would drive it.
        let mut stack =
            start_stack(StackOptions::scenario(root().join(scene), algorithm).run_dir(&dir));
        let done = stack.wait(Duration::from_secs(120)).expect("the run ends");
        assert_eq!(
            done.exit_code(),
            0,
            "{scene} {}: {:?}",
            algorithm.name(),
            done.summary_lines()
        );
        let inproc = dir.join("in-process.csv");
        let plan = planner(&[
            "plan",
            "--scenario",
            scene,
            "--algorithm",
            algorithm.name(),
            "--json",
            "--trajectory",
            &inproc.display().to_string(),
        ]);
        assert_eq!(plan.status.code(), Some(0));
        let a = std::fs::read_to_string(&inproc).expect("in-process trajectory");
        let b = std::fs::read_to_string(dir.join("trajectory.csv")).expect("stack trajectory");
        assert!(a.lines().count() > 100, "{scene}: a real run");
        assert!(
            a == b,
            "{scene} {}: the trajectories differ",
            algorithm.name()
        );
        let (s, r) = (summary(&dir), report(&plan));
        // The library's report is the one in summary.json.
        assert_eq!(s["iterations"].as_u64(), Some(done.report.iterations));
        for k in [
            "outcome",
            "path_length",
            "iterations",
            "energy_j",
            "min_clearance",
            "local_minima",
            "replans",
            "mode_switches",
            "virtual_targets",
            "final_distance",
        ] {
            assert_eq!(s[k], r[k], "{scene} {}: `{k}`", algorithm.name());
        }
    }
}

#[test]
fn two_stacks_side_by_side_do_not_see_each_other() {
    let dirs = [scratch("side-a"), scratch("side-b")];
    let mut stacks: Vec<_> = dirs
        .iter()
        .map(|d| {
            start_stack(
                StackOptions::embedded_default()
                    .with_scenario(root().join("launch/scenarios/dynamic/crowd.toml"))
                    .run_dir(d.join("together")),
            )
        })
        .collect();
    for s in &mut stacks {
        assert_eq!(
            s.wait(Duration::from_secs(120)).expect("ends").exit_code(),
            0
        );
    }
    let t =
        |d: &Path| std::fs::read_to_string(d.join("together/trajectory.csv")).expect("trajectory");
    let (a, b) = (t(&dirs[0]), t(&dirs[1]));
    assert!(
        a == b,
        "the same scenario run twice at once gives the same trajectory"
    );
    assert_eq!(summary(&dirs[0].join("together"))["outcome"], "reached");
}

#[test]
fn an_independent_python_client_reads_the_pose_topic() {
    // The pinned iceoryx2 package, provisioned before the stack starts.
    let python = stack_tests::python_env();
    let dir = scratch("python-client");
    let run_id = format!("py-{}", std::process::id());
    let _ = bin("planner");
    let mut stack = start_stack(
        StackOptions::launch_file(root().join("launch/stacks/realtime.toml"))
            .run_id(RunId::new(&run_id).expect("run id"))
            .run_dir(&dir)
            .stop_after(6.0),
    );
    std::thread::sleep(Duration::from_millis(800));
    let client = python
        .python()
        .current_dir(root())
        .args([
            "tests/clients/pose_client.py",
            &run_id,
            "40",
            "4",
            "0",
            "0",
            "24",
            "20",
        ])
        .output()
        .expect("run the client");
    let done = stack.wait(Duration::from_secs(60)).expect("the run ends");
    let text = String::from_utf8_lossy(&client.stdout);
    assert_eq!(
        client.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&client.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(text.trim()).expect("client JSON");
    assert!(r["samples"].as_u64() >= Some(40), "{r}");
    assert_eq!(
        (
            r["monotonic"].as_bool(),
            r["finite"].as_bool(),
            r["inside"].as_bool()
        ),
        (Some(true), Some(true), Some(true)),
        "{r}"
    );
    // Realtime: the robot moves toward the goal (x grows) while the client watches.
    assert!(r["last"]["x"].as_f64() > r["first"]["x"].as_f64(), "{r}");
    // --stop-after ends the run as interrupted: not a success.
    assert_eq!(done.exit_code(), 1);
    assert_eq!(done.report.outcome, Outcome::Interrupted);
    assert_eq!(summary(&dir)["outcome"], "interrupted");
}

#[test]
fn sigterm_to_launch_stops_every_process_and_says_interrupted() {
    let dir = scratch("sigterm");
    let _ = bin("planner");
    let mut stack = launch_cmd(&[
        "launch/stacks/realtime.toml",
        "--run-dir",
        &dir.display().to_string(),
    ])
    .spawn()
    .expect("spawn launch");
    std::thread::sleep(Duration::from_millis(1500));
    let pid = stack.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .expect("kill")
            .success()
    );
    let status = stack.wait().expect("wait");
    assert_eq!(
        status.code(),
        Some(1),
        "an interrupted run is not a success"
    );
    let s = summary(&dir);
    assert_eq!(s["outcome"], "interrupted", "{s}");
    assert!(s["iterations"].as_u64() > Some(5), "{s}");
    assert!(
        std::fs::metadata(dir.join("world.rrd"))
            .map(|m| m.len())
            .unwrap_or(0)
            > 0
    );
}

#[test]
fn bad_launch_input_exits_2_naming_the_problem() {
    let dir = scratch("bad-launch");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "scenario = \"x.toml\"\nalgorithm = \"hybrid\"\nspeed = 3\n",
    )
    .expect("write");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![bad.display().to_string()], "`speed`"),
        (vec!["no/such/launch.toml".into()], "no/such/launch.toml"),
        (
            vec!["--algorithm".into(), "warp".into()],
            "invalid value 'warp' for '--algorithm <NAME>'",
        ),
        (
            vec![
                "--scenario".into(),
                "tests/corpus/scenarios/unknown-field.toml".into(),
            ],
            "unknown-field.toml",
        ),
        (vec!["--stop-after=-3".into()], "--stop-after"),
        (
            vec!["--connect".into(), "rerun+http://127.0.0.1:9/nope".into()],
            "--connect: must be a Rerun gRPC URL",
        ),
    ];
    for (args, needle) in cases {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        let d = dir.join("run").display().to_string();
        a.extend(["--run-dir", &d]);
        let out = launch(&a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// Files of an iceoryx2 prefix under the folders iceoryx2 uses, with their modes.
fn iceoryx2_files(prefix: &str) -> Vec<(String, u32)> {
    use std::os::unix::fs::PermissionsExt;
    fn walk(dir: &Path, prefix: &str, out: &mut Vec<(String, u32)>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let mode = e.metadata().map(|m| m.permissions().mode()).unwrap_or(0);
                out.push((p.display().to_string(), mode));
            } else if p.is_dir() {
                walk(&p, prefix, out);
            }
        }
    }
    let mut out = Vec::new();
    for d in ["/dev/shm", "/tmp/iceoryx2"] {
        walk(Path::new(d), prefix, &mut out);
    }
    out
}

#[test]
fn a_killed_planner_is_restarted_the_robot_waits_and_nothing_is_left_behind() {
    let dir = scratch("kill-restart");
    let run_id = format!("restart-{}", std::process::id());
    let prefix = format!("apf_{run_id}_");
    assert!(iceoryx2_files(&prefix).is_empty(), "a fresh run id");
    let _ = bin("planner");
    // Realtime, and a restart delay of 1 s: the robot must stand still meanwhile.
    let file = write_launch_file(
        &dir,
        "launch/scenarios/local-minima/fig2-offline.toml",
        "mode = \"realtime\"\n[[process]]\nname = \"planner\"\nrestart = { policy = \"on-failure\", max_restarts = 2, delay_s = 1.0 }\n[[process]]\nname = \"sensor-sim\"\n",
    );
    let mut stack = start_stack(
        StackOptions::launch_file(&file)
            .run_id(RunId::new(&run_id).expect("run id"))
            .run_dir(&dir),
    );
    std::thread::sleep(Duration::from_millis(2500));
    // While it runs: the run's shared memory and iceoryx2 files are its user's alone.
    let during = iceoryx2_files(&prefix);
    assert!(during.len() > 5, "{during:?}");
    for (f, mode) in &during {
        assert_eq!(mode & 0o077, 0, "{f} is open to other users ({mode:o})");
    }
    let killed = Command::new("pkill")
        .args(["-KILL", "-f", &format!("planner run --run-id {run_id}")])
        .status()
        .expect("pkill");
    assert!(killed.success());
    let done = stack.wait(Duration::from_secs(120)).expect("the run ends");
    let text = done.summary_lines().join("\n");
    assert_eq!(done.exit_code(), 0, "restarted and reached: {text}");
    assert!(
        text.contains("planner: exit status: 0, restarted 1 time(s)"),
        "{text}"
    );
    assert_eq!(summary(&dir)["outcome"], "reached");
    // The robot stopped on stale commands while the planner was gone: a stretch of zero
    // velocities in the middle of the run.
    let rows = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory");
    let speeds: Vec<f64> = rows
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l
                .split(',')
                .skip(4)
                .take(2)
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect();
            c[0].hypot(c[1])
        })
        .collect();
    let first_move = speeds.iter().position(|s| *s > 0.1).expect("it moved");
    let stalled = speeds[first_move..].iter().filter(|s| **s == 0.0).count();
    // 1 s of restart delay at 20 steps a second, less the 0.25 s (`--cmd-timeout`) before
    // commands go stale.
    assert!(
        stalled >= 10,
        "the robot stood still while no planner answered ({stalled} steps)"
    );
    // And nothing of the run is left: not the killed planner's memory, not the node files.
    let after = iceoryx2_files(&prefix);
    assert!(after.is_empty(), "left behind: {after:?}");
}

#[test]
fn a_normal_run_leaves_no_iceoryx2_files() {
    let dir = scratch("hygiene");
    let run_id = format!("hygiene-{}", std::process::id());
    let mut stack = start_stack(
        StackOptions::embedded_default()
            .run_id(RunId::new(&run_id).expect("run id"))
            .run_dir(&dir),
    );
    let done = stack.wait(Duration::from_secs(120)).expect("the run ends");
    assert_eq!(done.exit_code(), 0, "{:?}", done.summary_lines());
    let after = iceoryx2_files(&format!("apf_{run_id}_"));
    assert!(after.is_empty(), "left behind: {after:?}");
}

/// The test plays sensor-sim against a real `planner run`: a bad sample is rejected, answered
/// with a hold command, logged; the planner goes on with the next good one.
#[test]
fn the_planner_process_rejects_bad_samples_and_holds_the_robot() {
    use planner::ids::{ProcessName, RunId};
    use planner::world::{SensedObstacle, Shape};
    use planner_bus::{
        self as bus, Bus, CommandSample, MapRect, MapSample, ObstacleSample, PoseSample,
    };
    let dir = scratch("reject");
    let run_id = format!("reject-{}", std::process::id());
    let planner_proc = Command::new(bin("planner"))
        .args([
            "run",
            "--run-id",
            &run_id,
            "--run-dir",
            &dir.display().to_string(),
            "--algorithm",
            "apf",
            "--rrd",
            &dir.join("planner.rrd").display().to_string(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("planner run");
    // The test is the sensor: the real planner process sees its samples only.
    let bus = Bus::open(
        &RunId::new(&run_id).expect("run id"),
        ProcessName::SensorSim,
    )
    .expect("node");
    let map_pub = bus.sender(bus::MAP).expect("map sender");
    let pose_pub = bus.sender(bus::POSE).expect("pose sender");
    let obstacle_pub = bus.sender(bus::OBSTACLES).expect("obstacle sender");
    let command_sub = bus.receiver(bus::COMMAND).expect("command receiver");
    let mut map = Box::new(MapSample {
        min: [0.0, 0.0],
        max: [20.0, 20.0],
        start: [2.0, 10.0],
        goal: [18.0, 10.0],
        radius: 0.25,
        max_speed: 1.0,
        goal_tolerance: 0.1,
        dt: 0.05,
        drive: 0,
        map_cell_um: 0,
        max_reverse_speed: 0.0,
        max_turn_rate: 0.0,
        max_accel: 0.0,
        max_turn_accel: 0.0,
        footprint_count: 0,
        _reserved2: 0,
        footprint: [[0.0; 2]; bus::FOOTPRINT_CAPACITY],
        seed: 1,
        count: 0,
        overflow: 0,
        rects: [MapRect::default(); bus::MAP_CAPACITY],
    });
    map.count = 0;
    map_pub.send(*map).expect("map");
    let disc = vec![SensedObstacle {
        id: 0,
        shape: Shape::Circle {
            center: glam::DVec2::new(10.0, 14.0),
            radius: 1.0,
        },
        velocity: glam::DVec2::ZERO,
    }];
    let mut sample = Box::<ObstacleSample>::default();
    let answer_at = |seq: u64, time: f64, sample: &ObstacleSample| -> CommandSample {
        let deadline = std::time::Instant::now() + Duration::from_secs(20);
        loop {
            // A planner that connected after the map was sent gets it from history now.
            map_pub.update_connections();
            obstacle_pub
                .send_in_place_quietly(|o| *o = *sample)
                .expect("obstacles");
            pose_pub
                .send(PoseSample {
                    sequence: seq,
                    sim_time: time,
                    x: 2.0,
                    y: 10.0,
                    ..PoseSample::default()
                })
                .expect("pose");
            std::thread::sleep(Duration::from_millis(20));
            while let Some(c) = command_sub.receive().expect("receive") {
                if c.answers == seq {
                    return *c;
                }
            }
            assert!(std::time::Instant::now() < deadline, "no answer to {seq}");
        }
    };
    let answer = |seq: u64, sample: &ObstacleSample| answer_at(seq, seq as f64 * 0.05, sample);
    sample.fill(0, 0.0, &disc);
    let good = answer(0, &sample);
    assert!(good.vx > 0.5, "toward the goal: {good:?}");
    // A NaN in the obstacles and too many obstacles: both rejected, the robot held still.
    sample.fill(1, 0.05, &disc);
    sample.obstacles[0].ex = f64::NAN;
    let held = answer(1, &sample);
    assert_eq!((held.vx, held.vy), (0.0, 0.0), "{held:?}");
    sample.fill(2, 0.1, &disc);
    sample.overflow = 3;
    let held = answer(2, &sample);
    assert_eq!((held.vx, held.vy), (0.0, 0.0), "{held:?}");
    // The next good sample is planned on again.
    sample.fill(3, 0.15, &disc);
    let again = answer(3, &sample);
    assert!(again.vx > 0.5, "{again:?}");
    // Time going backwards: rejected too.
    sample.fill(4, 0.0, &disc);
    let held = answer_at(4, 0.0, &sample);
    assert_eq!((held.vx, held.vy), (0.0, 0.0), "{held:?}");
    pose_pub
        .send(PoseSample {
            sequence: 5,
            ended: Outcome::Interrupted.into(),
            ..PoseSample::default()
        })
        .expect("the last pose");
    let out = planner_proc.wait_with_output().expect("planner exits");
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("rejected: obstacle sample 1: `obstacles[0].")
            && err.contains("rejected: obstacle sample 2: `count`"),
        "{err}"
    );
    assert!(
        err.contains("rejected: pose sample 4: `sim_time`: time goes backwards"),
        "{err}"
    );
}

/// Load: four stacks side by side on the long scene with 24 movers. In lockstep a lost sample
/// would change the trajectory, so bit-for-bit equality with `planner plan` proves none was
/// lost; and none of them leaves anything behind.
#[test]
fn four_stacks_at_once_lose_nothing_and_leave_nothing() {
    let scene = "launch/scenarios/dynamic/many-movers.toml";
    let reference = scratch("load-reference").join("in-process.csv");
    let plan = planner(&[
        "plan",
        "--scenario",
        scene,
        "--algorithm",
        "hybrid",
        "--json",
        "--trajectory",
        &reference.display().to_string(),
    ]);
    assert_eq!(
        plan.status.code(),
        Some(0),
        "the hybrid reaches the load scene"
    );
    let expected = std::fs::read_to_string(&reference).expect("reference");
    assert!(expected.lines().count() > 1000, "a sustained run");
    let runs: Vec<(String, std::path::PathBuf, launch::Stack)> = (0..4)
        .map(|i| {
            let run_id = format!("load-{i}-{}", std::process::id());
            let dir = scratch(&format!("load-{i}"));
            let stack = start_stack(
                StackOptions::embedded_default()
                    .with_scenario(root().join(scene))
                    .run_id(RunId::new(&run_id).expect("run id"))
                    .run_dir(&dir),
            );
            (run_id, dir, stack)
        })
        .collect();
    for (run_id, dir, mut stack) in runs {
        let done = stack.wait(Duration::from_secs(300)).expect("the run ends");
        assert_eq!(done.exit_code(), 0, "{run_id}");
        let got = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory");
        assert!(
            got == expected,
            "{run_id}: the trajectory differs from planner plan"
        );
        let left = iceoryx2_files(&format!("apf_{run_id}_"));
        assert!(left.is_empty(), "{run_id} left {left:?}");
    }
}

#[test]
fn a_hung_planner_is_killed_and_restarted() {
    let dir = scratch("hang");
    let run_id = format!("hang-{}", std::process::id());
    let file = write_launch_file(
        &dir,
        "launch/scenarios/local-minima/fig2-offline.toml",
        "mode = \"realtime\"\n[[process]]\nname = \"planner\"\nhang_timeout_s = 2.0\nrestart = { policy = \"on-failure\", max_restarts = 2, delay_s = 0.2 }\n[[process]]\nname = \"sensor-sim\"\n",
    );
    let mut stack = start_stack(
        StackOptions::launch_file(&file)
            .run_id(RunId::new(&run_id).expect("run id"))
            .run_dir(&dir),
    );
    std::thread::sleep(Duration::from_millis(2500));
    // Freeze the planner: alive to the kernel, silent to everyone else.
    let stopped = Command::new("pkill")
        .args(["-STOP", "-f", &format!("planner run --run-id {run_id}")])
        .status()
        .expect("pkill");
    assert!(stopped.success());
    let done = stack.wait(Duration::from_secs(120)).expect("the run ends");
    // Frozen, the planner can end only by the heartbeat watch's kill: one restart.
    let text = done.summary_lines().join("\n");
    assert!(
        text.contains("planner: exit status: 0, restarted 1 time(s)"),
        "{text}"
    );
    assert_eq!(done.exit_code(), 0, "{text}");
    assert_eq!(summary(&dir)["outcome"], "reached");
    assert!(iceoryx2_files(&format!("apf_{run_id}_")).is_empty());
}

#[test]
fn four_realtime_stacks_keep_their_control_rate() {
    let runs: Vec<(String, std::path::PathBuf, launch::Stack)> = (0..4)
        .map(|i| {
            let run_id = format!("rate-{i}-{}", std::process::id());
            let dir = scratch(&format!("rate-{i}"));
            let stack = start_stack(
                StackOptions::launch_file(root().join("launch/stacks/realtime.toml"))
                    .with_scenario(root().join("launch/scenarios/dynamic/many-movers.toml"))
                    .run_id(RunId::new(&run_id).expect("run id"))
                    .run_dir(&dir)
                    .stop_after(5.0),
            );
            (run_id, dir, stack)
        })
        .collect();
    for (run_id, dir, mut stack) in runs {
        assert_eq!(
            stack
                .wait(Duration::from_secs(60))
                .expect("ends")
                .exit_code(),
            1,
            "{run_id}: interrupted by --stop-after"
        );
        let s = summary(&dir);
        assert_eq!(s["outcome"], "interrupted", "{s}");
        // 5 s at dt = 0.05: 100 control steps; the 2-core machine runs 4 x 3 processes.
        let steps = s["iterations"].as_u64().expect("steps");
        assert!(
            (90..=101).contains(&steps),
            "{run_id}: {steps} steps in 5 s"
        );
        assert!(
            s["path_length"].as_f64() > Some(2.0),
            "{run_id}: the robot moved: {s}"
        );
        assert!(
            iceoryx2_files(&format!("apf_{run_id}_")).is_empty(),
            "{run_id} left files"
        );
    }
}

#[test]
fn a_planner_that_keeps_failing_stops_the_run_with_a_clear_report() {
    let dir = scratch("always-fails");
    // A planner that fails at every start with an error of its environment (exit 3, not bad
    // input): a stand-in script beside the real sensor-sim.
    let bins = dir.join("bin");
    std::fs::create_dir_all(&bins).expect("bin folder");
    let fake = bins.join("planner");
    std::fs::write(
        &fake,
        "#!/bin/sh\necho 'planner: cannot reach the bus (a stand-in that always fails)' >&2\nexit 3\n",
    )
    .expect("write the stand-in");
    std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755))
        .expect("make it executable");
    for name in ["sensor-sim", "viewer-bridge"] {
        std::os::unix::fs::symlink(bin(name), bins.join(name)).expect("link");
    }
    let file = write_launch_file(
        &dir,
        "launch/scenarios/dynamic/crossing.toml",
        "[[process]]\nname = \"planner\"\nrestart = { policy = \"on-failure\", max_restarts = 3, delay_s = 0.1, delay_growth = 3.0, max_delay_s = 0.5 }\n[[process]]\nname = \"sensor-sim\"\n",
    );
    let started = std::time::Instant::now();
    let done = launch::Stack::start(
        StackOptions::launch_file(&file)
            .run_dir(dir.join("run"))
            .bin_dir(&bins),
    )
    .expect("the stack starts its supervision")
    .wait(Duration::from_secs(60))
    .expect("the run ends");
    let text = done.summary_lines().join("\n");
    // Retried per its policy (3 restarts, 0.1 + 0.3 + 0.5 s of delays: the growth and its
    // cap are unit-tested), then the run stops with a clear report.
    assert_eq!(done.exit_code(), 1, "{text}");
    assert!(started.elapsed() >= Duration::from_millis(900), "{text}");
    assert!(
        text.contains("failed for good after 3 restart(s): planner exited"),
        "{text}"
    );
    let s = summary(&dir.join("run"));
    assert_eq!(s["outcome"], "failed", "{s}");
    let log = std::fs::read_to_string(dir.join("run/planner.log")).expect("planner log");
    assert!(log.contains("cannot reach the bus"), "{log}");
}

#[test]
fn a_planner_that_refuses_its_input_is_not_restarted_and_launch_exits_2() {
    let dir = scratch("refuses-input");
    let file = write_launch_file(
        &dir,
        "launch/scenarios/dynamic/crossing.toml",
        "[[process]]\nname = \"planner\"\nargs = [\"--set\", \"eta=-1\"]\nrestart = { policy = \"on-failure\", max_restarts = 3, delay_s = 0.1 }\n[[process]]\nname = \"sensor-sim\"\n",
    );
    let out = launch_cmd(&[
        &file.display().to_string(),
        "--run-dir",
        &dir.join("run").display().to_string(),
    ])
    .output()
    .expect("launch");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    // Bad input of the launch (the planner's arguments in it): exit 2, no restart, and the
    // report says so; the planner's log names the parameter and the rule.
    assert_eq!(out.status.code(), Some(2), "{stdout}{stderr}");
    assert!(!stderr.contains("restarting in"), "{stderr}");
    assert!(
        stdout.contains("refused its input (exit 2): not restarted"),
        "{stdout}"
    );
    assert_eq!(summary(&dir.join("run"))["outcome"], "failed");
    let log = std::fs::read_to_string(dir.join("run/planner.log")).expect("planner log");
    assert!(log.contains("`eta`: must be a finite number > 0"), "{log}");
}

/// The pids of this run's processes still alive (their command lines name the run id).
fn alive(run_id: &str) -> Vec<String> {
    let out = Command::new("pgrep")
        .args(["-f", &format!("--run-id {run_id}")])
        .output()
        .expect("pgrep");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// A frozen process ignores SIGINT and SIGTERM (they stay pending): the stop goes on to
/// SIGKILL after the launch file's two timeouts, while the others leave on SIGINT.
#[test]
fn a_process_that_ignores_sigint_and_sigterm_is_killed_after_the_launch_files_timeouts() {
    let (_dir, run_id, stack) = realtime_stack(
        "escalate",
        "[[process]]\nname = \"planner\"\n[[process]]\nname = \"viewer-bridge\"\nhang_timeout_s = 0\nsigterm_timeout_s = 1.0\nsigkill_timeout_s = 1.5\n[[process]]\nname = \"sensor-sim\"\n",
    );
    std::thread::sleep(Duration::from_millis(1500));
    let frozen = Command::new("pkill")
        .args(["-STOP", "-f", &format!("viewer-bridge --run-id {run_id}")])
        .status()
        .expect("pkill");
    assert!(frozen.success());
    let asked = std::time::Instant::now();
    let done = stack.stop().expect("stopped");
    let took = asked.elapsed();
    let end = |name: &str| {
        done.processes
            .iter()
            .find(|p| p.name.as_str() == name)
            .unwrap_or_else(|| panic!("{name} in {:?}", done.processes))
            .clone()
    };
    let viewer = end("viewer-bridge");
    assert_eq!(
        viewer.status.as_deref(),
        Some("signal: 9 (SIGKILL)"),
        "{viewer:?}"
    );
    // SIGINT, 1 s, SIGTERM, 1.5 s, SIGKILL: no sooner, and not the 10 s of the defaults.
    assert!(
        took >= Duration::from_millis(2500) && took < Duration::from_secs(8),
        "{took:?}"
    );
    // The others left on SIGINT alone, cleanly.
    assert!(end("planner").clean, "{:?}", end("planner"));
    assert!(end("sensor-sim").clean, "{:?}", end("sensor-sim"));
    assert_eq!(done.report.outcome, Outcome::Interrupted);
    assert!(alive(&run_id).is_empty(), "{:?}", alive(&run_id));
    assert!(iceoryx2_files(&format!("apf_{run_id}_")).is_empty());
}

/// `required`: a viewer bridge that dies leaves the robot driving (it is not required by
/// default); one marked `required = true` ends the run with it.
#[test]
fn only_a_required_process_ends_the_run_when_it_dies() {
    for required in [false, true] {
        let (_dir, run_id, mut stack) = realtime_stack(
            &format!("required-{required}"),
            &format!(
                "[[process]]\nname = \"planner\"\n[[process]]\nname = \"viewer-bridge\"\nrequired = {required}\n[[process]]\nname = \"sensor-sim\"\n"
            ),
        );
        std::thread::sleep(Duration::from_millis(1500));
        let killed = Command::new("pkill")
            .args(["-KILL", "-f", &format!("viewer-bridge --run-id {run_id}")])
            .status()
            .expect("pkill");
        assert!(killed.success());
        let done = stack.wait(Duration::from_secs(120)).expect("the run ends");
        let text = done.summary_lines().join("\n");
        if required {
            assert_eq!(done.report.outcome, Outcome::Failed, "{text}");
            assert!(
                done.report
                    .reason
                    .contains("viewer-bridge failed for good (signal: 9 (SIGKILL))"),
                "{text}"
            );
            assert_eq!(done.exit_code(), 1);
        } else {
            assert_eq!(done.report.outcome, Outcome::Reached, "{text}");
            assert!(
                text.contains("viewer-bridge (not required): signal: 9 (SIGKILL)"),
                "{text}"
            );
            assert_eq!(done.exit_code(), 0, "{text}");
        }
        assert!(iceoryx2_files(&format!("apf_{run_id}_")).is_empty());
    }
}

/// A test that panics while its stack runs: dropping the [`launch::Stack`] during the unwind
/// stops every process and removes the run's files.
#[test]
fn a_panicking_test_leaves_no_process_and_no_file_behind() {
    let dir = scratch("panic");
    let run_id = format!("panic-{}", std::process::id());
    let id = run_id.clone();
    let d = dir.clone();
    let result = std::panic::catch_unwind(move || {
        let _stack = start_stack(
            StackOptions::launch_file(root().join("launch/stacks/realtime.toml"))
                .run_id(RunId::new(&id).expect("run id"))
                .run_dir(&d),
        );
        std::thread::sleep(Duration::from_millis(1500));
        assert_eq!(alive(&id).len(), 3, "three processes run");
        panic!("the test fails while the stack runs");
    });
    assert!(result.is_err());
    assert!(alive(&run_id).is_empty(), "{:?}", alive(&run_id));
    assert!(iceoryx2_files(&format!("apf_{run_id}_")).is_empty());
    assert_eq!(summary(&dir)["outcome"], "interrupted");
}

/// The documented pattern for a Python integration test: pytest runs `launch` and reads
/// `summary.json` (`clients/python/test_launch_example.py`).
#[test]
fn the_documented_pytest_pattern_runs() {
    let python = stack_tests::python_env();
    let _ = launch_cmd(&[]);
    let dir = scratch("pytest");
    let out = python
        .python()
        .current_dir(root())
        .env("APF_LAUNCH", bin("launch"))
        .env("APF_RUNS", &dir)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "clients/python/test_launch_example.py",
        ])
        .output()
        .expect("pytest");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("2 passed"), "{text}");
}

/// `cpus` pins a process (`sched_setaffinity`), as the kernel reports it while the run goes
/// on; `spin_us` reaches the planner and sensor-sim as their low-latency mode, and the run is
/// the same run (lockstep: equal to `planner plan` bit for bit).
#[test]
fn cpus_pin_processes_and_spin_us_keeps_the_run_bit_for_bit() {
    let (_dir, run_id, stack) = realtime_stack(
        "pinned",
        "[[process]]\nname = \"planner\"\ncpus = [0]\n[[process]]\nname = \"sensor-sim\"\ncpus = [0]\n[[process]]\nname = \"viewer-bridge\"\n",
    );
    std::thread::sleep(Duration::from_millis(1500));
    let allowed = |name: &str| -> String {
        let out = Command::new("pgrep")
            .args(["-f", &format!("{name}.*--run-id {run_id}")])
            .output()
            .expect("pgrep");
        let pid = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()
            .unwrap_or_else(|| panic!("{name} runs"))
            .to_string();
        std::fs::read_to_string(format!("/proc/{pid}/status"))
            .expect("status")
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
            .expect("Cpus_allowed_list")
            .trim()
            .to_string()
    };
    assert_eq!(allowed("planner run"), "0");
    assert_eq!(allowed("sensor-sim"), "0");
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    if all > 1 {
        assert_ne!(allowed("viewer-bridge"), "0", "not pinned: any CPU");
    }
    drop(stack.stop().expect("stopped"));

    // Lockstep with the spin mode: the same trajectory as in-process.
    let dir = scratch("spin");
    let file = write_launch_file(
        &dir,
        "launch/scenarios/dynamic/crossing.toml",
        "spin_us = 200\n[[process]]\nname = \"planner\"\n[[process]]\nname = \"sensor-sim\"\n",
    );
    let mut stack = start_stack(StackOptions::launch_file(&file).run_dir(dir.join("run")));
    let done = stack.wait(Duration::from_secs(120)).expect("ends");
    assert_eq!(done.exit_code(), 0, "{:?}", done.summary_lines());
    for name in ["planner", "sensor-sim"] {
        let log = std::fs::read_to_string(dir.join(format!("run/{name}.log"))).unwrap_or_default();
        assert!(
            log.contains("low-latency mode: spinning up to 200 us"),
            "{name}: {log}"
        );
    }
    let inproc = dir.join("in-process.csv");
    let plan = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/dynamic/crossing.toml",
        "--algorithm",
        "hybrid",
        "--trajectory",
        &inproc.display().to_string(),
    ]);
    assert_eq!(plan.status.code(), Some(0));
    assert!(
        std::fs::read_to_string(&inproc).expect("in-process")
            == std::fs::read_to_string(dir.join("run/trajectory.csv")).expect("stack"),
        "spinning changes the timing, never the run"
    );
}
