//! Occupancy grids and an exact 8-connected A* on them.
//!
//! Moves are 8-connected with octile costs (straight 1, diagonal `sqrt 2`) and **no corner
//! cutting**: a diagonal step needs both orthogonal neighbours free, the MovingAI rule. The
//! search keeps flat arrays sized once per grid and reused across searches (a generation
//! counter instead of clearing), a binary heap of packed keys, and a blocked border around
//! the grid so that neighbour tests need no bounds checks.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::DVec2;

use crate::geometry::{Bounds, Geom};
use crate::movingai::GridMap;

/// `sqrt 2`, the cost of a diagonal move.
pub const SQRT2: f64 = std::f64::consts::SQRT_2;

/// An occupancy grid of `width x height` cells; cell `(x, y)` is column `x`, row `y`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    width: usize,
    height: usize,
    /// Row length of the padded layout (`width + 2`).
    stride: usize,
    /// Padded row-major cells, `true` where blocked; the border is always blocked.
    blocked: Vec<bool>,
}

impl Grid {
    /// A grid with every cell free.
    pub fn new(width: usize, height: usize) -> Grid {
        let stride = width + 2;
        let mut blocked = vec![false; stride * (height + 2)];
        for x in 0..stride {
            blocked[x] = true;
            blocked[(height + 1) * stride + x] = true;
        }
        for y in 0..height + 2 {
            blocked[y * stride] = true;
            blocked[y * stride + width + 1] = true;
        }
        Grid {
            width,
            height,
            stride,
            blocked,
        }
    }

    /// The grid of a MovingAI map, cell for cell.
    pub fn from_map(map: &GridMap) -> Grid {
        let mut g = Grid::new(map.width, map.height);
        for y in 0..map.height {
            for x in 0..map.width {
                if map.blocked[y * map.width + x] {
                    g.set_blocked(x, y, true);
                }
            }
        }
        g
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    fn index(&self, x: usize, y: usize) -> usize {
        (y + 1) * self.stride + x + 1
    }

    fn coords(&self, i: usize) -> (usize, usize) {
        (i % self.stride - 1, i / self.stride - 1)
    }

    /// Whether `(x, y)` is inside the grid and free.
    pub fn is_free(&self, x: usize, y: usize) -> bool {
        x < self.width && y < self.height && !self.blocked[self.index(x, y)]
    }

    /// Marks a cell; cells outside the grid are ignored.
    pub fn set_blocked(&mut self, x: usize, y: usize, blocked: bool) {
        if x < self.width && y < self.height {
            let i = self.index(x, y);
            self.blocked[i] = blocked;
        }
    }

    /// Number of blocked cells.
    pub fn blocked_count(&self) -> usize {
        let mut n = 0;
        for y in 0..self.height {
            for x in 0..self.width {
                n += usize::from(!self.is_free(x, y));
            }
        }
        n
    }
}

/// The octile distance, the exact cost between two cells on an empty grid.
pub fn octile(a: (usize, usize), b: (usize, usize)) -> f64 {
    let dx = a.0.abs_diff(b.0) as f64;
    let dy = a.1.abs_diff(b.1) as f64;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + SQRT2 * lo
}

/// A reusable A* search: buffers are sized on first use for a grid and kept.
#[derive(Debug, Default, Clone)]
pub struct AStar {
    g: Vec<f64>,
    parent: Vec<u32>,
    /// `generation` when the cell is open, `generation + 1` when closed; anything else: unseen.
    state: Vec<u32>,
    generation: u32,
    /// The direction code a cell was reached in (jump point search).
    dir: Vec<u8>,
    /// Entries `(Reverse(f bits), g bits, cell)`: least `f` first, then greatest `g`
    /// (deepest first among ties), then the greater index; deterministic.
    heap: BinaryHeap<(Reverse<u64>, u64, u32)>,
    /// Cells expanded by the last search.
    pub expanded: usize,
}

impl AStar {
    pub fn new() -> AStar {
        AStar::default()
    }

    fn prepare(&mut self, n: usize) {
        if self.state.len() != n {
            self.g = vec![0.0; n];
            self.parent = vec![u32::MAX; n];
            self.state = vec![0; n];
            self.generation = 0;
        }
        if self.generation >= u32::MAX - 3 {
            self.state.fill(0);
            self.generation = 0;
        }
        self.generation += 2;
        self.heap.clear();
        self.expanded = 0;
    }

    /// The cost of a shortest path from `start` to `goal` by plain A* (every neighbour
    /// pushed), or `None` when there is none. [`AStar::search`] finds the same costs faster;
    /// this is its reference.
    pub fn search_plain(
        &mut self,
        grid: &Grid,
        start: (usize, usize),
        goal: (usize, usize),
    ) -> Option<f64> {
        if !grid.is_free(start.0, start.1) || !grid.is_free(goal.0, goal.1) {
            return None;
        }
        assert!(
            grid.blocked.len() < u32::MAX as usize,
            "grids of more than 4 billion cells are not supported"
        );
        self.prepare(grid.blocked.len());
        let (open, closed) = (self.generation, self.generation + 1);
        let s = grid.index(start.0, start.1);
        let t = grid.index(goal.0, goal.1);
        let stride = grid.stride as isize;
        let (gx, gy) = (goal.0 as f64, goal.1 as f64);
        let h = |i: usize| {
            let x = (i % grid.stride) as f64 - 1.0;
            let y = (i / grid.stride) as f64 - 1.0;
            let dx = (x - gx).abs();
            let dy = (y - gy).abs();
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            (hi - lo) + SQRT2 * lo
        };
        self.g[s] = 0.0;
        self.parent[s] = u32::MAX;
        self.state[s] = open;
        self.heap.push((Reverse(h(s).to_bits()), 0, s as u32));
        let straight = [1isize, -1, stride, -stride];
        let diagonal = [(1isize, stride), (1, -stride), (-1, stride), (-1, -stride)];
        let blocked = &grid.blocked;
        while let Some((_, _, c)) = self.heap.pop() {
            let c = c as usize;
            if self.state[c] == closed {
                continue;
            }
            self.state[c] = closed;
            self.expanded += 1;
            if c == t {
                return Some(self.g[c]);
            }
            let gc = self.g[c];
            let relax = |n: usize, cost: f64, this: &mut AStar| {
                let st = this.state[n];
                if st == closed {
                    return;
                }
                let gn = gc + cost;
                if st != open || gn < this.g[n] {
                    this.g[n] = gn;
                    this.parent[n] = c as u32;
                    this.state[n] = open;
                    this.heap
                        .push((Reverse((gn + h(n)).to_bits()), gn.to_bits(), n as u32));
                }
            };
            for d in straight {
                let n = (c as isize + d) as usize;
                if !blocked[n] {
                    relax(n, 1.0, self);
                }
            }
            for (dx, dy) in diagonal {
                let (a, b) = ((c as isize + dx) as usize, (c as isize + dy) as usize);
                let n = (c as isize + dx + dy) as usize;
                if !blocked[n] && !blocked[a] && !blocked[b] {
                    relax(n, SQRT2, self);
                }
            }
        }
        None
    }

    /// The cost of a shortest path from `start` to `goal`, or `None` when there is none
    /// (either end blocked or outside the grid, or no path). Call [`AStar::path`] after a
    /// successful search to get the cells.
    ///
    /// Jump point search (Harabor and Grastien) in its variant without corner cutting: the
    /// same optimal costs as [`AStar::search_plain`], with only jump points on the open list.
    pub fn search(
        &mut self,
        grid: &Grid,
        start: (usize, usize),
        goal: (usize, usize),
    ) -> Option<f64> {
        if !grid.is_free(start.0, start.1) || !grid.is_free(goal.0, goal.1) {
            return None;
        }
        assert!(
            grid.blocked.len() < u32::MAX as usize,
            "grids of more than 4 billion cells are not supported"
        );
        self.prepare(grid.blocked.len());
        if self.dir.len() != self.state.len() {
            self.dir = vec![NO_DIRECTION; self.state.len()];
        }
        let (open, closed) = (self.generation, self.generation + 1);
        let stride = grid.stride;
        let s = grid.index(start.0, start.1);
        let t = grid.index(goal.0, goal.1);
        let (gx, gy) = (goal.0 as isize + 1, goal.1 as isize + 1);
        let h = |x: isize, y: isize| {
            let dx = (x - gx).unsigned_abs() as f64;
            let dy = (y - gy).unsigned_abs() as f64;
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            (hi - lo) + SQRT2 * lo
        };
        self.g[s] = 0.0;
        self.parent[s] = u32::MAX;
        self.dir[s] = NO_DIRECTION;
        self.state[s] = open;
        self.heap.push((
            Reverse(h(start.0 as isize + 1, start.1 as isize + 1).to_bits()),
            0,
            s as u32,
        ));
        let mut dirs = [0u8; 8];
        while let Some((_, _, c)) = self.heap.pop() {
            let c = c as usize;
            if self.state[c] == closed {
                continue;
            }
            self.state[c] = closed;
            self.expanded += 1;
            if c == t {
                return Some(self.g[c]);
            }
            let nd = pruned_directions(grid, c, self.dir[c], &mut dirs);
            let gc = self.g[c];
            let (cx, cy) = ((c % stride) as isize, (c / stride) as isize);
            for &d in &dirs[..nd] {
                let (dx, dy) = DIRECTIONS[d as usize];
                let Some((j, steps)) = jump(grid, c, dx, dy, t) else {
                    continue;
                };
                let st = self.state[j];
                if st == closed {
                    continue;
                }
                let step_cost = if dx != 0 && dy != 0 { SQRT2 } else { 1.0 };
                let gj = gc + steps as f64 * step_cost;
                if st != open || gj < self.g[j] {
                    self.g[j] = gj;
                    self.parent[j] = c as u32;
                    self.dir[j] = d;
                    self.state[j] = open;
                    let hj = h(cx + steps * dx, cy + steps * dy);
                    self.heap
                        .push((Reverse((gj + hj).to_bits()), gj.to_bits(), j as u32));
                }
            }
        }
        None
    }

    /// The cells of the path found by the last successful search, from start to `goal`.
    pub fn path(&self, grid: &Grid, goal: (usize, usize)) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut i = grid.index(goal.0, goal.1);
        if self.state.get(i) != Some(&(self.generation + 1)) {
            return out;
        }
        out.push(grid.coords(i));
        loop {
            let p = self.parent[i];
            if p == u32::MAX {
                break;
            }
            // Jump point search links jump points: fill in the straight or diagonal run.
            let (a, b) = (grid.coords(i), grid.coords(p as usize));
            let (sx, sy) = (b.0.cmp(&a.0) as isize, b.1.cmp(&a.1) as isize);
            let mut c = a;
            while c != b {
                c = ((c.0 as isize + sx) as usize, (c.1 as isize + sy) as usize);
                out.push(c);
            }
            i = p as usize;
        }
        out.reverse();
        out
    }
}

/// The eight moves `(dx, dy)`, by direction code; straight ones first.
const DIRECTIONS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];
/// The direction code of the start, which has no parent.
const NO_DIRECTION: u8 = 8;

fn direction_code(dx: isize, dy: isize) -> u8 {
    DIRECTIONS.iter().position(|&d| d == (dx, dy)).unwrap_or(8) as u8
}

/// The directions worth searching from `c` reached moving in direction `arrived` (all eight
/// from the start), written to `out`; returns how many. Without corner cutting a diagonal step
/// needs both orthogonal neighbours free, and a straight move forces a side cell (and the
/// diagonal past it) only where the cell behind that side cell is blocked.
fn pruned_directions(grid: &Grid, c: usize, arrived: u8, out: &mut [u8; 8]) -> usize {
    let s = grid.stride as isize;
    let free = |dx: isize, dy: isize| !grid.blocked[(c as isize + dx + dy * s) as usize];
    let mut n = 0;
    let mut push = |dx: isize, dy: isize, n: &mut usize| {
        out[*n] = direction_code(dx, dy);
        *n += 1;
    };
    if arrived == NO_DIRECTION {
        for &(dx, dy) in &DIRECTIONS {
            if (dx == 0 || dy == 0 || (free(dx, 0) && free(0, dy))) && free(dx, dy) {
                push(dx, dy, &mut n);
            }
        }
        return n;
    }
    let (dx, dy) = DIRECTIONS[arrived as usize];
    if dx != 0 && dy != 0 {
        let (h, v) = (free(dx, 0), free(0, dy));
        if v {
            push(0, dy, &mut n);
        }
        if h {
            push(dx, 0, &mut n);
        }
        if h && v {
            push(dx, dy, &mut n);
        }
    } else if dx != 0 {
        let next = free(dx, 0);
        if next {
            push(dx, 0, &mut n);
        }
        for side in [1, -1] {
            if free(0, side) && !free(-dx, side) {
                push(0, side, &mut n);
                if next {
                    push(dx, side, &mut n);
                }
            }
        }
    } else {
        let next = free(0, dy);
        if next {
            push(0, dy, &mut n);
        }
        for side in [1, -1] {
            if free(side, 0) && !free(side, -dy) {
                push(side, 0, &mut n);
                if next {
                    push(side, dy, &mut n);
                }
            }
        }
    }
    n
}

/// From `c`, moves in direction `(dx, dy)` until a jump point (the target, a cell with a
/// forced neighbour, or, diagonally, a cell from which a straight jump finds one); returns it
/// and the number of steps, or `None` when the way is blocked first.
fn jump(grid: &Grid, c: usize, dx: isize, dy: isize, target: usize) -> Option<(usize, isize)> {
    if dx == 0 || dy == 0 {
        return jump_straight(grid, c, dx, dy, target);
    }
    let s = grid.stride as isize;
    let bl = &grid.blocked;
    let mut c = c as isize;
    let mut steps = 0;
    loop {
        if bl[(c + dx) as usize] || bl[(c + dy * s) as usize] || bl[(c + dx + dy * s) as usize] {
            return None;
        }
        c += dx + dy * s;
        steps += 1;
        let cu = c as usize;
        if cu == target
            || jump_straight(grid, cu, dx, 0, target).is_some()
            || jump_straight(grid, cu, 0, dy, target).is_some()
        {
            return Some((cu, steps));
        }
    }
}

/// The straight part of [`jump`]: forced neighbours appear beside a blocked cell that ends.
fn jump_straight(
    grid: &Grid,
    c: usize,
    dx: isize,
    dy: isize,
    target: usize,
) -> Option<(usize, isize)> {
    let s = grid.stride as isize;
    let bl = &grid.blocked;
    let at = |c: isize| bl[c as usize];
    let mut c = c as isize;
    let mut steps = 0;
    // `step` along the move, `side` across it.
    let (step, side) = if dx != 0 { (dx, s) } else { (dy * s, 1) };
    loop {
        if at(c + step) {
            return None;
        }
        c += step;
        steps += 1;
        if c as usize == target
            || (!at(c - side) && at(c - side - step))
            || (!at(c + side) && at(c + side - step))
        {
            return Some((c as usize, steps));
        }
    }
}

/// A grid laid over the world: cell `(x, y)` covers
/// `[origin + (x, y) * resolution, origin + (x + 1, y + 1) * resolution]`, `y` growing upward.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldGrid {
    pub grid: Grid,
    pub origin: DVec2,
    pub resolution: f64,
}

impl WorldGrid {
    /// The occupancy grid of the world for a disc of radius `radius`: a cell is blocked when
    /// its centre is closer than `radius + margin` to an obstacle or closer than `radius` to
    /// a wall, i.e. the obstacles inflated by the robot.
    pub fn rasterize(
        bounds: &Bounds,
        shapes: &[Geom],
        radius: f64,
        margin: f64,
        resolution: f64,
    ) -> WorldGrid {
        let size = bounds.size();
        let w = ((size.x / resolution).ceil() as usize).max(1);
        let h = ((size.y / resolution).ceil() as usize).max(1);
        let mut wg = WorldGrid {
            grid: Grid::new(w, h),
            origin: bounds.min,
            resolution,
        };
        for y in 0..h {
            for x in 0..w {
                if bounds.separation(wg.center(x, y)).distance < radius {
                    wg.grid.set_blocked(x, y, true);
                }
            }
        }
        for g in shapes {
            wg.block_inflated(g, radius + margin);
        }
        wg
    }

    /// Blocks every cell whose centre is closer than `inflation` to `g`.
    pub fn block_inflated(&mut self, g: &Geom, inflation: f64) {
        let b = g.aabb().inflated(inflation);
        let lo = ((b.min - self.origin) / self.resolution - 0.5)
            .floor()
            .max(DVec2::ZERO);
        let hi = ((b.max - self.origin) / self.resolution - 0.5).ceil();
        let (x1, y1) = (
            (hi.x.max(0.0) as usize).min(self.grid.width.saturating_sub(1)),
            (hi.y.max(0.0) as usize).min(self.grid.height.saturating_sub(1)),
        );
        for y in lo.y as usize..=y1 {
            for x in lo.x as usize..=x1 {
                if self.grid.is_free(x, y) && g.separation(self.center(x, y)).distance < inflation {
                    self.grid.set_blocked(x, y, true);
                }
            }
        }
    }

    /// The centre of a cell.
    pub fn center(&self, x: usize, y: usize) -> DVec2 {
        self.origin + (DVec2::new(x as f64, y as f64) + 0.5) * self.resolution
    }

    /// The cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: DVec2) -> Option<(usize, usize)> {
        let c = ((p - self.origin) / self.resolution).floor();
        (c.x >= 0.0
            && c.y >= 0.0
            && (c.x as usize) < self.grid.width
            && (c.y as usize) < self.grid.height)
            .then_some((c.x as usize, c.y as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> Grid {
        let mut g = Grid::new(rows[0].len(), rows.len());
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.bytes().enumerate() {
                g.set_blocked(x, y, c == b'@');
            }
        }
        g
    }

    #[test]
    fn empty_grid_costs_are_octile() {
        let g = Grid::new(7, 5);
        let mut a = AStar::new();
        for (s, t) in [((0, 0), (6, 4)), ((3, 2), (3, 2)), ((6, 0), (0, 1))] {
            let c = a.search(&g, s, t).expect("path");
            assert!((c - octile(s, t)).abs() < 1e-12, "{s:?}->{t:?}: {c}");
            let p = a.path(&g, t);
            assert_eq!(p.first(), Some(&s));
            assert_eq!(p.last(), Some(&t));
        }
    }

    #[test]
    fn no_corner_cutting() {
        // The only way from top-left to bottom-right passes the diagonal gap, which is closed
        // to a diagonal move because both orthogonal neighbours are blocked.
        let g = grid(&[".@", "@."]);
        assert_eq!(AStar::new().search(&g, (0, 0), (1, 1)), None);
        // One orthogonal neighbour blocked also forbids the diagonal: 2 straight moves.
        let g = grid(&["..", "@."]);
        let c = AStar::new().search(&g, (0, 0), (1, 1)).expect("path");
        assert!((c - 2.0).abs() < 1e-12, "{c}");
    }

    #[test]
    fn detours_around_a_wall() {
        let g = grid(&[".....", "..@..", "..@..", "..@..", "....."]);
        let mut a = AStar::new();
        let c = a.search(&g, (0, 2), (4, 2)).expect("path");
        // Column 2 is crossed at row 0 from (1, 0) to (3, 0) only (the diagonal into (2, 0)
        // would cut the wall's corner): (1 + sqrt 2) + 2 + (1 + sqrt 2).
        assert!((c - (4.0 + 2.0 * SQRT2)).abs() < 1e-12, "{c}");
        let p = a.path(&g, (4, 2));
        for w in p.windows(2) {
            assert!(g.is_free(w[1].0, w[1].1));
            let (dx, dy) = (w[0].0.abs_diff(w[1].0), w[0].1.abs_diff(w[1].1));
            assert!(dx <= 1 && dy <= 1 && dx + dy > 0);
        }
        // Reuse: a second search on another grid size resizes the buffers.
        let big = Grid::new(30, 2);
        assert!((a.search(&big, (0, 0), (29, 1)).expect("path") - (28.0 + SQRT2)).abs() < 1e-12);
    }

    #[test]
    fn blocked_ends_have_no_path() {
        let g = grid(&["@.", ".."]);
        assert_eq!(AStar::new().search(&g, (0, 0), (1, 1)), None);
        assert_eq!(AStar::new().search(&g, (1, 1), (5, 5)), None);
    }

    /// The cost of a cell path, checking each move is legal (adjacent, free, no corner cut).
    fn path_cost(g: &Grid, path: &[(usize, usize)]) -> f64 {
        let mut cost = 0.0;
        for w in path.windows(2) {
            let ((ax, ay), (bx, by)) = (w[0], w[1]);
            assert!(g.is_free(bx, by), "path enters blocked cell {bx},{by}");
            let (dx, dy) = (ax.abs_diff(bx), ay.abs_diff(by));
            assert!(dx <= 1 && dy <= 1 && dx + dy > 0, "not a move: {:?}", w);
            if dx + dy == 2 {
                assert!(
                    g.is_free(bx, ay) && g.is_free(ax, by),
                    "corner cut at {:?}",
                    w
                );
                cost += SQRT2;
            } else {
                cost += 1.0;
            }
        }
        cost
    }

    #[test]
    fn jump_point_search_matches_plain_astar_on_random_grids() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut jps, mut plain) = (AStar::new(), AStar::new());
        let mut solved = 0;
        for case in 0..400 {
            let (w, h) = (rng.random_range(1..40), rng.random_range(1..30));
            let density = rng.random_range(0.0..0.45);
            let mut g = Grid::new(w, h);
            for y in 0..h {
                for x in 0..w {
                    g.set_blocked(x, y, rng.random_bool(density));
                }
            }
            let s = (rng.random_range(0..w), rng.random_range(0..h));
            let t = (rng.random_range(0..w), rng.random_range(0..h));
            let a = jps.search(&g, s, t);
            let b = plain.search_plain(&g, s, t);
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() < 1e-9, "case {case}: jps {a} plain {b}");
                    let p = jps.path(&g, t);
                    assert_eq!((p.first(), p.last()), (Some(&s), Some(&t)), "case {case}");
                    assert!(
                        (path_cost(&g, &p) - a).abs() < 1e-9,
                        "case {case}: path cost"
                    );
                    let q = plain.path(&g, t);
                    assert!(
                        (path_cost(&g, &q) - b).abs() < 1e-9,
                        "case {case}: plain path"
                    );
                    solved += 1;
                }
                (None, None) => {}
                other => panic!("case {case}: jps and plain disagree on solvability: {other:?}"),
            }
        }
        assert!(
            solved > 150,
            "too few solvable cases ({solved}) to mean anything"
        );
    }

    #[test]
    fn rasterize_inflates_by_the_radius() {
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(10.0, 10.0),
        };
        let disc = Geom::new(&crate::geometry::Shape::Circle {
            center: DVec2::new(5.0, 5.0),
            radius: 1.0,
        })
        .expect("shape");
        let wg = WorldGrid::rasterize(&bounds, &[disc], 0.5, 0.0, 0.25);
        assert_eq!((wg.grid.width(), wg.grid.height()), (40, 40));
        for y in 0..40 {
            for x in 0..40 {
                let c = wg.center(x, y);
                let inside = (c - DVec2::new(5.0, 5.0)).length() < 1.5
                    || c.x < 0.5
                    || c.y < 0.5
                    || c.x > 9.5
                    || c.y > 9.5;
                assert_eq!(!wg.grid.is_free(x, y), inside, "cell {x},{y} at {c}");
            }
        }
        assert_eq!(wg.cell_of(DVec2::new(0.1, 9.99)), Some((0, 39)));
        assert_eq!(wg.cell_of(DVec2::new(-0.1, 1.0)), None);
    }
}
