//! `planner run`: the planner as a process of the stack (started by `launch`), planning from the bus.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use planner::Algorithm;
use planner::ids::RunId;

use super::{ParamArgs, ViewerArgs, load_params};
use crate::process;

/// Run as the planner process of the stack (started by `launch`): plan from the bus.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The run id (the iceoryx2 prefix of the run's services).
    #[arg(long, value_name = "ID")]
    pub run_id: RunId,
    /// The run folder (for the ready marker).
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub run_dir: PathBuf,
    /// The algorithm.
    #[arg(long, value_enum, value_name = "NAME")]
    pub algorithm: Algorithm,
    /// Record to this Rerun file (the recording id is the run id).
    #[arg(long, value_name = "FILE.rrd")]
    pub rrd: Option<PathBuf>,
    /// With a laser, also record the beams of these steps' scans (`planner/scan/rays`), as
    /// `planner plan --record-rays` does.
    #[arg(long, value_name = "STEP,...", value_delimiter = ',')]
    pub record_rays: Vec<u64>,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    /// Low-latency mode: after each answer, spin on the pose subscriber for up to this
    /// many microseconds before blocking (0: block at once). Costs that CPU time.
    #[arg(long, value_name = "US", default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=100_000))]
    pub spin_us: u32,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// Runs `planner run`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        run_id,
        run_dir,
        algorithm,
        rrd,
        record_rays,
        viewer,
        spin_us,
        params,
    } = args;
    let params = load_params(&params)?;
    let sinks = viewer.sinks(rrd.as_deref());
    let spin = std::time::Duration::from_micros(u64::from(spin_us));
    match process::run(
        &run_id,
        &run_dir,
        algorithm,
        params,
        &sinks,
        spin,
        &record_rays,
    )? {
        process::ProcessEnd::RunEnded => tracing::info!("the run ended"),
        process::ProcessEnd::Signalled => tracing::info!("stopped by a signal"),
    }
    Ok(ExitCode::SUCCESS)
}
