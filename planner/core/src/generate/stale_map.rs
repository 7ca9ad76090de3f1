//! The `stale-map` suite: maps that are out of date. Each instance is an `indoor` building
//! (rooms along a corridor, doorways, furniture, one of the six robots) whose map the planner
//! knows (`[map] ros`), and the same building as it is (`[world] ros`): 5 to 20 things the
//! map lacks, some of them across the route the known map gives, some closing a doorway on
//! it (so that the way round is through another door), the rest anywhere in the rooms and the
//! corridor (furniture moved in, a pallet left in an aisle). The robot has the challenge's
//! laser (`[sensor] kind = "laser"`): what the map lacks it only sees.
//!
//! Every instance is checked before it is written, as `indoor`'s are: in the true building
//! the robot's covering disc (plus 2 cm) reaches the goal from the start over the map's
//! cells, so each task is reachable; a piece that would close the last way is not added.
//!
//! With `removed` ([`stale_map_with`], `planner generate stale-map --removed N`), the known
//! map also holds up to N things that are gone in truth (furniture moved away, a door the map
//! shows closed standing open), each across the true route, drawn after everything else from
//! a generator of their own (so the rest of the instance is the one without them); each is
//! kept only where the known map with everything the truth adds still leads to the goal (a
//! robot that has seen every addition and none of the removals still has a way, the long
//! way round).
//!
//! [`stale_map_from`] (`planner generate stale-map --from MAP.yaml`) draws the same suite on
//! a ROS map of one's own ([`BaseMap`]) instead of a generated building: the task is given
//! or drawn on the map, and a robot that does not fit is refused ([`TaskError`]).

use std::fmt::Write as _;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::world::rosmap::{OccupancyGrid, Unknown};

use super::indoor::{
    Building, ROBOTS, Raster, building, covering, r3, reachable, robot_and_sim, ros_map, route,
};

/// One instance: the scenario, the known map and the true map.
#[derive(Debug, Clone, PartialEq)]
pub struct StaleMapScene {
    /// The scenario file's text (`[map] ros` names `<name>.yaml`, `[world] ros` names
    /// `<name>-truth.yaml`).
    pub toml: String,
    /// The known map's YAML (its `image` names `<name>.pgm`).
    pub known_yaml: String,
    /// The known map's binary PGM image.
    pub known_pgm: Vec<u8>,
    /// The true map's YAML (its `image` names `<name>-truth.pgm`).
    pub truth_yaml: String,
    /// The true map's binary PGM image.
    pub truth_pgm: Vec<u8>,
}

/// The distance from `p` to the nearest occupied cell's square within `reach` (m), `reach`
/// if none.
fn clearance(map: &Raster, p: (f64, f64), reach: f64) -> f64 {
    let c = map.cell;
    let span = (reach / c).ceil() as isize + 1;
    let (cx, cy) = ((p.0 / c) as isize, (p.1 / c) as isize);
    let mut best = reach;
    for iy in (cy - span).max(0)..=(cy + span).min(map.h as isize - 1) {
        for ix in (cx - span).max(0)..=(cx + span).min(map.w as isize - 1) {
            if map.occ[iy as usize * map.w + ix as usize] {
                let dx = (p.0 - (ix as f64 + 0.5) * c).abs() - 0.5 * c;
                let dy = (p.1 - (iy as f64 + 0.5) * c).abs() - 0.5 * c;
                best = best.min(dx.max(0.0).hypot(dy.max(0.0)));
            }
        }
    }
    best
}

/// What was added to the true building.
#[derive(Debug, Default)]
struct Added {
    across: u32,
    doors: u32,
    elsewhere: u32,
}

/// Instance `index` of the `stale-map` suite seeded with `seed`; `name` is `stale-map-NNN`.
pub fn stale_map(seed: u64, index: u32) -> StaleMapScene {
    stale_map_with(seed, index, 0)
}

/// [`stale_map`], the known map also holding up to `removed` things that are gone in truth.
pub fn stale_map_with(seed: u64, index: u32, removed: u32) -> StaleMapScene {
    let robot = ROBOTS[index as usize % ROBOTS.len()];
    let rng = ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(7_000_003)
            .wrapping_add(u64::from(index))
            .wrapping_add(0x57a1e),
    );
    let (b, rng) = building(rng, robot, &format!("stale-map {seed}/{index}"));
    let setting = format!(
        "{} rooms along a corridor ({} m cells)",
        b.rooms, b.map.cell
    );
    make_stale(&b, rng, (seed, index, removed), (0.0, 0.0), None, &setting)
}

/// The known map (the building's own), the truth with 5-20 things added, and the scenario:
/// `origin` is where the maps' lower-left corner is in the world, `from` the map file a
/// `--from` suite was drawn on, `setting` the description's opening.
fn make_stale(
    b: &Building,
    mut rng: ChaCha8Rng,
    (seed, index, removed): (u64, u32, u32),
    origin: (f64, f64),
    from: Option<&str>,
    setting: &str,
) -> StaleMapScene {
    let name = format!("stale-map-{index:03}");
    let r = b.covering + 0.02;
    let mut known = b.map.clone();
    let mut truth = b.map.clone();
    let way = route(&known, b.start, b.goal, r).unwrap_or_default();
    let wanted = rng.random_range(5..=20u32);
    let mut added = Added::default();
    let away = |p: (f64, f64)| {
        (p.0 - b.start.0).hypot(p.1 - b.start.1) > b.covering + 1.2
            && (p.0 - b.goal.0).hypot(p.1 - b.goal.1) > b.covering + 1.2
    };
    // Keeps a piece only if the true building still lets the robot through.
    let try_add = |truth: &mut Raster, piece: &dyn Fn(&mut Raster)| -> bool {
        let mut next = truth.clone();
        piece(&mut next);
        if reachable(&next, b.start, b.goal, r) && next.clear(b.start.0, b.start.1, r) {
            *truth = next;
            true
        } else {
            false
        }
    };
    let (wm, hm) = (truth.w as f64 * truth.cell, truth.h as f64 * truth.cell);
    let mut attempts = 0;
    while added.across + added.doors + added.elsewhere < wanted && attempts < 400 {
        attempts += 1;
        let kind = rng.random_range(0..3);
        let on_way = (!way.is_empty()).then(|| way[rng.random_range(0..way.len())]);
        match (kind, on_way) {
            // Across the route: a box or a disc on a point of it.
            (0, Some(p)) if away(p) => {
                let (fw, fd) = (rng.random_range(0.3..0.9), rng.random_range(0.3..0.9));
                let round = rng.random_bool(0.4);
                let ok = try_add(&mut truth, &|m: &mut Raster| {
                    if round {
                        m.disc(p.0, p.1, 0.5 * fw);
                    } else {
                        m.block_box(p.0, p.1, fw, fd);
                    }
                });
                added.across += u32::from(ok);
            }
            // A doorway on the route closed: a narrow point of it (little clearance in the
            // known map) filled, when another way remains.
            (1, Some(p)) if away(p) && clearance(&known, p, 1.0) < b.covering + 0.35 => {
                let ok = try_add(&mut truth, &|m: &mut Raster| m.disc(p.0, p.1, 0.7));
                added.doors += u32::from(ok);
            }
            // Anywhere: a piece of furniture or a pallet in a free place of the building.
            (2, _) => {
                let p = (
                    rng.random_range(0.3..wm - 0.3),
                    rng.random_range(0.3..hm - 0.3),
                );
                let s = rng.random_range(0.3..1.2);
                let t = rng.random_range(0.3..0.8);
                if !away(p) || !known.clear(p.0, p.1, 0.2) {
                    continue;
                }
                let ok = try_add(&mut truth, &|m: &mut Raster| {
                    m.fill(
                        p.0 - 0.5 * s,
                        p.1 - 0.5 * t,
                        p.0 + 0.5 * s,
                        p.1 + 0.5 * t,
                        true,
                    );
                });
                added.elsewhere += u32::from(ok);
            }
            _ => {}
        }
    }
    let gone = if removed > 0 {
        remove_from_truth(&mut known, &truth, b, seed, index, removed)
    } else {
        0
    };
    let mut toml = String::new();
    let mut flag = match from {
        Some(file) => format!(" --from {file}"),
        None => String::new(),
    };
    if removed > 0 {
        let _ = write!(flag, " --removed {removed}");
    }
    let _ = writeln!(
        toml,
        "# Generated by `planner generate stale-map --seed {seed}{flag}`: instance {index}."
    );
    let _ = writeln!(toml, "name = \"{name}\"");
    let _ = writeln!(
        toml,
        "description = \"{setting}, the {}; the known map lacks {} thing(s): {} across its route, {} narrow passage(s) on it (doorways, gaps) closed, {} elsewhere{}\"",
        b.robot.0,
        added.across + added.doors + added.elsewhere,
        added.across,
        added.doors,
        added.elsewhere,
        if removed > 0 {
            format!("; and it holds {gone} thing(s) gone in truth, across the true route")
        } else {
            String::new()
        },
    );
    robot_and_sim(&mut toml, b, origin, 90.0, 10.0);
    let _ = writeln!(
        toml,
        "\n[sensor]\nkind = \"laser\"\nbeams = 720\nfov_deg = 270\nrange_min = 0.1\nrange = 30.0\nnoise_std = 0.001\nmount = [{:?}, 0.0]",
        r3(0.5 * b.robot.1)
    );
    let _ = writeln!(toml, "\n[map]\nros = \"{name}.yaml\"");
    let _ = writeln!(toml, "\n[world]\nros = \"{name}-truth.yaml\"");
    let (known_pgm, known_yaml) = ros_map(&known, &name, origin);
    let (truth_pgm, truth_yaml) = ros_map(&truth, &format!("{name}-truth"), origin);
    StaleMapScene {
        toml,
        known_yaml,
        known_pgm,
        truth_yaml,
        truth_pgm,
    }
}

/// A map of one's own to draw a `stale-map` suite on (`planner generate stale-map --from`):
/// a ROS map's cells, unknown ones as occupied (nothing is known to be there to drive
/// through, and a laser sees nothing beyond them), with its origin.
#[derive(Clone)]
pub struct BaseMap {
    raster: Raster,
    origin: (f64, f64),
    label: String,
}

impl std::fmt::Debug for BaseMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BaseMap")
            .field("label", &self.label)
            .field("cells", &(self.raster.w, self.raster.h))
            .field("resolution", &self.raster.cell)
            .field("origin", &self.origin)
            .finish()
    }
}

impl BaseMap {
    /// The map of `grid`, named `label` in the scenarios' descriptions.
    pub fn new(grid: &OccupancyGrid, label: &str) -> BaseMap {
        let (w, h) = (grid.width, grid.height);
        let mut occ = vec![false; w * h];
        for y in 0..h {
            // The grid's row 0 is the image's top row; the raster's is the bottom one.
            for x in 0..w {
                occ[(h - 1 - y) * w + x] = grid.blocks(grid.at(x, y), Unknown::Obstacle);
            }
        }
        BaseMap {
            raster: Raster {
                w,
                h,
                cell: grid.resolution,
                occ,
            },
            origin: (grid.origin.x, grid.origin.y),
            label: label.to_string(),
        }
    }
}

/// Why no instance could be drawn on a [`BaseMap`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    /// The start or the goal given leaves no room for the robot there.
    #[error(
        "the {robot} has no room at the {which} ({x}, {y}): within {radius} m of an occupied or unknown cell, or off the map"
    )]
    NoRoom {
        /// The robot's name.
        robot: &'static str,
        /// `start` or `goal`.
        which: &'static str,
        /// Where it was given, in the map's frame (m).
        x: f64,
        /// Where it was given, in the map's frame (m).
        y: f64,
        /// The room it needs: its covering radius plus 2 cm (m).
        radius: f64,
    },
    /// No way leads from the start to the goal for the robot's covering disc.
    #[error(
        "the {robot}'s covering disc ({radius} m) finds no way from the start to the goal on the map's cells"
    )]
    NoWay {
        /// The robot's name.
        robot: &'static str,
        /// Its covering radius plus 2 cm (m).
        radius: f64,
    },
    /// No start with a goal far enough away was found.
    #[error(
        "no start and goal at least 2 m apart by the {robot}'s way ({radius} m covering disc) in 200 draws: the map's free space is too small or too narrow for it"
    )]
    NoTask {
        /// The robot's name.
        robot: &'static str,
        /// Its covering radius plus 2 cm (m).
        radius: f64,
    },
}

/// Instance `index` of a `stale-map` suite drawn on `base` (`planner generate stale-map
/// --from`): the robot is the suite's `index % 6`, the task `task` (start and goal in the
/// map's frame) or, without it, drawn: a start with room around it and a goal among the
/// cells farthest from it by the robot's way. Then as [`stale_map_with`]: 5-20 things the
/// known map lacks, some across its route, and up to `removed` things gone in truth.
pub fn stale_map_from(
    base: &BaseMap,
    task: Option<((f64, f64), (f64, f64))>,
    seed: u64,
    index: u32,
    removed: u32,
) -> Result<StaleMapScene, TaskError> {
    let robot = ROBOTS[index as usize % ROBOTS.len()];
    let covering = covering(robot);
    let r = covering + 0.02;
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(7_000_003)
            .wrapping_add(u64::from(index))
            .wrapping_add(0xf203),
    );
    let map = &base.raster;
    let (ox, oy) = base.origin;
    let (start, goal) = match task {
        Some((given_a, given_b)) => {
            let local = |p: (f64, f64)| (p.0 - ox, p.1 - oy);
            let (a, b) = (local(given_a), local(given_b));
            for (which, p) in [("start", given_a), ("goal", given_b)] {
                let q = local(p);
                if !map.clear(q.0, q.1, r) {
                    return Err(TaskError::NoRoom {
                        robot: robot.0,
                        which,
                        x: p.0,
                        y: p.1,
                        radius: r,
                    });
                }
            }
            if !reachable(map, a, b, r) {
                return Err(TaskError::NoWay {
                    robot: robot.0,
                    radius: r,
                });
            }
            (a, b)
        }
        None => draw_task(map, r, &mut rng).ok_or(TaskError::NoTask {
            robot: robot.0,
            radius: r,
        })?,
    };
    let b = Building {
        map: map.clone(),
        start,
        goal,
        robot,
        covering,
        wall: 0.0,
        rooms: 0,
        narrowest: 0.0,
        pieces: 0,
        draws: 0,
    };
    let setting = format!("{} ({} m cells)", base.label, map.cell);
    Ok(make_stale(
        &b,
        rng,
        (seed, index, removed),
        base.origin,
        Some(&base.label),
        &setting,
    ))
}

/// A start whose disc of `r` plus 0.3 m is clear, and a goal as clear among the cells at
/// least 60 % as far from it by the disc's way (8 neighbours over the cells' centres) as the
/// farthest one, at least 2 m away; `None` after 200 starts without one.
fn draw_task(map: &Raster, r: f64, rng: &mut ChaCha8Rng) -> Option<((f64, f64), (f64, f64))> {
    let c = map.cell;
    let (w, h) = (map.w, map.h);
    let sums = map.sums();
    let center = |i: usize| (((i % w) as f64 + 0.5) * c, ((i / w) as f64 + 0.5) * c);
    let roomy = |p: (f64, f64)| map.clear_with(&sums, p.0, p.1, r + 0.3);
    let mut hops = vec![u32::MAX; w * h];
    for _ in 0..200 {
        let i = rng.random_range(0..w * h);
        let s = center(i);
        if !roomy(s) {
            continue;
        }
        hops.fill(u32::MAX);
        hops[i] = 0;
        let mut queue = std::collections::VecDeque::from([i]);
        let mut far = 0;
        while let Some(j) = queue.pop_front() {
            far = far.max(hops[j]);
            let (x, y) = ((j % w) as isize, (j / w) as isize);
            for (dx, dy) in crate::global::DIRECTIONS {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    continue;
                }
                let k = ny as usize * w + nx as usize;
                if hops[k] == u32::MAX {
                    let p = center(k);
                    if map.clear_with(&sums, p.0, p.1, r) {
                        hops[k] = hops[j] + 1;
                        queue.push_back(k);
                    }
                }
            }
        }
        let wanted = (f64::from(far) * 0.6).ceil() as u32;
        let goals: Vec<usize> = (0..w * h)
            .filter(|&k| {
                hops[k] != u32::MAX && hops[k] >= wanted && {
                    let g = center(k);
                    (g.0 - s.0).hypot(g.1 - s.1) >= 2.0 && roomy(g)
                }
            })
            .collect();
        if goals.is_empty() {
            continue;
        }
        return Some((s, center(goals[rng.random_range(0..goals.len())])));
    }
    None
}

/// Adds to the known map up to `removed` things that the true building lacks, each across
/// the true route: a box or a disc (furniture moved away), or a disc closing a narrow point
/// of it (a door the map shows closed), kept only where the known map, with everything the
/// truth adds, still leads from the start to the goal. Returns how many were added.
fn remove_from_truth(
    known: &mut Raster,
    truth: &Raster,
    b: &Building,
    seed: u64,
    index: u32,
    removed: u32,
) -> u32 {
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(9_000_011)
            .wrapping_add(u64::from(index))
            .wrapping_add(0x90e),
    );
    let r = b.covering + 0.02;
    let away = |p: (f64, f64)| {
        (p.0 - b.start.0).hypot(p.1 - b.start.1) > b.covering + 1.5
            && (p.0 - b.goal.0).hypot(p.1 - b.goal.1) > b.covering + 1.5
    };
    let mut gone = 0;
    for _ in 0..200 {
        if gone >= removed {
            break;
        }
        // The route of the building as it is, with what was already put in the known map.
        let mut both = truth.clone();
        for (o, k) in both.occ.iter_mut().zip(&known.occ) {
            *o |= *k;
        }
        let Some(way) = route(truth, b.start, b.goal, r) else {
            break;
        };
        let p = way[rng.random_range(0..way.len())];
        if !away(p) || !both.clear(p.0, p.1, 0.05) {
            continue;
        }
        let piece: Box<dyn Fn(&mut Raster)> = if clearance(truth, p, 1.0) < b.covering + 0.35 {
            Box::new(move |m: &mut Raster| m.disc(p.0, p.1, 0.7))
        } else if rng.random_bool(0.4) {
            let radius = 0.5 * rng.random_range(0.4..1.0);
            Box::new(move |m: &mut Raster| m.disc(p.0, p.1, radius))
        } else {
            let (fw, fd) = (rng.random_range(0.4..1.0), rng.random_range(0.4..1.0));
            Box::new(move |m: &mut Raster| m.block_box(p.0, p.1, fw, fd))
        };
        let mut next = known.clone();
        piece(&mut next);
        piece(&mut both);
        // A way remains in what a robot that has seen everything the map lacks, and none of
        // what is gone, believes: what is gone costs a detour until the laser sees through
        // it, never the task.
        if reachable(&both, b.start, b.goal, r)
            && both.clear(b.start.0, b.start.1, r)
            && both.clear(b.goal.0, b.goal.1, r)
        {
            *known = next;
            gone += 1;
        }
    }
    gone
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Scenario;

    /// A written P5 image's pixels (after its three-line header), whether each is occupied (0).
    fn occupied_pixels(pgm: &[u8]) -> Vec<bool> {
        let mut lines = 0;
        let start = pgm
            .iter()
            .position(|&b| {
                lines += usize::from(b == b'\n');
                lines == 3
            })
            .expect("header")
            + 1;
        pgm[start..].iter().map(|&v| v == 0).collect()
    }

    #[test]
    fn stale_maps_load_lack_what_truth_holds_and_are_deterministic() {
        let dir = std::env::temp_dir().join(format!("stale-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        for i in 0..4 {
            let a = stale_map(3, i);
            assert_eq!(a, stale_map(3, i), "deterministic");
            let name = format!("stale-map-{i:03}");
            std::fs::write(dir.join(format!("{name}.pgm")), &a.known_pgm).expect("pgm");
            std::fs::write(dir.join(format!("{name}.yaml")), &a.known_yaml).expect("yaml");
            std::fs::write(dir.join(format!("{name}-truth.pgm")), &a.truth_pgm).expect("pgm");
            std::fs::write(dir.join(format!("{name}-truth.yaml")), &a.truth_yaml).expect("yaml");
            let file = dir.join(format!("{name}.toml"));
            std::fs::write(&file, &a.toml).expect("toml");
            let s = Scenario::load(&file).expect("a valid scenario");
            let (k, t) = (s.grid.expect("known"), s.truth.expect("truth"));
            // The truth holds every known cell and more.
            let extra = k
                .map
                .blocked
                .iter()
                .zip(&t.map.blocked)
                .filter(|(k, t)| !**k && **t)
                .count();
            assert!(extra > 0, "{}", a.toml);
            assert!(
                k.map
                    .blocked
                    .iter()
                    .zip(&t.map.blocked)
                    .all(|(k, t)| !*k || *t),
                "nothing removed"
            );
            assert!(s.sensor.laser.is_some());
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A suite drawn on a ROS map of one's own: the known map is that map's cells (unknown as
    /// occupied) in its own frame, the truth holds more, the task is in the map's frame, and
    /// a task given where the robot has no room is refused naming it.
    #[test]
    fn a_suite_drawn_on_nav2_s_sandbox_keeps_its_cells_and_frame() {
        let yaml = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/data/ros-maps/tb3_sandbox.yaml");
        let grid = OccupancyGrid::load(&yaml).expect("the shipped sandbox");
        let base = BaseMap::new(&grid, "tb3_sandbox.yaml");
        let a = stale_map_from(&base, None, 1, 0, 0).expect("a task for the 0.2 m disc");
        assert_eq!(
            a,
            stale_map_from(&base, None, 1, 0, 0).expect("again"),
            "deterministic"
        );
        assert!(
            a.known_yaml.contains("origin: [-10.0, -10.0, 0.0]"),
            "{}",
            a.known_yaml
        );
        assert!(a.toml.contains("--from tb3_sandbox.yaml"), "{}", a.toml);
        let pixels = occupied_pixels;
        // Both images are the map's own rows, top first: the known one is its cells.
        let known = pixels(&a.known_pgm);
        let theirs: Vec<bool> = grid
            .cells
            .iter()
            .map(|&v| grid.blocks(v, Unknown::Obstacle))
            .collect();
        assert_eq!(known, theirs);
        let truth = pixels(&a.truth_pgm);
        assert!(known.iter().zip(&truth).all(|(k, t)| !*k || *t));
        assert!(known.iter().zip(&truth).any(|(k, t)| !*k && *t));
        let dir = std::env::temp_dir().join(format!("stale-from-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        for (file, bytes) in [
            ("stale-map-000.pgm", a.known_pgm.as_slice()),
            ("stale-map-000.yaml", a.known_yaml.as_bytes()),
            ("stale-map-000-truth.pgm", a.truth_pgm.as_slice()),
            ("stale-map-000-truth.yaml", a.truth_yaml.as_bytes()),
            ("stale-map-000.toml", a.toml.as_bytes()),
        ] {
            std::fs::write(dir.join(file), bytes).expect("write");
        }
        let s = Scenario::load(&dir.join("stale-map-000.toml")).expect("a valid scenario");
        std::fs::remove_dir_all(&dir).ok();
        // The start and the goal are on the sandbox's floor, in its frame.
        for p in [s.robot.start, s.robot.goal] {
            let (x, y) = (
                ((p.x + 10.0) / grid.resolution) as usize,
                grid.height - 1 - ((p.y + 10.0) / grid.resolution) as usize,
            );
            assert_eq!(grid.at(x, y), 0, "{p} on a free cell");
        }
        // The same start and goal given: the same task; a start in the outer wall refused.
        let task = (
            (s.robot.start.x, s.robot.start.y),
            (s.robot.goal.x, s.robot.goal.y),
        );
        let pinned = stale_map_from(&base, Some(task), 1, 0, 0).expect("the same task");
        assert!(
            pinned
                .toml
                .contains(&format!("start = [{:?}, {:?}]", task.0.0, task.0.1))
        );
        let wall = ((-10.0 + 0.05, -10.0 + 0.05), task.1);
        match stale_map_from(&base, Some(wall), 1, 0, 0) {
            Err(TaskError::NoRoom { which, x, .. }) => {
                assert_eq!((which, x), ("start", -9.95));
            }
            other => panic!("{other:?}"),
        }
    }

    /// With `removed`, the known map also holds things the truth lacks, the rest of the
    /// instance (the truth, the robot, the task) is the one without them, and the known map
    /// still leads to the goal.
    #[test]
    fn removed_things_are_in_the_known_map_only() {
        for i in 0..4 {
            let (plain, with) = (stale_map(3, i), stale_map_with(3, i, 3));
            assert_eq!(with, stale_map_with(3, i, 3), "deterministic");
            assert_eq!(plain.truth_pgm, with.truth_pgm, "the same truth");
            let cells = occupied_pixels;
            let (known, truth) = (cells(&with.known_pgm), cells(&with.truth_pgm));
            let gone = known
                .iter()
                .zip(&truth)
                .filter(|(k, t)| **k && !**t)
                .count();
            assert!(gone > 0, "instance {i}: nothing gone in truth");
            // Every cell the plain known map has, this one has too.
            let before = cells(&plain.known_pgm);
            assert!(before.iter().zip(&known).all(|(b, k)| !*b || *k));
            assert!(with.toml.contains("gone in truth"), "{}", with.toml);
        }
    }
}
