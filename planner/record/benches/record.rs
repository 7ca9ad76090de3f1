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
    for i in 0..11 {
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
        // Interleaved repeats: an unrecorded run, a recorded run, and an empty recording of
        // the same scene (create, static world, layout, flush, close, no step); the cost per
        // step is the median over the repeats of (recorded - unrecorded - empty), which the
        // noise of a 2-core machine disturbs far less than a difference of minima.
        let repeats = 15;
        let mut plain = f64::INFINITY;
        let mut recorded = f64::INFINITY;
        let mut per_step = Vec::new();
        let mut steps = 0;
        let mut size = 0;
        for i in 0..repeats {
            let started = Instant::now();
            let r = sim::run(&scenario, algorithm, &params, |_| {});
            let t_plain = started.elapsed().as_secs_f64();
            plain = plain.min(t_plain);
            steps = r.iterations;
            let path = dir.join(format!("{}-{i}.rrd", scenario.name));
            let started = Instant::now();
            let setup = sim::planner_setup(&scenario, &params);
            let mut rec = Recorder::create(&path, "bench", &setup, algorithm).expect("recorder");
            let r = sim::run(&scenario, algorithm, &params, |s| {
                rec.step(s.step, s.time, s.position, s.heading, s.sensed, s.output)
                    .expect("record");
            });
            rec.finish(r.outcome.label(), &r.reason).expect("finish");
            let t_rec = started.elapsed().as_secs_f64();
            recorded = recorded.min(t_rec);
            size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let started = Instant::now();
            let empty = Recorder::create(&dir.join("empty.rrd"), "bench", &setup, algorithm)
                .expect("recorder");
            empty.finish("none", "no step").expect("finish");
            let t_empty = started.elapsed().as_secs_f64();
            per_step.push((t_rec - t_plain - t_empty) / steps as f64 * 1e6);
        }
        per_step.sort_by(f64::total_cmp);
        let per_step = per_step[per_step.len() / 2].max(0.0);
        plain_all += plain;
        rec_all += recorded;
        json_scenes.push(serde_json::json!({
            "name": scenario.name,
            "algorithm": algorithm.name(),
            "steps": steps,
            "unrecorded_us_per_step": plain / steps as f64 * 1e6,
            "recording_us_per_step": per_step,
            "file_bytes": size,
        }));
        println!(
            "| {} | {} | {steps} | {:.1} | {:.1} | {:.2}x | {:.1} | {} |",
            scenario.name,
            algorithm.name(),
            plain * 1e3,
            recorded * 1e3,
            recorded / plain,
            per_step,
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
    // Rerun's own encoding, alone: rows of one scalar (the smallest entity row there is) sent
    // as columns through a file recording, as the recorder sends them. What a row costs here
    // is the floor of what a recorded step costs for each entity it writes.
    println!();
    println!("Rerun's encoding alone (a file recording, columns of 1000 rows, best of 5):");
    println!("| entities a row | us per step | us per entity row |");
    println!("|---:|---:|---:|");
    let mut floor = Vec::new();
    let mut empty = 0.0;
    for entities in [0usize, 1, 4, 16] {
        let rows = 1000;
        let mut best = f64::INFINITY;
        for i in 0..5 {
            let path = dir.join(format!("floor-{entities}-{i}.rrd"));
            let started = Instant::now();
            let rec = re_sdk::RecordingStreamBuilder::new("apf-stack")
                .save(&path)
                .expect("recording");
            for e in 0..entities {
                let times = [
                    re_sdk::log::TimeColumn::new_sequence("step", 0..rows as i64),
                    re_sdk::log::TimeColumn::new_duration_secs(
                        "sim_time",
                        (0..rows).map(|r| r as f64 * 0.05),
                    ),
                ];
                let cols = re_sdk_types::archetypes::Scalars::update_fields()
                    .with_scalars((0..rows).map(|r| r as f64))
                    .columns_of_unit_batches()
                    .expect("columns");
                rec.send_columns(format!("plots/s{e}"), times, cols)
                    .expect("send");
            }
            rec.flush_blocking().expect("flush");
            drop(rec);
            best = best.min(started.elapsed().as_secs_f64());
        }
        if entities == 0 {
            empty = best;
            continue;
        }
        let per_step = ((best - empty) / rows as f64 * 1e6).max(0.0);
        println!(
            "| {entities} | {per_step:.2} | {:.3} |",
            per_step / entities as f64
        );
        floor.push(serde_json::json!({"entities": entities, "us_per_step": per_step}));
    }
    let _ = std::fs::remove_dir_all(&dir);
    write_json(
        "record",
        &serde_json::json!({"scenes": json_scenes, "fixed_ms": fixed * 1e3, "encoding_floor": floor}),
    );
}
