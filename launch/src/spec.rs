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
    /// A process whose heartbeat (`<name>.alive` in the run folder) is older than this is
    /// killed and handled like a failure (s; 0 turns the watch off).
    #[serde(default = "hang_timeout")]
    pub hang_timeout_s: f64,
}

fn hang_timeout() -> f64 {
    5.0
}

/// What to do when a process fails before the run ends.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, tag = "policy", rename_all = "kebab-case")]
pub enum Restart {
    /// The run stops (the other processes are stopped).
    #[default]
    Never,
    /// Restart it after `delay_s`, at most `max_restarts` times.
    OnFailure { max_restarts: u32, delay_s: f64 },
}

/// A launch file error: the file, the field and the rule.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {}{rule}", if field.is_empty() { String::new() } else { format!("`{field}`: ") })]
pub struct SpecError {
    pub file: String,
    /// The field path (`process[0].restart.delay_s`); empty for the file as a whole.
    pub field: String,
    pub rule: String,
}

impl LaunchFile {
    /// Parses and validates launch-file text; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<LaunchFile, SpecError> {
        let err = |field: &str, rule: String| SpecError {
            file: name.to_string(),
            field: field.to_string(),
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
            if let Restart::OnFailure { delay_s, .. } = p.restart
                && !(delay_s.is_finite() && (0.0..=60.0).contains(&delay_s))
            {
                return Err(err(
                    &format!("process[{i}].restart.delay_s"),
                    "must be from 0 to 60 s".into(),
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
            rule: format!("cannot read the launch file: {e}"),
        })?;
        LaunchFile::parse(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_launch_files_are_valid() {
        for f in ["default.toml", "realtime.toml"] {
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
        ];
        for (text, needle) in cases {
            let e = LaunchFile::parse(&text, "bad.toml").expect_err(&text);
            let msg = e.to_string();
            assert!(msg.starts_with("bad.toml: "), "{msg}");
            assert!(msg.contains(needle), "{msg} should mention {needle}");
        }
    }
}
