//! A planar laser scanner against the true world: the ray casting a `kind = "laser"` sensor
//! is built on (issue 26), shared by `planner plan` and `sensor-sim` once the scan is wired.
//!
//! [`LaserSpec`] is the scanner as ROS's `sensor_msgs/LaserScan` describes it: `beams` rays
//! from `angle_min` to `angle_max` (a field of view centred on the robot's heading, the rest
//! unseen), each reporting the range to the first thing it hits between `range_min` and
//! `range_max`, from a mount point in the robot frame, with seeded Gaussian range noise.
//! [`Laser`] casts them against the walls of the world, the static shapes (through a uniform
//! grid walked cell by cell along each ray, so that a map of thousands of rectangles costs
//! the cells a ray crosses, not the rectangles) and the movers where they are this step. A
//! beam sees nothing behind the first hit. A scan allocates nothing: the buffers are sized
//! when the laser is made.

use glam::DVec2;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::world::{Bounds, Geom, GridIndex};

/// Most beams a scan carries (the bus's scan sample holds this many).
pub const MAX_BEAMS: usize = 2048;

/// A scanner's geometry and noise, as a scenario's `[sensor]` gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserSpec {
    /// Rays per scan, 1 to [`MAX_BEAMS`].
    pub beams: usize,
    /// The field of view, centred on the heading (rad), in (0, 2 pi].
    pub fov: f64,
    /// Ranges below this are not reported (m).
    pub range_min: f64,
    /// The beams' length (m): a beam that hits nothing within it reports `range_max`.
    pub range_max: f64,
    /// The standard deviation of the Gaussian range noise (m).
    pub noise_std: f64,
    /// The scanner's position in the robot frame (x forward, m).
    pub mount: DVec2,
}

impl LaserSpec {
    /// The BARN challenge's Jackal laser: 720 beams over 270 degrees, 30 m, 1 mm of noise,
    /// 0.12 m ahead of the centre.
    pub fn jackal() -> LaserSpec {
        LaserSpec {
            beams: 720,
            fov: 270f64.to_radians(),
            range_min: 0.1,
            range_max: 30.0,
            noise_std: 0.001,
            mount: DVec2::new(0.12, 0.0),
        }
    }

    /// Checks every field; the error names the field (as the scenario spells it) and the rule.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !(1..=MAX_BEAMS).contains(&self.beams) {
            return Err((
                "beams",
                format!("must be 1 to {MAX_BEAMS}, found {}", self.beams),
            ));
        }
        if !(self.fov.is_finite() && self.fov > 0.0 && self.fov <= std::f64::consts::TAU + 1e-9) {
            return Err((
                "fov_deg",
                format!(
                    "must be in (0, 360] degrees, found {}",
                    self.fov.to_degrees()
                ),
            ));
        }
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return Err((
                "range_min",
                format!("must be a finite number >= 0, found {}", self.range_min),
            ));
        }
        if !(self.range_max.is_finite() && self.range_max > self.range_min) {
            return Err((
                "range",
                format!(
                    "must be finite and exceed range_min ({}), found {}",
                    self.range_min, self.range_max
                ),
            ));
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return Err((
                "noise_std",
                format!("must be a finite number >= 0, found {}", self.noise_std),
            ));
        }
        if !self.mount.is_finite() {
            return Err(("mount", "must be two finite numbers".into()));
        }
        Ok(())
    }

    /// Where the beams start from the robot at `position` facing `heading`: the mount.
    pub fn origin(&self, position: DVec2, heading: f64) -> DVec2 {
        position + DVec2::from_angle(heading).rotate(self.mount)
    }

    /// The unit direction of beam `k` from a robot facing `heading`.
    pub fn direction(&self, heading: f64, k: usize) -> DVec2 {
        DVec2::from_angle(heading + self.angle_min() + self.angle_increment() * k as f64)
    }

    /// The first beam's angle from the heading (`angle_min`, rad).
    pub fn angle_min(&self) -> f64 {
        -0.5 * self.fov
    }

    /// The last beam's angle from the heading (`angle_max`, rad).
    pub fn angle_max(&self) -> f64 {
        self.angle_min() + self.angle_increment() * (self.beams - 1) as f64
    }

    /// The angle between two beams (`angle_increment`, rad): the field of view over the beams,
    /// less one where it is a whole turn (the last beam is not the first again).
    pub fn angle_increment(&self) -> f64 {
        let full = self.fov >= std::f64::consts::TAU - 1e-9;
        let gaps = if full || self.beams == 1 {
            self.beams
        } else {
            self.beams - 1
        };
        self.fov / gaps.max(1) as f64
    }
}

/// One scan as a planner receives it: `sensor_msgs/LaserScan`'s geometry in its `f32` fields
/// (as the bus carries them, so that `planner plan` and the process stack read the same
/// numbers), the pose it was taken from, its time and its ranges. The planner side knows a
/// scan only through this.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scan<'a> {
    /// When it was taken (s).
    pub time: f64,
    /// The robot's centre when it was taken.
    pub position: DVec2,
    /// The robot's heading when it was taken (rad).
    pub heading: f64,
    /// The scanner's position in the robot frame (x forward, m).
    pub mount: DVec2,
    /// The first beam's angle from the heading (rad).
    pub angle_min: f32,
    /// The angle between two beams (rad).
    pub angle_increment: f32,
    /// Ranges at or below this are not hits (m).
    pub range_min: f32,
    /// Ranges at or above this are not hits (m).
    pub range_max: f32,
    /// Each beam's range (m), `range_max` where it hit nothing.
    pub ranges: &'a [f32],
}

impl<'a> Scan<'a> {
    /// The scan a laser of `spec` took from `position` facing `heading` at `time`, with the
    /// first `spec.beams` of `ranges`.
    pub fn of(
        spec: &LaserSpec,
        time: f64,
        position: DVec2,
        heading: f64,
        ranges: &'a [f32],
    ) -> Scan<'a> {
        Scan {
            time,
            position,
            heading,
            mount: spec.mount,
            angle_min: spec.angle_min() as f32,
            angle_increment: spec.angle_increment() as f32,
            range_min: spec.range_min as f32,
            range_max: spec.range_max as f32,
            ranges: &ranges[..spec.beams.min(ranges.len())],
        }
    }

    /// The last beam's angle from the heading (`angle_max`, rad).
    pub fn angle_max(&self) -> f64 {
        f64::from(self.angle_min)
            + f64::from(self.angle_increment) * self.ranges.len().saturating_sub(1) as f64
    }

    /// Where the beams start: the mount, in the world.
    pub fn origin(&self) -> DVec2 {
        self.position + DVec2::from_angle(self.heading).rotate(self.mount)
    }

    /// The unit direction of beam `k` in the world.
    pub fn direction(&self, k: usize) -> DVec2 {
        DVec2::from_angle(
            self.heading + f64::from(self.angle_min) + f64::from(self.angle_increment) * k as f64,
        )
    }

    /// Whether beam `k`'s range is a hit: short of `range_max` and beyond `range_min`.
    pub fn is_hit(&self, k: usize) -> bool {
        let r = self.ranges[k];
        r < self.range_max - 1e-6 && r > self.range_min + 1e-6
    }

    /// Whether beam `k` saw something nearer than it can measure (its range is `range_min`).
    pub fn is_too_near(&self, k: usize) -> bool {
        self.ranges[k] <= self.range_min + 1e-6
    }

    /// Every beam's direction and hit in the world, into `out` (cleared first; nothing is
    /// allocated once it has grown to the scan's size): worked out once a scan for all who
    /// read it (the obstacle layer, the tracker).
    pub fn beams_into(&self, out: &mut Vec<Beam>) {
        let origin = self.origin();
        out.clear();
        out.extend((0..self.ranges.len()).map(|k| {
            let dir = self.direction(k);
            let hit = self
                .is_hit(k)
                .then(|| origin + dir * f64::from(self.ranges[k]));
            Beam { dir, hit }
        }));
    }
}

/// One beam of a scan in the world ([`Scan::beams_into`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beam {
    /// Its unit direction ([`Scan::direction`]).
    pub dir: DVec2,
    /// Where it hit, if it hit ([`Scan::is_hit`]).
    pub hit: Option<DVec2>,
}

/// A laser over a static world: its walls and shapes indexed once.
#[derive(Debug, Clone)]
pub struct Laser {
    spec: LaserSpec,
    bounds: Bounds,
    statics: Vec<Geom>,
    index: GridIndex,
    noise: Option<Normal<f64>>,
    /// Per static shape, the beam that last tested it (so that one spanning several cells is
    /// cast once a beam).
    tested: Vec<u32>,
}

/// The cell of a laser's spatial index (m).
const INDEX_CELL: f64 = 1.0;

impl Laser {
    /// A laser of `spec` in a world of `bounds` and `statics`.
    pub fn new(spec: LaserSpec, bounds: Bounds, statics: Vec<Geom>) -> Laser {
        let index = GridIndex::new(statics.iter().map(Geom::aabb).collect(), INDEX_CELL);
        let noise = (spec.noise_std > 0.0)
            .then(|| Normal::new(0.0, spec.noise_std).ok())
            .flatten();
        Laser {
            spec,
            bounds,
            tested: vec![u32::MAX; statics.len()],
            statics,
            index,
            noise,
        }
    }

    /// Its geometry.
    pub fn spec(&self) -> &LaserSpec {
        &self.spec
    }

    /// One scan from the robot at `position`, facing `heading`, with `movers` where they are
    /// now, into `ranges` (its first `spec.beams` entries; a longer slice keeps the rest): each
    /// beam's range to the first hit, `range_max` where nothing is within it, noise added and
    /// the result clamped to `[range_min, range_max]`. Allocates nothing.
    // `movers` is cloned once a beam (a slice or a cheap iterator over the step's movers).
    #[allow(clippy::needless_pass_by_value)]
    pub fn scan<'g, M>(
        &mut self,
        position: DVec2,
        heading: f64,
        movers: M,
        rng: &mut impl Rng,
        ranges: &mut [f32],
    ) where
        M: IntoIterator<Item = &'g Geom> + Clone,
    {
        let s = self.spec;
        let origin = s.origin(position, heading);
        for (k, out) in ranges.iter_mut().take(s.beams).enumerate() {
            let dir = s.direction(heading, k);
            let hit = self.cast(origin, dir, k as u32, movers.clone());
            let noisy = match &self.noise {
                Some(n) if hit < s.range_max => hit + n.sample(rng),
                _ => hit,
            };
            *out = noisy.clamp(s.range_min, s.range_max) as f32;
        }
    }

    /// The range along the unit `dir` from `origin` to the first wall, static shape or mover,
    /// `range_max` when none is within it (exact, no noise); `beam` tags the shapes tested.
    pub fn cast<'g>(
        &mut self,
        origin: DVec2,
        dir: DVec2,
        beam: u32,
        movers: impl IntoIterator<Item = &'g Geom>,
    ) -> f64 {
        let max = self.spec.range_max;
        let mut best = wall_hit(&self.bounds, origin, dir).min(max);
        for g in movers {
            if let Some(t) = g.ray_hit_fast(origin, dir, best) {
                best = best.min(t);
            }
        }
        let (statics, tested) = (&self.statics, &mut self.tested);
        self.index.walk_ray(origin, dir, best, |items, exit| {
            for &i in items {
                let i = i as usize;
                if tested[i] == beam {
                    continue;
                }
                tested[i] = beam;
                if let Some(t) = statics[i].ray_hit_fast(origin, dir, best) {
                    best = best.min(t);
                }
            }
            // A hit before the cell's far side is the first: no farther cell can beat it.
            best > exit
        });
        best
    }
}

/// The distance along the unit `dir` from `origin` to the world's walls (the inside of the
/// bounds): 0 from outside.
fn wall_hit(b: &Bounds, origin: DVec2, dir: DVec2) -> f64 {
    if !(origin.cmpge(b.min).all() && origin.cmple(b.max).all()) {
        return 0.0;
    }
    let mut t = f64::INFINITY;
    for (o, d, lo, hi) in [
        (origin.x, dir.x, b.min.x, b.max.x),
        (origin.y, dir.y, b.min.y, b.max.y),
    ] {
        if d > 1e-15 {
            t = t.min((hi - o) / d);
        } else if d < -1e-15 {
            t = t.min((lo - o) / d);
        }
    }
    t.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Shape;
    use rand::SeedableRng;

    fn world() -> Bounds {
        Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(20.0, 10.0),
        }
    }

    fn exact(beams: usize, fov_deg: f64) -> LaserSpec {
        LaserSpec {
            beams,
            fov: fov_deg.to_radians(),
            range_min: 0.0,
            range_max: 30.0,
            noise_std: 0.0,
            mount: DVec2::ZERO,
        }
    }

    fn geoms(shapes: &[Shape]) -> Vec<Geom> {
        shapes.iter().filter_map(Geom::new).collect()
    }

    #[test]
    fn beams_hit_a_circle_a_rectangle_a_grid_cell_and_the_walls_at_their_closed_form_ranges() {
        let shapes = [
            Shape::Circle {
                center: DVec2::new(8.0, 5.0),
                radius: 1.0,
            },
            Shape::Rect {
                center: DVec2::new(5.0, 8.0),
                half_extents: DVec2::new(2.0, 0.5),
                angle: 0.0,
            },
            // A map cell: 0.05 m square, at (4.975-5.025, 2.0-2.05).
            Shape::Rect {
                center: DVec2::new(5.0, 2.025),
                half_extents: DVec2::splat(0.025),
                angle: 0.0,
            },
        ];
        let mut laser = Laser::new(exact(4, 360.0), world(), geoms(&shapes));
        let x = DVec2::new(5.0, 5.0);
        // From heading 0, beams at -180, -90, 0 and 90 degrees (angle_min = -fov / 2).
        let mut r = [0f32; 4];
        laser.scan(
            x,
            0.0,
            &[],
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(1),
            &mut r,
        );
        assert!((r[0] - 5.0).abs() < 1e-6, "the wall at x = 0: {}", r[0]);
        // Straight down through the cell's middle: it hits the cell's top at y = 2.05.
        assert!((r[1] - 2.95).abs() < 1e-6, "the cell's top: {}", r[1]);
        assert!(
            (r[2] - 2.0).abs() < 1e-6,
            "the circle's near side: {}",
            r[2]
        );
        assert!(
            (r[3] - 2.5).abs() < 1e-6,
            "the rectangle's lower face: {}",
            r[3]
        );
        // A beam at an angle to the circle: the closed-form chord entry.
        let dir = DVec2::from_angle(0.3);
        let oc = DVec2::new(8.0, 5.0) - x;
        let b = oc.dot(dir);
        let t = b - (b * b - oc.length_squared() + 1.0).sqrt();
        assert!((laser.cast(x, dir, 9, &[]) - t).abs() < 1e-9);
    }

    #[test]
    fn nothing_is_seen_behind_the_first_hit_nor_outside_the_field_of_view() {
        // Two circles on one line: the far one is hidden by the near one.
        let shapes = [
            Shape::Circle {
                center: DVec2::new(9.0, 5.0),
                radius: 0.5,
            },
            Shape::Circle {
                center: DVec2::new(15.0, 5.0),
                radius: 2.0,
            },
        ];
        let mut laser = Laser::new(exact(1, 1.0), world(), geoms(&shapes));
        let x = DVec2::new(5.0, 5.0);
        assert!((laser.cast(x, DVec2::X, 0, &[]) - 3.5).abs() < 1e-9);
        // 270 degrees centred on the heading: with the robot facing +x, a circle right behind
        // it is in no beam; facing it, it is.
        let behind = [Shape::Circle {
            center: DVec2::new(3.0, 5.0),
            radius: 0.5,
        }];
        let mut laser = Laser::new(exact(720, 270.0), world(), geoms(&behind));
        let spec = *laser.spec();
        assert!((spec.angle_max() - 135f64.to_radians()).abs() < 1e-9);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut r = vec![0f32; 720];
        laser.scan(x, 0.0, &[], &mut rng, &mut r);
        let scan = Scan::of(&spec, 0.0, x, 0.0, &r);
        assert!((scan.angle_max() - spec.angle_max()).abs() < 1e-6);
        let saw = |r: &[f32]| r.iter().any(|&v| (v - 1.5).abs() < 0.05);
        assert!(!saw(&r), "behind the robot, outside the field of view");
        laser.scan(x, std::f64::consts::PI, &[], &mut rng, &mut r);
        assert!(saw(&r), "facing it");
    }

    #[test]
    fn movers_are_seen_where_they_are_and_the_noise_is_seeded_and_clamped() {
        let mut laser = Laser::new(
            LaserSpec {
                noise_std: 0.01,
                range_min: 0.1,
                ..exact(3, 90.0)
            },
            world(),
            Vec::new(),
        );
        let mover = geoms(&[Shape::Circle {
            center: DVec2::new(7.0, 5.0),
            radius: 0.5,
        }]);
        let x = DVec2::new(5.0, 5.0);
        let (mut a, mut b) = ([0f32; 3], [0f32; 3]);
        let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut r2 = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        laser.scan(x, 0.0, &mover, &mut r1, &mut a);
        laser.scan(x, 0.0, &mover, &mut r2, &mut b);
        assert_eq!(a, b, "the same seed, the same scan");
        assert!((a[1] - 1.5).abs() < 0.05, "the mover ahead: {}", a[1]);
        assert_ne!(a[1], 1.5, "with noise");
        // Against a wall closer than range_min: clamped up to it.
        let mut near = [0f32; 3];
        laser.scan(DVec2::new(19.95, 5.0), 0.0, &[], &mut r1, &mut near);
        assert!(near[1] >= 0.1 - 1e-6 && near[1] < 0.2, "{}", near[1]);
    }

    #[test]
    fn a_map_of_many_cells_is_cast_through_its_index_as_by_testing_every_shape() {
        use rand::Rng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let cells: Vec<Shape> = (0..3000)
            .map(|_| Shape::Rect {
                center: DVec2::new(rng.random_range(0.5..19.5), rng.random_range(0.5..9.5)),
                half_extents: DVec2::splat(0.025),
                angle: 0.0,
            })
            .collect();
        let statics = geoms(&cells);
        let mut laser = Laser::new(exact(360, 360.0), world(), statics.clone());
        let x = DVec2::new(10.0, 5.0);
        for k in 0..360 {
            let dir = DVec2::from_angle(k as f64 * std::f64::consts::TAU / 360.0);
            let brute = statics
                .iter()
                .filter_map(|g| g.ray_hit_fast(x, dir, 30.0))
                .fold(wall_hit(&world(), x, dir), f64::min);
            assert_eq!(laser.cast(x, dir, k, &[]), brute, "beam {k}");
        }
    }

    #[test]
    fn the_closed_form_casts_equal_parry_s() {
        use rand::Rng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut compared = 0;
        for _ in 0..2000 {
            let c = DVec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            let shape = if rng.random_bool(0.5) {
                Shape::Circle {
                    center: c,
                    radius: rng.random_range(0.05..1.5),
                }
            } else {
                Shape::Rect {
                    center: c,
                    half_extents: DVec2::new(
                        rng.random_range(0.02..1.5),
                        rng.random_range(0.02..1.5),
                    ),
                    angle: rng.random_range(-3.2..3.2),
                }
            };
            let g = Geom::new(&shape).expect("valid");
            let o = DVec2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
            // Half the rays aimed near the shape, so that many hit.
            let dir = if rng.random_bool(0.5) {
                DVec2::from_angle((c - o).to_angle() + rng.random_range(-0.3..0.3))
            } else {
                DVec2::from_angle(rng.random_range(0.0..std::f64::consts::TAU))
            };
            let max = rng.random_range(0.5..10.0);
            match (g.ray_hit(o, dir, max), g.ray_hit_fast(o, dir, max)) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() < 1e-9, "{shape:?} {o} {dir}: {a} vs {b}");
                    compared += 1;
                }
                (None, None) => {}
                other => panic!("{shape:?} {o} {dir} {max}: {other:?}"),
            }
        }
        assert!(compared > 300, "{compared}");
    }

    #[test]
    fn bad_specs_name_the_field_and_the_rule() {
        let ok = LaserSpec::jackal();
        assert!(ok.validate().is_ok());
        let cases = [
            (LaserSpec { beams: 0, ..ok }, "beams"),
            (LaserSpec { beams: 4096, ..ok }, "beams"),
            (LaserSpec { fov: 0.0, ..ok }, "fov_deg"),
            (LaserSpec { fov: 7.0, ..ok }, "fov_deg"),
            (
                LaserSpec {
                    range_min: -1.0,
                    ..ok
                },
                "range_min",
            ),
            (
                LaserSpec {
                    range_max: 0.05,
                    ..ok
                },
                "range",
            ),
            (
                LaserSpec {
                    noise_std: f64::NAN,
                    ..ok
                },
                "noise_std",
            ),
            (
                LaserSpec {
                    mount: DVec2::new(f64::INFINITY, 0.0),
                    ..ok
                },
                "mount",
            ),
        ];
        for (spec, field) in cases {
            let (f, rule) = spec.validate().expect_err(field);
            assert_eq!(f, field, "{rule}");
            assert!(!rule.is_empty());
        }
    }
}
