//! Artificial Potential Field path planning: the pure, deterministic algorithm core.
//!
//! No I/O happens below the scenario loader: given the same inputs every function returns the
//! same outputs, so a run in one process and a run split over several give the same trajectory.

pub mod geometry;
pub mod movingai;
pub mod scenario;
