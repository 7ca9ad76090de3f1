//! The Ctrl-C / SIGTERM state machine of `launch`: the first signal asks every process to stop
//! (SIGTERM), the second forces (SIGKILL); a stop that takes longer than the grace period is
//! forced too. Pure: time is passed in, actions come out.

use std::time::{Duration, Instant};

/// How long processes get to stop after SIGTERM before SIGKILL.
pub const GRACE: Duration = Duration::from_secs(5);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Running,
    /// Asked to stop at this instant.
    Stopping(Instant),
    Forcing,
}

/// What the supervisor must do now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Nothing,
    /// Send SIGTERM to every process still running.
    Terminate,
    /// Send SIGKILL to every process still running.
    Kill,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shutdown {
    pub state: State,
    grace: Duration,
}

impl Shutdown {
    pub fn new(grace: Duration) -> Shutdown {
        Shutdown {
            state: State::Running,
            grace,
        }
    }

    /// A stop request: a signal, a failed process, or the run's end.
    pub fn request(&mut self, now: Instant) -> Action {
        match self.state {
            State::Running => {
                self.state = State::Stopping(now);
                Action::Terminate
            }
            State::Stopping(_) => {
                self.state = State::Forcing;
                Action::Kill
            }
            State::Forcing => Action::Nothing,
        }
    }

    /// Called periodically: a stop past its grace period is forced.
    pub fn tick(&mut self, now: Instant) -> Action {
        match self.state {
            State::Stopping(since) if now.duration_since(since) >= self.grace => {
                self.state = State::Forcing;
                Action::Kill
            }
            _ => Action::Nothing,
        }
    }

    pub fn stopping(&self) -> bool {
        self.state != State::Running
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_signal_asks_second_forces() {
        let t0 = Instant::now();
        let mut s = Shutdown::new(GRACE);
        assert_eq!(s.tick(t0), Action::Nothing);
        assert!(!s.stopping());
        assert_eq!(s.request(t0), Action::Terminate);
        assert_eq!(s.state, State::Stopping(t0));
        assert_eq!(s.tick(t0 + Duration::from_secs(1)), Action::Nothing);
        assert_eq!(s.request(t0 + Duration::from_secs(2)), Action::Kill);
        assert_eq!(s.state, State::Forcing);
        assert_eq!(
            s.request(t0 + Duration::from_secs(3)),
            Action::Nothing,
            "once forced, done"
        );
    }

    #[test]
    fn a_slow_stop_is_forced_after_the_grace_period() {
        let t0 = Instant::now();
        let mut s = Shutdown::new(Duration::from_secs(5));
        s.request(t0);
        assert_eq!(s.tick(t0 + Duration::from_millis(4999)), Action::Nothing);
        assert_eq!(s.tick(t0 + Duration::from_secs(5)), Action::Kill);
        assert_eq!(s.tick(t0 + Duration::from_secs(6)), Action::Nothing);
    }
}
