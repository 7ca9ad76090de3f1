//! The `indoor` suite: buildings of rooms along a corridor, drawn as ROS map_server maps
//! (a PGM image and its YAML) at 0.05 or 0.1 m a cell. Each building has outer walls, a
//! corridor across it, a row of rooms on each side, each room with a doorway onto the
//! corridor and some with a doorway into the next room (doorways 0.6-1.2 m wide, as wide as
//! the robot needs at least), furniture in the rooms (tables, shelves, round tables) and a
//! few bins in the corridor. The robot is one of several sizes: holonomic discs of radius
//! 0.15-0.3 m, or differential robots with rectangular footprints up to the Jackal's. Start
//! and goal are in rooms on opposite sides and ends. Every instance is checked before it is
//! written: a disc of the robot's covering radius (plus 2 cm) reaches the goal from the start
//! over the map's own cells ([`reachable`]), so the task is reachable for the robot at any
//! heading; furniture is drawn again until it is.

use std::fmt::Write as _;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One generated instance: the scenario and its map.
#[derive(Debug, Clone, PartialEq)]
pub struct IndoorScene {
    /// The scenario file's text (its `[map] ros` names `<name>.yaml`).
    pub toml: String,
    /// The map_server YAML (its `image` names `<name>.pgm`).
    pub yaml: String,
    /// The binary PGM image (P5): 0 occupied, 254 free.
    pub pgm: Vec<u8>,
}

/// The robots, by `index % 6`: (name, half length, half width, differential); a disc has
/// its radius as both halves.
pub(super) const ROBOTS: [(&str, f64, f64, bool); 6] = [
    ("disc 0.2", 0.2, 0.2, false),
    ("disc 0.15", 0.15, 0.15, false),
    ("disc 0.3", 0.3, 0.3, false),
    ("small differential", 0.16, 0.13, true),
    ("Jackal", 0.21, 0.165, true),
    ("large differential", 0.25, 0.2, true),
];

/// Occupancy in the world frame: row 0 at the bottom.
#[derive(Clone)]
pub(super) struct Raster {
    pub w: usize,
    pub h: usize,
    pub cell: f64,
    pub occ: Vec<bool>,
}

impl Raster {
    /// Marks the cells whose centres lie in the axis-aligned box `[x0, x1] x [y0, y1]` (m).
    pub(super) fn fill(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, value: bool) {
        let c = self.cell;
        let lo = |v: f64| ((v / c - 0.5).ceil().max(0.0)) as usize;
        let hi = |v: f64, n: usize| (((v / c - 0.5).floor()) as isize).min(n as isize - 1);
        let (ix1, iy1) = (hi(x1, self.w), hi(y1, self.h));
        for iy in lo(y0) as isize..=iy1 {
            for ix in lo(x0) as isize..=ix1 {
                self.occ[iy as usize * self.w + ix as usize] = value;
            }
        }
    }

    /// Blocks the cells whose centres lie in the `w` by `d` box centred on `(cx, cy)` (m): a
    /// piece of furniture.
    pub(super) fn block_box(&mut self, cx: f64, cy: f64, w: f64, d: f64) {
        self.fill(cx - 0.5 * w, cy - 0.5 * d, cx + 0.5 * w, cy + 0.5 * d, true);
    }

    /// Marks the cells whose centres lie in the disc.
    pub(super) fn disc(&mut self, cx: f64, cy: f64, r: f64) {
        let c = self.cell;
        for iy in 0..self.h {
            for ix in 0..self.w {
                let (x, y) = ((ix as f64 + 0.5) * c, (iy as f64 + 0.5) * c);
                if (x - cx).hypot(y - cy) <= r {
                    self.occ[iy * self.w + ix] = true;
                }
            }
        }
    }

    /// Whether a disc of radius `r` at `(x, y)` (m) is clear of every occupied cell's square
    /// and inside the map.
    pub(super) fn clear(&self, x: f64, y: f64, r: f64) -> bool {
        self.clear_in(None, x, y, r)
    }

    /// The occupied cells' summed-area table: entry `(y, x)` of `(w + 1) x (h + 1)` counts
    /// the occupied cells below row `y` and left of column `x`.
    pub(super) fn sums(&self) -> Vec<u32> {
        let (w, h) = (self.w, self.h);
        let mut s = vec![0u32; (w + 1) * (h + 1)];
        for iy in 0..h {
            let mut row = 0u32;
            for ix in 0..w {
                row += u32::from(self.occ[iy * w + ix]);
                s[(iy + 1) * (w + 1) + ix + 1] = s[iy * (w + 1) + ix + 1] + row;
            }
        }
        s
    }

    /// [`Raster::clear`], answered at once where the cells it would look at hold nothing
    /// (`sums` is [`Raster::sums`] of this raster): the same answer, for maps of millions of
    /// cells.
    pub(super) fn clear_with(&self, sums: &[u32], x: f64, y: f64, r: f64) -> bool {
        self.clear_in(Some(sums), x, y, r)
    }

    fn clear_in(&self, sums: Option<&[u32]>, x: f64, y: f64, r: f64) -> bool {
        let c = self.cell;
        let (wm, hm) = (self.w as f64 * c, self.h as f64 * c);
        if x < r || y < r || x > wm - r || y > hm - r {
            return false;
        }
        let span = (r / c).ceil() as isize + 1;
        let (cx, cy) = ((x / c) as isize, (y / c) as isize);
        let (x0, x1) = ((cx - span).max(0), (cx + span).min(self.w as isize - 1));
        let (y0, y1) = ((cy - span).max(0), (cy + span).min(self.h as isize - 1));
        if let Some(s) = sums {
            if x0 > x1 || y0 > y1 {
                return true;
            }
            let w = self.w + 1;
            let at = |x: isize, y: isize| s[y as usize * w + x as usize];
            let n = at(x1 + 1, y1 + 1) + at(x0, y0) - at(x0, y1 + 1) - at(x1 + 1, y0);
            if n == 0 {
                return true;
            }
        }
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                if !self.occ[iy as usize * self.w + ix as usize] {
                    continue;
                }
                // The distance from the point to the cell's square.
                let dx = (x - (ix as f64 + 0.5) * c).abs() - 0.5 * c;
                let dy = (y - (iy as f64 + 0.5) * c).abs() - 0.5 * c;
                if dx.max(0.0).hypot(dy.max(0.0)) < r {
                    return false;
                }
            }
        }
        true
    }
}

/// Whether a disc of radius `r` moves from `a` to `b` over the raster's cell centres (8
/// neighbours, each cell's disc clear; cells are at most 0.1 m apart, so consecutive discs
/// overlap and a clear chain of them is a clear sweep up to the corners' few millimetres,
/// which the 2 cm the generator adds to `r` covers).
pub(super) fn reachable(map: &Raster, a: (f64, f64), b: (f64, f64), r: f64) -> bool {
    route(map, a, b, r).is_some()
}

/// The cells of the route a disc of radius `r` takes from `a` to `b` over the raster's cell
/// centres (8 neighbours, breadth first), as world points; `None` if there is none.
pub(super) fn route(map: &Raster, a: (f64, f64), b: (f64, f64), r: f64) -> Option<Vec<(f64, f64)>> {
    let c = map.cell;
    let at = |p: (f64, f64)| ((p.0 / c) as usize, (p.1 / c) as usize);
    let (s, t) = (at(a), at(b));
    let center = |ix: usize, iy: usize| ((ix as f64 + 0.5) * c, (iy as f64 + 0.5) * c);
    let sums = map.sums();
    let ok = |ix: usize, iy: usize| {
        let (x, y) = center(ix, iy);
        map.clear_with(&sums, x, y, r)
    };
    if !ok(s.0, s.1) || !ok(t.0, t.1) {
        return None;
    }
    let mut parent = vec![usize::MAX; map.w * map.h];
    let mut queue = std::collections::VecDeque::from([s]);
    parent[s.1 * map.w + s.0] = s.1 * map.w + s.0;
    while let Some((x, y)) = queue.pop_front() {
        if (x, y) == t {
            let mut out = Vec::new();
            let mut i = y * map.w + x;
            loop {
                out.push(center(i % map.w, i / map.w));
                if parent[i] == i {
                    break;
                }
                i = parent[i];
            }
            out.reverse();
            return Some(out);
        }
        for (dx, dy) in crate::global::DIRECTIONS {
            let (nx, ny) = (x as isize + dx, y as isize + dy);
            if nx < 0 || ny < 0 || nx >= map.w as isize || ny >= map.h as isize {
                continue;
            }
            let (nx, ny) = (nx as usize, ny as usize);
            if parent[ny * map.w + nx] == usize::MAX && ok(nx, ny) {
                parent[ny * map.w + nx] = y * map.w + x;
                queue.push_back((nx, ny));
            }
        }
    }
    None
}

pub(super) fn rng_for(seed: u64, index: u32) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(9_000_041)
            .wrapping_add(u64::from(index))
            .wrapping_add(0x1d00),
    )
}

pub(super) fn r3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// A room: its interior `[x0, x1] x [y0, y1]` (m) and where its doorway onto the corridor is.
struct Room {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    /// Doorway centres (m), kept free of furniture.
    doors: Vec<(f64, f64)>,
}

/// One generated building: its map, its robot and its task.
pub(super) struct Building {
    pub map: Raster,
    pub start: (f64, f64),
    pub goal: (f64, f64),
    /// (name, half length, half width, differential), as in [`ROBOTS`].
    pub robot: (&'static str, f64, f64, bool),
    /// The robot's covering radius (m).
    pub covering: f64,
    pub wall: f64,
    pub rooms: usize,
    pub narrowest: f64,
    pub pieces: u32,
    pub draws: u32,
}

/// Instance `index` of the `indoor` suite seeded with `seed`; `name` is `indoor-NNN`.
pub fn indoor(seed: u64, index: u32) -> IndoorScene {
    let robot = ROBOTS[index as usize % ROBOTS.len()];
    let (b, _) = building(
        rng_for(seed, index),
        robot,
        &format!("indoor {seed}/{index}"),
    );
    let name = format!("indoor-{index:03}");
    let mut toml = String::new();
    let _ = writeln!(
        toml,
        "# Generated by `planner generate indoor --seed {seed}`: instance {index}."
    );
    let _ = writeln!(toml, "name = \"{name}\"");
    let _ = writeln!(
        toml,
        "description = \"{} rooms along a corridor ({} m cells, walls {} m, the narrowest doorway {:.2} m), {} piece(s) of furniture, the {} ({} draw(s) until reachable for its covering disc)\"",
        b.rooms, b.map.cell, b.wall, b.narrowest, b.pieces, b.robot.0, b.draws,
    );
    robot_and_sim(&mut toml, &b, (0.0, 0.0), 60.0, 6.0);
    let _ = writeln!(toml, "\n[sensor]\nrange = 5.0");
    let _ = writeln!(toml, "\n[map]\nros = \"{name}.yaml\"");
    let (pgm, yaml) = ros_map(&b.map, &name, (0.0, 0.0));
    IndoorScene { toml, yaml, pgm }
}

/// The ROS map_server image (binary PGM, row 0 at the top) and YAML of `map`, the YAML naming
/// `<name>.pgm`.
pub(super) fn ros_map(map: &Raster, name: &str, origin: (f64, f64)) -> (Vec<u8>, String) {
    let (w, h, cell) = (map.w, map.h, map.cell);
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    for iy in (0..h).rev() {
        for ix in 0..w {
            pgm.push(if map.occ[iy * w + ix] { 0 } else { 254 });
        }
    }
    let yaml = format!(
        "image: {name}.pgm\nresolution: {cell}\norigin: [{:?}, {:?}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        origin.0, origin.1
    );
    (pgm, yaml)
}

/// The `[robot]` and `[sim]` tables of a building's task: `max_time` is `base` plus `per_m`
/// seconds a metre of the start-goal Manhattan distance.
pub(super) fn robot_and_sim(
    toml: &mut String,
    b: &Building,
    origin: (f64, f64),
    base: f64,
    per_m: f64,
) {
    let (start, goal) = (b.start, b.goal);
    // To the millimetre in the world frame (the generators' own points already are).
    let at = |p: (f64, f64)| (r3(p.0 + origin.0), r3(p.1 + origin.1));
    let (start, goal) = (at(start), at(goal));
    let (_, half_l, half_w, differential) = b.robot;
    let _ = writeln!(toml, "\n[robot]");
    let _ = writeln!(toml, "start = [{:?}, {:?}]", start.0, start.1);
    let _ = writeln!(toml, "goal = [{:?}, {:?}]", goal.0, goal.1);
    if differential {
        let (a, b) = (half_l, half_w);
        let _ = writeln!(toml, "drive = \"differential\"");
        let _ = writeln!(
            toml,
            "footprint = [[{:?}, {:?}], [{a:?}, {:?}], [{a:?}, {b:?}], [{:?}, {b:?}]]",
            -a, -b, -b, -a
        );
        let _ = writeln!(toml, "max_speed = 1.0");
    } else {
        let _ = writeln!(toml, "radius = {half_l:?}\nmax_speed = 1.0");
    }
    let length = (goal.0 - start.0).abs() + (goal.1 - start.1).abs();
    let _ = writeln!(
        toml,
        "\n[sim]\nmax_time = {:?}",
        (base + per_m * length).round()
    );
}

/// The radius of the circle covering a robot of [`ROBOTS`]: a disc's own, a rectangle's
/// half diagonal.
pub(super) fn covering((_, half_l, half_w, differential): (&str, f64, f64, bool)) -> f64 {
    if differential {
        half_l.hypot(half_w)
    } else {
        half_l
    }
}

/// A building drawn from `rng`: rooms along a corridor, furniture, a task reachable for the
/// robot's covering disc.
pub(super) fn building(
    mut rng: ChaCha8Rng,
    robot: (&'static str, f64, f64, bool),
    label: &str,
) -> (Building, ChaCha8Rng) {
    let covering = covering(robot);
    let cell = if rng.random_bool(0.5) { 0.05 } else { 0.1 };
    let wall = if cell < 0.075 {
        [0.1, 0.15, 0.2][rng.random_range(0..3)]
    } else {
        [0.1, 0.2][rng.random_range(0..2)]
    };
    // The narrowest doorway this robot is given: 0.6 m, or what its covering disc needs
    // with 5 cm a side; on the map's cells, a whole number of cells.
    let door_min = (0.6f64).max(2.0 * covering + 0.1);
    let (fewest, most) = ((door_min / cell - 1e-9).ceil(), (1.2 / cell + 1e-9).floor());
    let door = |rng: &mut ChaCha8Rng| {
        let w = rng.random_range(door_min..=1.2f64.max(door_min));
        (w / cell).round().clamp(fewest, most.max(fewest)) * cell
    };
    let mut narrowest = f64::INFINITY;
    // A doorway's centre moved so that its sides are cell boundaries: exactly `dw / cell`
    // cells open.
    let snap = |centre: f64, dw: f64| ((centre - 0.5 * dw) / cell).round() * cell + 0.5 * dw;
    let rooms_per_side = rng.random_range(2..=4usize);
    let room_w: Vec<f64> = (0..rooms_per_side)
        .map(|_| (rng.random_range(3.0..5.0f64) / cell).round() * cell)
        .collect();
    let depth = [
        (rng.random_range(3.0..4.5f64) / cell).round() * cell,
        (rng.random_range(3.0..4.5f64) / cell).round() * cell,
    ];
    let corridor = (rng.random_range(1.4..2.2f64) / cell).round() * cell;
    let inner_w: f64 = room_w.iter().sum::<f64>() + wall * (rooms_per_side as f64 - 1.0);
    let (wm, hm) = (
        inner_w + 2.0 * wall,
        depth[0] + depth[1] + corridor + 4.0 * wall,
    );
    let (w, h) = ((wm / cell).round() as usize, (hm / cell).round() as usize);
    let mut map = Raster {
        w,
        h,
        cell,
        occ: vec![false; w * h],
    };
    // Walls: the outline, the corridor's two sides, the rooms' partitions.
    let (wm, hm) = (w as f64 * cell, h as f64 * cell);
    map.fill(0.0, 0.0, wm, wall, true);
    map.fill(0.0, hm - wall, wm, hm, true);
    map.fill(0.0, 0.0, wall, hm, true);
    map.fill(wm - wall, 0.0, wm, hm, true);
    let south_top = wall + depth[0];
    let north_bottom = south_top + wall + corridor;
    map.fill(0.0, south_top, wm, south_top + wall, true);
    map.fill(0.0, north_bottom, wm, north_bottom + wall, true);
    let mut rooms = Vec::new();
    for side in 0..2 {
        let (y0, y1) = if side == 0 {
            (wall, south_top)
        } else {
            (north_bottom + wall, hm - wall)
        };
        let mut x = wall;
        for (k, rw) in room_w.iter().enumerate() {
            let (x0, x1) = (x, x + rw);
            if k + 1 < rooms_per_side {
                map.fill(x1, y0, x1 + wall, y1, true);
            }
            // The doorway onto the corridor, away from the room's corners.
            let dw = door(&mut rng);
            narrowest = narrowest.min(dw);
            let dc = snap(
                rng.random_range(x0 + 0.3 + 0.5 * dw..x1 - 0.3 - 0.5 * dw),
                dw,
            );
            let (wy0, wy1) = if side == 0 {
                (south_top, south_top + wall)
            } else {
                (north_bottom, north_bottom + wall)
            };
            map.fill(dc - 0.5 * dw, wy0 - 0.01, dc + 0.5 * dw, wy1 + 0.01, false);
            let mut doors = vec![(dc, 0.5 * (wy0 + wy1))];
            // Sometimes a doorway into the next room too.
            if k + 1 < rooms_per_side && rng.random_bool(0.4) {
                let dw = door(&mut rng);
                narrowest = narrowest.min(dw);
                let dc = snap(
                    rng.random_range(y0 + 0.3 + 0.5 * dw..y1 - 0.3 - 0.5 * dw),
                    dw,
                );
                map.fill(
                    x1 - 0.01,
                    dc - 0.5 * dw,
                    x1 + wall + 0.01,
                    dc + 0.5 * dw,
                    false,
                );
                doors.push((x1 + 0.5 * wall, dc));
            }
            rooms.push(Room {
                x0,
                x1,
                y0,
                y1,
                doors,
            });
            x = x1 + wall;
        }
    }
    // A side doorway belongs to both rooms it joins.
    for i in 0..rooms.len() {
        let shared: Vec<(f64, f64)> = rooms[i].doors[1..].to_vec();
        if i + 1 < rooms.len() && (i + 1) % rooms_per_side != 0 {
            rooms[i + 1].doors.extend(shared);
        }
    }
    // Start in a room at one end of one side, the goal in a room at the other end of the
    // other side.
    let (start_room, goal_room) = if rng.random_bool(0.5) {
        (0, 2 * rooms_per_side - 1)
    } else {
        (rooms_per_side - 1, rooms_per_side)
    };
    let place = |rng: &mut ChaCha8Rng, room: &Room, map: &Raster| -> Option<(f64, f64)> {
        for _ in 0..200 {
            let m = covering + 0.3;
            if room.x1 - room.x0 < 2.0 * m || room.y1 - room.y0 < 2.0 * m {
                return None;
            }
            let p = (
                rng.random_range(room.x0 + m..room.x1 - m),
                rng.random_range(room.y0 + m..room.y1 - m),
            );
            let near_door = room
                .doors
                .iter()
                .any(|d| (p.0 - d.0).hypot(p.1 - d.1) < 1.2);
            if !near_door && map.clear(p.0, p.1, covering + 0.15) {
                return Some((r3(p.0), r3(p.1)));
            }
        }
        None
    };
    // Furniture, drawn again (from the same stream) until the task is reachable; the last
    // draws have less of it.
    let bare = map.occ.clone();
    let mut draws = 0;
    let (start, goal, pieces) = loop {
        draws += 1;
        map.occ.clone_from(&bare);
        let mut pieces = 0;
        // After 20 draws one piece a room at most, after 40 none.
        let most = if draws > 40 {
            0
        } else if draws > 20 {
            1
        } else {
            3
        };
        for room in &rooms {
            for _ in 0..rng.random_range(most.min(1)..=most) {
                let (fw, fd) = match rng.random_range(0..3) {
                    0 => (rng.random_range(0.8..1.8), rng.random_range(0.5..1.0)), // table
                    1 => (rng.random_range(0.8..2.0), rng.random_range(0.3..0.5)), // shelf
                    _ => {
                        let r = rng.random_range(0.3..0.6);
                        (2.0 * r, 2.0 * r) // round table
                    }
                };
                let (fw, fd) = if rng.random_bool(0.5) {
                    (fw, fd)
                } else {
                    (fd, fw)
                };
                if room.x1 - room.x0 <= fw + 0.1 || room.y1 - room.y0 <= fd + 0.1 {
                    continue;
                }
                // Against a wall half the time, else anywhere in the room.
                let mut x = rng.random_range(room.x0 + 0.5 * fw..room.x1 - 0.5 * fw);
                let mut y = rng.random_range(room.y0 + 0.5 * fd..room.y1 - 0.5 * fd);
                if rng.random_bool(0.5) {
                    if rng.random_bool(0.5) {
                        x = if rng.random_bool(0.5) {
                            room.x0 + 0.5 * fw
                        } else {
                            room.x1 - 0.5 * fw
                        };
                    } else {
                        y = if rng.random_bool(0.5) {
                            room.y0 + 0.5 * fd
                        } else {
                            room.y1 - 0.5 * fd
                        };
                    }
                }
                let blocks_door = room
                    .doors
                    .iter()
                    .any(|d| (d.0 - x).abs() < 0.5 * fw + 0.9 && (d.1 - y).abs() < 0.5 * fd + 0.9);
                if blocks_door {
                    continue;
                }
                if fw == fd && rng.random_bool(0.6) {
                    map.disc(x, y, 0.5 * fw);
                } else {
                    map.block_box(x, y, fw, fd);
                }
                pieces += 1;
            }
        }
        // Bins along the corridor's walls, leaving it passable.
        for _ in 0..rng.random_range(0..=2) {
            let s = rng.random_range(0.3..0.5);
            if corridor - s < 2.0 * covering + 0.3 {
                break;
            }
            let x = rng.random_range(wall + 0.5..wm - wall - 0.5 - s);
            let y = if rng.random_bool(0.5) {
                south_top + wall
            } else {
                north_bottom - s
            };
            let near_door = rooms
                .iter()
                .flat_map(|r| r.doors.iter())
                .any(|d| (d.0 - (x + 0.5 * s)).abs() < 0.5 * s + 1.0);
            if !near_door {
                map.fill(x, y, x + s, y + s, true);
                pieces += 1;
            }
        }
        let (Some(start), Some(goal)) = (
            place(&mut rng, &rooms[start_room], &map),
            place(&mut rng, &rooms[goal_room], &map),
        ) else {
            continue;
        };
        if reachable(&map, start, goal, covering + 0.02) {
            break (start, goal, pieces);
        }
        assert!(draws < 1000, "{label}: no reachable layout");
    };
    let b = Building {
        map,
        start,
        goal,
        robot,
        covering,
        wall,
        rooms: 2 * rooms_per_side,
        narrowest,
        pieces,
        draws,
    };
    (b, rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Scenario;

    #[test]
    fn indoor_instances_load_are_deterministic_and_have_doorways_and_robots_of_several_sizes() {
        let dir = std::env::temp_dir().join(format!("indoor-gen-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let mut radii = std::collections::BTreeSet::new();
        let mut cells = std::collections::BTreeSet::new();
        for index in 0..6 {
            let scene = indoor(4, index);
            assert_eq!(scene, indoor(4, index), "deterministic");
            let name = format!("indoor-{index:03}");
            std::fs::write(dir.join(format!("{name}.pgm")), &scene.pgm).expect("pgm");
            std::fs::write(dir.join(format!("{name}.yaml")), &scene.yaml).expect("yaml");
            let path = dir.join(format!("{name}.toml"));
            std::fs::write(&path, &scene.toml).expect("toml");
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}\n{}", scene.toml));
            let grid = s.grid.as_ref().expect("a ROS map");
            cells.insert((grid.cell_size * 100.0).round() as i64);
            radii.insert((s.robot.radius * 100.0).round() as i64);
            assert!(s.static_map().len() > 8, "walls and furniture");
        }
        assert!(radii.len() >= 5, "{radii:?}");
        assert_eq!(cells.len(), 2, "{cells:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_reachability_check_sees_a_closed_doorway() {
        let mut map = Raster {
            w: 100,
            h: 40,
            cell: 0.05,
            occ: vec![false; 4000],
        };
        // A wall across at x = 2.5 m with a 0.5 m doorway.
        map.fill(2.45, 0.0, 2.55, 2.0, true);
        map.fill(2.4, 0.75, 2.6, 1.25, false);
        let (a, b) = ((1.0, 1.0), (4.0, 1.0));
        assert!(reachable(&map, a, b, 0.2));
        assert!(!reachable(&map, a, b, 0.26));
    }
}
