//! Generators of the failure classes the survey's planners met beyond their own suites
//! (issue 12): goals near obstacles, a fast robot among thin walls, and the deviation of the
//! survey's Fig. 8. Each draws positions, sizes and angles at random, deterministic given the
//! seed and the index, and draws again until the instance is valid and solvable for the disc.

use std::f64::consts::PI;
use std::fmt::Write as _;

use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::world::{Bounds, Environment, Geom, Shape};

/// Rounds to the millimetre, as the files are written.
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// An instance being drawn: its static shapes (rounded as written) and their TOML text.
#[derive(Default)]
struct Draft {
    shapes: Vec<Shape>,
    text: Vec<String>,
}

impl Draft {
    fn circle(&mut self, c: DVec2, r: f64) {
        let (c, r) = (DVec2::new(mm(c.x), mm(c.y)), mm(r));
        self.shapes.push(Shape::Circle {
            center: c,
            radius: r,
        });
        self.text.push(format!(
            "shape = \"circle\"\ncenter = [{:?}, {:?}]\nradius = {r:?}",
            c.x, c.y
        ));
    }

    /// A rectangle of half extents `h` rotated by `angle` (rad) about `c`.
    fn rect(&mut self, c: DVec2, h: DVec2, angle: f64) {
        let deg = mm(angle.to_degrees().rem_euclid(360.0));
        let (c, h) = (DVec2::new(mm(c.x), mm(c.y)), DVec2::new(mm(h.x), mm(h.y)));
        self.shapes.push(Shape::Rect {
            center: c,
            half_extents: h,
            angle: deg.to_radians(),
        });
        self.text.push(format!(
            "shape = \"rect\"\ncenter = [{:?}, {:?}]\nhalf_extents = [{:?}, {:?}]\nangle_deg = {deg:?}",
            c.x, c.y, h.x, h.y
        ));
    }

    /// Clearance from a disc of radius `r` at `p` to every shape and the world's walls.
    fn clearance(&self, bounds: &Bounds, p: DVec2, r: f64) -> f64 {
        Environment::new(*bounds, self.shapes.clone())
            .nearest(p, bounds.size().length())
            .map_or(f64::INFINITY, |(_, s)| s.distance)
            - r
    }

    /// Whether every shape lies inside the world.
    fn inside(&self, bounds: &Bounds) -> bool {
        self.shapes.iter().all(|s| {
            let b = s.aabb();
            b.min.cmpge(bounds.min).all() && b.max.cmple(bounds.max).all()
        })
    }

    /// Adds up to `n` random circles and rectangles that keep `keep` clearance from each of
    /// the `away` points and do not touch the shapes already there.
    fn clutter(&mut self, rng: &mut ChaCha8Rng, bounds: &Bounds, n: usize, away: &[(DVec2, f64)]) {
        let mut added = 0;
        for _ in 0..n * 4 {
            if n == 0 {
                break;
            }
            let c = DVec2::new(
                rng.random_range(bounds.min.x + 1.5..bounds.max.x - 1.5),
                rng.random_range(bounds.min.y + 1.5..bounds.max.y - 1.5),
            );
            let mut trial = Draft::default();
            if rng.random_bool(0.5) {
                trial.circle(c, rng.random_range(0.3..1.0));
            } else {
                let h = DVec2::new(rng.random_range(0.2..1.2), rng.random_range(0.2..0.8));
                trial.rect(c, h, rng.random_range(0.0..PI));
            }
            let g = Geom::new(&trial.shapes[0]).expect("valid shape");
            let clear_of_points = away
                .iter()
                .all(|(p, keep)| g.separation(*p).distance > *keep);
            let clear_of_shapes = self
                .shapes
                .iter()
                .filter_map(Geom::new)
                .all(|o| o.gap(&g) > 0.6);
            if clear_of_points && clear_of_shapes {
                self.shapes.append(&mut trial.shapes);
                self.text.append(&mut trial.text);
                added += 1;
                if added >= n {
                    break;
                }
            }
        }
    }
}

/// The scenario file of a drawn instance.
#[allow(clippy::too_many_arguments)]
fn write_scenario(
    header: &str,
    name: &str,
    description: &str,
    bounds: &Bounds,
    start: DVec2,
    goal: DVec2,
    radius: f64,
    max_speed: f64,
    sim: &str,
    draft: &Draft,
    extra: &[String],
) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "# {header}");
    let _ = writeln!(t, "name = \"{name}\"");
    let _ = writeln!(t, "description = \"{description}\"");
    let _ = writeln!(
        t,
        "\n[world]\nmin = [{:?}, {:?}]\nmax = [{:?}, {:?}]",
        bounds.min.x, bounds.min.y, bounds.max.x, bounds.max.y
    );
    let _ = writeln!(
        t,
        "\n[robot]\nstart = [{:?}, {:?}]\ngoal = [{:?}, {:?}]\nradius = {radius:?}\nmax_speed = {max_speed:?}",
        mm(start.x),
        mm(start.y),
        mm(goal.x),
        mm(goal.y)
    );
    let _ = writeln!(t, "\n[sim]\n{sim}");
    for s in draft.text.iter().chain(extra) {
        let _ = writeln!(t, "\n[[obstacle]]\n{s}");
    }
    t
}

fn rng_for(seed: u64, index: u32, salt: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(4_000_037)
            .wrapping_add(u64::from(index))
            .wrapping_add(salt),
    )
}

/// The four kinds of `near-goal` instance, in the order instance indices cycle through them.
pub const NEAR_GOAL_KINDS: [&str; 4] = ["corner", "wall", "between", "niche"];

/// Radius of the robot in the generated classes (m).
const RADIUS: f64 = 0.25;
/// Goal clearances of the `near-goal` class: from the robot's disc at the goal to the nearest
/// obstacle or wall (m), all within the default `rho0` of 1.5 m.
const GOAL_CLEARANCE: std::ops::Range<f64> = 0.1..1.0;
/// Goal clearances of the `tight-goal` class (m): a few centimetres to spare.
pub const TIGHT_GOAL_CLEARANCE: std::ops::Range<f64> = 0.01..0.10;

/// How much room a goal class leaves: the clearance of the goal in a corner, before a wall and
/// at the back of a niche; the gap beyond the disc to each of the two obstacles it lies
/// between; the room beyond the disc to each side of a niche; the clearance an instance must
/// have to be kept.
struct GoalRoom {
    name: &'static str,
    salt: u64,
    clearance: std::ops::Range<f64>,
    between: std::ops::Range<f64>,
    niche_side: std::ops::Range<f64>,
    keep: std::ops::Range<f64>,
}

const NEAR_GOAL: GoalRoom = GoalRoom {
    name: "near-goal",
    salt: 0x9ea7,
    clearance: GOAL_CLEARANCE,
    between: 0.1..0.8,
    niche_side: 0.15..0.8,
    keep: GOAL_CLEARANCE.start - 0.01..1.5,
};

const TIGHT_GOAL: GoalRoom = GoalRoom {
    name: "tight-goal",
    salt: 0x719e,
    clearance: TIGHT_GOAL_CLEARANCE,
    between: TIGHT_GOAL_CLEARANCE,
    niche_side: TIGHT_GOAL_CLEARANCE,
    keep: TIGHT_GOAL_CLEARANCE.start - 0.001..TIGHT_GOAL_CLEARANCE.end + 0.001,
};

/// The TOML text of `near-goal` instance `index` of the suite seeded with `seed`: the goal
/// within `rho0` of what repels it, in one of four kinds by `index % 4`: in a **corner** of
/// the world, just in front of a **wall** (a rectangle at a random angle, on either side),
/// **between** two obstacles (circles or rectangles on a random axis), or inside a **niche**
/// (three rectangles, open toward the start within 35 degrees). Random world size, positions,
/// sizes and angles, a few obstacles of clutter away from the goal; drawn again until the
/// start is clear and the disc can reach the goal.
pub fn near_goal(seed: u64, index: u32) -> String {
    goal_in_room(seed, index, &NEAR_GOAL)
}

/// The TOML text of `tight-goal` instance `index` of the suite seeded with `seed`: the four
/// kinds of [`near_goal`], with only [`TIGHT_GOAL_CLEARANCE`] (0.01 to 0.10 m) between the
/// robot's disc at the goal and the nearest obstacle or wall, on each side of it between two
/// obstacles and in a niche.
pub fn tight_goal(seed: u64, index: u32) -> String {
    goal_in_room(seed, index, &TIGHT_GOAL)
}

fn goal_in_room(seed: u64, index: u32, room: &GoalRoom) -> String {
    let mut rng = rng_for(seed, index, room.salt);
    let kind = NEAR_GOAL_KINDS[index as usize % NEAR_GOAL_KINDS.len()];
    let mut draws = 0;
    loop {
        draws += 1;
        let size = DVec2::new(rng.random_range(16.0..26.0), rng.random_range(12.0..20.0));
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(mm(size.x), mm(size.y)),
        };
        let r = RADIUS;
        let mut d = Draft::default();
        let inner = |rng: &mut ChaCha8Rng, margin: f64| {
            DVec2::new(
                rng.random_range(margin..bounds.max.x - margin),
                rng.random_range(margin..bounds.max.y - margin),
            )
        };
        let goal = match kind {
            "corner" => {
                let (cx, cy) = (rng.random_bool(0.5), rng.random_bool(0.5));
                let g = DVec2::new(
                    r + rng.random_range(room.clearance.clone()),
                    r + rng.random_range(room.clearance.clone()),
                );
                DVec2::new(
                    if cx { bounds.max.x - g.x } else { g.x },
                    if cy { bounds.max.y - g.y } else { g.y },
                )
            }
            "wall" => {
                let c = inner(&mut rng, 4.0);
                let h = DVec2::new(rng.random_range(1.5..4.0), rng.random_range(0.1..0.5));
                let angle = rng.random_range(0.0..PI);
                d.rect(c, h, angle);
                let along = DVec2::from_angle(angle);
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let u = rng.random_range(-0.8..0.8) * h.x;
                c + along * u
                    + along.perp() * side * (h.y + r + rng.random_range(room.clearance.clone()))
            }
            "between" => {
                let g = inner(&mut rng, 4.0);
                let axis = DVec2::from_angle(rng.random_range(0.0..PI));
                for s in [1.0, -1.0] {
                    let gap = r + rng.random_range(room.between.clone());
                    if rng.random_bool(0.5) {
                        let rad = rng.random_range(0.3..1.2);
                        d.circle(g + axis * s * (gap + rad), rad);
                    } else {
                        let h = DVec2::new(rng.random_range(0.2..0.8), rng.random_range(0.3..1.5));
                        d.rect(g + axis * s * (gap + h.x), h, axis.to_angle());
                    }
                }
                g
            }
            _ => {
                // The niche: inner half-width w, depth D, walls t thick, opening along `out`.
                let back = inner(&mut rng, 4.5);
                let w = r + rng.random_range(room.niche_side.clone());
                let depth = rng.random_range(0.8..2.5_f64).max(r + 0.5);
                let t = rng.random_range(0.1..0.4);
                // Open toward the middle of the world (where the start will be), within 35 deg.
                let toward = (bounds.max * 0.5 - back).normalize_or(DVec2::X);
                let out =
                    DVec2::from_angle(rng.random_range(-35f64..35.0).to_radians()).rotate(toward);
                let across = out.perp();
                let a = out.to_angle();
                d.rect(back - out * (t / 2.0), DVec2::new(t / 2.0, w + t), a);
                for s in [1.0, -1.0] {
                    d.rect(
                        back + out * (depth / 2.0) + across * s * (w + t / 2.0),
                        DVec2::new(depth / 2.0, t / 2.0),
                        a,
                    );
                }
                let c_back =
                    rng.random_range(room.clearance.start..(depth - r).min(room.clearance.end));
                let u = rng.random_range(-1.0..1.0) * (w - r - 0.1).max(0.0);
                back + out * (r + c_back) + across * u
            }
        };
        // The start: far from the goal, in the open.
        let mut start = None;
        for _ in 0..50 {
            let s = inner(&mut rng, 1.0);
            if (s - goal).length() >= 0.5 * size.length().min(20.0)
                && d.clearance(&bounds, s, r) > 0.8
            {
                start = Some(s);
                break;
            }
        }
        let Some(start) = start else { continue };
        let (start, goal) = (
            DVec2::new(mm(start.x), mm(start.y)),
            DVec2::new(mm(goal.x), mm(goal.y)),
        );
        let n = rng.random_range(0..7);
        let structure = d.shapes.len();
        d.clutter(
            &mut rng,
            &bounds,
            n,
            &[(goal, r + 2.0 + 1.5), (start, r + 0.8)],
        );
        let c_goal = d.clearance(&bounds, goal, r);
        if !room.keep.contains(&c_goal)
            || d.clearance(&bounds, start, r) <= 0.5
            || !d.inside(&bounds)
            || crate::world::shortest_path(&bounds, &d.shapes, r, start, goal).is_none()
        {
            continue;
        }
        return write_scenario(
            &format!(
                "Generated by `planner generate {} --seed {seed}`: instance {index}.",
                room.name
            ),
            &format!("{}-{index:03}", room.name),
            &format!(
                "goal {c_goal:.2} m from the nearest obstacle ({kind}), {} obstacle(s) of clutter (seed {seed}, {draws} draw(s) until valid and solvable)",
                d.shapes.len() - structure
            ),
            &bounds,
            start,
            goal,
            r,
            1.0,
            "max_time = 150.0",
            &d,
            &[],
        );
    }
}

/// The TOML text of `fast-thin` instance `index` of the suite seeded with `seed`: a robot at
/// 3 to 5 m/s with `dt` 0.1 (0.3 to 0.5 m a step) among 6 to 12 walls 0.02 to 0.05 m thick and
/// 2 to 8 m long at random angles in a 30 x 20 world; drawn again until start and goal are
/// clear and the disc can reach the goal.
pub fn fast_thin(seed: u64, index: u32) -> String {
    let mut rng = rng_for(seed, index, 0xfa57);
    let bounds = Bounds {
        min: DVec2::ZERO,
        max: DVec2::new(30.0, 20.0),
    };
    let r = RADIUS;
    let mut draws = 0;
    loop {
        draws += 1;
        let start = DVec2::new(
            mm(rng.random_range(1.5..3.0)),
            mm(rng.random_range(3.0..17.0)),
        );
        let goal = DVec2::new(
            mm(rng.random_range(27.0..28.5)),
            mm(rng.random_range(3.0..17.0)),
        );
        let speed = mm(rng.random_range(3.0..5.0));
        let n = rng.random_range(6..=12);
        let mut d = Draft::default();
        while d.shapes.len() < n {
            let c = DVec2::new(rng.random_range(6.0..24.0), rng.random_range(2.0..18.0));
            let h = DVec2::new(rng.random_range(1.0..4.0), rng.random_range(0.01..0.025));
            d.rect(c, h, rng.random_range(0.0..PI));
        }
        if d.clearance(&bounds, start, r) <= 0.5
            || d.clearance(&bounds, goal, r) <= 0.5
            || crate::world::shortest_path(&bounds, &d.shapes, r, start, goal).is_none()
        {
            continue;
        }
        return write_scenario(
            &format!("Generated by `planner generate fast-thin --seed {seed}`: instance {index}."),
            &format!("fast-thin-{index:03}"),
            &format!(
                "{n} walls 0.02-0.05 m thick, robot at {speed} m/s with dt 0.1 (seed {seed}, {draws} draw(s) until clear and solvable)"
            ),
            &bounds,
            start,
            goal,
            r,
            speed,
            "dt = 0.1\nmax_time = 60.0",
            &d,
            &[],
        );
    }
}

/// The TOML text of `deviation` instance `index` of the suite seeded with `seed`, after the
/// survey's Fig. 8: a long wall at a slant of 25-40 degrees between start and goal, so that
/// the shortest way passes its near end and the goal's pull alone slides a robot along it to
/// the far end; a bar along the first leg of the shortest way moves across it at 0.20-0.28 m/s
/// (slower than every planner's speed cap near movers), timed to meet the robot there, pushes
/// it 2.5-3.5 m off the A* path and stops. Random slant, length, thickness and side (mirrored
/// at random), bar length, speed and meeting point; drawn again until the near end's way is the shorter
/// one by at least 5 % and the disc can reach the goal.
pub fn deviation(seed: u64, index: u32) -> String {
    let mut rng = rng_for(seed, index, 0xde71);
    let bounds = Bounds {
        min: DVec2::ZERO,
        max: DVec2::new(30.0, 20.0),
    };
    let r = RADIUS;
    let mut draws = 0;
    loop {
        draws += 1;
        // Drawn with the near end up; mirrored in y at random.
        let flip = rng.random_bool(0.5);
        let f = |p: DVec2| {
            if flip {
                DVec2::new(p.x, bounds.max.y - p.y)
            } else {
                p
            }
        };
        let start = DVec2::new(rng.random_range(1.5..3.0), rng.random_range(8.0..12.0));
        let goal = DVec2::new(rng.random_range(27.0..28.5), rng.random_range(8.0..12.0));
        let slant = rng.random_range(25f64..40.0).to_radians();
        let length = rng.random_range(10.0..14.0);
        let thick = rng.random_range(0.2..0.6);
        // Top end left of the bottom end: the goal's pull (+x) slides a robot down along it.
        let dir = DVec2::new(slant.sin(), -slant.cos());
        let centre = DVec2::new(
            rng.random_range(13.5..16.5),
            rng.random_range(7.0..9.5) - 0.5,
        );
        let top = centre - dir * length / 2.0;
        let bottom = centre + dir * length / 2.0;
        if top.y > bounds.max.y - 2.2 || bottom.y < 0.8 {
            continue;
        }
        let mut d = Draft::default();
        d.rect(
            f(centre),
            DVec2::new(length / 2.0, thick / 2.0),
            if flip {
                -dir.to_angle()
            } else {
                dir.to_angle()
            },
        );
        let (start, goal) = (f(start), f(goal));
        let Some(opt) = crate::world::shortest_path(&bounds, &d.shapes, r, start, goal) else {
            continue;
        };
        // The way round the far end: via a point just beyond it.
        let far = f(bottom + dir * (thick + r + 0.3));
        let far_way = (far - start).length() + (goal - far).length();
        if far_way < 1.05 * opt.length {
            continue;
        }
        // The first leg of the shortest way, and where on it the mover meets the robot: a
        // bar along the leg that moves across it slowly (slower than any planner's speed
        // cap near movers) and pushes the robot off it, then stops.
        let corner = opt.points.get(1).copied().unwrap_or(goal);
        let leg = (corner - start).normalize_or(DVec2::X);
        let meet = start + (corner - start) * rng.random_range(0.3..0.5);
        let half = DVec2::new(rng.random_range(2.0..3.0), 0.2);
        let m_speed = rng.random_range(0.2..0.28);
        let t_meet = (meet - start).length() + rng.random_range(-1.0..1.0);
        // Across the leg, from the near end's side toward the far end's.
        let mut push = leg.perp();
        if push.dot(f(bottom) - f(top)) < 0.0 {
            push = -push;
        }
        let contact = half.y + r + 0.3;
        let from = meet - push * (contact + m_speed * t_meet.max(1.0));
        let to = meet + push * rng.random_range(2.5..3.5);
        let bar = |c: DVec2| Shape::Rect {
            center: c,
            half_extents: half,
            angle: leg.to_angle(),
        };
        let clear_of_wall = |c: DVec2| {
            let g = Geom::new(&bar(c)).expect("valid bar");
            d.shapes
                .iter()
                .filter_map(Geom::new)
                .all(|o| o.gap(&g) > 1.2)
                && bar(c).aabb().min.cmpge(bounds.min + 0.8).all()
                && bar(c).aabb().max.cmple(bounds.max - 0.8).all()
        };
        let start_clear = Geom::new(&bar(from))
            .is_some_and(|g| g.separation(start).distance > r + 1.0)
            && Geom::new(&bar(to)).is_some_and(|g| g.separation(start).distance > r + 1.0)
            && Geom::new(&bar(to)).is_some_and(|g| g.separation(goal).distance > r + 1.0);
        if !clear_of_wall(from) || !clear_of_wall(to) || !start_clear {
            continue;
        }
        let mover = format!(
            "shape = \"rect\"\ncenter = [{:?}, {:?}]\nhalf_extents = [{:?}, {:?}]\nangle_deg = {:?}\npath = [[{:?}, {:?}], [{:?}, {:?}]]\nspeed = {:?}\nloop = false",
            mm(from.x),
            mm(from.y),
            mm(half.x),
            mm(half.y),
            mm(leg.to_angle().to_degrees()),
            mm(from.x),
            mm(from.y),
            mm(to.x),
            mm(to.y),
            mm(m_speed)
        );
        return write_scenario(
            &format!("Generated by `planner generate deviation --seed {seed}`: instance {index}."),
            &format!("deviation-{index:03}"),
            &format!(
                "Fig. 8: a wall slanted {:.0} deg, its near end {:.1} m shorter; a {:.1} m bar at {:.2} m/s pushes the robot off the first leg (seed {seed}, {draws} draw(s))",
                slant.to_degrees(),
                far_way - opt.length,
                2.0 * half.x,
                m_speed
            ),
            &bounds,
            start,
            goal,
            r,
            1.0,
            "max_time = 150.0",
            &d,
            &[mover],
        );
    }
}

/// The TOML text of `movers` instance `index` of the suite seeded with `seed`: section 4.3's
/// danger, a fast robot (1.5-3 m/s) that senses only 3-5 m around it, among 5-10 moving discs
/// (0.3-0.8 m, 0.4-1.5 m/s, bouncing off the world's bounds) that cross its way, come head-on
/// or chase it, with a few static obstacles.
/// Random world size, start, goal, sizes, speeds and headings; drawn again until the static
/// scene is solvable for the disc, no mover starts within 3 m of the start or 1.5 m of the
/// goal, and no two movers overlap.
pub fn movers(seed: u64, index: u32) -> String {
    let mut rng = rng_for(seed, index, 0x30fe);
    let r = RADIUS;
    let mut draws = 0;
    loop {
        draws += 1;
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(
                mm(rng.random_range(24.0..32.0)),
                mm(rng.random_range(16.0..22.0)),
            ),
        };
        let (w, h) = (bounds.max.x, bounds.max.y);
        let start = DVec2::new(
            rng.random_range(1.5..3.0),
            rng.random_range(0.3 * h..0.7 * h),
        );
        let goal = DVec2::new(
            rng.random_range(w - 3.0..w - 1.5),
            rng.random_range(0.3 * h..0.7 * h),
        );
        let max_speed = mm(rng.random_range(1.5..3.0));
        let range = mm(rng.random_range(3.0..5.0));
        let mut d = Draft::default();
        let n_static = rng.random_range(0..=4);
        d.clutter(
            &mut rng,
            &bounds,
            n_static,
            &[(start, r + 1.5), (goal, r + 1.5)],
        );
        if crate::world::shortest_path(&bounds, &d.shapes, r, start, goal).is_none() {
            continue;
        }
        let line = (goal - start).normalize_or(DVec2::X);
        let n_movers = rng.random_range(5..=10);
        let mut discs: Vec<(DVec2, f64)> = Vec::new();
        let mut text = Vec::new();
        let mut kinds = [0usize; 3];
        for _ in 0..n_movers * 8 {
            if discs.len() >= n_movers {
                break;
            }
            let radius = rng.random_range(0.3..0.8);
            // Somewhere along the way, off to a side.
            let along = start + (goal - start) * rng.random_range(0.15..0.95);
            let c = along + line.perp() * rng.random_range(-0.4 * h..0.4 * h);
            let speed = rng.random_range(0.4..1.5);
            let kind = rng.random_range(0..3);
            let heading = match kind {
                // Across the way, toward the line.
                0 => {
                    let side = (along - c).normalize_or(line.perp());
                    side.rotate(DVec2::from_angle(rng.random_range(-0.5..0.5)))
                }
                // Head-on, toward the start.
                1 => (-line).rotate(DVec2::from_angle(rng.random_range(-0.4..0.4))),
                // Chasing, toward the goal.
                _ => line.rotate(DVec2::from_angle(rng.random_range(-0.4..0.4))),
            };
            let c = DVec2::new(mm(c.x), mm(c.y));
            let radius = mm(radius);
            let inside = c.cmpge(bounds.min + radius + 0.3).all()
                && c.cmple(bounds.max - radius - 0.3).all();
            let clear = inside
                && (c - start).length() > radius + r + 3.0
                && (c - goal).length() > radius + r + 1.5
                && discs
                    .iter()
                    .all(|&(o, or)| (o - c).length() > or + radius + 0.5)
                && d.clearance(&bounds, c, radius) > 0.3;
            if !clear {
                continue;
            }
            let v = heading * speed;
            discs.push((c, radius));
            kinds[kind] += 1;
            text.push(format!(
                "shape = \"circle\"\ncenter = [{:?}, {:?}]\nradius = {radius:?}\nvelocity = [{:?}, {:?}]",
                c.x,
                c.y,
                mm(v.x),
                mm(v.y)
            ));
        }
        if discs.len() < 5 {
            continue;
        }
        return write_scenario(
            &format!("Generated by `planner generate movers --seed {seed}`: instance {index}."),
            &format!("movers-{index:03}"),
            &format!(
                "Section 4.3: a robot at {max_speed} m/s sensing {range} m among {} moving discs ({} crossing, {} head-on, {} chasing) and {} static obstacles (seed {seed}, {draws} draw(s))",
                discs.len(),
                kinds[0],
                kinds[1],
                kinds[2],
                d.shapes.len()
            ),
            &bounds,
            start,
            goal,
            r,
            max_speed,
            &format!("max_time = 120.0\n\n[sensor]\nrange = {range:?}"),
            &d,
            &text,
        );
    }
}

/// The disc the class generators write: every footprint of the `differential` suite fits
/// inside it (its covering circle at most this radius), so a scene's start and goal stay free
/// at any heading.
pub(super) const DISC: f64 = 0.25;

/// A U-shaped trap open toward the start, across the line to the goal, at a random place, size
/// and angle, with up to four circles of clutter; drawn again until the disc of radius `DISC`
/// is clear at both ends and can reach the goal (the `differential` suite's trap scenes).
pub(super) fn trap(rng: &mut ChaCha8Rng) -> String {
    let r = DISC;
    loop {
        let size = DVec2::new(rng.random_range(20.0..30.0), rng.random_range(16.0..24.0));
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: size,
        };
        let start = DVec2::new(2.0, mm(size.y * rng.random_range(0.35..0.65)));
        let goal = DVec2::new(mm(size.x - 2.0), mm(size.y * rng.random_range(0.35..0.65)));
        let along = (goal - start).normalize();
        let across = along.perp();
        let at = start + (goal - start) * rng.random_range(0.4..0.6);
        let (depth, width, thick) = (
            rng.random_range(2.0..4.5),
            rng.random_range(2.5..6.0),
            rng.random_range(0.15..0.5),
        );
        let angle = along.to_angle();
        let mut d = Draft::default();
        // The bottom, across the line, and the two arms toward the start.
        d.rect(at, DVec2::new(thick, width), angle);
        for side in [1.0, -1.0] {
            d.rect(
                at - along * (depth - thick) * 0.5 + across * (width - thick) * side,
                DVec2::new(depth * 0.5, thick),
                angle,
            );
        }
        for _ in 0..rng.random_range(0..5) {
            let c = DVec2::new(
                rng.random_range(1.0..size.x - 1.0),
                rng.random_range(1.0..size.y - 1.0),
            );
            let cr = rng.random_range(0.2..0.8);
            if (c - start).length() > cr + 1.0 && (c - goal).length() > cr + 1.0 {
                d.circle(c, cr);
            }
        }
        if d.clearance(&bounds, start, r) <= 0.0
            || d.clearance(&bounds, goal, r) <= 0.0
            || crate::world::shortest_path(&bounds, &d.shapes, r, start, goal).is_none()
        {
            continue;
        }
        return write_scenario(
            "A trap of the differential suite.",
            "trap",
            "trap",
            &bounds,
            start,
            goal,
            r,
            1.0,
            "max_time = 200.0",
            &d,
            &[],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Scenario;

    fn parse(text: &str) -> Scenario {
        Scenario::parse(text, std::path::Path::new("g.toml"))
            .unwrap_or_else(|e| panic!("{e}\n{text}"))
    }

    #[test]
    fn near_goal_instances_put_the_goal_within_rho0_and_are_solvable() {
        for i in 0..8 {
            let a = near_goal(1, i);
            assert_eq!(a, near_goal(1, i), "deterministic");
            let s = parse(&a);
            assert!(s.optimal_length().is_some(), "instance {i} solvable");
            let kind = NEAR_GOAL_KINDS[i as usize % 4];
            assert!(a.contains(&format!("({kind})")), "{a}");
        }
    }

    #[test]
    fn tight_goal_instances_leave_centimetres_and_are_solvable() {
        for i in 0..12 {
            let a = tight_goal(1, i);
            assert_eq!(a, tight_goal(1, i), "deterministic");
            let s = parse(&a);
            assert!(s.optimal_length().is_some(), "instance {i} solvable");
            let kind = NEAR_GOAL_KINDS[i as usize % 4];
            assert!(a.contains(&format!("({kind})")), "{a}");
            let statics: Vec<Shape> = s.obstacles.iter().map(|o| o.shape.clone()).collect();
            let c = Environment::new(s.bounds, statics)
                .nearest(s.robot.goal, 5.0)
                .map_or(f64::INFINITY, |(_, sep)| sep.distance)
                - s.robot.radius;
            assert!(
                (TIGHT_GOAL_CLEARANCE.start - 0.002..TIGHT_GOAL_CLEARANCE.end + 0.002).contains(&c),
                "instance {i}: {c}"
            );
        }
    }

    #[test]
    fn fast_thin_and_deviation_are_deterministic_and_valid() {
        for i in 0..4 {
            let a = fast_thin(1, i);
            assert_eq!(a, fast_thin(1, i));
            let s = parse(&a);
            assert!((3.0..=5.0).contains(&s.robot.max_speed));
            let b = deviation(1, i);
            assert_eq!(b, deviation(1, i));
            let s = parse(&b);
            assert_eq!(s.obstacles.iter().filter(|o| o.is_moving()).count(), 1);
        }
    }
}
