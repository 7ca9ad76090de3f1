//! The APF control step against the number of obstacles (10, 100, 1 000, 10 000), at a
//! constant obstacle density, so a step that only looks at its neighbourhood stays flat.
//! The obstacles are the static map (behind the uniform-grid spatial index); the baseline,
//! measured in the same run, passes the same obstacles as sensed ones, which every query
//! scans in full.
//!
//! Run: `cargo bench -p planner --bench step`.

use std::time::Instant;

use glam::DVec2;
use planner::params::Params;
use planner::world::SensedObstacle;
use planner::world::{Bounds, Shape};
use planner::{Algorithm, Observation, Planner, PlannerSetup, StepOutput};
use rand::{Rng, SeedableRng};

/// Obstacles per square metre.
const DENSITY: f64 = 0.05;

fn world(n: usize) -> (Bounds, Vec<Shape>) {
    let side = (n as f64 / DENSITY).sqrt();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(n as u64);
    let centre = DVec2::splat(side / 2.0);
    let mut shapes = Vec::with_capacity(n);
    while shapes.len() < n {
        let c = DVec2::new(rng.random_range(0.0..side), rng.random_range(0.0..side));
        // Keep the robot's own spot clear.
        if (c - centre).length() < 1.5 {
            continue;
        }
        shapes.push(Shape::Circle {
            center: c,
            radius: 0.3,
        });
    }
    (
        Bounds {
            min: DVec2::ZERO,
            max: DVec2::splat(side),
        },
        shapes,
    )
}

fn time_steps(
    algorithm: Algorithm,
    setup: PlannerSetup,
    sensed: &[SensedObstacle],
    x: DVec2,
) -> f64 {
    let mut planner = Planner::new(algorithm, setup);
    let mut out = StepOutput::default();
    let steps = 2000;
    let started = Instant::now();
    for k in 0..steps {
        let obs = Observation {
            step: k,
            time: k as f64 * 0.05,
            // Small moves so nothing is cached by position and eq. 6 stays quiet.
            position: x + DVec2::new((k % 7) as f64 * 0.01, 0.0),
            velocity: DVec2::ZERO,
            heading: 0.0,
            twist: Default::default(),
            obstacles: sensed,
            scan: None,
        };
        planner.step_into(&obs, &mut out);
    }
    started.elapsed().as_secs_f64() * 1e6 / steps as f64
}

fn main() {
    println!(
        "| obstacles | world side (m) | indexed static map (us/step) | sensed, scanned in full (us/step) | ratio |"
    );
    println!("|---:|---:|---:|---:|---:|");
    let mut first = None;
    for n in [10usize, 100, 1_000, 10_000] {
        let (bounds, shapes) = world(n);
        let x = (bounds.min + bounds.max) / 2.0;
        let setup = |static_map: Vec<Shape>| PlannerSetup {
            bounds,
            static_map,
            map_cell: None,
            goal: bounds.max - DVec2::splat(1.0),
            radius: 0.25,
            footprint: None,
            max_speed: 1.0,
            goal_tolerance: 0.1,
            dt: 0.05,
            drive: None,
            params: Params::default(),
        };
        let indexed = time_steps(Algorithm::Apf, setup(shapes.clone()), &[], x);
        let sensed: Vec<SensedObstacle> = shapes
            .iter()
            .enumerate()
            .map(|(i, s)| SensedObstacle {
                id: i as u32,
                shape: s.clone(),
                velocity: DVec2::ZERO,
            })
            .collect();
        let scanned = time_steps(Algorithm::Apf, setup(Vec::new()), &sensed, x);
        let base = *first.get_or_insert(indexed);
        println!(
            "| {n} | {:.0} | {indexed:.2} ({:.2}x the 10-obstacle step) | {scanned:.2} | {:.1}x |",
            bounds.max.x,
            indexed / base,
            scanned / indexed
        );
    }
}
