//! Launch files: which processes, with which arguments, environment and restart policy, on
//! which scenario, in which mode. TOML, unknown fields rejected, every error naming the file,
//! the field and the rule.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use planner::Algorithm;
use planner::ids::ProcessName;
use serde::Deserialize;

/// How the world is stepped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StackMode {
    /// `sensor-sim` waits for the command answering each step: deterministic, the same
    /// trajectory as `planner plan`.
    #[default]
    Lockstep,
    /// `sensor-sim` steps every `dt` of wall-clock time with the latest command.
    Realtime,
}

impl StackMode {
    /// The name `sensor-sim --mode` takes.
    pub fn as_str(self) -> &'static str {
        match self {
            StackMode::Lockstep => "lockstep",
            StackMode::Realtime => "realtime",
        }
    }
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    /// The scenario, relative to the launch file.
    pub scenario: PathBuf,
    /// The planner's algorithm.
    pub algorithm: Algorithm,
    /// `lockstep` (default) or `realtime`.
    #[serde(default)]
    pub mode: StackMode,
    /// Whether the planner records its run (`planner.rrd` in the run folder).
    #[serde(default = "yes")]
    pub record: bool,
    /// Low-latency mode: the planner and (in lockstep) `sensor-sim` spin on their
    /// subscribers for up to this many microseconds before blocking (0, the default: block at
    /// once). Cuts the round trip to a few microseconds; costs up to that CPU time per step.
    #[serde(default)]
    pub spin_us: u32,
    #[serde(rename = "process", default)]
    pub processes: Vec<ProcessSpec>,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// `planner`, `sensor-sim` or `viewer-bridge`.
    pub name: ProcessName,
    /// Extra arguments, after the ones `launch` passes (run id, run folder, ...).
    #[serde(default)]
    pub args: Vec<String>,
    /// Extra environment variables.
    #[serde(default)]
    pub env: BTreeMap<String, String>,
    #[serde(default)]
    pub restart: Restart,
    /// Whether the end of this process ends the run (ROS launch's `required`): when it ends
    /// before the run's end and is not restarted, every other process is stopped. `planner`
    /// and `sensor-sim` are always required (the default for them; `false` is refused); a
    /// `viewer-bridge` is not by default, so a viewer that dies leaves the robot driving.
    pub required: Option<bool>,
    /// A process whose heartbeat (`<name>.alive` in the run folder) is older than this is
    /// killed and handled like a failure (s; 0 turns the watch off).
    #[serde(default = "hang_timeout")]
    pub hang_timeout_s: f64,
    /// The CPUs the process may run on (`sched_setaffinity`; default: any). Pinning the three
    /// processes of a lockstep stack to one CPU makes every wake-up a context switch on that
    /// CPU instead of the wake-up of another, idle one: on a virtual machine that is the
    /// difference between a round trip of about 10 and about 80 us (see the README).
    pub cpus: Option<Vec<usize>>,
    /// Stopping: SIGINT first; SIGTERM if the process is still there after this (s) ...
    #[serde(default = "stop_timeout")]
    pub sigterm_timeout_s: f64,
    /// ... and SIGKILL if it is still there this long after SIGTERM (s). The names and the
    /// sequence are ROS 2 launch's.
    #[serde(default = "stop_timeout")]
    pub sigkill_timeout_s: f64,
}

fn hang_timeout() -> f64 {
    5.0
}

fn stop_timeout() -> f64 {
    5.0
}

impl ProcessSpec {
    /// Whether its end ends the run ([`ProcessSpec::required`] with its default).
    pub fn is_required(&self) -> bool {
        self.required
            .unwrap_or(self.name != ProcessName::ViewerBridge)
    }

    /// The delay before restart number `attempt` (1 for the first), or `None` when the
    /// policy has no restart left.
    pub fn restart_delay(&self, attempt: u32) -> Option<std::time::Duration> {
        match self.restart {
            Restart::Never => None,
            Restart::OnFailure {
                max_restarts,
                delay_s,
                delay_growth,
                max_delay_s,
            } => (attempt >= 1 && attempt <= max_restarts).then(|| {
                let d = delay_s * delay_growth.powi(attempt as i32 - 1);
                std::time::Duration::from_secs_f64(d.min(max_delay_s.max(delay_s)))
            }),
        }
    }
}

/// What to do when a process fails before the run ends.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, tag = "policy", rename_all = "kebab-case")]
pub enum Restart {
    /// The process is not restarted: if it is required, the run stops.
    #[default]
    Never,
    /// Restart it at most `max_restarts` times (ROS's `respawn` with `respawn_delay`): the
    /// first after `delay_s`, each next one `delay_growth` times later than the one before,
    /// never later than `max_delay_s`.
    OnFailure {
        max_restarts: u32,
        delay_s: f64,
        #[serde(default = "growth")]
        delay_growth: f64,
        #[serde(default = "max_delay")]
        max_delay_s: f64,
    },
}

fn growth() -> f64 {
    2.0
}

fn max_delay() -> f64 {
    10.0
}

/// A launch file error: the file, the field (and the process it belongs to) and the rule.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {}{}{rule}",
    if field.is_empty() { String::new() } else { format!("`{field}`") },
    match (process, field.is_empty()) {
        (Some(p), _) => format!(" (process `{p}`): "),
        (None, false) => ": ".to_string(),
        (None, true) => String::new(),
    })]
pub struct SpecError {
    pub file: String,
    /// The field path (`process[0].restart.delay_s`); empty for the file as a whole.
    pub field: String,
    /// The name of the process the field belongs to, when the file names one there.
    pub process: Option<String>,
    pub rule: String,
}

/// The `name` of the process a field path (`process[2].…`) points into, read leniently from
/// the text (the file may not deserialize).
fn process_of(field: &str, text: &str) -> Option<String> {
    let rest = field.strip_prefix("process[")?;
    let i: usize = rest.split(']').next()?.parse().ok()?;
    let v: toml::Value = toml::from_str(text).ok()?;
    v.get("process")?
        .get(i)?
        .get("name")?
        .as_str()
        .map(str::to_string)
}

impl LaunchFile {
    /// Parses and validates launch-file text; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<LaunchFile, SpecError> {
        let err = |field: &str, rule: String| SpecError {
            file: name.to_string(),
            field: field.to_string(),
            process: process_of(field, text),
            rule,
        };
        let de = toml::de::Deserializer::parse(text)
            .map_err(|e| err("", e.message().trim().to_string()))?;
        let spec: LaunchFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let field = if field == "." { String::new() } else { field };
            err(&field, e.inner().message().trim().to_string())
        })?;
        for (i, p) in spec.processes.iter().enumerate() {
            if spec.processes[..i].iter().any(|q| q.name == p.name) {
                return Err(err(
                    &format!("process[{i}].name"),
                    format!("`{}` is listed twice", p.name),
                ));
            }
            if let Restart::OnFailure {
                delay_s,
                delay_growth,
                max_delay_s,
                ..
            } = p.restart
            {
                if !(delay_s.is_finite() && (0.0..=60.0).contains(&delay_s)) {
                    return Err(err(
                        &format!("process[{i}].restart.delay_s"),
                        format!("must be from 0 to 60 s, found {delay_s}"),
                    ));
                }
                if !(delay_growth.is_finite() && (1.0..=10.0).contains(&delay_growth)) {
                    return Err(err(
                        &format!("process[{i}].restart.delay_growth"),
                        format!(
                            "must be a factor from 1 (constant delay) to 10, found {delay_growth}"
                        ),
                    ));
                }
                if !(max_delay_s.is_finite() && (delay_s..=600.0).contains(&max_delay_s)) {
                    return Err(err(
                        &format!("process[{i}].restart.max_delay_s"),
                        format!("must be from delay_s ({delay_s}) to 600 s, found {max_delay_s}"),
                    ));
                }
            }
            if p.required == Some(false) && p.name != ProcessName::ViewerBridge {
                return Err(err(
                    &format!("process[{i}].required"),
                    format!(
                        "`{}` is always required: the stack cannot run without it",
                        p.name
                    ),
                ));
            }
        }
        for (i, p) in spec.processes.iter().enumerate() {
            if !(p.hang_timeout_s.is_finite() && (0.0..=3600.0).contains(&p.hang_timeout_s)) {
                return Err(err(
                    &format!("process[{i}].hang_timeout_s"),
                    "must be from 0 (off) to 3600 s".into(),
                ));
            }
            if let Some(cpus) = &p.cpus {
                let n = std::thread::available_parallelism().map_or(1, |n| n.get());
                if cpus.is_empty() {
                    return Err(err(
                        &format!("process[{i}].cpus"),
                        "must name at least one CPU (or leave it out: any CPU)".into(),
                    ));
                }
                if let Some(c) = cpus.iter().find(|&&c| c >= n) {
                    return Err(err(
                        &format!("process[{i}].cpus"),
                        format!(
                            "CPU {c} does not exist: this machine has CPUs 0 to {}",
                            n - 1
                        ),
                    ));
                }
            }
            for (field, v) in [
                ("sigterm_timeout_s", p.sigterm_timeout_s),
                ("sigkill_timeout_s", p.sigkill_timeout_s),
            ] {
                if !(v.is_finite() && (0.0..=600.0).contains(&v)) {
                    return Err(err(
                        &format!("process[{i}].{field}"),
                        format!("must be from 0 to 600 s, found {v}"),
                    ));
                }
            }
        }
        if spec.spin_us > 100_000 {
            return Err(err(
                "spin_us",
                format!("must be from 0 (off) to 100000 us, found {}", spec.spin_us),
            ));
        }
        for required in [ProcessName::Planner, ProcessName::SensorSim] {
            if !spec.processes.iter().any(|p| p.name == required) {
                return Err(err(
                    "process",
                    format!("the stack needs a `{required}` process"),
                ));
            }
        }
        Ok(spec)
    }

    /// Reads a launch file.
    pub fn load(path: &Path) -> Result<LaunchFile, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|e| SpecError {
            file: path.display().to_string(),
            field: String::new(),
            process: None,
            rule: format!("cannot read the launch file: {e}"),
        })?;
        LaunchFile::parse(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restart_delays_grow_up_to_their_maximum_and_stop_after_the_last() {
        let spec = LaunchFile::parse(
            "scenario = \"s.toml\"\nalgorithm = \"hybrid\"\n[[process]]\nname = \"planner\"\nrestart = { policy = \"on-failure\", max_restarts = 4, delay_s = 0.5, delay_growth = 3.0, max_delay_s = 2.0 }\n[[process]]\nname = \"sensor-sim\"\n[[process]]\nname = \"viewer-bridge\"\n",
            "t.toml",
        )
        .expect("valid");
        let p = &spec.processes[0];
        let delays: Vec<Option<f64>> = (0..=5)
            .map(|k| p.restart_delay(k).map(|d| d.as_secs_f64()))
            .collect();
        assert_eq!(
            delays,
            [None, Some(0.5), Some(1.5), Some(2.0), Some(2.0), None]
        );
        assert!(p.is_required() && spec.processes[1].is_required());
        assert!(!spec.processes[2].is_required(), "a viewer is optional");
        assert_eq!(spec.processes[2].restart_delay(1), None);
        assert_eq!(
            (p.sigterm_timeout_s, p.sigkill_timeout_s),
            (5.0, 5.0),
            "ROS 2 launch's defaults"
        );
    }

    #[test]
    fn the_shipped_launch_files_are_valid() {
        for f in ["default.toml", "realtime.toml", "low-latency.toml"] {
            let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("stacks").join(f);
            let spec = LaunchFile::load(&p).expect(f);
            assert!(
                spec.processes
                    .iter()
                    .any(|p| p.name == ProcessName::Planner)
            );
        }
    }

    #[test]
    fn bad_launch_files_name_the_field_and_rule() {
        let base = "scenario = \"s.toml\"\nalgorithm = \"hybrid\"\n";
        let cases = [
            (
                format!(
                    "{base}colour = 1\n[[process]]\nname = \"planner\"\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "colour",
            ),
            (
                format!("{base}[[process]]\nname = \"plotter\"\n"),
                "process[0].name",
            ),
            (
                format!("{base}[[process]]\nname = \"planner\"\n"),
                "needs a `sensor-sim`",
            ),
            (
                "scenario = \"s.toml\"\nalgorithm = \"magic\"\n".to_string(),
                "`algorithm`: unknown variant `magic`",
            ),
            (
                format!("{base}mode = \"turbo\"\n"),
                "`mode`: unknown variant `turbo`",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\nrestart = {{ policy = \"on-failure\", max_restarts = 2, delay_s = -1.0 }}\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "delay_s",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\nrestart = {{ policy = \"sometimes\" }}\n"
                ),
                "unknown variant",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\nrestart = {{ policy = \"on-failure\", max_restarts = 2, delay_s = 1.0, delay_growth = 0.5 }}\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`process[0].restart.delay_growth` (process `planner`): must be a factor from 1",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\nrestart = {{ policy = \"on-failure\", max_restarts = 2, delay_s = 1.0, max_delay_s = 0.5 }}\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`process[0].restart.max_delay_s` (process `planner`): must be from delay_s (1)",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\n[[process]]\nname = \"sensor-sim\"\nrequired = false\n"
                ),
                "`process[1].required` (process `sensor-sim`): `sensor-sim` is always required",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\ncpus = [4096]\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`process[0].cpus` (process `planner`): CPU 4096 does not exist",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\ncpus = []\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`process[0].cpus` (process `planner`): must name at least one CPU",
            ),
            (
                format!(
                    "{base}spin_us = 500000\n[[process]]\nname = \"planner\"\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`spin_us`: must be from 0 (off) to 100000 us",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\nsigterm_timeout_s = -2\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`process[0].sigterm_timeout_s` (process `planner`): must be from 0 to 600 s",
            ),
            (
                format!(
                    "{base}[[process]]\nname = \"planner\"\nsigkill_timeout_s = \"soon\"\n[[process]]\nname = \"sensor-sim\"\n"
                ),
                "`process[0].sigkill_timeout_s` (process `planner`): ",
            ),
        ];
        for (text, needle) in cases {
            let e = LaunchFile::parse(&text, "bad.toml").expect_err(&text);
            let msg = e.to_string();
            assert!(msg.starts_with("bad.toml: "), "{msg}");
            assert!(msg.contains(needle), "{msg} should mention {needle}");
        }
    }
}
