//! Launch files: which processes, with which arguments, environment and restart policy, on
//! which scenario, in which mode. TOML, unknown fields rejected, every error naming the file,
//! the field and the rule.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The processes a launch file may name.
pub const PROCESSES: [&str; 3] = ["planner", "viewer-bridge", "sensor-sim"];

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    /// The scenario, relative to the launch file.
    pub scenario: PathBuf,
    /// The planner's algorithm.
    pub algorithm: String,
    /// `lockstep` or `realtime`.
    #[serde(default = "lockstep")]
    pub mode: String,
    /// Whether the planner records its run (`planner.rrd` in the run folder).
    #[serde(default = "yes")]
    pub record: bool,
    #[serde(rename = "process", default)]
    pub processes: Vec<ProcessSpec>,
}

fn yes() -> bool {
    true
}

fn lockstep() -> String {
    "lockstep".into()
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// One of [`PROCESSES`].
    pub name: String,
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
#[error("{file}: `{field}`: {rule}")]
pub struct SpecError {
    pub file: String,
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
        let spec: LaunchFile = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let field = msg
                .split('`')
                .nth(1)
                .filter(|_| msg.starts_with("unknown field") || msg.starts_with("missing field"))
                .unwrap_or("")
                .to_string();
            err(&field, msg.trim().to_string())
        })?;
        if planner::algorithm::Algorithm::parse(&spec.algorithm).is_none() {
            return Err(err(
                "algorithm",
                format!("unknown algorithm `{}`", spec.algorithm),
            ));
        }
        if spec.mode != "lockstep" && spec.mode != "realtime" {
            return Err(err(
                "mode",
                format!("must be `lockstep` or `realtime`, found `{}`", spec.mode),
            ));
        }
        for (i, p) in spec.processes.iter().enumerate() {
            if !PROCESSES.contains(&p.name.as_str()) {
                return Err(err(
                    &format!("process[{i}].name"),
                    format!(
                        "must be one of {}, found `{}`",
                        PROCESSES.join(", "),
                        p.name
                    ),
                ));
            }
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
        for required in ["planner", "sensor-sim"] {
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
            assert!(spec.processes.iter().any(|p| p.name == "planner"));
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
                "unknown algorithm",
            ),
            (format!("{base}mode = \"turbo\"\n"), "`mode`"),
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
