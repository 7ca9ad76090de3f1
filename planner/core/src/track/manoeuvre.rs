//! A footprint's way out of a wedge found by a search over short moves, where no single move
//! makes room ([`super::Room`]): a lattice of poses, as a hybrid A* plans a car's parking
//! manoeuvre.
//!
//! From the pose the robot stands in, moves of [`STEP`] along arcs of a few curvatures (and
//! straight), forward and (where the robot may reverse) backward, and turns in place by
//! [`SPIN_STEP`], are tried in order of the way driven so far (Dijkstra's order: a turn
//! counts by its corners' travel, a change between forward and backward by [`GEAR`]); a pose
//! is visited once per cell of [`CELL`] and heading bin of [`BIN`]. Each move must keep the
//! margin the law keeps where the robot stands (or, if no manoeuvre does, [`TIGHT_MARGIN`])
//! from everything the planner knows where it is now, checked by clearance bisection (a
//! pose's clearance bounds every pose its footprint's points reach within that much travel).
//! The first pose from which the footprint turns in place to the way it wants keeping
//! [`GUARD_MARGIN`] ends the search; the manoeuvre is the moves to it (runs of the same move
//! merged) and that turn. At most [`MAX_EXPANSIONS`] poses are expanded with each margin,
//! within a cost of [`MAX_LENGTH`]: beyond that the search says there is none. A [`Search`]
//! runs a bounded number of expansions at a time ([`PER_STEP`] a control step in the law).
//!
//! The law drives the manoeuvre one move at a time, each from where the robot stands when it
//! begins, on its arc (the speed held to what keeps the curvature within the window), never
//! faster than it can stop from within one step, and drops it as soon as a step of it is not
//! clear (a mover, a mark the laser added): the robot can then stand still at once.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use glam::DVec2;

use crate::step::Observation;
use crate::world::unicycle::{arc, wrap};
use crate::world::{Body, DriveLimits, Environment, GUARD_MARGIN, Twist};

/// The length of one move of the search (m).
pub const STEP: f64 = 0.05;
/// The turn of one turn in place of the search (rad).
pub const SPIN_STEP: f64 = 0.15;
/// The curvatures of the search's arcs (1/m; 0: straight).
pub const CURVATURES: [f64; 7] = [0.0, 2.0, -2.0, 4.0, -4.0, 8.0, -8.0];
/// The side of a cell of the search's lattice (m).
pub const CELL: f64 = 0.02;
/// The heading bins of the search's lattice (rad).
pub const BIN: f64 = std::f64::consts::TAU / 72.0;
/// What a change between forward and backward costs the search (m).
pub const GEAR: f64 = 0.05;
/// The most poses the search expands, with each margin.
pub const MAX_EXPANSIONS: usize = 1500;
/// The most poses a control step's run of the search expands.
pub const PER_STEP: usize = 50;
/// The most the way to a pose may cost the search (m: its driving, its corners' travel in
/// turns, its changes between forward and backward).
pub const MAX_LENGTH: f64 = 2.0;
/// The margin the search keeps where none is found keeping the law's (m).
pub const TIGHT_MARGIN: f64 = 0.002;
/// How far a pose's clearance is looked for (m): beyond it a pose counts as that clear.
const CLEAR_RANGE: f64 = 0.1;
/// The fastest a manoeuvre drives (m/s) and turns in place (rad/s).
const CREEP: f64 = 0.5;
const SPIN: f64 = 2.0;
/// Within this of a move's end (m, or rad for a turn) the move is done.
const DONE: f64 = 1e-3;

/// One move of a manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Move {
    /// Along the heading for a signed length (m; negative: backward), turning at `curvature`
    /// (1/m; positive: to the left going forward) as it goes.
    Drive {
        /// The signed length (m).
        length: f64,
        /// The curvature (1/m).
        curvature: f64,
    },
    /// In place, by a signed angle (rad; positive: counter-clockwise).
    Turn {
        /// The signed angle (rad).
        angle: f64,
    },
}

impl Move {
    /// The pose this move ends in from `x`, `heading`.
    fn end(self, x: DVec2, heading: f64) -> (DVec2, f64) {
        match self {
            Move::Drive { length, curvature } => {
                let t = Twist {
                    v: length.signum(),
                    omega: curvature * length.signum(),
                };
                arc(x, heading, t, length.abs())
            }
            Move::Turn { angle } => (x, heading + angle),
        }
    }

    /// How far the footprint's farthest point travels along this move (m).
    fn travel(self, body: Body<'_>) -> f64 {
        match self {
            Move::Drive { length, curvature } => body.reach(length.abs(), length * curvature),
            Move::Turn { angle } => body.reach(0.0, angle),
        }
    }

    /// This move and `other` after it as one, if they are the same kind of move (a drive
    /// the same way along the same curvature, or a turn the same way).
    fn merge(self, other: Move) -> Option<Move> {
        match (self, other) {
            (
                Move::Drive { length, curvature },
                Move::Drive {
                    length: more,
                    curvature: k,
                },
            ) if length.signum() == more.signum() && curvature == k => Some(Move::Drive {
                length: length + more,
                curvature,
            }),
            (Move::Turn { angle }, Move::Turn { angle: more })
                if angle.signum() == more.signum() =>
            {
                Some(Move::Turn {
                    angle: angle + more,
                })
            }
            _ => None,
        }
    }
}

/// A manoeuvre under way: its moves, which one the robot is on and where that one began.
#[derive(Debug, Clone, PartialEq)]
pub struct Manoeuvre {
    moves: Vec<Move>,
    next: usize,
    /// Where the move under way began, its heading there, and the heading turned since
    /// (unwrapped).
    began: Option<(DVec2, f64, f64, f64)>,
    /// The margin the search kept (m): each step of the manoeuvre keeps it.
    pub margin: f64,
}

/// A pose the search reached: where, how far driven, and how.
#[derive(Debug, Clone, Copy)]
struct Node {
    x: DVec2,
    heading: f64,
    cost: f64,
    clearance: f64,
    parent: usize,
    by: Option<Move>,
}

/// An entry of the open list: a node's cost (non-negative, so its bits order as it does),
/// then its index (the earlier first, for a deterministic order); the least first.
type Open = Reverse<(u64, usize)>;

/// The open list's entry for `nodes[i]`.
fn open(nodes: &[Node], i: usize) -> Open {
    Reverse((nodes[i].cost.to_bits(), i))
}

/// The body's clearance at a pose, up to [`CLEAR_RANGE`].
fn clearance(env: &Environment, x: DVec2, heading: f64, body: Body<'_>) -> f64 {
    env.nearest_body(x, body.facing(heading), CLEAR_RANGE)
        .map_or(CLEAR_RANGE, |(_, s)| s.distance)
}

/// Whether `m` from the pose `(x, heading)` with clearance `c0` to the pose it ends in with
/// clearance `c1` keeps `margin`: a pose's clearance bounds every pose within that much of
/// its footprint's travel, so the move is clear when the two ends' spare clearance covers
/// its travel; otherwise it is split in two, down to a travel of a tenth of a millimetre.
#[allow(clippy::too_many_arguments)]
fn move_free(
    env: &Environment,
    body: Body<'_>,
    x: DVec2,
    heading: f64,
    c0: f64,
    m: Move,
    c1: f64,
    margin: f64,
) -> bool {
    if c0 < margin || c1 < margin {
        return false;
    }
    let travel = m.travel(body);
    if travel <= (c0 - margin) + (c1 - margin) {
        return true;
    }
    if travel < 1e-4 {
        return false;
    }
    let half = match m {
        Move::Drive { length, curvature } => Move::Drive {
            length: 0.5 * length,
            curvature,
        },
        Move::Turn { angle } => Move::Turn { angle: 0.5 * angle },
    };
    let (mx, mh) = half.end(x, heading);
    let cm = clearance(env, mx, mh, body);
    move_free(env, body, x, heading, c0, half, cm, margin)
        && move_free(env, body, mx, mh, cm, half, c1, margin)
}

/// What a search's run came to.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// A manoeuvre.
    Found(Manoeuvre),
    /// There is none within the search's budget, with either margin.
    None,
    /// Not done within the run's budget: run it again.
    Pending,
}

/// A search under way (see the module doc): run a bounded number of expansions at a time, so
/// that a control step that searches stays short.
#[derive(Debug, Clone)]
pub struct Search {
    /// The pose it searches from.
    pub from: (DVec2, f64),
    want: f64,
    margin: f64,
    moves: Vec<Move>,
    nodes: Vec<Node>,
    best: HashMap<(i64, i64, i64), f64>,
    open: BinaryHeap<Open>,
    expanded: usize,
}

/// A pose's cell and heading bin on the search's lattice.
fn key(x: DVec2, h: f64) -> (i64, i64, i64) {
    (
        (x.x / CELL).round() as i64,
        (x.y / CELL).round() as i64,
        ((wrap(h) / BIN).round() as i64).rem_euclid(72),
    )
}

impl Search {
    /// A search from `obs`'s pose for a manoeuvre to where the footprint `body` turns in
    /// place to `want` (rad) keeping [`GUARD_MARGIN`], each move keeping `margin` (then, with
    /// none, [`TIGHT_MARGIN`] if that is less).
    pub fn new(
        env: &Environment,
        obs: &Observation,
        limits: &DriveLimits,
        want: f64,
        body: Body<'_>,
        margin: f64,
    ) -> Search {
        let signs: &[f64] = if limits.max_reverse_speed > 0.0 {
            &[1.0, -1.0]
        } else {
            &[1.0]
        };
        let mut moves: Vec<Move> = Vec::new();
        for &sign in signs {
            for k in CURVATURES {
                if (k * CREEP).abs() <= limits.max_turn_rate + 1e-9 {
                    moves.push(Move::Drive {
                        length: sign * STEP,
                        curvature: k,
                    });
                }
            }
        }
        moves.push(Move::Turn { angle: SPIN_STEP });
        moves.push(Move::Turn { angle: -SPIN_STEP });
        let mut search = Search {
            from: (obs.position, obs.heading),
            want,
            margin,
            moves,
            nodes: Vec::new(),
            best: HashMap::new(),
            open: BinaryHeap::new(),
            expanded: 0,
        };
        search.restart(env, body, margin);
        search
    }

    /// Back to the start pose alone, keeping `margin`.
    fn restart(&mut self, env: &Environment, body: Body<'_>, margin: f64) {
        let (x, heading) = self.from;
        self.margin = margin;
        self.nodes = vec![Node {
            x,
            heading,
            cost: 0.0,
            clearance: clearance(env, x, heading, body),
            parent: usize::MAX,
            by: None,
        }];
        self.best.clear();
        self.best.insert(key(x, heading), 0.0);
        self.open.clear();
        self.open.push(open(&self.nodes, 0));
        self.expanded = 0;
    }

    /// Up to `budget` more expansions among what is known now.
    pub fn run(&mut self, env: &Environment, body: Body<'_>, budget: usize) -> Progress {
        let want = self.want;
        let mut spent = 0;
        loop {
            let Some(Reverse((_, order))) = self.open.pop() else {
                return self.exhausted(env, body);
            };
            let n = self.nodes[order];
            let cost = n.cost;
            // Reached more cheaply since it was opened.
            if self
                .best
                .get(&key(n.x, n.heading))
                .is_some_and(|&b| b < cost)
            {
                continue;
            }
            let turns = n.clearance >= GUARD_MARGIN
                && (env.disc_free(n.x, body.radius, GUARD_MARGIN)
                    || env.body_turn_free(n.x, body.facing(n.heading), want, GUARD_MARGIN));
            if turns && order != 0 {
                return Progress::Found(Manoeuvre::from_nodes(
                    &self.nodes,
                    order,
                    want,
                    self.margin,
                ));
            }
            if self.expanded >= MAX_EXPANSIONS {
                return self.exhausted(env, body);
            }
            if spent >= budget {
                self.open.push(open(&self.nodes, order));
                return Progress::Pending;
            }
            self.expanded += 1;
            spent += 1;
            for i in 0..self.moves.len() {
                let m = self.moves[i];
                let gear = match (n.by, m) {
                    (Some(Move::Drive { length: a, .. }), Move::Drive { length: b, .. })
                        if a.signum() != b.signum() =>
                    {
                        GEAR
                    }
                    _ => 0.0,
                };
                let c = cost + m.travel(body) + gear;
                if c > MAX_LENGTH {
                    continue;
                }
                let (x, h) = m.end(n.x, n.heading);
                let k = key(x, h);
                if self.best.get(&k).is_some_and(|&b| b <= c) {
                    continue;
                }
                let cl = clearance(env, x, h, body);
                if !move_free(env, body, n.x, n.heading, n.clearance, m, cl, self.margin) {
                    continue;
                }
                self.best.insert(k, c);
                self.nodes.push(Node {
                    x,
                    heading: h,
                    cost: c,
                    clearance: cl,
                    parent: order,
                    by: Some(m),
                });
                self.open.push(open(&self.nodes, self.nodes.len() - 1));
            }
        }
    }

    /// The search with this margin is over: again with [`TIGHT_MARGIN`] if that is less, or
    /// none.
    fn exhausted(&mut self, env: &Environment, body: Body<'_>) -> Progress {
        if TIGHT_MARGIN < self.margin {
            self.restart(env, body, TIGHT_MARGIN);
            Progress::Pending
        } else {
            Progress::None
        }
    }
}

impl Manoeuvre {
    /// The shortest manoeuvre (see the module doc) from `obs`'s pose to one from which the
    /// footprint `body` turns in place to `want` (rad) keeping [`GUARD_MARGIN`], each move
    /// keeping `margin`, or with none [`TIGHT_MARGIN`] if that is less (a footprint wedged
    /// askew may have to pass nearer than half its clearance now to get out); `None` if the
    /// search finds neither: [`Search`] run to its end.
    pub fn search(
        env: &Environment,
        obs: &Observation,
        limits: &DriveLimits,
        want: f64,
        body: Body<'_>,
        margin: f64,
    ) -> Option<Manoeuvre> {
        let mut search = Search::new(env, obs, limits, want, body, margin);
        loop {
            match search.run(env, body, usize::MAX) {
                Progress::Found(m) => return Some(m),
                Progress::None => return None,
                Progress::Pending => {}
            }
        }
    }

    /// The manoeuvre to `nodes[end]`: its moves, runs of one kind merged, and the turn to
    /// `want` there.
    fn from_nodes(nodes: &[Node], end: usize, want: f64, margin: f64) -> Manoeuvre {
        let mut path = Vec::new();
        let mut i = end;
        while let Some(m) = nodes[i].by {
            path.push(m);
            i = nodes[i].parent;
        }
        path.reverse();
        let mut moves: Vec<Move> = Vec::new();
        for m in path {
            match moves.last().and_then(|last| last.merge(m)) {
                Some(merged) => *moves.last_mut().expect("a last move") = merged,
                None => moves.push(m),
            }
        }
        let angle = wrap(want - nodes[end].heading);
        let turn = Move::Turn { angle };
        match moves.last().and_then(|last| last.merge(turn)) {
            Some(merged) => *moves.last_mut().expect("a last move") = merged,
            None if angle.abs() > DONE => moves.push(turn),
            None => {}
        }
        Manoeuvre {
            moves,
            next: 0,
            began: None,
            margin,
        }
    }

    /// Whether the step of `twist` over `dt` from `obs`'s pose keeps the margin the search
    /// kept (or `margin`, if less) from everything known where it is now, as the search
    /// checked its moves: each step of a manoeuvre can end in a stop (its moves slow to one at
    /// their ends), so the step alone is checked, not the braking after it.
    pub fn step_free(
        &self,
        env: &Environment,
        obs: &Observation,
        twist: Twist,
        dt: f64,
        body: Body<'_>,
        margin: f64,
    ) -> bool {
        let m = if twist.v.abs() > 1e-9 {
            Move::Drive {
                length: twist.v * dt,
                curvature: twist.omega / twist.v,
            }
        } else {
            Move::Turn {
                angle: twist.omega * dt,
            }
        };
        let (x, h) = m.end(obs.position, obs.heading);
        let c0 = clearance(env, obs.position, obs.heading, body);
        let c1 = clearance(env, x, h, body);
        move_free(
            env,
            body,
            obs.position,
            obs.heading,
            c0,
            m,
            c1,
            margin.min(self.margin),
        )
    }

    /// The moves, in order.
    pub fn moves(&self) -> &[Move] {
        &self.moves
    }

    /// How far the manoeuvre drives (m; its turns in place count nothing).
    pub fn length(&self) -> f64 {
        self.moves
            .iter()
            .map(|m| match m {
                Move::Drive { length, .. } => length.abs(),
                Move::Turn { .. } => 0.0,
            })
            .sum()
    }

    /// This step's twist along the move under way (the next one once it is done); `None`
    /// once the last is done.
    pub fn twist(&mut self, obs: &Observation, limits: &DriveLimits, dt: f64) -> Option<Twist> {
        while self.next < self.moves.len() {
            let (from, heading, turned, last) =
                *self
                    .began
                    .get_or_insert((obs.position, obs.heading, 0.0, obs.heading));
            let turned = turned + wrap(obs.heading - last);
            self.began = Some((from, heading, turned, obs.heading));
            let left = match self.moves[self.next] {
                Move::Drive { length, curvature } => {
                    let done = if curvature == 0.0 {
                        (obs.position - from).dot(DVec2::from_angle(heading))
                    } else {
                        turned / curvature
                    };
                    length - done
                }
                Move::Turn { angle } => angle - turned,
            };
            let whole = match self.moves[self.next] {
                Move::Drive { length, .. } => length,
                Move::Turn { angle } => angle,
            };
            if left.abs() < DONE || left * whole < 0.0 {
                self.next += 1;
                self.began = None;
                continue;
            }
            // No faster than it can stop from in one step (a manoeuvre dropped as a step of it
            // is not clear leaves the robot able to stand still at once), nor than CREEP and
            // SPIN, nor than it can stop at the move's end.
            let top_v = CREEP.min(limits.max_accel * dt);
            let top_w = SPIN.min(limits.max_turn_accel * dt);
            return Some(match self.moves[self.next] {
                Move::Drive { curvature, .. } => {
                    let stop = (2.0 * limits.max_accel * left.abs()).sqrt();
                    let turn_top = if curvature == 0.0 {
                        f64::INFINITY
                    } else {
                        top_w / curvature.abs()
                    };
                    let v = left.signum() * top_v.min(turn_top).min(stop).min(left.abs() / dt);
                    on_arc(limits, obs.twist, v, curvature, dt)
                }
                Move::Turn { .. } => {
                    let stop = (2.0 * limits.max_turn_accel * left.abs()).sqrt();
                    let omega = left.signum() * top_w.min(stop).min(left.abs() / dt);
                    let t = limits.window(obs.twist, Twist { v: 0.0, omega }, dt);
                    if t.v.abs() > 1e-9 {
                        // Still rolling: stop first.
                        limits.window(obs.twist, Twist::default(), dt)
                    } else {
                        t
                    }
                }
            });
        }
        None
    }
}

/// The twist nearest to speed `v` within the window from `now` whose turn rate keeps the
/// curvature `k` (`omega = k v`), so that the robot drives the arc it was planned on; with
/// none (turning the other way still), the window's nearest to a stop.
fn on_arc(limits: &DriveLimits, now: Twist, v: f64, k: f64, dt: f64) -> Twist {
    let (dv, dw) = (limits.max_accel * dt, limits.max_turn_accel * dt);
    let mut lo = (now.v - dv).max(-limits.max_reverse_speed);
    let mut hi = (now.v + dv).min(limits.max_speed);
    let (w_lo, w_hi) = (
        (now.omega - dw).max(-limits.max_turn_rate),
        (now.omega + dw).min(limits.max_turn_rate),
    );
    if k.abs() > 1e-12 {
        let (a, b) = (w_lo / k, w_hi / k);
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    } else if w_lo > 0.0 || w_hi < 0.0 {
        lo = f64::INFINITY;
    }
    if lo <= hi {
        let s = v.clamp(lo, hi);
        if s * v > 0.0 {
            return Twist { v: s, omega: k * s };
        }
    }
    limits.window(now, Twist::default(), dt)
}
