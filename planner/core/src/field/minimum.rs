//! Local-minimum detection, both criteria of the survey (after Xie et al. via Li et al.):
//! eq. 5, `|F_att + sum F_rep| < eps` (the forces balance), and eq. 6, `|x - x_a| < alpha s_a`
//! (over a window of travel, the displacement is a small share of the distance travelled:
//! the robot oscillates or circles). Either one fires. Eq. 6 has a limit case the ratio
//! cannot judge: a robot that hardly moves at all (`s_a` near 0, so `alpha s_a` is too). It
//! is a minimum as well ([`Criterion::Stall`]): over a full window the robot travelled less
//! than `min_window_travel`. Nothing switches detection off, near the goal or elsewhere, so a
//! robot that stands still is always detected.

use std::collections::VecDeque;

use glam::DVec2;

/// Which criterion fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Criterion {
    /// Eq. 5: the resultant force is below `eps`.
    #[serde(rename = "eq5")]
    ForceBalance,
    /// Eq. 6: displacement below `alpha` times the distance travelled over the window.
    #[serde(rename = "eq6")]
    Displacement,
    /// Eq. 6's limit case: over a full window the robot travelled less than
    /// `min_window_travel` (it stands still or creeps).
    #[serde(rename = "stall")]
    Stall,
}

impl Criterion {
    /// The equation's label, as recordings and reports name it.
    pub fn label(self) -> &'static str {
        match self {
            Criterion::ForceBalance => "eq5",
            Criterion::Displacement => "eq6",
            Criterion::Stall => "stall",
        }
    }
}

/// The detector: feed it every control step.
#[derive(Debug, Clone)]
pub struct MinimumDetector {
    eps: f64,
    alpha: f64,
    window: usize,
    min_travel: f64,
    /// (position, cumulative distance travelled) of the last `window + 1` steps.
    history: VecDeque<(DVec2, f64)>,
}

impl MinimumDetector {
    /// `window` in steps; eq. 6 is judged once the robot travelled `min_travel` metres in the
    /// window, and below that travel over a full window the robot has stalled.
    pub fn new(eps: f64, alpha: f64, window: usize, min_travel: f64) -> Self {
        MinimumDetector {
            eps,
            alpha,
            window: window.max(2),
            min_travel,
            history: VecDeque::with_capacity(window.max(2) + 1),
        }
    }

    /// Forgets the history (after an escape starts, the window restarts).
    pub fn reset(&mut self) {
        self.history.clear();
    }

    /// The displacement over the full window, once there is one.
    pub fn window_displacement(&self) -> Option<f64> {
        (self.history.len() == self.window + 1).then(|| {
            let (a, b) = (self.history[0].0, self.history[self.window].0);
            (b - a).length()
        })
    }

    /// Feeds one step: the robot's position and the magnitude of the resultant force that
    /// drives it. Returns the criterion that fired, if any (eq. 5 first).
    pub fn update(&mut self, x: DVec2, force: f64) -> Option<Criterion> {
        let cum = match self.history.back() {
            Some((p, c)) => c + (x - *p).length(),
            None => 0.0,
        };
        self.history.push_back((x, cum));
        if self.history.len() > self.window + 1 {
            self.history.pop_front();
        }
        if force < self.eps {
            return Some(Criterion::ForceBalance);
        }
        if self.history.len() == self.window + 1 {
            let (xa, ca) = self.history[0];
            let s_a = cum - ca;
            if s_a < self.min_travel {
                return Some(Criterion::Stall);
            }
            if (x - xa).length() < self.alpha * s_a {
                return Some(Criterion::Displacement);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_fires_on_small_force_only() {
        let mut d = MinimumDetector::new(0.05, 0.25, 10, 0.1);
        assert_eq!(d.update(DVec2::ZERO, 1.0), None);
        assert_eq!(d.update(DVec2::X, 0.049), Some(Criterion::ForceBalance));
        assert_eq!(d.update(DVec2::X * 2.0, 0.051), None);
    }

    #[test]
    fn eq6_fires_on_oscillation_not_on_progress() {
        let mut d = MinimumDetector::new(0.05, 0.25, 10, 0.1);
        // Straight progress: displacement equals travel.
        for i in 0..30 {
            assert_eq!(d.update(DVec2::new(i as f64 * 0.05, 0.0), 1.0), None);
        }
        d.reset();
        // Back and forth by 0.05 m: displacement 0 or 0.05 after 0.5 m of travel.
        let mut fired = None;
        for i in 0..30 {
            let x = DVec2::new(if i % 2 == 0 { 0.0 } else { 0.05 }, 0.0);
            fired = fired.or(d.update(x, 1.0));
        }
        assert_eq!(fired, Some(Criterion::Displacement));
    }

    #[test]
    fn the_window_displacement_is_known_once_the_window_is_full() {
        let mut d = MinimumDetector::new(0.05, 0.25, 4, 0.1);
        for i in 0..4 {
            d.update(DVec2::new(i as f64 * 0.1, 0.0), 1.0);
            assert_eq!(d.window_displacement(), None);
        }
        d.update(DVec2::new(0.4, 0.0), 1.0);
        assert!((d.window_displacement().expect("full") - 0.4).abs() < 1e-12);
        // Back and forth: the displacement over the window stays small however far it goes.
        for i in 0..8 {
            d.update(DVec2::new(if i % 2 == 0 { 0.45 } else { 0.4 }, 0.0), 1.0);
        }
        assert!(d.window_displacement().expect("full") < 0.1);
    }

    #[test]
    fn a_robot_that_hardly_moves_has_stalled() {
        // Tiny jitter (0.001 m) never amounts to min_travel: not eq. 6's ratio, but a stall
        // once the window is full, whatever the force.
        let mut d = MinimumDetector::new(0.05, 0.25, 10, 0.1);
        let mut fired = Vec::new();
        for i in 0..11 {
            let x = DVec2::new(if i % 2 == 0 { 0.0 } else { 0.001 }, 0.0);
            fired.push(d.update(x, 1.0));
        }
        assert!(fired[..10].iter().all(Option::is_none), "{fired:?}");
        assert_eq!(fired[10], Some(Criterion::Stall));
        // Slow but steady progress (0.011 m a step, 0.11 m over the window) is no stall.
        d.reset();
        for i in 0..40 {
            assert_eq!(d.update(DVec2::new(i as f64 * 0.011, 0.0), 1.0), None);
        }
    }
}
