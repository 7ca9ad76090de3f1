//! What a planner knows from a laser (a scenario's `[sensor] kind = "laser"`): its scans go
//! into an obstacle layer ([`ScanLayer`]: marked within `obstacle_range`, cleared by ray
//! tracing, forgotten `memory_s` after they were last seen) and a tracker ([`Tracker`]), and
//! come out as the obstacles every planner reads, so that each of them, `dwa` included, runs
//! on either sensor kind unchanged:
//!
//! - each marked cell is a static obstacle named by its cell index (a stable id from scan to
//!   scan): the box of the hits that marked it, padded by [`SURFACE_PAD`] (the surface the
//!   laser saw within the cell, not the whole cell, which would reach up to a cell beyond the
//!   surface and close gaps the robot fits through). The repulsion of eqs. 2 and 4, the guard, the
//!   risk judgement and the A* planners' costmaps are computed from what is marked, with the
//!   footprint's clearance as for any shape;
//! - each track at least `mover_speed` fast, seen in [`MOVER_HITS`] scans, gone
//!   [`MOVER_TRAVEL`] from where it was first seen, and found in [`MOVER_SEEN_THROUGH`] scans
//!   where the scan half a second before saw through (a free-space violation, the evidence
//!   of motion nothing static gives) is a mover: a disc of the fitted radius (widened by
//!   [`MOVER_PAD`], and while its track is not seen by [`MOVER_DRIFT`] a second) with the
//!   filter's velocity (section 4.3 gets its positions and velocities from the scans). The
//!   marked cells under it (within [`MOVER_CELLS`] of its disc) are the mover's, and its disc
//!   grows to cover them (a radius fitted to part of an arc falls short); they are not passed
//!   on as static (but for `dwa`, whose `costmap_2d`
//!   knows no movers); those it leaves behind are cleared by the beams that later pass where
//!   it was.
//!
//! What the static map holds (hits within half a cell of a wall or a map shape) is neither
//! marked nor tracked: the planner knows it already. What it holds and the world does not
//! (a static map from a grid, [`Perception::watching_map`]) is found by ray tracing too: the
//! known cells the scans see through are cleared ([`StaleMap`]), and the planner's static map
//! becomes the known map without them.

use glam::DVec2;

use super::scan_layer::{LayerParams, ScanLayer};
use super::stale_map::StaleMap;
use super::tracker::{Track, Tracker, TrackerParams};
use crate::params::PerceptionParams;
use crate::world::laser::{Beam, Scan};
use crate::world::{Environment, SensedObstacle, Shape};

/// Scans a track must have been seen in before it counts as a mover.
pub const MOVER_HITS: u32 = 5;
/// How far a track must have gone from where it was first seen to count as a mover (m).
pub const MOVER_TRAVEL: f64 = 0.3;
/// The largest radius of a mover (m): people, carts and robots; a wider cluster is a piece
/// of a wall or furniture.
pub const MOVER_RADIUS: f64 = 1.0;
/// Scans in which a track must have stood where an earlier scan saw through.
pub const MOVER_SEEN_THROUGH: u32 = 2;
/// A marked cell whose centre is within a mover's radius plus this many cells is the
/// mover's, not a static obstacle.
pub const MOVER_CELLS: f64 = 2.0;
/// How far a marked cell's obstacle reaches beyond the box of its hits (m): the surface
/// between two beams' hits, and the range noise.
pub const SURFACE_PAD: f64 = 0.005;
/// How much wider than its fitted radius a mover is reported (m): the tracker's position
/// error, 95th percentile on `movers` (0.065 m, `cargo bench -p planner --bench scan`), so
/// that the prediction, the shield and the speed cap keep clear of where it may be.
pub const MOVER_PAD: f64 = 0.06;
/// How fast a mover's reported disc grows while its track is not seen (m/s of the time
/// since it was last seen): a track coasts on its filter's velocity, whose error is about
/// 0.05 m/s on average (`cargo bench -p planner --bench scan`); twice that, so that the
/// shield and the speed cap keep clear of where a mover behind the robot may have got to.
pub const MOVER_DRIFT: f64 = 0.1;
/// Ids of movers: the track's id with this bit set (cell ids stay below it).
pub const MOVER_ID: u32 = 1 << 31;

/// The laser perception of one run.
#[derive(Debug, Clone)]
pub struct Perception {
    layer: ScanLayer,
    tracker: Tracker,
    params: PerceptionParams,
    /// Whether the cells under a mover stay static obstacles too (`dwa`: move_base's costmap
    /// knows no movers, only what the laser marked where it saw it).
    mover_cells: bool,
    /// Scratch: this scan's movers (centre, how near a cell's centre is the mover's).
    reach: Vec<(DVec2, f64)>,
    /// The known map's cells watched for being seen through (a static map from a grid).
    stale: Option<StaleMap>,
    /// Known cells the last scan cleared.
    cleared_now: u32,
    /// Scratch: this scan's beams, and whether each one's hit is on the static map.
    beams: Vec<Beam>,
    known: Vec<bool>,
}

impl Perception {
    /// A perception over the world of `env` with nothing seen yet.
    pub fn new(env: &Environment, params: PerceptionParams) -> Perception {
        let layer = ScanLayer::new(
            &env.bounds,
            params.resolution,
            LayerParams {
                obstacle_range: params.obstacle_range,
                raytrace_range: params.raytrace_range,
                memory_s: params.memory_s,
            },
        );
        Perception {
            layer,
            tracker: Tracker::new(TrackerParams::default()).bouncing_off(env.bounds),
            params,
            mover_cells: false,
            reach: Vec::new(),
            stale: None,
            cleared_now: 0,
            beams: Vec::new(),
            known: Vec::new(),
        }
    }

    /// The same, watching the static map of `env` (the blocked rectangles of a grid map of
    /// `cell` metres) for cells the laser finds empty ([`StaleMap`]); without a cell size or
    /// a static map from a grid, nothing is watched.
    pub fn watching_map(self, env: &Environment, cell: Option<f64>) -> Perception {
        Perception {
            stale: cell.and_then(|c| StaleMap::new(env.static_shapes(), c)),
            ..self
        }
    }

    /// The known map's cells watched for being empty, if the static map comes from a grid.
    pub fn stale_map(&self) -> Option<&StaleMap> {
        self.stale.as_ref()
    }

    /// How many known cells the last scan cleared: when some, the static map the planner
    /// knows is [`StaleMap::remaining`] from now on.
    pub fn cleared_now(&self) -> u32 {
        self.cleared_now
    }

    /// The same, keeping the cells under a mover among the static obstacles as well (as
    /// `costmap_2d` does, which knows no movers: `dwa`).
    pub fn keeping_mover_cells(self) -> Perception {
        Perception {
            mover_cells: true,
            ..self
        }
    }

    /// The obstacle layer.
    pub fn layer(&self) -> &ScanLayer {
        &self.layer
    }

    /// The tracker, with every track (movers and the still ones).
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// The tracks that count as movers now.
    pub fn movers(&self) -> impl Iterator<Item = &Track> {
        let speed = self.params.mover_speed;
        self.tracker
            .tracks()
            .iter()
            .filter(move |t| is_mover(t, speed))
    }

    /// Takes one scan and writes what the planner knows beyond its static map into `out`
    /// (cleared first): the marked cells, then the movers.
    pub fn update(&mut self, scan: &Scan, env: &Environment, out: &mut Vec<SensedObstacle>) {
        let tol = 0.5 * self.layer.resolution();
        // The beams and whether each hit is on the static map, worked out once for the
        // watched map, the layer and the tracker.
        scan.beams_into(&mut self.beams);
        self.cleared_now = match &mut self.stale {
            Some(stale) => stale.update_with(scan, &self.beams, self.params.raytrace_range),
            None => 0,
        };
        self.known.clear();
        self.known.extend(
            self.beams
                .iter()
                .map(|b| b.hit.is_some_and(|p| env.known_within(p, tol))),
        );
        let known = &self.known;
        self.layer.update_with(scan, &self.beams, |k| known[k]);
        self.tracker.update_with(scan, &self.beams, |k| !known[k]);
        out.clear();
        self.reach.clear();
        let res = self.layer.resolution();
        let speed = self.params.mover_speed;
        for t in self.tracker.tracks() {
            if !is_mover(t, speed) {
                continue;
            }
            let unseen = (scan.time - t.seen).max(0.0);
            let radius = t.radius.max(0.5 * res) + MOVER_PAD + MOVER_DRIFT * unseen;
            if !self.mover_cells {
                self.reach.push((t.position, radius + MOVER_CELLS * res));
            }
            out.push(SensedObstacle {
                id: MOVER_ID | t.id,
                shape: Shape::Circle {
                    center: t.position,
                    radius,
                },
                velocity: t.velocity,
            });
        }
        for i in self.layer.marked_indices(scan.time) {
            let c = self.layer.center_of(i);
            // The box of the hits in the cell, padded by SURFACE_PAD: the surface the laser
            // saw, not the whole cell (a cell's square reaches up to a cell beyond the
            // surface and closes gaps the robot fits through).
            let (lo, hi) = self.layer.extent_of(i);
            let shape = Shape::Rect {
                center: 0.5 * (lo + hi),
                half_extents: 0.5 * (hi - lo) + DVec2::splat(SURFACE_PAD),
                angle: 0.0,
            };
            // A mover's own cells are the mover, not a wall it leaves standing behind it; its
            // disc grows to cover them (a radius fitted to part of an arc falls short).
            let mover = self
                .reach
                .iter()
                .position(|&(centre, reach)| (c - centre).length() < reach);
            if let Some(m) = mover {
                if let (
                    Shape::Circle { center, radius },
                    Shape::Rect {
                        center: b,
                        half_extents,
                        ..
                    },
                ) = (&mut out[m].shape, &shape)
                {
                    *radius = radius.max((*b - *center).length() + half_extents.length());
                }
                continue;
            }
            out.push(SensedObstacle {
                id: i as u32,
                shape,
                velocity: DVec2::ZERO,
            });
        }
        // In increasing id order (cells, then movers), as the planners' memory looks them up.
        out.sort_by_key(|o| o.id);
    }
}

/// Whether a track is a mover: fast enough, seen often enough, small enough (or wider, when it
/// stood where an earlier scan saw through in at least half the scans it was seen in: two
/// movers close together seen as one cluster, not a piece of a wall), gone
/// [`MOVER_TRAVEL`] from where it was first seen (at some time: one that turns back toward
/// it, off a wall, still counts), and seen in [`MOVER_SEEN_THROUGH`] scans
/// standing where the scan half a second before saw through (free space then, taken now).
/// Nothing static gives that evidence, at any range: a post's or a wall's fitted centre
/// jitters and slides as the robot looks at it from new places, but the beams of an earlier
/// scan toward its points stopped at its surface or before.
fn is_mover(t: &Track, speed: f64) -> bool {
    t.hits >= MOVER_HITS
        && t.moved >= MOVER_SEEN_THROUGH
        && t.velocity.length() >= speed
        && (t.radius < MOVER_RADIUS || 2 * t.moved >= t.hits)
        && t.farthest >= MOVER_TRAVEL
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::laser::{Laser, LaserSpec};
    use crate::world::{Bounds, Geom};
    use rand::SeedableRng;

    /// The robot drives past a post and a disc crosses ahead of it, within `raytrace_range`
    /// (where the layer sees empty space): the post stays cells (a static obstacle, never a
    /// mover), the disc becomes a mover with its velocity.
    #[test]
    fn a_post_is_cells_and_a_crossing_disc_a_mover() {
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(20.0, 20.0),
        };
        let env = Environment::new(bounds, Vec::new());
        let spec = LaserSpec::jackal();
        let post = Shape::Circle {
            center: DVec2::new(11.0, 6.5),
            radius: 0.075,
        };
        let mut laser = Laser::new(spec, bounds, Geom::new(&post).into_iter().collect());
        let mut perception = Perception::new(&env, PerceptionParams::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut ranges = vec![0f32; spec.beams];
        let mut out = Vec::new();
        let v = DVec2::new(-1.0, 0.0);
        for k in 0..=40 {
            let t = k as f64 * 0.05;
            let x = DVec2::new(10.0, 5.0) + DVec2::new(0.0, 0.5) * t;
            let disc = Geom::new(&Shape::Circle {
                center: DVec2::new(12.0, 7.8) + v * t,
                radius: 0.3,
            })
            .expect("a disc");
            let heading = std::f64::consts::FRAC_PI_2;
            laser.scan(x, heading, [&disc], &mut rng, &mut ranges);
            perception.update(&Scan::of(&spec, t, x, heading, &ranges), &env, &mut out);
        }
        let movers: Vec<_> = out.iter().filter(|o| o.is_moving()).collect();
        assert_eq!(movers.len(), 1, "{movers:?}");
        assert!(movers[0].id & MOVER_ID != 0);
        assert!((movers[0].velocity - v).length() < 0.15, "{movers:?}");
        assert!((movers[0].shape.center() - DVec2::new(10.0, 7.8)).length() < 0.1);
        // The post: cells within a cell of its surface, none of them moving.
        // The cells the laser marked on the disc are the mover's: none is passed on as static.
        let disc_now = DVec2::new(12.0, 7.8) + v * 2.0;
        assert!(
            out.iter()
                .all(|o| o.is_moving() || (o.shape.center() - disc_now).length() > 0.35),
            "{out:?}"
        );
        let near_post = out
            .iter()
            .filter(|o| (o.shape.center() - DVec2::new(11.0, 6.5)).length() < 0.15)
            .count();
        assert!(near_post >= 2, "{out:?}");
        // Sorted by id, as the planners' memory looks them up.
        assert!(out.windows(2).all(|w| w[0].id < w[1].id));
    }

    /// A disc crossing ahead turns back (as off a wall) and passes where it was first seen:
    /// it stays a mover all the way, though its track is then within `MOVER_TRAVEL` of where
    /// it began.
    #[test]
    fn a_mover_that_turns_back_past_where_it_was_first_seen_stays_a_mover() {
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(20.0, 20.0),
        };
        let env = Environment::new(bounds, Vec::new());
        let spec = LaserSpec::jackal();
        let mut laser = Laser::new(spec, bounds, Vec::new());
        let mut perception = Perception::new(&env, PerceptionParams::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut ranges = vec![0f32; spec.beams];
        let mut out = Vec::new();
        let x = DVec2::new(11.0, 5.0);
        let heading = std::f64::consts::FRAC_PI_2;
        let start = DVec2::new(12.0, 7.8);
        let mut near_start = 0;
        for k in 0..=60 {
            let t = k as f64 * 0.05;
            // Left at 1 m/s for 1.2 s, then right at 1 m/s: back at the start at 2.4 s.
            let centre = start + DVec2::new(-(t.min(1.2)) + (t - 1.2).max(0.0), 0.0);
            let disc = Geom::new(&Shape::Circle {
                center: centre,
                radius: 0.3,
            })
            .expect("a disc");
            laser.scan(x, heading, [&disc], &mut rng, &mut ranges);
            perception.update(&Scan::of(&spec, t, x, heading, &ranges), &env, &mut out);
            if t >= 2.0 - 1e-9 {
                let movers: Vec<_> = out.iter().filter(|o| o.is_moving()).collect();
                assert_eq!(movers.len(), 1, "t = {t}: {out:?}");
                assert!(
                    (movers[0].shape.center() - centre).length() < 0.15,
                    "{movers:?}"
                );
                near_start += usize::from((centre - start).length() < MOVER_TRAVEL);
            }
        }
        assert!(near_start >= 8, "{near_start}");
    }

    /// A cluster wider than a mover is a wall's piece unless it keeps standing where the
    /// scan before saw through: then it is movers seen as one (two passing close together).
    #[test]
    fn a_wide_track_is_a_mover_only_with_motion_in_half_its_scans() {
        let track = |radius: f64, moved: u32| Track {
            id: 1,
            position: DVec2::new(5.0, 5.0),
            velocity: DVec2::new(1.0, 0.0),
            radius,
            seen: 1.0,
            hits: 20,
            first: DVec2::new(3.0, 5.0),
            farthest: 2.0,
            moved,
            cov: [[0.0; 2]; 2],
        };
        let speed = PerceptionParams::default().mover_speed;
        assert!(is_mover(&track(0.5, 3), speed));
        assert!(!is_mover(&track(1.2, 3), speed));
        assert!(is_mover(&track(1.2, 10), speed));
        assert!(!is_mover(&track(1.2, 1), speed));
    }
}
