//! The crate's modules are layers (see the crate doc): a module uses only the layers below it,
//! never its own layer's siblings, so there is no cycle. This test reads the sources and
//! fails on any `crate::` path that goes sideways or up. Test modules (after `#[cfg(test)]`, or
//! a `tests.rs` file of their own) may drive a module through the layers above it and are not
//! checked.

use std::collections::BTreeMap;
use std::path::Path;

/// Each top-level module and its layer.
const LAYERS: [(&str, u32); 15] = [
    ("params", 0),
    ("ids", 0),
    ("world", 1),
    ("field", 2),
    ("global", 2),
    ("step", 3),
    ("safety", 4),
    ("track", 4),
    ("escape", 5),
    ("follow", 5),
    ("dwa", 5),
    ("machine", 6),
    ("sim", 7),
    ("generate", 7),
    ("verify", 8),
];

/// The crate root's re-exports, by the module they come from.
const ROOT_ITEMS: [(&str, &str); 20] = [
    ("Planner", "machine"),
    ("Params", "params"),
    ("ParamsError", "params"),
    ("Outcome", "sim"),
    ("RunReport", "sim"),
    ("Algorithm", "step"),
    ("Event", "step"),
    ("FieldReason", "step"),
    ("GiveUp", "step"),
    ("Mode", "step"),
    ("ModeReason", "step"),
    ("Observation", "step"),
    ("Placement", "step"),
    ("PlannerSetup", "step"),
    ("Released", "step"),
    ("StepOutput", "step"),
    ("UnknownAlgorithm", "step"),
    ("VirtualTarget", "step"),
    ("Scenario", "world"),
    ("ScenarioError", "world"),
];

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src folder") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn modules_use_only_the_layers_below_them() {
    let layer: BTreeMap<&str, u32> = LAYERS.into_iter().collect();
    let root_items: BTreeMap<&str, &str> = ROOT_ITEMS.into_iter().collect();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut violations = Vec::new();
    let mut checked = 0;
    for file in files {
        let rel = file.strip_prefix(&src).expect("under src");
        let first = rel.components().next().expect("a component");
        let module = first
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if module == "lib" || file.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let Some(&own) = layer.get(module.as_str()) else {
            violations.push(format!("{}: module `{module}` has no layer", rel.display()));
            continue;
        };
        let text = std::fs::read_to_string(&file).expect("read");
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for (n, line) in code.lines().enumerate() {
            let line = line.trim_start();
            if line.starts_with("//") {
                continue;
            }
            for part in line.split("crate::").skip(1) {
                let name: String = part
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let used = root_items
                    .get(name.as_str())
                    .copied()
                    .unwrap_or(name.as_str());
                if used == module || used == "wire_codes" || used == "UnknownCode" {
                    continue;
                }
                checked += 1;
                match layer.get(used) {
                    Some(&l) if l < own => {}
                    _ => violations.push(format!(
                        "{}:{}: `{module}` (layer {own}) uses `crate::{name}`",
                        rel.display(),
                        n + 1
                    )),
                }
            }
        }
    }
    assert!(
        checked > 30,
        "only {checked} paths checked: is the parser right?"
    );
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}
