//! Helpers for the integration tests: locate the real binaries, provision the pinned Python
//! readers, run them, and make scratch folders.
//!
//! The binaries are the ones `cargo test --workspace` builds beside this test (each binary's
//! package has an integration test of its own, which makes cargo build the binary in the same
//! profile, with the same features, as this test): nothing is built from here.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// The fixtures shipped in the repository (`tests/data/`): three BARN worlds, Nav2's test map
/// and one demo map, each with its licence and source (`tests/data/README.md`).
pub fn fixtures() -> PathBuf {
    root().join("tests/data")
}

/// The full data folder, when there is one: `APF_DATA`, else `../shared/` beside the clone
/// (CI has it), holding `barn/` and `ros-maps/` as `tests/data/README.md` lays them out.
/// `sub` is the subfolder that must be there, `probe` a file in it that must exist.
pub fn full_data(sub: &str, probe: &str) -> Option<PathBuf> {
    let base = match std::env::var_os("APF_DATA") {
        Some(dir) => PathBuf::from(dir),
        None => root().join("../shared"),
    };
    let dir = base.join(sub);
    dir.join(probe).exists().then_some(dir)
}

/// Says, in one line on the terminal (past the test harness's capture), what a test did not
/// run for want of the full data, and how to get it.
pub fn skipped(test: &str, what: &str) {
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "skipped: {test}: {what} (no data folder: set APF_DATA or put ../shared/ beside \
         the clone; tests/data/README.md says where the data comes from)"
    );
}

/// The profile folder this test runs from (`target/debug`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(Path::parent)
        .expect("target profile folder")
        .to_path_buf()
}

/// The path of a workspace binary built in the same profile as this test.
pub fn bin(name: &str) -> PathBuf {
    let path = profile_dir().join(name);
    assert!(
        path.exists(),
        "{} is missing: run the tests with `cargo test --workspace`, which builds every binary \
         of the workspace beside the tests",
        path.display()
    );
    path
}

/// A `launch` command from the workspace root (every binary it starts is built beside it).
pub fn launch_cmd(args: &[&str]) -> Command {
    for sibling in ["planner", "sensor-sim", "viewer-bridge"] {
        let _ = bin(sibling);
    }
    let mut c = Command::new(bin("launch"));
    c.current_dir(root()).args(args);
    c
}

/// Starts a stack with the `launch` library (the binaries of this test's profile), waiting
/// nothing: the test drives it through [`launch::Stack`], which stops and cleans up when
/// dropped, even when the test panics.
pub fn start_stack(options: launch::StackOptions) -> launch::Stack {
    for name in ["planner", "sensor-sim", "viewer-bridge"] {
        let _ = bin(name);
    }
    launch::Stack::start(options.bin_dir(profile_dir())).expect("start the stack")
}

/// Writes `stack.toml` in `dir`: a launch file for `scene` (relative to the workspace) with the
/// hybrid planner and `body` (mode, `[[process]]` tables); returns its path.
pub fn write_launch_file(dir: &Path, scene: &str, body: &str) -> PathBuf {
    let file = dir.join("stack.toml");
    let text = format!(
        "scenario = {:?}\nalgorithm = \"hybrid\"\n{body}",
        root().join(scene).display().to_string()
    );
    std::fs::write(&file, text).expect("write the launch file");
    file
}

/// Runs `planner` with arguments, from the workspace root.
pub fn planner(args: &[&str]) -> Output {
    Command::new(bin("planner"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("run planner")
}

/// A fresh scratch folder under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = profile_dir()
        .join("deps")
        .join("scratch")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Runs the hybrid on `file` and holds it to reaching the goal with positive clearance;
/// returns its report.
pub fn hybrid_reaches(file: &Path) -> serde_json::Value {
    hybrid_reaches_with(file, &[])
}

/// [`hybrid_reaches`] with more arguments of `planner plan` (`--params FILE`, `--set K=V`).
pub fn hybrid_reaches_with(file: &Path, extra: &[&str]) -> serde_json::Value {
    let file_arg = file.display().to_string();
    let mut args = vec![
        "plan",
        "--scenario",
        &file_arg,
        "--algorithm",
        "hybrid",
        "--json",
    ];
    args.extend_from_slice(extra);
    let r = report(&planner(&args));
    assert_eq!(r["outcome"], "reached", "{}: {r}", file.display());
    assert!(
        r["min_clearance"].as_f64() > Some(0.0),
        "{}: {r}",
        file.display()
    );
    r
}

/// Parses the JSON report of `planner plan --json`.
pub fn report(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// The independent readers the tests check our output with, pinned to the versions of the Rust
/// crates: the official iceoryx2 Python package and the Rerun SDK (its `rerun` command and
/// `RrdReader`); and pytest, for the documented Python test pattern.
pub const PYTHON_REQUIREMENTS: [&str; 3] = [
    "iceoryx2==0.10.0",
    "rerun-sdk[datafusion]==0.36.3",
    "pytest==9.2.0",
];

/// A virtual environment with [`PYTHON_REQUIREMENTS`], made on first use under the target
/// folder (`target/py-venv`) and reused from then on; only `python3` (with `venv` and `pip`)
/// and the package registry are needed. Tests in several processes at once wait for one
/// another on a file lock.
#[derive(Debug, Clone)]
pub struct PythonEnv {
    dir: PathBuf,
}

impl PythonEnv {
    /// The environment's `python`.
    pub fn python(&self) -> Command {
        Command::new(self.dir.join("bin").join("python"))
    }

    /// The `rerun` command of the pinned rerun-sdk.
    pub fn rerun(&self) -> Command {
        Command::new(self.dir.join("bin").join("rerun"))
    }

    /// The Rerun binary itself, not the Python script that `bin/rerun` is (which runs the
    /// binary as its child, so that a signal sent to it would not reach the server).
    pub fn rerun_binary(&self) -> Command {
        let out = self
            .python()
            .args([
                "-c",
                "import os, rerun_cli; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))",
            ])
            .output()
            .expect("the pinned Python");
        let path = String::from_utf8_lossy(&out.stdout).trim().to_string();
        assert!(
            out.status.success() && Path::new(&path).is_file(),
            "the rerun binary of the pinned rerun-sdk: {path:?} {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Command::new(path)
    }
}

/// The pinned Python environment, provisioned once per test process (and once per target
/// folder: later runs find it ready).
pub fn python_env() -> &'static PythonEnv {
    static ENV: OnceLock<PythonEnv> = OnceLock::new();
    ENV.get_or_init(|| {
        let target = profile_dir()
            .parent()
            .expect("the target folder")
            .to_path_buf();
        let dir = target.join("py-venv");
        let marker = dir.join("apf-requirements.txt");
        let wanted = PYTHON_REQUIREMENTS.join("\n");
        let ready = || std::fs::read_to_string(&marker).is_ok_and(|t| t == wanted);
        if !ready() {
            std::fs::create_dir_all(&target).expect("the target folder");
            let lock = File::create(target.join("py-venv.lock")).expect("the venv lock file");
            lock.lock().expect("lock the venv");
            if !ready() {
                provision(&dir, &marker, &wanted);
            }
        }
        PythonEnv { dir }
    })
}

fn provision(dir: &Path, marker: &Path, wanted: &str) {
    let _ = std::fs::remove_dir_all(dir);
    let run = |what: &str, cmd: &mut Command| {
        let out = cmd
            .output()
            .unwrap_or_else(|e| panic!("{what}: cannot run it ({e}); python3 is needed"));
        if !out.status.success() {
            let err = String::from_utf8_lossy(&out.stderr);
            let tail: Vec<&str> = err.lines().rev().take(15).collect();
            panic!(
                "{what} failed ({}). If the package registry cannot be reached, the tests that \
                 read recordings and the bus with the official Python packages cannot run.\n{}",
                out.status,
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            );
        }
    };
    run(
        &format!("python3 -m venv {}", dir.display()),
        Command::new("python3").args(["-m", "venv"]).arg(dir),
    );
    let python = dir.join("bin").join("python");
    run(
        &format!("pip install {}", PYTHON_REQUIREMENTS.join(" ")),
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(PYTHON_REQUIREMENTS),
    );
    // Rerun asks about anonymous usage data on first use: a test run answers no.
    let _ = Command::new(dir.join("bin").join("rerun"))
        .args(["analytics", "disable"])
        .output();
    std::fs::write(marker, wanted).expect("write the venv marker");
}

/// What the official reader (`rerun.experimental.RrdReader`, `tests/clients/check_rrd.py`)
/// sees in a recording: ids, rows per entity, static entities, timelines, texts.
pub fn read_rrd(file: &Path) -> serde_json::Value {
    let out = python_env()
        .python()
        .current_dir(root())
        .args(["tests/clients/check_rrd.py", &file.display().to_string()])
        .output()
        .expect("the pinned Python with rerun-sdk");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).expect("JSON")
}

/// Rows of one entity in a [`read_rrd`] result.
pub fn rrd_rows(r: &serde_json::Value, entity: &str) -> u64 {
    r["entities"][entity].as_u64().unwrap_or(0)
}

/// The rows of `entity` on the timelines (its static rows, such as a fixed radius, left out).
pub fn rrd_step_rows(r: &serde_json::Value, entity: &str) -> u64 {
    rrd_rows(r, entity) - r["static_rows"][entity].as_u64().unwrap_or(0)
}

/// A realtime stack on `fig2-offline` (a run of a few seconds, long enough to act on its
/// processes) with these `[[process]]` tables, started in a fresh scratch folder under a fresh
/// run id: the folder, the run id, the stack.
pub fn realtime_stack(name: &str, processes: &str) -> (PathBuf, String, launch::Stack) {
    let dir = scratch(name);
    let run_id = format!("{name}-{}", std::process::id());
    let file = write_launch_file(
        &dir,
        "launch/scenarios/local-minima/fig2-offline.toml",
        &format!("mode = \"realtime\"\n{processes}"),
    );
    let stack = start_stack(
        launch::StackOptions::launch_file(&file)
            .run_id(planner::ids::RunId::new(&run_id).expect("a valid run id"))
            .run_dir(&dir),
    );
    (dir, run_id, stack)
}

/// A shipped scene with its disc replaced by the Jackal: footprint, differential drive,
/// 2 m/s, 4 rad/s, 20 m/s^2, 25 rad/s^2, facing the goal.
pub fn jackal_version(scene: &str, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join(scene)).expect("scene");
    let radius_line = text
        .lines()
        .find(|l| l.starts_with("radius = "))
        .expect("a disc robot");
    let robot = "drive = \"differential\"\nfootprint = [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]\nmax_speed = 2.0\nmax_turn_rate = 4.0\nmax_accel = 20.0\nmax_turn_accel = 25.0";
    let out = dir.join(Path::new(scene).file_name().expect("a file name"));
    std::fs::write(&out, text.replacen(radius_line, robot, 1)).expect("write");
    out
}

/// A scene with the challenge's laser in place of the shape sensor (`[sensor] kind =
/// "laser"`, 720 beams over 270 degrees, 30 m, 1 mm noise, 0.12 m ahead of the centre),
/// written beside `scene` as `NAME-laser.toml`.
pub fn laser_version(scene: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scene).expect("scene");
    assert!(
        !text.contains("[sensor]"),
        "{}: has a sensor",
        scene.display()
    );
    let laser = "\n[sensor]\nkind = \"laser\"\nbeams = 720\nfov_deg = 270\nrange_min = 0.1\nrange = 30.0\nnoise_std = 0.001\nmount = [0.12, 0.0]\n";
    // Before the first array of tables, so that the keys land in `[sensor]`.
    let at = text.find("\n[[").map_or(text.len(), |i| i + 1);
    let out = scene.with_file_name(format!(
        "{}-laser.toml",
        scene.file_stem().and_then(|s| s.to_str()).expect("a name")
    ));
    std::fs::write(&out, format!("{}{laser}\n{}", &text[..at], &text[at..])).expect("write");
    out
}

/// `planner plan --json` of `file` with `algorithm`, writing its trajectory to `trajectory`
/// when given.
pub fn plan_json(file: &Path, algorithm: &str, trajectory: Option<&Path>) -> Output {
    let file = file.display().to_string();
    let mut args = vec![
        "plan",
        "--scenario",
        &file,
        "--algorithm",
        algorithm,
        "--json",
    ];
    let out = trajectory.map(|t| t.display().to_string());
    if let Some(t) = &out {
        args.extend(["--trajectory", t.as_str()]);
    }
    planner(&args)
}
