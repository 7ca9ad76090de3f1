//! Live viewing, against the real Rerun 0.36.3 command-line tool of the pinned rerun-sdk run
//! headless as a gRPC server that saves what it receives (`rerun --port P --save FILE`): the
//! saved stream must hold the planner's entities and every step of the run. A viewer that is
//! not there, or that goes away during the run, never stops the robot.

use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use launch::StackOptions;
use planner::sim::Outcome;
use stack_tests::{
    planner, python_env, read_rrd, report, root, rrd_rows, rrd_step_rows, scratch, start_stack,
    write_launch_file,
};

/// A headless Rerun server saving to a file; stopped (SIGINT) when dropped.
struct Server {
    child: Child,
    port: u16,
    file: PathBuf,
}

impl Server {
    fn start(dir: &Path) -> Server {
        // A free port: bind to 0, read it, let it go.
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let file = dir.join(format!("live-{port}.rrd"));
        let child = python_env()
            .rerun_binary()
            .args(["--port", &port.to_string(), "--save"])
            .arg(&file)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("the rerun command of the pinned rerun-sdk");
        let t0 = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "rerun did not listen on {port}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        Server { child, port, file }
    }

    fn url(&self) -> String {
        format!("rerun+http://127.0.0.1:{}/proxy", self.port)
    }

    /// Stops the server (SIGINT, as Ctrl-C) and returns the file it saved.
    fn stop(mut self) -> PathBuf {
        std::thread::sleep(Duration::from_millis(500));
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        // It saves and leaves on SIGINT; a server that does not is killed, never waited for
        // without end.
        let t0 = Instant::now();
        while self.child.try_wait().ok().flatten().is_none() {
            if t0.elapsed() > Duration::from_secs(10) {
                let _ = self.child.kill();
                let _ = self.child.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.file.clone()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn planner_plan_streams_live_to_a_rerun_server_and_to_its_file_at_once() {
    let dir = scratch("live-plan");
    let server = Server::start(&dir);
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
        "--connect",
        &server.url(),
        "--recording-id",
        "live-u-trap",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("live view off"), "{err}");
    let steps = report(&out)["iterations"].as_u64().expect("iterations");
    let live = read_rrd(&server.stop());
    let saved = read_rrd(&file);
    for r in [&live, &saved] {
        assert_eq!(r["recording_id"], "live-u-trap");
        assert_eq!(r["application_id"], "apf-stack");
        for e in ["/planner/robot", "/planner/forces/resultant"] {
            assert_eq!(rrd_step_rows(r, e), steps, "{e}: {r}");
        }
        // A row a step, and the static row naming the three series.
        assert_eq!(rrd_rows(r, "/plots/motion"), steps + 1, "{r}");
        assert!(rrd_rows(r, "/planner/mode") >= 2, "{r}");
        assert!(rrd_rows(r, "/planner/contour") > 0, "{r}");
        assert!(r["static"].as_array().is_some_and(|s| s.len() >= 3), "{r}");
    }
}

#[test]
fn no_viewer_at_the_url_is_one_warning_and_the_file_is_complete() {
    let dir = scratch("live-none");
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let file = dir.join("crossing.rrd");
    let out = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/dynamic/crossing.toml",
        "--algorithm",
        "hybrid",
        "--json",
        "--rrd",
        &file.display().to_string(),
        "--connect",
        &format!("rerun+http://127.0.0.1:{port}/proxy"),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert_eq!(err.matches("live view off").count(), 1, "{err}");
    assert!(err.contains("the file recording goes on"), "{err}");
    let steps = report(&out)["iterations"].as_u64().expect("iterations");
    assert_eq!(rrd_step_rows(&read_rrd(&file), "/planner/robot"), steps);
    // A URL that is not a viewer's is bad input, before anything runs.
    let bad = planner(&[
        "plan",
        "--scenario",
        "launch/scenarios/dynamic/crossing.toml",
        "--algorithm",
        "hybrid",
        "--connect",
        "http://example.invalid",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--connect"));
}

/// The whole stack live (`launch --connect`): the planner's and the viewer bridge's streams
/// reach the server; when the server goes away mid-run, the robot drives on to the goal, each
/// process warns once, and the files are complete.
#[test]
fn a_viewer_that_goes_away_mid_run_never_stops_the_robot() {
    let dir = scratch("live-stack");
    let server = Server::start(&dir);
    let file = write_launch_file(
        &dir,
        "launch/scenarios/local-minima/fig2-offline.toml",
        "mode = \"realtime\"\n[[process]]\nname = \"planner\"\n[[process]]\nname = \"viewer-bridge\"\n[[process]]\nname = \"sensor-sim\"\n",
    );
    let mut stack = start_stack(
        StackOptions::launch_file(&file)
            .run_dir(dir.join("run"))
            .connect(server.url()),
    );
    // Long enough for the stack to start and both recorders to send a batch (at most 1 s of
    // rows each) even on a loaded 2-core machine running the other tests; the run lasts 16 s.
    std::thread::sleep(Duration::from_millis(5000));
    let live = read_rrd(&server.stop());
    // While it ran, both processes streamed: the planner's robot, the bridge's world.
    assert!(rrd_rows(&live, "/planner/robot") > 10, "{live}");
    assert!(rrd_rows(&live, "/world/robot") > 10, "{live}");
    let done = stack.wait(Duration::from_secs(120)).expect("the run ends");
    assert_eq!(
        done.report.outcome,
        Outcome::Reached,
        "{:?}",
        done.summary_lines()
    );
    assert_eq!(done.exit_code(), 0);
    for name in ["planner", "viewer-bridge"] {
        let log = std::fs::read_to_string(dir.join(format!("run/{name}.log"))).expect("log");
        assert_eq!(log.matches("live view off").count(), 1, "{name}: {log}");
    }
    let planner_file = read_rrd(&dir.join("run/planner.rrd"));
    // Every step the planner planned on, as its log counts them (realtime: a planner that
    // falls behind on a loaded machine answers only the newest pose, so that can be fewer
    // than sensor-sim's steps), and never more than sensor-sim's.
    let recorded = rrd_step_rows(&planner_file, "/planner/robot");
    let log = std::fs::read_to_string(dir.join("run/planner.log")).expect("log");
    let planned: u64 = log
        .split("the run ended: ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the planner counts its steps: {log}"));
    assert_eq!(recorded, planned, "the file holds every step planned on");
    assert!(
        planned <= done.report.iterations + 2,
        "{planned} of {}",
        done.report.iterations
    );
}

/// `--spawn` with no `rerun` on PATH: one warning saying how to get the viewer, and the run
/// and its file as always.
#[test]
fn spawn_without_a_viewer_on_path_says_how_to_get_one_and_records_the_file() {
    let dir = scratch("live-spawn");
    let file = dir.join("u-trap.rrd");
    let out = Command::new(stack_tests::bin("planner"))
        .current_dir(root())
        .env("PATH", dir.join("empty"))
        .args([
            "plan",
            "--scenario",
            "launch/scenarios/local-minima/u-trap.toml",
            "--algorithm",
            "contour",
            "--json",
            "--spawn",
            "--rrd",
            &file.display().to_string(),
        ])
        .output()
        .expect("planner");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert_eq!(
        err.matches("cannot start a Rerun viewer").count(),
        1,
        "{err}"
    );
    assert!(err.contains("pip install rerun-sdk==0.36.3"), "{err}");
    let steps = report(&out)["iterations"].as_u64().expect("iterations");
    assert_eq!(rrd_step_rows(&read_rrd(&file), "/planner/robot"), steps);
}
