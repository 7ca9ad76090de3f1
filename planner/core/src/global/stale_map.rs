//! The static map's cells that a laser finds empty: a map that is out of date (furniture
//! moved away, a door the map shows closed standing open) is corrected by ray tracing, never
//! by being told the truth.
//!
//! Each cell of the known map's blocked rectangles (the map's own cells, `map_cell` wide) is
//! watched within `raytrace_range` of the scanner. A scan **sees through** a cell when a beam
//! crosses the cell's central half (within a quarter cell of its centre), goes on a tenth of
//! a cell past the centre and leaves the cell: its end, a quarter cell on (in the cell whose
//! surface it hit), is outside the cell; and no beam of that scan ends within the cell (its
//! end a quarter cell on inside it: the cell's own surface). A hit on the cell's far side is
//! the next cell's surface, so the cells of a removed piece right in front of a real wall
//! are cleared too. A cell seen through in [`STALE_SCANS`] scans, with no hit in it in
//! between, is **cleared**: from then on it is not in the planner's static map
//! ([`StaleMap::remaining`]). A real wall's cells are never seen through: every beam that
//! reaches one stops at its surface, a quarter cell or more before its central half (a
//! quarter cell is 12 mm at 0.05 m cells; the laser's noise is 1 mm).

use glam::DVec2;

use crate::world::Shape;
use crate::world::angle;
use crate::world::laser::{Beam, Scan};

/// Scans in which a known cell must be seen through, with no hit in it in between, before it
/// is cleared.
pub const STALE_SCANS: u8 = 3;

/// One cell of the known map.
#[derive(Debug, Clone, Copy)]
struct Cell {
    centre: DVec2,
    /// The static shape (a blocked rectangle of the known map) it belongs to.
    rect: u32,
    /// Scans that saw through it since its last hit.
    seen_through: u8,
    cleared: bool,
}

/// The known map's cells, watched for being seen through.
#[derive(Debug, Clone)]
pub struct StaleMap {
    cell: f64,
    /// The static shapes the cells came from (axis-aligned rectangles).
    shapes: Vec<Shape>,
    cells: Vec<Cell>,
    /// The cells by tiles of [`TILE`] metres: `tile_start[t]..tile_start[t + 1]` in `order`.
    tile_start: Vec<u32>,
    order: Vec<u32>,
    tiles: (usize, usize),
    min: DVec2,
    cleared: u32,
    /// Scratch of one scan: cells seen through, cells hit.
    through: Vec<u32>,
    hit: Vec<u32>,
    /// The scan's beams when [`StaleMap::update`] works them out (kept from scan to scan).
    beams: Vec<Beam>,
}

/// The side of the tiles the cells are bucketed by (m).
const TILE: f64 = 1.0;

impl StaleMap {
    /// The cells of `shapes` (the known map's blocked rectangles, each a union of cells of
    /// side `cell`); `None` when a shape is not an axis-aligned rectangle of whole cells (a
    /// static map that does not come from a grid) or there is no shape.
    pub fn new(shapes: &[Shape], cell: f64) -> Option<StaleMap> {
        if shapes.is_empty() || cell.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let mut cells = Vec::new();
        let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for (i, s) in shapes.iter().enumerate() {
            let Shape::Rect {
                center,
                half_extents,
                angle,
            } = s
            else {
                return None;
            };
            let n = *half_extents * 2.0 / cell;
            let (nx, ny) = (n.x.round(), n.y.round());
            if *angle != 0.0 || (n.x - nx).abs() > 1e-6 || (n.y - ny).abs() > 1e-6 || nx < 1.0 {
                return None;
            }
            let lo = *center - *half_extents;
            min = min.min(lo);
            max = max.max(*center + *half_extents);
            for y in 0..ny as usize {
                for x in 0..nx as usize {
                    cells.push(Cell {
                        centre: lo + DVec2::new(x as f64 + 0.5, y as f64 + 0.5) * cell,
                        rect: i as u32,
                        seen_through: 0,
                        cleared: false,
                    });
                }
            }
        }
        let tiles = (
            ((max.x - min.x) / TILE).floor() as usize + 1,
            ((max.y - min.y) / TILE).floor() as usize + 1,
        );
        let tile_of = |p: DVec2| {
            let t = ((p - min) / TILE).floor();
            (t.y as usize).min(tiles.1 - 1) * tiles.0 + (t.x as usize).min(tiles.0 - 1)
        };
        let mut count = vec![0u32; tiles.0 * tiles.1 + 1];
        for c in &cells {
            count[tile_of(c.centre) + 1] += 1;
        }
        for t in 1..count.len() {
            count[t] += count[t - 1];
        }
        let mut next = count.clone();
        let mut order = vec![0u32; cells.len()];
        for (i, c) in cells.iter().enumerate() {
            let t = tile_of(c.centre);
            order[next[t] as usize] = i as u32;
            next[t] += 1;
        }
        Some(StaleMap {
            cell,
            shapes: shapes.to_vec(),
            cells,
            tile_start: count,
            order,
            tiles,
            min,
            cleared: 0,
            through: Vec::new(),
            hit: Vec::new(),
            beams: Vec::new(),
        })
    }

    /// How many known cells have been cleared so far.
    pub fn cleared(&self) -> u32 {
        self.cleared
    }

    /// The centres of the cleared cells (for recordings: the known map's difference from
    /// what was seen).
    pub fn cleared_centres(&self) -> impl Iterator<Item = DVec2> + '_ {
        self.cells.iter().filter(|c| c.cleared).map(|c| c.centre)
    }

    /// The map cell's side (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Takes one scan, `raytrace_range` the reach of its evidence; returns how many cells it
    /// cleared.
    pub fn update(&mut self, scan: &Scan, raytrace_range: f64) -> u32 {
        let mut beams = std::mem::take(&mut self.beams);
        scan.beams_into(&mut beams);
        let cleared = self.update_with(scan, &beams, raytrace_range);
        self.beams = beams;
        cleared
    }

    /// The same with the scan's beams worked out already ([`Scan::beams_into`]).
    pub fn update_with(&mut self, scan: &Scan, rays: &[Beam], raytrace_range: f64) -> u32 {
        let o = scan.origin();
        let beams = scan.ranges.len();
        if beams == 0 || scan.angle_increment <= 0.0 {
            return 0;
        }
        let inc = f64::from(scan.angle_increment);
        let start = scan.heading + f64::from(scan.angle_min);
        let lookup = angle::BeamLookup::new(start, 0.0, inc);
        let half = 0.5 * self.cell;
        self.through.clear();
        self.hit.clear();
        let (lo, hi) = (
            ((o - DVec2::splat(raytrace_range) - self.min) / TILE).floor(),
            ((o + DVec2::splat(raytrace_range) - self.min) / TILE).floor(),
        );
        if hi.x < 0.0 || hi.y < 0.0 {
            return 0;
        }
        let (x0, y0) = (lo.x.max(0.0) as usize, lo.y.max(0.0) as usize);
        let (x1, y1) = (
            (hi.x as usize).min(self.tiles.0 - 1),
            (hi.y as usize).min(self.tiles.1 - 1),
        );
        // Whether every cell of tile (tx, ty) ends at the first test below: the tile out of
        // reach, out of view, or behind what every beam toward it hit (a nearer surface),
        // with a beam's margin each side of the bearings of its corners. Far tiles only
        // (their bearings span less than half a turn); the near ones are tested cell by cell.
        let ranges = scan.ranges;
        let per_rad = 1.0 / inc;
        let hidden = |tx: usize, ty: usize| {
            let lo = self.min + DVec2::new(tx as f64, ty as f64) * TILE;
            let nearest = o.clamp(lo, lo + DVec2::splat(TILE));
            let dmin = (nearest - o).length();
            if dmin > raytrace_range {
                return true;
            }
            if dmin < 2.0 * TILE {
                return false;
            }
            let (mut first, mut last) = (f64::INFINITY, f64::NEG_INFINITY);
            for corner in [(0.0, 0.0), (TILE, 0.0), (0.0, TILE), (TILE, TILE)] {
                let v = lo + DVec2::new(corner.0, corner.1) - o;
                let k = angle::rem_tau(angle::atan2(v.y, v.x) - start) * per_rad;
                first = first.min(k);
                last = last.max(k);
            }
            if last - first > std::f64::consts::PI * per_rad {
                return false;
            }
            if first - 2.0 > beams as f64 {
                return true;
            }
            let from = (first - 2.0).max(0.0) as usize;
            let to = ((last + 3.0) as usize).min(beams - 1);
            from > to
                || ranges[from..=to]
                    .iter()
                    .all(|&r| f64::from(r) < dmin - 2.0 * half)
        };
        for ty in y0..=y1.max(y0) {
            if ty >= self.tiles.1 || x0 >= self.tiles.0 {
                break;
            }
            for tx in x0..=x1 {
                let t = ty * self.tiles.0 + tx;
                let (a, b) = (self.tile_start[t] as usize, self.tile_start[t + 1] as usize);
                if a == b || hidden(tx, ty) {
                    continue;
                }
                for &i in &self.order[a..b] {
                    let c = &self.cells[i as usize];
                    if c.cleared {
                        continue;
                    }
                    let v = c.centre - o;
                    let d = v.length();
                    if d > raytrace_range || d <= half {
                        continue;
                    }
                    // The beams either side of the centre's bearing, and one more each way.
                    // (Its floor and its order against whole numbers are the standard
                    // arctangent's, mostly without it.)
                    let f = lookup.position(v);
                    if f > (beams - 1) as f64 + 1.0 {
                        continue;
                    }
                    // (Not negative: truncated is the floor.)
                    let k0 = f as isize;
                    let (a, b) = ((k0 - 1).max(0) as usize, ((k0 + 2) as usize).min(beams - 1));
                    // Every beam about the bearing stopped two half cells short of the centre:
                    // none reaches the cell (no end inside it, none past its centre). Most cells
                    // of the map (behind a wall's face, inside it) end here, without a sine.
                    if a > b
                        || scan.ranges[a..=b]
                            .iter()
                            .all(|&r| f64::from(r) < d - 2.0 * half)
                    {
                        continue;
                    }
                    let (mut through, mut hit) = (false, false);
                    for k in k0 - 1..=k0 + 2 {
                        if k < 0 || k as usize >= beams {
                            continue;
                        }
                        let k = k as usize;
                        let r = f64::from(scan.ranges[k]);
                        if r <= f64::from(scan.range_min) {
                            continue;
                        }
                        let u = rays[k].dir;
                        let t = u.dot(v);
                        let perp = u.perp_dot(v).abs();
                        // Where the beam ends, a quarter cell on: in the cell the surface it hit
                        // belongs to (a hit on the cell's far side is the next cell's surface).
                        let inside =
                            ((o + u * (r + 0.5 * half)) - c.centre).abs().max_element() <= half;
                        if scan.is_hit(k) && inside {
                            hit = true;
                        }
                        // Across the central half, on past the centre, and out of the cell.
                        if perp <= 0.5 * half && r > t + 0.2 * half && !inside {
                            through = true;
                        }
                    }
                    if hit {
                        self.hit.push(i);
                    } else if through {
                        self.through.push(i);
                    }
                }
            }
        }
        for &i in &self.hit {
            self.cells[i as usize].seen_through = 0;
        }
        let mut cleared = 0;
        for &i in &self.through {
            let c = &mut self.cells[i as usize];
            c.seen_through += 1;
            if c.seen_through >= STALE_SCANS {
                c.cleared = true;
                cleared += 1;
            }
        }
        self.cleared += cleared;
        cleared
    }

    /// The static map without the cleared cells: each rectangle with none cleared as it is,
    /// the others as the rows of their remaining cells (runs of cells, each a rectangle).
    pub fn remaining(&self) -> Vec<Shape> {
        let mut out = Vec::with_capacity(self.shapes.len());
        let mut first = 0;
        for (i, s) in self.shapes.iter().enumerate() {
            let mut end = first;
            while end < self.cells.len() && self.cells[end].rect == i as u32 {
                end += 1;
            }
            let cells = &self.cells[first..end];
            first = end;
            if !cells.iter().any(|c| c.cleared) {
                out.push(s.clone());
                continue;
            }
            let half = 0.5 * self.cell;
            let mut run: Option<(DVec2, DVec2)> = None;
            for (j, c) in cells.iter().enumerate() {
                // A run ends at a cleared cell and at the end of a row (the next cell is not
                // beside this one on the same row).
                let next_beside = cells.get(j + 1).is_some_and(|n| {
                    (n.centre.y - c.centre.y).abs() < 1e-9
                        && (n.centre.x - c.centre.x - self.cell).abs() < 1e-9
                });
                if !c.cleared {
                    let lo = c.centre - DVec2::splat(half);
                    let hi = c.centre + DVec2::splat(half);
                    run = Some(run.map_or((lo, hi), |(a, _)| (a, hi)));
                }
                if (c.cleared || !next_beside)
                    && let Some((a, b)) = run.take()
                {
                    out.push(Shape::Rect {
                        center: 0.5 * (a + b),
                        half_extents: 0.5 * (b - a),
                        angle: 0.0,
                    });
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::laser::{Laser, LaserSpec};
    use crate::world::{Bounds, Geom};
    use rand::SeedableRng;

    fn rect(min: DVec2, max: DVec2) -> Shape {
        Shape::Rect {
            center: 0.5 * (min + max),
            half_extents: 0.5 * (max - min),
            angle: 0.0,
        }
    }

    /// The known map has a wall across the room at x = 5, a table at x = 3 and a box right
    /// against the wall; in truth the table and the box are gone. The laser, looking along
    /// +x from x = 1, clears every cell of both (three scans; the box's last column too,
    /// whose far side is the wall's surface) and none of the wall's, which stops every beam
    /// at its surface.
    #[test]
    fn a_removed_table_is_cleared_and_a_real_wall_is_not() {
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(10.0, 6.0),
        };
        let wall = rect(DVec2::new(5.0, 1.0), DVec2::new(5.2, 5.0));
        let table = rect(DVec2::new(3.0, 2.8), DVec2::new(3.4, 3.2));
        let against = rect(DVec2::new(4.8, 2.9), DVec2::new(5.0, 3.1));
        let mut stale = StaleMap::new(&[wall.clone(), table, against], 0.05).expect("cells");
        let spec = LaserSpec::jackal();
        let mut laser = Laser::new(spec, bounds, Geom::new(&wall).into_iter().collect());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut ranges = vec![0f32; spec.beams];
        let x = DVec2::new(1.0, 3.0);
        for k in 0..STALE_SCANS {
            laser.scan(x, 0.0, [], &mut rng, &mut ranges);
            let cleared = stale.update(&Scan::of(&spec, f64::from(k) * 0.05, x, 0.0, &ranges), 4.0);
            assert_eq!(cleared > 0, k + 1 == STALE_SCANS, "scan {k}");
        }
        // Every cell of the table (8 x 8) and of the box (4 x 4) is cleared; the wall keeps
        // all of its own.
        assert_eq!(stale.cleared(), 64 + 16);
        let remaining = stale.remaining();
        assert_eq!(remaining, vec![wall]);
    }

    /// A cell cleared in the middle of a rectangle leaves the rest of its row and the other
    /// rows as rectangles that cover exactly the remaining cells.
    #[test]
    fn remaining_cells_are_covered_by_row_runs() {
        let r = rect(DVec2::ZERO, DVec2::new(0.3, 0.2));
        let mut stale = StaleMap::new(&[r], 0.1).expect("cells");
        // Clear the middle cell of the bottom row by hand.
        stale.cells[1].cleared = true;
        let out = stale.remaining();
        let area: f64 = out
            .iter()
            .map(|s| match s {
                Shape::Rect { half_extents, .. } => 4.0 * half_extents.x * half_extents.y,
                _ => 0.0,
            })
            .sum();
        assert!((area - 0.05).abs() < 1e-12, "{out:?}");
        assert_eq!(out.len(), 3, "{out:?}");
    }

    /// Shapes that are not a grid's rectangles are not watched.
    #[test]
    fn other_maps_are_not_watched() {
        let circle = Shape::Circle {
            center: DVec2::ZERO,
            radius: 1.0,
        };
        assert!(StaleMap::new(&[circle], 0.1).is_none());
        assert!(StaleMap::new(&[], 0.1).is_none());
        let off_grid = rect(DVec2::ZERO, DVec2::new(0.25, 0.1));
        assert!(StaleMap::new(&[off_grid], 0.1).is_none());
    }
}
