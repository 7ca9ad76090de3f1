//! `launch`: starts the process stack of one run from a launch file, supervises it and reports.
//! A thin shell around the [`launch`] library: the flags, Ctrl-C, the progress line, the
//! summary.
//!
//! With no argument it runs the embedded default (`launch/stacks/default.toml`: the hybrid
//! planner on a scene with a moving obstacle, in lockstep). Ctrl-C (or SIGTERM) stops every
//! process (SIGINT, then SIGTERM, then SIGKILL, with the launch file's timeouts); a second
//! forces SIGKILL.
//!
//! Exit codes: 0 the robot reached the goal and every required process ended cleanly; 1 any
//! other end; 2 bad input (a launch file, a flag, a scenario, or a process refusing the `args`
//! the launch file gives it); 3 the stack could not be started.

use std::io::{IsTerminal, Write as _};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;

use launch::{LaunchError, Stack, StackMode, StackOptions};
use planner::Algorithm;
use planner::ids::RunId;
use planner_app::{BadInput, exit_code};

#[derive(Debug, Parser)]
#[command(
    name = "launch",
    version,
    about = "Starts and supervises the APF process stack"
)]
struct Cli {
    /// The launch file (default: the embedded launch/stacks/default.toml).
    #[arg(value_name = "LAUNCH_FILE")]
    file: Option<PathBuf>,
    /// The run folder (default: runs/<run id>).
    #[arg(long, value_name = "DIR")]
    run_dir: Option<PathBuf>,
    /// Stop the run (as interrupted) after this many seconds.
    #[arg(long, value_name = "SECONDS")]
    stop_after: Option<f64>,
    /// Override the launch file's algorithm.
    #[arg(long, value_enum, value_name = "NAME")]
    algorithm: Option<Algorithm>,
    /// Override the launch file's scenario.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Override the run id (default: time and process id).
    #[arg(long, value_name = "ID")]
    run_id: Option<RunId>,
    /// Also stream the planner's and the viewer bridge's recordings live to a Rerun viewer
    /// (default URL: the viewer's own, rerun+http://127.0.0.1:9876/proxy). A viewer that is
    /// not there never stops the robot: one warning, and the files are written as always.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_CONNECT_URL)]
    connect: Option<String>,
}

/// The Rerun viewer's default gRPC address.
const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

fn main() -> ExitCode {
    planner_app::init_logging();
    let cli = Cli::parse();
    exit_code(run(&cli))
}

fn run(cli: &Cli) -> Result<ExitCode> {
    let mut options = match &cli.file {
        Some(f) => StackOptions::launch_file(f),
        None => StackOptions::embedded_default(),
    };
    if let Some(a) = cli.algorithm {
        options = options.algorithm(a);
    }
    if let Some(s) = &cli.scenario {
        options = options.with_scenario(s);
    }
    if let Some(d) = &cli.run_dir {
        options = options.run_dir(d);
    }
    if let Some(id) = &cli.run_id {
        options = options.run_id(id.clone());
    }
    if let Some(s) = cli.stop_after {
        options = options.stop_after(s);
    }
    if let Some(url) = &cli.connect {
        options = options.connect(url);
    }
    let signals = Arc::new(AtomicUsize::new(0));
    {
        let s = Arc::clone(&signals);
        ctrlc::set_handler(move || {
            s.fetch_add(1, Ordering::SeqCst);
        })
        .context("installing the Ctrl-C handler")?;
    }
    let mut stack = match Stack::start(options) {
        Ok(s) => s,
        Err(LaunchError::BadInput(m)) => return Err(BadInput(m).into()),
        Err(e) => return Err(e.into()),
    };
    let mut forwarded = 0;
    let mut progress_shown = false;
    let finished = loop {
        match stack.wait(Duration::from_millis(200)) {
            Ok(f) => break f,
            Err(LaunchError::Timeout(_)) => {}
            Err(e) => return Err(e.into()),
        }
        let n = signals.load(Ordering::SeqCst);
        while forwarded < n {
            forwarded += 1;
            stack.interrupt();
        }
        // Realtime on a terminal: a line of progress, from sensor-sim's heartbeat.
        if stack.mode() == StackMode::Realtime
            && std::io::stdout().is_terminal()
            && forwarded == 0
            && let Some(line) = stack.progress()
        {
            print!("\r  {line}    ");
            let _ = std::io::stdout().flush();
            progress_shown = true;
        }
    };
    if progress_shown {
        println!();
    }
    for line in finished.summary_lines() {
        println!("{line}");
    }
    Ok(ExitCode::from(finished.exit_code()))
}
