//! The subcommands of `planner`, one file each: its clap `Args` and its `run`. This module holds
//! what several share: the parameter and live-viewer flags, and the loaders that turn a bad
//! file into exit 2 naming it.
//!
//! | subcommand | file |
//! |---|---|
//! | `plan` | [`plan`] |
//! | `run` | [`run`] |
//! | `check` | [`check`] |
//! | `compare` | [`compare`] |
//! | `bench` | [`bench`](mod@bench) |
//! | `movingai` | [`movingai`] |
//! | `optimal` | [`optimal`] |
//! | `generate` | [`generate`] |
//! | `params` | [`params`] |
//! | `import sdf`, `import barn` | [`import`] |

use std::path::{Path, PathBuf};

use anyhow::Result;
use planner::{Algorithm, Params, Scenario};
use planner_app::bad;
use planner_record::{Live, Sinks};

pub mod bench;
pub mod check;
pub mod compare;
pub mod generate;
pub mod import;
pub mod movingai;
pub mod optimal;
pub mod params;
pub mod plan;
pub mod run;
pub mod verify;

/// The runs `compare` and `bench` make: a suite folder, the algorithms, the parameters.
#[derive(Debug, clap::Args)]
pub struct SuiteArgs {
    /// A folder of scenario files (searched recursively for *.toml).
    #[arg(long, value_name = "DIR")]
    pub suite: PathBuf,
    /// Comma-separated algorithm names (default: all but `dwa`, which runs when named).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "A,B,...")]
    pub algorithms: Vec<Algorithm>,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// A suite, loaded: its files and scenarios, the algorithms (all when none was named) and the
/// parameters.
#[derive(Debug)]
pub struct Suite {
    /// The folder.
    pub dir: PathBuf,
    /// Every scenario file under it, sorted.
    pub files: Vec<PathBuf>,
    /// Their scenarios, in the same order.
    pub scenarios: Vec<Scenario>,
    /// The algorithms to run.
    pub algorithms: Vec<Algorithm>,
    /// The parameters.
    pub params: Params,
}

impl SuiteArgs {
    /// Loads the suite; a bad file or parameter is exit 2 naming it.
    pub fn load(&self) -> Result<Suite> {
        let params = load_params(&self.params)?;
        let (files, scenarios) = load_suite(&self.suite)?;
        Ok(Suite {
            dir: self.suite.clone(),
            files,
            scenarios,
            algorithms: all_if_none(self.algorithms.clone()),
            params,
        })
    }
}

/// The scenario files `check` and `optimal` read.
#[derive(Debug, clap::Args)]
pub struct FileArgs {
    /// Scenario files.
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct ParamArgs {
    /// A TOML file of parameter overrides (keys as in `planner params`).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// One parameter override, KEY=VALUE (repeatable; applied after --params).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Live viewing: the recording also streams to a Rerun viewer. A viewer that is not there or
/// goes away never stops the robot: one warning, and the file (`--rrd`) is written as always.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewerArgs {
    /// Stream the recording live to a Rerun viewer at URL (default: the viewer's own
    /// address, rerun+http://127.0.0.1:9876/proxy), besides the --rrd file if given.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = planner_record::DEFAULT_CONNECT_URL, value_parser = planner_record::parse_url)]
    pub connect: Option<String>,
    /// Start a Rerun viewer (the `rerun` command) and stream the recording to it live.
    #[arg(long, conflicts_with = "connect")]
    pub spawn: bool,
}

impl ViewerArgs {
    pub fn sinks(&self, file: Option<&Path>) -> Sinks {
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

pub fn load_params(args: &ParamArgs) -> Result<Params> {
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

pub fn load_scenario(path: &Path) -> Result<Scenario> {
    Scenario::load(path).map_err(|e| bad(e.to_string()))
}

/// The named algorithms (those that [run by default](Algorithm::runs_by_default), all but
/// `dwa`, when none is named).
pub fn all_if_none(algorithms: Vec<Algorithm>) -> Vec<Algorithm> {
    if algorithms.is_empty() {
        Algorithm::ALL
            .into_iter()
            .filter(|a| a.runs_by_default())
            .collect()
    } else {
        algorithms
    }
}

/// Every scenario file of a suite folder, loaded; an empty suite is bad input.
pub fn load_suite(suite: &Path) -> Result<(Vec<PathBuf>, Vec<Scenario>)> {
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
