//! Movers from scans (section 4.3 without the sensor's velocities): the hits of one scan are
//! cut into clusters where consecutive beams' points are farther apart than the beams'
//! spacing allows (an adaptive breakpoint rule), each cluster's centre is estimated as a
//! circle's (an algebraic least-squares fit when the cluster is wide enough and the centre
//! lies beyond the hits as seen from the sensor, else its centroid), and tracks follow the
//! centres from scan to scan by nearest-neighbour association within a gate, each a
//! constant-velocity Kalman filter on position and velocity. A cluster too small for a
//! circle (a sliver at the edge of the field of view) moves a wider track by where its
//! surface is, not to the sliver's centroid. A track not seen for `max_unseen_s` is dropped,
//! or, when its predicted disc lies wholly outside the field of view, for `max_blind_s`; a
//! dropped track that had shown motion coasts on for `revive_s`, and a cluster that appears
//! where it would be takes it up again (a mover back from behind the robot or from behind
//! another obstacle keeps its id and velocity). Static obstacles are tracks too, with a
//! velocity that settles to zero; a planner tells movers by speed.
//!
//! Evidence of motion, which nothing static gives: a cluster standing where the scan
//! `lag_s` earlier, or the one `recent_lag_s` earlier, saw through (free then, taken now: a
//! mover coming toward the sensor or across, also one just out from behind something), or
//! the hits of such a scan on a track's circle then seen through now (the space a mover
//! going away has left). Predictions bounce off the world's bounds, as the scenario
//! contract's movers do ([`Tracker::bouncing_off`]).

use std::f64::consts::{PI, TAU};

use glam::DVec2;

use crate::world::Bounds;
use crate::world::angle;
use crate::world::laser::{Beam, Scan};

/// How clusters are cut and tracks kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerParams {
    /// Two consecutive hits belong to one cluster when they are closer than this plus three
    /// times the beams' spacing at their range (m).
    pub cluster_gap: f64,
    /// A cluster is associated with the nearest predicted track within this (m).
    pub gate: f64,
    /// A track not seen for this long is dropped (s).
    pub max_unseen_s: f64,
    /// ... unless the scan could not have seen it, its predicted disc wholly outside the
    /// field of view (behind the robot): then after this long (s). A mover that falls
    /// behind a robot slowed among movers may be closing in on it from there, or come back
    /// off a wall; a robot that turns toward it sees it, or sees through where it would be
    /// and drops it after `max_unseen_s`.
    pub max_blind_s: f64,
    /// A dropped track that had shown motion is remembered this long (s), coasting: a new
    /// cluster within the gate of where it would be takes it up again, with its velocity and
    /// its history, instead of starting a track that has to prove it moves (a mover that
    /// left the view, or was hidden, and comes back close to the robot).
    pub revive_s: f64,
    /// The process noise of the constant-velocity model: the acceleration's standard
    /// deviation (m/s^2).
    pub accel_std: f64,
    /// The measurement noise of a cluster's centre (m).
    pub measure_std: f64,
    /// A hit is evidence of motion when the scan this long ago saw through where it is now
    /// (s).
    pub lag_s: f64,
    /// ... or the scan this long ago (s): a mover that comes out from behind something has
    /// been seen for less than `lag_s`, and the scan that old saw what hid it, not through
    /// where it is now.
    pub recent_lag_s: f64,
    /// ... by at least this (m): the old beams toward it reached this far beyond it.
    pub see_through: f64,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            cluster_gap: 0.1,
            gate: 0.6,
            max_unseen_s: 0.5,
            max_blind_s: 25.0,
            revive_s: 2.0,
            accel_std: 2.0,
            measure_std: 0.03,
            lag_s: 0.5,
            recent_lag_s: 0.2,
            see_through: 0.05,
        }
    }
}

/// How far off a track's circle the hits of an earlier scan count as its surface then, when
/// looking for the space it left ([`Tracker::vacated`], m).
const VACATED_BAND: f64 = 0.1;

/// Most scans kept to look back into (2.4 s at 20 Hz).
pub const HISTORY: usize = 48;

/// One tracked object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Stable while the track lives.
    pub id: u32,
    /// The estimated centre (m).
    pub position: DVec2,
    /// The estimated velocity (m/s).
    pub velocity: DVec2,
    /// The estimated radius of what it tracks (m).
    pub radius: f64,
    /// When it was last seen (s).
    pub seen: f64,
    /// Scans it was seen in.
    pub hits: u32,
    /// Where it was first seen (m): a post's estimate jitters about it, a mover leaves it.
    pub first: DVec2,
    /// How far from `first` its estimate has been at most (m): a mover that turns back
    /// toward where it was first seen has still left it.
    pub farthest: f64,
    /// Scans in which its cluster stood where the scan `lag_s` (or `recent_lag_s`) earlier
    /// saw through (free space then, taken now), or left what such a scan saw of it:
    /// evidence that it moved, which nothing static gives.
    pub moved: u32,
    /// The covariance of (x, vx) and of (y, vy): the two axes are independent in this model.
    pub(super) cov: [[f64; 2]; 2],
}

/// The tracker of one run.
#[derive(Debug, Clone, Default)]
pub struct Tracker {
    params: TrackerParams,
    tracks: Vec<Track>,
    /// Dropped tracks that had shown motion, with when they were dropped (s).
    lost: Vec<(Track, f64)>,
    next_id: u32,
    time: f64,
    /// Scratch: this scan's clusters (centre, radius, whether it stands where an earlier
    /// scan saw through, whether a circle was fitted to it).
    clusters: Vec<(DVec2, f64, bool, bool)>,
    points: Vec<DVec2>,
    /// The scan's beams when [`Tracker::update`] works them out (kept from scan to scan).
    beams: Vec<Beam>,
    /// Where this scan was taken from.
    origin: DVec2,
    /// How many of `points` stand where the reference scan saw through.
    seen_through: usize,
    /// The last scans, oldest first, to look back `lag_s` into.
    history: std::collections::VecDeque<PastScan>,
    /// The world's bounds, off which movers bounce (the scenario contract's motion): a
    /// prediction that carries a track's disc across one is reflected.
    bounds: Option<Bounds>,
}

/// A scan kept to look back into: where it was taken from and its ranges.
#[derive(Debug, Clone, Default)]
struct PastScan {
    time: f64,
    origin: DVec2,
    heading: f64,
    angle_min: f64,
    angle_increment: f64,
    range_min: f64,
    range_max: f64,
    ranges: Vec<f32>,
    /// Where each beam hit, if it hit (beyond `range_min`, short of `range_max`).
    hits: Vec<Option<DVec2>>,
    /// The beam toward a point.
    lookup: angle::BeamLookup,
}

impl PastScan {
    fn fill(&mut self, scan: &Scan, beams: &[Beam]) {
        self.time = scan.time;
        self.origin = scan.origin();
        self.heading = scan.heading;
        self.angle_min = f64::from(scan.angle_min);
        self.angle_increment = f64::from(scan.angle_increment);
        self.range_min = f64::from(scan.range_min);
        self.range_max = f64::from(scan.range_max);
        self.lookup = angle::BeamLookup::new(self.heading, self.angle_min, self.angle_increment);
        self.ranges.clear();
        self.ranges.extend_from_slice(scan.ranges);
        // The beams' directions are this scan's own (the same sums as from its fields).
        let (origin, lo, hi) = (self.origin, self.range_min, self.range_max);
        self.hits.clear();
        self.hits
            .extend(scan.ranges.iter().zip(beams).map(|(&r, b)| {
                let r = f64::from(r);
                (r > lo && r < hi).then(|| origin + b.dir * r)
            }));
    }

    /// Whether this scan saw through `p` by `beyond`: the beam toward it and its two
    /// neighbours all reached farther (or hit nothing), so that a beam grazing an edge is not
    /// taken for one through it.
    fn saw_through(&self, p: DVec2, beyond: f64) -> bool {
        let rel = p - self.origin;
        let d = rel.length();
        if d >= self.range_max || self.angle_increment <= 0.0 {
            return false;
        }
        // The beam toward it: the standard arctangent's answer, mostly without it.
        let k = self.lookup.index(rel);
        if k < 1.0 || k + 1.0 >= self.ranges.len() as f64 {
            return false;
        }
        let k = k as usize;
        self.ranges[k - 1..=k + 1].iter().all(|&r| {
            let r = f64::from(r);
            r > self.range_min && (r >= self.range_max || r > d + beyond)
        })
    }

    /// The angle of `rel` (from the origin) past the first beam's, in `[0, 2 pi)`.
    fn bearing(&self, rel: DVec2) -> f64 {
        (rel.to_angle() - self.heading - self.angle_min).rem_euclid(TAU)
    }

    /// Where beam `k` hit, if it hit anything.
    fn hit(&self, k: usize) -> Option<DVec2> {
        self.hits[k]
    }
}

impl Tracker {
    /// A tracker with no tracks.
    pub fn new(params: TrackerParams) -> Tracker {
        Tracker {
            params,
            ..Tracker::default()
        }
    }

    /// The same, predicting that movers bounce off `bounds` as the scenario contract's
    /// movers do: a track whose disc the prediction carries across a bound comes back
    /// mirrored, its velocity along that axis reversed (a mover that turned at a wall while
    /// behind the robot is expected back, not gone on through the wall).
    pub fn bouncing_off(self, bounds: Bounds) -> Tracker {
        Tracker {
            bounds: Some(bounds),
            ..self
        }
    }

    /// The live tracks.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Takes one scan; `keep(p)` says whether a hit at `p` is to be tracked (e.g. not on the
    /// static map).
    pub fn update(&mut self, scan: &Scan, keep: impl Fn(DVec2) -> bool) {
        let mut beams = std::mem::take(&mut self.beams);
        scan.beams_into(&mut beams);
        self.update_with(scan, &beams, |k| beams[k].hit.is_some_and(&keep));
        self.beams = beams;
    }

    /// The same with the scan's beams worked out already ([`Scan::beams_into`]), and
    /// `keep(k)` saying whether beam `k`'s hit is to be tracked.
    pub fn update_with(&mut self, scan: &Scan, beams: &[Beam], keep: impl Fn(usize) -> bool) {
        let time = scan.time;
        let dt = (time - self.time).max(0.0);
        self.time = time;
        // Drop the scans older than the newest one at least lag_s old, which is the
        // reference (none yet at the start of a run); their buffers are reused.
        let lag = self.params.lag_s - 1e-9;
        let mut spare = None;
        while self.history.len() >= 2 && self.history[1].time <= time - lag {
            spare = self.history.pop_front();
        }
        let reference = self
            .history
            .front()
            .filter(|h| h.time <= time - lag)
            .map(|_| 0);
        // The recent reference: the newest scan at least `recent_lag_s` old, if it is not the
        // reference itself.
        let recent_lag = self.params.recent_lag_s - 1e-9;
        let recent = self
            .history
            .iter()
            .rposition(|h| h.time <= time - recent_lag)
            .filter(|&i| Some(i) != reference);
        self.cluster(scan, beams, keep, [reference, recent]);
        let full = spare.is_none() && self.history.len() >= HISTORY;
        let mut slot = match spare {
            Some(s) => s,
            None if full => self.history.pop_front().unwrap_or_default(),
            None => PastScan::default(),
        };
        // (A full history gave up its oldest scan, the reference: none to look back into.)
        let reference =
            reference.filter(|_| self.history.front().is_some_and(|h| h.time <= time - lag));
        let recent = recent.and_then(|i| if full { i.checked_sub(1) } else { Some(i) });
        let references = [reference, recent];
        slot.fill(scan, beams);
        self.history.push_back(slot);
        // Predict.
        let q = self.params.accel_std * self.params.accel_std;
        let revive = self.params.revive_s;
        self.lost.retain(|(_, dropped)| time - dropped <= revive);
        for t in self
            .tracks
            .iter_mut()
            .chain(self.lost.iter_mut().map(|(t, _)| t))
        {
            let before = t.position;
            t.position += t.velocity * dt;
            let bounced = self.bounds.as_ref().is_some_and(|b| reflect(t, before, b));
            let [[pxx, pxv], [_, pvv]] = t.cov;
            let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
            let n_xx = pxx + 2.0 * dt * pxv + dt2 * pvv + 0.25 * dt4 * q;
            let n_xv = pxv + dt * pvv + 0.5 * dt3 * q;
            let n_vv = pvv + dt2 * q;
            // A reflected axis's position and velocity are no longer correlated as the
            // other's: the shared cross term starts again from none.
            let n_xv = if bounced { 0.0 } else { n_xv };
            t.cov = [[n_xx, n_xv], [n_xv, n_vv]];
        }
        // Associate each cluster with the nearest free track within the gate, nearest pairs
        // first (greedy), and update it; the rest start tracks.
        let r = self.params.measure_std * self.params.measure_std;
        let gate = self.params.gate;
        let mut taken = vec![false; self.tracks.len()];
        let mut used = vec![false; self.clusters.len()];
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        let tracks = self.tracks.iter().map(|t| t.position);
        nearest_pairs(&self.clusters, &used, &tracks, gate, &mut pairs);
        for &(_, c, k) in &pairs {
            if used[c] || taken[k] {
                continue;
            }
            used[c] = true;
            taken[k] = true;
            let mut cluster = self.clusters[c];
            cluster.2 = cluster.2 || self.vacated(&self.tracks[k], references);
            correct(&mut self.tracks[k], cluster, r, time);
        }
        // A cluster no live track takes may be a lost one's, where it would be now: the
        // nearest pairs first.
        let lost = self.lost.iter().map(|(t, _)| t.position);
        nearest_pairs(&self.clusters, &used, &lost, gate, &mut pairs);
        let mut revived = vec![false; self.lost.len()];
        for &(_, c, k) in &pairs {
            if used[c] || revived[k] {
                continue;
            }
            used[c] = true;
            revived[k] = true;
            let mut t = self.lost[k].0;
            let mut cluster = self.clusters[c];
            cluster.2 = cluster.2 || self.vacated(&t, references);
            correct(&mut t, cluster, r, time);
            self.tracks.push(t);
        }
        if revived.iter().any(|&b| b) {
            let mut k = 0;
            self.lost.retain(|_| {
                k += 1;
                !revived[k - 1]
            });
        }
        for (c, &(centre, radius, through, _)) in self.clusters.iter().enumerate() {
            if !used[c] {
                self.tracks.push(Track {
                    id: self.next_id,
                    position: centre,
                    velocity: DVec2::ZERO,
                    radius,
                    seen: time,
                    hits: 1,
                    first: centre,
                    farthest: 0.0,
                    moved: u32::from(through),
                    cov: [[r, 0.0], [0.0, 1.0]],
                });
                self.next_id = self.next_id.wrapping_add(1);
            }
        }
        let (max_unseen, max_blind) = (self.params.max_unseen_s, self.params.max_blind_s);
        let origin = scan.origin();
        // The field of view, relative to the heading (a whole turn leaves nothing unseen).
        let (lo, hi) = (f64::from(scan.angle_min), scan.angle_max());
        let all_round = hi - lo + f64::from(scan.angle_increment) >= TAU - 1e-6;
        let heading = scan.heading;
        let lost = &mut self.lost;
        self.tracks.retain(|t| {
            let unseen = time - t.seen;
            if unseen <= max_unseen {
                return true;
            }
            let keep = || {
                if unseen > max_blind || all_round {
                    return false;
                }
                let rel = t.position - origin;
                let d = rel.length();
                if d <= t.radius {
                    return false;
                }
                // The bearing of its centre, and the half angle its disc subtends.
                let a = (rel.to_angle() - heading + PI).rem_euclid(TAU) - PI;
                let half = (t.radius / d).asin();
                a + half < lo || a - half > hi
            };
            if keep() {
                return true;
            }
            if t.moved > 0 {
                lost.push((*t, time));
            }
            false
        });
    }

    /// Whether the reference scan's hits on the circle where track `t` was then (its
    /// prediction taken back by its velocity) are seen through by this scan: the space a
    /// mover left. A mover going straight away from the sensor never stands where an earlier
    /// scan saw through (the beams toward it stopped short of it), but it leaves where one
    /// saw it; nothing static does, its surface stops the new beams where it stopped the old.
    /// Three points and a third of those hits, in either of the `references`.
    fn vacated(&self, t: &Track, references: [Option<usize>; 2]) -> bool {
        references
            .into_iter()
            .flatten()
            .any(|h| self.vacated_since(t, h))
    }

    /// [`Tracker::vacated`] against the one scan `h` of the history.
    fn vacated_since(&self, t: &Track, h: usize) -> bool {
        let Some(now) = self.history.back() else {
            return false;
        };
        let old = &self.history[h];
        let lag = now.time - old.time;
        let beyond = self.params.see_through;
        let inc = old.angle_increment;
        // A track that cannot have left its old surface by the margin gives no evidence.
        if t.velocity.length() * lag < 2.0 * beyond || inc <= 0.0 || old.ranges.is_empty() {
            return false;
        }
        let was = t.position - t.velocity * lag;
        let reach = t.radius + VACATED_BAND;
        let rel = was - old.origin;
        let d = rel.length();
        if d <= reach {
            return false;
        }
        let half = (reach / d).asin();
        let bearing = old.bearing(rel);
        let last = old.ranges.len() - 1;
        let k0 = ((bearing - half) / inc).floor().max(0.0) as usize;
        let k1 = (((bearing + half) / inc).ceil().max(0.0) as usize).min(last);
        let (mut hits, mut through) = (0usize, 0usize);
        // Its hits on its circle then: hits inside it or off it are something else's (a
        // mover passing beside a static obstacle whose cluster merged with it).
        for q in (k0..=k1).filter_map(|k| old.hit(k)) {
            if ((q - was).length() - t.radius).abs() <= VACATED_BAND {
                hits += 1;
                through += usize::from(now.saw_through(q, beyond));
            }
        }
        through >= 3 && 3 * through >= hits
    }

    /// Cuts this scan's kept hits into clusters, into `self.clusters`; a hit that either of
    /// the `references` saw through is evidence of motion.
    fn cluster(
        &mut self,
        scan: &Scan,
        beams: &[Beam],
        keep: impl Fn(usize) -> bool,
        references: [Option<usize>; 2],
    ) {
        self.clusters.clear();
        self.points.clear();
        self.seen_through = 0;
        let beyond = self.params.see_through;
        let origin = scan.origin();
        self.origin = origin;
        let da = f64::from(scan.angle_increment);
        let mut last: Option<(DVec2, f64)> = None;
        for (k, &r) in scan.ranges.iter().enumerate() {
            let r = f64::from(r);
            if !scan.is_hit(k) {
                self.flush();
                last = None;
                continue;
            }
            let Some(p) = beams[k].hit else {
                continue;
            };
            if !keep(k) {
                self.flush();
                last = None;
                continue;
            }
            if let Some((q, rq)) = last
                && (p - q).length() > self.params.cluster_gap + 3.0 * da * r.max(rq)
            {
                self.flush();
            }
            if references
                .iter()
                .flatten()
                .any(|&h| self.history[h].saw_through(p, beyond))
            {
                self.seen_through += 1;
            }
            self.points.push(p);
            last = Some((p, r));
        }
        self.flush();
    }

    /// Ends the cluster in `self.points`: its circle's centre and radius.
    fn flush(&mut self) {
        let pts = &self.points;
        if pts.is_empty() {
            return;
        }
        let n = pts.len() as f64;
        let centroid = pts.iter().copied().sum::<DVec2>() / n;
        let width = (pts[pts.len() - 1] - pts[0]).length();
        // The laser sees the near side of a body: the centre of what it hit lies beyond the
        // hits, seen from the sensor. A circle fitted on the sensor's side (a few noisy hits
        // of a mover at arm's length, a concave corner) is not the body's, and a track that
        // took it would jump toward the robot at several m/s.
        let outward = centroid - self.origin;
        let fitted = if pts.len() >= 5 && width > 0.05 {
            fit_circle(pts).filter(|(c, r)| {
                (*c - centroid).length() < 2.0 * r && *r < 2.0 && (*c - centroid).dot(outward) > 0.0
            })
        } else {
            None
        };
        let (centre, radius) = fitted.unwrap_or((centroid, 0.5 * width));
        // Two points and a fifth of the cluster where the earlier scan saw through.
        let through = self.seen_through >= 2 && 5 * self.seen_through >= pts.len();
        self.clusters
            .push((centre, radius, through, fitted.is_some()));
        self.points.clear();
        self.seen_through = 0;
    }
}

/// Into `out` (cleared first): `(distance, cluster, position's index)` for each cluster not
/// `used` and each of `positions` within `gate` of its centre, nearest first (in the order
/// found among equals).
fn nearest_pairs(
    clusters: &[(DVec2, f64, bool, bool)],
    used: &[bool],
    positions: &(impl Iterator<Item = DVec2> + Clone),
    gate: f64,
    out: &mut Vec<(f64, usize, usize)>,
) {
    out.clear();
    for (c, &(centre, ..)) in clusters.iter().enumerate() {
        if used[c] {
            continue;
        }
        for (k, p) in positions.clone().enumerate() {
            let d = (p - centre).length();
            if d < gate {
                out.push((d, c, k));
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
}

/// Reflects a predicted track off the bounds its disc crossed in this prediction (from
/// `before`): the centre mirrored about the line `radius` inside the bound, the velocity's
/// component reversed. A centre that was beyond that line already (a wide static cluster at
/// the edge of the world) is left alone. Whether any axis was reflected.
fn reflect(t: &mut Track, before: DVec2, b: &Bounds) -> bool {
    let mut bounced = false;
    for axis in 0..2 {
        let (lo, hi) = (b.min[axis] + t.radius, b.max[axis] - t.radius);
        if hi <= lo {
            continue;
        }
        let (p, was) = (t.position[axis], before[axis]);
        let mirror = if p < lo && was >= lo {
            2.0 * lo - p
        } else if p > hi && was <= hi {
            2.0 * hi - p
        } else {
            continue;
        };
        t.position[axis] = mirror.clamp(lo, hi);
        t.velocity[axis] = -t.velocity[axis];
        bounced = true;
    }
    bounced
}

/// The Kalman update of track `t` with a cluster (centre, radius, seen through, fitted)
/// seen at `time`; `r` is the measurement's variance. A cluster no circle could be fitted
/// to (a few hits, a sliver at the edge of the field of view) gives the surface, not the
/// centre: with a track wider than it, the measured centre is taken a track's radius from
/// the hits toward the predicted centre, and the radius is kept.
fn correct(t: &mut Track, cluster: (DVec2, f64, bool, bool), r: f64, time: f64) {
    let (mut centre, mut radius, through, fitted) = cluster;
    if !fitted && t.radius > radius {
        let towards = t.position - centre;
        let d = towards.length();
        if d > 1e-9 {
            centre += towards * ((t.radius - radius) / d);
        }
        radius = t.radius;
    }
    t.moved += u32::from(through);
    let [[pxx, pxv], [_, pvv]] = t.cov;
    let s = pxx + r;
    let (kx, kv) = (pxx / s, pxv / s);
    let innovation = centre - t.position;
    t.position += innovation * kx;
    t.velocity += innovation * kv;
    t.cov = [
        [(1.0 - kx) * pxx, (1.0 - kx) * pxv],
        [(1.0 - kx) * pxv, pvv - kv * pxv],
    ];
    t.farthest = t.farthest.max((t.position - t.first).length());
    t.radius = 0.7 * t.radius + 0.3 * radius;
    t.seen = time;
    t.hits += 1;
}

/// The circle through `pts` by Kasa's algebraic least squares: (centre, radius).
fn fit_circle(pts: &[DVec2]) -> Option<(DVec2, f64)> {
    let n = pts.len() as f64;
    let mean = pts.iter().copied().sum::<DVec2>() / n;
    let (mut suu, mut suv, mut svv, mut suuu, mut svvv, mut suvv, mut svuu) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in pts {
        let (u, v) = (p.x - mean.x, p.y - mean.y);
        suu += u * u;
        suv += u * v;
        svv += v * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let det = suu * svv - suv * suv;
    if det.abs() < 1e-12 {
        return None;
    }
    let (b1, b2) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let uc = (b1 * svv - b2 * suv) / det;
    let vc = (suu * b2 - suv * b1) / det;
    let r = (uc * uc + vc * vc + (suu + svv) / n).sqrt();
    Some((mean + DVec2::new(uc, vc), r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::laser::{Laser, LaserSpec};
    use crate::world::{Bounds, Geom, Motion, ObstacleSpec, Shape};
    use rand::SeedableRng;

    fn bounds() -> Bounds {
        Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(20.0, 20.0),
        }
    }

    #[test]
    fn a_circle_fitted_on_the_sensors_side_of_the_hits_is_not_taken() {
        // Seen from the origin: the near side of a 0.5 m post 2 m away (convex toward the
        // sensor), and an arc of a ring around the sensor itself (concave toward it, as a few
        // noisy hits of a mover at arm's length can be). The post's fit is its centre; the
        // ring's would be the sensor itself, and the centroid stands for it instead.
        let arc = |c: DVec2, r: f64, from: f64, to: f64| -> Vec<DVec2> {
            (0..=8)
                .map(|k| c + DVec2::from_angle(from + (to - from) * k as f64 / 8.0) * r)
                .collect()
        };
        let mut tracker = Tracker::new(TrackerParams::default());
        let post = DVec2::new(2.0, 0.0);
        for (points, beyond) in [
            (arc(post, 0.5, 2.4, 3.9), true),
            (arc(DVec2::ZERO, 1.0, -0.35, 0.35), false),
        ] {
            tracker.points = points.clone();
            tracker.flush();
            let (centre, ..) = tracker.clusters.pop().expect("a cluster");
            let centroid = points.iter().copied().sum::<DVec2>() / points.len() as f64;
            if beyond {
                assert!((centre - post).length() < 1e-6, "{centre}");
            } else {
                assert!((centre - centroid).length() < 1e-12, "{centre} {centroid}");
            }
        }
    }

    #[test]
    fn a_crossing_disc_is_tracked_with_its_velocity_and_a_standing_one_settles_still() {
        let spec = LaserSpec::jackal();
        let mut laser = Laser::new(spec, bounds(), Vec::new());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut tracker = Tracker::new(TrackerParams::default());
        let x = DVec2::new(10.0, 5.0);
        let v = DVec2::new(-1.0, 0.0);
        let mut ranges = vec![0f32; spec.beams];
        // The walls are not tracked (the static map's part): only what is ahead and nearer
        // than 9 m.
        let keep = |p: DVec2| (p - x).length() < 9.0 && p.y > 6.0;
        for k in 0..=40 {
            let t = k as f64 * 0.05;
            let movers: Vec<Geom> = [
                Shape::Circle {
                    center: DVec2::new(12.0, 9.0) + v * t,
                    radius: 0.3,
                },
                Shape::Circle {
                    center: DVec2::new(8.0, 8.0),
                    radius: 0.4,
                },
            ]
            .iter()
            .filter_map(Geom::new)
            .collect();
            laser.scan(
                x,
                std::f64::consts::FRAC_PI_2,
                &movers,
                &mut rng,
                &mut ranges,
            );
            let scan = Scan::of(&spec, t, x, std::f64::consts::FRAC_PI_2, &ranges);
            tracker.update(&scan, keep);
        }
        let tracks = tracker.tracks();
        assert_eq!(tracks.len(), 2, "{tracks:?}");
        let moving = tracks
            .iter()
            .min_by(|a, b| {
                (a.position - DVec2::new(10.0, 9.0))
                    .length()
                    .total_cmp(&(b.position - DVec2::new(10.0, 9.0)).length())
            })
            .expect("a track");
        assert!(
            (moving.position - DVec2::new(10.0, 9.0)).length() < 0.05,
            "{moving:?}"
        );
        assert!((moving.velocity - v).length() < 0.1, "{moving:?}");
        assert!((moving.radius - 0.3).abs() < 0.08, "{moving:?}");
        let still = tracks.iter().find(|t| t.id != moving.id).expect("two");
        assert!(still.velocity.length() < 0.05, "{still:?}");
        // Only the crossing disc stood where the scan half a second before saw through.
        assert!(moving.moved >= 20, "{moving:?}");
        assert_eq!(still.moved, 0, "{still:?}");
        assert!(
            (still.position - DVec2::new(8.0, 8.0)).length() < 0.05,
            "{still:?}"
        );
    }

    #[test]
    fn a_track_behind_the_robot_is_kept_longer_than_one_missed_in_view() {
        // A post 2 m ahead, seen for a second. Then either it is gone while the robot still
        // faces it (seen through: dropped after `max_unseen_s`), or the robot turns its back
        // on it (the laser cannot see it: kept until `max_blind_s`).
        let spec = LaserSpec::jackal();
        let params = TrackerParams::default();
        assert!(params.max_blind_s > params.max_unseen_s + 0.3);
        let x = DVec2::new(10.0, 10.0);
        let keep = |p: DVec2| (p - x).length() < 9.0;
        let post: Vec<Geom> = Geom::new(&Shape::Circle {
            center: DVec2::new(12.0, 10.0),
            radius: 0.3,
        })
        .into_iter()
        .collect();
        for turned in [false, true] {
            let mut laser = Laser::new(spec, bounds(), Vec::new());
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
            let mut tracker = Tracker::new(params);
            let mut ranges = vec![0f32; spec.beams];
            let mut tracks_at = Vec::new();
            let steps = ((1.5 + params.max_blind_s) / 0.05) as usize;
            for k in 0..=steps {
                let t = k as f64 * 0.05;
                let later = t > 1.0;
                let heading = if later && turned { PI } else { 0.0 };
                let world: &[Geom] = if later && !turned { &[] } else { &post };
                laser.scan(x, heading, world, &mut rng, &mut ranges);
                let scan = Scan::of(&spec, t, x, heading, &ranges);
                tracker.update(&scan, keep);
                tracks_at.push((t, tracker.tracks().len()));
            }
            let alive = |at: f64| {
                tracks_at
                    .iter()
                    .find(|(t, _)| (t - at).abs() < 1e-9)
                    .map(|&(_, n)| n)
            };
            assert_eq!(alive(1.0), Some(1), "{tracks_at:?}");
            let gone_after = if turned {
                params.max_blind_s
            } else {
                params.max_unseen_s
            };
            assert_eq!(
                alive(1.0 + gone_after - 0.1),
                Some(1),
                "{turned} {tracks_at:?}"
            );
            assert_eq!(
                alive(1.0 + gone_after + 0.1),
                Some(0),
                "{turned} {tracks_at:?}"
            );
        }
    }

    #[test]
    fn a_mover_that_turns_at_the_world_bound_behind_the_robot_is_expected_back() {
        // A disc 4 m ahead going away at 1 m/s, seen for a second; then the robot turns its
        // back on it. Blind, its track coasts on to the world's bound (x = 20), turns there
        // as the contract's movers do, and is where the disc is on its way back; without
        // the bounds it would be beyond the wall, going on.
        let spec = LaserSpec::jackal();
        let params = TrackerParams::default();
        let x = DVec2::new(10.0, 10.0);
        let keep = |p: DVec2| (p - x).length() < 9.0;
        let (r, v) = (0.35, DVec2::new(1.0, 0.0));
        let motion = ObstacleSpec {
            shape: Shape::Circle {
                center: DVec2::new(14.0, 10.0),
                radius: r,
            },
            motion: Motion::Velocity(v),
        };
        let end = 8.0;
        assert!(params.max_blind_s > end - 1.0);
        for bouncing in [true, false] {
            let mut laser = Laser::new(spec, bounds(), Vec::new());
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
            let mut tracker = Tracker::new(params);
            if bouncing {
                tracker = tracker.bouncing_off(bounds());
            }
            let mut ranges = vec![0f32; spec.beams];
            for k in 0..=(end / 0.05).round() as usize {
                let t = k as f64 * 0.05;
                let heading = if t > 1.0 { PI } else { 0.0 };
                let world: Vec<Geom> = Geom::new(&motion.shape_at(t, &bounds()))
                    .into_iter()
                    .collect();
                laser.scan(x, heading, &world, &mut rng, &mut ranges);
                let scan = Scan::of(&spec, t, x, heading, &ranges);
                tracker.update(&scan, keep);
            }
            let (truth, truth_v) = motion.motion_at(end, &bounds());
            let truth = DVec2::new(14.0, 10.0) + truth;
            assert!(truth_v.x < 0.0 && truth.x < 19.0, "{truth} {truth_v}");
            let t = tracker.tracks();
            assert_eq!(t.len(), 1, "{t:?}");
            if bouncing {
                assert!((t[0].position - truth).length() < 0.3, "{t:?} {truth}");
                assert!((t[0].velocity - truth_v).length() < 0.2, "{t:?} {truth_v}");
            } else {
                assert!(t[0].position.x > 20.0 && t[0].velocity.x > 0.0, "{t:?}");
            }
        }
    }

    #[test]
    fn a_disc_going_straight_away_shows_motion_by_the_space_it_leaves() {
        // The robot drives at 0.5 m/s toward a post and behind a disc that goes straight
        // away from it at 0.8 m/s: no beam of an earlier scan saw through where the disc's
        // hits are now (they stopped at its back, nearer), but the new beams pass where the
        // old hits were. The disc's track gathers that evidence; the post's does not.
        let spec = LaserSpec::jackal();
        let params = TrackerParams::default();
        let disc0 = DVec2::new(7.0, 10.0);
        let v = DVec2::new(0.8, 0.0);
        let post = Shape::Circle {
            center: DVec2::new(9.0, 12.5),
            radius: 0.3,
        };
        let mut laser = Laser::new(spec, bounds(), Vec::new());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut tracker = Tracker::new(params);
        let mut ranges = vec![0f32; spec.beams];
        for k in 0..=60 {
            let t = k as f64 * 0.05;
            let x = DVec2::new(4.0 + 0.5 * t, 10.0);
            let disc = Shape::Circle {
                center: disc0 + v * t,
                radius: 0.4,
            };
            let world: Vec<Geom> = [&disc, &post].into_iter().filter_map(Geom::new).collect();
            laser.scan(x, 0.0, &world, &mut rng, &mut ranges);
            let scan = Scan::of(&spec, t, x, 0.0, &ranges);
            tracker.update(&scan, |p| (p - x).length() < 9.0);
        }
        let near = |c: DVec2| {
            tracker
                .tracks()
                .iter()
                .find(|t| (t.position - c).length() < 0.3)
                .copied()
        };
        let disc = near(disc0 + v * 3.0).expect("the disc tracked");
        let still = near(DVec2::new(9.0, 12.5)).expect("the post tracked");
        assert!(disc.moved >= 10, "{disc:?}");
        assert!((disc.velocity - v).length() < 0.15, "{disc:?}");
        assert_eq!(still.moved, 0, "{still:?}");
    }

    #[test]
    fn a_disc_out_from_behind_a_wall_shows_motion_at_once_and_a_post_revealed_does_not() {
        // The robot drives at 1 m/s along a wall 3 m ahead (the static map's: not tracked);
        // from behind it a disc comes toward the robot's way at 1 m/s as the robot's passing
        // uncovers it, and a post further right comes into view the same way. The scan
        // `lag_s` earlier saw the wall where the disc is now, not through it: with only that
        // reference the disc's track shows motion (two scans of evidence) half a second
        // after it came out; with the recent one too, within a quarter of a second. The post
        // shows none either way.
        let spec = LaserSpec::jackal();
        let wall = Shape::Rect {
            center: DVec2::new(10.0, 8.0),
            half_extents: DVec2::new(1.0, 0.1),
            angle: 0.0,
        };
        let post = Shape::Circle {
            center: DVec2::new(13.0, 12.0),
            radius: 0.3,
        };
        let disc0 = DVec2::new(12.0, 12.5);
        let v = DVec2::new(0.0, -1.0);
        let in_wall = |p: DVec2| (p.x - 10.0).abs() <= 1.05 && (p.y - 8.0).abs() <= 0.15;
        // When the disc's track first shows motion, after its first sighting (s).
        let shown_after = |params: TrackerParams| -> (f64, Track) {
            let mut laser = Laser::new(spec, bounds(), Vec::new());
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let mut tracker = Tracker::new(params);
            let mut ranges = vec![0f32; spec.beams];
            let (mut first, mut shown) = (None, None);
            for k in 0..=50 {
                let t = k as f64 * 0.05;
                let x = DVec2::new(9.0 + t, 5.0);
                let centre = disc0 + v * t;
                let disc = Shape::Circle {
                    center: centre,
                    radius: 0.3,
                };
                let world: Vec<Geom> = [&wall, &disc, &post]
                    .into_iter()
                    .filter_map(Geom::new)
                    .collect();
                laser.scan(
                    x,
                    std::f64::consts::FRAC_PI_2,
                    &world,
                    &mut rng,
                    &mut ranges,
                );
                let scan = Scan::of(&spec, t, x, std::f64::consts::FRAC_PI_2, &ranges);
                tracker.update(&scan, |p| !in_wall(p));
                let track = tracker
                    .tracks()
                    .iter()
                    .find(|t| (t.position - centre).length() < 0.45);
                if let Some(track) = track {
                    first = first.or(Some(t));
                    if shown.is_none() && track.moved >= 2 {
                        shown = Some(t);
                    }
                }
            }
            let post = *tracker
                .tracks()
                .iter()
                .find(|t| (t.position - DVec2::new(13.0, 12.0)).length() < 0.3)
                .expect("the post tracked");
            (shown.expect("motion shown") - first.expect("seen"), post)
        };
        let (with, post) = shown_after(TrackerParams::default());
        let (without, post_without) = shown_after(TrackerParams {
            recent_lag_s: TrackerParams::default().lag_s,
            ..TrackerParams::default()
        });
        assert!(with <= 0.3, "{with} s");
        assert!(without >= 0.45, "{without} s");
        assert_eq!(post.moved, 0, "{post:?}");
        assert_eq!(post_without.moved, 0, "{post_without:?}");
    }

    #[test]
    fn reflecting_leaves_a_centre_that_was_beyond_the_bound_already() {
        let b = bounds();
        let mut t = Track {
            id: 0,
            position: DVec2::new(0.2, 5.0),
            velocity: DVec2::new(-0.01, 0.0),
            radius: 1.0,
            seen: 0.0,
            hits: 1,
            first: DVec2::new(0.2, 5.0),
            farthest: 0.0,
            moved: 0,
            cov: [[1.0, 0.0], [0.0, 1.0]],
        };
        // A wide cluster on a wall at the world's edge: its centre already within its radius
        // of the bound, jitter outward does not throw it across the world.
        assert!(!reflect(&mut t, DVec2::new(0.21, 5.0), &b));
        assert_eq!(t.position, DVec2::new(0.2, 5.0));
        // A disc that crossed the line this prediction comes back mirrored.
        t.position = DVec2::new(19.2, 5.0);
        t.velocity = DVec2::new(1.0, 0.5);
        assert!(reflect(&mut t, DVec2::new(18.9, 4.8), &b));
        assert!(
            (t.position - DVec2::new(18.8, 5.0)).length() < 1e-12,
            "{t:?}"
        );
        assert_eq!(t.velocity, DVec2::new(-1.0, 0.5));
    }

    #[test]
    fn a_mover_hidden_for_a_while_is_taken_up_again_by_its_track() {
        // A disc crossing 4 m ahead at 1 m/s, seen for 1.5 s, hidden for 0.8 s (longer than
        // `max_unseen_s`: its track is dropped), then seen again where it has got to. Its old
        // track takes it up again, with its id and its velocity, at the first scan back; a
        // post that was never seen to move is forgotten for good.
        let spec = LaserSpec::jackal();
        let params = TrackerParams::default();
        assert!(params.max_unseen_s < 0.7 && params.revive_s > 0.9);
        let mut laser = Laser::new(spec, bounds(), Vec::new());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut tracker = Tracker::new(params);
        let x = DVec2::new(10.0, 5.0);
        let v = DVec2::new(1.0, 0.0);
        let heading = std::f64::consts::FRAC_PI_2;
        let keep = |p: DVec2| (p - x).length() < 9.0 && p.y > 6.0;
        let mut ranges = vec![0f32; spec.beams];
        let mut before = None;
        for k in 0..=50 {
            let t = k as f64 * 0.05;
            let hidden = (1.5..2.3).contains(&t);
            let disc = Shape::Circle {
                center: DVec2::new(7.5, 9.0) + v * t,
                radius: 0.35,
            };
            let world: Vec<Geom> = if hidden {
                Vec::new()
            } else {
                Geom::new(&disc).into_iter().collect()
            };
            laser.scan(x, heading, &world, &mut rng, &mut ranges);
            let scan = Scan::of(&spec, t, x, heading, &ranges);
            tracker.update(&scan, keep);
            if (t - 1.45).abs() < 1e-9 {
                assert_eq!(tracker.tracks().len(), 1, "{:?}", tracker.tracks());
                before = Some(tracker.tracks()[0]);
            }
            if (t - 2.25).abs() < 1e-9 {
                assert!(tracker.tracks().is_empty(), "{:?}", tracker.tracks());
            }
            if (t - 2.3).abs() < 1e-9 {
                let old = before.expect("tracked before it was hidden");
                assert!(old.moved > 0, "{old:?}");
                let back = tracker.tracks();
                assert_eq!(back.len(), 1, "{back:?}");
                assert_eq!(back[0].id, old.id, "{back:?}");
                assert!(back[0].hits > old.hits, "{back:?}");
                assert!((back[0].velocity - v).length() < 0.15, "{back:?}");
                let truth = DVec2::new(7.5, 9.0) + v * t;
                assert!((back[0].position - truth).length() < 0.1, "{back:?}");
            }
        }
    }

    #[test]
    fn a_sliver_of_a_tracked_disc_moves_the_track_to_the_disc_not_to_the_sliver() {
        // A track of a 0.5 m disc, and a cluster of three hits on its near side (no circle
        // fitted): the measured centre is taken a radius beyond the hits, toward the
        // predicted centre, and the track keeps its radius.
        let mut t = Track {
            id: 1,
            position: DVec2::new(5.0, 0.0),
            velocity: DVec2::ZERO,
            radius: 0.5,
            seen: 0.0,
            hits: 10,
            first: DVec2::new(5.0, 0.0),
            farthest: 0.0,
            moved: 3,
            cov: [[0.01, 0.0], [0.0, 0.1]],
        };
        // The hits' centroid 0.04 m nearer than the disc's surface (4.5): the disc has
        // come 0.04 m toward the sensor.
        let sliver = (DVec2::new(4.46, 0.0), 0.02, false, false);
        correct(&mut t, sliver, 0.03 * 0.03, 0.05);
        assert!((t.radius - 0.5).abs() < 1e-12, "{t:?}");
        assert!(t.position.x < 5.0 && t.position.x > 4.9, "{t:?}");
        assert!(t.position.y.abs() < 1e-12, "{t:?}");
        // A fitted circle is taken as measured.
        let mut u = t;
        correct(
            &mut u,
            (DVec2::new(4.0, 0.0), 0.3, false, true),
            0.03 * 0.03,
            0.1,
        );
        assert!(u.radius < t.radius && u.position.x < 4.6, "{u:?}");
    }

    #[test]
    fn a_circle_is_fitted_from_an_arc() {
        let c = DVec2::new(3.0, -1.0);
        let arc: Vec<DVec2> = (0..20)
            .map(|k| c + DVec2::from_angle(2.0 + k as f64 * 0.05) * 0.5)
            .collect();
        let (centre, r) = fit_circle(&arc).expect("a fit");
        assert!((centre - c).length() < 1e-9 && (r - 0.5).abs() < 1e-9);
    }
}
