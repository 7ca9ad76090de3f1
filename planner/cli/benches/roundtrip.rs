//! The process stack's round trip (sensor -> planner -> command) against a raw iceoryx2
//! ping-pong of the same payload, measured in the same run.
//!
//! Both sides send what `sensor-sim` sends each step (an obstacle sample, then a pose sample,
//! then a notification) and wait in a `WaitSet` for the command answering it. The raw peer is
//! this binary re-executed as an echo (it answers at once, no planning); the stack peer is the
//! real `planner run` process planning with T-APF. Both peers run at once and are measured in
//! alternating blocks of steps, so both see the same machine. Prints mean, median and 99th percentile in
//! microseconds, the planner's own compute time, and the ratios.
//!
//! Run: `cargo bench -p planner-cli --bench roundtrip` (optionally `-- --steps N`).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use glam::DVec2;
use iceoryx2::prelude::*;
use planner::ids::{ProcessName, RunId};
use planner::world::{SensedObstacle, Shape};
use planner_bus::{
    self as bus, Bus, CommandSample, MapRect, MapSample, ObstacleSample, PoseSample, Receiver,
    Sender,
};

const ECHO_ENV: &str = "APF_ROUNDTRIP_ECHO";

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

fn main() {
    planner_app::init_logging();
    if let Ok(run_id) = std::env::var(ECHO_ENV) {
        echo(&run_id);
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    let steps = args
        .iter()
        .position(|a| a == "--steps")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000usize);
    let tag = std::process::id();
    let raw_id = format!("bench-raw-{tag}");
    let stack_id = format!("bench-stack-{tag}");
    let exe = std::env::current_exe().expect("bench executable");
    let raw_peer = Command::new(exe)
        .env(ECHO_ENV, &raw_id)
        .stdout(Stdio::null())
        .spawn()
        .expect("spawn the echo peer");
    let planner_peer = Command::new(env!("CARGO_BIN_EXE_planner"))
        .args([
            "run",
            "--run-id",
            &stack_id,
            "--run-dir",
            std::env::temp_dir().to_str().unwrap_or("/tmp"),
            "--algorithm",
            "apf",
        ])
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn planner run");
    let mut raw_session = Session::open(&raw_id, raw_peer);
    let mut stack_session = Session::open(&stack_id, planner_peer);
    // Warm up both, then alternate blocks so that both see the same machine.
    raw_session.block(200);
    stack_session.block(200);
    raw_session.reset();
    stack_session.reset();
    let rounds = 10;
    for _ in 0..rounds {
        raw_session.block(steps / rounds);
        stack_session.block(steps / rounds);
    }
    let raw = raw_session.close();
    let stack = stack_session.close();
    println!(
        "| round trip ({steps} steps, obstacle sample of {} KiB + pose) | mean (us) | median (us) | p99 (us) |",
        size_of::<ObstacleSample>() / 1024
    );
    println!("|---|---:|---:|---:|");
    println!(
        "| raw iceoryx2 ping-pong (echo peer) | {:.1} | {:.1} | {:.1} |",
        raw.mean, raw.median, raw.p99
    );
    println!(
        "| stack: sensor -> planner (T-APF) -> command | {:.1} | {:.1} | {:.1} |",
        stack.mean, stack.median, stack.p99
    );
    println!(
        "| of which planning (the planner's own step time) | {:.1} | | |",
        stack.compute
    );
    println!();
    println!(
        "stack / raw: {:.2}x; stack minus planning / raw: {:.2}x",
        stack.mean / raw.mean,
        (stack.mean - stack.compute) / raw.mean
    );
    write_json(
        "roundtrip",
        &serde_json::json!({
            "steps": steps,
            "raw_mean_us": raw.mean,
            "raw_p50_us": raw.median,
            "raw_p99_us": raw.p99,
            "stack_mean_us": stack.mean,
            "stack_p50_us": stack.median,
            "stack_p99_us": stack.p99,
            "planning_us": stack.compute,
        }),
    );
}

struct Figures {
    mean: f64,
    median: f64,
    p99: f64,
    compute: f64,
}

fn obstacles() -> Vec<SensedObstacle> {
    (0..3)
        .map(|i| SensedObstacle {
            id: i,
            shape: Shape::Circle {
                center: DVec2::new(30.0 + 20.0 * f64::from(i), 13.0),
                radius: 0.8,
            },
            velocity: DVec2::new(0.0, -0.1),
        })
        .collect()
}

/// The sensor side of one peer: map once, then per step obstacles + pose + notify, and wait
/// for the answer; the robot moves by the command so the planner sees a real run.
struct Session {
    peer: Child,
    _bus: Bus,
    map_pub: Sender<MapSample>,
    pose_pub: Sender<PoseSample>,
    obstacle_pub: Sender<ObstacleSample>,
    command_sub: Receiver<CommandSample>,
    sensed: Vec<SensedObstacle>,
    step: u64,
    x: DVec2,
    v: DVec2,
    times: Vec<f64>,
    compute: f64,
}

impl Session {
    fn open(run_id: &str, peer: Child) -> Session {
        let node =
            Bus::open(&RunId::new(run_id).expect("run id"), ProcessName::SensorSim).expect("node");
        let map_pub = node.sender(bus::MAP).expect("map sender");
        let pose_pub = node.sender(bus::POSE).expect("pose sender");
        let obstacle_pub = node.sender(bus::OBSTACLES).expect("obstacle sender");
        let command_sub = node.receiver(bus::COMMAND).expect("command receiver");
        let map = Box::new(MapSample {
            min: [0.0, 0.0],
            max: [2000.0, 20.0],
            start: [2.0, 10.0],
            goal: [1990.0, 10.0],
            radius: 0.25,
            max_speed: 1.0,
            goal_tolerance: 0.1,
            dt: 0.05,
            seed: 1,
            count: 0,
            overflow: 0,
            rects: [MapRect::default(); bus::MAP_CAPACITY],
        });
        map_pub.send(*map).expect("send map");
        Session {
            peer,
            _bus: node,
            map_pub,
            pose_pub,
            obstacle_pub,
            command_sub,
            sensed: obstacles(),
            step: 0,
            x: DVec2::new(2.0, 10.0),
            v: DVec2::ZERO,
            times: Vec::new(),
            compute: 0.0,
        }
    }

    fn reset(&mut self) {
        self.times.clear();
        self.compute = 0.0;
    }

    fn block(&mut self, steps: usize) {
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .expect("waitset");
        let _guard = waitset
            .attach_notification(self.command_sub.listener())
            .expect("attach");
        for _ in 0..steps {
            let step = self.step;
            let t = step as f64 * 0.05;
            let started = Instant::now();
            // As sensor-sim does: written in place in shared memory.
            let sensed = &self.sensed;
            self.obstacle_pub
                .send_in_place_quietly(|o: &mut ObstacleSample| o.fill(step, t, sensed))
                .expect("send obstacles");
            self.pose_pub
                .send(PoseSample {
                    sequence: step,
                    sim_time: t,
                    x: self.x.x,
                    y: self.x.y,
                    vx: self.v.x,
                    vy: self.v.y,
                    ..Default::default()
                })
                .expect("send pose");
            let answer = loop {
                let mut found = None;
                while let Some(c) = self.command_sub.receive().expect("receive") {
                    if c.answers == step {
                        found = Some(*c);
                    }
                }
                if let Some(c) = found {
                    break c;
                }
                self.map_pub.update_connections();
                self.pose_pub.update_connections();
                self.obstacle_pub.update_connections();
                let commands = &self.command_sub;
                waitset
                    .wait_and_process_once_with_timeout(
                        |_| {
                            commands.clear_events();
                            CallbackProgression::Continue
                        },
                        Duration::from_millis(50),
                    )
                    .expect("wait");
            };
            self.times.push(started.elapsed().as_secs_f64() * 1e6);
            self.compute += answer.compute_s * 1e6;
            self.v = DVec2::new(answer.vx, answer.vy);
            self.x += self.v * 0.05;
            self.step += 1;
        }
    }

    fn close(mut self) -> Figures {
        let _ = self.pose_pub.send(PoseSample {
            ended: planner::Outcome::Failed.into(),
            ..Default::default()
        });
        let _ = self.peer.wait();
        let mut times = std::mem::take(&mut self.times);
        times.sort_by(f64::total_cmp);
        let n = times.len() as f64;
        Figures {
            mean: times.iter().sum::<f64>() / n,
            median: times[times.len() / 2],
            p99: times[(times.len() * 99 / 100).min(times.len() - 1)],
            compute: self.compute / n,
        }
    }
}

/// The raw peer: answers every pose at once with a command, no planning.
fn echo(run_id: &str) {
    // The echo is a planner: the same node name, ports and settings as `planner run`.
    let node = Bus::open(&RunId::new(run_id).expect("run id"), ProcessName::Planner).expect("node");
    let pose_sub = node.receiver(bus::POSE).expect("pose receiver");
    let obstacle_sub = node.receiver(bus::OBSTACLES).expect("obstacle receiver");
    let command_pub = node.sender(bus::COMMAND).expect("command sender");
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .expect("waitset");
    let _guard = waitset
        .attach_notification(pose_sub.listener())
        .expect("attach");
    let mut count = 0;
    loop {
        // Read where it lies, as the planner does (no copy out of shared memory).
        if let Some(o) = obstacle_sub.latest().expect("receive") {
            count = o.count;
        }
        let mut pose = None;
        while let Some(p) = pose_sub.receive().expect("receive") {
            pose = Some(*p);
        }
        if let Some(p) = pose {
            if p.ended != 0 {
                return;
            }
            // Touch the obstacles as the planner would before answering.
            command_pub
                .send(CommandSample {
                    answers: p.sequence,
                    vx: f64::from(count.min(1)),
                    ..Default::default()
                })
                .expect("send");
        }
        waitset
            .wait_and_process_once_with_timeout(
                |_| {
                    pose_sub.clear_events();
                    CallbackProgression::Continue
                },
                Duration::from_millis(200),
            )
            .expect("wait");
    }
}
