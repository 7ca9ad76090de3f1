//! ROS map_server maps (`[map] ros = ...`): Nav2's loader test map against the occupancy its
//! own test expects, the depot, TurtleBot3 sandbox and warehouse maps of Nav2 driven by every
//! A*-based planner, and bad map files. The test map and the sandbox are shipped in
//! `tests/data/ros-maps/` (Apache-2.0, with their source); the depot and the warehouse are read
//! from the data folder (`APF_DATA`, else `../shared/ros-maps/`) when it is there.

use std::path::{Path, PathBuf};
use std::process::Command;

use planner::world::Scenario;
use planner::world::rosmap::{OccupancyGrid, Unknown};
use stack_tests::{bin, fixtures, full_data, planner, report, scratch, skipped};

/// The shipped maps: Nav2's `testmap` and the TurtleBot3 sandbox.
fn maps() -> PathBuf {
    fixtures().join("ros-maps")
}

/// The folder holding map `name`: the shipped one, else the data folder's, if any.
fn map_folder(name: &str) -> Option<PathBuf> {
    let yaml = format!("{name}.yaml");
    if maps().join(&yaml).exists() {
        return Some(maps());
    }
    full_data("ros-maps", &yaml)
}

/// Nav2's `test_occ_grid` expectation for `testmap` (trinary), from the bottom row of the map
/// upward, as Nav2's `test_occ_grid` lists it.
const TESTMAP_FROM_BOTTOM: [[i8; 10]; 10] = [
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 100, 100, 100, 0, 0, 100, 100, 100, 0],
    [100, 100, 100, 100, 0, 0, 100, 100, 100, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
];

fn check_testmap(g: &OccupancyGrid) {
    assert_eq!((g.width, g.height), (10, 10));
    assert_eq!(g.resolution, 0.1);
    assert_eq!((g.origin.x, g.origin.y, g.yaw), (2.0, 3.0, 1.0));
    for (row_from_bottom, expected) in TESTMAP_FROM_BOTTOM.iter().enumerate() {
        let y = g.height - 1 - row_from_bottom;
        let got: Vec<i8> = (0..g.width).map(|x| g.at(x, y)).collect();
        assert_eq!(
            &got[..],
            &expected[..],
            "row {row_from_bottom} from the bottom"
        );
    }
}

#[test]
fn nav2s_testmap_loads_as_nav2s_own_test_expects_from_png_and_pgm() {
    let png = OccupancyGrid::load(&maps().join("testmap.yaml")).expect("testmap.yaml");
    assert!(png.image.ends_with("testmap.png"));
    check_testmap(&png);
    // The same map from the PGM: a YAML of ours naming the shared image by its full path.
    let dir = scratch("rosmap-pgm");
    let yaml = dir.join("testmap-pgm.yaml");
    std::fs::write(
        &yaml,
        format!(
            "image: {}\nresolution: 0.1\norigin: [2.0, 3.0, 1.0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: false\n",
            maps().join("testmap.pgm").display()
        ),
    )
    .expect("write");
    check_testmap(&OccupancyGrid::load(&yaml).expect("the PGM map"));
}

/// A scenario on a ROS map, in a scratch folder, naming the map's YAML by its full path.
fn scenario_on(dir: &Path, map: &str, body: &str) -> PathBuf {
    let folder = map_folder(map).unwrap_or_else(maps);
    let file = dir.join(format!("{}.toml", map.replace('_', "-")));
    std::fs::write(
        &file,
        format!(
            "name = \"ros-{}\"\n{body}\n[map]\nros = \"{}\"\n",
            map.replace('_', "-"),
            folder.join(format!("{map}.yaml")).display()
        ),
    )
    .expect("write the scenario");
    file
}

#[test]
fn a_scenario_on_the_testmap_places_its_cells_at_the_maps_origin() {
    let dir = scratch("rosmap-place");
    let file = scenario_on(
        &dir,
        "testmap",
        "[robot]\nstart = [2.25, 3.05]\ngoal = [2.95, 3.95]\nradius = 0.02\n",
    );
    let s = Scenario::load(&file).expect("scenario");
    // Without [world], the world is the map's extent from its origin.
    assert_eq!((s.bounds.min.x, s.bounds.min.y), (2.0, 3.0));
    assert!((s.bounds.max.x - 3.0).abs() < 1e-9 && (s.bounds.max.y - 4.0).abs() < 1e-9);
    let blocked = |x: f64, y: f64| {
        s.static_map().iter().any(|shape| {
            let b = shape.aabb();
            b.min.x <= x && x <= b.max.x && b.min.y <= y && y <= b.max.y
        })
    };
    // Row 1 from the bottom, columns 0-3 occupied; row 0 free; column 0 of row 5 occupied.
    assert!(blocked(2.05, 3.15) && blocked(2.35, 3.15));
    assert!(!blocked(2.05, 3.05) && !blocked(2.45, 3.15));
    assert!(blocked(2.05, 3.55) && blocked(2.65, 3.55) && !blocked(2.55, 3.55));
}

#[test]
fn unknown_cells_are_obstacles_unless_the_scenario_says_free() {
    let g = OccupancyGrid::load(&maps().join("tb3_sandbox.yaml")).expect("tb3 sandbox");
    let unknown = g.cells.iter().filter(|&&v| v == -1).count();
    assert!(unknown > g.cells.len() / 2, "the sandbox is mostly unknown");
    let as_obstacles = g.to_grid_map(Unknown::Obstacle);
    let as_free = g.to_grid_map(Unknown::Free);
    let count = |m: &planner::world::GridMap| m.blocked.iter().filter(|&&b| b).count();
    assert_eq!(count(&as_obstacles), count(&as_free) + unknown);
    let dir = scratch("rosmap-unknown");
    let file = dir.join("free.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"unknown-free\"\n[robot]\nstart = [-8.0, -8.0]\ngoal = [-2.0, -0.5]\nradius = 0.1\n[map]\nros = \"{}\"\nunknown = \"free\"\n",
            maps().join("tb3_sandbox.yaml").display()
        ),
    )
    .expect("write");
    // (-8, -8) is unknown: a valid start only when unknown is free.
    Scenario::load(&file).expect("unknown = free");
    let text = std::fs::read_to_string(&file).expect("read");
    std::fs::write(&file, text.replace("unknown = \"free\"\n", "")).expect("write");
    let e = Scenario::load(&file).expect_err("unknown cells are obstacles by default");
    assert!(e.to_string().contains("robot.start"), "{e}");
}

/// The three Nav2 demo maps, with a start and goal chosen by us across each.
const DEMOS: [(&str, &str); 3] = [
    (
        "depot",
        "[robot]\nstart = [3.0, 3.0]\ngoal = [22.0, 11.0]\nradius = 0.2\nmax_speed = 1.0\n[sim]\ndt = 0.1\nmax_time = 300\n[sensor]\nrange = 3.0\n",
    ),
    (
        "tb3_sandbox",
        "[robot]\nstart = [-2.0, -0.5]\ngoal = [1.6, 0.55]\nradius = 0.1\nmax_speed = 0.5\n[sim]\ndt = 0.1\nmax_time = 120\n[sensor]\nrange = 3.0\n",
    ),
    (
        "warehouse",
        "[robot]\nstart = [-12.0, -23.5]\ngoal = [8.0, 20.0]\nradius = 0.25\nmax_speed = 1.0\n[sim]\ndt = 0.1\nmax_time = 300\n[sensor]\nrange = 3.0\n",
    ),
];

#[test]
fn every_astar_based_planner_runs_on_nav2s_depot_sandbox_and_warehouse_maps() {
    let dir = scratch("rosmap-demos");
    let mut table = Vec::new();
    for (map, body) in DEMOS {
        if map_folder(map).is_none() {
            skipped(
                "rosmap::every_astar_based_planner_runs_on_nav2s_demo_maps",
                &format!("Nav2's `{map}` map (only the sandbox is shipped)"),
            );
            continue;
        }
        let file = scenario_on(&dir, map, body);
        let f = file.display().to_string();
        for algorithm in ["astar", "fusion", "fusion-dd", "fusion-lookahead", "hybrid"] {
            let out = planner(&["plan", "--scenario", &f, "--algorithm", algorithm, "--json"]);
            let r = report(&out);
            let outcome = r["outcome"].as_str().unwrap_or_default().to_string();
            table.push(format!("{map} {algorithm}: {outcome} ({})", r["reason"]));
            // An honest end: reached with exit 0, or another outcome with exit 1 and its
            // reason; never a collision with the map.
            assert_ne!(outcome, "collision", "{map} {algorithm}: {r}");
            assert_eq!(
                out.status.code(),
                Some(if outcome == "reached" { 0 } else { 1 }),
                "{map} {algorithm}: {r}"
            );
            // The planners that search the map itself get there.
            if matches!(algorithm, "astar" | "hybrid") {
                assert_eq!(outcome, "reached", "{map} {algorithm}: {r}");
                assert!(r["min_clearance"].as_f64() > Some(0.0), "{r}");
            }
        }
    }
    println!("{}", table.join("\n"));
}

fn write_map(dir: &Path, yaml: &str) -> PathBuf {
    let y = dir.join("bad.yaml");
    std::fs::write(&y, yaml).expect("write");
    let s = dir.join("bad.toml");
    std::fs::write(
        &s,
        "name = \"bad-map\"\n[robot]\nstart = [2.25, 3.05]\ngoal = [2.95, 3.95]\nradius = 0.02\n[map]\nros = \"bad.yaml\"\n",
    )
    .expect("write");
    s
}

#[test]
fn bad_map_files_are_exit_2_naming_the_file_the_key_and_the_rule() {
    let dir = scratch("rosmap-bad");
    let png = maps().join("testmap.png").display().to_string();
    let ok = "resolution: 0.1\norigin: [2.0, 3.0, 1.0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n";
    let cases = [
        (
            format!("image: missing.pgm\n{ok}"),
            "`image`: ",
            "cannot open the image",
        ),
        (
            format!(
                "image: {png}\nresolution: 0.1\norigin: [2.0, 3.0, 1.0]\noccupied_thresh: 0.2\nfree_thresh: 0.5\n"
            ),
            "`free_thresh`: ",
            "must be below occupied_thresh",
        ),
        (
            format!(
                "image: {png}\nresolution: 0.1\norigin: [2.0, 3.0, 1.0]\noccupied_thresh: 1.5\nfree_thresh: 0.2\n"
            ),
            "`occupied_thresh`: ",
            "from 0 to 1",
        ),
        (
            format!(
                "image: {png}\nresolution: 0.1\norigin: [2.0, 3.0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"
            ),
            "`origin`: ",
            "must be three numbers",
        ),
        (
            format!(
                "image: {png}\nresolution: 0.1\norigin: [2.0, x, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"
            ),
            "`origin`: ",
            "must be three numbers",
        ),
        (
            format!(
                "image: {png}\nresolution: -0.1\norigin: [2.0, 3.0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"
            ),
            "`resolution`: ",
            "> 0",
        ),
        (
            format!("image: {png}\n{ok}mode: fancy\n"),
            "`mode`: ",
            "trinary, scale or raw",
        ),
        (
            format!("image: {png}\n{ok}").replace("negate: 0", "negate: 7"),
            "`negate`: ",
            "must be 0, 1, false or true",
        ),
        (
            format!("image: bad.toml\n{ok}"),
            "`image`: ",
            "not a PGM or PNG image",
        ),
        (
            "image: [unclosed\n".to_string(),
            "bad.yaml: ",
            "not a map_server YAML file",
        ),
    ];
    for (yaml, key, rule) in cases {
        let scenario = write_map(&dir, &yaml);
        let out = planner(&["check", &scenario.display().to_string()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{yaml}: {err}");
        assert!(err.contains("bad.toml: `map.ros`: "), "{yaml}: {err}");
        assert!(err.contains("bad.yaml: "), "{yaml}: {err}");
        assert!(err.contains(key) && err.contains(rule), "{yaml}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_map_too_large_for_the_bus_is_refused_by_sensor_sim_naming_the_key() {
    let dir = scratch("rosmap-wire");
    // A 100 x 100 checkerboard: 5000 occupied cells that merge into no larger rectangle.
    let mut pgm = String::from("P2\n100 100\n255\n");
    for y in 0..100 {
        let row: Vec<&str> = (0..100)
            .map(|x| if (x + y) % 2 == 0 { "0" } else { "255" })
            .collect();
        pgm.push_str(&row.join(" "));
        pgm.push('\n');
    }
    std::fs::write(dir.join("checker.pgm"), pgm).expect("write");
    std::fs::write(
        dir.join("checker.yaml"),
        "image: checker.pgm\nresolution: 1.0\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\nnegate: 0\n",
    )
    .expect("write");
    let scenario = dir.join("checker.toml");
    std::fs::write(
        &scenario,
        "name = \"checker\"\n[world]\nmin = [-5.0, -5.0]\nmax = [105.0, 105.0]\n[robot]\nstart = [-2.0, -2.0]\ngoal = [-2.0, 103.0]\nradius = 0.2\n[map]\nros = \"checker.yaml\"\n",
    )
    .expect("write");
    let out = Command::new(bin("sensor-sim"))
        .args(["--scenario", &scenario.display().to_string()])
        .args(["--run-id", &format!("wire-{}", std::process::id())])
        .args(["--run-dir", &dir.join("run").display().to_string()])
        .output()
        .expect("sensor-sim");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("checker.toml: `map.ros`: the static map has 5000 rectangles; the bus carries at most 4096"),
        "{err}"
    );
}

/// The process stack on a ROS map: the map crosses the bus (its rectangles fit the map
/// sample), and the lockstep run equals `planner plan` bit for bit.
#[test]
fn the_stack_runs_on_a_ros_map_as_planner_plan_does() {
    let dir = scratch("rosmap-stack");
    let (map, body) = DEMOS[1];
    let file = scenario_on(&dir, map, body);
    let mut stack = stack_tests::start_stack(
        launch::StackOptions::scenario(&file, planner::Algorithm::Hybrid).run_dir(dir.join("run")),
    );
    let done = stack
        .wait(std::time::Duration::from_secs(120))
        .expect("the run ends");
    assert_eq!(done.exit_code(), 0, "{:?}", done.summary_lines());
    let inproc = dir.join("in-process.csv");
    let plan = planner(&[
        "plan",
        "--scenario",
        &file.display().to_string(),
        "--algorithm",
        "hybrid",
        "--trajectory",
        &inproc.display().to_string(),
    ]);
    assert_eq!(plan.status.code(), Some(0));
    let a = std::fs::read_to_string(&inproc).expect("in-process trajectory");
    let b = std::fs::read_to_string(dir.join("run/trajectory.csv")).expect("stack trajectory");
    assert!(a == b, "the stack's trajectory differs from planner plan's");
}
