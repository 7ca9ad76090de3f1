//! `dwa` in the closed loop: it reaches the goal past a post for a differential Jackal and for
//! a holonomic disc, stays inside the robot's limits, gives up honestly on an unreachable goal,
//! and reports its plan and modes.

use std::path::Path;

use crate::params::Params;
use crate::sim::{self, Outcome, StepRecord};
use crate::step::{Algorithm, Event, Mode};
use crate::world::Scenario;

const WALL: &str = r#"
name = "dwa-post"
[world]
min = [0.0, 0.0]
max = [10.0, 6.0]
[robot]
start = [1.5, 3.0]
goal = [8.5, 3.0]
ROBOT
[sim]
dt = 0.05
max_time = 60.0
[sensor]
range = 2.5
[[obstacle]]
shape = "circle"
center = [5.0, 3.2]
radius = 0.5
"#;

const JACKAL: &str = "drive = \"differential\"\nfootprint = [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]\nmax_reverse_speed = 2.0";

fn scenario(robot: &str) -> Scenario {
    Scenario::parse(&WALL.replace("ROBOT", robot), Path::new("dwa-post.toml")).expect("scenario")
}

#[test]
fn the_jackal_goes_round_the_post_within_its_window() {
    let s = scenario(JACKAL);
    let p = Params::default();
    let (mut modes, mut plans, mut twists) = (Vec::new(), 0, Vec::new());
    let mut longest = 0.0f64;
    let r = sim::run(&s, Algorithm::Dwa, &p, |rec: &StepRecord| {
        modes.push(rec.output.mode);
        plans += u32::from(rec.output.path.is_some());
        twists.extend(rec.output.twist);
        for e in &rec.output.events {
            if let Event::Replanned { length, .. } = e {
                longest = longest.max(*length);
            }
        }
    });
    assert_eq!(r.outcome, Outcome::Reached, "{r:?}");
    assert!(plans >= 2, "it planned, and again on seeing the post");
    // Straight at first (7 m: the post is out of the sensor's range), then round it.
    assert!(
        longest > 7.05,
        "navfn's plan goes round the post: {longest}"
    );
    assert!(
        modes
            .iter()
            .all(|m| matches!(m, Some(Mode::Window | Mode::Recovery)))
    );
    let d = p.dwa;
    for t in &twists {
        assert!(
            t.v <= d.max_vel_x + 1e-12 && t.v >= d.escape_vel - 1e-12,
            "{t:?}"
        );
        assert!(t.omega.abs() <= d.max_vel_theta + 1e-12, "{t:?}");
    }
    for pair in twists.windows(2) {
        // The window: what acc_lim_x and acc_lim_theta reach in one period.
        let (a, b) = (pair[0], pair[1]);
        assert!(
            (b.v - a.v).abs() <= d.acc_lim_x / d.controller_frequency + 1e-9,
            "{a:?} {b:?}"
        );
    }
}

#[test]
fn a_holonomic_disc_drives_the_unicycle_it_is_given() {
    let s = scenario("radius = 0.25");
    let r = sim::run(
        &s,
        Algorithm::Dwa,
        &Params::default(),
        |rec: &StepRecord| {
            assert!(rec.output.twist.is_none());
            assert!(rec.output.velocity.length() <= 0.5 + 1e-12);
        },
    );
    assert_eq!(r.outcome, Outcome::Reached, "{r:?}");
}

#[test]
fn a_walled_in_goal_ends_as_unreachable_after_every_recovery() {
    // Four walls round the goal, seen as the robot comes: navfn finds no plan, and after
    // planner_patience and each of move_base's recoveries the run ends, given up.
    let walls = [
        ([7.3, 3.0], [0.1, 1.3]),
        ([9.7, 3.0], [0.1, 1.3]),
        ([8.5, 1.8], [1.3, 0.1]),
        ([8.5, 4.2], [1.3, 0.1]),
    ];
    let mut text = WALL
        .replace("ROBOT", JACKAL)
        .replace("max_time = 60.0", "max_time = 120.0");
    for (c, h) in walls {
        text.push_str(&format!(
            "[[obstacle]]\nshape = \"rect\"\ncenter = [{}, {}]\nhalf_extents = [{}, {}]\n",
            c[0], c[1], h[0], h[1]
        ));
    }
    let s = Scenario::parse(&text, Path::new("dwa-walled.toml")).expect("scenario");
    let r = sim::run(&s, Algorithm::Dwa, &Params::default(), |_: &StepRecord| {});
    assert_eq!(r.outcome, Outcome::Unreachable, "{r:?}");
    assert!(r.reason.contains("navfn found no plan"), "{}", r.reason);
    assert!(r.reason.contains("every recovery"), "{}", r.reason);
}

#[test]
fn a_world_too_large_for_the_costmap_is_refused_with_the_resolution_that_fits() {
    // 1000 m x 600 m at 0.05 m: 240 M cells.
    let text = WALL
        .replace("ROBOT", JACKAL)
        .replace("max = [10.0, 6.0]", "max = [1000.0, 600.0]");
    let s = Scenario::parse(&text, Path::new("dwa-huge.toml")).expect("scenario");
    let r = sim::run(&s, Algorithm::Dwa, &Params::default(), |_: &StepRecord| {});
    assert_eq!(r.outcome, Outcome::Unreachable, "{r:?}");
    assert_eq!(r.iterations, 1, "refused at once: {r:?}");
    assert!(
        r.reason.contains("240.0 M costmap cells") && r.reason.contains("at least 0.097 m"),
        "{}",
        r.reason
    );
}
