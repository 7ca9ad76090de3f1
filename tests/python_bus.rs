//! `clients/python/apf_bus.py` held to the Rust layout: every sample's size, alignment, field
//! offsets and iceoryx2 type name, and the service settings, as the module itself reports them
//! with ctypes (run by the pinned Python). Then its example reads a running stack's poses.

use std::time::Duration;

use planner_bus as bus;
use stack_tests::{launch_cmd, python_env, root, scratch};

#[test]
fn the_python_module_matches_the_rust_layout_and_settings() {
    let out = python_env()
        .python()
        .current_dir(root())
        .arg("clients/python/apf_bus.py")
        .output()
        .expect("run apf_bus.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("apf_bus.py prints JSON");
    let layouts = bus::layouts();
    assert_eq!(
        v["layout"].as_object().map(|o| o.len()),
        Some(layouts.len())
    );
    for l in &layouts {
        let py = &v["layout"][l.name];
        assert_eq!(py["type_name"], l.type_name, "{}", l.name);
        assert_eq!(py["size"], l.size, "{}", l.name);
        assert_eq!(py["align"], l.align, "{}", l.name);
        let fields = py["fields"].as_object().expect("fields");
        assert_eq!(fields.len(), l.fields.len(), "{}: field count", l.name);
        for (name, offset) in &l.fields {
            assert_eq!(fields[*name], *offset, "{}.{name}", l.name);
        }
    }
    let s = &v["settings"];
    assert_eq!(s["history"], bus::HISTORY);
    assert_eq!(s["max_publishers"], bus::MAX_PUBLISHERS);
    assert_eq!(s["max_subscribers"], bus::MAX_SUBSCRIBERS);
    assert_eq!(s["max_notifiers"], bus::MAX_NOTIFIERS);
    let topics = [
        (bus::POSE.name(), "PoseSample", bus::POSE.buffer()),
        (
            bus::OBSTACLES.name(),
            "ObstacleSample",
            bus::OBSTACLES.buffer(),
        ),
        (bus::COMMAND.name(), "CommandSample", bus::COMMAND.buffer()),
        (bus::MAP.name(), "MapSample", bus::MAP.buffer()),
        (bus::STATUS.name(), "StatusSample", bus::STATUS.buffer()),
        (bus::SCAN.name(), "ScanSample", bus::SCAN.buffer()),
    ];
    assert_eq!(s["topics"].as_object().map(|o| o.len()), Some(topics.len()));
    for (name, ty, buffer) in topics {
        assert_eq!(s["topics"][name]["type"], ty, "{name}");
        assert_eq!(s["topics"][name]["buffer"], buffer, "{name}");
    }
}

#[test]
fn the_python_example_prints_the_poses_of_a_running_stack() {
    let python = python_env();
    let dir = scratch("py-example");
    let run_id = format!("pyex-{}", std::process::id());
    let mut stack = launch_cmd(&[
        "launch/stacks/realtime.toml",
        "--run-id",
        &run_id,
        "--run-dir",
        &dir.display().to_string(),
        "--stop-after",
        "4",
    ])
    .spawn()
    .expect("spawn launch");
    std::thread::sleep(Duration::from_millis(800));
    let out = python
        .python()
        .current_dir(root().join("clients/python"))
        .args(["print_poses.py", &run_id, "30"])
        .output()
        .expect("run the example");
    let _ = stack.wait();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let steps = text.lines().filter(|l| l.starts_with("step ")).count();
    assert!(steps >= 10, "{steps} poses printed:\n{text}");
    assert!(text.contains("the run ended:"), "{text}");
}

/// The module's `Mode` names every wire code of the Rust `Mode`, by its label (`window` is
/// `WINDOW`, `virtual-target` `VIRTUAL_TARGET`), and no other.
#[test]
fn the_python_modes_are_the_wire_codes() {
    let text = std::fs::read_to_string(root().join("clients/python/apf_bus.py")).expect("module");
    let body = text
        .split("class Mode(enum.IntEnum):")
        .nth(1)
        .and_then(|rest| rest.split("\nclass ").next())
        .expect("a Mode class");
    let py: Vec<(String, u32)> = body
        .lines()
        .filter_map(|l| {
            let (name, code) = l.trim().split_once(" = ")?;
            Some((name.to_string(), code.parse().ok()?))
        })
        .collect();
    let rust: Vec<(String, u32)> = (1..64)
        .filter_map(|c| planner::Mode::try_from(c).ok())
        .map(|m| (m.label().to_uppercase().replace('-', "_"), m as u32))
        .collect();
    assert_eq!(py, rust);
}
