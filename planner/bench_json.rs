//! Shared by the benchmarks of the planner's crates (included with `#[path]`): their figures as
//! `target/bench/NAME.json`, beside the human tables, for scripts that compare runs.

/// Writes `target/bench/NAME.json` (the target folder of the running bench executable).
pub fn write_json(name: &str, v: &serde_json::Value) {
    let exe = std::env::current_exe().expect("the bench executable");
    let dir = exe
        .ancestors()
        .nth(3)
        .expect("the target folder")
        .join("bench");
    let file = dir.join(format!("{name}.json"));
    std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(&file, v.to_string()))
        .expect("target/bench");
    println!("wrote {}", file.display());
}
