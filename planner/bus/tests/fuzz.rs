//! Property-based fuzzing of the bus-sample validation: whatever a sample holds, decoding
//! accepts only finite values within capacity, and never panics. 400 cases per property in the
//! normal test run; `PROPTEST_CASES` for a longer campaign.

use planner_bus::{MAX_OBSTACLES, ObstacleSample, PoseSample, WireObstacle};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig {
        // 400 cases in the normal test run; PROPTEST_CASES for a longer campaign.
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(400),
        .. ProptestConfig::default()
    })]

    #[test]
    fn obstacle_samples_decode_or_are_rejected(
        count in 0u32..80,
        overflow in 0u32..3,
        kinds in proptest::collection::vec(0u32..4, MAX_OBSTACLES),
        values in proptest::collection::vec(
            prop::sample::select(vec![0.0, 1.0, -1.0, 0.5, f64::NAN, f64::INFINITY, 1e308, -0.0]),
            7,
        ),
        vertex_count in 0u32..20,
    ) {
        let mut s = ObstacleSample { count, overflow, ..ObstacleSample::default() };
        for (i, o) in s.obstacles.iter_mut().enumerate() {
            *o = WireObstacle {
                id: i as u32,
                kind: kinds[i],
                vertex_count,
                cx: values[0],
                cy: values[1],
                angle: values[2],
                ex: values[3],
                ey: values[4],
                vx: values[5],
                vy: values[6],
                ..WireObstacle::default()
            };
        }
        let mut out = Vec::new();
        if s.decode(&mut out).is_ok() {
            prop_assert!(out.len() <= MAX_OBSTACLES && out.len() == count as usize);
            for o in &out {
                prop_assert!(o.velocity.is_finite());
                prop_assert!(o.shape.center().is_finite());
            }
        }
    }

    #[test]
    fn pose_samples_are_valid_only_when_finite(
        v in proptest::collection::vec(prop::sample::select(vec![0.0, 2.5, f64::NAN, f64::NEG_INFINITY]), 6),
    ) {
        let p = PoseSample {
            sim_time: v[0],
            x: v[1],
            y: v[2],
            heading: v[3],
            vx: v[4],
            vy: v[5],
            ..PoseSample::default()
        };
        prop_assert_eq!(p.validate().is_ok(), v.iter().all(|x| x.is_finite()));
    }
}
