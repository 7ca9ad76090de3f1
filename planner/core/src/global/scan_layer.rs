//! The obstacle layer a laser builds, as `costmap_2d`'s `ObstacleLayer` builds it: each
//! scan marks the cell of every hit within `obstacle_range` and clears, by ray tracing, the
//! cells each beam passed through before its hit (out to `raytrace_range`). Unlike
//! `costmap_2d`, where a marked cell that leaves the field of view stays marked until a beam
//! clears it, a mark here is forgotten `memory_s` after it was last seen: behind a robot that
//! turns, what it saw a second ago is still there; an obstacle that left is not kept for ever.
//! Cells are over the whole world (an equivalent of the rolling window that never has to be
//! shifted; at most [`MAX_CELLS`], coarser cells beyond).
//!
//! The layer is the planners' picture of what the static map does not hold: the static map's
//! own cells are masked out of it (the map is known), so what it marks is what the laser saw
//! beyond the map, and a map cell that is empty in truth is cleared from a costmap built with
//! the layer by the same ray tracing (see [`ScanLayer::free_seen`]).

use glam::DVec2;

use super::costmap::{cell_center, cell_of};
use crate::world::Bounds;
use crate::world::laser::LaserSpec;
use crate::world::walk_cells;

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
    fn default() -> Self {
        LayerParams {
            obstacle_range: 2.5,
            raytrace_range: 3.0,
            memory_s: 5.0,
        }
    }
}

/// The obstacle layer: per cell, when a hit last marked it (or never), and whether a beam has
/// ever passed through it.
#[derive(Debug, Clone)]
pub struct ScanLayer {
    origin: DVec2,
    resolution: f64,
    width: usize,
    height: usize,
    /// When the cell was last marked (s), `f32::NEG_INFINITY` if it is not marked.
    marked: Vec<f32>,
    /// Whether a beam has passed through the cell (the laser saw it empty at least once).
    seen_free: Vec<bool>,
    params: LayerParams,
}

impl ScanLayer {
    /// An empty layer over `bounds` with cells of `resolution` (coarser where the world
    /// would need more than [`MAX_CELLS`]).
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
            seen_free: vec![false; width * height],
            params,
        }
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

    /// Whether a beam has passed through the cell at `p`.
    pub fn free_seen(&self, p: DVec2) -> bool {
        self.cell_of(p)
            .is_some_and(|(x, y)| self.seen_free[y * self.width + x])
    }

    fn live(&self, t: f32, time: f64) -> bool {
        f64::from(t) > time - self.params.memory_s
    }

    /// The centres of the cells marked and not forgotten at `time`, into `out` (cleared
    /// first).
    pub fn marked_cells(&self, time: f64, out: &mut Vec<DVec2>) {
        out.clear();
        for (i, &t) in self.marked.iter().enumerate() {
            if self.live(t, time) {
                out.push(self.center(i % self.width, i / self.width));
            }
        }
    }

    /// Takes one scan (`ranges`, as [`crate::world::laser::Laser::scan`] writes them) from
    /// the robot at `position` facing `heading`, at `time`: each beam clears the cells it
    /// crosses before its hit (out to `raytrace_range`), then a hit short of `range_max` and
    /// within `obstacle_range` marks its cell, unless `known(p)` says the static map holds
    /// it. Allocates nothing.
    pub fn update(
        &mut self,
        spec: &LaserSpec,
        position: DVec2,
        heading: f64,
        ranges: &[f32],
        time: f64,
        known: impl Fn(DVec2) -> bool,
    ) {
        let origin = spec.origin(position, heading);
        let p = self.params;
        for (k, &r) in ranges.iter().take(spec.beams).enumerate() {
            let r = f64::from(r);
            let dir = spec.direction(heading, k);
            let hit = r < spec.range_max - 1e-6;
            // Clear up to the hit (not its own cell), or the whole beam where nothing was hit.
            let clear_to = if hit { r } else { r.min(p.raytrace_range) }.min(p.raytrace_range);
            let end = origin + dir * r;
            let end_cell = self.cell_of(end);
            self.trace(origin, dir, clear_to, end_cell.filter(|_| hit));
            if hit
                && r <= p.obstacle_range
                && !known(end)
                && let Some((x, y)) = end_cell
            {
                self.marked[y * self.width + x] = time as f32;
            }
        }
    }

    /// Clears the cells the ray from `o` along the unit `dir` crosses up to `len` (each once,
    /// walked as Amanatides and Woo do), but `keep` (the hit's own cell): a beam that passed
    /// through a cell saw it empty.
    fn trace(&mut self, o: DVec2, dir: DVec2, len: f64, keep: Option<(usize, usize)>) {
        let Some(start) = self.cell_of(o) else {
            return;
        };
        let frame = (self.origin, self.resolution, (self.width, self.height));
        let keep = keep.map(|(x, y)| y * self.width + x);
        let width = self.width;
        let (marked, seen_free) = (&mut self.marked, &mut self.seen_free);
        walk_cells(frame, o, dir, start, len, |cx, cy, _| {
            let i = cy * width + cx;
            if Some(i) != keep {
                marked[i] = f32::NEG_INFINITY;
                seen_free[i] = true;
            }
            true
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::laser::Laser;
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
        layer.update(&spec(), x, 0.0, &r, 0.0, |_| false);
        assert!(layer.is_marked(DVec2::new(4.31, 5.0), 0.0));
        assert!(!layer.is_marked(DVec2::new(4.0, 5.0), 0.0));
        assert!(layer.free_seen(DVec2::new(4.0, 5.0)));
        // The post is taken away: the next scan's beams pass through its cells and clear them.
        let r = scan(Vec::new(), x, 0.0);
        layer.update(&spec(), x, 0.0, &r, 0.05, |_| false);
        assert!(!layer.is_marked(DVec2::new(4.31, 5.0), 0.05));
        // The walls 7 m away are beyond obstacle_range: not marked.
        let mut marked = Vec::new();
        layer.marked_cells(0.05, &mut marked);
        assert!(marked.is_empty(), "{marked:?}");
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
        layer.update(&spec(), x, 0.0, &scan(world.clone(), x, 0.0), 0.0, |_| {
            false
        });
        // The robot turns its back on the post (270 degrees of view: it is behind it now).
        let back = std::f64::consts::PI;
        layer.update(&spec(), x, back, &scan(world.clone(), x, back), 1.0, |_| {
            false
        });
        assert!(layer.is_marked(DVec2::new(4.31, 5.0), 1.0), "remembered");
        layer.update(&spec(), x, back, &scan(world, x, back), 2.5, |_| false);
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
        layer.update(&spec(), x, 0.0, &r, 0.0, |p| {
            (p - DVec2::new(4.5, 5.0)).length() < 0.3
        });
        let mut marked = Vec::new();
        layer.marked_cells(0.0, &mut marked);
        assert!(marked.is_empty(), "{marked:?}");
    }
}
