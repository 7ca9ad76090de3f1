//! The global plan, as move_base's `navfn` makes it: a potential spread from the goal over the
//! costmap, each cell costing `COST_NEUTRAL + COST_FACTOR * cost` (50 + 0.8 c) to cross, the
//! lethal and inscribed cells impassable, with navfn's own update of a cell from its four
//! neighbours (a quadratic fit of a front crossing the cell at an angle: the potential is a
//! cost-weighted Euclidean distance, not a grid path's length), in the order of a Dijkstra
//! (fast marching); then the descent of that potential from the robot, to the lowest of its
//! eight neighbours each step (navfn descends the interpolated gradient in half-cell steps).
//! Unknown space is free, as in a costmap that does not track it.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::global::{Costmap, INSCRIBED};

/// navfn's `COST_NEUTRAL`.
const NEUTRAL: f32 = 50.0;
/// navfn's `COST_FACTOR`.
const FACTOR: f32 = 0.8;

/// The potential of every cell toward one goal cell.
#[derive(Debug, Clone, Default)]
pub struct Navfn {
    width: usize,
    height: usize,
    potential: Vec<f32>,
    goal: Option<(usize, usize)>,
    heap: BinaryHeap<Reverse<(u32, u32)>>,
}

impl Navfn {
    /// The potential toward `goal` over `map`; `start` counts as free (navfn clears the robot's
    /// cell). `false` when the goal cell is an obstacle.
    pub fn compute(&mut self, map: &Costmap, goal: (usize, usize), start: (usize, usize)) -> bool {
        let (w, h) = (map.width(), map.height());
        self.width = w;
        self.height = h;
        self.goal = Some(goal);
        self.potential.clear();
        self.potential.resize(w * h, f32::INFINITY);
        let passable = |x: usize, y: usize| (x, y) == start || map.get(x, y) < INSCRIBED;
        if !passable(goal.0, goal.1) {
            return false;
        }
        let gi = goal.1 * w + goal.0;
        self.potential[gi] = 0.0;
        self.heap.clear();
        self.heap.push(Reverse((0, gi as u32)));
        // Fast marching: the cell of least potential is final; each of its 4 neighbours gets
        // navfn's update from its own lowest neighbours on each axis.
        while let Some(Reverse((key, i))) = self.heap.pop() {
            let i = i as usize;
            if f32::from_bits(key) > self.potential[i] {
                continue;
            }
            let (x, y) = (i % w, i / w);
            let neighbours = [
                (x > 0).then(|| (x - 1, y)),
                (x + 1 < w).then(|| (x + 1, y)),
                (y > 0).then(|| (x, y - 1)),
                (y + 1 < h).then(|| (x, y + 1)),
            ];
            for (nx, ny) in neighbours.into_iter().flatten() {
                if !passable(nx, ny) {
                    continue;
                }
                let ni = ny * w + nx;
                let next = self.update(map, nx, ny);
                if next < self.potential[ni] {
                    self.potential[ni] = next;
                    // Non-negative floats order as their bits.
                    self.heap.push(Reverse((next.to_bits(), ni as u32)));
                }
            }
        }
        true
    }

    /// navfn's `updateCell`: the potential of cell (x, y) from the lower of its left and right
    /// neighbours and the lower of its up and down ones, `ta` the lower of the two and `dc`
    /// their difference: `ta + hf` when `dc >= hf` (one axis carries the front), else
    /// `ta + hf (-0.2301 d^2 + 0.5307 d + 0.7040)` with `d = dc / hf`, navfn's quadratic fit of
    /// the front crossing the cell diagonally; `hf` is the cell's cost.
    fn update(&self, map: &Costmap, x: usize, y: usize) -> f32 {
        let w = self.width;
        let at = |x: usize, y: usize| self.potential[y * w + x];
        let inf = f32::INFINITY;
        let l = if x > 0 { at(x - 1, y) } else { inf };
        let r = if x + 1 < w { at(x + 1, y) } else { inf };
        let u = if y > 0 { at(x, y - 1) } else { inf };
        let d = if y + 1 < self.height {
            at(x, y + 1)
        } else {
            inf
        };
        let tc = l.min(r);
        let ta = u.min(d);
        let hf = NEUTRAL + FACTOR * map.get(x, y) as f32;
        let (low, dc) = if tc < ta {
            (tc, ta - tc)
        } else {
            (ta, tc - ta)
        };
        if dc < hf {
            let d = dc / hf;
            low + hf * (-0.2301 * d * d + 0.5307 * d + 0.7040)
        } else {
            // Also when the other axis has no potential yet (an infinite difference).
            low + hf
        }
    }

    /// The plan from `start` to the goal as cells (start first), descending the potential to
    /// the lowest neighbour each step; `None` when the goal cannot be reached from there.
    pub fn path(&self, start: (usize, usize)) -> Option<Vec<(usize, usize)>> {
        let goal = self.goal?;
        let w = self.width;
        let mut at = start;
        if !self.potential.get(at.1 * w + at.0)?.is_finite() {
            return None;
        }
        let mut out = vec![at];
        while at != goal {
            let here = self.potential[at.1 * w + at.0];
            let mut best = (here, at);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (at.0 as i64 + dx, at.1 as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= self.height as i64 {
                        continue;
                    }
                    let p = self.potential[ny as usize * w + nx as usize];
                    if p < best.0 {
                        best = (p, (nx as usize, ny as usize));
                    }
                }
            }
            if best.1 == at || out.len() > w * self.height {
                return None;
            }
            at = best.1;
            out.push(at);
        }
        Some(out)
    }
}

/// `base_local_planner`'s `MapGrid`: each cell's distance in cells (4 neighbours, a
/// breadth-first flood) to the nearest target cell, over a window of the costmap; lethal and
/// inscribed cells stop the flood.
#[derive(Debug, Clone, Default)]
pub struct DistanceGrid {
    /// The window's lower-left cell.
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
    dist: Vec<u32>,
    queue: std::collections::VecDeque<(usize, usize)>,
}

/// A cell the flood did not reach, or an obstacle: a rollout over it is impossible.
pub const UNREACHABLE: u32 = u32::MAX;

impl DistanceGrid {
    /// Floods `window` (x0, y0, width, height in cells) of `map` from `targets`.
    pub fn flood(
        &mut self,
        map: &Costmap,
        window: (usize, usize, usize, usize),
        targets: impl IntoIterator<Item = (usize, usize)>,
    ) {
        let (x0, y0, w, h) = window;
        self.x0 = x0;
        self.y0 = y0;
        self.w = w;
        self.h = h;
        self.dist.clear();
        self.dist.resize(w * h, UNREACHABLE);
        self.queue.clear();
        for (x, y) in targets {
            if x >= x0 && y >= y0 && x < x0 + w && y < y0 + h {
                let i = (y - y0) * w + (x - x0);
                if self.dist[i] != 0 {
                    self.dist[i] = 0;
                    self.queue.push_back((x, y));
                }
            }
        }
        let mw = map.width();
        let dist = &mut self.dist[..];
        let queue = &mut self.queue;
        while let Some((x, y)) = queue.pop_front() {
            let d = dist[(y - y0) * w + (x - x0)] + 1;
            let neighbours = [
                (x > x0).then(|| (x - 1, y)),
                (x + 1 < x0 + w).then(|| (x + 1, y)),
                (y > y0).then(|| (x, y - 1)),
                (y + 1 < y0 + h).then(|| (x, y + 1)),
            ];
            for (nx, ny) in neighbours.into_iter().flatten() {
                let i = (ny - y0) * w + (nx - x0);
                if dist[i] > d && map.at(ny * mw + nx) < INSCRIBED {
                    dist[i] = d;
                    queue.push_back((nx, ny));
                }
            }
        }
    }

    /// The distance (cells) of a map cell; [`UNREACHABLE`] outside the window.
    pub fn get(&self, x: usize, y: usize) -> u32 {
        if x < self.x0 || y < self.y0 || x >= self.x0 + self.w || y >= self.y0 + self.h {
            return UNREACHABLE;
        }
        self.dist[(y - self.y0) * self.w + (x - self.x0)]
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::*;
    use crate::global::Inflation;
    use crate::world::{Bounds, Geom, Shape};

    #[test]
    fn navfn_goes_around_a_wall_and_the_flood_counts_cells() {
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(4.0, 4.0),
        };
        let mut map = Costmap::new(&bounds, 0.1);
        let wall = Geom::new(&Shape::Rect {
            center: DVec2::new(2.0, 1.5),
            half_extents: DVec2::new(0.05, 1.5),
            angle: 0.0,
        })
        .expect("geom");
        let inflation = Inflation {
            inscribed: 0.2,
            radius: 0.4,
            scaling: 10.0,
        };
        map.stamp(&wall, &inflation);
        let start = map.cell_of(DVec2::new(1.0, 0.5)).expect("start");
        let goal = map.cell_of(DVec2::new(3.0, 0.5)).expect("goal");
        let mut nav = Navfn::default();
        assert!(nav.compute(&map, goal, start));
        let path = nav.path(start).expect("a path over the wall's top");
        assert_eq!((path[0], *path.last().expect("end")), (start, goal));
        let top = path
            .iter()
            .map(|c| map.center(c.0, c.1).y)
            .fold(0.0, f64::max);
        assert!(top > 3.2, "it goes over the wall's end at y = 3: {top}");
        for c in &path {
            assert!(map.get(c.0, c.1) < INSCRIBED);
        }
        let mut d = DistanceGrid::default();
        d.flood(&map, (0, 0, map.width(), map.height()), [goal]);
        assert_eq!(d.get(goal.0, goal.1), 0);
        assert_eq!(d.get(goal.0 + 3, goal.1 + 4), 7, "manhattan");
        let left = map.cell_of(DVec2::new(1.9, 1.0)).expect("cell");
        assert!(d.get(left.0, left.1) > 30, "around the wall");
        let inside = map.cell_of(DVec2::new(2.0, 1.0)).expect("cell");
        assert_eq!(d.get(inside.0, inside.1), UNREACHABLE);
    }
}
