//! Helpers for the integration tests: locate (and if needed build) the real binaries, run
//! them, and make scratch folders.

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

/// The path of a workspace binary built in the same profile as this test.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: OnceLock<()> = OnceLock::new();
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target profile folder")
        .to_path_buf();
    let path = dir.join(name);
    BUILT.get_or_init(|| {
        // `cargo test` builds the binaries' unit tests, not the binaries a user runs: build
        // those once per test process, in the same profile, so they are never missing or
        // stale. The dependencies are the ones the tests were built with (the workspace's
        // features resolve the same), so nothing is compiled twice; only the binaries link.
        {
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let mut cmd = Command::new(cargo);
            cmd.current_dir(root())
                .args(["build", "--workspace", "--bins"]);
            if dir.file_name().is_some_and(|n| n == "release") {
                cmd.arg("--release");
            }
            let status = cmd.status().expect("run cargo build");
            assert!(status.success(), "cargo build failed");
        }
    });
    path
}

/// A `launch` command from the workspace root (every binary it starts is built beside it).
pub fn launch_cmd(args: &[&str]) -> Command {
    let _ = bin("planner");
    let mut c = Command::new(bin("launch"));
    c.current_dir(root()).args(args);
    c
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
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe
        .parent()
        .expect("deps")
        .join("scratch")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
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
