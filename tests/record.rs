//! Rerun recordings, checked with the official tools (rerun-sdk 0.36.3: `rerun rrd verify`
//! and `rerun.experimental.RrdReader`), not only with our own code.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use stack_tests::{
    bin, launch_cmd, planner, python_env, read_rrd, report, rrd_rows, rrd_step_rows, scratch,
};

fn verify(files: &[&Path]) {
    let out = python_env()
        .rerun()
        .arg("rrd")
        .arg("verify")
        .args(files)
        .output()
        .expect("the `rerun` command of the pinned rerun-sdk");
    assert!(
        out.status.success(),
        "rerun rrd verify {files:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn texts(r: &serde_json::Value) -> String {
    r["text"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|t| t.as_str())
                .collect::<Vec<_>>()
                .join("\n")
        })
        .unwrap_or_default()
}

#[test]
fn an_in_process_recording_holds_every_step_and_event() {
    let dir = scratch("rrd-contour");
    let file = dir.join("u-trap.rrd");
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/local-minima/u-trap.toml",
        "--algorithm",
        "contour",
        "--json",
        "--rrd",
        &file.display().to_string(),
        "--recording-id",
        "u-trap-test",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let steps = report(&out)["iterations"].as_u64().expect("iterations");
    verify(&[&file]);
    let r = read_rrd(&file);
    assert_eq!(r["recording_id"], "u-trap-test");
    assert_eq!(r["application_id"], "apf-stack");
    // One row per control step for the pose (its radius in one static row), the attractive
    // and resultant forces and the two plots (three series each, named in one static row).
    for e in [
        "/planner/robot",
        "/planner/pose",
        "/planner/forces/attractive",
        "/planner/forces/resultant",
        "/plots/force",
        "/plots/motion",
    ] {
        assert_eq!(rrd_step_rows(&r, e), steps, "{e}: {r}");
    }
    for e in ["/planner/robot", "/plots/force", "/plots/motion"] {
        assert_eq!(r["static_rows"][e], 1, "{e}: {r}");
    }
    // The map is drawn +y up: a static half turn about x on each top-level spatial entity.
    for e in ["/world", "/planner"] {
        assert_eq!(
            r["transforms"][e],
            serde_json::json!([1.0, 0.0, 0.0, 0.0]),
            "{e}: {r}"
        );
    }
    // The repulsive arrows: a row where there are some, one empty row after each run of
    // them; the contour's obstacles push on some steps, not all.
    let repulsive = rrd_rows(&r, "/planner/forces/repulsive");
    assert!(
        repulsive > steps / 10 && repulsive < steps,
        "{repulsive} repulsive rows in {steps} steps: {r}"
    );
    let t = texts(&r);
    // The mode and the sensed obstacles: a row where they change, no more (the viewer shows
    // the latest row). The mode's first row, then one per mode change.
    let changes = t.lines().filter(|l| l.starts_with("mode ")).count() as u64;
    let mode_rows = rrd_rows(&r, "/planner/mode");
    assert!(
        changes >= 1 && mode_rows >= 2 && mode_rows <= 2 * changes + 1 && mode_rows < steps / 10,
        "{mode_rows} mode rows for {changes} mode changes in {steps} steps: {r}"
    );
    let sensed_rows = rrd_rows(&r, "/planner/sensed/outlines");
    assert!(
        sensed_rows >= 1 && sensed_rows < steps,
        "{sensed_rows} rows of a static scene's sensed outlines in {steps} steps: {r}"
    );
    for e in [
        "/world/bounds",
        "/world/goal",
        "/world/map",
        "/plots/force",
        "/plots/motion",
    ] {
        assert!(
            r["static"]
                .as_array()
                .is_some_and(|s| s.iter().any(|x| x == e)),
            "{e} static: {r}"
        );
    }
    assert!(
        rrd_rows(&r, "/planner/contour") > 10,
        "the influence contour while tracing: {r}"
    );
    let timelines = r["timelines"]["/planner/robot"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert!(
        timelines.iter().any(|t| t == "step") && timelines.iter().any(|t| t == "sim_time"),
        "{timelines:?}"
    );
    assert!(t.contains("local minimum (eq"), "{t}");
    assert!(t.contains("mode apf -> contour"), "{t}");
    assert!(t.contains("run ended: reached"), "{t}");
}

#[test]
fn replans_are_recorded_with_their_reason() {
    let dir = scratch("rrd-replans");
    let file = dir.join("hidden-wall.rrd");
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/dynamic/hidden-wall.toml",
        "--algorithm",
        "fusion-dd",
        "--json",
        "--rrd",
        &file.display().to_string(),
    ]);
    let r0 = report(&out);
    let replans = r0["replans"].as_u64().expect("replans");
    assert!(replans >= 1);
    verify(&[&file]);
    let r = read_rrd(&file);
    // One plan row at the start and one per replan; the detection circle every step.
    assert_eq!(rrd_rows(&r, "/planner/path"), 1 + replans, "{r}");
    assert_eq!(rrd_rows(&r, "/planner/waypoints"), 1 + replans, "{r}");
    assert_eq!(
        rrd_step_rows(&r, "/planner/detection_circle"),
        r0["iterations"].as_u64().expect("steps")
    );
    let t = texts(&r);
    assert!(t.contains("plan (start)"), "{t}");
    assert!(
        t.contains("plan (blocked path") || t.contains("plan (deviation (eq. 11)"),
        "{t}"
    );
}

#[test]
fn a_failed_planner_still_leaves_a_complete_recording() {
    let dir = scratch("rrd-fail");
    let file = dir.join("fig1.rrd");
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/local-minima/fig1-collinear.toml",
        "--algorithm",
        "apf",
        "--rrd",
        &file.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(1), "T-APF fails here");
    verify(&[&file]);
    let t = texts(&read_rrd(&file));
    assert!(t.contains("run ended: local_minimum"), "{t}");
}

#[test]
fn a_stack_run_leaves_two_files_of_one_recording() {
    let dir = scratch("rrd-stack");
    let _ = bin("planner");
    let out = launch_cmd(&[
        "--run-dir",
        &dir.display().to_string(),
        "--run-id",
        &format!("rec-{}", std::process::id()),
    ])
    .output()
    .expect("launch");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let (p, w) = (dir.join("planner.rrd"), dir.join("world.rrd"));
    verify(&[&p, &w]);
    let (rp, rw) = (read_rrd(&p), read_rrd(&w));
    assert_eq!(
        rp["recording_id"], rw["recording_id"],
        "one recording id: the files merge in the viewer"
    );
    assert_eq!(
        rp["recording_id"].as_str(),
        Some(format!("rec-{}", std::process::id()).as_str())
    );
    let steps = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary"),
    )
    .expect("json")["iterations"]
        .as_u64()
        .expect("steps");
    assert_eq!(
        rrd_step_rows(&rp, "/planner/robot"),
        steps,
        "the planner records every step"
    );
    assert!(
        rrd_rows(&rw, "/world/robot") >= steps / 2,
        "the bridge keeps up with most of a fast lockstep run: {rw}"
    );
    assert!(rrd_rows(&rw, "/world/obstacles") > 0);
}

#[test]
fn sigterm_leaves_complete_recordings() {
    let dir = scratch("rrd-sigterm");
    let _ = bin("planner");
    let mut stack = launch_cmd(&[
        "launch/stacks/realtime.toml",
        "--run-dir",
        &dir.display().to_string(),
    ])
    .spawn()
    .expect("launch");
    std::thread::sleep(Duration::from_millis(2000));
    assert!(
        Command::new("kill")
            .args(["-TERM", &stack.id().to_string()])
            .status()
            .expect("kill")
            .success()
    );
    assert_eq!(stack.wait().expect("wait").code(), Some(1));
    verify(&[&dir.join("planner.rrd"), &dir.join("world.rrd")]);
    let t = texts(&read_rrd(&dir.join("planner.rrd")));
    assert!(t.contains("run ended: interrupted"), "{t}");
}

#[test]
fn a_killed_planner_loses_at_most_the_last_batch_and_its_successor_records_anew() {
    let dir = scratch("rrd-sigkill");
    let run_id = format!("kill-{}", std::process::id());
    let _ = bin("planner");
    let mut stack = launch_cmd(&[
        "launch/stacks/realtime.toml",
        "--run-id",
        &run_id,
        "--run-dir",
        &dir.display().to_string(),
        "--stop-after",
        "7",
    ])
    .spawn()
    .expect("launch");
    std::thread::sleep(Duration::from_millis(3500));
    let killed = Command::new("pkill")
        .args(["-KILL", "-f", &format!("planner run --run-id {run_id}")])
        .status()
        .expect("pkill");
    assert!(killed.success(), "the planner was running");
    assert_eq!(
        stack.wait().expect("wait").code(),
        Some(1),
        "stopped by --stop-after"
    );
    // The killed planner's file has no footer but keeps its rows but the last batch: at 20
    // steps a second for about 3.5 s, some 60-70 steps, of which at most one batch (1 s of
    // wall-clock time, 20 steps) is lost.
    let old = read_rrd(&dir.join("planner.rrd"));
    assert_eq!(old["complete"], false, "SIGKILL leaves no footer");
    assert!(
        rrd_rows(&old, "/world/map") == 1,
        "the static world was written at once: {old}"
    );
    assert!(
        rrd_rows(&old, "/planner/robot") >= 20,
        "at most the last batch is lost: {old}"
    );
    // Its successor (restarted by launch, map from the bus's history) writes a whole file.
    let new = dir.join("planner.1.rrd");
    verify(&[&new]);
    let r = read_rrd(&new);
    assert!(rrd_rows(&r, "/planner/robot") > 10, "{r}");
    assert!(texts(&r).contains("run ended: interrupted"));
}

#[test]
fn a_full_disk_is_reported_and_never_silently_ignored() {
    // In-process: the recording cannot be made; nothing runs half-recorded, exit 3 names it.
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/local-minima/u-trap.toml",
        "--algorithm",
        "contour",
        "--rrd",
        "/dev/full",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/dev/full") && err.contains("No space left on device"),
        "{err}"
    );
}
