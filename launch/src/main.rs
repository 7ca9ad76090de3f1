//! `launch`: starts the process stack of one run from a launch file, supervises it and reports.
//!
//! With no argument it runs the embedded default (`launch/stacks/default.toml`: the hybrid
//! planner on a scene with a moving obstacle, in lockstep). It gives every run its own run id
//! (the iceoryx2 prefix) and folder, starts the planner and the viewer bridge, waits until
//! each is ready, then starts `sensor-sim`; forwards Ctrl-C (first: graceful stop, second:
//! force); escalates SIGTERM to SIGKILL after a grace period; restarts a failed process per its
//! policy; stops the rest when one fails for good; writes `summary.json` (the keys of
//! `planner plan --json`) and prints a short summary.
//!
//! Exit codes: 0 the robot reached the goal and every process ended cleanly; 1 any other end;
//! 2 bad input (a launch file, a flag, a scenario); 3 the stack could not be started.

mod shutdown;
mod spec;

use std::fs::File;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use clap::Parser;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

use planner::Algorithm;
use planner::ids::{ProcessName, RunId};
use planner::sim::{Outcome, RunReport};
use planner::world::Scenario;
use planner_app::{BadInput, Heartbeat, exit_code};
use shutdown::{Action, Shutdown};
use spec::{LaunchFile, ProcessSpec, Restart};

const DEFAULT_LAUNCH: &str = include_str!("../stacks/default.toml");
const DEFAULT_SCENARIO: &str = include_str!("../scenarios/dynamic/crossing.toml");
/// How long a process may take to say it is ready.
const READY_TIMEOUT: Duration = Duration::from_secs(20);
/// How long the planner and the viewer get to leave after the run ended.
const LEAVE_TIMEOUT: Duration = Duration::from_secs(5);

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
}

fn main() -> ExitCode {
    planner_app::init_logging();
    let cli = Cli::parse();
    exit_code(run(&cli))
}

/// One supervised process.
#[derive(Debug)]
struct Proc {
    spec: ProcessSpec,
    child: Option<Child>,
    exit: Option<ExitStatus>,
    restarts: u32,
    /// When to restart it, after a failure with restarts left.
    restart_at: Option<Instant>,
    /// When the current child was started (for the heartbeat watch).
    started_at: Instant,
}

fn run_id_now() -> RunId {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // Digits and a dash: always a valid run id.
    RunId::new(&format!("{secs}-{}", std::process::id())).expect("digits make a valid run id")
}

fn run(cli: &Cli) -> Result<ExitCode> {
    let (mut spec, base) = match &cli.file {
        Some(f) => (
            LaunchFile::load(f).map_err(|e| BadInput(e.to_string()))?,
            f.parent().map(Path::to_path_buf).unwrap_or_default(),
        ),
        None => (
            LaunchFile::parse(DEFAULT_LAUNCH, "<embedded launch/stacks/default.toml>")
                .map_err(|e| BadInput(e.to_string()))?,
            PathBuf::new(),
        ),
    };
    if let Some(a) = cli.algorithm {
        spec.algorithm = a;
    }
    if let Some(s) = cli.stop_after
        && !(s.is_finite() && s > 0.0)
    {
        return Err(BadInput(format!(
            "--stop-after: must be a number of seconds > 0, found {s}"
        ))
        .into());
    }
    let run_id = cli.run_id.clone().unwrap_or_else(run_id_now);
    let run_dir = cli
        .run_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(run_id.as_str()));
    std::fs::create_dir_all(&run_dir)
        .with_context(|| format!("{}: cannot create the run folder", run_dir.display()))?;
    // The scenario: the override, the launch file's, or the embedded default's.
    let scenario_path = match (&cli.scenario, &cli.file) {
        (Some(s), _) => s.clone(),
        (None, Some(_)) => base.join(&spec.scenario),
        (None, None) => {
            let p = run_dir.join("scenario.toml");
            std::fs::write(&p, DEFAULT_SCENARIO).context("writing the default scenario")?;
            p
        }
    };
    let scenario = Scenario::load(&scenario_path).map_err(|e| BadInput(e.to_string()))?;
    let bin_dir = std::env::current_exe()
        .context("locating launch")?
        .parent()
        .map(Path::to_path_buf)
        .ok_or_else(|| anyhow!("no folder around the launch binary"))?;

    // Shared-memory and iceoryx2 files the run's processes create are their user's alone.
    nix::sys::stat::umask(nix::sys::stat::Mode::from_bits_truncate(0o077));
    let signals = Arc::new(AtomicUsize::new(0));
    {
        let s = Arc::clone(&signals);
        ctrlc::set_handler(move || {
            s.fetch_add(1, Ordering::SeqCst);
        })
        .context("installing the Ctrl-C handler")?;
    }

    let args_of = |name: ProcessName| -> Vec<String> {
        let rd = run_dir.display().to_string();
        let mut a: Vec<String> = match name {
            ProcessName::Planner => {
                let mut v: Vec<String> = [
                    "run",
                    "--run-id",
                    run_id.as_str(),
                    "--run-dir",
                    &rd,
                    "--algorithm",
                    spec.algorithm.name(),
                ]
                .into_iter()
                .map(String::from)
                .collect();
                if spec.record {
                    // A restarted planner records to a file of its own (planner.1.rrd, ...):
                    // the file of the one that died is kept as it was left.
                    let mut file = run_dir.join("planner.rrd");
                    let mut n = 1;
                    while file.exists() {
                        file = run_dir.join(format!("planner.{n}.rrd"));
                        n += 1;
                    }
                    v.push("--rrd".into());
                    v.push(file.display().to_string());
                }
                v
            }
            ProcessName::ViewerBridge => vec![
                "--run-id".into(),
                run_id.to_string(),
                "--run-dir".into(),
                rd.clone(),
            ],
            ProcessName::SensorSim => {
                let mut v: Vec<String> = vec![
                    "--scenario".into(),
                    scenario_path.display().to_string(),
                    "--run-id".into(),
                    run_id.to_string(),
                    "--run-dir".into(),
                    rd.clone(),
                    "--mode".into(),
                    spec.mode.as_str().into(),
                    "--algorithm".into(),
                    spec.algorithm.name().into(),
                ];
                if let Some(s) = cli.stop_after {
                    v.push("--stop-after".into());
                    v.push(s.to_string());
                }
                v
            }
        };
        a.extend(
            spec.processes
                .iter()
                .find(|p| p.name == name)
                .into_iter()
                .flat_map(|p| p.args.clone()),
        );
        a
    };
    for p in &spec.processes {
        let exe = bin_dir.join(p.name.as_str());
        if !exe.exists() {
            return Err(anyhow!(
                "{} not found beside launch: build the whole workspace first (cargo build --release --workspace)",
                exe.display()
            ));
        }
    }
    let spawn = |p: &ProcessSpec| -> Result<Child> {
        let log = File::options()
            .create(true)
            .append(true)
            .open(run_dir.join(format!("{}.log", p.name)))
            .context("opening a log file")?;
        let err = log.try_clone().context("opening a log file")?;
        let _ = std::fs::remove_file(run_dir.join(format!("{}.ready", p.name)));
        Command::new(bin_dir.join(p.name.as_str()))
            .args(args_of(p.name))
            .envs(&p.env)
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .spawn()
            .with_context(|| format!("starting {}", bin_dir.join(p.name.as_str()).display()))
    };
    let wait_ready = |name: ProcessName, child: &mut Child| -> Result<()> {
        let started = Instant::now();
        let marker = run_dir.join(format!("{name}.ready"));
        while !marker.exists() {
            if let Some(status) = child.try_wait()? {
                return Err(anyhow!(
                    "{name} exited ({status}) before it was ready; see {}",
                    run_dir.join(format!("{name}.log")).display()
                ));
            }
            if started.elapsed() > READY_TIMEOUT {
                return Err(anyhow!(
                    "{name} was not ready within {} s",
                    READY_TIMEOUT.as_secs()
                ));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    };

    // Subscribers first, then the world.
    let mut order: Vec<ProcessSpec> = spec.processes.clone();
    order.sort_by_key(|p| p.name == ProcessName::SensorSim);
    let mut procs: Vec<Proc> = Vec::new();
    let mut start_error = None;
    'start: for p in order {
        // A process that fails before it is ready is retried per its restart policy too.
        let retries = match p.restart {
            Restart::OnFailure { max_restarts, .. } => max_restarts,
            Restart::Never => 0,
        };
        let delay = match p.restart {
            Restart::OnFailure { delay_s, .. } => Duration::from_secs_f64(delay_s),
            Restart::Never => Duration::ZERO,
        };
        let mut attempt = 0;
        loop {
            match spawn(&p) {
                Ok(mut child) => {
                    let ready = wait_ready(p.name, &mut child);
                    match ready {
                        Ok(()) => {
                            procs.push(Proc {
                                spec: p,
                                child: Some(child),
                                exit: None,
                                restarts: attempt,
                                restart_at: None,
                                started_at: Instant::now(),
                            });
                            break;
                        }
                        Err(e) if attempt < retries => {
                            tracing::warn!("{e:#}; restarting ({} of {retries})", attempt + 1);
                            let _ = child.kill();
                            let _ = child.wait();
                            attempt += 1;
                            std::thread::sleep(delay);
                        }
                        Err(e) => {
                            let exit = child.try_wait().ok().flatten();
                            procs.push(Proc {
                                spec: p,
                                child: if exit.is_some() { None } else { Some(child) },
                                exit,
                                restarts: attempt,
                                restart_at: None,
                                started_at: Instant::now(),
                            });
                            start_error = Some(if attempt > 0 {
                                e.context(format!("failed for good after {attempt} restart(s)"))
                            } else {
                                e
                            });
                            break 'start;
                        }
                    }
                }
                Err(e) => {
                    start_error = Some(e);
                    break 'start;
                }
            }
        }
    }

    let run_prefix = run_id.prefix();
    restrict_run_files(&run_prefix);
    let mut shutdown = Shutdown::new(shutdown::GRACE);
    let mut seen_signals = 0;
    let mut failure: Option<String> = start_error.as_ref().map(|e| format!("{e:#}"));
    let mut interrupted = false;
    let mut ended_at: Option<Instant> = None;
    let mut progress_shown: Option<Instant> = None;
    let hard_deadline = cli
        .stop_after
        .map(|s| Instant::now() + Duration::from_secs_f64(s + 10.0));
    if failure.is_some() {
        apply(shutdown.request(Instant::now()), &mut procs);
    }
    loop {
        let now = Instant::now();
        let n = signals.load(Ordering::SeqCst);
        while seen_signals < n {
            seen_signals += 1;
            interrupted = true;
            let action = shutdown.request(now);
            tracing::warn!(
                "{}",
                if action == Action::Kill {
                    "second signal: forcing every process to stop"
                } else {
                    "signal: asking every process to stop (again to force)"
                }
            );
            apply(action, &mut procs);
        }
        if hard_deadline.is_some_and(|d| now >= d) && !shutdown.stopping() {
            failure.get_or_insert_with(|| "the run did not stop by --stop-after".into());
            apply(shutdown.request(now), &mut procs);
        }
        apply(shutdown.tick(now), &mut procs);
        let mut all_done = true;
        for p in procs.iter_mut() {
            // The heartbeat watch: a process that stopped beating is hung; kill it, and the
            // exit below handles it like any failure (restart policy, or the run stops).
            if let Some(child) = p.child.as_ref()
                && p.spec.hang_timeout_s > 0.0
                && !shutdown.stopping()
            {
                let limit = Duration::from_secs_f64(p.spec.hang_timeout_s);
                let beat = std::fs::metadata(Heartbeat::path(&run_dir, p.spec.name.as_str()))
                    .and_then(|m| m.modified())
                    .ok()
                    .and_then(|t| t.elapsed().ok());
                let silent = beat.is_none_or(|age| age > limit);
                if silent && now.duration_since(p.started_at) > limit {
                    tracing::warn!(
                        "{} sent no heartbeat for {} s: hung, killing it",
                        p.spec.name,
                        p.spec.hang_timeout_s
                    );
                    if let Ok(pid) = i32::try_from(child.id()) {
                        let _ = kill(Pid::from_raw(pid), Signal::SIGKILL);
                    }
                }
            }
            if let Some(child) = p.child.as_mut() {
                match child.try_wait()? {
                    Some(status) => {
                        p.child = None;
                        p.exit = Some(status);
                        let world = p.spec.name == ProcessName::SensorSim;
                        if world {
                            ended_at.get_or_insert(now);
                        } else if ended_at.is_none() && !shutdown.stopping() && !status.success() {
                            // Failed before the end: restart per policy, or stop the run.
                            match p.spec.restart {
                                Restart::OnFailure {
                                    max_restarts,
                                    delay_s,
                                } if p.restarts < max_restarts => {
                                    tracing::warn!(
                                        "{} failed ({status}); restarting ({} of {max_restarts})",
                                        p.spec.name,
                                        p.restarts + 1
                                    );
                                    p.restart_at = Some(now + Duration::from_secs_f64(delay_s));
                                }
                                _ => {
                                    failure.get_or_insert_with(|| {
                                        format!("{} failed for good ({status})", p.spec.name)
                                    });
                                }
                            }
                        }
                    }
                    None => all_done = false,
                }
            }
            if let Some(at) = p.restart_at
                && now >= at
                && !shutdown.stopping()
            {
                p.restart_at = None;
                p.restarts += 1;
                p.exit = None;
                let _ = std::fs::remove_file(Heartbeat::path(&run_dir, p.spec.name.as_str()));
                let mut child = spawn(&p.spec)?;
                wait_ready(p.spec.name, &mut child)?;
                restrict_run_files(&run_prefix);
                p.started_at = Instant::now();
                p.child = Some(child);
                all_done = false;
            } else if p.restart_at.is_some() {
                all_done = false;
            }
        }
        if failure.is_some() && !shutdown.stopping() {
            tracing::warn!(
                "{}; stopping the others",
                failure.as_deref().unwrap_or_default()
            );
            apply(shutdown.request(now), &mut procs);
        }
        // After the run's end, the others have a while to leave on their own.
        if let Some(t) = ended_at
            && now.duration_since(t) > LEAVE_TIMEOUT
            && !shutdown.stopping()
        {
            apply(shutdown.request(now), &mut procs);
        }
        if all_done {
            break;
        }
        // Realtime on a terminal: a line of progress, from sensor-sim's heartbeat.
        if progress_shown.is_none_or(|t: Instant| now.duration_since(t) >= Duration::from_secs(1))
            && spec.mode == spec::StackMode::Realtime
            && std::io::stdout().is_terminal()
            && !shutdown.stopping()
            && let Some(line) =
                Heartbeat::progress(&Heartbeat::path(&run_dir, ProcessName::SensorSim.as_str()))
        {
            print!("\r  {line}    ");
            let _ = std::io::stdout().flush();
            progress_shown = Some(now);
        }
        std::thread::sleep(Duration::from_millis(5));
    }

    // Every process has ended: nothing of this run's iceoryx2 prefix may stay behind (a killed
    // process leaves its shared memory and node files; even a clean run leaves a marker).
    let leftovers = remove_run_files(&run_prefix);

    // The report: sensor-sim's, or one that says why there is none.
    let report_path = run_dir.join("report.json");
    let mut report: RunReport = match std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    {
        Some(v) => report_from_json(&v, &scenario, spec.algorithm.name()),
        None => empty_report(&scenario, spec.algorithm.name()),
    };
    if let Some(f) = &failure
        && report.outcome == Outcome::Reached
    {
        report.reason = format!("{}; but {f}", report.reason);
    } else if let Some(f) = &failure
        && !interrupted
    {
        report.outcome = Outcome::Failed;
        report.reason = f.clone();
    }
    if interrupted && report.outcome != Outcome::Reached {
        report.outcome = Outcome::Interrupted;
        report.reason = "interrupted by a signal".into();
    }
    std::fs::write(
        run_dir.join("summary.json"),
        serde_json::to_string_pretty(&report)?,
    )
    .context("writing summary.json")?;
    // sensor-sim exits 1 for a run that ended other than reached: that is an outcome, not a
    // fault of the process.
    let clean = procs.iter().all(|p| {
        p.exit.is_some_and(|s| {
            s.success() || (p.spec.name == ProcessName::SensorSim && s.code() == Some(1))
        })
    });
    if progress_shown.is_some() {
        println!();
    }
    println!(
        "run {run_id}: {} ({}) after {} steps, path {:.2} m; {} processes {}; folder {}",
        report.outcome.label(),
        report.reason,
        report.iterations,
        report.path_length,
        procs.len(),
        if clean {
            "ended cleanly"
        } else {
            "did not all end cleanly"
        },
        run_dir.display()
    );
    if leftovers > 0 {
        println!("  removed {leftovers} iceoryx2 file(s) of the run's prefix");
    }
    for p in &procs {
        if p.restarts > 0 || !p.exit.is_some_and(|s| s.success()) {
            println!(
                "  {}: {}, restarted {} time(s)",
                p.spec.name,
                p.exit
                    .map_or("still running".to_string(), |s| s.to_string()),
                p.restarts
            );
        }
    }
    // The optimum where the map allows it (static obstacles only; moving ones are ignored).
    if report.outcome == Outcome::Reached
        && let Some(best) = scenario.optimal_bound()
        && best > 0.0
    {
        println!(
            "  path {:.2} m against the true shortest path's {best:.2} m (ratio {:.3})",
            report.path_length,
            report.path_length / best
        );
    }
    // What to do next: open the run in the viewer.
    let mut recordings: Vec<PathBuf> = std::fs::read_dir(&run_dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "rrd"))
                .collect()
        })
        .unwrap_or_default();
    recordings.sort();
    if !recordings.is_empty() {
        let files: Vec<String> = recordings.iter().map(|p| p.display().to_string()).collect();
        println!("  open it in the viewer: rerun {}", files.join(" "));
        if !on_path("rerun") {
            println!(
                "  (the viewer is the Rerun 0.36.3 command: python3 -m pip install rerun-sdk==0.36.3)"
            );
        }
    }
    Ok(
        if report.outcome == Outcome::Reached && clean && failure.is_none() {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        },
    )
}

/// Whether an executable of this name is on PATH.
fn on_path(name: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(name).is_file()))
}

/// Where iceoryx2 keeps its files: shared memory, and its node and service folders.
pub const ICEORYX2_DIRS: [&str; 2] = ["/dev/shm", "/tmp/iceoryx2"];

/// Takes group and other permissions off every file of the run's prefix. The umask covers the
/// files iceoryx2 creates with its default modes; this covers the one it opens to everyone
/// (the node's `global_mgmt` marker).
fn restrict_run_files(prefix: &str) {
    use std::os::unix::fs::PermissionsExt;
    fn walk(dir: &Path, prefix: &str) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
            if entry.file_name().to_string_lossy().starts_with(prefix) && !is_dir {
                if let Ok(m) = entry.metadata() {
                    let mode = m.permissions().mode();
                    if mode & 0o077 != 0 {
                        let _ = std::fs::set_permissions(
                            &path,
                            std::fs::Permissions::from_mode(mode & !0o077),
                        );
                    }
                }
            } else if is_dir {
                walk(&path, prefix);
            }
        }
    }
    for d in ICEORYX2_DIRS {
        walk(Path::new(d), prefix);
    }
}

/// Removes every file and folder under [`ICEORYX2_DIRS`] whose name starts with `prefix`;
/// returns how many.
fn remove_run_files(prefix: &str) -> usize {
    fn walk(dir: &Path, prefix: &str, removed: &mut usize) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let ours = entry.file_name().to_string_lossy().starts_with(prefix);
            let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
            if ours {
                let gone = if is_dir {
                    std::fs::remove_dir_all(&path)
                } else {
                    std::fs::remove_file(&path)
                };
                if gone.is_ok() {
                    *removed += 1;
                }
            } else if is_dir {
                walk(&path, prefix, removed);
            }
        }
    }
    let mut removed = 0;
    for d in ICEORYX2_DIRS {
        walk(Path::new(d), prefix, &mut removed);
    }
    removed
}

/// Sends the action's signal to every process still running.
fn apply(action: Action, procs: &mut [Proc]) {
    let signal = match action {
        Action::Nothing => return,
        Action::Terminate => Signal::SIGTERM,
        Action::Kill => Signal::SIGKILL,
    };
    for p in procs.iter_mut() {
        p.restart_at = None;
        if let Some(child) = &p.child
            && let Ok(pid) = i32::try_from(child.id())
        {
            let _ = kill(Pid::from_raw(pid), signal);
        }
    }
}

fn outcome_of(label: &str) -> Outcome {
    match label {
        "reached" => Outcome::Reached,
        "collision" => Outcome::Collision,
        "local_minimum" => Outcome::LocalMinimum,
        "timeout" => Outcome::Timeout,
        "unreachable" => Outcome::Unreachable,
        "interrupted" => Outcome::Interrupted,
        _ => Outcome::Failed,
    }
}

/// A point written as `[x, y]`.
fn glam_point(v: &serde_json::Value) -> Option<glam::DVec2> {
    Some(glam::DVec2::new(v.get(0)?.as_f64()?, v.get(1)?.as_f64()?))
}

fn report_from_json(v: &serde_json::Value, s: &Scenario, algorithm: &str) -> RunReport {
    let f = |k: &str| v[k].as_f64().unwrap_or(0.0);
    let u = |k: &str| v[k].as_u64().unwrap_or(0);
    RunReport {
        scenario: v["scenario"].as_str().unwrap_or(&s.name).to_string(),
        algorithm: v["algorithm"].as_str().unwrap_or(algorithm).to_string(),
        outcome: outcome_of(v["outcome"].as_str().unwrap_or("failed")),
        reason: v["reason"].as_str().unwrap_or_default().to_string(),
        path_length: f("path_length"),
        iterations: u("iterations"),
        sim_time: f("sim_time"),
        energy_j: f("energy_j"),
        min_clearance: f("min_clearance"),
        compute_s: f("compute_s"),
        max_step_s: f("max_step_s"),
        local_minima: u("local_minima") as u32,
        replans: u("replans") as u32,
        mode_switches: u("mode_switches") as u32,
        virtual_targets: u("virtual_targets") as u32,
        final_distance: f("final_distance"),
        final_position: glam_point(&v["final_position"]).unwrap_or(s.robot.start),
        seed: u("seed"),
    }
}

fn empty_report(s: &Scenario, algorithm: &str) -> RunReport {
    RunReport {
        scenario: s.name.clone(),
        algorithm: algorithm.to_string(),
        outcome: Outcome::Failed,
        reason: "sensor-sim wrote no report".into(),
        path_length: 0.0,
        iterations: 0,
        sim_time: 0.0,
        energy_j: 0.0,
        min_clearance: 0.0,
        compute_s: 0.0,
        max_step_s: 0.0,
        local_minima: 0,
        replans: 0,
        mode_switches: 0,
        virtual_targets: 0,
        final_distance: (s.robot.start - s.robot.goal).length(),
        final_position: s.robot.start,
        seed: s.sensor.seed,
    }
}
