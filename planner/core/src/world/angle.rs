//! Bearings at a laser's rate: an arctangent within [`ATAN2_ERROR`] of the standard one at a
//! fraction of its cost, and the exact wrap and rounding the perception's beam lookups use
//! without the library calls (`fmod`, `round`) that a baseline x86-64 build makes of them.
//!
//! The perception asks for the bearing of a point thousands of times a scan only to know which
//! beam points at it (beams are 0.0066 rad apart for the challenge's laser), or which beams
//! can pass near it: an error of a few 1e-8 rad never changes the answer, and where it could
//! (a point within [`BEARING_SLACK`] of half way between two beams) the caller asks the
//! standard arctangent instead, so that the answers are those of `f64::atan2` exactly.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The largest error of [`atan2`] (rad), over every direction (the fitted polynomial's
/// maximum on `[0, 1]` is 4.1e-8; the test samples a million directions against it).
pub const ATAN2_ERROR: f64 = 5e-8;

/// How far from a beam boundary a bearing from [`atan2`] must be for its beam to be the one
/// the standard arctangent gives (rad): twenty times [`ATAN2_ERROR`], which also covers the
/// rounding of the sums around it.
pub const BEARING_SLACK: f64 = 1e-6;

/// `atan(z) / z` as a polynomial in `z^2` on `[0, 1]` (least squares on Chebyshev nodes).
const ATAN: [f64; 8] = [
    0.999_999_436_706_916_3,
    -0.333_301_060_295_085_9,
    0.199_485_007_086_701_75,
    -0.139_157_571_988_771_13,
    0.096_561_330_565_587_94,
    -0.056_061_391_676_183_375,
    0.021_945_309_816_501_987,
    -0.004_072_933_151_470_365,
];

/// The angle of `(x, y)` in `[-pi, pi]`, as `y.atan2(x)` within [`ATAN2_ERROR`] (0 at the
/// origin).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if den == 0.0 || den.is_nan() || num.is_nan() {
        return if den == 0.0 { 0.0 } else { y.atan2(x) };
    }
    let z = num / den;
    // Estrin's scheme: a shorter chain of dependent operations than Horner's.
    let z2 = z * z;
    let z4 = z2 * z2;
    let z8 = z4 * z4;
    let c = &ATAN;
    let lo = (c[0] + c[1] * z2) + (c[2] + c[3] * z2) * z4;
    let hi = (c[4] + c[5] * z2) + (c[6] + c[7] * z2) * z4;
    let p = lo + hi * z8;
    let mut a = z * p;
    if ay > ax {
        a = FRAC_PI_2 - a;
    }
    if x.is_sign_negative() {
        a = PI - a;
    }
    if y.is_sign_negative() { -a } else { a }
}

/// `a.rem_euclid(TAU)`, bit for bit, without the division for `a` in `(-TAU, 2 TAU)`: in
/// `[TAU, 2 TAU)` the difference is exact (Sterbenz), below zero the same sum as `rem_euclid`.
#[inline]
pub fn rem_tau(a: f64) -> f64 {
    if a >= 0.0 {
        if a < TAU {
            a
        } else if a < 2.0 * TAU {
            a - TAU
        } else {
            a.rem_euclid(TAU)
        }
    } else if a > -TAU {
        a + TAU
    } else {
        a.rem_euclid(TAU)
    }
}

/// `x.round()`, bit for bit, for `x` in `[0, 2^52)`, without the library call (the integer
/// part is exact there, and so is the fraction); other `x` go to `f64::round`.
#[inline]
pub fn round_nonneg(x: f64) -> f64 {
    if (0.0..4_503_599_627_370_496.0).contains(&x) {
        let t = x as i64 as f64;
        if x - t >= 0.5 { t + 1.0 } else { t }
    } else {
        x.round()
    }
}

/// The beams of a scan, to find the one toward a point: `round(rem_tau(angle - heading -
/// angle_min) / increment)`, where `angle` is the point's `to_angle()` from the laser,
/// exactly as computed with the standard arctangent.
#[derive(Debug, Clone, Copy, Default)]
pub struct BeamLookup {
    heading: f64,
    angle_min: f64,
    increment: f64,
    /// Beams a radian (the fast path's; the exact one divides).
    per_rad: f64,
}

impl BeamLookup {
    /// The beams of a scan from a laser facing `heading`, the first at `angle_min` from it,
    /// `increment` apart (positive).
    pub fn new(heading: f64, angle_min: f64, increment: f64) -> BeamLookup {
        BeamLookup {
            heading,
            angle_min,
            increment,
            per_rad: 1.0 / increment,
        }
    }

    /// The beam index toward `rel` (from the laser), as a float (it may lie past the last
    /// beam, up to a whole turn): from [`atan2`] when its bearing is at least
    /// [`BEARING_SLACK`] from half way between two beams and from the wrap, else from the
    /// standard arctangent.
    #[inline]
    pub fn index(&self, rel: glam::DVec2) -> f64 {
        let bearing = rem_tau(atan2(rel.y, rel.x) - self.heading - self.angle_min);
        let k = bearing * self.per_rad;
        // In [0, a turn's beams): the integer part and the fraction.
        let t = k as i64 as f64;
        let f = k - t;
        if bearing > BEARING_SLACK
            && bearing < TAU - BEARING_SLACK
            && (f - 0.5).abs() * self.increment > 2.0 * BEARING_SLACK
        {
            // Half way between two beams is far: the standard bearing rounds the same way.
            if f > 0.5 { t + 1.0 } else { t }
        } else {
            round_nonneg(self.exact(rel))
        }
    }

    /// Where `rel` lies among the beams, `rem_tau(angle - heading - angle_min) / increment`
    /// (up to a whole turn), as the standard arctangent puts it where it matters: the floor
    /// of the answer and its order against every whole number are the standard one's (from
    /// [`atan2`] when at least [`BEARING_SLACK`] from a beam and from the wrap, else from the
    /// standard arctangent).
    #[inline]
    pub fn position(&self, rel: glam::DVec2) -> f64 {
        let bearing = rem_tau(atan2(rel.y, rel.x) - self.heading - self.angle_min);
        let k = bearing * self.per_rad;
        let f = k - k as i64 as f64;
        if bearing > BEARING_SLACK
            && bearing < TAU - BEARING_SLACK
            && f.min(1.0 - f) * self.increment > 2.0 * BEARING_SLACK
        {
            k
        } else {
            self.exact(rel)
        }
    }

    /// The standard arctangent's beam position.
    fn exact(&self, rel: glam::DVec2) -> f64 {
        rem_tau(rel.to_angle() - self.heading - self.angle_min) / self.increment
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A million directions at all scales, the axes and the diagonals: within the bound.
    #[test]
    fn atan2_is_within_its_bound_everywhere() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut worst = 0.0f64;
        let mut check = |y: f64, x: f64| {
            let e = (atan2(y, x) - y.atan2(x)).abs();
            worst = worst.max(e);
            assert!(e <= ATAN2_ERROR, "atan2({y}, {x}): off by {e}");
        };
        for _ in 0..1_000_000 {
            let a = rng.random_range(-PI..PI);
            let r = 10f64.powf(rng.random_range(-6.0..4.0));
            check(r * a.sin(), r * a.cos());
        }
        for (y, x) in [
            (0.0, 1.0),
            (1.0, 0.0),
            (0.0, -1.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1.0, -1.0),
            (-1.0, 1.0),
            (1e-300, 1.0),
            (1.0, 1e-300),
        ] {
            check(y, x);
        }
        assert!(worst > 0.0 && worst < 4.2e-8, "{worst}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
    }

    #[test]
    fn rem_tau_and_round_nonneg_are_the_standard_ones_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        for _ in 0..1_000_000 {
            let a = rng.random_range(-3.0 * TAU..4.0 * TAU);
            assert_eq!(rem_tau(a).to_bits(), a.rem_euclid(TAU).to_bits(), "{a}");
            let x = rng.random_range(0.0..2000.0);
            assert_eq!(round_nonneg(x).to_bits(), x.round().to_bits(), "{x}");
        }
        for a in [
            0.0,
            -0.0,
            TAU,
            -TAU,
            2.0 * TAU,
            -1e-300,
            TAU - 1e-15,
            f64::NAN,
        ] {
            assert_eq!(rem_tau(a).to_bits(), a.rem_euclid(TAU).to_bits(), "{a}");
        }
        for x in [
            0.0,
            0.5,
            1.5,
            2.5,
            0.499_999_999_999_999_94,
            1e17,
            -0.5,
            -2.5,
        ] {
            assert_eq!(round_nonneg(x).to_bits(), x.round().to_bits(), "{x}");
        }
    }

    /// The beam index of points all round, near beam boundaries too, is the standard one.
    #[test]
    fn beam_index_is_the_standard_arctangents() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let increment = f64::from((270f32).to_radians() / 719.0);
        let mut near = 0;
        for _ in 0..500_000 {
            let heading = rng.random_range(-10.0..10.0);
            let angle_min = -0.5 * f64::from((270f32).to_radians());
            let first = heading + angle_min;
            // Half of them a hair from half way between two beams.
            let a = if rng.random_bool(0.5) {
                let k = rng.random_range(0..720) as f64 + 0.5;
                near += 1;
                first + k * increment + rng.random_range(-1e-7..1e-7)
            } else {
                rng.random_range(-PI..PI)
            };
            let r = rng.random_range(0.01..30.0);
            let rel = glam::DVec2::from_angle(a) * r;
            let want = (rel.to_angle() - heading - angle_min).rem_euclid(TAU) / increment;
            assert_eq!(
                BeamLookup::new(heading, angle_min, increment)
                    .index(rel)
                    .to_bits(),
                want.round().to_bits(),
                "{rel} {heading}"
            );
        }
        assert!(near > 200_000);
    }

    /// The beam position of points all round, near beams too: its floor and its order
    /// against whole numbers are the standard one's.
    #[test]
    fn beam_position_floors_as_the_standard_arctangents() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
        let increment = f64::from((270f32).to_radians() / 719.0);
        for _ in 0..500_000 {
            let start = rng.random_range(-10.0..10.0);
            let a = if rng.random_bool(0.5) {
                let k = rng.random_range(0..722) as f64;
                start + k * increment + rng.random_range(-1e-7..1e-7)
            } else {
                rng.random_range(-PI..PI)
            };
            let rel = glam::DVec2::from_angle(a) * rng.random_range(0.01..30.0);
            let want = (rel.y.atan2(rel.x) - start).rem_euclid(TAU) / increment;
            let got = BeamLookup::new(start, 0.0, increment).position(rel);
            assert_eq!(
                got.floor().to_bits(),
                want.floor().to_bits(),
                "{rel} {start}"
            );
            for n in [719.0, 720.0, 721.0] {
                assert_eq!(got > n, want > n, "{rel} {start}");
            }
        }
    }
}
