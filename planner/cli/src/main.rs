//! `planner`: run the APF planners on scenario files.
//!
//! Exit codes: 0 the goal was reached (or, for `check` and `compare`, the work was done),
//! 1 any other outcome, 2 bad input (a file, a flag, a parameter).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use std::io::Write as _;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use planner::global::check_scen;
use planner::ids::RunId;
use planner::sim::{self, Outcome, RunReport};
use planner::world::{GridMap, load_scen};
use planner::{Algorithm, Params, Scenario};
use planner_app::{bad, exit_code, on_path, outcome_code};
use planner_record::{Live, Recorder, Sinks};

mod bench;
mod import;
mod process;

const ALGORITHMS_HELP: &str = "\
Algorithms:
  apf               T-APF: attractive field (eqs. 1, 3) plus repulsion from every obstacle and
                    wall within rho0 (eqs. 2, 4). A detected local minimum ends the run.
  b-apf             B-APF: on a local minimum, a virtual target beside the robot pulls together
                    with the goal; repeated minima push it farther and further back.
  im-apf            IM-APF (Hao 2023): collision-risk judgement (clear direct line: ignore
                    repulsion), virtual targets at the obstacle boundary angles chosen by
                    evaluation, chained while the line stays blocked, and an adaptive step.
  li-vtp            Li et al.: virtual target at L1 = lambda a, L2 = mu b from the obstacle
                    (eqs. 7-9); the goal's pull is suspended until the target is reached, which
                    pulls with U = k_vir |x - x_vt| (eq. 10).
  contour           The survey's contour tracing mode: on a minimum, ignore repulsion if the
                    direct line is clear and wide enough; otherwise follow the obstacle's
                    influence contour in the direction an A*-style estimate prefers.
  astar             The survey's A* baseline: the exact A* path, pruned to key points, followed
                    straight; no repulsion, no replans.
  fusion            Ju et al.'s A*-APF fusion: waypoints inside the detection circle attract
                    with the goal; obstacles repel as in T-APF.
  fusion-dd         Fusion with the deviation detection formula (eq. 11) and blocked-path
                    replans.
  fusion-lookahead  Fusion by a look-ahead point on the A* path (the R1/R2 family).
  hybrid            Ours: any-angle plans (visibility graph), a look-ahead target in sight,
                    predicted movers avoided, eq. 11 and blocked-path replans, replans as the
                    escape from local minima.

Local minima are detected by eq. 5 (|F| < eps) or eq. 6 (|x - x_a| < alpha s_a over a window).
Outcomes: reached, collision, local_minimum, timeout, unreachable.
Exit codes: 0 reached, 1 any other outcome, 2 bad input, 3 any other failure.
Logging: RUST_LOG (default: warnings, and this project's info messages).";

/// The generated suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Suite {
    /// The survey's Table 2 set-up: 15 x 15 cells, 50 random unit squares.
    Grid15,
    /// Random circles, rotated rectangles and convex polygons in a 30 x 20 world.
    Clutter,
    /// BARN-like worlds: cylinders on BARN's lattice grown by a cellular automaton, with the
    /// BARN task (fresh instances of the benchmark's class).
    BarnLike,
    /// Goals within rho0 of obstacles: in a corner, in front of a wall, between two
    /// obstacles, inside a niche open toward the robot.
    NearGoal,
    /// A robot at 3-5 m/s with dt 0.1 among walls 0.02-0.05 m thick.
    FastThin,
    /// The survey's Fig. 8: a moving disc pushes the robot off its A* path before a slanted
    /// wall.
    Deviation,
    /// Section 4.3: a fast robot (1.5-3 m/s) sensing 3-5 m among 5-10 moving discs that cross
    /// its way, come head-on or chase it.
    Movers,
}

impl Suite {
    fn name(self) -> &'static str {
        match self {
            Suite::Grid15 => "grid15",
            Suite::Clutter => "clutter",
            Suite::BarnLike => "barn-like",
            Suite::NearGoal => "near-goal",
            Suite::FastThin => "fast-thin",
            Suite::Deviation => "deviation",
            Suite::Movers => "movers",
        }
    }
}

#[derive(Debug, Parser)]
#[command(name = "planner", version, about = "Artificial Potential Field path planners", after_help = ALGORITHMS_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Args)]
struct ParamArgs {
    /// A TOML file of parameter overrides (keys as in `planner params`).
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// One parameter override, KEY=VALUE (repeatable; applied after --params).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Live viewing: the recording also streams to a Rerun viewer. A viewer that is not there or
/// goes away never stops the robot: one warning, and the file (`--rrd`) is written as always.
#[derive(Debug, Clone, clap::Args)]
struct ViewerArgs {
    /// Stream the recording live to a Rerun viewer at URL (default: the viewer's own
    /// address, rerun+http://127.0.0.1:9876/proxy), besides the --rrd file if given.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = planner_record::DEFAULT_CONNECT_URL, value_parser = planner_record::parse_url)]
    connect: Option<String>,
    /// Start a Rerun viewer (the `rerun` command) and stream the recording to it live.
    #[arg(long, conflicts_with = "connect")]
    spawn: bool,
}

impl ViewerArgs {
    fn sinks(&self, file: Option<&Path>) -> Sinks {
        Sinks {
            file: file.map(Path::to_path_buf),
            live: match (&self.connect, self.spawn) {
                (Some(url), _) => Some(Live::Connect(url.clone())),
                (None, true) => Some(Live::Spawn),
                (None, false) => None,
            },
        }
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one closed-loop run in-process and print its metrics.
    Plan {
        /// The scenario file.
        #[arg(long, value_name = "FILE")]
        scenario: PathBuf,
        /// The algorithm (see the list below).
        #[arg(long, value_enum, value_name = "NAME")]
        algorithm: Algorithm,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Print every planner event (minima, virtual targets, mode changes) to stderr.
        #[arg(long)]
        events: bool,
        /// Write the trajectory as CSV (step, time, x, y, vx, vy, mode).
        #[arg(long, value_name = "FILE")]
        trajectory: Option<PathBuf>,
        /// Record the run to a Rerun file (forces, virtual targets, modes, plans, events).
        #[arg(long, value_name = "FILE.rrd")]
        rrd: Option<PathBuf>,
        /// The Rerun recording id (default: the scenario and algorithm names).
        #[arg(long, value_name = "ID")]
        recording_id: Option<String>,
        #[command(flatten)]
        viewer: ViewerArgs,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Run as the planner process of the stack (started by `launch`): plan from the bus.
    Run {
        /// The run id (the iceoryx2 prefix of the run's services).
        #[arg(long, value_name = "ID")]
        run_id: RunId,
        /// The run folder (for the ready marker).
        #[arg(long, value_name = "DIR", default_value = ".")]
        run_dir: PathBuf,
        /// The algorithm.
        #[arg(long, value_enum, value_name = "NAME")]
        algorithm: Algorithm,
        /// Record to this Rerun file (the recording id is the run id).
        #[arg(long, value_name = "FILE.rrd")]
        rrd: Option<PathBuf>,
        #[command(flatten)]
        viewer: ViewerArgs,
        /// Low-latency mode: after each answer, spin on the pose subscriber for up to this
        /// many microseconds before blocking (0: block at once). Costs that CPU time.
        #[arg(long, value_name = "US", default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=100_000))]
        spin_us: u32,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Check scenario files and report the first error of each.
    Check {
        /// Scenario files.
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
    },
    /// Run algorithms on every scenario of a folder and print a Markdown table.
    Compare {
        /// A folder of scenario files (searched recursively for *.toml).
        #[arg(long, value_name = "DIR")]
        suite: PathBuf,
        /// Comma-separated algorithm names (default: all).
        #[arg(long, value_enum, value_delimiter = ',', value_name = "A,B,...")]
        algorithms: Vec<Algorithm>,
        /// One row per algorithm (success rate, means over the reached runs) instead of one
        /// row per run.
        #[arg(long)]
        summary: bool,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Run every scenario of a suite with every algorithm (and seed) in parallel, and write
    /// results.csv, timings.csv, results.md and one SVG figure per scenario into --out.
    Bench {
        /// A folder of scenario files (searched recursively for *.toml).
        #[arg(long, value_name = "DIR")]
        suite: PathBuf,
        /// Comma-separated algorithm names (default: all).
        #[arg(long, value_enum, value_delimiter = ',', value_name = "A,B,...")]
        algorithms: Vec<Algorithm>,
        /// The output folder.
        #[arg(long, value_name = "DIR", default_value = "bench-out")]
        out: PathBuf,
        /// Runs per scenario and algorithm of the scenarios with sensor noise, with sensor
        /// seeds seed, seed + 1, ... (the only thing a seed varies; noise-free scenarios run
        /// once, and a suite with no noise refuses more than one).
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        /// Write figures only for the scenarios where some algorithm failed.
        #[arg(long)]
        svg_only_failures: bool,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Run every problem of a MovingAI `.scen` file with the exact A* and compare each cost
    /// with the file's `optimal_length` (exit 1 on any mismatch beyond 1e-4).
    Movingai {
        /// The `.map` file.
        #[arg(long, value_name = "FILE.map")]
        map: PathBuf,
        /// The `.scen` file (its problems must name this map).
        #[arg(long, value_name = "FILE.scen")]
        scen: PathBuf,
        /// Print one JSON object (keys problems, mismatches, max_abs_error, mean_us).
        #[arg(long)]
        json: bool,
    },
    /// Print the true shortest path length of each scenario's disc robot around its static
    /// obstacles (exact tangent visibility graph), the bound every trajectory is held to.
    Optimal {
        /// Scenario files.
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
    },
    /// Write a generated benchmark suite (deterministic given --seed).
    Generate {
        /// The suite.
        #[arg(value_enum, value_name = "SUITE")]
        suite: Suite,
        /// The folder to write into (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Number of instances.
        #[arg(long, default_value_t = 100)]
        count: u32,
        /// Seed of the suite.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Print the default parameters as TOML (the keys --params and --set accept).
    Params,
    /// Import Gazebo SDF worlds as scenario files.
    Import {
        #[command(subcommand)]
        what: Import,
    },
}

#[derive(Debug, Subcommand)]
enum Import {
    /// One SDF world file: its static cylinders and boxes become circles and rectangles, with
    /// the task given by the flags.
    Sdf {
        /// The world file (`.world` / `.sdf`).
        #[arg(value_name = "WORLD")]
        world: PathBuf,
        /// The scenario file to write.
        #[arg(long, value_name = "FILE.toml")]
        out: PathBuf,
        #[command(flatten)]
        task: TaskArgs,
    },
    /// Every `world_N.world` of a BARN folder, with the challenge's task and its reference path
    /// (`path_N.npy`), as `barn-N.toml` in `--out`.
    Barn {
        /// The folder with `world_N.world` and `path_N.npy` files.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// The folder to write into (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Sense only obstacles in line of sight (as BARN's laser).
        #[arg(long)]
        occlusion: bool,
    },
}

/// The task of an imported world.
#[derive(Debug, clap::Args)]
struct TaskArgs {
    /// The robot's start, `X,Y`.
    #[arg(long, value_name = "X,Y", value_parser = parse_point)]
    start: glam::DVec2,
    /// The goal, `X,Y`.
    #[arg(long, value_name = "X,Y", value_parser = parse_point)]
    goal: glam::DVec2,
    /// The robot disc's radius (m).
    #[arg(long, default_value_t = 0.25)]
    radius: f64,
    /// Top speed (m/s).
    #[arg(long, default_value_t = 1.0)]
    max_speed: f64,
    /// Success: the centre within this distance of the goal (m).
    #[arg(long, default_value_t = 0.1)]
    goal_tolerance: f64,
    /// The time limit (s).
    #[arg(long, default_value_t = 300.0)]
    max_time: f64,
    /// Obstacles farther than this are not sensed (m; default: all).
    #[arg(long, value_name = "M")]
    sensor_range: Option<f64>,
    /// Sense only obstacles in line of sight.
    #[arg(long)]
    occlusion: bool,
    /// Free space kept around the obstacles, the start and the goal inside the walls (m).
    #[arg(long, default_value_t = 1.0)]
    margin: f64,
}

impl TaskArgs {
    fn task(&self) -> Result<import::Task> {
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(bad(format!(
                "--margin: must be a number >= 0, found {}",
                self.margin
            )));
        }
        Ok(import::Task {
            start: self.start,
            goal: self.goal,
            radius: self.radius,
            max_speed: self.max_speed,
            goal_tolerance: self.goal_tolerance,
            max_time: self.max_time,
            sensor_range: self.sensor_range,
            occlusion: self.occlusion,
            margin: self.margin,
        })
    }
}

/// `X,Y` as a point.
fn parse_point(s: &str) -> std::result::Result<glam::DVec2, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("`{s}` is not two numbers X,Y"))?;
    match v[..] {
        [x, y] if x.is_finite() && y.is_finite() => Ok(glam::DVec2::new(x, y)),
        _ => Err(format!("`{s}` is not two finite numbers X,Y")),
    }
}

fn main() -> ExitCode {
    planner_app::init_logging();
    let cli = Cli::parse();
    exit_code(run(cli))
}

fn load_params(args: &ParamArgs) -> Result<Params> {
    let mut p = Params::default();
    if let Some(path) = &args.params {
        let text = std::fs::read_to_string(path).map_err(|e| {
            bad(format!(
                "{}: cannot read the parameter file: {e}",
                path.display()
            ))
        })?;
        p = p
            .with_toml(&text, &path.display().to_string())
            .map_err(|e| bad(e.to_string()))?;
    }
    for s in &args.set {
        p = p.with_assignment(s).map_err(|e| bad(e.to_string()))?;
    }
    Ok(p)
}

fn load_scenario(path: &Path) -> Result<Scenario> {
    Scenario::load(path).map_err(|e| bad(e.to_string()))
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Plan {
            scenario,
            algorithm,
            json,
            events,
            trajectory,
            rrd,
            recording_id,
            viewer,
            params,
        } => {
            let params = load_params(&params)?;
            let scenario = load_scenario(&scenario)?;
            let mut rows = String::from("step,time,x,y,vx,vy,mode\n");
            let sinks = viewer.sinks(rrd.as_deref());
            let mut recorder = if sinks.any() {
                let id = recording_id
                    .clone()
                    .unwrap_or_else(|| format!("{}-{}", scenario.name, algorithm.name()));
                let setup = sim::planner_setup(&scenario, &params);
                Some(Recorder::open(&sinks, &id, &setup, algorithm)?)
            } else {
                None
            };
            let mut record_error = None;
            let report = sim::run(&scenario, algorithm, &params, |s| {
                if let Some(r) = recorder.as_mut()
                    && record_error.is_none()
                    && let Err(e) = r.step(s.step, s.time, s.position, s.sensed, s.output)
                {
                    record_error = Some(e);
                }
                if events {
                    // Asked-for output, not a log: every event, whatever RUST_LOG says.
                    let mut err = std::io::stderr().lock();
                    for e in &s.output.events {
                        let _ = writeln!(
                            err,
                            "step {} t={:.2}: {}",
                            s.step,
                            s.time,
                            serde_json::to_string(e).unwrap_or_default()
                        );
                    }
                }
                if trajectory.is_some() {
                    rows.push_str(&format!(
                        "{},{},{},{},{},{},{}\n",
                        s.step,
                        s.time,
                        s.position.x,
                        s.position.y,
                        s.output.velocity.x,
                        s.output.velocity.y,
                        s.output.mode.map(|m| m.label()).unwrap_or("")
                    ));
                }
            });
            if let Some(path) = &trajectory {
                // The last row is where the robot ended (after a collision: where it touched).
                let end = report.final_position;
                rows.push_str(&format!(
                    "{},{},{},{},0,0,end\n",
                    report.iterations, report.sim_time, end.x, end.y
                ));
                std::fs::write(path, rows)
                    .with_context(|| format!("{}: cannot write the trajectory", path.display()))?;
            }
            // The run's report is printed even when its recording failed; the failure is then
            // the exit status (3).
            let recorded = match (record_error, recorder) {
                (Some(e), _) => Err(e),
                (None, Some(r)) => r.finish(report.outcome.label(), &report.reason),
                (None, None) => Ok(()),
            };
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print_report(&report);
            }
            recorded?;
            if let Some(path) = &rrd {
                tracing::info!("open it in the viewer: rerun {}", path.display());
                if !on_path("rerun") {
                    tracing::info!(
                        "(the viewer is the Rerun 0.36.3 command: python3 -m pip install rerun-sdk==0.36.3)"
                    );
                }
            }
            Ok(outcome_code(report.outcome))
        }
        Command::Run {
            run_id,
            run_dir,
            algorithm,
            rrd,
            viewer,
            spin_us,
            params,
        } => {
            let params = load_params(&params)?;
            let sinks = viewer.sinks(rrd.as_deref());
            let spin = std::time::Duration::from_micros(u64::from(spin_us));
            match process::run(&run_id, &run_dir, algorithm, params, &sinks, spin)? {
                process::ProcessEnd::RunEnded => tracing::info!("the run ended"),
                process::ProcessEnd::Signalled => tracing::info!("stopped by a signal"),
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { files } => {
            let mut bad_files = 0;
            for f in &files {
                match Scenario::load(f) {
                    Ok(s) => println!(
                        "{}: ok ({}, {} obstacles{})",
                        f.display(),
                        s.name,
                        s.obstacles.len(),
                        if s.grid.is_some() { ", grid" } else { "" }
                    ),
                    Err(e) => {
                        tracing::error!("{e}");
                        bad_files += 1;
                    }
                }
            }
            Ok(if bad_files == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(planner_app::EXIT_BAD_INPUT)
            })
        }
        Command::Compare {
            suite,
            algorithms,
            summary,
            params,
        } => {
            let params = load_params(&params)?;
            let algorithms = all_if_none(algorithms);
            let (_, scenarios) = load_suite(&suite)?;
            let optimal: Vec<Option<f64>> = scenarios.iter().map(Scenario::optimal_bound).collect();
            let mut runs: Vec<(usize, RunReport)> = Vec::new();
            for (i, s) in scenarios.iter().enumerate() {
                for a in &algorithms {
                    runs.push((i, sim::run(s, *a, &params, |_| {})));
                }
            }
            if summary {
                print_summary(&algorithms, &runs, &optimal);
                return Ok(ExitCode::SUCCESS);
            }
            println!(
                "| scenario | algorithm | outcome | path length (m) | optimal (m) | ratio | iterations | energy (J) | min clearance (m) | local minima | replans |"
            );
            println!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
            for (i, r) in &runs {
                let (opt, ratio) = match optimal[*i] {
                    Some(o) => (
                        format!("{o:.2}"),
                        if r.outcome == Outcome::Reached {
                            format!("{:.3}", r.path_length / o)
                        } else {
                            "-".into()
                        },
                    ),
                    None => ("-".into(), "-".into()),
                };
                println!(
                    "| {} | {} | {} | {:.2} | {opt} | {ratio} | {} | {:.0} | {:.3} | {} | {} |",
                    r.scenario,
                    r.algorithm,
                    r.outcome.label(),
                    r.path_length,
                    r.iterations,
                    r.energy_j,
                    r.min_clearance,
                    r.local_minima,
                    r.replans
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            suite,
            algorithms,
            out,
            seeds,
            svg_only_failures,
            params,
        } => {
            let params = load_params(&params)?;
            let algorithms = all_if_none(algorithms);
            if seeds == 0 {
                return Err(bad("--seeds: must be at least 1"));
            }
            let (files, scenarios) = load_suite(&suite)?;
            // A seed varies the sensor noise and nothing else: more seeds than one only for
            // the scenarios that have noise, and none asked for where nothing would vary.
            let noisy = scenarios
                .iter()
                .filter(|s| s.sensor.noise_std > 0.0)
                .count();
            if seeds > 1 && noisy == 0 {
                return Err(bad(format!(
                    "--seeds {seeds}: no scenario of {} has sensor noise (`sensor.noise_std`), the only thing a seed varies: every seed would repeat the same runs",
                    suite.display()
                )));
            }
            if seeds > 1 && noisy < scenarios.len() {
                tracing::info!(
                    "--seeds {seeds}: the seeds vary the sensor noise of {noisy} of {} scenarios; the {} without noise run once",
                    scenarios.len(),
                    scenarios.len() - noisy
                );
            }
            let started = std::time::Instant::now();
            bench::run(
                &suite,
                &files,
                &scenarios,
                &algorithms,
                &params,
                seeds,
                &out,
                svg_only_failures,
            )?;
            let runs = (noisy * seeds as usize + scenarios.len() - noisy) * algorithms.len();
            println!(
                "{} runs in {:.1} s; wrote {}/results.csv, results.md, timings.csv and svg/",
                runs,
                started.elapsed().as_secs_f64(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Movingai { map, scen, json } => {
            let grid = GridMap::load(&map).map_err(|e| bad(e.to_string()))?;
            let problems = load_scen(&scen, &grid, &map).map_err(|e| bad(e.to_string()))?;
            let check = check_scen(&grid, &problems);
            if json {
                println!("{}", serde_json::to_string(&check)?);
            } else {
                println!("map            {}", map.display());
                println!("scen           {}", scen.display());
                println!("problems       {}", check.problems);
                println!("mismatches     {}", check.mismatches);
                println!("max abs error  {:.3e}", check.max_abs_error);
                println!("mean search    {:.1} us", check.mean_us);
            }
            for (i, expected, found) in &check.first_mismatches {
                tracing::warn!(
                    "mismatch: problem {} expects {expected:.8}, A* found {}",
                    i + 1,
                    found.map_or("no path".to_string(), |c| format!("{c:.8}"))
                );
            }
            Ok(if check.mismatches == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(planner_app::EXIT_OUTCOME)
            })
        }
        Command::Optimal { files } => {
            for f in &files {
                let s = load_scenario(f)?;
                let started = std::time::Instant::now();
                match s.optimal_length() {
                    Some(l) => println!(
                        "{}: {l:.4} m ({:.3} s)",
                        s.name,
                        started.elapsed().as_secs_f64()
                    ),
                    None => println!("{}: unreachable", s.name),
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Generate {
            suite,
            out,
            count,
            seed,
        } => {
            let generate: fn(u64, u32) -> String = match suite {
                Suite::Grid15 => planner::generate::grid15,
                Suite::Clutter => planner::generate::clutter,
                Suite::BarnLike => planner::generate::barn_like,
                Suite::NearGoal => planner::generate::near_goal,
                Suite::FastThin => planner::generate::fast_thin,
                Suite::Deviation => planner::generate::deviation,
                Suite::Movers => planner::generate::movers,
            };
            let suite = suite.name();
            std::fs::create_dir_all(&out)
                .with_context(|| format!("{}: cannot create the folder", out.display()))?;
            for i in 0..count {
                let path = out.join(format!("{suite}-{i:03}.toml"));
                std::fs::write(&path, generate(seed, i))
                    .with_context(|| format!("{}: cannot write", path.display()))?;
            }
            println!(
                "wrote {count} {suite} scenarios (seed {seed}) to {}",
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Import { what } => run_import(what),
        Command::Params => {
            print!("{}", toml::to_string(&Params::default())?);
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn run_import(what: Import) -> Result<ExitCode> {
    match what {
        Import::Sdf { world, out, task } => {
            let task = task.task()?;
            let stem = world
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("world");
            let w = import::import_one(&world, &out, &import::scenario_name(stem), &task, None)?;
            println!(
                "{}: {} obstacle(s), {} duplicate(s) dropped, {} element(s) skipped; wrote {}",
                world.display(),
                w.obstacles.len(),
                w.duplicates,
                w.skipped.len(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Import::Barn {
            dir,
            out,
            occlusion,
        } => {
            let task = import::Task::barn(occlusion);
            let worlds = import::barn_worlds(&dir)?;
            for (index, file, reference) in &worlds {
                let reference = reference
                    .as_ref()
                    .map(|r| std::fs::canonicalize(r).unwrap_or_else(|_| r.clone()));
                let target = out.join(format!("barn-{index}.toml"));
                let w = import::import_one(
                    file,
                    &target,
                    &format!("barn-{index}"),
                    &task,
                    reference.as_deref(),
                )?;
                tracing::debug!("{}: {} cylinders", file.display(), w.obstacles.len());
            }
            println!(
                "wrote {} BARN scenario(s) to {} (occlusion {})",
                worlds.len(),
                out.display(),
                if occlusion { "on" } else { "off" }
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The named algorithms (all of them when none is named).
fn all_if_none(algorithms: Vec<Algorithm>) -> Vec<Algorithm> {
    if algorithms.is_empty() {
        Algorithm::ALL.to_vec()
    } else {
        algorithms
    }
}

/// Every scenario file of a suite folder, loaded; an empty suite is bad input.
fn load_suite(suite: &Path) -> Result<(Vec<PathBuf>, Vec<Scenario>)> {
    let files = scenario_files(suite)?;
    if files.is_empty() {
        return Err(bad(format!(
            "{}: no scenario files (*.toml) in the suite",
            suite.display()
        )));
    }
    let scenarios = files
        .iter()
        .map(|f| load_scenario(f))
        .collect::<Result<_>>()?;
    Ok((files, scenarios))
}

/// Every `*.toml` under `dir`, sorted.
fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d)
            .map_err(|e| bad(format!("{}: cannot read the folder: {e}", d.display())))?;
        for entry in entries {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "toml") {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

fn print_summary(algorithms: &[Algorithm], runs: &[(usize, RunReport)], optimal: &[Option<f64>]) {
    print!("{}", summary_table(algorithms, runs, optimal));
}

/// The per-algorithm table of `compare --summary` and `bench`: success rate and means over the
/// reached runs (`optimal[i]` is the bound of the scenario of run `(i, _)`).
pub(crate) fn summary_table(
    algorithms: &[Algorithm],
    runs: &[(usize, RunReport)],
    optimal: &[Option<f64>],
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| algorithm | runs | reached | collisions | mean path length (m) | mean ratio to optimal | worst ratio | mean iterations | mean compute (ms) | mean energy (J) | mean replans |"
    );
    let _ = writeln!(
        out,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for a in algorithms {
        let mine: Vec<&(usize, RunReport)> = runs
            .iter()
            .filter(|(_, r)| r.algorithm == a.name())
            .collect();
        let reached: Vec<&(usize, RunReport)> = mine
            .iter()
            .copied()
            .filter(|(_, r)| r.outcome == Outcome::Reached)
            .collect();
        let n = reached.len().max(1) as f64;
        let mean =
            |f: &dyn Fn(&RunReport) -> f64| reached.iter().map(|(_, r)| f(r)).sum::<f64>() / n;
        let ratios: Vec<f64> = reached
            .iter()
            .filter_map(|(i, r)| optimal[*i].filter(|o| *o > 0.0).map(|o| r.path_length / o))
            .collect();
        let collisions = mine
            .iter()
            .filter(|(_, r)| r.outcome == Outcome::Collision)
            .count();
        let dash = |v: f64, digits: usize| {
            if reached.is_empty() {
                "-".to_string()
            } else {
                format!("{v:.digits$}")
            }
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} ({:.0} %) | {} | {} | {} | {} | {} | {} | {} | {} |",
            a.name(),
            mine.len(),
            reached.len(),
            100.0 * reached.len() as f64 / mine.len().max(1) as f64,
            collisions,
            dash(mean(&|r| r.path_length), 3),
            if ratios.is_empty() {
                "-".into()
            } else {
                format!("{:.4}", ratios.iter().sum::<f64>() / ratios.len() as f64)
            },
            if ratios.is_empty() {
                "-".into()
            } else {
                format!("{:.4}", ratios.iter().copied().fold(0.0, f64::max))
            },
            dash(mean(&|r| r.iterations as f64), 0),
            dash(mean(&|r| r.compute_s * 1e3), 2),
            dash(mean(&|r| r.energy_j), 0),
            dash(mean(&|r| f64::from(r.replans)), 2),
        );
    }
    out
}

fn print_report(r: &RunReport) {
    println!("scenario       {}", r.scenario);
    println!("algorithm      {}", r.algorithm);
    println!("outcome        {} ({})", r.outcome.label(), r.reason);
    println!("path length    {:.3} m", r.path_length);
    println!("iterations     {}", r.iterations);
    println!("sim time       {:.2} s", r.sim_time);
    println!("energy         {:.1} J", r.energy_j);
    println!("min clearance  {:.3} m", r.min_clearance);
    println!("compute        {:.4} s", r.compute_s);
    println!("local minima   {}", r.local_minima);
    println!("virtual targets {}", r.virtual_targets);
    println!("mode switches  {}", r.mode_switches);
    println!("replans        {}", r.replans);
    println!("final distance {:.3} m", r.final_distance);
}
