//! `planner compare`: algorithms on every scenario of a folder, as a Markdown table.

use std::process::ExitCode;

use super::{Suite, SuiteArgs};
use anyhow::Result;
use planner::sim::{self, Outcome, RunReport};
use planner::{Algorithm, Scenario};

/// Run algorithms on every scenario of a folder and print a Markdown table.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub runs: SuiteArgs,
    /// One row per algorithm (success rate, means over the reached runs) instead of one
    /// row per run.
    #[arg(long)]
    pub summary: bool,
}

/// Runs `planner compare`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args { runs, summary } = args;
    let Suite {
        scenarios,
        algorithms,
        params,
        ..
    } = runs.load()?;
    let optimal: Vec<Option<f64>> = scenarios.iter().map(Scenario::optimal_bound).collect();
    let mut runs: Vec<(usize, RunReport)> = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        for a in &algorithms {
            runs.push((i, sim::run(s, *a, &params, |_| {})));
        }
    }
    if summary {
        print_summary(&algorithms, &runs, &optimal);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "| scenario | algorithm | outcome | path length (m) | optimal (m) | ratio | iterations | energy (J) | min clearance (m) | local minima | replans |"
    );
    println!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (i, r) in &runs {
        let (opt, ratio) = match optimal[*i] {
            Some(o) => (
                format!("{o:.2}"),
                if r.outcome == Outcome::Reached {
                    format!("{:.3}", r.path_length / o)
                } else {
                    "-".into()
                },
            ),
            None => ("-".into(), "-".into()),
        };
        println!(
            "| {} | {} | {} | {:.2} | {opt} | {ratio} | {} | {:.0} | {:.3} | {} | {} |",
            r.scenario,
            r.algorithm,
            r.outcome.label(),
            r.path_length,
            r.iterations,
            r.energy_j,
            r.min_clearance,
            r.local_minima,
            r.replans
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(algorithms: &[Algorithm], runs: &[(usize, RunReport)], optimal: &[Option<f64>]) {
    print!("{}", summary_table(algorithms, runs, optimal));
}

/// The per-algorithm table of `compare --summary` and `bench`: success rate and means over the
/// reached runs (`optimal[i]` is the bound of the scenario of run `(i, _)`).
pub(crate) fn summary_table(
    algorithms: &[Algorithm],
    runs: &[(usize, RunReport)],
    optimal: &[Option<f64>],
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| algorithm | runs | reached | collisions | mean path length (m) | mean ratio to optimal | worst ratio | mean iterations | mean compute (ms) | mean energy (J) | mean replans |"
    );
    let _ = writeln!(
        out,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for a in algorithms {
        let mine: Vec<&(usize, RunReport)> = runs
            .iter()
            .filter(|(_, r)| r.algorithm == a.name())
            .collect();
        let reached: Vec<&(usize, RunReport)> = mine
            .iter()
            .copied()
            .filter(|(_, r)| r.outcome == Outcome::Reached)
            .collect();
        let n = reached.len().max(1) as f64;
        let mean =
            |f: &dyn Fn(&RunReport) -> f64| reached.iter().map(|(_, r)| f(r)).sum::<f64>() / n;
        let ratios: Vec<f64> = reached
            .iter()
            .filter_map(|(i, r)| optimal[*i].filter(|o| *o > 0.0).map(|o| r.path_length / o))
            .collect();
        let collisions = mine
            .iter()
            .filter(|(_, r)| r.outcome == Outcome::Collision)
            .count();
        let dash = |v: f64, digits: usize| {
            if reached.is_empty() {
                "-".to_string()
            } else {
                format!("{v:.digits$}")
            }
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} ({:.0} %) | {} | {} | {} | {} | {} | {} | {} | {} |",
            a.name(),
            mine.len(),
            reached.len(),
            100.0 * reached.len() as f64 / mine.len().max(1) as f64,
            collisions,
            dash(mean(&|r| r.path_length), 3),
            if ratios.is_empty() {
                "-".into()
            } else {
                format!("{:.4}", ratios.iter().sum::<f64>() / ratios.len() as f64)
            },
            if ratios.is_empty() {
                "-".into()
            } else {
                format!("{:.4}", ratios.iter().copied().fold(0.0, f64::max))
            },
            dash(mean(&|r| r.iterations as f64), 0),
            dash(mean(&|r| r.compute_s * 1e3), 2),
            dash(mean(&|r| r.energy_j), 0),
            dash(mean(&|r| f64::from(r.replans)), 2),
        );
    }
    out
}
