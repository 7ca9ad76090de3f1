//! Occupancy grids and an exact 8-connected A* on them.
//!
//! Moves are 8-connected with octile costs (straight 1, diagonal `sqrt 2`) and **no corner
//! cutting**: a diagonal step needs both orthogonal neighbours free, the MovingAI rule. The
//! search keeps flat arrays sized once per grid and reused across searches (a generation
//! counter instead of clearing; a one-byte state per cell apart from the rest, since most
//! cells a search meets are already open or closed), and a blocked border around the grid so
//! that neighbour tests need no bounds checks. Plain A* ([`AStar::search_plain`], the
//! reference) uses a 4-ary heap of packed keys; jump point search ([`AStar::search`]) a
//! monotone radix heap (the `radix-heap` crate) on `f` as fixed point, and, on a grid with
//! [`Grid::precompute_jumps`], table look-ups instead of scans for straight jumps and for the
//! diagonal cells worth a look; on a grid with [`Grid::precompute_landmarks`], the larger of
//! the octile distance and a differential heuristic from 64 landmarks (a fifth of the
//! expansions on `random512-10-0`, a tenth on `8room_000`), looked up only for the cells taken
//! from the open list, not for every cell opened.

use std::cmp::Reverse;

use glam::DVec2;
use radix_heap::RadixHeapMap;

use crate::world::{Bounds, Geom};
use crate::world::{GridMap, SCEN_TOLERANCE, ScenProblem};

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
    /// The same cells as bits, one line of `row_words` words per padded row ...
    rows: Vec<u64>,
    row_words: usize,
    /// ... and per padded column (`col_words` words each), for scans 64 cells at a time.
    cols: Vec<u64>,
    col_words: usize,
    /// Precomputed straight jumps (JPS+), when [`Grid::precompute_jumps`] made them; any change
    /// of a cell drops them.
    jumps: Option<Box<JumpTable>>,
    /// Differential heuristics, when [`Grid::precompute_landmarks`] made them; any change of a
    /// cell drops them.
    landmarks: Option<Box<Landmarks>>,
}

/// How many landmarks [`Grid::precompute_landmarks`] places: 64 distances of 16 bits a cell,
/// two cache lines (128 bytes a cell: 34 MB for a 512 x 512 map, about 2 s of preprocessing
/// there). Chosen on generated random maps (densities 0.1 to 0.3, seeds 1 to 9), not the
/// bench's: with 32-bit distances, against 8, 32 expanded a third to a half fewer cells and
/// searched 1.2 to 1.8 times as fast (64 then expanded fewer still, but more slowly: four
/// cache lines a row); with 16-bit distances 64 landmarks search 1.1 to 1.25 times as fast as
/// 32 and 128 a little faster again, at twice the memory and preprocessing.
pub const LANDMARKS: usize = 64;

/// Distances from [`LANDMARKS`] landmark cells to every padded cell, in fixed point
/// (`2^unit_log2` cells a unit, rounded to the nearest), `u16::MAX` where a cell cannot be
/// reached from the landmark. For any two cells `n` and `t`, `|d(L, n) - d(L, t)| <= d(n, t)`
/// (the triangle inequality): a heuristic that is admissible and consistent (rounded, and less
/// one unit, admissible but not quite consistent: see `differential_units`), and on a map
/// with obstacles far more often exact than the octile distance (Goldenberg et al., "The compressed
/// differential heuristic"; Sturtevant et al., "Memory-based heuristics for explicit state
/// spaces").
#[derive(Debug, Clone, PartialEq, Eq)]
struct Landmarks {
    /// By tile ([`TILE_W`] x [`TILE_H`] padded cells, 16 KB: the cells a search opens from one
    /// cell share a few memory pages), then by cell within the tile.
    dist: Vec<Row>,
    /// Tiles per row of tiles.
    tiles_x: usize,
    /// One unit of a distance, in cells, `2^unit_log2`: the least power of two that fits twice
    /// the farthest distance from the first Dijkstra's source in a `u16`.
    unit_log2: i32,
    /// The landmark cells (padded indices), in the order they were placed.
    cells: Vec<usize>,
}

/// One cell's landmark distances, on cache lines of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(align(64))]
struct Row([u16; LANDMARKS]);

/// Tile width and height of the [`Landmarks`] layout.
const TILE_W: usize = 8;
const TILE_H: usize = 16;

impl Landmarks {
    #[inline(always)]
    fn slot(tiles_x: usize, x: usize, y: usize) -> usize {
        ((y / TILE_H) * tiles_x + x / TILE_W) * (TILE_W * TILE_H)
            + (y % TILE_H) * TILE_W
            + x % TILE_W
    }

    #[inline(always)]
    fn row(&self, stride: usize, c: usize) -> &[u16; LANDMARKS] {
        self.row_at(c % stride, c / stride)
    }

    /// The row of padded cell `(x, y)`: by its coordinates, with no division.
    #[inline(always)]
    fn row_at(&self, x: usize, y: usize) -> &[u16; LANDMARKS] {
        &self.dist[Landmarks::slot(self.tiles_x, x, y)].0
    }
}

/// Precomputed jumps (JPS+) from every padded cell, by direction code (see [`DIRECTIONS`]):
/// each entry a distance in cells, with [`JUMP`] set when a jump point is there, or [`FAR`]:
/// nothing within [`FAR_STEP`] cells, look again from the cell that far on.
///
/// - Straight (codes 0-3): the distance to the stop of a straight scan, a jump point (a free
///   cell with a forced neighbour) or, without the flag, the blocked cell that ends the line.
/// - Diagonal (codes 4-7): the number of diagonal steps to the first cell from which a
///   straight scan along either component of the diagonal finds a jump point, or, without the
///   flag, the number of diagonal steps that can be taken at all (0: none).
#[derive(Debug, Clone, PartialEq, Eq)]
struct JumpTable {
    /// Per padded cell, all eight together (8 bytes: eight cells a cache line, the table of a
    /// 512 x 512 map in 2 MB).
    stops: Vec<[u8; 8]>,
}

/// The flag of a [`JumpTable`] entry that ends at a jump point.
const JUMP: u8 = 1 << 7;
/// The entry for "nothing within [`FAR_STEP`] cells".
const FAR: u8 = 0x7f;
/// How far a [`FAR`] entry sends the look-up on: the cells up to there are free, and none of
/// them is the stop.
const FAR_STEP: usize = 126;

impl Grid {
    /// A grid with every cell free.
    pub fn new(width: usize, height: usize) -> Grid {
        let stride = width + 2;
        let row_words = stride.div_ceil(64);
        let col_words = (height + 2).div_ceil(64);
        let mut g = Grid {
            width,
            height,
            stride,
            blocked: vec![false; stride * (height + 2)],
            rows: vec![0; row_words * (height + 2)],
            row_words,
            cols: vec![0; col_words * stride],
            col_words,
            jumps: None,
            landmarks: None,
        };
        for x in 0..stride {
            g.mark(x, 0, true);
            g.mark(x, height + 1, true);
        }
        for y in 0..height + 2 {
            g.mark(0, y, true);
            g.mark(width + 1, y, true);
        }
        g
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

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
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
            self.mark(x + 1, y + 1, blocked);
        }
    }

    /// Precomputes every straight and diagonal jump (JPS+ style): [`AStar::search`] then
    /// looks jumps up instead of scanning for them, and walks a diagonal only where something
    /// is to be found. Worth it for a grid searched many times (a MovingAI map and its
    /// problems); any later change of a cell drops the table. Costs 8 bytes a cell.
    pub fn precompute_jumps(&mut self) {
        let h = self.height + 2;
        let n = self.blocked.len();
        let mut stops = vec![[0u8; 8]; n];
        for py in 1..h - 1 {
            for px in 1..self.stride - 1 {
                let i = py * self.stride + px;
                if self.blocked[i] {
                    continue;
                }
                for (d, stop) in stops[i].iter_mut().take(4).enumerate() {
                    let (dx, dy) = DIRECTIONS[d];
                    let (q, forced) = if dx != 0 {
                        scan(self.row(py), self.row(py - 1), self.row(py + 1), px, dx > 0)
                    } else {
                        scan(self.col(px), self.col(px - 1), self.col(px + 1), py, dy > 0)
                    };
                    let along = if dx != 0 { px } else { py };
                    let dist = q.abs_diff(along);
                    *stop = if dist > FAR_STEP {
                        FAR
                    } else {
                        dist as u8 | if forced { JUMP } else { 0 }
                    };
                }
            }
        }
        // Diagonals, each from the far end back, so that the next cell's entry is known.
        let s = self.stride as isize;
        for d in 4..8 {
            let (dx, dy) = DIRECTIONS[d];
            let (hd, vd) = (
                direction_code(dx, 0) as usize,
                direction_code(0, dy) as usize,
            );
            for ry in 1..h - 1 {
                let py = if dy > 0 { h - 1 - ry } else { ry };
                for rx in 1..self.stride - 1 {
                    let px = if dx > 0 { self.stride - 1 - rx } else { rx };
                    let i = (py * self.stride + px) as isize;
                    let free = |j: isize| !self.blocked[j as usize];
                    if !free(i) {
                        continue;
                    }
                    let next = i + dx + dy * s;
                    stops[i as usize][d] = if !(free(i + dx) && free(i + dy * s) && free(next)) {
                        0
                    } else {
                        let e = stops[next as usize];
                        if (e[hd] | e[vd]) & JUMP != 0 {
                            1 | JUMP
                        } else if e[d] == FAR || usize::from(e[d] & !JUMP) + 1 > FAR_STEP {
                            FAR
                        } else {
                            e[d] + 1
                        }
                    };
                }
            }
        }
        self.jumps = Some(Box::new(JumpTable { stops }));
    }

    /// Places `LANDMARKS` landmarks, each the free cell farthest from those placed before
    /// (the first the farthest from the free cell nearest the grid's centre), and stores the
    /// distance from each to every cell (rounded to 16-bit fixed point): [`AStar::search`] then
    /// takes the larger of the octile distance and the differential heuristic `max_L |d(L, n) -
    /// d(L, goal)|`, and says at once that a goal has no path when one end is reached from a
    /// landmark and the other is not. Costs `LANDMARKS + 1` Dijkstra searches and 128 bytes a cell; worth it for a grid
    /// searched many times (a MovingAI map and its problems).
    pub fn precompute_landmarks(&mut self) {
        self.landmarks_in_units(i32::MIN, LANDMARKS);
    }

    /// [`Grid::precompute_landmarks`] with a unit of at least `2^least_log2` cells (the tests
    /// coarsen it, so that the heuristic's lack of consistency shows) and `count` landmarks
    /// placed (at most [`LANDMARKS`]; the rest of each row repeats the first's distance,
    /// which changes no maximum: the tests place fewer, to run faster).
    fn landmarks_in_units(&mut self, least_log2: i32, count: usize) {
        let count = count.clamp(1, LANDMARKS);
        let n = self.blocked.len();
        let tiles_x = self.stride.div_ceil(TILE_W);
        let tiles_y = (self.height + 2).div_ceil(TILE_H);
        let (cx, cy) = (self.stride / 2, (self.height + 2) / 2);
        let Some(first) = (0..n)
            .filter(|&i| !self.blocked[i])
            .min_by_key(|&i| (i % self.stride).abs_diff(cx) + (i / self.stride).abs_diff(cy))
        else {
            return;
        };
        let mut from_set = vec![f64::INFINITY; n];
        let mut d = vec![f64::INFINITY; n];
        self.dijkstra(first, &mut d);
        // No distance from a landmark exceeds twice the farthest from `first` (through it):
        // the unit is the least power of two that fits that in a `u16` (`u16::MAX` stands for
        // "not reached"): 1/32 of a cell on a 512 x 512 map.
        let far = d
            .iter()
            .filter(|v| v.is_finite())
            .fold(1.0f64, |a, &b| a.max(b));
        let unit_log2 =
            ((2.0 * far / f64::from(u16::MAX - 1)).log2().ceil() as i32).max(least_log2);
        let unit = 2f64.powi(unit_log2);
        let mut dist = vec![Row([u16::MAX; LANDMARKS]); tiles_x * tiles_y * TILE_W * TILE_H];
        let mut cells = Vec::with_capacity(LANDMARKS);
        for k in 0..count {
            let source = if k == 0 { &d } else { &from_set };
            // The farthest reachable cell (the first of equals, for determinism).
            let mut best = (first, -1.0);
            for (i, &v) in source.iter().enumerate() {
                if v.is_finite() && v > best.1 {
                    best = (i, v);
                }
            }
            let l = best.0;
            cells.push(l);
            self.dijkstra(l, &mut d);
            for (i, (f, &v)) in from_set.iter_mut().zip(&d).enumerate() {
                if v.is_finite() {
                    let slot = Landmarks::slot(tiles_x, i % self.stride, i / self.stride);
                    let v16 = (v / unit).round() as u16;
                    if k == 0 {
                        dist[slot].0 = [v16; LANDMARKS];
                    } else {
                        dist[slot].0[k] = v16;
                    }
                    *f = if k == 0 { v } else { f.min(v) };
                }
            }
        }
        self.landmarks = Some(Box::new(Landmarks {
            dist,
            tiles_x,
            unit_log2,
            cells,
        }));
    }

    /// Dijkstra from padded cell `source` over the 8-connected moves without corner cutting:
    /// the cost to every padded cell in `out` (infinite where unreachable).
    fn dijkstra(&self, source: usize, out: &mut [f64]) {
        out.fill(f64::INFINITY);
        let s = self.stride as isize;
        let bl = &self.blocked;
        let mut heap = OpenList::default();
        out[source] = 0.0;
        heap.push(0.0, 0.0, source as u32);
        let mut done = vec![false; out.len()];
        while let Some(c) = heap.pop() {
            let c = c as usize;
            if done[c] {
                continue;
            }
            done[c] = true;
            let gc = out[c];
            let ci = c as isize;
            let mut relax = |n: isize, w: f64| {
                let n = n as usize;
                if !done[n] && gc + w < out[n] {
                    out[n] = gc + w;
                    heap.push(gc + w, gc + w, n as u32);
                }
            };
            for d in [1, -1, s, -s] {
                if !bl[(ci + d) as usize] {
                    relax(ci + d, 1.0);
                }
            }
            for (dx, dy) in [(1, s), (1, -s), (-1, s), (-1, -s)] {
                if !bl[(ci + dx) as usize]
                    && !bl[(ci + dy) as usize]
                    && !bl[(ci + dx + dy) as usize]
                {
                    relax(ci + dx + dy, SQRT2);
                }
            }
        }
    }

    /// Sets padded cell `(px, py)` in all three layouts.
    fn mark(&mut self, px: usize, py: usize, blocked: bool) {
        self.jumps = None;
        self.landmarks = None;
        self.blocked[py * self.stride + px] = blocked;
        let (rw, rb) = (py * self.row_words + px / 64, px % 64);
        let (cw, cb) = (px * self.col_words + py / 64, py % 64);
        if blocked {
            self.rows[rw] |= 1 << rb;
            self.cols[cw] |= 1 << cb;
        } else {
            self.rows[rw] &= !(1 << rb);
            self.cols[cw] &= !(1 << cb);
        }
    }

    fn row(&self, py: usize) -> &[u64] {
        &self.rows[py * self.row_words..(py + 1) * self.row_words]
    }

    fn col(&self, px: usize) -> &[u64] {
        &self.cols[px * self.col_words..(px + 1) * self.col_words]
    }
}

/// The octile distance, the exact cost between two cells on an empty grid.
pub fn octile(a: (usize, usize), b: (usize, usize)) -> f64 {
    let dx = a.0.abs_diff(b.0) as f64;
    let dy = a.1.abs_diff(b.1) as f64;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + SQRT2 * lo
}

/// A 4-ary min-heap of packed keys: `f` (its bits: non-negative floats order as integers),
/// then the complement of `g`'s upper bits (deeper first among equal `f`), then the cell.
#[derive(Debug, Default, Clone)]
struct OpenList {
    keys: Vec<u128>,
}

impl OpenList {
    fn clear(&mut self) {
        self.keys.clear();
    }

    fn push(&mut self, f: f64, g: f64, cell: u32) {
        let key = (u128::from(f.to_bits()) << 64)
            | (u128::from(!((g.to_bits() >> 32) as u32)) << 32)
            | u128::from(cell);
        let keys = &mut self.keys;
        keys.push(key);
        let mut i = keys.len() - 1;
        while i > 0 {
            let parent = (i - 1) / 4;
            if keys[parent] <= key {
                break;
            }
            keys[i] = keys[parent];
            i = parent;
        }
        keys[i] = key;
    }

    fn pop(&mut self) -> Option<u32> {
        let keys = &mut self.keys;
        let top = *keys.first()?;
        let last = keys.pop()?;
        let n = keys.len();
        if n > 0 {
            let mut i = 0;
            loop {
                let first = 4 * i + 1;
                if first >= n {
                    break;
                }
                let mut m = first;
                for c in first + 1..(first + 4).min(n) {
                    if keys[c] < keys[m] {
                        m = c;
                    }
                }
                if keys[m] >= last {
                    break;
                }
                keys[i] = keys[m];
                i = m;
            }
            keys[i] = last;
        }
        Some(top as u32)
    }
}

/// What the search knows of an open or closed cell beyond its [`AStar::state`], together:
/// opening a cell writes one place.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// In jump point search, the cost so far exactly, as counts of straight and diagonal moves
    /// (the cost `a + b sqrt 2`); see [`AStar::search`].
    moves: [u32; 2],
    link: Link,
    /// The direction code a cell was reached in (jump point search).
    dir: u8,
    /// On a grid with landmarks, the cell's differential heuristic in the landmarks' units,
    /// or [`LAZY`] until the cell is first taken from the open list (jump point search).
    dh: u32,
}

/// The flag of an open-list entry whose `f` was below the `f` being expanded or the heap's
/// floor when it was opened (possible only with the landmarks' heuristic).
const BELOW: u32 = 1 << 31;

/// How far apart two sums of moves that are equal may come out (cells).
const TIE: f64 = 1e-9;

/// [`Node::dh`] not yet looked up: most cells a search opens on a grid with landmarks are
/// never expanded, and their landmark rows (a cache miss each) are not read.
const LAZY: u32 = u32::MAX;

const UNSEEN: Node = Node {
    moves: [0; 2],
    link: Link {
        parent: u32::MAX,
        via: u32::MAX,
    },
    dir: NO_DIRECTION,
    dh: LAZY,
};

/// How a cell was reached, read only when the path is walked back.
#[derive(Debug, Clone, Copy)]
struct Link {
    parent: u32,
    /// The diagonal cell a jump point was reached through (`u32::MAX`: straight from its
    /// parent).
    via: u32,
}

/// A reusable A* search: buffers are sized on first use for a grid and kept.
#[derive(Debug, Default, Clone)]
pub struct AStar {
    /// Per cell, what the search knows of an open or closed one ...
    nodes: Vec<Node>,
    /// ... and, in plain A*, the cost so far (valid while open or closed).
    g: Vec<f64>,
    /// Per cell, one byte: `generation` when the cell is open, `generation + 1` when closed,
    /// anything else unseen. Most cells a search meets are already open or closed (three in
    /// four on `random512-10-0`): this is all it reads of them, and it is small enough (a
    /// quarter of a megabyte on a 512 x 512 map) to stay in the core's cache.
    state: Vec<u8>,
    generation: u8,
    /// The open list of plain A*: least `f` first, then greatest `g` (deepest first among
    /// ties).
    heap: OpenList,
    /// The open list of jump point search: a monotone (radix) heap on `f` as fixed point,
    /// least first, last in first out among ties. No key pushed is below the last one taken:
    /// a cell opened at the `f` being expanded goes on `level` instead, and one below the
    /// heap's floor (the landmarks' heuristic is not quite consistent) is pushed at the floor
    /// and marked [`BELOW`].
    radix: RadixHeapMap<Reverse<u64>, u32>,
    /// Cells opened at the `f` of the cell being expanded: expanded next, before the heap,
    /// last in first out (deepest first), without a heap operation.
    level: Vec<u32>,
    /// The goal's landmark distances, in a search on a grid with landmarks.
    goal_landmarks: Option<[u16; LANDMARKS]>,
    /// The last key taken from `radix`: none pushed may be lower.
    floor: u64,
    /// The goal of the search under way, padded.
    goal: (isize, isize),
    /// Entries marked [`BELOW`] on the level stack and the heap.
    below: usize,
    /// Entries marked [`BELOW`] taken in the last search (read by the tests).
    below_taken: usize,
    /// Closed cells opened again in the last search (read by the tests).
    reopened: usize,
    /// The landmark distances' unit (cells), in a search on a grid with landmarks.
    unit: f64,
    /// Cells expanded by the last search.
    pub expanded: usize,
}

impl AStar {
    /// A search with no buffers yet (they are sized on the first search and reused).
    pub fn new() -> AStar {
        AStar::default()
    }

    /// Starts a search: `false` when either end is blocked or outside the grid; otherwise the
    /// buffers are sized for the grid (once) and a new generation begins.
    fn begin(&mut self, grid: &Grid, start: (usize, usize), goal: (usize, usize)) -> bool {
        if !grid.is_free(start.0, start.1) || !grid.is_free(goal.0, goal.1) {
            return false;
        }
        assert!(
            grid.blocked.len() < BELOW as usize,
            "grids of more than 2 billion cells are not supported"
        );
        let n = grid.blocked.len();
        if self.nodes.len() != n {
            self.nodes = vec![UNSEEN; n];
            self.g = vec![0.0; n];
            self.state = vec![0; n];
            self.generation = 0;
        }
        if self.generation >= u8::MAX - 2 {
            self.state.fill(0);
            self.generation = 0;
        }
        self.generation += 2;
        self.heap.clear();
        self.radix.clear();
        self.level.clear();
        self.expanded = 0;
        true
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
        self.plain_with(grid, start, goal, |_| 1.0)
    }

    /// The cost of a least-cost path from `start` to `goal` where a move into cell `(x, y)`
    /// costs its length times `weight(x, y)` (at least 1, so that the octile heuristic stays
    /// consistent and the search exact for these costs), or `None` when there is none. A
    /// costmap's planner: see [`crate::global::Costmap::weight`].
    pub fn search_weighted(
        &mut self,
        grid: &Grid,
        start: (usize, usize),
        goal: (usize, usize),
        weight: impl Fn(usize, usize) -> f64,
    ) -> Option<f64> {
        let stride = grid.stride;
        self.plain_with(grid, start, goal, |i| {
            weight(i % stride - 1, i / stride - 1).max(1.0)
        })
    }

    /// Plain A* with a move into padded cell `i` costing its length times `weight(i)`.
    #[inline(always)]
    fn plain_with(
        &mut self,
        grid: &Grid,
        start: (usize, usize),
        goal: (usize, usize),
        weight: impl Fn(usize) -> f64,
    ) -> Option<f64> {
        if !self.begin(grid, start, goal) {
            return None;
        }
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
        self.nodes[s].link.parent = u32::MAX;
        self.state[s] = open;
        self.heap.push(h(s), 0.0, s as u32);
        let straight = [1isize, -1, stride, -stride];
        let diagonal = [(1isize, stride), (1, -stride), (-1, stride), (-1, -stride)];
        let blocked = &grid.blocked;
        while let Some(c) = self.heap.pop() {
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
                let gn = gc + cost * weight(n);
                if st != open || gn < this.g[n] {
                    this.g[n] = gn;
                    this.nodes[n].link = Link {
                        parent: c as u32,
                        via: u32::MAX,
                    };
                    this.state[n] = open;
                    this.heap.push(gn + h(n), gn, n as u32);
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
        if !self.begin(grid, start, goal) {
            return None;
        }
        let closed = self.generation + 1;
        let stride = grid.stride;
        let s = grid.index(start.0, start.1);
        let t = grid.index(goal.0, goal.1);
        let (gx, gy) = (goal.0 as isize + 1, goal.1 as isize + 1);
        self.goal = (gx, gy);
        self.below = 0;
        self.below_taken = 0;
        self.reopened = 0;
        // The octile heuristic as move counts: (straight, diagonal).
        let h = |x: isize, y: isize| octile_moves(x, y, (gx, gy));
        self.state[s] = self.generation;
        self.nodes[s] = UNSEEN;
        let hs = h(start.0 as isize + 1, start.1 as isize + 1);
        self.goal_landmarks = None;
        self.floor = 0;
        if let Some(lm) = &grid.landmarks {
            let (ls, lt) = (lm.row(stride, s), lm.row(stride, t));
            // Reached from a landmark, the one end, and not the other: different components.
            if ls
                .iter()
                .zip(lt)
                .any(|(a, b)| (*a == u16::MAX) != (*b == u16::MAX))
            {
                return None;
            }
            self.goal_landmarks = Some(*lt);
            self.unit = 2f64.powi(lm.unit_log2);
        }
        self.radix.push(Reverse(fixed(cost(hs))), s as u32);
        let lazy = self.goal_landmarks.is_some();
        let mut level_f = f64::INFINITY;
        let mut dirs = [0u8; 8];
        loop {
            // Cells opened at the current f first (they are the least there is), then the heap.
            let (c, key) = match self.level.pop() {
                Some(c) => (c, None),
                None => match self.radix.pop() {
                    Some((Reverse(key), c)) => {
                        self.floor = key;
                        (c, Some(key))
                    }
                    None => return None,
                },
            };
            if c & BELOW != 0 {
                self.below -= 1;
                self.below_taken += 1;
            }
            let c = (c & !BELOW) as usize;
            if self.state[c] == closed {
                continue;
            }
            if lazy {
                // Opened with the octile distance alone: the landmarks' heuristic is looked up
                // now, and a cell it puts above the level taken goes back on the heap. Once
                // looked up it is kept, and an entry below the cell's `f` is an earlier one.
                let node = &mut self.nodes[c];
                let (x, y) = (c % stride, c / stride);
                let (g, fo) = (
                    cost(node.moves),
                    cost(add(node.moves, h(x as isize, y as isize))),
                );
                let known = node.dh != LAZY;
                if !known {
                    node.dh = differential_units(grid, self.goal_landmarks.as_ref(), x, y);
                }
                let f = fo.max(g + f64::from(node.dh) * self.unit);
                let above = match key {
                    Some(k) => fixed(f) > k,
                    None => f > level_f,
                };
                if above {
                    // A heap entry below a looked-up `f` is an earlier one (the cell has
                    // another at its `f`); any other goes back on the heap.
                    if key.is_none() || !known {
                        self.radix.push(Reverse(fixed(f).max(self.floor)), c as u32);
                    }
                    continue;
                }
            }
            if c == t && self.below > 0 {
                // Entries whose `f` is below where they wait (see `open`) may lead to the goal
                // at a lower cost: the goal waits until they are taken. Those on the heap are at
                // its floor (their key was raised to it), so they go before the goal does.
                let g = cost(self.nodes[c].moves);
                self.radix
                    .push(Reverse(fixed(g).max(self.floor + 1)), c as u32);
                continue;
            }
            self.state[c] = closed;
            self.expanded += 1;
            if c == t {
                return Some(cost(self.nodes[c].moves));
            }
            // The cell's jumps, loaded while its node is: the two are independent.
            let jumps = grid.jumps.as_ref().map(|table| table.stops[c]);
            let nd = pruned_directions(grid, c, self.nodes[c].dir, &mut dirs);
            let gc = self.nodes[c].moves;
            let (cx, cy) = ((c % stride) as isize, (c / stride) as isize);
            let dh = self.nodes[c].dh;
            let fc = if dh == LAZY {
                cost(add(gc, h(cx, cy)))
            } else {
                cost(add(gc, h(cx, cy))).max(cost(gc) + f64::from(dh) * self.unit)
            };
            level_f = fc;
            let tp = (t % stride, t / stride);
            let tpi = (gx, gy);
            for &d in &dirs[..nd] {
                let (dx, dy) = DIRECTIONS[d as usize];
                if dx == 0 || dy == 0 {
                    let on_line = if dx != 0 {
                        tp.1 as isize == cy
                    } else {
                        tp.0 as isize == cx
                    };
                    if let Some(stop) = jumps.map(|e| e[d as usize])
                        && stop != FAR
                        && !on_line
                    {
                        if stop & JUMP != 0 {
                            let m = (stop & !JUMP) as isize;
                            let j = c as isize + m * (dx + dy * stride as isize);
                            self.open(
                                grid,
                                j as usize,
                                (cx + m * dx, cy + m * dy),
                                add(gc, [m as u32, 0]),
                                fc,
                                c,
                                u32::MAX,
                                d,
                            );
                        }
                        continue;
                    }
                    if let Some((j, steps)) =
                        jump_straight(grid, cx as usize, cy as usize, dx, dy, tp)
                    {
                        let at = (cx + steps as isize * dx, cy + steps as isize * dy);
                        let gj = add(gc, [steps as u32, 0]);
                        self.open(grid, j, at, gj, fc, c, u32::MAX, d);
                    }
                    continue;
                }
                // Diagonally, with intermediate pruning: every straight jump point found from
                // a diagonal cell is opened at once (through that cell), and the diagonal goes
                // on, instead of opening the diagonal cell and expanding it later.
                let st = stride as isize;
                let (h_code, v_code) = (direction_code(dx, 0), direction_code(0, dy));
                if let Some(table) = &grid.jumps {
                    // Only the diagonal cells where the table finds a straight jump point, and
                    // the one whose row or column holds the target, need a look.
                    let (ax, ay) = ((tp.0 as isize - cx) * dx, (tp.1 as isize - cy) * dy);
                    let kt = if ax > 0 && ay > 0 { ax.min(ay) } else { 0 };
                    let step = dx + dy * st;
                    let mut k = 0isize;
                    loop {
                        let e = table.stops[(c as isize + k * step) as usize][d as usize];
                        let far = e == FAR;
                        let reach = k + if far {
                            FAR_STEP
                        } else {
                            usize::from(e & !JUMP)
                        } as isize;
                        let m = if kt > k && kt <= reach { kt } else { reach };
                        if far && m != kt {
                            k = m;
                            continue;
                        }
                        if m == k || (e & JUMP == 0 && m != kt) {
                            break;
                        }
                        k = m;
                        let cc = c as isize + k * step;
                        let (x, y) = (cx + k * dx, cy + k * dy);
                        let gd = add(gc, [0, k as u32]);
                        if cc as usize == t {
                            self.open(grid, t, tpi, gd, fc, c, u32::MAX, d);
                            break;
                        }
                        let e = table.stops[cc as usize];
                        let (sh, sv) = (e[h_code as usize], e[v_code as usize]);
                        if k != kt && sh != FAR && sv != FAR {
                            // The target is on neither line, and both lines are short: the
                            // table's stops are the answer.
                            if sh & JUMP != 0 {
                                let m = (sh & !JUMP) as isize;
                                let (j, at) = (cc + m * dx, (x + m * dx, y));
                                let gj = add(gd, [m as u32, 0]);
                                self.open(grid, j as usize, at, gj, fc, c, cc as u32, h_code);
                            }
                            if sv & JUMP != 0 {
                                let m = (sv & !JUMP) as isize;
                                let (j, at) = (cc + m * dy * st, (x, y + m * dy));
                                let gj = add(gd, [m as u32, 0]);
                                self.open(grid, j as usize, at, gj, fc, c, cc as u32, v_code);
                            }
                            continue;
                        }
                        let lines = [(dx, 0, h_code), (0, dy, v_code)];
                        self.open_beside(grid, cc, (x, y), lines, gd, fc, c, tp);
                    }
                    continue;
                }
                let bl = &grid.blocked;
                let (mut k, mut cc, mut x, mut y) = (0u32, c as isize, cx, cy);
                loop {
                    if bl[(cc + dx) as usize]
                        || bl[(cc + dy * st) as usize]
                        || bl[(cc + dx + dy * st) as usize]
                    {
                        break;
                    }
                    cc += dx + dy * st;
                    x += dx;
                    y += dy;
                    k += 1;
                    let gd = add(gc, [0, k]);
                    if cc as usize == t {
                        self.open(grid, t, tpi, gd, fc, c, u32::MAX, d);
                        break;
                    }
                    let lines = [(dx, 0, h_code), (0, dy, v_code)];
                    self.open_beside(grid, cc, (x, y), lines, gd, fc, c, tp);
                }
            }
        }
    }

    /// Opens the straight jump points found from the diagonal cell `cc` (padded `(x, y)`,
    /// reached from `c` at the move counts `gd`) along each of `lines` (a direction and its
    /// code), through that cell; `tp` is the padded target.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn open_beside(
        &mut self,
        grid: &Grid,
        cc: isize,
        (x, y): (isize, isize),
        lines: [(isize, isize, u8); 2],
        gd: [u32; 2],
        fc: f64,
        c: usize,
        tp: (usize, usize),
    ) {
        for (sx, sy, code) in lines {
            if let Some((j, m)) = jump_straight(grid, x as usize, y as usize, sx, sy, tp) {
                let m = m as isize;
                let at = (x + m * sx, y + m * sy);
                self.open(grid, j, at, add(gd, [m as u32, 0]), fc, c, cc as u32, code);
            }
        }
    }

    /// Opens `j` (padded `(jx, jy)`) at the exact cost `gj` (move counts) from `parent` (through
    /// the diagonal cell `via`, or `u32::MAX`), arriving in direction `dir`, unless it is
    /// open or closed at a cost no higher (a closed cell reached cheaper is opened again). A
    /// cell whose `f` is at most `fc`, the `f` of the cell being expanded, goes on the level
    /// stack instead of the heap: with a consistent heuristic nothing open has a lower `f`, so
    /// it may be expanded next.
    ///
    /// Costs are exact: `a + b sqrt 2` for counts below 2^20 is computed the same way every
    /// time, and two different counts differ by far more than a rounding error (`|p - q sqrt
    /// 2| > 1 / (3 q)`), so comparing the `f64`s orders the costs exactly and equal costs
    /// compare equal, however the moves were summed.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn open(
        &mut self,
        grid: &Grid,
        j: usize,
        (jx, jy): (isize, isize),
        gj: [u32; 2],
        fc: f64,
        parent: usize,
        via: u32,
        dir: u8,
    ) {
        let st = self.state[j];
        let g = cost(gj);
        let open = st == self.generation;
        // A closed cell reached at a lower cost is opened again: the landmarks' heuristic is
        // admissible but not quite consistent (see `differential_units`).
        let seen = open || st == self.generation + 1;
        if seen && g >= cost(self.nodes[j].moves) {
            return;
        }
        self.reopened += usize::from(st == self.generation + 1);
        self.state[j] = self.generation;
        // The landmarks' heuristic of a cell already seen is kept; a new cell's waits until it
        // is taken from the open list (see `search`).
        let dh = if seen { self.nodes[j].dh } else { LAZY };
        if !seen {
            // Its landmark row is read when it is taken from the open list: fetched now, the
            // miss overlaps the rest of the search instead of stalling it then.
            if let Some(lm) = &grid.landmarks {
                prefetch(lm.row_at(jx as usize, jy as usize));
            }
            if let Some(table) = &grid.jumps {
                prefetch_line(table.stops[j..].as_ptr().cast());
            }
        }
        self.nodes[j] = Node {
            moves: gj,
            link: Link {
                parent: parent as u32,
                via,
            },
            dir,
            dh,
        };
        let mut f = cost(add(gj, octile_moves(jx, jy, self.goal)));
        if dh != LAZY {
            f = f.max(g + f64::from(dh) * self.unit);
        }
        // Sums of moves are exact only to about 1e-12, so a cell a hair below `fc` is taken as
        // at it, and no key goes below the last one taken from the heap. A cell truly below
        // either (the landmarks' heuristic is not quite consistent) is marked [`BELOW`] and
        // counted: the goal is not taken while any such entry waits (see `search`).
        let below = f < fc - TIE || fixed(f + TIE) < self.floor;
        let entry = if below {
            self.below += 1;
            j as u32 | BELOW
        } else {
            j as u32
        };
        if f <= fc {
            self.level.push(entry);
        } else {
            self.radix.push(Reverse(fixed(f).max(self.floor)), entry);
        }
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
            let p = self.nodes[i].link.parent;
            if p == u32::MAX {
                break;
            }
            // Jump point search links jump points (through a diagonal cell, with intermediate
            // pruning): fill in the straight and diagonal runs.
            let mut from = grid.coords(i);
            let via = self.nodes[i].link.via;
            let stops = if via == u32::MAX {
                [grid.coords(p as usize), grid.coords(p as usize)]
            } else {
                [grid.coords(via as usize), grid.coords(p as usize)]
            };
            for b in stops {
                let (sx, sy) = (b.0.cmp(&from.0) as isize, b.1.cmp(&from.1) as isize);
                while from != b {
                    from = (
                        (from.0 as isize + sx) as usize,
                        (from.1 as isize + sy) as usize,
                    );
                    out.push(from);
                }
            }
            i = p as usize;
        }
        out.reverse();
        out
    }
}

/// A cost as fixed point, `2^-24` a unit, rounded down: distinct costs of fewer than 2^20
/// moves differ by more than `1 / (3 * 2^20)`, several units, so the order of costs is kept
/// and equal costs stay equal.
fn fixed(c: f64) -> u64 {
    (c * (1u64 << 24) as f64) as u64
}

/// The differential heuristic of padded cell `(x, y)` towards the goal whose landmark
/// distances are `goal`, in the landmarks' units: the largest `|d(L, c) - d(L, goal)|` over
/// the landmarks, less one unit (0 without them). Each stored distance is rounded to the
/// nearest unit, so a difference of two is at most one unit above the exact one: less one, it
/// never overestimates (admissible), but from cell to cell it may fall by up to two units more
/// than the move between them costs (not quite consistent). The search opens a closed cell
/// again when it finds it cheaper, and takes the goal only when nothing is left below it, so
/// its costs stay exact.
#[inline(always)]
fn differential_units(grid: &Grid, goal: Option<&[u16; LANDMARKS]>, x: usize, y: usize) -> u32 {
    let (Some(goal), Some(lm)) = (goal, &grid.landmarks) else {
        return 0;
    };
    let row = lm.row_at(x, y);
    let mut best = 0u16;
    for k in 0..LANDMARKS {
        best = best.max(row[k].abs_diff(goal[k]));
    }
    u32::from(best.saturating_sub(1))
}

/// Asks the processor to bring `row` (two cache lines) into its caches, without waiting.
#[inline(always)]
fn prefetch(row: &[u16; LANDMARKS]) {
    let p = row.as_ptr().cast::<u8>();
    prefetch_line(p);
    prefetch_line(p.wrapping_add(64));
}

/// Asks the processor to bring the cache line holding `p` into its caches, without waiting
/// (nothing elsewhere than on x86_64).
#[inline(always)]
#[allow(unsafe_code)]
fn prefetch_line(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // SAFETY: a prefetch is a hint that reads nothing the program sees and never faults,
        // whatever the address; SSE, which it needs, is part of every x86_64 processor.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p.cast::<i8>()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// The octile distance from padded `(x, y)` to `goal` as move counts: (straight, diagonal).
fn octile_moves(x: isize, y: isize, goal: (isize, isize)) -> [u32; 2] {
    let dx = (x - goal.0).unsigned_abs() as u32;
    let dy = (y - goal.1).unsigned_abs() as u32;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    [hi - lo, lo]
}

/// The cost of `[a, b]` straight and diagonal moves, `a + b sqrt 2`.
fn cost(m: [u32; 2]) -> f64 {
    f64::from(m[0]) + f64::from(m[1]) * SQRT2
}

fn add(a: [u32; 2], b: [u32; 2]) -> [u32; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

/// The eight moves `(dx, dy)`, by direction code; straight ones first.
pub(crate) const DIRECTIONS: [(isize, isize); 8] = [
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

/// A straight jump from padded cell `(x, y)` to the next jump point (the target, or a cell
/// with a forced neighbour), or `None` when a blocked cell comes first: scans the row (or column) 64
/// cells at a time for the first cell that is blocked or has a forced neighbour (a free side
/// cell whose predecessor along the move is blocked). `t` is the padded target.
#[inline(always)]
fn jump_straight(
    grid: &Grid,
    x: usize,
    y: usize,
    dx: isize,
    dy: isize,
    t: (usize, usize),
) -> Option<(usize, usize)> {
    let (pos, forward, on_line, t_pos) = if dx != 0 {
        (x, dx > 0, t.1 == y, t.0)
    } else {
        (y, dy > 0, t.0 == x, t.1)
    };
    let (q, forced) = match &grid.jumps {
        Some(table) => {
            let d = match (dx, dy) {
                (1, _) => 0,
                (-1, _) => 1,
                (_, 1) => 2,
                _ => 3,
            };
            let mut q = pos;
            loop {
                let at = if dx != 0 {
                    y * grid.stride + q
                } else {
                    q * grid.stride + x
                };
                let stop = table.stops[at][d];
                let dist = if stop == FAR {
                    FAR_STEP
                } else {
                    usize::from(stop & !JUMP)
                };
                q = if forward { q + dist } else { q - dist };
                if stop != FAR {
                    break (q, stop & JUMP != 0);
                }
            }
        }
        None if dx != 0 => scan(grid.row(y), grid.row(y - 1), grid.row(y + 1), x, forward),
        None => scan(grid.col(x), grid.col(x - 1), grid.col(x + 1), y, forward),
    };
    let index = |p: usize| {
        if dx != 0 {
            y * grid.stride + p
        } else {
            p * grid.stride + x
        }
    };
    // The target, if it lies on the line before the stop, is reached first.
    if on_line
        && ((forward && t_pos > pos && t_pos <= q) || (!forward && t_pos < pos && t_pos >= q))
    {
        return Some((index(t_pos), t_pos.abs_diff(pos)));
    }
    forced.then(|| (index(q), q.abs_diff(pos)))
}

/// Along `line` from `pos` (exclusive), forward or backward: the first position that is
/// blocked (`false`) or free with a forced neighbour in `a` or `b` (`true`). The blocked
/// border guarantees a stop.
fn scan(line: &[u64], a: &[u64], b: &[u64], pos: usize, forward: bool) -> (usize, bool) {
    let n = line.len();
    let word = |v: &[u64], w: usize| v.get(w).copied().unwrap_or(0);
    if forward {
        let mut w = (pos + 1) / 64;
        let mut mask = !0u64 << ((pos + 1) % 64);
        while w < n {
            // Bit q of `prev`: the side cell at q - 1.
            let a_prev = (word(a, w) << 1) | if w > 0 { word(a, w - 1) >> 63 } else { 0 };
            let b_prev = (word(b, w) << 1) | if w > 0 { word(b, w - 1) >> 63 } else { 0 };
            let forced = (!word(a, w) & a_prev) | (!word(b, w) & b_prev);
            let blocked = line[w];
            let stop = (blocked | forced) & mask;
            if stop != 0 {
                let bit = stop.trailing_zeros() as usize;
                return (w * 64 + bit, blocked & (1 << bit) == 0);
            }
            w += 1;
            mask = !0;
        }
    } else {
        let start = pos - 1;
        let mut w = start / 64;
        let mut mask = if start % 64 == 63 {
            !0u64
        } else {
            (1u64 << (start % 64 + 1)) - 1
        };
        loop {
            // Bit q of `next`: the side cell at q + 1.
            let a_next = (word(a, w) >> 1) | (word(a, w + 1) << 63);
            let b_next = (word(b, w) >> 1) | (word(b, w + 1) << 63);
            let forced = (!word(a, w) & a_next) | (!word(b, w) & b_next);
            let blocked = line[w];
            let stop = (blocked | forced) & mask;
            if stop != 0 {
                let bit = 63 - stop.leading_zeros() as usize;
                return (w * 64 + bit, blocked & (1 << bit) == 0);
            }
            if w == 0 {
                break;
            }
            w -= 1;
            mask = !0;
        }
    }
    // Unreachable with a blocked border; report a blocked stop at the line's end.
    (if forward { n * 64 - 1 } else { 0 }, false)
}

/// A grid laid over the world: cell `(x, y)` covers
/// `[origin + (x, y) * resolution, origin + (x + 1, y + 1) * resolution]`, `y` growing upward.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldGrid {
    /// The cells.
    pub grid: Grid,
    /// The world position of cell (0, 0)'s corner.
    pub origin: DVec2,
    /// The cell size (m).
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

/// The result of running every problem of a `.scen` file with the exact A*.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScenCheck {
    /// Problems run.
    pub problems: usize,
    /// Problems whose A* cost differs from `optimal_length` by more than [`SCEN_TOLERANCE`]
    /// (or that A* found unsolvable).
    pub mismatches: usize,
    /// Largest `|cost - optimal_length|` over the solved problems.
    pub max_abs_error: f64,
    /// Mean wall-clock microseconds per search.
    pub mean_us: f64,
    /// Wall-clock milliseconds of the one-off preprocessing before the searches (the jump
    /// table and the landmarks), apart from `mean_us`.
    pub preprocess_ms: f64,
    /// The first few mismatches, for the report: (line index among problems, expected, found).
    #[serde(skip)]
    pub first_mismatches: Vec<(usize, f64, Option<f64>)>,
}

/// Runs every problem with the exact A* of this module, timing each search.
pub fn check_scen(map: &GridMap, problems: &[ScenProblem]) -> ScenCheck {
    let started = std::time::Instant::now();
    let mut grid = Grid::from_map(map);
    // Many searches on one map: the precomputed jumps and landmarks pay for themselves.
    grid.precompute_jumps();
    grid.precompute_landmarks();
    let preprocess_ms = started.elapsed().as_secs_f64() * 1e3;
    let mut astar = AStar::new();
    let mut out = ScenCheck {
        problems: problems.len(),
        mismatches: 0,
        max_abs_error: 0.0,
        mean_us: 0.0,
        preprocess_ms,
        first_mismatches: Vec::new(),
    };
    let mut total = std::time::Duration::ZERO;
    for (i, p) in problems.iter().enumerate() {
        let started = std::time::Instant::now();
        let cost = astar.search(&grid, p.start, p.goal);
        total += started.elapsed();
        let ok = match cost {
            Some(c) => {
                let e = (c - p.optimal_length).abs();
                out.max_abs_error = out.max_abs_error.max(e);
                e <= SCEN_TOLERANCE
            }
            None => false,
        };
        if !ok {
            out.mismatches += 1;
            if out.first_mismatches.len() < 10 {
                out.first_mismatches.push((i, p.optimal_length, cost));
            }
        }
    }
    if !problems.is_empty() {
        out.mean_us = total.as_secs_f64() * 1e6 / problems.len() as f64;
    }
    out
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
        let (mut solved, mut far_cases) = (0, 0);
        let (mut below_taken, mut reopened) = (0, 0);
        for case in 0..400 {
            // Up to 140 x 140: bit scans cross several 64-cell words in both directions; one
            // case in four up to 400 x 400 and sparse, so that the table's lines and diagonals
            // run past `FAR_STEP`.
            let (size, most) = if case % 4 == 0 {
                (400, 0.03)
            } else {
                (140, 0.45)
            };
            let (w, h) = (rng.random_range(1..size), rng.random_range(1..size));
            let density = rng.random_range(0.0..most);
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
            // With the precomputed jumps (JPS+): the same cost, the same path; and a change
            // of a cell drops the table.
            let mut gp = g.clone();
            gp.precompute_jumps();
            let table = gp.jumps.as_ref().expect("a table");
            far_cases += usize::from(table.stops.iter().any(|e| e.contains(&FAR)));
            let ap = jps.search(&gp, s, t);
            match (a, ap) {
                (Some(a), Some(ap)) => {
                    assert_eq!(a.to_bits(), ap.to_bits(), "case {case}: table");
                    assert_eq!(jps.path(&gp, t), {
                        jps.search(&g, s, t);
                        jps.path(&g, t)
                    });
                }
                (None, None) => {}
                other => panic!("case {case}: with and without the table: {other:?}"),
            }
            // With landmarks as well: the same cost (the path may be another of equal cost),
            // a valid path, and no path exactly where there is none.
            let mut gl = gp.clone();
            gl.landmarks_in_units(i32::MIN, 16);
            let al = jps.search(&gl, s, t);
            match (ap, al) {
                (Some(ap), Some(al)) => {
                    assert!(
                        (ap - al).abs() < 1e-9,
                        "case {case}: landmarks {al} vs {ap}"
                    );
                    let p = jps.path(&gl, t);
                    assert_eq!((p.first(), p.last()), (Some(&s), Some(&t)), "case {case}");
                    assert!((path_cost(&g, &p) - al).abs() < 1e-9, "case {case}");
                }
                (None, None) => {}
                other => panic!("case {case}: with and without landmarks: {other:?}"),
            }
            // With landmark distances in whole cells (the heuristic then falls by up to two
            // cells more than a move costs): still the same cost and a valid path.
            let mut gc = gp.clone();
            gc.landmarks_in_units(0, 8);
            let ac = jps.search(&gc, s, t);
            below_taken += jps.below_taken;
            reopened += jps.reopened;
            match (ap, ac) {
                (Some(ap), Some(ac)) => {
                    assert!((ap - ac).abs() < 1e-9, "case {case}: coarse {ac} vs {ap}");
                    let p = jps.path(&gc, t);
                    assert_eq!((p.first(), p.last()), (Some(&s), Some(&t)), "case {case}");
                    assert!((path_cost(&g, &p) - ac).abs() < 1e-9, "case {case}");
                }
                (None, None) => {}
                other => panic!("case {case}: with and without coarse landmarks: {other:?}"),
            }
            gl.set_blocked(0, 0, gl.is_free(0, 0));
            assert!(gl.landmarks.is_none(), "a changed cell drops the landmarks");
            gp.set_blocked(0, 0, gp.is_free(0, 0));
            assert!(gp.jumps.is_none(), "a changed cell drops the table");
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
        assert!(far_cases > 20, "only {far_cases} tables with a FAR entry");
        assert!(
            below_taken > 100 && reopened > 10,
            "the coarse landmarks left {below_taken} entries below and {reopened} reopened"
        );
    }

    #[test]
    fn rasterize_inflates_by_the_radius() {
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(10.0, 10.0),
        };
        let disc = Geom::new(&crate::world::Shape::Circle {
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
