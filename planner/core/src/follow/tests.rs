//! The followers' tests: plans, replans, the fusion escape, the hybrid.

use super::*;
use crate::Planner;
use crate::params::Params;
use crate::step::{Mode, Placement};
use crate::world::{Bounds, Shape};

pub(crate) fn setup(params: Params) -> PlannerSetup {
    PlannerSetup {
        bounds: Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(40.0, 20.0),
        },
        static_map: Vec::new(),
        map_cell: None,
        goal: DVec2::new(30.0, 10.0),
        radius: 0.25,
        footprint: None,
        max_speed: 1.0,
        goal_tolerance: 0.1,
        dt: 0.05,
        drive: None,
        params,
    }
}

pub(crate) fn observe(step: u64, x: DVec2, obstacles: &[SensedObstacle]) -> Observation<'_> {
    Observation {
        step,
        time: step as f64 * 0.05,
        position: x,
        velocity: DVec2::ZERO,
        heading: 0.0,
        twist: Default::default(),
        obstacles,
        scan: None,
    }
}

pub(crate) fn disc(id: u32, c: DVec2, r: f64, v: DVec2) -> SensedObstacle {
    SensedObstacle {
        id,
        shape: Shape::Circle {
            center: c,
            radius: r,
        },
        velocity: v,
    }
}

/// The follower's first plan from `x`, with no repulsion; the repulsion for its next
/// steps.
pub(crate) fn first_plan(
    follower: &mut Follower,
    s: &PlannerSetup,
    env: &Environment,
    x: DVec2,
) -> Repulsion {
    let rep = Repulsion {
        total: DVec2::ZERO,
        terms: Vec::new(),
        min_clearance: s.params.rho0,
        static_clearance: s.params.rho0,
    };
    let mut out = StepOutput::default();
    follower
        .step(s, env, &observe(0, x, &[]), &rep, &mut out)
        .expect("a first plan");
    rep
}

pub(crate) fn replans(out: &StepOutput) -> Vec<ReplanReason> {
    out.events
        .iter()
        .filter_map(|e| match e {
            Event::Replanned { reason, .. } => Some(*reason),
            _ => None,
        })
        .collect()
}

#[test]
fn fusion_waypoints_in_the_detection_circle_pull_with_the_goal() {
    let p = Params::default();
    let mut planner = Planner::new(Algorithm::Fusion, setup(p));
    let x = DVec2::new(5.0, 10.0);
    let out = planner.step(&observe(0, x, &[]));
    assert_eq!(replans(&out), vec![ReplanReason::Start]);
    assert_eq!(out.mode, Some(Mode::Fusion));
    let path = out.path.as_ref().expect("first plan");
    // On an empty world the plan is the straight line; waypoints every spacing.
    assert_eq!(path.key_points, vec![x, DVec2::new(30.0, 10.0)]);
    // The waypoints ahead within the detection radius pull (eq. 1 form, gain k_wp),
    // together with the goal.
    let inside: Vec<DVec2> = path
        .waypoints
        .iter()
        .copied()
        .filter(|w| {
            (*w - x).length() <= p.detection_radius
                && (*w - x).length() >= p.waypoint_spacing - 1e-9
        })
        .collect();
    assert_eq!(
        out.attracting, inside,
        "passed waypoint (the start) excluded"
    );
    let expected = p.k_att * (DVec2::new(30.0, 10.0) - x)
        + inside.iter().map(|w| p.k_wp * (*w - x)).sum::<DVec2>();
    assert!(
        (out.f_att - expected).length() < 1e-9,
        "{} vs {expected}",
        out.f_att
    );
    assert!(
        (out.velocity.length() - 1.0).abs() < 1e-12,
        "capped at max_speed"
    );
}

#[test]
fn deviation_detection_replans_fusion_dd_but_not_fusion() {
    let p = Params::default();
    let far = DVec2::new(10.0, 10.0 + p.deviation_alpha + 0.5);
    let near = DVec2::new(10.0, 10.0 + 0.5 * p.deviation_alpha);
    for (algorithm, expect) in [(Algorithm::FusionDd, true), (Algorithm::Fusion, false)] {
        let mut planner = Planner::new(algorithm, setup(p));
        planner.step(&observe(0, DVec2::new(5.0, 10.0), &[]));
        // Within alpha of the path: no replan (eq. 11 not satisfied).
        let later = (p.replan_interval_s / 0.05) as u64 + 1;
        let out = planner.step(&observe(later, near, &[]));
        assert!(replans(&out).is_empty(), "{algorithm}: {:?}", out.events);
        // Beyond alpha: fusion-dd replans from where it is; fusion keeps its plan.
        let out = planner.step(&observe(later + 1, far, &[]));
        let r = replans(&out);
        if expect {
            assert!(
                matches!(r.as_slice(), [ReplanReason::Deviation { distance }] if *distance > p.deviation_alpha),
                "{r:?}"
            );
            assert_eq!(out.path.as_ref().map(|p| p.key_points[0]), Some(far));
        } else {
            assert!(r.is_empty(), "{algorithm} never replans");
        }
    }
}

#[test]
fn a_newly_seen_obstacle_on_the_path_triggers_a_replan() {
    let p = Params::default();
    let mut planner = Planner::new(Algorithm::FusionDd, setup(p));
    let x = DVec2::new(5.0, 10.0);
    planner.step(&observe(0, x, &[]));
    let later = (p.replan_interval_s / 0.05) as u64 + 1;
    // A static disc appears 2 m ahead on the path: blocked, replanned around it.
    let seen = [disc(7, DVec2::new(7.5, 10.0), 0.5, DVec2::ZERO)];
    let out = planner.step(&observe(later, x, &seen));
    assert_eq!(replans(&out), vec![ReplanReason::Blocked { obstacle: 7 }]);
    let path = out.path.expect("new plan");
    let g = Geom::new(&seen[0].shape).expect("disc");
    for w in path.key_points.windows(2) {
        assert!(
            g.sweep_clear(w[0], w[1], 0.25, 0.0),
            "the new plan avoids it"
        );
    }
    // Off the path (behind the robot): no replan.
    let mut planner = Planner::new(Algorithm::FusionDd, setup(p));
    planner.step(&observe(0, x, &[]));
    let behind = [disc(8, DVec2::new(2.0, 10.0), 0.5, DVec2::ZERO)];
    assert!(replans(&planner.step(&observe(later, x, &behind))).is_empty());
}

#[test]
fn the_look_ahead_is_not_taken_through_an_obstacle_seen_since_the_plan() {
    let p = Params::default();
    let mut planner = Planner::new(Algorithm::Hybrid, setup(p));
    let x = DVec2::new(5.0, 10.0);
    let first = planner.step(&observe(0, x, &[]));
    assert_eq!(first.lookahead, Some(DVec2::new(5.0 + p.lookahead, 10.0)));
    // A post appears 1 m ahead, on the line to that look-ahead, before the replan interval:
    // the plan still runs through it, the look-ahead no longer does.
    let seen = [disc(7, DVec2::new(6.0, 10.0), 0.2, DVec2::ZERO)];
    let out = planner.step(&observe(1, x, &seen));
    assert!(replans(&out).is_empty(), "no replan before the interval");
    let carrot = out.lookahead.expect("a look-ahead");
    let g = Geom::new(&seen[0].shape).expect("disc");
    assert!(g.sweep_clear(x, carrot, 0.25, 0.0), "{carrot}");
    assert!(carrot.x > x.x, "still along the plan: {carrot}");
}

#[test]
fn a_replan_that_finds_no_path_keeps_the_plan() {
    let p = Params::default();
    let mut planner = Planner::new(Algorithm::FusionDd, setup(p));
    let x = DVec2::new(5.0, 10.0);
    planner.step(&observe(0, x, &[]));
    let later = (p.replan_interval_s / 0.05) as u64 + 1;
    // A wall across the whole world appears ahead: the blocked-path replan finds no path.
    let wall = [SensedObstacle {
        id: 9,
        shape: Shape::Rect {
            center: DVec2::new(7.5, 10.0),
            half_extents: DVec2::new(0.2, 10.0),
            angle: 0.0,
        },
        velocity: DVec2::ZERO,
    }];
    let out = planner.step(&observe(later, x, &wall));
    assert!(out.give_up.is_none(), "{:?}", out.give_up);
    assert!(
        out.events.iter().any(|e| matches!(
            e,
            Event::ReplanFailed { reason: ReplanReason::Blocked { obstacle: 9 }, error, .. }
                if error.contains("no path")
        )),
        "{:?}",
        out.events
    );
    assert!(out.velocity.length() > 0.0, "it keeps following its plan");
    // Tried again only after replan_interval_s.
    let out = planner.step(&observe(later + 1, x, &wall));
    assert!(
        !out.events
            .iter()
            .any(|e| matches!(e, Event::ReplanFailed { .. }))
    );
}

#[test]
fn a_waypoint_escape_goes_on_until_the_robot_is_nearer_the_goal_than_the_minimum() {
    // A pocket open away from the goal: the plan leads out backwards and around, and
    // the goal's pull would lead back in from anywhere on the way out.
    let p = Params::default();
    let mut s = setup(p);
    let wall = |center: DVec2, half_extents: DVec2| Shape::Rect {
        center,
        half_extents,
        angle: 0.0,
    };
    s.static_map = vec![
        wall(DVec2::new(8.25, 10.0), DVec2::new(0.25, 2.25)),
        wall(DVec2::new(6.5, 12.0), DVec2::new(1.5, 0.25)),
        wall(DVec2::new(6.5, 8.0), DVec2::new(1.5, 0.25)),
    ];
    let env = Environment::new(s.bounds, s.static_map.clone());
    let mut follower = Follower::new(Algorithm::FusionDd, &s);
    let minimum = DVec2::new(7.3, 10.0);
    let floor = (s.goal - minimum).length() - p.rho0;
    let rep = first_plan(&mut follower, &s, &env, minimum);
    let mut out = StepOutput::default();
    let mut target = follower
        .escape_to_waypoint(&s, &env, &observe(0, minimum, &[]), &mut out)
        .expect("the way out is in sight");
    let mut x = minimum;
    let mut chained = 0;
    for step in 1..50 {
        assert!(env.sweep_free(x, target, s.radius, 0.0), "{x} -> {target}");
        // The robot arrives at the target.
        x = target;
        let mut out = StepOutput::default();
        follower
            .step(&s, &env, &observe(step, x, &[]), &rep, &mut out)
            .expect("a step");
        match &out.virtual_target {
            Some(next) => {
                assert!(
                    (s.goal - x).length() >= floor,
                    "goes on only while not rho0 nearer the goal"
                );
                assert!(out.events.iter().any(|e| matches!(
                    e,
                    Event::VirtualTargetPlaced {
                        kind: Placement::PlanPointOn,
                        ..
                    }
                )));
                target = next.point;
                chained += 1;
            }
            None => {
                assert!((s.goal - x).length() < floor, "released at {x}");
                break;
            }
        }
    }
    assert!(out_of_pocket(x), "{x}");
    assert!(chained >= 1, "the way out takes more than one line");

    fn out_of_pocket(x: DVec2) -> bool {
        x.x > 8.5 || x.y > 12.25 || x.y < 7.75
    }
}

#[test]
fn a_waypoint_escape_gives_way_to_a_mover() {
    let p = Params::default();
    let s = setup(p);
    let mut env = Environment::new(s.bounds, Vec::new());
    let mut follower = Follower::new(Algorithm::FusionDd, &s);
    let x = DVec2::new(5.0, 10.0);
    let rep = first_plan(&mut follower, &s, &env, x);
    let mut out = StepOutput::default();
    let target = follower
        .escape_to_waypoint(&s, &env, &observe(0, x, &[]), &mut out)
        .expect("the plan's waypoints are in sight in an empty world");
    assert!((target - x).length() > p.vt_reach);
    // Nothing near: the robot heads for it, the repulsion ignored.
    let mut out = StepOutput::default();
    follower
        .step(&s, &env, &observe(1, x, &[]), &rep, &mut out)
        .expect("a step");
    assert_eq!(out.virtual_target.as_ref().map(|v| v.point), Some(target));
    // A mover within slow_radius: the field takes over again.
    // Off the straight line to the target, so that only its nearness counts.
    let mover = [disc(3, DVec2::new(6.0, 11.5), 0.3, DVec2::new(0.0, 0.5))];
    env.set_sensed(&mover);
    let mut out = StepOutput::default();
    follower
        .step(&s, &env, &observe(2, x, &mover), &rep, &mut out)
        .expect("a step");
    assert!(out.virtual_target.is_none());
    assert!(out.events.iter().any(|e| matches!(
        e,
        Event::VirtualTargetReleased {
            reason: Released::MoverNear,
            ..
        }
    )));
}

#[test]
fn the_hybrid_leaves_the_way_of_a_mover_on_collision_course() {
    let p = Params::default();
    let s = setup(p);
    let (dt, r) = (s.dt, s.radius);
    let mut planner = Planner::new(Algorithm::Hybrid, s);
    let mut x = DVec2::new(5.0, 10.0);
    planner.step(&observe(0, x, &[]));
    // A disc 3 m ahead comes straight at the robot at 1 m/s, along the robot's way. In a
    // closed loop of 4 s (the disc moving on, the robot by its commands): never touched,
    // and the robot leaves the line to let it pass (it may first slow down: the speed cap
    // near movers; the evasion does the rest).
    let (mut c, v_o) = (DVec2::new(8.0, 10.0), DVec2::new(-1.0, 0.0));
    let mut aside: f64 = 0.0;
    for k in 1..=80u64 {
        let mover = [disc(1, c, 0.5, v_o)];
        let out = planner.step(&observe(k, x, &mover));
        x += out.velocity * dt;
        c += v_o * dt;
        assert!((c - x).length() > 0.5 + r, "touched at step {k}: {x} {c}");
        aside = aside.max((x.y - 10.0).abs());
    }
    assert!(aside > 0.5, "it steps aside: {aside}");
    assert!(c.x < x.x, "the disc has passed");
}

#[test]
fn astar_follows_the_key_points_exactly() {
    let p = Params::default();
    let mut s = setup(p);
    s.static_map = vec![Shape::Rect {
        center: DVec2::new(15.0, 10.0),
        half_extents: DVec2::new(1.0, 6.0),
        angle: 0.0,
    }];
    let mut planner = Planner::new(Algorithm::AStar, s);
    let mut x = DVec2::new(5.0, 10.0);
    let out = planner.step(&observe(0, x, &[]));
    let keys = out.path.expect("plan").key_points;
    assert!(keys.len() >= 3, "around the wall: {keys:?}");
    let mut visited = vec![x];
    for k in 1..2000 {
        let out = planner.step(&observe(k, x, &[]));
        x += out.velocity * 0.05;
        visited.push(x);
        if (x - DVec2::new(30.0, 10.0)).length() < 1e-9 {
            break;
        }
    }
    for key in &keys {
        assert!(
            visited.iter().any(|v| (*v - *key).length() < 1e-9),
            "key point {key} visited"
        );
    }
}

#[test]
fn a_fusion_escape_enters_a_gap_it_fits_by_centimetres_from_its_axis() {
    // `planner generate tight-goal --seed 33`, instance 26: the goal between two boxes with
    // 0.02 m to spare each side. The plan's key points cut the near box's corner into the
    // gap; from the plan point the escape reached, no straight line goes in, so the fusions
    // stopped at a minimum 0.8 m short. The escape now goes first to the start of a straight
    // approach (on the gap's axis), lands on it, and goes straight in.
    let text = r#"
name = "tight-between"
[world]
min = [0.0, 0.0]
max = [17.658, 17.123]
[robot]
start = [15.887, 15.788]
goal = [7.389, 9.363]
radius = 0.25
max_speed = 1.0
[sim]
max_time = 150.0
[[obstacle]]
shape = "rect"
center = [6.497, 9.546]
half_extents = [0.612, 0.762]
angle_deg = 168.383
[[obstacle]]
shape = "rect"
center = [8.067, 9.223]
half_extents = [0.418, 0.829]
angle_deg = 168.383
"#;
    let scenario = crate::world::Scenario::parse(text, std::path::Path::new("tight-between.toml"))
        .expect("scenario");
    for algorithm in [Algorithm::Fusion, Algorithm::FusionDd] {
        let mut approaches = 0;
        let report = crate::sim::run(&scenario, algorithm, &Params::default(), |rec| {
            approaches += rec
                .output
                .events
                .iter()
                .filter(|e| {
                    matches!(
                        e,
                        Event::VirtualTargetPlaced {
                            kind: Placement::Approach,
                            ..
                        }
                    )
                })
                .count();
        });
        assert_eq!(
            report.outcome,
            crate::sim::Outcome::Reached,
            "{algorithm}: {report:?}"
        );
        assert!(approaches >= 1, "{algorithm}: entered by an approach");
    }
}

#[test]
fn an_escape_along_the_plan_follows_it_round_a_wall_until_rho0_nearer_the_goal() {
    // A wall across the way: a straight line to a plan point beyond its end grazes the end,
    // the plan goes round. The escape along the plan drives its look-ahead point, never into
    // the wall, and is released once the robot is rho0 nearer the goal than where it began.
    let p = Params::default();
    let mut s = setup(p);
    s.static_map = vec![Shape::Rect {
        center: DVec2::new(8.25, 10.0),
        half_extents: DVec2::new(0.25, 4.0),
        angle: 0.0,
    }];
    let env = Environment::new(s.bounds, s.static_map.clone());
    let mut follower = Follower::new(Algorithm::FusionDd, &s);
    let start = DVec2::new(7.5, 10.0);
    let floor = (s.goal - start).length() - p.rho0;
    let rep = first_plan(&mut follower, &s, &env, start);
    let mut out = StepOutput::default();
    follower
        .escape_along_plan(&s, &env, &observe(0, start, &[]), "a test", &mut out)
        .expect("a plan to follow");
    let mut x = start;
    let mut released = false;
    for step in 1..2000 {
        let mut out = StepOutput::default();
        let v = follower
            .step(&s, &env, &observe(step, x, &[]), &rep, &mut out)
            .expect("a step");
        if out.events.iter().any(|e| {
            matches!(
                e,
                Event::VirtualTargetReleased {
                    reason: Released::Reached,
                    ..
                }
            )
        }) {
            released = true;
            break;
        }
        assert!(out.virtual_target.is_some(), "escaping at step {step}");
        assert!(v.length() > 0.5 * s.max_speed, "at speed: {v}");
        let next = x + v * s.dt;
        assert!(env.sweep_free(x, next, s.radius, 0.0), "{x} -> {next}");
        x = next;
    }
    assert!(released, "released at {x}");
    assert!((s.goal - x).length() < floor, "rho0 nearer the goal: {x}");
    assert!(x.x > 8.5, "round the wall: {x}");
}

#[test]
fn a_footprint_in_a_passage_barely_wider_than_itself_looks_ahead_along_the_plan() {
    // The Jackal facing up a passage 12 mm from the wall on its right; the wall on its left
    // ends beside its rear. The plan steps to a cell centre beside it, then leads up and to
    // the left. Facing along any line to the plan from where it stands, a corner would swing
    // into the wall on its right: the look-ahead is the line its inscribed disc keeps clear,
    // up the plan, not the key point beside it.
    let mut s = jackal(Params::default());
    s.static_map = vec![
        Shape::Rect {
            center: DVec2::new(10.0 + 0.165 + 0.012 + 0.1, 10.0),
            half_extents: DVec2::new(0.1, 3.0),
            angle: 0.0,
        },
        Shape::Rect {
            center: DVec2::new(10.0 - 0.165 - 0.05 - 0.1, 8.45),
            half_extents: DVec2::new(0.1, 1.45),
            angle: 0.0,
        },
    ];
    let env = Environment::new(s.bounds, s.static_map.clone());
    let mut follower = Follower::new(Algorithm::Hybrid, &s);
    let x = DVec2::new(10.0, 10.0);
    let key_points = vec![x, DVec2::new(9.89, 10.0), DVec2::new(9.5, 11.5)];
    let length = key_points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
    follower.plan.path = Some(GlobalPath {
        waypoints: key_points.clone(),
        key_points,
        grid_cost: length,
        length,
        method: crate::global::PlanMethod::GridAStar,
    });
    let carrot = follower
        .lookahead_point(&s, &env, x)
        .expect("a look-ahead on a plan");
    assert!(carrot.y > 10.5, "{carrot}");
    let core = 0.165;
    assert!(env.sweep_free(x, carrot, core, 0.0), "{carrot}");
}

/// [`setup`] with the Jackal's footprint and drive limits.
pub(crate) fn jackal(params: Params) -> PlannerSetup {
    let mut s = setup(params);
    s.footprint = Some(vec![
        DVec2::new(-0.21, -0.165),
        DVec2::new(0.21, -0.165),
        DVec2::new(0.21, 0.165),
        DVec2::new(-0.21, 0.165),
    ]);
    s.radius = 0.21f64.hypot(0.165);
    s.drive = Some(crate::world::DriveLimits::JACKAL);
    s
}
