//! Replanning among hundreds of cylinders: the exact shortest path on BARN-like worlds (the
//! lazy A* on the tangent graph against the whole graph, every bitangent checked, then
//! Dijkstra, measured in the same run), and the hybrid's control steps in closed loop on the
//! same worlds (mean, worst, and the worst step that replanned).
//!
//! The worlds are `planner generate barn-like` instances (seed 21, never used for any choice):
//! BARN's lattice of 0.15 m cylinders, 180-365 of them, its task and its disc robot. The BARN
//! worlds themselves are measured by `planner bench` (the README's BARN table).
//!
//! Run: `cargo bench -p planner --bench replan` (`-- --quick` for 5 worlds).

use std::path::Path;
use std::time::Instant;

use planner::params::Params;
use planner::world::{Scenario, full_graph_shortest_length, shortest_path};
use planner::{Algorithm, Outcome};
use serde_json::json;

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

const SEED: u64 = 21;

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let worlds = if quick { 5 } else { 20 };
    let params = Params::default();
    println!(
        "| world | cylinders | lazy A* (ms) | full graph (ms) | speed-up | hybrid: outcome | steps | mean step (ms) | worst step (ms) | replans | worst replan step (ms) |"
    );
    println!("|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|");
    let mut rows = Vec::new();
    let (mut lazy_all, mut full_all, mut mismatches) = (0.0, 0.0, 0);
    let (mut worst_step, mut worst_replan, mut reached) = (0.0f64, 0.0f64, 0);
    for index in 0..worlds {
        let text = planner::generate::barn_like(SEED, index);
        let scenario =
            Scenario::parse(&text, Path::new("barn-like.toml")).expect("a generated scenario");
        let shapes = scenario.static_obstacles();
        let (r, start, goal) = (
            scenario.robot.radius,
            scenario.robot.start,
            scenario.robot.goal,
        );
        // The best of a few repetitions: the figure of the search, not of the machine's noise.
        let time = |f: &dyn Fn() -> Option<f64>, reps: usize| {
            let mut best = f64::INFINITY;
            let mut length = None;
            for _ in 0..reps {
                let started = Instant::now();
                length = f();
                best = best.min(started.elapsed().as_secs_f64());
            }
            (best, length)
        };
        let (lazy_s, lazy) = time(
            &|| shortest_path(&scenario.bounds, &shapes, r, start, goal).map(|p| p.length),
            5,
        );
        let (full_s, full) = time(
            &|| full_graph_shortest_length(&scenario.bounds, &shapes, r, start, goal),
            2,
        );
        let same = match (lazy, full) {
            (Some(a), Some(b)) => (a - b).abs() < 1e-9,
            (None, None) => true,
            _ => false,
        };
        mismatches += usize::from(!same);
        lazy_all += lazy_s;
        full_all += full_s;
        let report = planner::sim::run(&scenario, Algorithm::Hybrid, &params, |_| {});
        reached += usize::from(report.outcome == Outcome::Reached);
        worst_step = worst_step.max(report.max_step_s);
        worst_replan = worst_replan.max(report.max_replan_step_s);
        let mean_step = report.compute_s / report.iterations.max(1) as f64;
        println!(
            "| barn-like-{index:03} | {} | {:.3} | {:.2} | {:.0}x | {} | {} | {:.3} | {:.3} | {} | {:.3} |",
            shapes.len(),
            1e3 * lazy_s,
            1e3 * full_s,
            full_s / lazy_s,
            report.outcome.label(),
            report.iterations,
            1e3 * mean_step,
            1e3 * report.max_step_s,
            report.replans,
            1e3 * report.max_replan_step_s,
        );
        rows.push(json!({
            "world": format!("barn-like-{index:03}"),
            "cylinders": shapes.len(),
            "lazy_ms": 1e3 * lazy_s,
            "full_graph_ms": 1e3 * full_s,
            "same_length": same,
            "outcome": report.outcome.label(),
            "steps": report.iterations,
            "mean_step_ms": 1e3 * mean_step,
            "worst_step_ms": 1e3 * report.max_step_s,
            "replans": report.replans,
            "worst_replan_step_ms": 1e3 * report.max_replan_step_s,
        }));
    }
    println!(
        "\nshortest path: lazy A* {:.3} ms a world against the full graph's {:.2} ms ({:.0}x); {mismatches} length mismatches",
        1e3 * lazy_all / worlds as f64,
        1e3 * full_all / worlds as f64,
        full_all / lazy_all
    );
    println!(
        "hybrid: {reached} of {worlds} reached; worst control step {:.3} ms, worst replanning step {:.3} ms",
        1e3 * worst_step,
        1e3 * worst_replan
    );
    write_json(
        "replan",
        &json!({
            "seed": SEED,
            "worlds": rows,
            "lazy_mean_ms": 1e3 * lazy_all / worlds as f64,
            "full_graph_mean_ms": 1e3 * full_all / worlds as f64,
            "speedup": full_all / lazy_all,
            "mismatches": mismatches,
            "hybrid_reached": reached,
            "hybrid_worst_step_ms": 1e3 * worst_step,
            "hybrid_worst_replan_step_ms": 1e3 * worst_replan,
        }),
    );
}
