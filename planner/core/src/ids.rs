//! The names of a run of the process stack and of its processes, validated once where they
//! enter (a flag, a launch file) and passed as types from there on.

use std::fmt;
use std::str::FromStr;

/// Characters a run id may have at most (it is part of every iceoryx2 file name of the run).
pub const MAX_RUN_ID_LEN: usize = 64;

/// A run id: 1 to 64 ASCII letters, digits, `-` and `_`. It names the run's folder and its
/// iceoryx2 prefix ([`RunId::prefix`]), so runs side by side never see each other.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunId(String);

/// A name that breaks the rule of its kind.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error(
        "run id `{0}`: only ASCII letters, digits, `-` and `_`, 1 to {MAX_RUN_ID_LEN} characters"
    )]
    /// A run id that breaks the rule (the text given).
    RunId(String),
    #[error("process name `{0}`: expected one of planner, sensor-sim, viewer-bridge")]
    /// A process name that names no process (the text given).
    Process(String),
}

impl RunId {
    /// Validates `id`.
    pub fn new(id: &str) -> Result<RunId, NameError> {
        let ok = !id.is_empty()
            && id.len() <= MAX_RUN_ID_LEN
            && id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if ok {
            Ok(RunId(id.to_string()))
        } else {
            Err(NameError::RunId(id.to_string()))
        }
    }

    /// The id.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The iceoryx2 prefix of the run: every file its nodes and services create starts with it.
    pub fn prefix(&self) -> String {
        format!("apf_{}_", self.0)
    }
}

impl FromStr for RunId {
    type Err = NameError;

    fn from_str(s: &str) -> Result<RunId, NameError> {
        RunId::new(s)
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The processes of the stack, by their binary names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProcessName {
    /// `planner run`.
    Planner,
    /// `sensor-sim`.
    SensorSim,
    /// `viewer-bridge`.
    ViewerBridge,
}

impl ProcessName {
    /// Every process, in start order (the planner and the viewer before the sensor).
    pub const ALL: [ProcessName; 3] = [
        ProcessName::Planner,
        ProcessName::ViewerBridge,
        ProcessName::SensorSim,
    ];

    /// The binary's (and the iceoryx2 node's) name.
    pub fn as_str(self) -> &'static str {
        match self {
            ProcessName::Planner => "planner",
            ProcessName::SensorSim => "sensor-sim",
            ProcessName::ViewerBridge => "viewer-bridge",
        }
    }
}

impl FromStr for ProcessName {
    type Err = NameError;

    fn from_str(s: &str) -> Result<ProcessName, NameError> {
        ProcessName::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| NameError::Process(s.to_string()))
    }
}

impl fmt::Display for ProcessName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_ids_are_validated() {
        assert_eq!(
            RunId::new("run-1_a").map(|r| r.prefix()),
            Ok("apf_run-1_a_".into())
        );
        for bad in ["", "a b", "x/y", "é", &"a".repeat(65)] {
            assert!(RunId::new(bad).is_err(), "{bad:?}");
        }
        assert!(RunId::new(&"a".repeat(64)).is_ok());
    }

    #[test]
    fn process_names_round_trip() {
        for p in ProcessName::ALL {
            assert_eq!(p.as_str().parse::<ProcessName>(), Ok(p));
        }
        assert!("launch".parse::<ProcessName>().is_err());
    }
}
