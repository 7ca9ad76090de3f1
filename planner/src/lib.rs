//! Artificial Potential Field path planning: the pure, deterministic algorithm core.
//!
//! No I/O happens below the scenario loader: given the same inputs every function returns the
//! same outputs, so a run in one process and a run split over several give the same trajectory.

pub mod algorithm;
pub mod apf;
pub mod bapf;
pub mod bus;
pub mod contour;
pub mod env;
pub mod fusion;
pub mod geometry;
pub mod global;
pub mod grid;
pub mod imapf;
pub mod li_vtp;
pub mod minimum;
pub mod movingai;
pub mod optimal;
pub mod params;
pub mod record;
pub mod risk;
pub mod scenario;
pub mod sim;
pub mod suites;
