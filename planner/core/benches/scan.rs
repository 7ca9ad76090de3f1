//! The laser's ray casting (720 beams over 270 degrees, the BARN Jackal's scanner) and the
//! obstacle layer's update from a scan, per control step, against today's shape-sensor step
//! measured in the same run: the hybrid's control step handed the obstacles' exact shapes.
//! (The planners' step on the layer is issue 26's next part.) Two worlds: a generated BARN-like world (a few
//! hundred cylinders) and a generated indoor building (a ROS map: walls and furniture as
//! rectangles). Prints a table and writes `target/bench/scan.json`.
//!
//! Run: `cargo bench -p planner --bench scan`.

use std::path::Path;
use std::time::Instant;

use glam::DVec2;
use planner::global::{LayerParams, ScanLayer, Tracker, TrackerParams};
use planner::params::Params;
use planner::world::laser::{Laser, LaserSpec, Scan};
use planner::world::{Geom, Scenario, SensedObstacle};
use planner::{Algorithm, Observation, Planner, StepOutput};
use rand::SeedableRng;

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

/// Scans (and steps) timed per world.
const STEPS: usize = 2000;

fn scenarios() -> Vec<(&'static str, Scenario)> {
    let barn = planner::generate::barn_like(1, 0);
    let barn = Scenario::parse(&barn, Path::new("barn-like-000.toml")).expect("generated");
    let dir = std::env::temp_dir().join(format!("scan-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let indoor = planner::generate::indoor(1, 0);
    std::fs::write(dir.join("indoor-000.pgm"), &indoor.pgm).expect("pgm");
    std::fs::write(dir.join("indoor-000.yaml"), &indoor.yaml).expect("yaml");
    let path = dir.join("indoor-000.toml");
    std::fs::write(&path, &indoor.toml).expect("toml");
    let indoor = Scenario::load(&path).expect("generated");
    let _ = std::fs::remove_dir_all(&dir);
    vec![("barn-like", barn), ("indoor", indoor)]
}

fn main() {
    println!(
        "| world | static shapes | ray casting, 720 beams (us/scan) | obstacle layer update (us/scan) | shape step: hybrid on exact shapes (us/step) | laser step: perception and hybrid on the scan (us/step) | ratio of casting and the laser step to the shape step |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let mut json = Vec::new();
    for (name, s) in scenarios() {
        let statics: Vec<Geom> = s.static_obstacles().iter().filter_map(Geom::new).collect();
        let n = statics.len();
        let mut laser = Laser::new(LaserSpec::jackal(), s.bounds, statics);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ranges = vec![0f32; LaserSpec::jackal().beams];
        // Poses along the straight line from start to goal, turning as they go.
        let pose = |k: usize| {
            let t = k as f64 / STEPS as f64;
            (
                s.robot.start.lerp(s.robot.goal, t),
                t * std::f64::consts::TAU,
            )
        };
        laser.scan(pose(0).0, 0.0, &[], &mut rng, &mut ranges);
        let started = Instant::now();
        let mut sum = 0.0f64;
        for k in 0..STEPS {
            let (x, h) = pose(k);
            laser.scan(x, h, &[], &mut rng, &mut ranges);
            sum += f64::from(ranges[360]);
        }
        let scan_us = started.elapsed().as_secs_f64() * 1e6 / STEPS as f64;
        std::hint::black_box(sum);
        // The obstacle layer's update from each scan (marking and ray-traced clearing).
        let spec = LaserSpec::jackal();
        let mut layer = ScanLayer::new(&s.bounds, 0.05, LayerParams::default());
        let scans: Vec<Vec<f32>> = (0..64)
            .map(|k| {
                let (x, h) = pose(k * STEPS / 64);
                laser.scan(x, h, &[], &mut rng, &mut ranges);
                ranges.clone()
            })
            .collect();
        let started = Instant::now();
        for k in 0..STEPS {
            let (x, h) = pose(k / 64 * 64);
            layer.update(
                &Scan::of(&spec, k as f64 * 0.05, x, h, &scans[k % 64]),
                |_| false,
            );
        }
        let layer_us = started.elapsed().as_secs_f64() * 1e6 / STEPS as f64;
        // Today's step: the hybrid given the static obstacles as exact shapes.
        let sensed: Vec<SensedObstacle> = s
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| SensedObstacle {
                id: i as u32,
                shape: o.shape.clone(),
                velocity: DVec2::ZERO,
            })
            .collect();
        let setup = planner::sim::planner_setup(&s, &Params::default());
        let mut p = Planner::new(Algorithm::Hybrid, setup);
        let mut out = StepOutput::default();
        let started = Instant::now();
        for k in 0..STEPS {
            let obs = Observation {
                step: k as u64,
                time: k as f64 * s.sim.dt,
                position: s.robot.start + DVec2::new((k % 7) as f64 * 0.01, 0.0),
                velocity: DVec2::ZERO,
                heading: s.robot.heading,
                twist: Default::default(),
                obstacles: &sensed,
                scan: None,
            };
            p.step_into(&obs, &mut out);
        }
        let step_us = started.elapsed().as_secs_f64() * 1e6 / STEPS as f64;
        // The laser's step: the same hybrid told one of the scans above, its perception (the
        // layer's update, the tracker, the cells as obstacles) and its step on what it made.
        let setup = planner::sim::planner_setup(&s, &Params::default());
        let mut p = Planner::new(Algorithm::Hybrid, setup);
        let spec = LaserSpec::jackal();
        let started = Instant::now();
        for k in 0..STEPS {
            let x = s.robot.start + DVec2::new((k % 7) as f64 * 0.01, 0.0);
            let t = k as f64 * s.sim.dt;
            let obs = Observation {
                step: k as u64,
                time: t,
                position: x,
                velocity: DVec2::ZERO,
                heading: s.robot.heading,
                twist: Default::default(),
                obstacles: &[],
                scan: Some(Scan::of(&spec, t, x, s.robot.heading, &scans[0])),
            };
            p.step_into(&obs, &mut out);
        }
        let laser_step_us = started.elapsed().as_secs_f64() * 1e6 / STEPS as f64;
        println!(
            "| {name} | {n} | {scan_us:.1} | {layer_us:.1} | {step_us:.1} | {laser_step_us:.1} | {:.2} |",
            (scan_us + laser_step_us) / step_us
        );
        json.push(serde_json::json!({
            "world": name,
            "static_shapes": n,
            "ray_cast_720_us": scan_us,
            "layer_update_us": layer_us,
            "shape_step_us": step_us,
            "laser_step_us": laser_step_us,
            "ratio": (scan_us + laser_step_us) / step_us,
        }));
    }
    let tracking = tracking_error();
    write_json(
        "scan",
        &serde_json::json!({ "worlds": json, "tracking": tracking }),
    );
}

/// The tracker's error on the shipped `movers` scenes: the robot driven straight from start to
/// goal at its top speed (the planner's path does not matter to the error), a scan each step
/// (the Jackal's laser at the scene's `dt`), the static obstacles masked, each true mover
/// within 2.5 m and in view matched to the nearest track within 0.5 m that has been seen in
/// five scans or more.
fn tracking_error() -> serde_json::Value {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/scenarios/movers");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("the movers suite")
        .map(|e| e.expect("entry").path())
        .collect();
    files.sort();
    let spec = LaserSpec::jackal();
    let (mut pos_err, mut vel_err) = (Vec::new(), Vec::new());
    let (mut visible, mut matched) = (0usize, 0usize);
    for f in &files {
        let s = Scenario::load(f).expect("a shipped scene");
        let statics: Vec<Geom> = s.static_obstacles().iter().filter_map(Geom::new).collect();
        let mut laser = Laser::new(spec, s.bounds, statics.clone());
        let mut tracker = Tracker::new(TrackerParams::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ranges = vec![0f32; spec.beams];
        let to_goal = s.robot.goal - s.robot.start;
        let heading = to_goal.to_angle();
        let steps = (to_goal.length() / (s.robot.max_speed * s.sim.dt)) as usize;
        for k in 0..steps {
            let t = k as f64 * s.sim.dt;
            let x = s.robot.start + to_goal.normalize() * s.robot.max_speed * t;
            let movers: Vec<(Geom, DVec2, DVec2)> = s
                .obstacles
                .iter()
                .filter(|o| o.is_moving())
                .filter_map(|o| {
                    let (d, v) = o.motion_at(t, &s.bounds);
                    let shape = o.shape.translated(d);
                    Some((Geom::new(&shape)?, shape.center(), v))
                })
                .collect();
            let geoms: Vec<Geom> = movers.iter().map(|m| m.0.clone()).collect();
            laser.scan(x, heading, &geoms, &mut rng, &mut ranges);
            let known = |p: DVec2| {
                s.bounds.separation(p).distance < 0.05
                    || statics.iter().any(|g| g.separation(p).distance < 0.05)
            };
            tracker.update(&Scan::of(&spec, t, x, heading, &ranges), |p| !known(p));
            for (_, c, v) in &movers {
                let rel = *c - x;
                let in_view = rel.length() < 2.5
                    && planner::world::unicycle::wrap(rel.to_angle() - heading).abs()
                        < 0.5 * spec.fov;
                if !in_view {
                    continue;
                }
                visible += 1;
                if let Some(tr) = tracker
                    .tracks()
                    .iter()
                    .filter(|tr| tr.hits >= 5 && (tr.position - *c).length() < 0.5)
                    .min_by(|a, b| {
                        (a.position - *c)
                            .length()
                            .total_cmp(&(b.position - *c).length())
                    })
                {
                    matched += 1;
                    pos_err.push((tr.position - *c).length());
                    vel_err.push((tr.velocity - *v).length());
                }
            }
        }
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        let p95 = v.get(v.len() * 95 / 100).copied().unwrap_or(f64::NAN);
        (mean, p95)
    };
    let (pm, p95) = stats(&mut pos_err);
    let (vm, v95) = stats(&mut vel_err);
    println!();
    println!(
        "| movers scenes | mover-steps in view within 2.5 m | tracked | position error, mean / 95th (m) | velocity error, mean / 95th (m/s) |"
    );
    println!("|---:|---:|---:|---:|---:|");
    println!(
        "| {} | {visible} | {matched} ({:.0} %) | {pm:.3} / {p95:.3} | {vm:.3} / {v95:.3} |",
        files.len(),
        100.0 * matched as f64 / visible.max(1) as f64
    );
    serde_json::json!({
        "scenes": files.len(),
        "visible": visible,
        "tracked": matched,
        "position_error_mean_m": pm,
        "position_error_p95_m": p95,
        "velocity_error_mean_mps": vm,
        "velocity_error_p95_mps": v95,
    })
}
