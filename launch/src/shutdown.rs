//! How a process is stopped, as ROS 2 launch stops one: SIGINT first; SIGTERM if it is still
//! there after its `sigterm_timeout_s`; SIGKILL if it is still there `sigkill_timeout_s` after
//! that. A second stop request (a second Ctrl-C) forces SIGKILL at once. Pure: time is passed
//! in, the signal to send comes out.

use std::time::{Duration, Instant};

/// The signals of the sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sig {
    Int,
    Term,
    Kill,
}

impl Sig {
    pub fn name(self) -> &'static str {
        match self {
            Sig::Int => "SIGINT",
            Sig::Term => "SIGTERM",
            Sig::Kill => "SIGKILL",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Running,
    /// SIGINT sent at this instant.
    Interrupted(Instant),
    /// SIGTERM sent at this instant.
    Terminated(Instant),
    Killed,
}

/// One process's way from running to gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StopSequence {
    pub stage: Stage,
    sigterm_after: Duration,
    sigkill_after: Duration,
}

impl StopSequence {
    pub fn new(sigterm_after: Duration, sigkill_after: Duration) -> StopSequence {
        StopSequence {
            stage: Stage::Running,
            sigterm_after,
            sigkill_after,
        }
    }

    /// Asks the process to stop: SIGINT, once.
    pub fn request(&mut self, now: Instant) -> Option<Sig> {
        match self.stage {
            Stage::Running => {
                self.stage = Stage::Interrupted(now);
                Some(Sig::Int)
            }
            _ => None,
        }
    }

    /// Forces it: SIGKILL now, once.
    pub fn force(&mut self) -> Option<Sig> {
        match self.stage {
            Stage::Killed => None,
            _ => {
                self.stage = Stage::Killed;
                Some(Sig::Kill)
            }
        }
    }

    /// Called periodically: a stop past its timeout goes one signal further.
    pub fn tick(&mut self, now: Instant) -> Option<Sig> {
        match self.stage {
            Stage::Interrupted(at) if now.duration_since(at) >= self.sigterm_after => {
                self.stage = Stage::Terminated(now);
                Some(Sig::Term)
            }
            Stage::Terminated(at) if now.duration_since(at) >= self.sigkill_after => {
                self.stage = Stage::Killed;
                Some(Sig::Kill)
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn sigint_then_sigterm_then_sigkill_each_after_its_timeout() {
        let t0 = Instant::now();
        let mut s = StopSequence::new(ms(2000), ms(1000));
        assert_eq!(s.tick(t0 + ms(10_000)), None, "nothing while running");
        assert_eq!(s.request(t0), Some(Sig::Int));
        assert_eq!(s.request(t0 + ms(10)), None, "SIGINT once");
        assert_eq!(s.tick(t0 + ms(1999)), None);
        assert_eq!(s.tick(t0 + ms(2000)), Some(Sig::Term));
        assert_eq!(s.tick(t0 + ms(2999)), None);
        assert_eq!(s.tick(t0 + ms(3000)), Some(Sig::Kill));
        assert_eq!(s.tick(t0 + ms(9000)), None, "once killed, done");
        assert_eq!(s.force(), None);
    }

    #[test]
    fn a_second_request_forces_at_once() {
        let t0 = Instant::now();
        let mut s = StopSequence::new(ms(5000), ms(5000));
        assert_eq!(s.request(t0), Some(Sig::Int));
        assert_eq!(s.force(), Some(Sig::Kill));
        assert_eq!(s.stage, Stage::Killed);
        assert_eq!(s.tick(t0 + ms(20_000)), None);
    }

    #[test]
    fn zero_timeouts_escalate_on_each_tick() {
        let t0 = Instant::now();
        let mut s = StopSequence::new(Duration::ZERO, Duration::ZERO);
        assert_eq!(s.request(t0), Some(Sig::Int));
        assert_eq!(s.tick(t0), Some(Sig::Term));
        assert_eq!(s.tick(t0), Some(Sig::Kill));
    }
}
