//! The process stack's round trip (sensor -> planner -> command) against a raw iceoryx2
//! ping-pong of the same payload, measured side by side in one run, in three set-ups:
//!
//! - **free**: the peers where the scheduler puts them (as a stack runs by default);
//! - **one core**: the sensor side and both peers pinned to CPU 0, so that every wake-up is a
//!   context switch on that core and never a wake-up of an idle other CPU;
//! - **spin**: the low-latency mode (`planner run --spin-us`, the sensor side spinning the
//!   same budget before blocking) against the floor: a raw pair that busy-polls and never
//!   notifies.
//!
//! Both sides send what `sensor-sim` sends each step (an obstacle sample written in place, a
//! pose, a notification) and wait for the command answering it. The raw peer is this binary
//! re-executed as an echo (it answers at once, no planning); the stack peer is the real
//! `planner run` planning with T-APF. In each set-up both peers run at once and are measured in
//! alternating blocks, so both see the same machine. Printed: mean, median, p99 (us), where the
//! time goes (the sensor side's stages, and for the raw echo each direction's wake-up), and the
//! CPU time per step of each side (`/proc/<pid>/schedstat`). Written:
//! `target/bench/roundtrip.json`.
//!
//! Run: `cargo bench -p planner-cli --bench roundtrip` (optionally `-- --steps N`).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use glam::DVec2;
use iceoryx2::prelude::*;
use nix::sched::{CpuSet, sched_getaffinity, sched_setaffinity};
use nix::unistd::Pid;
use planner::ids::{ProcessName, RunId};
use planner::world::{SensedObstacle, Shape};
use planner_bus::{
    self as bus, Bus, CommandSample, MapRect, MapSample, ObstacleSample, PoseSample, Receiver,
    Sender,
};

const ECHO_ENV: &str = "APF_ROUNDTRIP_ECHO";
const ECHO_POLL_ENV: &str = "APF_ROUNDTRIP_ECHO_POLL";
/// The low-latency mode's spin budget in the spin set-up (us).
const SPIN_US: u32 = 2000;

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

fn main() {
    planner_app::init_logging();
    if let Ok(run_id) = std::env::var(ECHO_ENV) {
        echo(&run_id, std::env::var_os(ECHO_POLL_ENV).is_some());
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    let steps = args
        .iter()
        .position(|a| a == "--steps")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000usize);
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "round trip, {steps} steps per peer and set-up, obstacle sample of {} KiB + pose; {cpus} CPUs",
        size_of::<ObstacleSample>() / 1024
    );
    println!();
    let free = pair(steps, Setup::Free);
    let one = pair(steps, Setup::OneCore);
    let spin = if cpus >= 2 {
        Some(pair(steps, Setup::Spin))
    } else {
        println!("(the spin set-up needs two CPUs: skipped)");
        None
    };
    println!(
        "| set-up | peer | mean (us) | median (us) | p99 (us) | CPU per step, sensor side + peer (us) |"
    );
    println!("|---|---|---:|---:|---:|---:|");
    let mut rows = vec![("free", &free), ("one core", &one)];
    if let Some(s) = &spin {
        rows.push(("spin", s));
    }
    for (name, (raw, stack)) in &rows {
        for (peer, f) in [("raw", raw), ("stack", stack)] {
            println!(
                "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} + {:.1} |",
                if peer == "raw" {
                    if *name == "spin" {
                        "raw pair, busy polling, no notification (the floor)"
                    } else {
                        "raw iceoryx2 ping-pong (echo peer)"
                    }
                } else if *name == "spin" {
                    "stack, low-latency mode (planner run --spin-us 2000)"
                } else {
                    "stack: sensor -> planner (T-APF) -> command"
                },
                f.mean,
                f.median,
                f.p99,
                f.own_cpu,
                f.peer_cpu
            );
        }
    }
    println!();
    for (name, (raw, stack)) in &rows {
        println!(
            "{name}: stack / raw median {:.2}x, p99 {:.2}x; planning {:.2} us a step",
            stack.median / raw.median,
            stack.p99 / raw.p99,
            stack.compute
        );
    }
    println!();
    println!("where the time goes (medians, us):");
    println!(
        "| set-up | peer | write obstacles | publish pose + notify | wait for the answer | of which: pose -> peer awake | peer awake -> answer seen |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|");
    for (name, (raw, stack)) in &rows {
        for (peer, f) in [("raw", raw), ("stack", stack)] {
            let legs = if peer == "raw" && *name != "spin" {
                format!("{:.1} | {:.1}", f.leg_to_peer, f.leg_back)
            } else {
                "- | -".into()
            };
            println!(
                "| {name} | {peer} | {:.1} | {:.1} | {:.1} | {legs} |",
                f.stage_obstacles, f.stage_pose, f.stage_wait
            );
        }
    }
    let mut json = serde_json::json!({
        "steps": steps,
        "cpus": cpus,
        "raw_p50_us": one.0.median,
        "raw_p99_us": one.0.p99,
        "stack_p50_us": one.1.median,
        "stack_p99_us": one.1.p99,
        "raw_mean_us": one.0.mean,
        "stack_mean_us": one.1.mean,
        "planning_us": one.1.compute,
        "free_raw_p50_us": free.0.median,
        "free_raw_p99_us": free.0.p99,
        "free_stack_p50_us": free.1.median,
        "free_stack_p99_us": free.1.p99,
        "one_core_raw_p50_us": one.0.median,
        "one_core_stack_p50_us": one.1.median,
        "raw_wake_to_peer_us": one.0.leg_to_peer,
        "raw_wake_back_us": one.0.leg_back,
        "free_raw_wake_to_peer_us": free.0.leg_to_peer,
        "free_raw_wake_back_us": free.0.leg_back,
        "block_cpu_us_per_step": one.1.own_cpu + one.1.peer_cpu,
    });
    if let Some((raw, stack)) = &spin {
        let m = json.as_object_mut().expect("an object");
        for (k, v) in [
            ("spin_raw_p50_us", raw.median),
            ("spin_raw_p99_us", raw.p99),
            ("spin_stack_p50_us", stack.median),
            ("spin_stack_p99_us", stack.p99),
            ("spin_raw_cpu_us_per_step", raw.own_cpu + raw.peer_cpu),
            ("spin_stack_cpu_us_per_step", stack.own_cpu + stack.peer_cpu),
        ] {
            m.insert(k.into(), serde_json::json!(v));
        }
    }
    write_json("roundtrip", &json);
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Setup {
    Free,
    OneCore,
    Spin,
}

/// Pins a task (0: the calling thread) to CPU 0.
fn pin_to_cpu0(pid: i32) {
    let mut set = CpuSet::new();
    set.set(0).expect("CPU 0");
    sched_setaffinity(Pid::from_raw(pid), &set).expect("sched_setaffinity");
}

/// Runs one set-up: a raw peer and the stack's planner, measured in alternating blocks.
fn pair(steps: usize, setup: Setup) -> (Figures, Figures) {
    let tag = format!("{}-{:?}", std::process::id(), setup).to_lowercase();
    let raw_id = format!("bench-raw-{tag}");
    let stack_id = format!("bench-stack-{tag}");
    // The CPUs this thread may use, restored after a pinned set-up.
    let allowed = sched_getaffinity(Pid::from_raw(0)).expect("sched_getaffinity");
    if setup == Setup::OneCore {
        pin_to_cpu0(0);
    }
    let exe = std::env::current_exe().expect("bench executable");
    let mut echo = Command::new(exe);
    echo.env(ECHO_ENV, &raw_id).stdout(Stdio::null());
    if setup == Setup::Spin {
        echo.env(ECHO_POLL_ENV, "1");
    }
    let raw_peer = echo.spawn().expect("spawn the echo peer");
    let spin = if setup == Setup::Spin { SPIN_US } else { 0 };
    let planner_peer = Command::new(env!("CARGO_BIN_EXE_planner"))
        .args([
            "run",
            "--run-id",
            &stack_id,
            "--run-dir",
            std::env::temp_dir().to_str().unwrap_or("/tmp"),
            "--algorithm",
            "apf",
            "--spin-us",
            &spin.to_string(),
        ])
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn planner run");
    let wait = match setup {
        Setup::Spin => Wait::Spin(Duration::from_micros(u64::from(SPIN_US))),
        _ => Wait::Block,
    };
    let mut raw_session = Session::open(
        &raw_id,
        raw_peer,
        if setup == Setup::Spin {
            Wait::Poll
        } else {
            Wait::Block
        },
    );
    let mut stack_session = Session::open(&stack_id, planner_peer, wait);
    let figures = if setup == Setup::Spin {
        // A polling pair keeps two CPUs busy: measure it alone, then the stack.
        raw_session.block(200);
        raw_session.reset();
        raw_session.block(steps);
        let raw = raw_session.close();
        stack_session.block(200);
        stack_session.reset();
        stack_session.block(steps);
        (raw, stack_session.close())
    } else {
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
        (raw_session.close(), stack_session.close())
    };
    sched_setaffinity(Pid::from_raw(0), &allowed).expect("sched_setaffinity");
    figures
}

#[derive(Debug, Default)]
struct Figures {
    mean: f64,
    median: f64,
    p99: f64,
    compute: f64,
    stage_obstacles: f64,
    stage_pose: f64,
    stage_wait: f64,
    leg_to_peer: f64,
    leg_back: f64,
    own_cpu: f64,
    peer_cpu: f64,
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

/// Microseconds of the wall clock, the one clock both processes read alike.
fn wall_us() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64() * 1e6)
}

/// CPU time (ns) a task has run: the first field of `/proc/<pid>/schedstat`.
fn cpu_ns(path: &str) -> f64 {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse().ok())
        .unwrap_or(0.0)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// How the sensor side waits for the answer.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Wait {
    /// Blocks in a wait set on the command's notification (as `sensor-sim` does).
    Block,
    /// Spins this long, then blocks (the low-latency mode of `sensor-sim --spin-us`).
    Spin(Duration),
    /// Busy-polls and never notifies (the raw floor).
    Poll,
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
    wait: Wait,
    sensed: Vec<SensedObstacle>,
    step: u64,
    x: DVec2,
    v: DVec2,
    times: Vec<f64>,
    stages: [Vec<f64>; 3],
    legs: [Vec<f64>; 2],
    compute: f64,
    own_cpu_ns: f64,
    peer_cpu_ns: f64,
}

impl Session {
    fn open(run_id: &str, peer: Child, wait: Wait) -> Session {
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
            drive: 0,
            map_cell_um: 0,
            max_reverse_speed: 0.0,
            max_turn_rate: 0.0,
            max_accel: 0.0,
            max_turn_accel: 0.0,
            footprint_count: 0,
            _reserved2: 0,
            footprint: [[0.0; 2]; bus::FOOTPRINT_CAPACITY],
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
            wait,
            sensed: obstacles(),
            step: 0,
            x: DVec2::new(2.0, 10.0),
            v: DVec2::ZERO,
            times: Vec::new(),
            stages: Default::default(),
            legs: Default::default(),
            compute: 0.0,
            own_cpu_ns: 0.0,
            peer_cpu_ns: 0.0,
        }
    }

    fn reset(&mut self) {
        self.times.clear();
        self.stages = Default::default();
        self.legs = Default::default();
        self.compute = 0.0;
        self.own_cpu_ns = 0.0;
        self.peer_cpu_ns = 0.0;
    }

    fn block(&mut self, steps: usize) {
        let waitset = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .expect("waitset");
        let _guard = waitset
            .attach_notification(self.command_sub.listener())
            .expect("attach");
        let peer_stat = format!("/proc/{}/schedstat", self.peer.id());
        let (own0, peer0) = (cpu_ns("/proc/thread-self/schedstat"), cpu_ns(&peer_stat));
        for _ in 0..steps {
            let step = self.step;
            let t = step as f64 * 0.05;
            let started = Instant::now();
            // As sensor-sim does: written in place in shared memory.
            let sensed = &self.sensed;
            self.obstacle_pub
                .send_in_place_quietly(|o: &mut ObstacleSample| o.fill(step, t, sensed))
                .expect("send obstacles");
            let written = Instant::now();
            let pose = PoseSample {
                sequence: step,
                sim_time: t,
                x: self.x.x,
                y: self.x.y,
                vx: self.v.x,
                vy: self.v.y,
                ..Default::default()
            };
            if self.wait == Wait::Poll {
                self.pose_pub
                    .send_in_place_quietly(|p: &mut PoseSample| *p = pose)
                    .expect("send pose");
            } else {
                self.pose_pub.send(pose).expect("send pose");
            }
            let published = Instant::now();
            let published_wall = wall_us();
            let mut unread_event = false;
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
                match self.wait {
                    Wait::Poll => {
                        std::hint::spin_loop();
                        continue;
                    }
                    Wait::Spin(budget) => {
                        if let Some(c) = self.command_sub.spin_receive(budget).expect("receive") {
                            unread_event = true;
                            if c.answers == step {
                                break *c;
                            }
                            continue;
                        }
                    }
                    Wait::Block => {}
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
            let seen = Instant::now();
            let seen_wall = wall_us();
            self.times.push((seen - started).as_secs_f64() * 1e6);
            self.stages[0].push((written - started).as_secs_f64() * 1e6);
            self.stages[1].push((published - written).as_secs_f64() * 1e6);
            self.stages[2].push((seen - published).as_secs_f64() * 1e6);
            if self.wait == Wait::Block && answer.mode == u32::MAX {
                // The echo stamps the wall-clock time it woke in `compute_s`.
                self.legs[0].push(answer.compute_s - published_wall);
                self.legs[1].push(seen_wall - answer.compute_s);
            } else {
                self.compute += answer.compute_s * 1e6;
            }
            if unread_event {
                self.command_sub.clear_events();
            }
            self.v = DVec2::new(answer.vx, answer.vy);
            self.x += self.v * 0.05;
            self.step += 1;
        }
        self.own_cpu_ns += cpu_ns("/proc/thread-self/schedstat") - own0;
        self.peer_cpu_ns += cpu_ns(&peer_stat) - peer0;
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
            stage_obstacles: median(&mut self.stages[0]),
            stage_pose: median(&mut self.stages[1]),
            stage_wait: median(&mut self.stages[2]),
            leg_to_peer: median(&mut self.legs[0]),
            leg_back: median(&mut self.legs[1]),
            own_cpu: self.own_cpu_ns / n / 1e3,
            peer_cpu: self.peer_cpu_ns / n / 1e3,
        }
    }
}

/// The raw peer: answers every pose at once with a command, no planning. Blocking, it waits in
/// a wait set and notifies (as the planner does) and stamps the wall-clock time it woke into
/// the command (`compute_s`, marked by `mode = u32::MAX`); polling, it spins on the pose
/// subscriber and never notifies.
fn echo(run_id: &str, poll: bool) {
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
        let woke = wall_us();
        // Polling: spin until a pose is there (the floor never blocks).
        let mut pose = if poll {
            pose_sub
                .spin_receive(Duration::from_secs(60))
                .expect("receive")
                .map(|p| *p)
        } else {
            None
        };
        while let Some(p) = pose_sub.receive().expect("receive") {
            pose = Some(*p);
        }
        // The obstacles went out before their pose: read where they lie, as the planner does
        // (no copy out of shared memory).
        if let Some(o) = obstacle_sub.latest().expect("receive") {
            count = o.count;
        }
        if let Some(p) = pose {
            if p.ended != 0 {
                return;
            }
            let command = CommandSample {
                answers: p.sequence,
                vx: f64::from(count.min(1)),
                mode: u32::MAX,
                compute_s: woke,
                ..Default::default()
            };
            if poll {
                command_pub
                    .send_in_place_quietly(|c: &mut CommandSample| *c = command)
                    .expect("send");
            } else {
                command_pub.send(command).expect("send");
            }
        }
        if poll {
            continue;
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
