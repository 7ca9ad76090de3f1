//! A trajectory checked against the true world from its file alone: no planner, no state of
//! the run, only the scenario and the poses (`planner verify`). Any trajectory in the
//! trajectory file's format can be checked (`planner plan --trajectory`, a stack run's
//! `trajectory.csv`, or one written by another stack), so a result does not rest on the
//! planner's word.
//!
//! Between two rows the robot is taken to have moved as the scenario's drive can:
//! - a holonomic disc along the straight segment, at most `max_speed`;
//! - a differential robot along the one exact unicycle arc that joins the two poses (the
//!   chord along the mean heading; a pose beside that line is a sideways move no
//!   differential drive makes), its forward speed and turn rate within the robot's limits
//!   and changing from row to row by at most what its accelerations allow (from rest; but
//!   into the `end` row, where the run stopped within the step).
//!
//! Each move is swept against the true world as the simulator sweeps it (the static map of
//! `[world]`, or `[map]` without it, and each `[[obstacle]]` moving over the step): the disc
//! along the segment, the footprint turning along the arc. The verdict gives the least
//! clearance, the first contact, every limit broken (the first few said) and whether the
//! last pose is within `goal_tolerance` of the goal.

use glam::DVec2;

use crate::sim::{Truth, World};
use crate::world::unicycle::{self, wrap};
use crate::world::{DriveLimits, Scenario, Twist};

/// One row of a trajectory file: where the robot was at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The step of the row.
    pub step: u64,
    /// The time (s).
    pub time: f64,
    /// The position (m).
    pub position: DVec2,
    /// The heading (rad).
    pub heading: f64,
    /// Whether the row is the run's end (`mode` = `end`): where the robot stood when the run
    /// stopped, within the step after the row before (a contact, or the clock stopped).
    pub end: bool,
}

/// A trajectory file that cannot be read: the line, the column and the rule broken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: `{field}`: {rule}")]
pub struct TrajectoryError {
    /// The line (1-based; the header is line 1).
    pub line: usize,
    /// The column's name (the whole row: `row`).
    pub field: String,
    /// The rule it breaks.
    pub rule: String,
}

/// The columns a trajectory file must have (others are ignored).
const COLUMNS: [&str; 5] = ["step", "time", "x", "y", "heading"];

/// Reads a trajectory file's text: a CSV header naming at least `step`, `time`, `x`, `y` and
/// `heading`, then one row a pose, times increasing.
pub fn parse_trajectory(text: &str) -> Result<Vec<Pose>, TrajectoryError> {
    let err = |line: usize, field: &str, rule: String| TrajectoryError {
        line,
        field: field.to_string(),
        rule,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| err(1, "row", "the file is empty (a header is required)".into()))?
        .split(',')
        .map(str::trim)
        .collect();
    let mode = header.iter().position(|h| *h == "mode");
    let mut at = [0usize; 5];
    for (k, name) in COLUMNS.iter().enumerate() {
        at[k] = header.iter().position(|h| h == name).ok_or_else(|| {
            err(
                1,
                name,
                format!(
                    "the header has no `{name}` column (it needs {})",
                    COLUMNS.join(", ")
                ),
            )
        })?;
    }
    let mut poses: Vec<Pose> = Vec::new();
    for (i, row) in lines.enumerate() {
        let line = i + 2;
        if row.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() < header.len() {
            return Err(err(
                line,
                "row",
                format!("has {} fields, the header {}", cells.len(), header.len()),
            ));
        }
        let number = |k: usize| -> Result<f64, TrajectoryError> {
            let (name, cell) = (COLUMNS[k], cells[at[k]]);
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(
                    line,
                    name,
                    format!("must be a finite number, found {cell:?}"),
                )),
            }
        };
        let step_cell = cells[at[0]];
        let step = step_cell.parse::<u64>().map_err(|_| {
            err(
                line,
                "step",
                format!("must be a whole number >= 0, found {step_cell:?}"),
            )
        })?;
        let time = number(1)?;
        if let Some(last) = poses.last()
            && time <= last.time
        {
            return Err(err(
                line,
                "time",
                format!("must increase from row to row: {time} after {}", last.time),
            ));
        }
        poses.push(Pose {
            step,
            time,
            position: DVec2::new(number(2)?, number(3)?),
            heading: number(4)?,
            end: mode.is_some_and(|m| cells[m] == "end"),
        });
    }
    if poses.is_empty() {
        return Err(err(2, "row", "no pose after the header".into()));
    }
    Ok(poses)
}

/// Where the robot first touched something.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// The row the move began at.
    pub step: u64,
    /// The time of the contact (s).
    pub time: f64,
    /// Where the robot was then (m).
    pub position: DVec2,
}

/// A limit a move broke.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// The row the move began at.
    pub step: u64,
    /// What was broken, with the figures.
    pub rule: String,
}

/// What a trajectory did in the true world.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Poses read.
    pub poses: usize,
    /// The least clearance of the robot's body over every move (m; 0 at a contact).
    pub min_clearance: f64,
    /// The first contact, if any.
    pub contact: Option<Contact>,
    /// Every limit broken, in order.
    pub violations: Vec<Violation>,
    /// The last pose's distance to the goal (m).
    pub final_distance: f64,
    /// Whether the last pose is within `goal_tolerance` of the goal.
    pub reached: bool,
}

impl Verdict {
    /// Whether the trajectory is clean and reached: no contact, no limit broken, the goal.
    pub fn passed(&self) -> bool {
        self.contact.is_none() && self.violations.is_empty() && self.reached
    }
}

/// Slack on the limits (m/s, rad/s): the arc recovered from two poses a step apart carries
/// the rounding of the closed form that drove it (measured up to 2e-6 m/s on arcs of tiny
/// turn rate, whose radius is huge); a limit broken by less is not said.
const SLACK: f64 = 1e-4;

/// Checks `poses` against `scenario`'s true world and its robot's limits.
pub fn verify(scenario: &Scenario, poses: &[Pose]) -> Verdict {
    let world = World::new(scenario);
    let robot = &scenario.robot;
    let mut verdict = Verdict {
        poses: poses.len(),
        min_clearance: f64::INFINITY,
        contact: None,
        violations: Vec::new(),
        final_distance: f64::INFINITY,
        reached: false,
    };
    // No pose (which `parse_trajectory` never gives): nothing reached.
    let (Some(first), Some(last_pose)) = (poses.first(), poses.last()) else {
        verdict.min_clearance = 0.0;
        return verdict;
    };
    let (mut before, mut after) = (Truth::default(), Truth::default());
    world.obstacles_at(first.time, &mut before);
    let mut last = Twist::default();
    for pair in poses.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let dt = b.time - a.time;
        world.obstacles_at(b.time, &mut after);
        // A differential robot's move is the arc joining the two poses; a disc's, the segment.
        let twist = robot.limits.map(|_| arc_between(a, b));
        let broken = match (robot.limits, twist) {
            (Some(limits), Some((t, sideways))) => {
                let broken = limits_broken(&limits, t, sideways, last, dt, b.end);
                last = t;
                broken
            }
            _ => {
                let speed = (b.position - a.position).length() / dt;
                (speed > robot.max_speed + SLACK)
                    .then(|| format!("speed {speed:.6} m/s over max_speed {}", robot.max_speed))
                    .into_iter()
                    .collect()
            }
        };
        verdict.violations.extend(
            broken
                .into_iter()
                .map(|rule| Violation { step: a.step, rule }),
        );
        let (swept, contact) = match twist {
            Some((t, _)) => world.sweep_arc(a.position, a.heading, t, dt, &before, &after),
            None => world.sweep(a.position, b.position, &before, &after),
        };
        verdict.min_clearance = verdict.min_clearance.min(swept);
        if let Some(s) = contact {
            verdict.min_clearance = 0.0;
            verdict.contact = verdict.contact.or(Some(Contact {
                step: a.step,
                time: a.time + s * dt,
                position: match twist {
                    Some((t, _)) => unicycle::arc(a.position, a.heading, t, s * dt).0,
                    None => a.position.lerp(b.position, s),
                },
            }));
        }
        std::mem::swap(&mut before, &mut after);
    }
    let end = last_pose.position;
    verdict.final_distance = (end - robot.goal).length();
    verdict.reached = verdict.final_distance <= robot.goal_tolerance;
    if !verdict.min_clearance.is_finite() {
        // One pose: where it stands.
        verdict.min_clearance = world.clearance(end, &before).max(0.0);
    }
    verdict
}

/// What a differential robot's move (`twist` over `dt`, `sideways` off its arc, after
/// `last`) breaks of `limits`. Into the run's end the robot may stop short (a contact, or the
/// clock stopped), so that move is not held to the accelerations.
fn limits_broken(
    limits: &DriveLimits,
    twist: Twist,
    sideways: f64,
    last: Twist,
    dt: f64,
    end: bool,
) -> Vec<String> {
    let mut out = Vec::new();
    if sideways > 1e-6 {
        out.push(format!(
            "moves {sideways:.6} m sideways of the arc its headings allow (a differential drive cannot)"
        ));
    }
    if twist.v > limits.max_speed + SLACK {
        out.push(format!(
            "forward speed {:.6} m/s over max_speed {}",
            twist.v, limits.max_speed
        ));
    }
    if -twist.v > limits.max_reverse_speed + SLACK {
        out.push(format!(
            "reverses at {:.6} m/s, over max_reverse_speed {}",
            -twist.v, limits.max_reverse_speed
        ));
    }
    if twist.omega.abs() > limits.max_turn_rate + SLACK {
        out.push(format!(
            "turn rate {:.6} rad/s over max_turn_rate {}",
            twist.omega.abs(),
            limits.max_turn_rate
        ));
    }
    let (dv, dw) = ((twist.v - last.v).abs(), (twist.omega - last.omega).abs());
    if !end && dv > limits.max_accel * dt + SLACK {
        out.push(format!(
            "speed changes by {dv:.6} m/s in {dt} s, over max_accel {} m/s^2",
            limits.max_accel
        ));
    }
    if !end && dw > limits.max_turn_accel * dt + SLACK {
        out.push(format!(
            "turn rate changes by {dw:.6} rad/s in {dt} s, over max_turn_accel {} rad/s^2",
            limits.max_turn_accel
        ));
    }
    out
}

/// The unicycle arc from `a` to `b` over their time apart, and how far `b` lies off it
/// sideways (m): the chord of an exact arc runs along the mean of its end headings.
fn arc_between(a: Pose, b: Pose) -> (Twist, f64) {
    let dt = b.time - a.time;
    let turn = wrap(b.heading - a.heading);
    let chord = b.position - a.position;
    let along_dir = DVec2::from_angle(a.heading + 0.5 * turn);
    let along = chord.dot(along_dir);
    let sideways = chord.perp_dot(along_dir).abs();
    let half = 0.5 * turn;
    // The arc's length from its chord: s = chord (half / sin(half)).
    let length = if half.abs() < 1e-9 {
        along
    } else {
        along * half / half.sin()
    };
    (
        Twist {
            v: length / dt,
            omega: turn / dt,
        },
        sideways,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "step,time,x,y,vx,vy,mode,heading,v,omega\n";

    #[test]
    fn bad_files_name_the_line_and_the_column() {
        let e = parse_trajectory("step,time,x,y\n").expect_err("no heading");
        assert_eq!((e.line, e.field.as_str()), (1, "heading"));
        let e = parse_trajectory(&format!(
            "{HEADER}0,0,1,1,0,0,a,0,0,0\n1,0,1,1,0,0,a,0,0,0\n"
        ))
        .expect_err("time stands");
        assert_eq!((e.line, e.field.as_str()), (3, "time"));
        let e = parse_trajectory(&format!("{HEADER}0,0,1,nan,0,0,a,0,0,0\n")).expect_err("nan");
        assert_eq!((e.line, e.field.as_str()), (2, "y"));
        let e = parse_trajectory(&format!("{HEADER}-1,0,1,1,0,0,a,0,0,0\n")).expect_err("step");
        assert_eq!(e.field, "step");
        let e = parse_trajectory(HEADER).expect_err("no rows");
        assert_eq!(e.line, 2);
    }

    #[test]
    fn an_arc_is_recovered_from_its_ends_and_a_sideways_move_is_seen() {
        let a = Pose {
            step: 0,
            time: 0.0,
            position: DVec2::new(1.0, 2.0),
            heading: 0.3,
            end: false,
        };
        let twist = Twist {
            v: 0.8,
            omega: -1.7,
        };
        let (end, heading) = unicycle::arc(a.position, a.heading, twist, 0.05);
        let b = Pose {
            step: 1,
            time: 0.05,
            position: end,
            heading,
            end: false,
        };
        let (t, sideways) = arc_between(a, b);
        assert!(
            (t.v - 0.8).abs() < 1e-9 && (t.omega + 1.7).abs() < 1e-9,
            "{t:?}"
        );
        assert!(sideways < 1e-12);
        let slid = Pose {
            position: end + DVec2::from_angle(heading + 1.57) * 0.01,
            ..b
        };
        assert!(arc_between(a, slid).1 > 0.009);
    }
}
