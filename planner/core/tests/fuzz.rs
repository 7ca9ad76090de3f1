//! Property-based fuzzing of the file readers: scenario files and MovingAI maps (the bus
//! samples are fuzzed in `planner-bus`). (`cargo fuzz` needs a nightly toolchain, which this project's
//! machine does not have; proptest runs on stable, in the normal test run.) Each property: no
//! input makes the reader panic, and whatever it accepts is valid.
//!
//! More cases: `PROPTEST_CASES=100000 cargo test -p planner --test fuzz --release`.

use std::path::Path;

use planner::world::GridMap;
use planner::world::Scenario;
use proptest::prelude::*;

const VALID: &str = include_str!("../../../launch/scenarios/dynamic/crossing.toml");

/// Lines a scenario is made of, to splice into mutated files.
const FRAGMENTS: [&str; 41] = [
    "[world]",
    "[robot]",
    "[sim]",
    "[sensor]",
    "[[obstacle]]",
    "[grid]",
    "min = [0.0, 0.0]",
    "max = [20.0, 20.0]",
    "max = [1e308, 1e308]",
    "min = [nan, 0.0]",
    "start = [2.0, 10.0]",
    "goal = [18.0, 10.0]",
    "radius = 0.25",
    "radius = -1",
    "radius = inf",
    "shape = \"circle\"",
    "shape = \"rect\"",
    "shape = \"polygon\"",
    "shape = \"blob\"",
    "center = [9.0, 16.0]",
    "half_extents = [0.5, 0.5]",
    "points = [[0.0, 0.0], [1.0, 0.0]]",
    "points = [[0.0, 0.0], [2.0, 0.0], [1.0, 1.0]]",
    "velocity = [0.0, -0.5]",
    "path = [[1.0, 1.0]]",
    "speed = 0.4",
    "loop = true",
    "dt = 0.0",
    "max_time = 1e309",
    "range = -3",
    "seed = -1",
    "name = \"x\"",
    "name = \"Bad Name\"",
    "map = \"../../movingai/dao/arena2.map\"",
    "cell_size = 0",
    "angle_deg = 1e300",
    "unknown = 1",
    "= =",
    "[",
    "\"",
    "\u{0}",
];

proptest! {
    #![proptest_config(ProptestConfig {
        // 400 cases in the normal test run; PROPTEST_CASES for a longer campaign.
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(400),
        .. ProptestConfig::default()
    })]

    #[test]
    fn scenario_parser_never_panics_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = Scenario::parse(&text, Path::new("fuzz.toml"));
    }

    #[test]
    fn scenario_parser_never_panics_on_mutated_files(
        cut in 0usize..VALID.len(),
        inserts in proptest::collection::vec((0usize..40, any::<prop::sample::Index>()), 0..6),
    ) {
        let cut = (0..=cut).rev().find(|c| VALID.is_char_boundary(*c)).unwrap_or(0);
        let mut lines: Vec<String> = VALID[..cut].lines().map(str::to_string).collect();
        for (at, which) in inserts {
            let at = at.min(lines.len());
            lines.insert(at, FRAGMENTS[which.index(FRAGMENTS.len())].to_string());
        }
        let text = lines.join("\n");
        if let Ok(s) = Scenario::parse(&text, Path::new("launch/scenarios/dynamic/fuzz.toml")) {
            // Accepted means valid: finite bounds, a positive radius, a positive step.
            prop_assert!(s.bounds.min.is_finite() && s.bounds.max.is_finite());
            prop_assert!(s.robot.radius > 0.0 && s.robot.radius.is_finite());
            prop_assert!(s.sim.dt > 0.0 && s.sim.max_time.is_finite());
        }
    }

    #[test]
    fn map_parser_never_panics(
        h in 0usize..6,
        w in 0usize..6,
        cells in proptest::collection::vec(prop::sample::select(vec!['.', '@', 'T', 'G', 'x', '\t']), 0..40),
        header in prop::sample::select(vec!["type octile", "type grid", "", "type octile\r"]),
    ) {
        let rows: Vec<String> = cells.chunks(w.max(1)).map(|c| c.iter().collect()).collect();
        let text = format!("{header}\nheight {h}\nwidth {w}\nmap\n{}\n", rows.join("\n"));
        if let Ok(m) = GridMap::parse(&text, Path::new("fuzz.map")) {
            prop_assert_eq!(m.blocked.len(), m.width * m.height);
        }
    }
}
