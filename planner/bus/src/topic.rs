//! The services of the stack, each a name paired with its payload type, and the settings every
//! side opens them with.

use std::fmt;
use std::marker::PhantomData;

use crate::{CommandSample, MapSample, ObstacleSample, PoseSample, ScanSample, StatusSample};

/// A publish-subscribe service (with the event service of the same name) and its payload
/// type: a port opened on a `Topic<T>` carries `T` and nothing else.
pub struct Topic<T> {
    name: &'static str,
    buffer: usize,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    const fn new(name: &'static str, buffer: usize) -> Topic<T> {
        Topic {
            name,
            buffer,
            _payload: PhantomData,
        }
    }

    /// The service name.
    pub const fn name(&self) -> &'static str {
        self.name
    }

    /// The subscriber buffer (the same on every side).
    pub const fn buffer(&self) -> usize {
        self.buffer
    }
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Topic<T> {}

impl<T> fmt::Debug for Topic<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Topic({})", self.name)
    }
}

/// Samples a subscriber keeps unread; lockstep never has more than one in flight, so this only
/// matters to observers (the viewer bridge, other clients) that fall behind a fast run. The
/// small samples (pose, command, status) get a deep buffer; the 21 KB obstacle sample and the
/// map a shallow one.
pub const BUFFER: usize = 16;
/// The buffer of the small samples' services.
pub const DEEP_BUFFER: usize = 512;
/// Samples a late subscriber gets on connecting (the map: the one it needs).
pub const HISTORY: usize = 1;
pub const MAX_PUBLISHERS: usize = 2;
pub const MAX_SUBSCRIBERS: usize = 8;
/// Notifiers per event service: the publishers and two more (a restarted process's port may
/// linger until its node is cleaned up).
pub const MAX_NOTIFIERS: usize = MAX_PUBLISHERS + 2;

/// The robot's pose, every step, from `sensor-sim`.
pub const POSE: Topic<PoseSample> = Topic::new("apf/pose", DEEP_BUFFER);
/// The sensed obstacles, every step before the pose, from `sensor-sim`.
pub const OBSTACLES: Topic<ObstacleSample> = Topic::new("apf/obstacles", BUFFER);
/// The planner's velocity command, answering each pose.
pub const COMMAND: Topic<CommandSample> = Topic::new("apf/command", DEEP_BUFFER);
/// The world, the task and the static map, once (with history), from `sensor-sim`.
pub const MAP: Topic<MapSample> = Topic::new("apf/map", BUFFER);
/// The planner's forces, mode, virtual target and new plans, every step.
pub const STATUS: Topic<StatusSample> = Topic::new("apf/status", DEEP_BUFFER);
/// A laser scan, every step before the pose, from `sensor-sim` (a scenario with a laser).
pub const SCAN: Topic<ScanSample> = Topic::new("apf/scan", BUFFER);
