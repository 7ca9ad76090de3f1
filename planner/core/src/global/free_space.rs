//! What a laser has seen empty: the cells its beams have crossed, for those who draw the
//! costmap (the Rerun recording's faint cells). No planner reads it: the obstacle layer
//! ([`super::ScanLayer`]) clears its marks from the marks' side, and the known map's cells
//! seen through are the stale map's ([`super::StaleMap`]), so the beams are walked cell by
//! cell only where someone asked for the picture.

use glam::DVec2;

use super::costmap::{cell_center, cell_of};
use crate::world::laser::Scan;
use crate::world::walk_cells;

/// Per cell of a grid, whether a beam has passed through it.
#[derive(Debug, Clone)]
pub struct FreeSpace {
    origin: DVec2,
    resolution: f64,
    width: usize,
    height: usize,
    seen: Vec<bool>,
    raytrace_range: f64,
}

impl FreeSpace {
    /// Nothing seen yet, over `width` x `height` cells of `resolution` from `origin` (the
    /// frame of a [`super::ScanLayer`]), beams counted out to `raytrace_range`.
    pub fn new(
        (width, height, origin): (usize, usize, DVec2),
        resolution: f64,
        raytrace_range: f64,
    ) -> FreeSpace {
        FreeSpace {
            origin,
            resolution,
            width,
            height,
            seen: vec![false; width * height],
            raytrace_range,
        }
    }

    /// Takes one scan: each beam (but those at `range_min`, which say nothing of the cells
    /// along them) sees empty the cells whose centre it passes within a quarter cell of,
    /// before its hit and out to `raytrace_range`.
    pub fn update(&mut self, scan: &Scan) {
        let o = scan.origin();
        let frame = (self.origin, self.resolution, (self.width, self.height));
        let Some(start) = cell_of(self.origin, self.resolution, (self.width, self.height), o)
        else {
            return;
        };
        let (width, res, lo) = (self.width, self.resolution, self.origin);
        let range_max = f64::from(scan.range_max);
        for k in 0..scan.ranges.len() {
            if scan.is_too_near(k) {
                continue;
            }
            let dir = scan.direction(k);
            let len = f64::from(scan.ranges[k])
                .min(self.raytrace_range)
                .min(range_max);
            let seen = &mut self.seen;
            walk_cells(frame, o, dir, start, len, |cx, cy, _| {
                let i = cy * width + cx;
                if !seen[i] {
                    let rel = cell_center(lo, res, cx, cy) - o;
                    if rel.perp_dot(dir).abs() <= 0.25 * res && rel.dot(dir) < len {
                        seen[i] = true;
                    }
                }
                true
            });
        }
    }

    /// Whether a beam has passed through the cell at `p`.
    pub fn is_seen(&self, p: DVec2) -> bool {
        cell_of(self.origin, self.resolution, (self.width, self.height), p)
            .is_some_and(|(x, y)| self.seen[y * self.width + x])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::laser::LaserSpec;

    #[test]
    fn a_beam_sees_empty_the_cells_before_its_hit_and_not_beyond() {
        let spec = LaserSpec {
            noise_std: 0.0,
            mount: DVec2::ZERO,
            ..LaserSpec::jackal()
        };
        let mut free = FreeSpace::new((200, 200, DVec2::ZERO), 0.05, 3.0);
        let x = DVec2::new(3.0, 5.02);
        let mut ranges = vec![10.0f32; spec.beams];
        // Straight ahead, a hit 1.5 m away; the beams beside it run on to raytrace_range.
        let k = spec.beams / 2;
        ranges[k] = 1.5;
        ranges[k - 1] = 1.5;
        ranges[k + 1] = 1.5;
        free.update(&Scan::of(&spec, 0.0, x, 0.0, &ranges));
        assert!(free.is_seen(DVec2::new(4.0, 5.02)));
        assert!(!free.is_seen(DVec2::new(4.7, 5.02)), "beyond the hit");
        // Behind the robot, out of the field of view: never seen.
        assert!(!free.is_seen(DVec2::new(2.0, 5.02)));
        // A beam at range_min says nothing.
        let mut near = vec![10.0f32; spec.beams];
        near[0] = spec.range_min as f32;
        let mut other = FreeSpace::new((200, 200, DVec2::ZERO), 0.05, 3.0);
        other.update(&Scan::of(&spec, 0.0, x, 0.0, &near));
        let d = spec.direction(0.0, 0);
        assert!(!other.is_seen(x + d * 0.5));
    }
}
