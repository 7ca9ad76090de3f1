//! The launch library: start the APF process stack of one run (`sensor-sim`, `planner run`,
//! `viewer-bridge` over iceoryx2) from a launch file or a scenario, supervise it, and read what
//! happened. The `launch` binary is a thin shell around it; integration tests (ours and
//! yours) use it directly:
//!
//! ```no_run
//! use std::time::Duration;
//! use launch::{Stack, StackOptions};
//!
//! let mut stack = Stack::start(
//!     StackOptions::scenario("launch/scenarios/dynamic/crossing.toml", planner::Algorithm::Hybrid)
//!         .run_dir("target/my-test-run"),
//! )?;
//! let finished = stack.wait(Duration::from_secs(60))?;
//! assert_eq!(finished.report.outcome, planner::sim::Outcome::Reached);
//! # Ok::<(), launch::LaunchError>(())
//! ```
//!
//! A [`Stack`] owns its processes: dropping it (at the end of a test, or while a test panics)
//! stops them (SIGINT, SIGTERM, SIGKILL, with the launch file's timeouts) and removes the run's
//! iceoryx2 files.
//!
//! | idea | submodule | main items |
//! |---|---|---|
//! | launch files, validated | [`spec`] | [`LaunchFile`], [`ProcessSpec`], [`Restart`] |
//! | stopping a process: SIGINT, SIGTERM, SIGKILL | `shutdown` (private) | `StopSequence` |
//! | the supervisor: start, watch, restart, stop, report | `supervise` (private) | [`Stack`], [`Finished`] |

mod shutdown;
pub mod spec;
mod supervise;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::Duration;

use planner::Algorithm;
use planner::ids::{ProcessName, RunId};
use planner::sim::{Outcome, RunReport};

pub use spec::{LaunchFile, ProcessSpec, Restart, SpecError, StackMode};
pub use supervise::ICEORYX2_DIRS;

/// The launch file `launch` runs with no argument (`launch/stacks/default.toml`).
pub const DEFAULT_LAUNCH: &str = include_str!("../stacks/default.toml");
/// The scenario of the default launch file (`launch/scenarios/dynamic/crossing.toml`).
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/dynamic/crossing.toml");

/// Why a stack could not be started or waited for.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// Bad input: a launch file, a scenario or an option; the message names the file, the
    /// field and the rule.
    #[error("{0}")]
    BadInput(String),
    /// Something of the machine: a binary missing, a folder that cannot be written.
    #[error("{what}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// A process binary is not where the stack looks for it.
    #[error("{} not found: build the whole workspace first (cargo build --release --workspace)", .0.display())]
    MissingBinary(PathBuf),
    /// [`Stack::wait`] ran out of time; the stack is still running.
    #[error("the run did not end within {0:?}")]
    Timeout(Duration),
    /// The supervisor thread panicked (a bug); the processes were killed.
    #[error("the stack's supervisor panicked")]
    Supervisor,
}

impl LaunchError {
    fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> LaunchError {
        let what = what.into();
        move |source| LaunchError::Io { what, source }
    }
}

/// Where the launch file comes from.
#[derive(Debug, Clone)]
enum Source {
    Embedded,
    File(PathBuf),
    Scenario(PathBuf, Algorithm),
}

/// What to start: a launch file or a scenario, and the run's options.
#[derive(Debug, Clone)]
pub struct StackOptions {
    source: Source,
    algorithm: Option<Algorithm>,
    scenario: Option<PathBuf>,
    run_dir: Option<PathBuf>,
    run_id: Option<RunId>,
    stop_after: Option<f64>,
    connect: Option<String>,
    bin_dir: Option<PathBuf>,
}

impl StackOptions {
    fn new(source: Source) -> StackOptions {
        StackOptions {
            source,
            algorithm: None,
            scenario: None,
            run_dir: None,
            run_id: None,
            stop_after: None,
            connect: None,
            bin_dir: None,
        }
    }

    /// The embedded default launch file ([`DEFAULT_LAUNCH`]).
    pub fn embedded_default() -> StackOptions {
        StackOptions::new(Source::Embedded)
    }

    /// A launch file; its `scenario` is relative to it.
    pub fn launch_file(path: impl Into<PathBuf>) -> StackOptions {
        StackOptions::new(Source::File(path.into()))
    }

    /// A scenario with the default processes (planner restarted on failure, viewer bridge,
    /// sensor-sim), in lockstep.
    pub fn scenario(path: impl Into<PathBuf>, algorithm: Algorithm) -> StackOptions {
        StackOptions::new(Source::Scenario(path.into(), algorithm))
    }

    /// Overrides the launch file's algorithm.
    pub fn algorithm(mut self, a: Algorithm) -> Self {
        self.algorithm = Some(a);
        self
    }

    /// Overrides the launch file's scenario.
    pub fn with_scenario(mut self, path: impl Into<PathBuf>) -> Self {
        self.scenario = Some(path.into());
        self
    }

    /// The run folder (default `runs/<run id>`).
    pub fn run_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.run_dir = Some(dir.into());
        self
    }

    /// The run id (default: the time and the process id).
    pub fn run_id(mut self, id: RunId) -> Self {
        self.run_id = Some(id);
        self
    }

    /// Stops the run, as interrupted, after this many seconds.
    pub fn stop_after(mut self, seconds: f64) -> Self {
        self.stop_after = Some(seconds);
        self
    }

    /// Streams the planner's and the viewer bridge's recordings to a Rerun viewer at this
    /// URL as well as to their files.
    pub fn connect(mut self, url: impl Into<String>) -> Self {
        self.connect = Some(url.into());
        self
    }

    /// Where the process binaries are (default: beside the running executable, or one
    /// folder up, which finds `target/<profile>/` from a test in `target/<profile>/deps/`).
    pub fn bin_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.bin_dir = Some(dir.into());
        self
    }
}

/// How one process ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessEnd {
    pub name: ProcessName,
    /// The exit status as the OS reports it (`exit status: 0`, `signal: 9 (SIGKILL)`), or
    /// `None` if it could not be stopped.
    pub status: Option<String>,
    /// Whether it exited on its own with a clean code.
    pub clean: bool,
    pub restarts: u32,
    pub required: bool,
    /// Whether it refused its input (exit 2, every process's code for bad input): such a
    /// process is not restarted, since it would refuse it again.
    pub refused_input: bool,
}

/// A run that has ended: its report (also in `summary.json`) and how every process ended.
#[derive(Debug, Clone)]
pub struct Finished {
    pub run_id: RunId,
    pub run_dir: PathBuf,
    pub report: RunReport,
    /// The scenario's true shortest path (static obstacles only), where it is known.
    pub optimum: Option<f64>,
    pub processes: Vec<ProcessEnd>,
    /// Why the stack failed, if it did (a process failed for good, a start failed).
    pub failure: Option<String>,
    /// Iceoryx2 files of the run's prefix removed after the processes ended.
    pub leftovers: usize,
    /// The recordings in the run folder.
    pub recordings: Vec<PathBuf>,
}

impl Finished {
    /// Whether every required process ended cleanly.
    pub fn clean(&self) -> bool {
        self.processes
            .iter()
            .filter(|p| p.required)
            .all(|p| p.clean)
    }

    /// `launch`'s exit code: 0 when the robot reached the goal and every required process
    /// ended cleanly, 1 otherwise.
    /// 0 for a clean run that reached the goal; 2 when a required process refused its input
    /// (its arguments in the launch file: bad input of the launch, as its own would be); 1
    /// otherwise.
    pub fn exit_code(&self) -> u8 {
        if self.report.outcome == Outcome::Reached && self.clean() && self.failure.is_none() {
            0
        } else if self.failure.is_some()
            && self.processes.iter().any(|p| p.required && p.refused_input)
        {
            2
        } else {
            1
        }
    }

    /// What `launch` prints at the end: the outcome, the path against the optimum, the
    /// processes that did not end cleanly, and the command that opens the run in the viewer.
    pub fn summary_lines(&self) -> Vec<String> {
        let r = &self.report;
        let mut out = vec![format!(
            "run {}: {} ({}) after {} steps, path {:.2} m; {} processes {}; folder {}",
            self.run_id,
            r.outcome.label(),
            r.reason,
            r.iterations,
            r.path_length,
            self.processes.len(),
            if self.processes.iter().all(|p| p.clean) {
                "ended cleanly"
            } else {
                "did not all end cleanly"
            },
            self.run_dir.display()
        )];
        if self.leftovers > 0 {
            out.push(format!(
                "  removed {} iceoryx2 file(s) of the run's prefix",
                self.leftovers
            ));
        }
        for p in &self.processes {
            if p.restarts > 0 || !p.clean {
                out.push(format!(
                    "  {}{}: {}, restarted {} time(s)",
                    p.name,
                    if p.required { "" } else { " (not required)" },
                    p.status.as_deref().unwrap_or("still running"),
                    p.restarts
                ));
            }
        }
        if r.outcome == Outcome::Reached
            && let Some(best) = self.optimum
        {
            out.push(format!(
                "  path {:.2} m against the true shortest path's {best:.2} m (ratio {:.3})",
                r.path_length,
                r.path_length / best
            ));
        }
        if !self.recordings.is_empty() {
            let files: Vec<String> = self
                .recordings
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            out.push(format!(
                "  open it in the viewer: rerun {}",
                files.join(" ")
            ));
            if !planner_app::on_path("rerun") {
                out.push(
                    "  (the viewer is the Rerun 0.36.3 command: python3 -m pip install rerun-sdk==0.36.3)"
                        .into(),
                );
            }
        }
        out
    }
}

/// A running stack. Stopped and cleaned up when dropped.
#[derive(Debug)]
pub struct Stack {
    run_id: RunId,
    run_dir: PathBuf,
    mode: StackMode,
    /// Stop requests: the first asks (SIGINT ...), the second forces (SIGKILL).
    requests: Arc<AtomicUsize>,
    done: Receiver<Result<Finished, LaunchError>>,
    thread: Option<JoinHandle<()>>,
    finished: Option<Finished>,
    /// The longest a stop can take, for the drop.
    longest_stop: Duration,
}

impl Stack {
    /// Validates the launch file and the scenario (bad input is an error at once, before a
    /// process starts), then starts the processes and supervises them in a thread.
    ///
    /// The process's umask becomes 0o077: the run's shared memory and iceoryx2 files, which
    /// its processes create, are their user's alone.
    pub fn start(options: StackOptions) -> Result<Stack, LaunchError> {
        let plan = supervise::Plan::new(options)?;
        nix::sys::stat::umask(nix::sys::stat::Mode::from_bits_truncate(0o077));
        let run_id = plan.run_id.clone();
        let run_dir = plan.run_dir.clone();
        let mode = plan.spec.mode;
        let longest_stop = plan
            .spec
            .processes
            .iter()
            .map(|p| Duration::from_secs_f64(p.sigterm_timeout_s + p.sigkill_timeout_s))
            .max()
            .unwrap_or_default();
        let requests = Arc::new(AtomicUsize::new(0));
        let (tx, done) = std::sync::mpsc::channel();
        let r = Arc::clone(&requests);
        let thread = std::thread::Builder::new()
            .name(format!("launch-{run_id}"))
            .spawn(move || {
                let result = supervise::run(&plan, &r);
                let _ = tx.send(result);
            })
            .map_err(LaunchError::io("starting the supervisor thread"))?;
        Ok(Stack {
            run_id,
            run_dir,
            mode,
            requests,
            done,
            thread: Some(thread),
            finished: None,
            longest_stop,
        })
    }

    pub fn run_id(&self) -> &RunId {
        &self.run_id
    }

    /// The run folder: logs, `report.json`, `summary.json`, `trajectory.csv`, recordings.
    pub fn run_dir(&self) -> &Path {
        &self.run_dir
    }

    pub fn mode(&self) -> StackMode {
        self.mode
    }

    /// The sim time and distance to the goal, from `sensor-sim`'s heartbeat, while it runs.
    pub fn progress(&self) -> Option<String> {
        planner_app::Heartbeat::progress(&planner_app::Heartbeat::path(
            &self.run_dir,
            ProcessName::SensorSim.as_str(),
        ))
    }

    /// Asks the stack to stop, as a Ctrl-C does: the first call stops every process in turn
    /// (SIGINT, SIGTERM, SIGKILL), a second forces SIGKILL. The run ends as interrupted.
    pub fn interrupt(&self) {
        self.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// Waits for the run to end, at most `timeout`; [`LaunchError::Timeout`] leaves it running.
    pub fn wait(&mut self, timeout: Duration) -> Result<Finished, LaunchError> {
        if let Some(f) = &self.finished {
            return Ok(f.clone());
        }
        match self.done.recv_timeout(timeout) {
            Ok(result) => {
                if let Some(t) = self.thread.take() {
                    let _ = t.join();
                }
                let f = result?;
                self.finished = Some(f.clone());
                Ok(f)
            }
            Err(RecvTimeoutError::Timeout) => Err(LaunchError::Timeout(timeout)),
            Err(RecvTimeoutError::Disconnected) => {
                self.thread.take();
                Err(LaunchError::Supervisor)
            }
        }
    }

    /// Stops the run (as [`Stack::interrupt`]) and waits for every process to end.
    pub fn stop(mut self) -> Result<Finished, LaunchError> {
        self.stop_and_wait()
    }

    fn stop_and_wait(&mut self) -> Result<Finished, LaunchError> {
        if let Some(f) = &self.finished {
            return Ok(f.clone());
        }
        self.interrupt();
        match self.wait(self.longest_stop + Duration::from_secs(5)) {
            Err(LaunchError::Timeout(_)) => {
                self.interrupt();
                self.wait(Duration::from_secs(10))
            }
            other => other,
        }
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        if self.thread.is_some() && self.finished.is_none() {
            let _ = self.stop_and_wait();
        }
    }
}
