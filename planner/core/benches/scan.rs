//! The laser's ray casting (720 beams over 270 degrees, the BARN Jackal's scanner), the
//! obstacle layer's update from a scan, the whole perception (layer, tracker, the obstacles it
//! passes on) and the hybrid's step on it, per control step, against today's shape-sensor
//! step measured in the same run: the hybrid's control step handed the obstacles' exact
//! shapes.
//! Two worlds: a generated BARN-like world (a few
//! hundred cylinders) and a generated indoor building (a ROS map: walls and furniture as
//! rectangles). Prints a table and writes `target/bench/scan.json`.
//!
//! Run: `cargo bench -p planner --bench scan`.

use std::path::Path;
use std::time::Instant;

use glam::DVec2;
use planner::global::{LayerParams, Perception, ScanLayer, Tracker, TrackerParams};
use planner::params::{Params, PerceptionParams};
use planner::world::laser::{Laser, LaserSpec, Scan};
use planner::world::{Environment, Geom, Scenario, SensedObstacle, Twist};
use planner::{Algorithm, Observation, Planner, StepOutput};
use rand::SeedableRng;

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

/// Scans (and steps) timed per world: the first of the hybrid's run.
const STEPS: usize = 2000;
/// Times each measure is taken (the median is reported).
const REPEATS: usize = 5;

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
        "| world | static shapes | ray casting, 720 beams (us/scan) | obstacle layer update (us/scan) | perception: layer, tracker, obstacles out (us/scan) | shape step: hybrid on exact shapes (us/step) | laser step: perception and hybrid on the scan (us/step) | ratio of casting and the laser step to the shape step |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut json = Vec::new();
    for (name, s) in scenarios() {
        let statics: Vec<Geom> = s.static_obstacles().iter().filter_map(Geom::new).collect();
        let n = statics.len();
        let spec = LaserSpec::jackal();
        // The hybrid's own run through the world, once with each sensor: the steps replayed
        // below are the poses it drove, the scans it took and the shapes it was told.
        let shapes = recorded(&s, None);
        let lasered = recorded(&s, Some(spec));
        let mut laser = Laser::new(spec, s.bounds, statics);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ranges = vec![0f32; spec.beams];
        let cast = || {
            let started = Instant::now();
            let mut sum = 0.0f64;
            for r in &lasered {
                laser.scan(r.position, r.heading, &[], &mut rng, &mut ranges);
                sum += f64::from(ranges[360]);
            }
            std::hint::black_box(sum);
            per_step(started, lasered.len())
        };
        // The obstacle layer's update from each scan (marking and ray-traced clearing).
        let layer = || {
            let mut layer = ScanLayer::new(&s.bounds, 0.05, LayerParams::default());
            let started = Instant::now();
            for r in &lasered {
                layer.update(&r.scan(&spec), |_| false);
            }
            per_step(started, lasered.len())
        };
        // The perception alone, as the planner runs it (the layer, the tracker, the known
        // map (the grid map's cells; the world's shapes are the laser's to find) watched where
        // it is a grid, the obstacles it passes on).
        let setup = planner::sim::planner_setup(&s, &Params::default());
        let env = Environment::new(s.bounds, setup.static_map.clone());
        let perception = || {
            let mut perception = Perception::new(&env, PerceptionParams::default())
                .watching_map(&env, setup.map_cell);
            let mut perceived = Vec::new();
            let started = Instant::now();
            for r in &lasered {
                perception.update(&r.scan(&spec), &env, &mut perceived);
            }
            std::hint::black_box(perceived.len());
            per_step(started, lasered.len())
        };
        // Today's step: the hybrid told the exact shapes its run was told; the laser's step:
        // the hybrid told its run's scans (its perception, then its step on what that made).
        let step = || replayed(&s, &shapes, None);
        let laser_step = || replayed(&s, &lasered, Some(spec));
        let [scan_us, layer_us, perception_us, step_us, laser_step_us] = medians([
            as_dyn(cast),
            as_dyn(layer),
            as_dyn(perception),
            as_dyn(step),
            as_dyn(laser_step),
        ]);
        println!(
            "| {name} | {n} | {scan_us:.1} | {layer_us:.1} | {perception_us:.1} | {step_us:.1} | {laser_step_us:.1} | {:.2} |",
            (scan_us + laser_step_us) / step_us
        );
        json.push(serde_json::json!({
            "world": name,
            "static_shapes": n,
            "ray_cast_720_us": scan_us,
            "layer_update_us": layer_us,
            "perception_us": perception_us,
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

/// Each measure taken [`REPEATS`] times, in turn with the others (a machine's speed
/// drifts over a run), and the median of each.
fn medians<const N: usize>(mut measures: [Box<dyn FnMut() -> f64 + '_>; N]) -> [f64; N] {
    let mut taken = [[0.0; REPEATS]; N];
    for r in 0..REPEATS {
        for (row, f) in taken.iter_mut().zip(measures.iter_mut()) {
            row[r] = f();
        }
    }
    taken.map(|mut t| {
        t.sort_by(f64::total_cmp);
        t[REPEATS / 2]
    })
}

fn as_dyn<'a>(f: impl FnMut() -> f64 + 'a) -> Box<dyn FnMut() -> f64 + 'a> {
    Box::new(f)
}

/// One step of a recorded run: the pose, what the robot was doing, and what it sensed.
struct Recorded {
    time: f64,
    position: DVec2,
    heading: f64,
    velocity: DVec2,
    twist: Twist,
    ranges: Vec<f32>,
    sensed: Vec<SensedObstacle>,
}

impl Recorded {
    fn scan<'a>(&'a self, spec: &LaserSpec) -> Scan<'a> {
        Scan::of(spec, self.time, self.position, self.heading, &self.ranges)
    }
}

/// The hybrid's run through `s` with the shape sensor (`laser` none) or that laser: each
/// step's pose, the velocity and twist it drove there with (the step before's command) and
/// what it sensed, for at most `STEPS` steps.
fn recorded(s: &Scenario, laser: Option<LaserSpec>) -> Vec<Recorded> {
    let mut s = s.clone();
    if laser.is_some() {
        s.sensor.laser = laser;
    }
    let mut out: Vec<Recorded> = Vec::new();
    let mut last = (DVec2::ZERO, Twist::default());
    planner::sim::run(&s, Algorithm::Hybrid, &Params::default(), |r| {
        if out.len() < STEPS {
            out.push(Recorded {
                time: r.time,
                position: r.position,
                heading: r.heading,
                velocity: last.0,
                twist: last.1,
                ranges: r.scan.map(|s| s.ranges.to_vec()).unwrap_or_default(),
                sensed: if r.scan.is_some() {
                    Vec::new()
                } else {
                    r.sensed.to_vec()
                },
            });
        }
        last = (r.output.velocity, r.output.twist.unwrap_or_default());
    });
    out
}

/// A fresh hybrid stepped through a recorded run (its scans with `laser`, else its shapes):
/// microseconds a step.
fn replayed(s: &Scenario, run: &[Recorded], laser: Option<LaserSpec>) -> f64 {
    let setup = planner::sim::planner_setup(s, &Params::default());
    let mut p = Planner::new(Algorithm::Hybrid, setup);
    let mut out = StepOutput::default();
    let started = Instant::now();
    for (k, r) in run.iter().enumerate() {
        let obs = Observation {
            step: k as u64,
            time: r.time,
            position: r.position,
            velocity: r.velocity,
            heading: r.heading,
            twist: r.twist,
            obstacles: &r.sensed,
            scan: laser.as_ref().map(|spec| r.scan(spec)),
        };
        p.step_into(&obs, &mut out);
    }
    per_step(started, run.len())
}

fn per_step(started: Instant, steps: usize) -> f64 {
    started.elapsed().as_secs_f64() * 1e6 / steps.max(1) as f64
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
