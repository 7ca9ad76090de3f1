//! The obstacle layer a laser builds, as `costmap_2d`'s `ObstacleLayer` builds it: each
//! scan marks the cell of every hit within `obstacle_range` and clears, by ray tracing, the
//! cells each beam passed through before its hit (out to `raytrace_range`). Unlike
//! `costmap_2d`, where a marked cell that leaves the field of view stays marked until a beam
//! clears it, a mark here is forgotten `memory_s` after it was last seen: behind a robot that
//! turns, what it saw a second ago is still there; an obstacle that left is not kept for ever.
//! A mark within [`HOLD`] of the laser is not forgotten while the laser stays that near it (a
//! robot that stands with something behind it, out of view, would turn into it).
//! Cells are over the whole world (an equivalent of the rolling window that never has to be
//! shifted; at most [`MAX_CELLS`], coarser cells beyond).
//!
//! The layer is the planners' picture of what the static map does not hold: the static map's
//! own cells are masked out of it (the map is known), so what it marks is what the laser saw
//! beyond the map; a map cell that is empty in truth is cleared by the same ray tracing
//! ([`super::StaleMap`]). What the beams have seen empty, which no planner reads, is kept
//! apart for those who draw it ([`super::FreeSpace`]).

use glam::DVec2;

use super::costmap::{cell_center, cell_of};
use crate::world::Bounds;
use crate::world::angle;
use crate::world::laser::{Beam, Scan};

/// A mark this close before a beam's own hit is not cleared by it (m): a beam that grazes
/// a post or a wall at a shallow angle runs along the surface it hits, within the slack of
/// the points other beams hit there, before it ends.
pub const SURFACE: f64 = 0.1;

/// A mark this near the laser is not forgotten while the laser stays this near it (m).
pub const HOLD: f64 = 1.0;

/// Most beams on either side of one that a mark it passes is checked against for a graze.
const GRAZE_BEAMS: usize = 64;

/// Most cells of a layer; a world that would need more gets coarser cells.
pub const MAX_CELLS: usize = 4_000_000;

/// How a layer marks, clears and forgets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerParams {
    /// Hits beyond this are not marked (m; `costmap_2d`'s `obstacle_range`, 2.5 m for BARN).
    pub obstacle_range: f64,
    /// Beams clear the cells they cross out to this (m; `raytrace_range`).
    pub raytrace_range: f64,
    /// A mark not seen again for this long is forgotten (s).
    pub memory_s: f64,
}

impl Default for LayerParams {
    /// The `[perception]` section's defaults.
    fn default() -> Self {
        let p = crate::params::PerceptionParams::default();
        LayerParams {
            obstacle_range: p.obstacle_range,
            raytrace_range: p.raytrace_range,
            memory_s: p.memory_s,
        }
    }
}

/// The obstacle layer: per cell, when a hit last marked it (or never), and where.
#[derive(Debug, Clone)]
pub struct ScanLayer {
    origin: DVec2,
    resolution: f64,
    width: usize,
    height: usize,
    /// When the cell was last marked (s), `f32::NEG_INFINITY` if it is not marked.
    marked: Vec<f32>,
    /// The marked cells' indices (each once; some may have been cleared or forgotten since).
    live_cells: Vec<u32>,
    /// Per cell, the hit that last marked it.
    points: Vec<[f32; 2]>,
    /// Per marked cell, the box of the hits that marked it since it was last unmarked, in
    /// 255ths of the cell from its lower-left corner (min x, min y, max x, max y).
    extents: Vec<[u8; 4]>,
    /// The scan's beams when [`ScanLayer::update`] works them out (kept from scan to scan).
    beams: Vec<Beam>,
    params: LayerParams,
}

impl ScanLayer {
    /// An empty layer over `bounds` with cells of `resolution` (coarser where the world
    /// would need more than `MAX_CELLS`).
    pub fn new(bounds: &Bounds, resolution: f64, params: LayerParams) -> ScanLayer {
        let size = bounds.size();
        let resolution = resolution.max((size.x * size.y / MAX_CELLS as f64).sqrt());
        let width = ((size.x / resolution).ceil() as usize).max(1);
        let height = ((size.y / resolution).ceil() as usize).max(1);
        ScanLayer {
            origin: bounds.min,
            resolution,
            width,
            height,
            marked: vec![f32::NEG_INFINITY; width * height],
            live_cells: Vec::new(),
            points: vec![[0.0; 2]; width * height],
            extents: vec![[0; 4]; width * height],
            beams: Vec::new(),
            params,
        }
    }

    /// How it marks, clears and forgets.
    pub fn params(&self) -> LayerParams {
        self.params
    }

    /// The cell size (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The cell containing `p`, if inside the layer.
    pub fn cell_of(&self, p: DVec2) -> Option<(usize, usize)> {
        cell_of(self.origin, self.resolution, (self.width, self.height), p)
    }

    /// A cell's centre.
    pub fn center(&self, x: usize, y: usize) -> DVec2 {
        cell_center(self.origin, self.resolution, x, y)
    }

    /// Whether the cell at `p` holds a mark not yet forgotten at `time`.
    pub fn is_marked(&self, p: DVec2, time: f64) -> bool {
        self.cell_of(p)
            .is_some_and(|(x, y)| self.live(self.marked[y * self.width + x], time))
    }

    fn live(&self, t: f32, time: f64) -> bool {
        f64::from(t) > time - self.params.memory_s
    }

    /// The centres of the cells marked and not forgotten at `time`, into `out` (cleared
    /// first).
    pub fn marked_cells(&self, time: f64, out: &mut Vec<DVec2>) {
        out.clear();
        out.extend(self.marked_indices(time).map(|i| self.center_of(i)));
    }

    /// The indices (row-major, `y * width + x`) of the cells marked and not forgotten at
    /// `time`, in increasing order: stable names for the cells across scans.
    pub fn marked_indices(&self, time: f64) -> impl Iterator<Item = usize> + '_ {
        self.live_cells
            .iter()
            .map(|&i| i as usize)
            .filter(move |&i| self.live(self.marked[i], time))
    }

    /// The centre of the cell of row-major index `i`.
    pub fn center_of(&self, i: usize) -> DVec2 {
        self.center(i % self.width, i / self.width)
    }

    /// The box (lower-left, upper-right corners) of the hits that marked the cell of
    /// row-major index `i` since it was last unmarked: where in the cell the surface the laser
    /// saw lies (rounded outward to 1/255 of the cell).
    pub fn extent_of(&self, i: usize) -> (DVec2, DVec2) {
        let (x, y) = (i % self.width, i / self.width);
        let corner = self.origin + DVec2::new(x as f64, y as f64) * self.resolution;
        let q = self.resolution / 255.0;
        let [x0, y0, x1, y1] = self.extents[i].map(f64::from);
        (
            corner + DVec2::new(x0, y0) * q,
            corner + DVec2::new(x1, y1) * q,
        )
    }

    /// The layer's size in cells (width, height) and its lower-left corner.
    pub fn frame(&self) -> (usize, usize, DVec2) {
        (self.width, self.height, self.origin)
    }

    /// Takes one scan: each beam clears the cells it crosses before its hit (out to
    /// `raytrace_range`); then each hit short of `range_max` and within `obstacle_range`
    /// marks its cell, unless `known(p)` says the static map holds it. Clearing comes first,
    /// as in `costmap_2d`, so that a beam grazing a cell another beam hit does not unmark it.
    /// Allocates nothing once the list of live marks has grown to its size.
    pub fn update(&mut self, scan: &Scan, known: impl Fn(DVec2) -> bool) {
        let mut beams = std::mem::take(&mut self.beams);
        scan.beams_into(&mut beams);
        self.update_with(scan, &beams, |k| beams[k].hit.is_some_and(&known));
        self.beams = beams;
    }

    /// The same with the scan's beams worked out already ([`Scan::beams_into`]), and
    /// `known(k)` saying whether beam `k`'s hit is on the static map.
    pub fn update_with(&mut self, scan: &Scan, beams: &[Beam], known: impl Fn(usize) -> bool) {
        let origin = scan.origin();
        let p = self.params;
        // A beam passes within half the beams' spacing of a point it saw through, plus 3 mm
        // (three standard deviations of the challenge laser's noise).
        let half_gap = 0.5 * f64::from(scan.angle_increment);
        let slack = |t: f64| 0.003 + half_gap * t.max(0.0);
        self.clear(scan, beams, slack);
        let time = scan.time as f32;
        for (k, (&r, beam)) in scan.ranges.iter().zip(beams).enumerate() {
            let Some(end) = beam.hit else {
                continue;
            };
            if f64::from(r) > p.obstacle_range {
                continue;
            }
            if known(k) {
                continue;
            }
            if let Some((x, y)) = self.cell_of(end) {
                let i = y * self.width + x;
                // Where in the cell, in 255ths (rounded outward: the box holds the hit).
                let rel = (end - self.origin) / self.resolution - DVec2::new(x as f64, y as f64);
                // The floor and the ceiling clamped to [0, 255], by truncation after the clamp
                // (the library calls' answers, without the calls).
                let v = (rel * 255.0).clamp(DVec2::ZERO, DVec2::splat(255.0));
                let floor = |v: f64| v as u8;
                let ceil = |v: f64| {
                    let i = v as u8;
                    if f64::from(i) < v { i + 1 } else { i }
                };
                let (lo, hi) = ([floor(v.x), floor(v.y)], [ceil(v.x), ceil(v.y)]);
                let fresh = !self.live(self.marked[i], scan.time);
                let e = &mut self.extents[i];
                if fresh {
                    self.live_cells.push(i as u32);
                    *e = [lo[0], lo[1], hi[0], hi[1]];
                } else {
                    *e = [
                        e[0].min(lo[0]),
                        e[1].min(lo[1]),
                        e[2].max(hi[0]),
                        e[3].max(hi[1]),
                    ];
                }
                self.marked[i] = time;
                self.points[i] = [end.x as f32, end.y as f32];
            }
        }
        // A live mark within HOLD of the laser is held while the laser stays that near it:
        // behind a robot that stands (wedged, or waiting) it is out of view for as long, and
        // it is what the robot's turn would sweep into.
        for &i in &self.live_cells {
            let i = i as usize;
            if self.live(self.marked[i], scan.time)
                && (self.center_of(i) - origin).length_squared() < HOLD * HOLD
            {
                self.marked[i] = time;
            }
        }
        // Drop the marks cleared or forgotten from the list (it holds each live mark once).
        let (marked, memory) = (&self.marked, self.params.memory_s);
        self.live_cells
            .retain(|&i| f64::from(marked[i as usize]) > scan.time - memory);
        self.live_cells.sort_unstable();
        self.live_cells.dedup();
    }

    /// Clears the marks this scan's beams see through. A beam clears the cells it crosses
    /// before its hit (out to `raytrace_range`; a beam at `range_min` says nothing), but a
    /// marked cell only when the beam passes through the hit that marked it: within
    /// `slack(t)` of it, ahead of the laser at `t` along the beam, at least [`SURFACE`]
    /// before the beam's end, and not grazing there (no beam within the slack's angle hit
    /// within a cell of it or was too near to measure). A beam that grazes a cell of a
    /// cylinder another beam hit, or passes a corner its neighbours hit, saw past it, not
    /// through it, and leaves it marked.
    ///
    /// The same as walking every beam's cells (as Amanatides and Woo do) and testing the
    /// marks met on the way, but from the marks' side: each live mark is tested against the
    /// few beams whose slack can reach its hit (found from its bearing), and a beam counts
    /// when it enters the mark's cell before its end. The cost is the marks', not the beams'
    /// length in cells (about 40,000 cells a scan for the challenge's laser).
    fn clear(&mut self, scan: &Scan, beams: &[Beam], slack: impl Fn(f64) -> f64) {
        let o = scan.origin();
        if self.cell_of(o).is_none() {
            return;
        }
        let n = beams.len();
        if n == 0 {
            return;
        }
        let res = self.resolution;
        let increment = f64::from(scan.angle_increment).max(1e-9);
        let first = scan.heading + f64::from(scan.angle_min);
        let range_max = f64::from(scan.range_max);
        let reach = self.params.raytrace_range.min(range_max);
        let reach = reach + slack(reach);
        // Whether beam `k` grazes the surface at `q` (`t` along it): a beam within the slack's
        // angle of it hit within a cell of `q`, or was too near to measure.
        let grazes = |k: usize, q: DVec2, t: f64| {
            let w = (((slack(t) + res) / t.max(1e-3)) / increment).ceil() as usize;
            let w = w.clamp(1, GRAZE_BEAMS);
            (k.saturating_sub(w)..(k + w + 1).min(n)).any(|j| {
                j != k
                    && (scan.is_too_near(j) || beams[j].hit.is_some_and(|h| (h - q).length() < res))
            })
        };
        let (lo, width) = (self.origin, self.width);
        let (marked, points) = (&mut self.marked, &self.points);
        for &i in &self.live_cells {
            let i = i as usize;
            if marked[i] == f32::NEG_INFINITY {
                continue;
            }
            let q = DVec2::new(f64::from(points[i][0]), f64::from(points[i][1]));
            let rel = q - o;
            let r = rel.length();
            if r >= reach || r <= 0.0 {
                continue;
            }
            // The beams that can pass within the slack of `q`: those within asin(slack / r)
            // of its bearing (the slack grows along the beam, and `t` is at most `r`). The
            // window is wider by a beam each side, so an upper bound of the arcsine (its
            // tangent) and the fast arctangent (within 5e-8 rad) find the same beams.
            let s = slack(r) / r;
            let spread = if s >= 1.0 {
                std::f64::consts::FRAC_PI_2
            } else {
                (s / (1.0 - s * s).sqrt()).min(std::f64::consts::FRAC_PI_2)
            };
            let bearing = angle::rem_tau(angle::atan2(rel.y, rel.x) - first);
            let cell = (i % width, i / width);
            let sees_through = |k: usize| {
                if scan.is_too_near(k) {
                    return false;
                }
                let dir = beams[k].dir;
                let len = f64::from(scan.ranges[k])
                    .min(self.params.raytrace_range)
                    .min(range_max);
                let t = rel.dot(dir);
                let d = rel.perp_dot(dir).abs();
                t > 0.0
                    && d <= slack(t)
                    && t < len - SURFACE
                    && enters_cell(lo, res, cell, o, dir, len)
                    && !grazes(k, q, t)
            };
            let cleared = [-std::f64::consts::TAU, 0.0, std::f64::consts::TAU]
                .iter()
                .any(|&turn| {
                    let a = (bearing + turn - spread) / increment;
                    let b = (bearing + turn + spread) / increment;
                    if b < -1.0 || a > n as f64 {
                        return false;
                    }
                    // (Truncations, as wide as the floor less one and the ceiling plus one.)
                    let from = (a - 2.0).max(0.0) as usize;
                    let to = ((b + 2.0) as usize).min(n - 1);
                    (from..=to).any(sees_through)
                });
            if cleared {
                marked[i] = f32::NEG_INFINITY;
            }
        }
    }
}

/// Whether the ray from `o` along the unit `dir` enters the cell `(cx, cy)` of the grid at
/// `lo` with cells of `res` before `len` (the cell containing `o` is entered at 0): the
/// cells [`crate::world::walk_cells`] visits up to `len`.
fn enters_cell(
    lo: DVec2,
    res: f64,
    (cx, cy): (usize, usize),
    o: DVec2,
    dir: DVec2,
    len: f64,
) -> bool {
    let min = lo + DVec2::new(cx as f64, cy as f64) * res;
    let max = min + DVec2::splat(res);
    let mut enter = f64::NEG_INFINITY;
    let mut exit = f64::INFINITY;
    for (o, d, a, b) in [(o.x, dir.x, min.x, max.x), (o.y, dir.y, min.y, max.y)] {
        if d.abs() <= 1e-15 {
            if o < a || o >= b {
                return false;
            }
        } else {
            let (t0, t1) = ((a - o) / d, (b - o) / d);
            enter = enter.max(t0.min(t1));
            exit = exit.min(t0.max(t1));
        }
    }
    enter <= exit && exit > 0.0 && enter < len
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::laser::{Laser, LaserSpec};
    use crate::world::{Geom, Shape};
    use rand::SeedableRng;

    fn bounds() -> Bounds {
        Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(10.0, 10.0),
        }
    }

    fn post(at: DVec2) -> Vec<Geom> {
        [Shape::Circle {
            center: at,
            radius: 0.2,
        }]
        .iter()
        .filter_map(Geom::new)
        .collect()
    }

    fn spec() -> LaserSpec {
        LaserSpec {
            noise_std: 0.0,
            mount: DVec2::ZERO,
            ..LaserSpec::jackal()
        }
    }

    fn scan(world: Vec<Geom>, x: DVec2, heading: f64) -> Vec<f32> {
        let mut laser = Laser::new(spec(), bounds(), world);
        let mut r = vec![0f32; spec().beams];
        laser.scan(
            x,
            heading,
            &[],
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(1),
            &mut r,
        );
        r
    }

    #[test]
    fn hits_are_marked_within_obstacle_range_and_a_removed_obstacle_is_cleared_by_ray_tracing() {
        let x = DVec2::new(3.0, 5.0);
        let mut layer = ScanLayer::new(&bounds(), 0.05, LayerParams::default());
        // A post 1.5 m ahead: its near side (1.3 m) is marked; the cells before it cleared.
        let r = scan(post(DVec2::new(4.5, 5.0)), x, 0.0);
        layer.update(&Scan::of(&spec(), 0.0, x, 0.0, &r), |_| false);
        assert!(layer.is_marked(DVec2::new(4.31, 5.0), 0.0));
        assert!(!layer.is_marked(DVec2::new(4.0, 5.0), 0.0));
        // The post is taken away: the next scan's beams pass through its cells and clear them.
        let r = scan(Vec::new(), x, 0.0);
        layer.update(&Scan::of(&spec(), 0.05, x, 0.0, &r), |_| false);
        assert!(!layer.is_marked(DVec2::new(4.31, 5.0), 0.05));
        // The walls 7 m away are beyond obstacle_range: not marked.
        let mut marked = Vec::new();
        layer.marked_cells(0.05, &mut marked);
        assert!(marked.is_empty(), "{marked:?}");
    }

    #[test]
    fn a_corner_nearer_than_range_min_is_not_cleared_by_the_beam_that_passes_it() {
        // A box whose lower left corner is at (3.3, 5.03), marked from 1 m below.
        let boxed = || {
            [Shape::Rect {
                center: DVec2::new(3.5, 5.33),
                half_extents: DVec2::new(0.2, 0.3),
                angle: 0.0,
            }]
            .iter()
            .filter_map(Geom::new)
            .collect::<Vec<_>>()
        };
        let corner = DVec2::new(3.3 + 0.01, 5.03 + 0.01);
        let mut layer = ScanLayer::new(&bounds(), 0.05, LayerParams::default());
        let far = DVec2::new(3.0, 4.0);
        let up = std::f64::consts::FRAC_PI_2;
        for k in 0..4 {
            let x = far + DVec2::new(0.1 * f64::from(k), 0.0);
            let r = scan(boxed(), x, up);
            layer.update(&Scan::of(&spec(), 0.0, x, up, &r), |_| false);
        }
        assert!(layer.is_marked(corner, 0.0));
        // The robot comes up under the face, 3 cm from it and 2 cm right of the corner: the
        // beams toward the face report range_min (too near to measure), the ones left of the
        // corner pass it by millimetres. Those that hit beside them would have said they
        // graze it; the ones too near say nothing, and the corner stays marked.
        for k in 0..20 {
            let near = DVec2::new(3.32 + 0.001 * f64::from(k), 5.0);
            let r = scan(boxed(), near, up);
            layer.update(&Scan::of(&spec(), 0.05, near, up, &r), |_| false);
            assert!(
                layer.is_marked(corner, 0.05),
                "the corner was cleared from {near}"
            );
        }
    }

    #[test]
    fn a_mark_behind_a_robot_that_stands_near_it_is_held_until_it_leaves() {
        // The post 0.8 m ahead, then behind the robot, which stands with its back to it
        // (wedged, or waiting) for longer than the memory: the post is still there, and it is
        // what the robot's turn would sweep into.
        let x = DVec2::new(3.0, 5.0);
        let params = LayerParams {
            memory_s: 2.0,
            ..LayerParams::default()
        };
        let mut layer = ScanLayer::new(&bounds(), 0.05, params);
        let world = post(DVec2::new(3.8, 5.0));
        let face = DVec2::new(3.61, 5.0);
        let r = scan(world.clone(), x, 0.0);
        layer.update(&Scan::of(&spec(), 0.0, x, 0.0, &r), |_| false);
        assert!(layer.is_marked(face, 0.0), "seen");
        let back = std::f64::consts::PI;
        for k in 1..=10 {
            let t = f64::from(k);
            let r = scan(world.clone(), x, back);
            layer.update(&Scan::of(&spec(), t, x, back, &r), |_| false);
        }
        assert!(
            layer.is_marked(face, 10.0),
            "held while the laser stays near it"
        );
        // The robot drives off, its back still to the post: beyond HOLD the memory runs.
        let away = DVec2::new(1.0, 5.0);
        let r = scan(world.clone(), away, back);
        layer.update(&Scan::of(&spec(), 11.0, away, back, &r), |_| false);
        assert!(layer.is_marked(face, 11.0), "remembered");
        let r = scan(world, away, back);
        layer.update(&Scan::of(&spec(), 13.5, away, back, &r), |_| false);
        assert!(
            !layer.is_marked(face, 13.5),
            "forgotten 2 s after the laser left"
        );
    }

    #[test]
    fn what_leaves_the_field_of_view_is_remembered_for_memory_s_then_forgotten() {
        let x = DVec2::new(3.0, 5.0);
        let params = LayerParams {
            memory_s: 2.0,
            ..LayerParams::default()
        };
        let mut layer = ScanLayer::new(&bounds(), 0.05, params);
        let world = post(DVec2::new(4.5, 5.0));
        let r = scan(world.clone(), x, 0.0);
        layer.update(&Scan::of(&spec(), 0.0, x, 0.0, &r), |_| false);
        // The robot turns its back on the post (270 degrees of view: it is behind it now).
        let back = std::f64::consts::PI;
        let r = scan(world.clone(), x, back);
        layer.update(&Scan::of(&spec(), 1.0, x, back, &r), |_| false);
        assert!(layer.is_marked(DVec2::new(4.31, 5.0), 1.0), "remembered");
        let r = scan(world, x, back);
        layer.update(&Scan::of(&spec(), 2.5, x, back, &r), |_| false);
        assert!(
            !layer.is_marked(DVec2::new(4.31, 5.0), 2.5),
            "forgotten after 2 s"
        );
    }

    #[test]
    fn the_static_map_is_not_marked_again() {
        let x = DVec2::new(3.0, 5.0);
        let mut layer = ScanLayer::new(&bounds(), 0.05, LayerParams::default());
        let r = scan(post(DVec2::new(4.5, 5.0)), x, 0.0);
        layer.update(&Scan::of(&spec(), 0.0, x, 0.0, &r), |p| {
            (p - DVec2::new(4.5, 5.0)).length() < 0.3
        });
        let mut marked = Vec::new();
        layer.marked_cells(0.0, &mut marked);
        assert!(marked.is_empty(), "{marked:?}");
    }

    #[test]
    fn a_cells_box_holds_its_hits_and_a_face_seen_edge_on_stays_thin() {
        // A wall's face along y = 6 seen from below: each marked cell's box lies in its cell,
        // holds the face, and is a few millimetres thick (the noise), not a cell.
        let x = DVec2::new(3.0, 5.0);
        let face: Vec<Geom> = [Shape::Rect {
            center: DVec2::new(3.0, 6.5),
            half_extents: DVec2::new(2.0, 0.5),
            angle: 0.0,
        }]
        .iter()
        .filter_map(Geom::new)
        .collect();
        let spec = LaserSpec {
            mount: DVec2::ZERO,
            ..LaserSpec::jackal()
        };
        let mut laser = Laser::new(spec, bounds(), face);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut r = vec![0f32; spec.beams];
        let mut layer = ScanLayer::new(&bounds(), 0.05, LayerParams::default());
        for k in 0..3 {
            let t = f64::from(k) * 0.05;
            laser.scan(x, std::f64::consts::FRAC_PI_2, &[], &mut rng, &mut r);
            layer.update(
                &Scan::of(&spec, t, x, std::f64::consts::FRAC_PI_2, &r),
                |_| false,
            );
        }
        let cells: Vec<usize> = layer.marked_indices(0.1).collect();
        assert!(cells.len() > 20, "{}", cells.len());
        for i in cells {
            let (lo, hi) = layer.extent_of(i);
            let c = layer.center_of(i);
            assert!(
                lo.cmpge(c - DVec2::splat(0.0251)).all()
                    && hi.cmple(c + DVec2::splat(0.0251)).all()
            );
            assert!(lo.y <= 6.003 && hi.y >= 5.997, "{lo} {hi}");
            assert!(hi.y - lo.y < 0.01, "{lo} {hi}");
        }
    }

    #[test]
    fn a_beam_beside_one_that_hits_a_mark_grazes_it_and_does_not_clear_it() {
        // Just below a row of cells: the neighbour's hit falls in the row above.
        let x = DVec2::new(3.0, 4.996);
        let mut layer = ScanLayer::new(&bounds(), 0.05, LayerParams::default());
        let k = spec().beams / 2; // straight ahead
        let far = vec![5.0f32; spec().beams];
        let mut ranges = far.clone();
        ranges[k] = 1.02;
        layer.update(&Scan::of(&spec(), 0.0, x, 0.0, &ranges), |_| false);
        let q = x + spec().direction(0.0, k) * 1.02;
        assert!(
            q.y < 5.0 && q.y + 1.02 * spec().angle_increment() > 5.0,
            "{q}"
        );
        assert!(layer.is_marked(q, 0.0));
        // Beam k passes through the mark; its neighbour hits within a cell of it, in the
        // next cell (a corner seen edge-on): the mark stays.
        let mut ranges = far.clone();
        ranges[k + 1] = 1.02;
        layer.update(&Scan::of(&spec(), 0.05, x, 0.0, &ranges), |_| false);
        assert!(layer.is_marked(q + DVec2::new(0.0, 0.01), 0.05));
        assert!(layer.is_marked(q, 0.05));
        // With no hit beside it, the beam through the mark clears it.
        layer.update(&Scan::of(&spec(), 0.1, x, 0.0, &far), |_| false);
        assert!(!layer.is_marked(q, 0.1));
    }
}
