//! The cost of recording: the same in-process runs unrecorded and recorded to a Rerun file
//! (`planner plan` and `planner plan --rrd`), measured in the same run, best of several.
//!
//! Run: `cargo bench -p planner --bench record`.

use std::path::Path;
use std::time::Instant;

use planner::Algorithm;
use planner::params::Params;
use planner::sim;
use planner::world::Scenario;
use planner_record::Recorder;

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/scenarios");
    let cases = [
        ("local-minima/u-trap.toml", Algorithm::Contour),
        ("dynamic/crowd.toml", Algorithm::Hybrid),
        ("movingai/arena2-detour.toml", Algorithm::Hybrid),
        ("local-minima/fig4-pocket.toml", Algorithm::ImApf),
    ];
    let params = Params::default();
    let dir = std::env::temp_dir().join(format!("apf-record-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    // The fixed cost of a recording: create the file, log the static world and the layout,
    // flush and close, with no step.
    let scenario = Scenario::load(&root.join("local-minima/u-trap.toml")).expect("scenario");
    let setup = sim::planner_setup(&scenario, &params);
    let mut fixed = f64::INFINITY;
    for i in 0..5 {
        let started = Instant::now();
        let rec = Recorder::create(
            &dir.join(format!("empty-{i}.rrd")),
            "bench",
            &setup,
            Algorithm::Contour,
        )
        .expect("recorder");
        rec.finish("none", "no step").expect("finish");
        fixed = fixed.min(started.elapsed().as_secs_f64());
    }
    println!(
        "| scene | algorithm | steps | unrecorded (ms/run) | recorded (ms/run) | ratio | recording per step (us) | file (KiB) |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    let (mut plain_all, mut rec_all) = (0.0, 0.0);
    let mut json_scenes = Vec::new();
    for (file, algorithm) in cases {
        let scenario = Scenario::load(&root.join(file)).expect("shipped scenario");
        let repeats = 5;
        let mut plain = f64::INFINITY;
        let mut recorded = f64::INFINITY;
        let mut steps = 0;
        let mut size = 0;
        for i in 0..repeats {
            let started = Instant::now();
            let r = sim::run(&scenario, algorithm, &params, |_| {});
            plain = plain.min(started.elapsed().as_secs_f64());
            steps = r.iterations;
            let path = dir.join(format!("{}-{i}.rrd", scenario.name));
            let started = Instant::now();
            let setup = sim::planner_setup(&scenario, &params);
            let mut rec = Recorder::create(&path, "bench", &setup, algorithm).expect("recorder");
            let r = sim::run(&scenario, algorithm, &params, |s| {
                rec.step(s.step, s.time, s.position, s.sensed, s.output)
                    .expect("record");
            });
            rec.finish(r.outcome.label(), &r.reason).expect("finish");
            recorded = recorded.min(started.elapsed().as_secs_f64());
            size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        }
        plain_all += plain;
        rec_all += recorded;
        json_scenes.push(serde_json::json!({
            "name": scenario.name,
            "algorithm": algorithm.name(),
            "steps": steps,
            "unrecorded_us_per_step": plain / steps as f64 * 1e6,
            "recording_us_per_step": ((recorded - plain - fixed) / steps as f64 * 1e6).max(0.0),
            "file_bytes": size,
        }));
        println!(
            "| {} | {} | {steps} | {:.1} | {:.1} | {:.2}x | {:.1} | {} |",
            scenario.name,
            algorithm.name(),
            plain * 1e3,
            recorded * 1e3,
            recorded / plain,
            ((recorded - plain - fixed) / steps as f64 * 1e6).max(0.0),
            size / 1024
        );
    }
    println!(
        "| all | | | {:.1} | {:.1} | {:.2}x | | |",
        plain_all * 1e3,
        rec_all * 1e3,
        rec_all / plain_all
    );
    println!();
    println!(
        "fixed cost of a recording (create, static world, layout, flush, close): {:.1} ms",
        fixed * 1e3
    );
    let _ = std::fs::remove_dir_all(&dir);
    write_json(
        "record",
        &serde_json::json!({"scenes": json_scenes, "fixed_ms": fixed * 1e3}),
    );
}
