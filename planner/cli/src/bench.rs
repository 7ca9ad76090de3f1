//! `planner bench`: every scenario of a suite with every named algorithm (and seed), in
//! parallel on all cores, written as `results.csv` (one row per run, deterministic),
//! `timings.csv` (the compute times, which are not), `results.md` (the survey-style tables per
//! suite and algorithm) and one SVG figure per scenario.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use glam::DVec2;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use planner::params::Params;
use planner::sim::{self, Outcome, RunReport};
use planner::world::{Scenario, Shape, barn};
use planner::{Algorithm, Event};

/// One finished run and what its figure needs.
struct Run {
    scenario: usize,
    seed: u64,
    algorithm: Algorithm,
    report: RunReport,
    trajectory: Vec<DVec2>,
    virtual_targets: Vec<DVec2>,
    replans: Vec<DVec2>,
}

/// The farthest the robot was from where it ended over the last `window` seconds of a
/// trajectory sampled every `dt` (its final position last): how much a run that timed out
/// was still moving.
fn last_displacement(trajectory: &[DVec2], dt: f64, window: f64) -> f64 {
    let Some(end) = trajectory.last() else {
        return 0.0;
    };
    let n = ((window / dt).round() as usize + 1).min(trajectory.len());
    trajectory[trajectory.len() - n..]
        .iter()
        .map(|p| (*p - *end).length())
        .fold(0.0, f64::max)
}

/// The colours of the algorithms in the figures (by position in [`Algorithm::ALL`]).
const COLOURS: [&str; 11] = [
    "#7f7f7f", "#e377c2", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#1f77b4",
    "#bcbd22", "#d62728", "#000000",
];

fn colour(a: Algorithm) -> &'static str {
    let i = Algorithm::ALL.iter().position(|x| *x == a).unwrap_or(0);
    COLOURS[i % COLOURS.len()]
}

/// The suite a file belongs to: its first folder under the suite root (or the root's name).
fn suite_of(root: &Path, file: &Path) -> String {
    file.strip_prefix(root)
        .ok()
        .and_then(|r| r.components().next())
        .filter(|_| file.parent() != Some(root))
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .unwrap_or_else(|| {
            root.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| ".".into())
        })
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Runs the benchmark and writes its files into `out`.
#[allow(clippy::too_many_arguments)]
pub fn run(
    root: &Path,
    files: &[PathBuf],
    scenarios: &[Scenario],
    algorithms: &[Algorithm],
    params: &Params,
    seeds: u64,
    out: &Path,
    svg_only_failures: bool,
) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let jobs: Vec<(usize, u64, Algorithm)> = (0..scenarios.len())
        .flat_map(|i| {
            let n = if scenarios[i].sensor.is_noisy() {
                seeds
            } else {
                1
            };
            (0..n).flat_map(move |k| algorithms.iter().map(move |a| (i, k, *a)))
        })
        .collect();
    let bar = ProgressBar::with_draw_target(
        Some((jobs.len() + scenarios.len()) as u64),
        if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("optimal paths");
    let optimal: Vec<Option<f64>> = scenarios
        .par_iter()
        .map(|s| {
            let o = s.optimal_bound();
            bar.inc(1);
            o
        })
        .collect();
    bar.set_message("runs");
    let mut runs: Vec<Run> = jobs
        .par_iter()
        .map(|&(i, k, a)| {
            let mut s = scenarios[i].clone();
            s.sensor.seed = s.sensor.seed.wrapping_add(k);
            let mut trajectory = Vec::new();
            let mut virtual_targets = Vec::new();
            let mut replans = Vec::new();
            let mut report = sim::run(&s, a, params, |r| {
                trajectory.push(r.position);
                for e in &r.output.events {
                    match e {
                        Event::VirtualTargetPlaced { point, .. } => virtual_targets.push(*point),
                        Event::Replanned { position, .. } => replans.push(*position),
                        _ => {}
                    }
                }
            });
            report.seed = s.sensor.seed;
            trajectory.push(report.final_position);
            bar.inc(1);
            Run {
                scenario: i,
                seed: s.sensor.seed,
                algorithm: a,
                report,
                trajectory,
                virtual_targets,
                replans,
            }
        })
        .collect();
    bar.finish_and_clear();
    // Deterministic order whatever the threads did.
    runs.sort_by_key(|r| {
        (
            r.scenario,
            r.seed,
            Algorithm::ALL.iter().position(|x| *x == r.algorithm),
        )
    });

    let mut csv = String::from(
        "suite,file,scenario,algorithm,seed,outcome,reason,path_length,iterations,sim_time,energy_j,min_clearance,local_minima,replans,mode_switches,virtual_targets,final_distance,optimal_length,length_ratio,barn_metric,last_10s_displacement\n",
    );
    let mut timings = String::from(
        "file,algorithm,seed,compute_s,steps,max_step_s,replans,replan_s,max_replan_step_s\n",
    );
    for r in &runs {
        let p = &r.report;
        let file = files[r.scenario]
            .strip_prefix(root)
            .unwrap_or(&files[r.scenario])
            .display()
            .to_string();
        let (opt, ratio) = match optimal[r.scenario] {
            Some(o) if p.outcome == Outcome::Reached && o > 0.0 => {
                (format!("{o}"), format!("{}", p.path_length / o))
            }
            Some(o) => (format!("{o}"), String::new()),
            None => (String::new(), String::new()),
        };
        let barn = barn_metric(&scenarios[r.scenario], p).map_or(String::new(), |m| m.to_string());
        let recent = last_displacement(&r.trajectory, scenarios[r.scenario].sim.dt, 10.0);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{opt},{ratio},{barn},{recent}",
            csv_field(&suite_of(root, &files[r.scenario])),
            csv_field(&file),
            csv_field(&p.scenario),
            p.algorithm,
            p.seed,
            p.outcome.label(),
            csv_field(&p.reason),
            p.path_length,
            p.iterations,
            p.sim_time,
            p.energy_j,
            p.min_clearance,
            p.local_minima,
            p.replans,
            p.mode_switches,
            p.virtual_targets,
            p.final_distance,
        );
        let _ = writeln!(
            timings,
            "{},{},{},{},{},{},{},{},{}",
            csv_field(&file),
            p.algorithm,
            p.seed,
            p.compute_s,
            p.iterations,
            p.max_step_s,
            p.replans,
            p.replan_s,
            p.max_replan_step_s
        );
    }
    std::fs::write(out.join("results.csv"), csv).context("writing results.csv")?;
    std::fs::write(out.join("timings.csv"), timings).context("writing timings.csv")?;

    // results.md: one table per suite.
    let mut md = String::from("# Benchmark results\n\n");
    let noisy = scenarios.iter().filter(|s| s.sensor.is_noisy()).count();
    let seeds_note = if seeds > 1 {
        format!(", {seeds} sensor seeds of each of the {noisy} with sensor noise")
    } else {
        String::new()
    };
    let _ = writeln!(
        md,
        "{} scenario(s) x {} algorithm(s){seeds_note} = {} runs. Means are over the reached runs; the ratio is the path length over the true shortest path (less the goal tolerance).\n",
        scenarios.len(),
        algorithms.len(),
        runs.len()
    );
    let mut suites: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, f) in files.iter().enumerate() {
        suites.entry(suite_of(root, f)).or_default().push(i);
    }
    for (name, members) in &suites {
        let rows: Vec<(usize, RunReport)> = runs
            .iter()
            .filter(|r| members.contains(&r.scenario))
            .map(|r| (r.scenario, r.report.clone()))
            .collect();
        let _ = writeln!(md, "## {name} ({} scenarios)\n", members.len());
        md.push_str(&crate::command::compare::summary_table(
            algorithms, &rows, &optimal,
        ));
        md.push('\n');
    }
    if scenarios.iter().any(|s| s.barn.is_some()) {
        md.push_str(&barn_table(scenarios, algorithms, &runs));
        if let Some((table, json)) = calibration(scenarios, &runs) {
            md.push_str(&table);
            std::fs::write(
                out.join("calibration.json"),
                serde_json::to_string_pretty(&json)? + "\n",
            )
            .context("writing calibration.json")?;
        }
    }
    std::fs::write(out.join("results.md"), md).context("writing results.md")?;

    // One figure per scenario (the first seed).
    let svg_dir = out.join("svg");
    std::fs::create_dir_all(&svg_dir).context("creating the svg folder")?;
    for (i, s) in scenarios.iter().enumerate() {
        let mine: Vec<&Run> = runs
            .iter()
            .filter(|r| r.scenario == i && r.seed == s.sensor.seed)
            .collect();
        if svg_only_failures && mine.iter().all(|r| r.report.outcome == Outcome::Reached) {
            continue;
        }
        let name = files[i]
            .strip_prefix(root)
            .unwrap_or(&files[i])
            .with_extension("svg")
            .display()
            .to_string()
            .replace('/', "__");
        std::fs::write(svg_dir.join(name), figure(s, &mine)).context("writing a figure")?;
    }
    Ok(())
}

/// A grid step of 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    let raw = raw.max(1e-9);
    let base = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .find(|s| *s >= raw - 1e-12)
        .unwrap_or(10.0 * base)
}

/// A tick label: an integer when it is one, else two decimals.
fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.2}")
    }
}

/// The BARN metric of a run, for a scenario with a reference path.
fn barn_metric(s: &Scenario, r: &RunReport) -> Option<f64> {
    let b = s.barn.as_ref()?;
    let t_opt = b.optimal_time(s.robot.start, s.robot.goal);
    Some(barn::metric(
        r.outcome == Outcome::Reached,
        r.sim_time,
        t_opt,
    ))
}

/// One DWA run of the organisers: success, collided, timed out, time (s).
type DwaRun = (bool, bool, bool, f64);

/// DWA's runs of the organisers (`dwa_out.txt` beside the reference paths), per world index.
fn dwa_runs(s: &Scenario) -> Option<BTreeMap<u32, Vec<DwaRun>>> {
    let file = s
        .barn
        .as_ref()?
        .reference_path
        .parent()?
        .join("dwa_out.txt");
    let text = std::fs::read_to_string(&file).ok()?;
    let mut out: BTreeMap<u32, Vec<DwaRun>> = BTreeMap::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 5 {
            continue;
        }
        let (Ok(w), Ok(ok), Ok(hit), Ok(late), Ok(t)) = (
            f[0].parse::<u32>(),
            f[1].parse::<u8>(),
            f[2].parse::<u8>(),
            f[3].parse::<u8>(),
            f[4].parse::<f64>(),
        ) else {
            continue;
        };
        out.entry(w)
            .or_default()
            .push((ok == 1, hit == 1, late == 1, t));
    }
    Some(out)
}

/// The BARN world of a scenario: N of its reference path `path_N.npy` (whatever the
/// scenario is called).
fn barn_index(s: &Scenario) -> Option<u32> {
    let stem = s.barn.as_ref()?.reference_path.file_stem()?.to_str()?;
    stem.strip_prefix("path_")?.parse().ok()
}

/// The BARN table: per algorithm, success, collisions, timeouts, other ends, the mean metric,
/// the mean and worst control step; and the organisers' DWA on the same worlds.
fn barn_table(scenarios: &[Scenario], algorithms: &[Algorithm], runs: &[Run]) -> String {
    let mut md = String::new();
    let worlds: Vec<usize> = (0..scenarios.len())
        .filter(|&i| scenarios[i].barn.is_some())
        .collect();
    let _ = writeln!(
        md,
        "## BARN ({} worlds)\n\nSuccess: within 1 m of the goal before 100 s with no collision; the metric is `success * t_opt / clip(t, 2 t_opt, 8 t_opt)` with `t_opt` the reference path at 2 m/s, averaged over the runs. Step times are wall clock, per control step; a replan step is a control step that replanned (the first plan not counted).\n",
        worlds.len()
    );
    let _ = writeln!(
        md,
        "| algorithm | runs | success | collisions | timeouts | other | mean metric | mean step (ms) | worst step (ms) | replans per run | mean replan step (ms) | worst replan step (ms) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for a in algorithms {
        let mine: Vec<&Run> = runs
            .iter()
            .filter(|r| r.algorithm == *a && scenarios[r.scenario].barn.is_some())
            .collect();
        if mine.is_empty() {
            continue;
        }
        let n = mine.len();
        let count = |o: Outcome| mine.iter().filter(|r| r.report.outcome == o).count();
        let (ok, hit, late) = (
            count(Outcome::Reached),
            count(Outcome::Collision),
            count(Outcome::Timeout),
        );
        let metric: f64 = mine
            .iter()
            .filter_map(|r| barn_metric(&scenarios[r.scenario], &r.report))
            .sum::<f64>()
            / n as f64;
        let steps: u64 = mine.iter().map(|r| r.report.iterations.max(1)).sum();
        let compute: f64 = mine.iter().map(|r| r.report.compute_s).sum();
        let worst = mine.iter().map(|r| r.report.max_step_s).fold(0.0, f64::max);
        let replans: u32 = mine.iter().map(|r| r.report.replans).sum();
        let replanning: f64 = mine.iter().map(|r| r.report.replan_s).sum();
        let worst_replan = mine
            .iter()
            .map(|r| r.report.max_replan_step_s)
            .fold(0.0, f64::max);
        let (mean_replan, worst_replan) = if replans > 0 {
            (
                format!("{:.3}", 1e3 * replanning / f64::from(replans)),
                format!("{:.2}", 1e3 * worst_replan),
            )
        } else {
            ("-".into(), "-".into())
        };
        let _ = writeln!(
            md,
            "| {a} | {n} | {ok} ({:.0} %) | {hit} | {late} | {} | {metric:.3} | {:.3} | {:.2} | {:.1} | {mean_replan} | {worst_replan} |",
            100.0 * ok as f64 / n as f64,
            n - ok - hit - late,
            1e3 * compute / steps as f64,
            1e3 * worst,
            f64::from(replans) / n as f64,
        );
    }
    let dwa = worlds.first().and_then(|&i| dwa_runs(&scenarios[i]));
    if let Some(dwa) = dwa {
        let (mut n, mut ok, mut hit, mut late, mut metric, mut covered) = (0, 0, 0, 0, 0.0, 0);
        for &i in &worlds {
            let s = &scenarios[i];
            let Some(runs) = barn_index(s).and_then(|w| dwa.get(&w)) else {
                continue;
            };
            covered += 1;
            let t_opt = s
                .barn
                .as_ref()
                .map_or(0.0, |b| b.optimal_time(s.robot.start, s.robot.goal));
            for &(success, collided, timed_out, t) in runs {
                n += 1;
                ok += usize::from(success);
                hit += usize::from(collided);
                late += usize::from(timed_out);
                metric += barn::metric(success, t, t_opt);
            }
        }
        if n > 0 {
            let _ = writeln!(
                md,
                "| DWA (the organisers' runs in Gazebo, {covered} of these worlds, `dwa_out.txt`) | {n} | {ok} ({:.0} %) | {hit} | {late} | {} | {:.3} | - | - | - | - | - |",
                100.0 * ok as f64 / n as f64,
                n - ok - hit - late,
                metric / n as f64
            );
        }
    }
    md.push('\n');
    md
}

/// Ranks with ties averaged (1-based), for Spearman's rho.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut out = vec![0.0; v.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            out[k] = rank;
        }
        i = j + 1;
    }
    out
}

/// Spearman's rank correlation: Pearson's on the tie-averaged ranks; `None` when either side
/// has no spread.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    (va > 0.0 && vb > 0.0).then(|| cov / (va * vb).sqrt())
}

/// Runs of one side of the calibration, counted (as floats: they are averaged).
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    runs: f64,
    reached: f64,
    /// The sum of the successful runs' times (s).
    time: f64,
    collisions: f64,
}

impl Tally {
    fn add(&mut self, reached: bool, collided: bool, time: f64) {
        self.runs += 1.0;
        if reached {
            self.reached += 1.0;
            self.time += time;
        }
        if collided {
            self.collisions += 1.0;
        }
    }

    fn sum<'a>(tallies: impl Iterator<Item = &'a Tally>) -> Tally {
        tallies.fold(Tally::default(), |a, t| Tally {
            runs: a.runs + t.runs,
            reached: a.reached + t.reached,
            time: a.time + t.time,
            collisions: a.collisions + t.collisions,
        })
    }

    fn rate(&self) -> f64 {
        self.reached / self.runs
    }

    fn mean_time(&self) -> Option<f64> {
        (self.reached > 0.0).then(|| self.time / self.reached)
    }
}

/// The calibration of `dwa` against the organisers' Gazebo runs of the same worlds: per world,
/// the success rate over the seeds here and there; overall success, the mean time of the
/// successful runs, and the rank correlation of the per-world success rates.
fn calibration(scenarios: &[Scenario], runs: &[Run]) -> Option<(String, serde_json::Value)> {
    let first = scenarios.iter().find(|s| s.barn.is_some())?;
    let gazebo = dwa_runs(first)?;
    // Per world: ours, and Gazebo's.
    let mut worlds: BTreeMap<u32, (Tally, Tally)> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.algorithm == Algorithm::Dwa) {
        let s = &scenarios[r.scenario];
        let Some(w) = barn_index(s) else { continue };
        let Some(theirs) = gazebo.get(&w) else {
            continue;
        };
        let (ours, _) = worlds.entry(w).or_insert_with(|| {
            let mut g = Tally::default();
            for &(ok, hit, _, t) in theirs {
                g.add(ok, hit, t);
            }
            (Tally::default(), g)
        });
        ours.add(
            r.report.outcome == Outcome::Reached,
            r.report.outcome == Outcome::Collision,
            r.report.sim_time,
        );
    }
    if worlds.is_empty() {
        return None;
    }
    let ours = Tally::sum(worlds.values().map(|(o, _)| o));
    let theirs = Tally::sum(worlds.values().map(|(_, g)| g));
    let ours_rate: Vec<f64> = worlds.values().map(|(o, _)| o.rate()).collect();
    let theirs_rate: Vec<f64> = worlds.values().map(|(_, g)| g.rate()).collect();
    let rho = spearman(&ours_rate, &theirs_rate);
    let fmt = |v: Option<f64>, digits: usize| v.map_or("-".into(), |v| format!("{v:.digits$}"));
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Calibration: `dwa` here against the organisers' DWA in Gazebo ({} worlds)\n\nPer world, the share of runs that reached the goal (here over the sensor seeds, there over their 10 runs); the rank correlation is Spearman's, ties averaged, of the per-world shares.\n",
        worlds.len()
    );
    let _ = writeln!(
        md,
        "| | runs | success | collisions | mean time of the successful runs (s) |\n|---|---:|---:|---:|---:|"
    );
    for (t, name) in [
        (&ours, "`dwa` here"),
        (&theirs, "DWA in Gazebo (`dwa_out.txt`)"),
    ] {
        let _ = writeln!(
            md,
            "| {name} | {} | {} ({:.0} %) | {} | {} |",
            t.runs,
            t.reached,
            100.0 * t.rate(),
            t.collisions,
            fmt(t.mean_time(), 1)
        );
    }
    let _ = writeln!(
        md,
        "\nRank correlation of the per-world success rates: {}.\n",
        fmt(rho, 3)
    );
    let _ = writeln!(md, "| world | here | Gazebo |\n|---:|---:|---:|");
    for (w, (o, g)) in &worlds {
        let _ = writeln!(
            md,
            "| {w} | {}/{} | {}/{} |",
            o.reached, o.runs, g.reached, g.runs
        );
    }
    md.push('\n');
    let json = serde_json::json!({
        "worlds": worlds.len(),
        "runs": ours.runs,
        "success": ours.rate(),
        "collisions": ours.collisions,
        "mean_success_time_s": ours.mean_time(),
        "gazebo_runs": theirs.runs,
        "gazebo_success": theirs.rate(),
        "gazebo_collisions": theirs.collisions,
        "gazebo_mean_success_time_s": theirs.mean_time(),
        "spearman_success_rate": rho,
        "per_world": worlds.iter().map(|(w, (o, g))| serde_json::json!({
            "world": w, "runs": o.runs, "success": o.reached, "gazebo_runs": g.runs, "gazebo_success": g.reached,
        })).collect::<Vec<_>>(),
    });
    Some((md, json))
}

/// An SVG figure: obstacles, start, goal, each algorithm's trajectory in its colour with a
/// legend, virtual targets (x) and replan points (o).
fn figure(s: &Scenario, runs: &[&Run]) -> String {
    let (min, max) = (s.bounds.min, s.bounds.max);
    let size = max - min;
    // The plot, with room for the axes' labels on the left and below.
    let (left, bottom, top, right) = (52.0, 34.0, 8.0, 12.0);
    let plot_w = 860.0;
    let scale = plot_w / size.x.max(1e-9);
    let plot_h = size.y * scale;
    let (width, height) = (left + plot_w + right, top + plot_h + bottom);
    let legend_h = 20.0 * (runs.len() as f64 + 2.0);
    let px = |p: DVec2| (left + (p.x - min.x) * scale, top + (max.y - p.y) * scale);
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{:.0}" viewBox="0 0 {width:.0} {:.0}" font-family="sans-serif" font-size="12">"#,
        height + legend_h,
        height + legend_h
    );
    let _ = writeln!(
        o,
        r##"<rect x="0" y="0" width="{width:.0}" height="{:.0}" fill="#ffffff"/>"##,
        height + legend_h
    );
    // A grid in metres, every 1, 2 or 5 times a power of ten (about ten lines across).
    let step = nice_step(size.x.max(size.y) / 10.0);
    let mut gx = (min.x / step).ceil() * step;
    while gx <= max.x + 1e-9 {
        let (x, _) = px(DVec2::new(gx, min.y));
        let _ = writeln!(
            o,
            r##"<line x1="{x:.1}" y1="{top:.1}" x2="{x:.1}" y2="{:.1}" stroke="#e4e4e4"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            top + plot_h,
            top + plot_h + 15.0,
            tick(gx)
        );
        gx += step;
    }
    let mut gy = (min.y / step).ceil() * step;
    while gy <= max.y + 1e-9 {
        let (_, y) = px(DVec2::new(min.x, gy));
        let _ = writeln!(
            o,
            r##"<line x1="{left:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            left + plot_w,
            left - 5.0,
            y + 4.0,
            tick(gy)
        );
        gy += step;
    }
    let _ = writeln!(
        o,
        r##"<rect x="{left:.1}" y="{top:.1}" width="{plot_w:.1}" height="{plot_h:.1}" fill="none" stroke="#000000"/><text x="{:.1}" y="{:.1}" text-anchor="middle">x (m)</text><text x="12" y="{:.1}" text-anchor="middle" transform="rotate(-90 12 {:.1})">y (m)</text>"##,
        left + plot_w / 2.0,
        top + plot_h + 30.0,
        top + plot_h / 2.0,
        top + plot_h / 2.0
    );
    let shape_path = |shape: &Shape| -> String {
        let mut d = String::new();
        for (k, p) in shape.outline(32).iter().enumerate() {
            let (x, y) = px(*p);
            let _ = write!(d, "{}{x:.1},{y:.1} ", if k == 0 { "M" } else { "L" });
        }
        d.push('Z');
        d
    };
    for shape in s.static_map() {
        let _ = writeln!(o, r##"<path d="{}" fill="#404040"/>"##, shape_path(&shape));
    }
    for ob in &s.obstacles {
        let moving = ob.is_moving();
        let _ = writeln!(
            o,
            r##"<path d="{}" fill="{}" stroke="#202020" stroke-dasharray="{}"/>"##,
            shape_path(&ob.shape),
            if moving { "#c8c8ff" } else { "#a0a0a0" },
            if moving { "4 2" } else { "none" }
        );
    }
    // The moving obstacles' tracks (their centres over the longest run), dotted.
    let horizon = runs.iter().map(|r| r.report.sim_time).fold(0.0, f64::max);
    for ob in s.obstacles.iter().filter(|o| o.is_moving()) {
        let c = ob.shape.center();
        let n = 200;
        let mut d = String::new();
        for k in 0..=n {
            let (shift, _) = ob.motion_at(horizon * k as f64 / n as f64, &s.bounds);
            let (x, y) = px(c + shift);
            let _ = write!(d, "{}{x:.1},{y:.1} ", if k == 0 { "M" } else { "L" });
        }
        let _ = writeln!(
            o,
            r##"<path d="{d}" fill="none" stroke="#6060c0" stroke-width="1" stroke-dasharray="1 3"/>"##
        );
    }
    // The true shortest path of the disc (a footprint's inscribed one) around the static
    // obstacles, dashed.
    if let Some(best) = s.optimal_path() {
        let mut d = String::new();
        for (k, p) in best.points.iter().enumerate() {
            let (x, y) = px(*p);
            let _ = write!(d, "{}{x:.1},{y:.1} ", if k == 0 { "M" } else { "L" });
        }
        let _ = writeln!(
            o,
            r##"<path d="{d}" fill="none" stroke="#000000" stroke-width="1.5" stroke-dasharray="6 4"/>"##
        );
    }
    for r in runs {
        let c = colour(r.algorithm);
        let mut d = String::new();
        for (k, p) in r.trajectory.iter().enumerate() {
            let (x, y) = px(*p);
            let _ = write!(d, "{}{x:.1},{y:.1} ", if k == 0 { "M" } else { "L" });
        }
        let _ = writeln!(
            o,
            r#"<path d="{d}" fill="none" stroke="{c}" stroke-width="2" stroke-opacity="0.85"/>"#
        );
        for v in &r.virtual_targets {
            let (x, y) = px(*v);
            let _ = writeln!(
                o,
                r#"<path d="M{:.1},{:.1} L{:.1},{:.1} M{:.1},{:.1} L{:.1},{:.1}" stroke="{c}" stroke-width="2"/>"#,
                x - 4.0,
                y - 4.0,
                x + 4.0,
                y + 4.0,
                x - 4.0,
                y + 4.0,
                x + 4.0,
                y - 4.0
            );
        }
        for v in r.replans.iter().skip(1) {
            let (x, y) = px(*v);
            let _ = writeln!(
                o,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="none" stroke="{c}" stroke-width="2"/>"#
            );
        }
    }
    let (sx, sy) = px(s.robot.start);
    let (gx, gy) = px(s.robot.goal);
    let r = (s.robot.radius * scale).max(3.0);
    let _ = writeln!(
        o,
        r##"<circle cx="{sx:.1}" cy="{sy:.1}" r="{r:.1}" fill="#00a000"/>"##
    );
    let _ = writeln!(
        o,
        r##"<circle cx="{gx:.1}" cy="{gy:.1}" r="{r:.1}" fill="#d00000"/>"##
    );
    let _ = writeln!(
        o,
        r##"<text x="6" y="{:.1}">{} (start green, goal red; x virtual target, o replan; dashed: the true shortest path; dotted: moving obstacles' tracks)</text>"##,
        height + 15.0,
        s.name
    );
    for (k, run) in runs.iter().enumerate() {
        let y = height + 15.0 + 20.0 * (k as f64 + 1.0);
        let _ = writeln!(
            o,
            r#"<rect x="6" y="{:.1}" width="18" height="4" fill="{}"/><text x="30" y="{y:.1}">{}: {} ({:.2} m)</text>"#,
            y - 6.0,
            colour(run.algorithm),
            run.algorithm,
            run.report.outcome.label(),
            run.report.path_length
        );
    }
    o.push_str("</svg>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_averages_ties_and_knows_no_spread() {
        let r = spearman(&[1.0, 2.0, 3.0, 4.0], &[10.0, 20.0, 30.0, 40.0]).expect("spread");
        assert!((r - 1.0).abs() < 1e-12);
        let r = spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).expect("spread");
        assert!((r + 1.0).abs() < 1e-12);
        assert_eq!(ranks(&[0.5, 1.0, 1.0, 0.0]), vec![2.0, 3.5, 3.5, 1.0]);
        // Pearson's on the ranks [2, 3.5, 3.5, 1] and [1, 2, 3, 4]: -1.5 / sqrt(4.5 * 5).
        let r = spearman(&[0.5, 1.0, 1.0, 0.0], &[1.0, 2.0, 3.0, 4.0]).expect("spread");
        assert!((r + 1.5 / 22.5f64.sqrt()).abs() < 1e-12, "{r}");
        assert_eq!(spearman(&[1.0, 1.0], &[0.0, 1.0]), None);
    }
}
