//! The supervisor of one run: gives it its run id (the iceoryx2 prefix) and folder, starts the
//! planner and the viewer bridge, waits until each is ready, then starts `sensor-sim`; watches
//! heartbeats; restarts a failed process per its policy, with a growing delay; ends the run
//! when a required process ends; stops processes with SIGINT, SIGTERM, SIGKILL; removes the
//! run's iceoryx2 files; writes `summary.json` (the keys of `planner plan --json`).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

use planner::ids::{ProcessName, RunId};
use planner::sim::{Outcome, RunReport};
use planner::world::Scenario;
use planner_app::Heartbeat;

use crate::shutdown::{Sig, StopSequence};
use crate::spec::{LaunchFile, ProcessSpec};
use crate::{
    DEFAULT_LAUNCH, DEFAULT_SCENARIO, Finished, LaunchError, ProcessEnd, Source, StackOptions,
};

/// How long a process may take to say it is ready.
const READY_TIMEOUT: Duration = Duration::from_secs(20);
/// How long the planner and the viewer get to leave on their own after the run ended.
const LEAVE_TIMEOUT: Duration = Duration::from_secs(5);

/// Where iceoryx2 keeps its files: shared memory, and its node and service folders.
pub const ICEORYX2_DIRS: [&str; 2] = ["/dev/shm", "/tmp/iceoryx2"];

/// A validated run, before anything is started.
#[derive(Debug)]
pub(crate) struct Plan {
    pub spec: LaunchFile,
    pub run_id: RunId,
    pub run_dir: PathBuf,
    scenario_path: PathBuf,
    scenario: Scenario,
    bin_dir: PathBuf,
    stop_after: Option<f64>,
    connect: Option<String>,
}

fn run_id_now() -> RunId {
    use std::sync::atomic::AtomicU32;
    static N: AtomicU32 = AtomicU32::new(0);
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let id = if n == 0 {
        format!("{secs}-{}", std::process::id())
    } else {
        format!("{secs}-{}-{n}", std::process::id())
    };
    // Digits and dashes: always a valid run id.
    RunId::new(&id).expect("digits make a valid run id")
}

/// Whether `url` has the shape of a Rerun viewer's gRPC address,
/// `rerun[+http|+https]://HOST[:PORT]/proxy`: checked here, before anything starts, so that a
/// typo is bad input of `launch` and not a planner failing at every restart. (The planner and
/// the viewer bridge parse it fully with the Rerun SDK; `launch` does not link Rerun.)
fn is_viewer_url(url: &str) -> bool {
    ["rerun://", "rerun+http://", "rerun+https://"]
        .iter()
        .find_map(|scheme| url.strip_prefix(scheme))
        .and_then(|rest| rest.strip_suffix("/proxy"))
        .is_some_and(|host| {
            !host.is_empty() && !host.contains('/') && !host.chars().any(char::is_whitespace)
        })
}

/// The binaries' folder: beside the executable, or one up (a test in `target/<profile>/deps`).
fn default_bin_dir() -> Result<PathBuf, LaunchError> {
    let exe = std::env::current_exe().map_err(LaunchError::io("locating the executable"))?;
    let here = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let planner = ProcessName::Planner.as_str();
    if !here.join(planner).exists()
        && let Some(up) = here.parent()
        && up.join(planner).exists()
    {
        return Ok(up.to_path_buf());
    }
    Ok(here)
}

impl Plan {
    pub fn new(o: StackOptions) -> Result<Plan, LaunchError> {
        let bad = |e: crate::SpecError| LaunchError::BadInput(e.to_string());
        let (mut spec, base) = match &o.source {
            Source::File(f) => (
                LaunchFile::load(f).map_err(bad)?,
                Some(f.parent().map(Path::to_path_buf).unwrap_or_default()),
            ),
            Source::Embedded => (
                LaunchFile::parse(DEFAULT_LAUNCH, "<embedded launch/stacks/default.toml>")
                    .map_err(bad)?,
                None,
            ),
            Source::Scenario(s, a) => {
                let mut spec =
                    LaunchFile::parse(DEFAULT_LAUNCH, "<embedded launch/stacks/default.toml>")
                        .map_err(bad)?;
                spec.scenario = s.clone();
                spec.algorithm = *a;
                (spec, Some(PathBuf::new()))
            }
        };
        if let Some(a) = o.algorithm {
            spec.algorithm = a;
        }
        if let Some(s) = o.stop_after
            && !(s.is_finite() && s > 0.0)
        {
            return Err(LaunchError::BadInput(format!(
                "--stop-after: must be a number of seconds > 0, found {s}"
            )));
        }
        if let Some(url) = &o.connect
            && !is_viewer_url(url)
        {
            return Err(LaunchError::BadInput(format!(
                "--connect: must be a Rerun gRPC URL (rerun+http://HOST:PORT/proxy), found {url:?}"
            )));
        }
        let run_id = o.run_id.clone().unwrap_or_else(run_id_now);
        let run_dir = o
            .run_dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs").join(run_id.as_str()));
        std::fs::create_dir_all(&run_dir).map_err(LaunchError::io(format!(
            "{}: cannot create the run folder",
            run_dir.display()
        )))?;
        // The scenario: the override, the launch file's, or the embedded default's.
        let scenario_path = match (&o.scenario, &base) {
            (Some(s), _) => s.clone(),
            (None, Some(b)) => b.join(&spec.scenario),
            (None, None) => {
                let p = run_dir.join("scenario.toml");
                std::fs::write(&p, DEFAULT_SCENARIO)
                    .map_err(LaunchError::io("writing the default scenario"))?;
                p
            }
        };
        let scenario =
            Scenario::load(&scenario_path).map_err(|e| LaunchError::BadInput(e.to_string()))?;
        let bin_dir = match o.bin_dir {
            Some(d) => d,
            None => default_bin_dir()?,
        };
        for p in &spec.processes {
            let exe = bin_dir.join(p.name.as_str());
            if !exe.exists() {
                return Err(LaunchError::MissingBinary(exe));
            }
        }
        Ok(Plan {
            spec,
            run_id,
            run_dir,
            scenario_path,
            scenario,
            bin_dir,
            stop_after: o.stop_after,
            connect: o.connect,
        })
    }

    /// The arguments `launch` gives a process, before the launch file's own.
    fn args_of(&self, name: ProcessName) -> Vec<String> {
        let rd = self.run_dir.display().to_string();
        let id = self.run_id.to_string();
        let mut a: Vec<String> = match name {
            ProcessName::Planner => {
                let mut v: Vec<String> = vec![
                    "run".into(),
                    "--run-id".into(),
                    id,
                    "--run-dir".into(),
                    rd,
                    "--algorithm".into(),
                    self.spec.algorithm.name().into(),
                ];
                if self.spec.record {
                    // A restarted planner records to a file of its own (planner.1.rrd, ...):
                    // the file of the one that died is kept as it was left.
                    let mut file = self.run_dir.join("planner.rrd");
                    let mut n = 1;
                    while file.exists() {
                        file = self.run_dir.join(format!("planner.{n}.rrd"));
                        n += 1;
                    }
                    v.push("--rrd".into());
                    v.push(file.display().to_string());
                }
                if let Some(url) = &self.connect {
                    v.push("--connect".into());
                    v.push(url.clone());
                }
                if self.spec.spin_us > 0 {
                    v.push("--spin-us".into());
                    v.push(self.spec.spin_us.to_string());
                }
                v
            }
            ProcessName::ViewerBridge => {
                let mut v: Vec<String> = vec!["--run-id".into(), id, "--run-dir".into(), rd];
                if let Some(url) = &self.connect {
                    v.push("--connect".into());
                    v.push(url.clone());
                }
                v
            }
            ProcessName::SensorSim => {
                let mut v: Vec<String> = vec![
                    "--scenario".into(),
                    self.scenario_path.display().to_string(),
                    "--run-id".into(),
                    id,
                    "--run-dir".into(),
                    rd,
                    "--mode".into(),
                    self.spec.mode.as_str().into(),
                    "--algorithm".into(),
                    self.spec.algorithm.name().into(),
                ];
                if let Some(s) = self.stop_after {
                    v.push("--stop-after".into());
                    v.push(s.to_string());
                }
                if self.spec.spin_us > 0 {
                    v.push("--spin-us".into());
                    v.push(self.spec.spin_us.to_string());
                }
                v
            }
        };
        a.extend(
            self.spec
                .processes
                .iter()
                .find(|p| p.name == name)
                .into_iter()
                .flat_map(|p| p.args.clone()),
        );
        a
    }

    fn spawn(&self, p: &ProcessSpec) -> Result<Child, LaunchError> {
        let log = File::options()
            .create(true)
            .append(true)
            .open(self.run_dir.join(format!("{}.log", p.name)))
            .map_err(LaunchError::io("opening a log file"))?;
        let err = log
            .try_clone()
            .map_err(LaunchError::io("opening a log file"))?;
        let _ = std::fs::remove_file(self.run_dir.join(format!("{}.ready", p.name)));
        let exe = self.bin_dir.join(p.name.as_str());
        let mut child = Command::new(&exe)
            .args(self.args_of(p.name))
            .envs(&p.env)
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(err)
            .spawn()
            .map_err(LaunchError::io(format!("starting {}", exe.display())))?;
        if let Some(cpus) = &p.cpus
            && let Err(e) = pin(&child, cpus)
        {
            let _ = child.kill();
            let _ = child.wait();
            return Err(LaunchError::Io {
                what: format!("{}: cannot pin it to CPUs {cpus:?}", p.name),
                source: std::io::Error::from(e),
            });
        }
        Ok(child)
    }

    /// Waits for the ready marker; an error says why the process is not ready.
    fn wait_ready(&self, name: ProcessName, child: &mut Child) -> Result<(), String> {
        let started = Instant::now();
        let marker = self.run_dir.join(format!("{name}.ready"));
        while !marker.exists() {
            match child.try_wait() {
                Ok(Some(status)) => {
                    return Err(format!(
                        "{name} exited ({status}) before it was ready; see {}",
                        self.run_dir.join(format!("{name}.log")).display()
                    ));
                }
                Ok(None) => {}
                Err(e) => return Err(format!("{name}: cannot watch the process: {e}")),
            }
            if started.elapsed() > READY_TIMEOUT {
                return Err(format!(
                    "{name} was not ready within {} s",
                    READY_TIMEOUT.as_secs()
                ));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }
}

/// Restricts a process to these CPUs (it runs a few milliseconds of its start-up unpinned).
fn pin(child: &Child, cpus: &[usize]) -> nix::Result<()> {
    use nix::sched::{CpuSet, sched_setaffinity};
    let mut set = CpuSet::new();
    for &c in cpus {
        set.set(c)?;
    }
    let pid = i32::try_from(child.id()).map_err(|_| nix::Error::ESRCH)?;
    sched_setaffinity(Pid::from_raw(pid), &set)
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
    /// When it left cleanly (exit 0) while the world was still running: the planner and the
    /// viewer bridge leave when the last pose says the run ended, which may be seen a moment
    /// before the world's own exit. Judged an early end only if the world does not follow
    /// within [`LEFT_GRACE`].
    left_at: Option<Instant>,
    stop: StopSequence,
}

/// How long a process that left cleanly may precede the world's end (see [`Proc::left_at`]).
const LEFT_GRACE: Duration = Duration::from_secs(2);

impl Proc {
    fn new(
        spec: ProcessSpec,
        child: Option<Child>,
        exit: Option<ExitStatus>,
        restarts: u32,
    ) -> Proc {
        let stop = StopSequence::new(
            Duration::from_secs_f64(spec.sigterm_timeout_s),
            Duration::from_secs_f64(spec.sigkill_timeout_s),
        );
        Proc {
            spec,
            child,
            exit,
            restarts,
            restart_at: None,
            started_at: Instant::now(),
            left_at: None,
            stop,
        }
    }

    fn signal(&self, sig: Sig) {
        let signal = match sig {
            Sig::Int => Signal::SIGINT,
            Sig::Term => Signal::SIGTERM,
            Sig::Kill => Signal::SIGKILL,
        };
        if let Some(child) = &self.child
            && let Ok(pid) = i32::try_from(child.id())
        {
            if sig != Sig::Int {
                tracing::warn!("{} still running; sending {}", self.spec.name, sig.name());
            } else {
                tracing::info!("asking {} to stop ({})", self.spec.name, sig.name());
            }
            let _ = kill(Pid::from_raw(pid), signal);
        }
    }
}

/// The stop state of the whole run.
#[derive(Debug, Default)]
struct Stopping {
    requested: bool,
    forced: bool,
}

impl Stopping {
    /// Asks every running process to stop (SIGINT; SIGTERM and SIGKILL follow on ticks).
    fn request(&mut self, now: Instant, procs: &mut [Proc]) {
        self.requested = true;
        for p in procs.iter_mut() {
            p.restart_at = None;
            if p.child.is_some()
                && let Some(sig) = p.stop.request(now)
            {
                p.signal(sig);
            }
        }
    }

    fn force(&mut self, procs: &mut [Proc]) {
        self.requested = true;
        self.forced = true;
        for p in procs.iter_mut() {
            p.restart_at = None;
            if p.child.is_some()
                && let Some(sig) = p.stop.force()
            {
                p.signal(sig);
            }
        }
    }

    fn tick(&self, now: Instant, procs: &mut [Proc]) {
        for p in procs.iter_mut() {
            if p.child.is_some()
                && let Some(sig) = p.stop.tick(now)
            {
                p.signal(sig);
            }
        }
    }
}

/// Starts the processes in order (subscribers first, then the world), each retried per its
/// restart policy if it fails before it is ready. Returns the processes and, if one could not
/// be started, why.
fn start_all(plan: &Plan) -> (Vec<Proc>, Option<String>) {
    let mut order: Vec<ProcessSpec> = plan.spec.processes.clone();
    order.sort_by_key(|p| p.name == ProcessName::SensorSim);
    let mut procs: Vec<Proc> = Vec::new();
    for p in order {
        let mut attempt = 0;
        loop {
            let mut child = match plan.spawn(&p) {
                Ok(c) => c,
                Err(e) => return (procs, Some(format!("{e}"))),
            };
            match plan.wait_ready(p.name, &mut child) {
                Ok(()) => {
                    procs.push(Proc::new(p, Some(child), None, attempt));
                    break;
                }
                Err(e) => {
                    let _ = child.kill();
                    let exit = child.wait().ok();
                    let refused = exit.is_some_and(|s| refused_input(&s));
                    let e = if refused {
                        format!(
                            "{e}; it refused its input (exit 2): not restarted, it would refuse it again"
                        )
                    } else {
                        e
                    };
                    if let Some(delay) = p.restart_delay(attempt + 1).filter(|_| !refused) {
                        attempt += 1;
                        tracing::warn!(
                            "{e}; restarting in {:.1} s ({attempt} of {})",
                            delay.as_secs_f64(),
                            max_restarts(&p)
                        );
                        std::thread::sleep(delay);
                        continue;
                    }
                    if !p.is_required() {
                        tracing::warn!("{e}; {} is not required, the run goes on", p.name);
                        procs.push(Proc::new(p, None, exit, attempt));
                        break;
                    }
                    let why = if attempt > 0 {
                        format!("failed for good after {attempt} restart(s): {e}")
                    } else {
                        e
                    };
                    procs.push(Proc::new(p, None, exit, attempt));
                    return (procs, Some(why));
                }
            }
        }
    }
    (procs, None)
}

fn max_restarts(p: &ProcessSpec) -> u32 {
    match p.restart {
        crate::Restart::OnFailure { max_restarts, .. } => max_restarts,
        crate::Restart::Never => 0,
    }
}

/// Runs the stack to its end. `requests` counts stop requests (first asks, second forces).
pub(crate) fn run(plan: &Plan, requests: &AtomicUsize) -> Result<Finished, LaunchError> {
    let run_prefix = plan.run_id.prefix();
    let (mut procs, start_error) = start_all(plan);
    restrict_run_files(&run_prefix);
    let mut stopping = Stopping::default();
    let mut seen_requests = 0;
    let mut failure: Option<String> = start_error;
    let mut interrupted = false;
    let mut ended_at: Option<Instant> = None;
    let hard_deadline = plan
        .stop_after
        .map(|s| Instant::now() + Duration::from_secs_f64(s + 10.0));
    if failure.is_some() {
        stopping.request(Instant::now(), &mut procs);
    }
    loop {
        let now = Instant::now();
        let n = requests.load(Ordering::SeqCst);
        while seen_requests < n {
            seen_requests += 1;
            interrupted = true;
            if stopping.requested {
                tracing::warn!("second stop request: forcing every process to stop");
                stopping.force(&mut procs);
            } else {
                tracing::warn!("stop request: asking every process to stop (again to force)");
                stopping.request(now, &mut procs);
            }
        }
        if hard_deadline.is_some_and(|d| now >= d) && !stopping.requested {
            failure.get_or_insert_with(|| "the run did not stop by --stop-after".into());
            stopping.request(now, &mut procs);
        }
        stopping.tick(now, &mut procs);
        let mut all_done = true;
        for p in procs.iter_mut() {
            // The heartbeat watch: a process that stopped beating is hung; kill it, and the
            // exit below handles it like any failure (restart policy, or the run stops).
            if let Some(child) = p.child.as_ref()
                && p.spec.hang_timeout_s > 0.0
                && !stopping.requested
            {
                let limit = Duration::from_secs_f64(p.spec.hang_timeout_s);
                let beat = std::fs::metadata(Heartbeat::path(&plan.run_dir, p.spec.name.as_str()))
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
                match child.try_wait() {
                    Ok(Some(status)) => {
                        p.child = None;
                        p.exit = Some(status);
                        if p.spec.name == ProcessName::SensorSim {
                            // The world's end is the run's end.
                            ended_at.get_or_insert(now);
                        } else if ended_at.is_none() && !stopping.requested {
                            if status.success() {
                                p.left_at = Some(now);
                            } else {
                                ended_early(p, status, now, &mut failure);
                            }
                        }
                    }
                    Ok(None) => all_done = false,
                    Err(e) => {
                        failure.get_or_insert_with(|| {
                            format!("{}: cannot watch it: {e}", p.spec.name)
                        });
                        all_done = false;
                    }
                }
            }
            // Left cleanly, and the world has not ended since: an early end after all.
            if let (Some(t), Some(status)) = (p.left_at, p.exit)
                && ended_at.is_none()
                && !stopping.requested
                && now.duration_since(t) > LEFT_GRACE
            {
                p.left_at = None;
                ended_early(p, status, now, &mut failure);
            }
            if let Some(at) = p.restart_at
                && now >= at
                && !stopping.requested
            {
                p.restart_at = None;
                p.restarts += 1;
                p.exit = None;
                let _ = std::fs::remove_file(Heartbeat::path(&plan.run_dir, p.spec.name.as_str()));
                match plan.spawn(&p.spec) {
                    Ok(mut child) => {
                        if let Err(e) = plan.wait_ready(p.spec.name, &mut child) {
                            let _ = child.kill();
                            p.exit = child.wait().ok();
                            if p.spec.is_required() {
                                failure.get_or_insert(e);
                            } else {
                                tracing::warn!(
                                    "{e}; {} is not required, the run goes on",
                                    p.spec.name
                                );
                            }
                        } else {
                            restrict_run_files(&run_prefix);
                            p.started_at = Instant::now();
                            p.child = Some(child);
                            all_done = false;
                        }
                    }
                    Err(e) => {
                        failure.get_or_insert_with(|| e.to_string());
                    }
                }
            } else if p.restart_at.is_some() {
                all_done = false;
            }
        }
        if failure.is_some() && !stopping.requested {
            tracing::warn!(
                "{}; stopping the others",
                failure.as_deref().unwrap_or_default()
            );
            stopping.request(now, &mut procs);
        }
        // After the run's end, the others have a while to leave on their own.
        if let Some(t) = ended_at
            && now.duration_since(t) > LEAVE_TIMEOUT
            && !stopping.requested
        {
            stopping.request(now, &mut procs);
        }
        if all_done {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    finish(plan, &procs, failure, interrupted, &run_prefix)
}

/// Whether a process ended refusing its input: every process of the stack exits 2 on bad
/// input (a file, a field, a rule), which a restart would only meet again.
fn refused_input(status: &ExitStatus) -> bool {
    status.code() == Some(2)
}

/// A process (not the world) ended before the run's end and before a stop was asked.
fn ended_early(p: &mut Proc, status: ExitStatus, now: Instant, failure: &mut Option<String>) {
    let name = p.spec.name;
    if !status.success()
        && !refused_input(&status)
        && let Some(delay) = p.spec.restart_delay(p.restarts + 1)
    {
        tracing::warn!(
            "{name} failed ({status}); restarting in {:.1} s ({} of {})",
            delay.as_secs_f64(),
            p.restarts + 1,
            max_restarts(&p.spec)
        );
        p.restart_at = Some(now + delay);
        return;
    }
    let why = if status.success() {
        format!("{name} ended ({status}) before the run's end")
    } else if refused_input(&status) {
        format!(
            "{name} refused its input ({status}): not restarted, it would refuse it again (its log says why)"
        )
    } else {
        format!("{name} failed for good ({status})")
    };
    if p.spec.is_required() {
        failure.get_or_insert(why);
    } else {
        tracing::warn!("{why}; {name} is not required, the run goes on");
    }
}

fn finish(
    plan: &Plan,
    procs: &[Proc],
    failure: Option<String>,
    interrupted: bool,
    run_prefix: &str,
) -> Result<Finished, LaunchError> {
    // Every process has ended: nothing of this run's iceoryx2 prefix may stay behind (a killed
    // process leaves its shared memory and node files; even a clean run leaves a marker).
    let leftovers = remove_run_files(run_prefix);
    let scenario = &plan.scenario;
    let algorithm = plan.spec.algorithm.name();
    // The report: sensor-sim's, or one that says why there is none.
    let mut report: RunReport = match std::fs::read_to_string(plan.run_dir.join("report.json")) {
        Ok(text) => serde_json::from_str(&text).unwrap_or_else(|e| {
            let mut r = empty_report(scenario, algorithm);
            r.reason = format!("sensor-sim's report.json is not a run report: {e}");
            r
        }),
        Err(_) => empty_report(scenario, algorithm),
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
        report.reason = "interrupted by a stop request".into();
    }
    let text = serde_json::to_string_pretty(&report).map_err(|e| LaunchError::Io {
        what: "encoding summary.json".into(),
        source: e.into(),
    })?;
    std::fs::write(plan.run_dir.join("summary.json"), text)
        .map_err(LaunchError::io("writing summary.json"))?;
    // sensor-sim exits 1 for a run that ended other than reached: that is an outcome, not a
    // fault of the process.
    let processes = procs
        .iter()
        .map(|p| ProcessEnd {
            name: p.spec.name,
            status: p.exit.map(|s| s.to_string()),
            clean: p.exit.is_some_and(|s| {
                s.success() || (p.spec.name == ProcessName::SensorSim && s.code() == Some(1))
            }),
            restarts: p.restarts,
            required: p.spec.is_required(),
            refused_input: p.exit.is_some_and(|s| refused_input(&s)),
        })
        .collect();
    let mut recordings: Vec<PathBuf> = std::fs::read_dir(&plan.run_dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "rrd"))
                .collect()
        })
        .unwrap_or_default();
    recordings.sort();
    Ok(Finished {
        run_id: plan.run_id.clone(),
        run_dir: plan.run_dir.clone(),
        report,
        optimum: scenario.optimal_bound().filter(|b| *b > 0.0),
        processes,
        failure,
        leftovers,
        recordings,
    })
}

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
        replan_s: 0.0,
        max_replan_step_s: 0.0,
        local_minima: 0,
        replans: 0,
        mode_switches: 0,
        virtual_targets: 0,
        final_distance: (s.robot.start - s.robot.goal).length(),
        final_position: s.robot.start,
        seed: s.sensor.seed,
    }
}
