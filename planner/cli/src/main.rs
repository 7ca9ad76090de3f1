//! `planner`: run the APF planners on scenario files.
//!
//! Exit codes: 0 the goal was reached (or, for `check`, `compare`, `bench` and the others,
//! the work was done), 1 any other outcome, 2 bad input (a file, a flag, a parameter), 3 any
//! other failure (a recording that could not be written, the bus of a stack run).
//!
//! Each subcommand is a file of [`command`]; the work they share lives in `bench`, `import`
//! and `process` (the planner as a process of the stack).

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use planner_app::exit_code;

mod bench;
mod command;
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
  dwa               The peer: the ROS navigation stack's DWA (TrajectoryPlannerROS with
                    dwa: true) on a costmap, with navfn's plan and move_base's recoveries;
                    runs when named (launch/params/barn-dwa.toml: the BARN challenge's).

Local minima are detected by eq. 5 (|F| < eps) or eq. 6 (|x - x_a| < alpha s_a over a window).
Outcomes: reached, collision, local_minimum, timeout, unreachable.
Exit codes: 0 reached, 1 any other outcome, 2 bad input, 3 any other failure.
Logging: RUST_LOG (default: warnings, and this project's info messages).";

#[derive(Debug, Parser)]
#[command(name = "planner", version, about = "Artificial Potential Field path planners", after_help = ALGORITHMS_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one closed-loop run in-process and print its metrics.
    Plan(command::plan::Args),
    /// Run as the planner process of the stack (started by `launch`): plan from the bus.
    Run(command::run::Args),
    /// Check scenario files and report the first error of each.
    Check(command::check::Args),
    /// Check a trajectory file against its scenario's true world and the robot's limits.
    Verify(command::verify::Args),
    /// Run algorithms on every scenario of a folder and print a Markdown table.
    Compare(command::compare::Args),
    /// Run every scenario of a suite with every algorithm (and seed) in parallel, and write
    /// results.csv, timings.csv, results.md and one SVG figure per scenario into --out.
    Bench(command::bench::Args),
    /// Run every problem of a MovingAI `.scen` file with the exact A* and compare each cost
    /// with the file's `optimal_length` (exit 1 on any mismatch beyond 1e-4).
    Movingai(command::movingai::Args),
    /// Print the true shortest path length of each scenario's disc robot around its static
    /// obstacles (exact tangent visibility graph), the bound every trajectory is held to.
    Optimal(command::optimal::Args),
    /// Write a generated benchmark suite (deterministic given --seed).
    Generate(command::generate::Args),
    /// Print the default parameters as TOML (the keys --params and --set accept).
    Params(command::params::Args),
    /// Import Gazebo SDF worlds as scenario files.
    Import {
        #[command(subcommand)]
        what: command::import::Import,
    },
}

fn main() -> ExitCode {
    planner_app::init_logging();
    let cli = Cli::parse();
    exit_code(run(cli))
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Plan(args) => command::plan::run(args),
        Command::Run(args) => command::run::run(args),
        Command::Check(args) => command::check::run(args),
        Command::Verify(args) => command::verify::run(args),
        Command::Compare(args) => command::compare::run(args),
        Command::Bench(args) => command::bench::run(args),
        Command::Movingai(args) => command::movingai::run(args),
        Command::Optimal(args) => command::optimal::run(args),
        Command::Generate(args) => command::generate::run(args),
        Command::Params(args) => command::params::run(args),
        Command::Import { what } => command::import::run(what),
    }
}
