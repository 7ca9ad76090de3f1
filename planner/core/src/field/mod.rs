//! The fields and detectors of the survey: what every APF planner computes each step.
//!
//! | idea | equations | submodule |
//! |---|---|---|
//! | attractive and repulsive fields, their sum | eqs. 1-4 | `apf` |
//! | local-minimum detection | eq. 5 (force), eq. 6 (displacement) | `minimum` |
//! | collision-risk judgement of the direct line | Hao 2023, step 1 of contour tracing | `risk` |
//! | the way into a goal with little room | the risk judgement's corridor, kept to the goal's room | `approach` |

mod apf;
mod approach;
mod minimum;
mod risk;

pub use apf::{
    Repulsion, attractive_force, attractive_potential, repulsion, repulsive_magnitude,
    repulsive_potential, total_potential,
};
pub use approach::{Approach, approach};
pub use minimum::{Criterion, MinimumDetector};
pub use risk::{Risk, corridor_margin, inflated_outline, judge};
