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

use std::fmt::Write as _;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::indoor::{ROBOTS, Raster, building, r3, reachable, robot_and_sim, ros_map, route};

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
    let name = format!("stale-map-{index:03}");
    let robot = ROBOTS[index as usize % ROBOTS.len()];
    let rng = ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(7_000_003)
            .wrapping_add(u64::from(index))
            .wrapping_add(0x57a1e),
    );
    let (b, mut rng) = building(rng, robot, &format!("stale-map {seed}/{index}"));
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
        remove_from_truth(&mut known, &truth, &b, seed, index, removed)
    } else {
        0
    };
    let mut toml = String::new();
    let flag = if removed > 0 {
        format!(" --removed {removed}")
    } else {
        String::new()
    };
    let _ = writeln!(
        toml,
        "# Generated by `planner generate stale-map --seed {seed}{flag}`: instance {index}."
    );
    let _ = writeln!(toml, "name = \"{name}\"");
    let _ = writeln!(
        toml,
        "description = \"{} rooms along a corridor ({} m cells), the {}; the known map lacks {} thing(s): {} across its route, {} narrow passage(s) on it (doorways, gaps) closed, {} elsewhere{}\"",
        b.rooms,
        b.map.cell,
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
    robot_and_sim(&mut toml, &b, 90.0, 10.0);
    let _ = writeln!(
        toml,
        "\n[sensor]\nkind = \"laser\"\nbeams = 720\nfov_deg = 270\nrange_min = 0.1\nrange = 30.0\nnoise_std = 0.001\nmount = [{:?}, 0.0]",
        r3(0.5 * b.robot.1)
    );
    let _ = writeln!(toml, "\n[map]\nros = \"{name}.yaml\"");
    let _ = writeln!(toml, "\n[world]\nros = \"{name}-truth.yaml\"");
    let (known_pgm, known_yaml) = ros_map(&known, &name);
    let (truth_pgm, truth_yaml) = ros_map(&truth, &format!("{name}-truth"));
    StaleMapScene {
        toml,
        known_yaml,
        known_pgm,
        truth_yaml,
        truth_pgm,
    }
}

/// Adds to the known map up to `removed` things that the true building lacks, each across
/// the true route: a box or a disc (furniture moved away), or a disc closing a narrow point
/// of it (a door the map shows closed), kept only where the known map, with everything the
/// truth adds, still leads from the start to the goal. Returns how many were added.
fn remove_from_truth(
    known: &mut Raster,
    truth: &Raster,
    b: &super::indoor::Building,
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

    /// With `removed`, the known map also holds things the truth lacks, the rest of the
    /// instance (the truth, the robot, the task) is the one without them, and the known map
    /// still leads to the goal.
    #[test]
    fn removed_things_are_in_the_known_map_only() {
        for i in 0..4 {
            let (plain, with) = (stale_map(3, i), stale_map_with(3, i, 3));
            assert_eq!(with, stale_map_with(3, i, 3), "deterministic");
            assert_eq!(plain.truth_pgm, with.truth_pgm, "the same truth");
            let cells = |pgm: &[u8]| -> Vec<bool> {
                // P5 with a three-line header: the pixels after it, 0 occupied.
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
            };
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
