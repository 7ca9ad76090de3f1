//! What the planner knows of the world: the walls, the static map (known from the start) and
//! the obstacles its sensor reported this step. Every local query a planner makes goes here.

use glam::DVec2;

use crate::world::{Aabb, Bounds, Geom, GridIndex, Separation, Shape};

/// Clearance the step guard keeps from every known obstacle (m).
pub const GUARD_MARGIN: f64 = 0.01;
/// The step guard's margin at `clearance`: [`GUARD_MARGIN`], or half the clearance when the
/// robot is closer than twice that (a robot at the margin itself could take no step at all).
pub(super) fn guard_margin_at(clearance: f64) -> f64 {
    GUARD_MARGIN.min(0.5 * clearance.max(0.0))
}

/// One obstacle as the sensor reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct SensedObstacle {
    /// Stable across steps: the obstacle's index in the scenario.
    pub id: u32,
    /// Its shape where it is now.
    pub shape: Shape,
    /// Its velocity as reported (m/s).
    pub velocity: DVec2,
}

impl SensedObstacle {
    /// Whether it moves (a reported velocity other than zero).
    pub fn is_moving(&self) -> bool {
        self.velocity.length_squared() >= 1e-18
    }
}

/// Names one obstacle the planner knows of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ObstacleRef {
    /// A world bound: 0 left, 1 right, 2 bottom, 3 top.
    Wall(u8),
    /// A static-map obstacle, by index.
    Static(u32),
    /// A sensed obstacle, by id.
    Sensed(u32),
}

impl std::fmt::Display for ObstacleRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ObstacleRef::Wall(i) => write!(
                f,
                "wall/{}",
                ["left", "right", "bottom", "top"][*i as usize % 4]
            ),
            ObstacleRef::Static(i) => write!(f, "map/{i}"),
            ObstacleRef::Sensed(i) => write!(f, "obstacle/{i}"),
        }
    }
}

/// The planner's environment.
#[derive(Debug, Clone)]
pub struct Environment {
    /// The world's walls.
    pub bounds: Bounds,
    pub(super) statics: Vec<Geom>,
    static_shapes: Vec<Shape>,
    pub(super) index: GridIndex,
    pub(super) sensed: Vec<(SensedObstacle, Geom)>,
}

impl Environment {
    /// An environment with a static map and nothing sensed yet.
    pub fn new(bounds: Bounds, static_map: Vec<Shape>) -> Environment {
        let statics: Vec<Geom> = static_map.iter().filter_map(Geom::new).collect();
        let index = GridIndex::new(statics.iter().map(Geom::aabb).collect(), 2.0);
        Environment {
            bounds,
            statics,
            static_shapes: static_map,
            index,
            sensed: Vec::new(),
        }
    }

    /// Replaces the sensed obstacles with this step's report.
    pub fn set_sensed(&mut self, sensed: &[SensedObstacle]) {
        self.sensed.clear();
        for s in sensed {
            if let Some(g) = Geom::new(&s.shape) {
                self.sensed.push((s.clone(), g));
            }
        }
    }

    /// The sensed obstacles of this step.
    pub fn sensed(&self) -> impl Iterator<Item = &SensedObstacle> {
        self.sensed.iter().map(|(s, _)| s)
    }

    /// The sensed obstacles of this step with their parry shapes, built once in
    /// [`Environment::set_sensed`].
    pub fn sensed_geoms(&self) -> impl Iterator<Item = (&SensedObstacle, &Geom)> {
        self.sensed.iter().map(|(s, g)| (s, g))
    }

    /// The static map's shapes.
    pub fn static_shapes(&self) -> &[Shape] {
        &self.static_shapes
    }

    /// The shape of a known obstacle (walls have none).
    pub fn shape(&self, r: ObstacleRef) -> Option<&Shape> {
        match r {
            ObstacleRef::Wall(_) => None,
            ObstacleRef::Static(i) => self.static_shapes.get(i as usize),
            ObstacleRef::Sensed(id) => self
                .sensed
                .iter()
                .find(|(s, _)| s.id == id)
                .map(|(s, _)| &s.shape),
        }
    }

    /// The velocity of a known obstacle (zero for walls and the static map).
    pub fn velocity(&self, r: ObstacleRef) -> DVec2 {
        match r {
            ObstacleRef::Sensed(id) => self
                .sensed
                .iter()
                .find(|(s, _)| s.id == id)
                .map(|(s, _)| s.velocity)
                .unwrap_or(DVec2::ZERO),
            _ => DVec2::ZERO,
        }
    }

    pub(super) fn geom(&self, r: ObstacleRef) -> Option<&Geom> {
        match r {
            ObstacleRef::Wall(_) => None,
            ObstacleRef::Static(i) => self.statics.get(i as usize),
            ObstacleRef::Sensed(id) => self.sensed.iter().find(|(s, _)| s.id == id).map(|(_, g)| g),
        }
    }

    /// Calls `f` for every obstacle (walls included) whose boundary is within `radius` of `p`,
    /// with its separation from `p` (distance to the boundary, not to the robot's disc).
    pub fn for_each_near(&self, p: DVec2, radius: f64, mut f: impl FnMut(ObstacleRef, Separation)) {
        for (i, w) in self.bounds.walls(p).into_iter().enumerate() {
            if w.distance <= radius {
                f(ObstacleRef::Wall(i as u8), w);
            }
        }
        let q = Aabb { min: p, max: p }.inflated(radius);
        self.index.for_each_overlapping(&q, |i| {
            let s = self.statics[i].separation(p);
            if s.distance <= radius {
                f(ObstacleRef::Static(i as u32), s);
            }
        });
        for (o, g) in &self.sensed {
            if g.aabb().distance_to(p) <= radius {
                let s = g.separation(p);
                if s.distance <= radius {
                    f(ObstacleRef::Sensed(o.id), s);
                }
            }
        }
    }

    /// Whether a wall or a static-map obstacle lies within `d` of `p` (what the planner knew
    /// before it sensed anything).
    pub fn known_within(&self, p: DVec2, d: f64) -> bool {
        if self.bounds.walls(p).iter().any(|w| w.distance <= d) {
            return true;
        }
        // Stops at the first shape within `d`.
        let q = Aabb { min: p, max: p }.inflated(d);
        !self
            .index
            .all_overlapping(&q, |i| !self.statics[i].within(p, d))
    }

    /// The nearest obstacle within `radius` of `p` (walls included), if any.
    pub fn nearest(&self, p: DVec2, radius: f64) -> Option<(ObstacleRef, Separation)> {
        let mut best: Option<(ObstacleRef, Separation)> = None;
        self.for_each_near(p, radius, |r, s| {
            if best.as_ref().is_none_or(|b| s.distance < b.1.distance) {
                best = Some((r, s));
            }
        });
        best
    }

    /// Obstacles (walls included) that a disc of radius `r` swept from `a` to `b` comes within
    /// `margin` of, in a deterministic order.
    pub fn sweep_blockers(&self, a: DVec2, b: DVec2, r: f64, margin: f64) -> Vec<ObstacleRef> {
        let mut out = Vec::new();
        let (walls_a, walls_b) = (self.bounds.walls(a), self.bounds.walls(b));
        for i in 0..4 {
            let (wa, wb) = (walls_a[i].distance, walls_b[i].distance);
            // The world is convex: a sweep stays inside when its ends do.
            if wa.min(wb) < r {
                out.push(ObstacleRef::Wall(i as u8));
            }
        }
        let q = Aabb::around(&[a, b]).inflated(r + margin);
        self.index.for_each_overlapping(&q, |i| {
            if !self.statics[i].sweep_clear(a, b, r, margin) {
                out.push(ObstacleRef::Static(i as u32));
            }
        });
        for (o, g) in &self.sensed {
            if g.aabb().overlaps(&q) && !g.sweep_clear(a, b, r, margin) {
                out.push(ObstacleRef::Sensed(o.id));
            }
        }
        out
    }

    /// The clearance the step guard keeps for a disc of radius `r` at `p` when it moves by
    /// up to `reach`: [`GUARD_MARGIN`], or half the clearance when the disc is already closer
    /// than that. `None` when nothing is within `reach` and the margin.
    pub fn guard_margin(&self, p: DVec2, r: f64, reach: f64) -> Option<f64> {
        let (_, near) = self.nearest(p, r + reach + GUARD_MARGIN)?;
        Some(guard_margin_at(near.distance - r))
    }

    /// Whether a disc of radius `r` swept from `a` to `b` keeps `margin` from everything.
    pub fn sweep_free(&self, a: DVec2, b: DVec2, r: f64, margin: f64) -> bool {
        if self
            .bounds
            .walls(a)
            .iter()
            .chain(self.bounds.walls(b).iter())
            .any(|w| w.distance < r)
        {
            return false;
        }
        let q = Aabb::around(&[a, b]).inflated(r + margin);
        let mut free = true;
        self.index.for_each_overlapping(&q, |i| {
            if free && !self.statics[i].sweep_clear(a, b, r, margin) {
                free = false;
            }
        });
        free && self
            .sensed
            .iter()
            .all(|(_, g)| !g.aabb().overlaps(&q) || g.sweep_clear(a, b, r, margin))
    }

    /// Whether a disc of radius `r` at `p` keeps `margin` from everything.
    pub fn disc_free(&self, p: DVec2, r: f64, margin: f64) -> bool {
        self.nearest(p, r + margin)
            .is_none_or(|(_, s)| s.distance >= r + margin)
    }

    /// Of `candidates`, the one nearest to `x` (as a one-element list; empty if none).
    pub fn first_along(&self, candidates: &[ObstacleRef], x: DVec2) -> Vec<ObstacleRef> {
        candidates
            .iter()
            .filter_map(|c| self.geom(*c).map(|g| (*c, g.separation(x).distance)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .map(|(c, _)| vec![c])
            .unwrap_or_default()
    }

    /// The obstacles connected to `seeds` by gaps narrower than `gap` (the robot cannot pass
    /// between them), searched within `reach` of `around`. Walls are not included.
    pub fn cluster(
        &self,
        seeds: &[ObstacleRef],
        gap: f64,
        around: DVec2,
        reach: f64,
    ) -> Vec<ObstacleRef> {
        let mut members: Vec<ObstacleRef> = seeds
            .iter()
            .copied()
            .filter(|r| !matches!(r, ObstacleRef::Wall(_)))
            .collect();
        let mut frontier = members.clone();
        let area = Aabb {
            min: around,
            max: around,
        }
        .inflated(reach);
        while let Some(m) = frontier.pop() {
            let Some(g) = self.geom(m) else { continue };
            let q = g.aabb().inflated(gap);
            let mut near = Vec::new();
            // A candidate joins when it lies in the area and its gap to the member is too
            // narrow for the robot.
            let joins = |r: ObstacleRef, other: &Geom| {
                other.aabb().overlaps(&area) && !members.contains(&r) && g.gap(other) < gap
            };
            self.index.for_each_overlapping(&q, |i| {
                let r = ObstacleRef::Static(i as u32);
                if joins(r, &self.statics[i]) {
                    near.push(r);
                }
            });
            for (o, og) in &self.sensed {
                let r = ObstacleRef::Sensed(o.id);
                if og.aabb().overlaps(&q) && joins(r, og) {
                    near.push(r);
                }
            }
            for r in near {
                if !members.contains(&r) {
                    members.push(r);
                    frontier.push(r);
                }
            }
            if members.len() > 4096 {
                break;
            }
        }
        members.sort_unstable();
        members
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_guard_keeps_its_margin_or_half_the_clearance_below_twice_it() {
        assert_eq!(guard_margin_at(0.04), GUARD_MARGIN);
        assert_eq!(guard_margin_at(0.02), GUARD_MARGIN);
        // A robot 1.5 cm from an obstacle may still step to 0.75 cm: at the margin itself it
        // could take no step at all, and a goal with a centimetre to spare is out of reach.
        assert_eq!(guard_margin_at(0.015), 0.0075);
        assert_eq!(guard_margin_at(-0.1), 0.0);
    }
}
