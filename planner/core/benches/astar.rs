//! A* on the shipped MovingAI problems: this crate's exact A* (as `planner movingai` runs it:
//! jump point search with precomputed jumps and landmarks, the one-off preprocessing timed
//! apart) against the `pathfinding`
//! crate's `astar` on the same grid, the same moves (8-connected, no corner cutting) and the
//! same octile heuristic, twice: with `f64` costs (ordered-float), and with integer octile
//! costs (`u64`, straight 10^8 and diagonal round(10^8 sqrt 2)), as a Rust user would write it,
//! successors in a `Vec` both times. Prints, per map, the mean microseconds per search of each,
//! the ratios, and checks that all find the same costs as the `.scen` file.
//!
//! Then the same on generated random maps (512 x 512, each cell blocked with probability 0.1 to
//! 0.4, seeded; the MovingAI random maps are 0.1 to 0.4), on random pairs of connected free
//! cells and on problems whose lengths are spread evenly (as a `.scen` file's are), checked
//! against `pathfinding` with `u64` costs.
//!
//! Run: `cargo bench -p planner --bench astar` (optionally `-- --quick`: every 10th problem;
//! `-- --map FILE.map`, repeated: those maps, each with its `FILE.map.scen`, instead of the
//! shipped ones under `launch/movingai/` and the generated ones). A cost that differs from
//! the `.scen` file's optimal length, for ours or a baseline, is said and the exit code is 1.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ordered_float::OrderedFloat;
use planner::global::{AStar, Grid, SQRT2, octile};
use planner::world::{GridMap, SCEN_TOLERANCE, load_scen};
use rand::{Rng, SeedableRng};

/// The maps to time: each `--map FILE.map` given (its `.scen` beside it), else every `.map`
/// under `launch/movingai/` that has one, in name order.
fn maps(args: &[String]) -> Result<Vec<PathBuf>, String> {
    let mut given = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--map" {
            let m = it
                .next()
                .ok_or("--map: a MovingAI .map file must follow it")?;
            given.push(PathBuf::from(m));
        } else if let Some(m) = a.strip_prefix("--map=") {
            given.push(PathBuf::from(m));
        }
    }
    if given.is_empty() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/movingai");
        let mut stack = vec![root];
        while let Some(dir) = stack.pop() {
            let entries = std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            for entry in entries.flatten() {
                let path = entry.path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e == "map") && scen_of(&path).is_file() {
                    given.push(path);
                }
            }
        }
        given.sort_by_key(|p| p.file_name().map(|f| f.to_os_string()));
    }
    for m in &given {
        if !m.is_file() {
            return Err(format!("{}: no such map file", m.display()));
        }
        if !scen_of(m).is_file() {
            return Err(format!(
                "{}: no scenario file {} beside it (the problems to time are read from it)",
                m.display(),
                scen_of(m).display()
            ));
        }
    }
    Ok(given)
}

/// The MovingAI scenario file of a map: `FILE.map.scen`.
fn scen_of(map: &Path) -> PathBuf {
    PathBuf::from(format!("{}.scen", map.display()))
}

/// The successors of `(x, y)` under the MovingAI rule, as `pathfinding` wants them.
fn successors(map: &GridMap, (x, y): (usize, usize)) -> Vec<((usize, usize), OrderedFloat<f64>)> {
    let (xi, yi) = (x as i64, y as i64);
    let mut out = Vec::with_capacity(8);
    for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
        if map.passable(xi + dx, yi + dy) {
            out.push((((xi + dx) as usize, (yi + dy) as usize), OrderedFloat(1.0)));
        }
    }
    for (dx, dy) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
        if map.passable(xi + dx, yi + dy) && map.passable(xi + dx, yi) && map.passable(xi, yi + dy)
        {
            out.push((
                ((xi + dx) as usize, (yi + dy) as usize),
                OrderedFloat(SQRT2),
            ));
        }
    }
    out
}

/// Integer octile costs: a straight move and a diagonal one, in units of 10^-8 cells.
const STRAIGHT: u64 = 100_000_000;
const DIAGONAL: u64 = 141_421_356;

/// The successors with integer costs.
fn successors_u64(map: &GridMap, (x, y): (usize, usize)) -> Vec<((usize, usize), u64)> {
    successors(map, (x, y))
        .into_iter()
        .map(|(c, w)| (c, if w.0 == 1.0 { STRAIGHT } else { DIAGONAL }))
        .collect()
}

/// The integer octile distance (consistent with those costs).
fn octile_u64(a: (usize, usize), b: (usize, usize)) -> u64 {
    let dx = a.0.abs_diff(b.0) as u64;
    let dy = a.1.abs_diff(b.1) as u64;
    STRAIGHT * dx.max(dy) + (DIAGONAL - STRAIGHT) * dx.min(dy)
}

/// `pathfinding::astar` with integer costs: the cost in cells, or `None`.
fn pathfinding_u64(map: &GridMap, start: (usize, usize), goal: (usize, usize)) -> Option<f64> {
    pathfinding::directed::astar::astar(
        &start,
        |&c| successors_u64(map, c),
        |&c| octile_u64(c, goal),
        |&c| c == goal,
    )
    .map(|(_, c)| c as f64 / STRAIGHT as f64)
}

/// How the problems on a generated map are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pairs {
    /// Two free cells drawn uniformly.
    Random,
    /// A start drawn uniformly and a goal at an octile distance drawn uniformly up to 0.9 of
    /// the map's diagonal, as a `.scen` file spreads its problems' lengths evenly.
    Spread,
}

/// A `side` x `side` map whose cells are blocked with probability `density`, and `count`
/// pairs of distinct free cells with a path between them (by plain A*), from `seed`.
#[allow(clippy::type_complexity)]
fn random_map(
    side: usize,
    density: f64,
    seed: u64,
    count: usize,
    kind: Pairs,
) -> (GridMap, Vec<((usize, usize), (usize, usize))>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let map = GridMap {
        width: side,
        height: side,
        blocked: (0..side * side)
            .map(|_| rng.random::<f64>() < density)
            .collect(),
    };
    let grid = Grid::from_map(&map);
    let mut astar = AStar::new();
    let mut pairs = Vec::with_capacity(count);
    let longest = 0.9 * ((side - 1) as f64) * SQRT2;
    let mut length = rng.random_range(1.0..longest);
    while pairs.len() < count {
        let s = (rng.random_range(0..side), rng.random_range(0..side));
        let t = match kind {
            Pairs::Random => (rng.random_range(0..side), rng.random_range(0..side)),
            Pairs::Spread => {
                // Along a random bearing, at `length` in the octile metric.
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                let (c, n) = (a.cos(), a.sin());
                let unit = c.abs().max(n.abs()) + (SQRT2 - 1.0) * c.abs().min(n.abs());
                let (x, y) = (
                    s.0 as f64 + length * c / unit,
                    s.1 as f64 + length * n / unit,
                );
                if x < 0.0 || y < 0.0 || x > (side - 1) as f64 || y > (side - 1) as f64 {
                    continue;
                }
                (x.round() as usize, y.round() as usize)
            }
        };
        if s != t && astar.search_plain(&grid, s, t).is_some() {
            pairs.push((s, t));
            length = rng.random_range(1.0..longest);
        }
    }
    (map, pairs)
}

/// Ours (jumps and landmarks, preprocessing timed apart) against `pathfinding` with `u64`
/// costs on generated random maps: prints a table and returns the JSON rows.
fn random_maps(quick: bool) -> Vec<serde_json::Value> {
    // Seed 11: the landmark count was chosen on maps of seeds 1 to 7.
    let seed = 11;
    let count = if quick { 30 } else { 300 };
    println!();
    println!(
        "| generated random map (512 x 512, seed {seed}) | problems | ours: jumps and landmarks (us/search; preprocessing) | pathfinding::astar, u64 costs (us/search) | speed-up vs u64 | expanded | mismatches |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let mut rows = Vec::new();
    for (density, kind) in [0.1, 0.2, 0.3, 0.4]
        .into_iter()
        .flat_map(|d| [(d, Pairs::Random), (d, Pairs::Spread)])
    {
        let (map, pairs) = random_map(512, density, seed, count, kind);
        let started = Instant::now();
        let mut grid = Grid::from_map(&map);
        grid.precompute_jumps();
        grid.precompute_landmarks();
        let pre_ms = started.elapsed().as_secs_f64() * 1e3;
        let mut astar = AStar::new();
        let _ = astar.search(&grid, pairs[0].0, pairs[0].1);
        let started = Instant::now();
        let ours: Vec<Option<f64>> = pairs
            .iter()
            .map(|&(s, t)| astar.search(&grid, s, t))
            .collect();
        let ours_s = started.elapsed().as_secs_f64();
        let expanded: usize = pairs
            .iter()
            .map(|&(s, t)| {
                let _ = astar.search(&grid, s, t);
                astar.expanded
            })
            .sum();
        let started = Instant::now();
        let theirs: Vec<Option<f64>> = pairs
            .iter()
            .map(|&(s, t)| pathfinding_u64(&map, s, t))
            .collect();
        let theirs_s = started.elapsed().as_secs_f64();
        let mismatches = ours
            .iter()
            .zip(&theirs)
            .filter(|(a, b)| match (a, b) {
                (Some(a), Some(b)) => (a - b).abs() >= 1e-4,
                _ => true,
            })
            .count();
        let n = pairs.len() as f64;
        println!(
            "| density {density}, {} | {} | {:.1} ({pre_ms:.0} ms once) | {:.1} | {:.1}x | {:.0} | {mismatches} |",
            match kind {
                Pairs::Random => "random pairs",
                Pairs::Spread => "lengths spread evenly",
            },
            pairs.len(),
            ours_s * 1e6 / n,
            theirs_s * 1e6 / n,
            theirs_s / ours_s,
            expanded as f64 / n,
        );
        rows.push(serde_json::json!({
            "density": density,
            "problems_drawn": match kind {
                Pairs::Random => "random",
                Pairs::Spread => "spread",
            },
            "seed": seed,
            "pairs": pairs.len(),
            "ours_us": ours_s * 1e6 / n,
            "preprocess_ms": pre_ms,
            "pathfinding_u64_us": theirs_s * 1e6 / n,
            "speedup_u64": theirs_s / ours_s,
            "expanded": expanded as f64 / n,
            "mismatches": mismatches,
        }));
    }
    rows
}

#[path = "../../bench_json.rs"]
mod bench_json;
use bench_json::write_json;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let maps = match maps(&args) {
        Ok(maps) => maps,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    println!(
        "| map | problems | ours: jump points, scanning (us/search) | ours: precomputed jumps (us/search; table) | ours: precomputed jumps and landmarks (us/search; landmarks) | ours: plain A* (us/search) | pathfinding::astar, f64 costs (us/search) | speed-up vs f64 | pathfinding::astar, u64 costs (us/search) | speed-up vs u64 | expanded: jump points / plain | max cost difference |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let (mut ours_all, mut theirs_all, mut int_all) = (0.0, 0.0, 0.0);
    let mut json_maps = Vec::new();
    let mut failed = false;
    for map_path in maps {
        let loaded = GridMap::load(&map_path).and_then(|map| {
            load_scen(&scen_of(&map_path), &map, &map_path).map(|problems| (map, problems))
        });
        let (map, problems) = match loaded {
            Ok(loaded) => loaded,
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        };
        let problems: Vec<_> = problems
            .into_iter()
            .enumerate()
            .filter(|(i, _)| !quick || i % 10 == 0)
            .map(|(_, p)| p)
            .collect();
        let scanning = Grid::from_map(&map);
        let mut astar = AStar::new();
        // Warm up (page faults, buffer sizing) on the first problem.
        let _ = astar.search(&scanning, problems[0].start, problems[0].goal);
        let started = Instant::now();
        for p in &problems {
            let _ = astar.search(&scanning, p.start, p.goal);
        }
        let scan_s = started.elapsed().as_secs_f64();
        // With the jumps precomputed once (JPS+) ...
        let started = Instant::now();
        let mut jps_plus = scanning.clone();
        jps_plus.precompute_jumps();
        let table_ms = started.elapsed().as_secs_f64() * 1e3;
        let _ = astar.search(&jps_plus, problems[0].start, problems[0].goal);
        let started = Instant::now();
        for p in &problems {
            let _ = astar.search(&jps_plus, p.start, p.goal);
        }
        let table_s = started.elapsed().as_secs_f64();
        // ... and, as `planner movingai` searches a map, the landmarks too.
        let started = Instant::now();
        let mut grid = jps_plus.clone();
        grid.precompute_landmarks();
        let landmarks_ms = started.elapsed().as_secs_f64() * 1e3;
        let _ = astar.search(&grid, problems[0].start, problems[0].goal);
        let started = Instant::now();
        let ours: Vec<Option<f64>> = problems
            .iter()
            .map(|p| astar.search(&grid, p.start, p.goal))
            .collect();
        let ours_s = started.elapsed().as_secs_f64();
        let mut expanded_jps = 0;
        for p in &problems {
            let _ = astar.search(&grid, p.start, p.goal);
            expanded_jps += astar.expanded;
        }
        let started = Instant::now();
        let mut expanded_plain = 0;
        let plain: Vec<Option<f64>> = problems
            .iter()
            .map(|p| {
                let c = astar.search_plain(&grid, p.start, p.goal);
                expanded_plain += astar.expanded;
                c
            })
            .collect();
        let plain_s = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let theirs: Vec<Option<f64>> = problems
            .iter()
            .map(|p| {
                pathfinding::directed::astar::astar(
                    &p.start,
                    |&c| successors(&map, c),
                    |&c| OrderedFloat(octile(c, p.goal)),
                    |&c| c == p.goal,
                )
                .map(|(_, c)| c.0)
            })
            .collect();
        let theirs_s = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let integer: Vec<Option<f64>> = problems
            .iter()
            .map(|p| pathfinding_u64(&map, p.start, p.goal))
            .collect();
        let int_s = started.elapsed().as_secs_f64();
        // Every search against the `.scen` cost: ours, plain A* and both baselines.
        let off = |c: &Option<f64>, p: &planner::world::ScenProblem| {
            c.is_none_or(|c| (c - p.optimal_length).abs() > SCEN_TOLERANCE)
        };
        let count = |costs: &[Option<f64>]| {
            costs
                .iter()
                .zip(&problems)
                .filter(|(c, p)| off(c, p))
                .count()
        };
        let mismatches = count(&ours);
        for (name, costs) in [
            ("ours", &ours),
            ("plain A*", &plain),
            ("pathfinding f64", &theirs),
            ("pathfinding u64", &integer),
        ] {
            let n = count(costs);
            if n > 0 {
                eprintln!(
                    "error: {}: {n} of {} costs of {name} differ from the optimal lengths of {}",
                    map_path.display(),
                    problems.len(),
                    scen_of(&map_path).display()
                );
                failed = true;
            }
        }
        let max_diff = ours
            .iter()
            .zip(theirs.iter().zip(&plain))
            .filter_map(|(a, (b, c))| Some((a.as_ref()?, b.as_ref()?, c.as_ref()?)))
            .fold(0.0f64, |m, (a, b, c)| {
                m.max((a - b).abs()).max((a - c).abs())
            });
        let n = problems.len() as f64;
        ours_all += ours_s;
        theirs_all += theirs_s;
        int_all += int_s;
        json_maps.push(serde_json::json!({
            "map": map_path.file_name().map(|f| f.to_string_lossy().into_owned()),
            "problems": problems.len(),
            "ours_us": ours_s * 1e6 / n,
            "ours_scanning_us": scan_s * 1e6 / n,
            "ours_jump_table_us": table_s * 1e6 / n,
            "jump_table_ms": table_ms,
            "landmarks_ms": landmarks_ms,
            "plain_us": plain_s * 1e6 / n,
            "pathfinding_us": theirs_s * 1e6 / n,
            "speedup": theirs_s / ours_s,
            "pathfinding_u64_us": int_s * 1e6 / n,
            "speedup_u64": int_s / ours_s,
            "mismatches": mismatches,
        }));
        println!(
            "| {} | {} | {:.1} | {:.1} ({table_ms:.1} ms once) | {:.1} ({landmarks_ms:.0} ms once) | {:.1} | {:.1} | {:.1}x | {:.1} | {:.1}x | {:.0} / {:.0} | {:.1e} |",
            map_path
                .file_name()
                .map(|f| f.to_string_lossy())
                .unwrap_or_default(),
            problems.len(),
            scan_s * 1e6 / n,
            table_s * 1e6 / n,
            ours_s * 1e6 / n,
            plain_s * 1e6 / n,
            theirs_s * 1e6 / n,
            theirs_s / ours_s,
            int_s * 1e6 / n,
            int_s / ours_s,
            expanded_jps as f64 / n,
            expanded_plain as f64 / n,
            max_diff
        );
    }
    println!(
        "| all | | | | | | | {:.1}x | | {:.1}x | | |",
        theirs_all / ours_all,
        int_all / ours_all
    );
    // The generated maps are the shipped table's; with maps of one's own, only those.
    let own = args.iter().any(|a| a == "--map" || a.starts_with("--map="));
    let generated = if own { Vec::new() } else { random_maps(quick) };
    write_json(
        "astar",
        &serde_json::json!({
            "maps": json_maps,
            "random_maps": generated,
            "speedup_all": theirs_all / ours_all,
            "speedup_u64_all": int_all / ours_all,
        }),
    );
    if failed {
        std::process::exit(1);
    }
}
