//! Rerun recordings of the planner (`.rrd`), for offline debugging: every control step on the
//! `step` and `sim_time` timelines. Outside the pure core: the core fills a [`StepOutput`],
//! this module writes it down.
//!
//! Entity paths (stable, documented in the README):
//! - `world/map` (static boxes), `world/bounds`, `world/goal` (static)
//! - `planner/robot`; `planner/sensed/circles` and `planner/sensed/outlines` (the obstacles the
//!   planner was told of: circles as ellipses, other shapes as outlines; a row where they change)
//! - `planner/forces/attractive`, `planner/forces/repulsive` (one arrow per obstacle, one
//!   batch; a row where there are some, and one empty row when they end),
//!   `planner/forces/resultant`: arrows from the robot, drawn `FORCE_SCALE` metres per
//!   unit and at most `FORCE_MAX_LENGTH` long; the repulsive ones labelled with the obstacle
//!   and the true magnitude (the others' magnitudes are in `plots/force`)
//! - `planner/virtual_target` (labelled with the reason it was placed), `planner/contour`,
//!   `planner/path` and `planner/waypoints` (on each plan), `planner/attracting` (fusion:
//!   the waypoints pulling this step), `planner/detection_circle`, `planner/lookahead`
//! - `planner/mode` (text, a row where it changes), `planner/events` (text log: local minima with the
//!   criterion, virtual targets placed and released, mode changes, plans with their reason,
//!   the run's end)
//! - `planner/pose`: the robot's pose as a frame, two arrows from its centre (x along the
//!   heading, red; y to its left, green), one row a step: a differential robot's heading, a
//!   holonomic robot's direction of travel (kept while it stands still); `planner/footprint`,
//!   a footprint robot's outline at its pose, one row a step
//! - with a laser (`[sensor] kind = "laser"`): `planner/scan` (the hits of the step's scan
//!   as points in the map frame, one row a step), `planner/scan/rays` (the beams of one step,
//!   from the scanner to each range, at the steps asked for: `--record-rays`),
//!   `planner/costmap` (the obstacle layer around the robot as an image under the map, its
//!   pixels the layer's cells, marked cells opaque; every [`COSTMAP_EVERY`] steps),
//!   `planner/tracks` (the tracked movers: discs, and arrows of their velocity one second
//!   long), `planner/map_diff/unmapped` (marked cells the static map does not hold: what the
//!   map lacks), `planner/map_diff/cleared` (cells of the known map the laser found empty and
//!   the planner dropped from it: what the map has that is gone); with a laser the layer's cells are not drawn as `planner/sensed`
//! - `plots/force` (three series: attractive, repulsive, resultant) and `plots/motion` (three
//!   series: clearance, speed, distance to the goal), one row a step
//!
//! The map is drawn with +y up, as ROS (REP 103), RViz, Nav2 and the SVG figures draw it:
//! Rerun's 2D view draws +y down, so `world` and `planner` carry a static half turn about x
//! ([`log_y_up`]): a rotation, not a mirror, so nothing is drawn inside out, and the values a
//! viewer shows on hover are the map's own coordinates.

mod live;

use std::path::Path;

pub use live::{BadUrl, CONNECT_GRACE, DEFAULT_CONNECT_URL, Live, LiveSink, Sinks, parse_url};

use glam::DVec2;
use re_sdk::RecordingStream;
use re_sdk::blueprint::{
    Blueprint, BlueprintActivation, BlueprintOpts, Horizontal, Spatial2DView, TextLogView,
    TimeSeriesView, Vertical,
};
use re_sdk::log::TimeColumn;
use re_sdk_types::archetypes::{
    Arrows2D, Boxes2D, Ellipses2D, Image, LineStrips2D, Points2D, Scalars, SeriesLines, TextLog,
    Transform3D,
};
use re_sdk_types::datatypes::Quaternion;

use planner::global::{FreeSpace, Perception};
use planner::world::laser::Scan;
use planner::world::{ObstacleRef, SensedObstacle, Shape};
use planner::{Algorithm, Event, PlannerSetup, StepOutput};

/// Records one step as [`Recorder::step`] does; with a laser (`laser`: the step's scan and
/// the perception after it) also [`Recorder::perception`], and of what the planner knew only
/// the movers as `planner/sensed` (the layer's cells are in `planner/costmap`).
#[allow(clippy::too_many_arguments)]
pub fn record_step(
    r: &mut Recorder,
    step: u64,
    time: f64,
    x: DVec2,
    heading: f64,
    sensed: &[SensedObstacle],
    laser: Option<(&Scan, &Perception)>,
    out: &StepOutput,
) -> Result<(), RecordError> {
    let Some((scan, perception)) = laser else {
        return r.step(step, time, x, heading, sensed, out);
    };
    let movers: Vec<SensedObstacle> = sensed
        .iter()
        .filter(|o| o.id & planner::global::MOVER_ID != 0)
        .cloned()
        .collect();
    r.step(step, time, x, heading, &movers, out)?;
    r.perception(step, time, scan, perception)
}

/// Steps between two images of the obstacle layer (`planner/costmap`).
pub const COSTMAP_EVERY: u64 = 5;
/// Half the side of the layer's window drawn around the robot (m).
pub const COSTMAP_WINDOW: f64 = 4.0;

/// Metres of arrow per unit of force.
pub const FORCE_SCALE: f64 = 0.5;
/// Longest arrow drawn (m); the label carries the true magnitude.
pub const FORCE_MAX_LENGTH: f64 = 3.0;

/// A recording that could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: cannot create the recording", path.display())]
    Create {
        path: std::path::PathBuf,
        #[source]
        source: re_sdk::RecordingStreamError,
    },
    #[error("cannot write to the recording")]
    Write(#[source] Box<dyn std::error::Error + Send + Sync>),
    #[error(transparent)]
    Url(#[from] BadUrl),
}

fn write_err(e: impl std::error::Error + Send + Sync + 'static) -> RecordError {
    RecordError::Write(Box::new(e))
}

/// Steps buffered before the per-step entities are sent as columns ...
pub const BATCH_STEPS: usize = 1024;
/// ... or this much wall-clock time, whichever comes first: a SIGKILL loses at most one batch.
pub const BATCH_SECONDS: f64 = 1.0;

/// The time columns of buffered rows.
#[derive(Debug, Default)]
struct Times {
    steps: Vec<i64>,
    secs: Vec<f64>,
}

impl Times {
    fn push(&mut self, step: u64, time: f64) {
        self.steps.push(step as i64);
        self.secs.push(time);
    }

    fn columns(&self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_sequence("step", self.steps.iter().copied()),
            TimeColumn::new_duration_secs("sim_time", self.secs.iter().copied()),
        ]
    }
}

/// Arrows from the robot: the rows of one entity, several arrows a row.
#[derive(Debug, Default)]
struct ArrowRows {
    vectors: Vec<[f32; 2]>,
    origins: Vec<[f32; 2]>,
    labels: Vec<String>,
    lengths: Vec<usize>,
}

impl ArrowRows {
    fn push(&mut self, at: [f32; 2], forces: impl IntoIterator<Item = (DVec2, String)>) {
        let mut n = 0;
        for (f, label) in forces {
            self.vectors.push(arrow(f));
            self.origins.push(at);
            self.labels.push(label);
            n += 1;
        }
        self.lengths.push(n);
    }

    /// One arrow a row, without a label (its magnitude is plotted in `plots/force`).
    fn push_one(&mut self, at: [f32; 2], f: DVec2) {
        self.vectors.push(arrow(f));
        self.origins.push(at);
        self.lengths.push(1);
    }

    fn send(&mut self, rec: &RecordingStream, path: &str, t: &Times) -> Result<(), RecordError> {
        let mut fields = Arrows2D::update_fields()
            .with_vectors(std::mem::take(&mut self.vectors))
            .with_origins(std::mem::take(&mut self.origins));
        if !self.labels.is_empty() {
            fields = fields.with_labels(std::mem::take(&mut self.labels));
        }
        let cols = fields
            .columns(std::mem::take(&mut self.lengths))
            .map_err(write_err)?;
        rec.send_columns(path, t.columns(), cols).map_err(write_err)
    }
}

/// The per-step entities, buffered as columns.
#[derive(Debug, Default)]
struct Columns {
    times: Times,
    robot: Vec<[f32; 2]>,
    /// The pose frame: two arrows a row from the robot's centre.
    pose_origins: Vec<[f32; 2]>,
    pose_vectors: Vec<[f32; 2]>,
    /// A footprint robot's outline, one closed strip a row.
    footprint: Vec<Vec<[f32; 2]>>,
    /// Sensed circles (centre, half size) and the other sensed shapes (outlines), a row each
    /// where the sensed set changed.
    /// (A kind gets a row only where it has shapes or had some in its last row.)
    circles_times: Times,
    sensed_circles: Vec<[f32; 2]>,
    sensed_radii: Vec<[f32; 2]>,
    sensed_circle_lengths: Vec<usize>,
    outlines_times: Times,
    sensed: Vec<Vec<[f32; 2]>>,
    sensed_lengths: Vec<usize>,
    had_circles: bool,
    had_outlines: bool,
    attractive: ArrowRows,
    /// The repulsive arrows: a row where there are some, and one empty row after the last
    /// of a run of them (a row of nothing again and again would say nothing new), with their
    /// own times.
    repulsive_times: Times,
    repulsive: ArrowRows,
    had_repulsive: bool,
    resultant: ArrowRows,
    /// The mode's rows: only where it changed (the viewer shows the latest row, so a row a step
    /// would say the same thing again), with their own times.
    mode_times: Times,
    mode: Vec<String>,
    /// The force magnitudes (attractive, repulsive, resultant) and the motion series
    /// (clearance, speed, distance to the goal): three values a row each.
    forces: Vec<f64>,
    motion: Vec<f64>,
    /// The virtual target's rows (one labelled point, or none when it is released).
    target_times: Times,
    target: Vec<[f32; 2]>,
    target_labels: Vec<String>,
    target_lengths: Vec<usize>,
    /// The contour's rows (one strip, or none on leaving contour tracing).
    contour_times: Times,
    contour: Vec<Vec<[f32; 2]>>,
    contour_lengths: Vec<usize>,
    /// Rows of the entities not logged every step, with their own times.
    circle_times: Times,
    circle: Vec<[f32; 2]>,
    lookahead_times: Times,
    lookahead: Vec<[f32; 2]>,
}

/// The plotted series: an entity each, three series a row (one entity row a step instead of
/// three: what a step costs to record is mostly per entity row).
const PLOTS: [(&str, [&str; 3]); 2] = [
    ("plots/force", ["attractive", "repulsive", "resultant"]),
    (
        "plots/motion",
        ["clearance (m)", "speed (m/s)", "distance to goal (m)"],
    ),
];

/// The planner's recording of one run.
#[derive(Debug)]
pub struct Recorder {
    rec: RecordingStream,
    goal: DVec2,
    radius: f64,
    /// A footprint robot's polygon in its own frame, drawn at every step.
    footprint: Option<Vec<DVec2>>,
    detection_radius: Option<f64>,
    had_target: bool,
    had_contour: bool,
    columns: Columns,
    last_send: std::time::Instant,
    /// What the last rows of the change-only entities said.
    last_mode: Option<&'static str>,
    last_sensed: Option<Vec<SensedObstacle>>,
    /// Whether the static size of the look-ahead point, the virtual target and the detection
    /// circle went out (with their first rows: entities an algorithm never shows get none).
    sized: StaticSizes,
    /// The steps whose beams are drawn (`planner/scan/rays`).
    rays_at: Vec<u64>,
    /// Scratch: the scan's hits, the costmap's pixels.
    hits: Vec<[f32; 2]>,
    pixels: Vec<u8>,
    /// What the beams have seen empty (drawn faint under the marks), made at the first scan
    /// over the obstacle layer's cells.
    free: Option<FreeSpace>,
}

/// Which of the entities with a fixed size have had it logged (see [`Recorder`]).
#[derive(Debug, Default)]
struct StaticSizes {
    lookahead: bool,
    target: bool,
    circle: bool,
}

/// The fixed sizes of the entities that have one, logged once as static data instead of a
/// column a row (the viewer combines a static component with the rows' others).
const LOOKAHEAD_RADIUS: f32 = 0.1;
const TARGET_RADIUS: f32 = 0.15;

/// The top-level entities a 2D view of a run draws: the planner's recording and the viewer
/// bridge's both put their map under `world` and what moves under `planner` or `world`.
pub const SPATIAL_ROOTS: [&str; 2] = ["world", "planner"];

/// Logs, once and static, the half turn about x under each of `roots` that draws the map with
/// +y up in Rerun's 2D view (which draws +y down): (x, y) shows at (x, -y) on the screen, the
/// way ROS, RViz and Nav2 draw a map. A rotation (its determinant is 1), not a mirror.
pub fn log_y_up(rec: &RecordingStream, roots: &[&str]) -> Result<(), RecordError> {
    for root in roots {
        rec.log_static(
            *root,
            &Transform3D::from_rotation(Quaternion::from_xyzw([1.0, 0.0, 0.0, 0.0])),
        )
        .map_err(write_err)?;
    }
    Ok(())
}

/// The colours of the pose frame's axes: x red, y green (RViz's and Rerun's own).
pub const FRAME_COLORS: [[u8; 4]; 2] = [[230, 40, 40, 255], [40, 190, 40, 255]];

/// The pose frame's two axes at a robot of radius `radius` heading `heading` (rad): x along
/// the heading, y to its left, each twice the radius long (at least 0.3 m).
pub fn frame_axes(radius: f64, heading: f64) -> [[f32; 2]; 2] {
    let len = (2.0 * radius).max(0.3);
    let x = DVec2::from_angle(heading) * len;
    [[x.x as f32, x.y as f32], [-x.y as f32, x.x as f32]]
}

/// A scan's hits in the map frame (the beams that returned), into `out` (cleared first): what
/// `planner/scan` and the viewer bridge's `world/scan` draw.
pub fn scan_hits(scan: &Scan, out: &mut Vec<[f32; 2]>) {
    out.clear();
    let origin = scan.origin();
    out.extend(
        (0..scan.ranges.len())
            .filter(|&k| scan.is_hit(k))
            .map(|k| p32(origin + scan.direction(k) * f64::from(scan.ranges[k]))),
    );
}

/// A shape's closed outline as a line strip (circles sampled at 24 points).
pub fn outline(shape: &Shape) -> Vec<[f32; 2]> {
    let mut pts: Vec<[f32; 2]> = shape
        .outline(24)
        .iter()
        .map(|p| [p.x as f32, p.y as f32])
        .collect();
    if let Some(first) = pts.first().copied() {
        pts.push(first);
    }
    pts
}

fn arrow(f: DVec2) -> [f32; 2] {
    let len = (f.length() * FORCE_SCALE).min(FORCE_MAX_LENGTH);
    let v = f.normalize_or_zero() * len;
    [v.x as f32, v.y as f32]
}

fn p32(p: DVec2) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

fn obstacle_label(r: ObstacleRef) -> String {
    match r {
        ObstacleRef::Wall(i) => format!("wall {i}"),
        ObstacleRef::Static(i) => format!("map {i}"),
        ObstacleRef::Sensed(i) => format!("obstacle {i}"),
    }
}

impl Recorder {
    /// Creates the file, logs the static world and sends the default layout.
    pub fn create(
        path: &Path,
        recording_id: &str,
        setup: &PlannerSetup,
        algorithm: Algorithm,
    ) -> Result<Recorder, RecordError> {
        Recorder::open(&Sinks::file(path), recording_id, setup, algorithm)
    }

    /// Opens the sinks (a file, a live viewer, or both), logs the static world and sends the
    /// default layout.
    pub fn open(
        sinks: &Sinks,
        recording_id: &str,
        setup: &PlannerSetup,
        algorithm: Algorithm,
    ) -> Result<Recorder, RecordError> {
        let rec = sinks.open(recording_id)?;
        let rects: Vec<(&DVec2, &DVec2)> = setup
            .static_map
            .iter()
            .filter_map(|s| match s {
                Shape::Rect {
                    center,
                    half_extents,
                    ..
                } => Some((center, half_extents)),
                _ => None,
            })
            .collect();
        rec.log_static(
            "world/map",
            &Boxes2D::from_centers_and_half_sizes(
                rects.iter().map(|(c, _)| p32(**c)),
                rects.iter().map(|(_, h)| p32(**h)),
            ),
        )
        .map_err(write_err)?;
        let (lo, hi) = (setup.bounds.min, setup.bounds.max);
        rec.log_static(
            "world/bounds",
            &LineStrips2D::new([[
                p32(lo),
                [hi.x as f32, lo.y as f32],
                p32(hi),
                [lo.x as f32, hi.y as f32],
                p32(lo),
            ]]),
        )
        .map_err(write_err)?;
        rec.log_static(
            "planner/robot",
            &Points2D::update_fields().with_radii([setup.radius as f32]),
        )
        .map_err(write_err)?;
        rec.log_static(
            "world/goal",
            &Points2D::new([p32(setup.goal)]).with_radii([setup.goal_tolerance.max(0.05) as f32]),
        )
        .map_err(write_err)?;
        log_y_up(&rec, &SPATIAL_ROOTS)?;
        rec.log_static(
            "planner/pose",
            &Arrows2D::update_fields().with_colors(FRAME_COLORS),
        )
        .map_err(write_err)?;
        let layout = Blueprint::new(Horizontal::new([
            Spatial2DView::new("world").with_origin("/").into(),
            Vertical::new([
                TimeSeriesView::new("forces")
                    .with_origin("/plots/force")
                    .into(),
                TimeSeriesView::new("clearance, speed, distance to goal")
                    .with_origin("/plots/motion")
                    .into(),
                TextLogView::new("events")
                    .with_origin("/planner/events")
                    .into(),
            ])
            .into(),
        ]));
        for (path, names) in PLOTS {
            rec.log_static(path, &SeriesLines::new().with_names(names))
                .map_err(write_err)?;
        }
        rec.send_blueprint_opts(&BlueprintOpts {
            blueprint: layout,
            activation: BlueprintActivation::default(),
        })
        .map_err(write_err)?;
        let fusion = matches!(algorithm, Algorithm::Fusion | Algorithm::FusionDd);
        Ok(Recorder {
            rec,
            goal: setup.goal,
            radius: setup.radius,
            footprint: None,
            detection_radius: fusion.then_some(setup.params.detection_radius),
            had_target: false,
            had_contour: false,
            columns: Columns::default(),
            last_send: std::time::Instant::now(),
            last_mode: None,
            last_sensed: None,
            sized: StaticSizes::default(),
            rays_at: Vec::new(),
            hits: Vec::new(),
            pixels: Vec::new(),
            free: None,
        })
    }

    /// Draws the robot's footprint (its polygon in the robot frame, x forward) at every step
    /// from now on, as `planner/footprint`.
    pub fn set_footprint(&mut self, footprint: Vec<DVec2>) {
        self.footprint = Some(footprint);
    }

    /// Draws the beams of these steps' scans (`planner/scan/rays`).
    pub fn set_rays_at(&mut self, steps: Vec<u64>) {
        self.rays_at = steps;
    }

    /// Records what the laser gave the planner at one step: the scan's hits, its rays when
    /// asked for, the obstacle layer around the robot, the tracked movers and the cells the
    /// static map lacks.
    pub fn perception(
        &mut self,
        step: u64,
        time: f64,
        scan: &Scan,
        perception: &Perception,
    ) -> Result<(), RecordError> {
        let rec = &self.rec;
        rec.set_time_sequence("step", step as i64);
        rec.set_duration_secs("sim_time", time);
        let origin = scan.origin();
        scan_hits(scan, &mut self.hits);
        rec.log(
            "planner/scan",
            &Points2D::new(self.hits.iter().copied())
                .with_radii([0.015f32])
                .with_colors([[255u8, 60, 60, 255]]),
        )
        .map_err(write_err)?;
        if self.rays_at.contains(&step) {
            let o = p32(origin);
            rec.log(
                "planner/scan/rays",
                &LineStrips2D::new((0..scan.ranges.len()).map(|k| {
                    [
                        o,
                        p32(origin + scan.direction(k) * f64::from(scan.ranges[k])),
                    ]
                }))
                .with_radii([0.002f32]),
            )
            .map_err(write_err)?;
        }
        let tracks: Vec<_> = perception.movers().collect();
        rec.log(
            "planner/tracks",
            &Arrows2D::from_vectors(tracks.iter().map(|t| p32(t.velocity)))
                .with_origins(tracks.iter().map(|t| p32(t.position)))
                .with_labels(
                    tracks
                        .iter()
                        .map(|t| format!("track {}: {:.2} m/s", t.id, t.velocity.length())),
                ),
        )
        .map_err(write_err)?;
        rec.log(
            "planner/tracks/discs",
            &Ellipses2D::from_centers_and_half_sizes(
                tracks.iter().map(|t| p32(t.position)),
                tracks.iter().map(|t| [t.radius as f32; 2]),
            ),
        )
        .map_err(write_err)?;
        let layer = perception.layer();
        let free = self.free.get_or_insert_with(|| {
            FreeSpace::new(
                layer.frame(),
                layer.resolution(),
                layer.params().raytrace_range,
            )
        });
        free.update(scan);
        if !step.is_multiple_of(COSTMAP_EVERY) {
            return Ok(());
        }
        // The layer's window around the robot, pixel (u, v) the cell u right and v up of its
        // lower-left corner (the map is drawn +y up): marked cells opaque, cells a beam
        // crossed faint, the rest transparent.
        let res = layer.resolution();
        let (w, h, lo) = layer.frame();
        let cell = |p: DVec2| ((p - lo) / res).floor();
        let a = cell(scan.position - DVec2::splat(COSTMAP_WINDOW)).max(DVec2::ZERO);
        let b = cell(scan.position + DVec2::splat(COSTMAP_WINDOW))
            .min(DVec2::new(w as f64 - 1.0, h as f64 - 1.0));
        if b.x < a.x || b.y < a.y {
            return Ok(());
        }
        let (x0, y0) = (a.x as usize, a.y as usize);
        let (pw, ph) = (b.x as usize - x0 + 1, b.y as usize - y0 + 1);
        self.pixels.clear();
        self.pixels.resize(pw * ph * 4, 0);
        for v in 0..ph {
            for u in 0..pw {
                let c = layer.center(x0 + u, y0 + v);
                let px = &mut self.pixels[(v * pw + u) * 4..][..4];
                if layer.is_marked(c, time) {
                    px.copy_from_slice(&[255, 140, 0, 230]);
                } else if free.is_seen(c) {
                    px.copy_from_slice(&[120, 200, 255, 40]);
                }
            }
        }
        let corner = lo + DVec2::new(x0 as f64, y0 as f64) * res;
        rec.log(
            "planner/costmap",
            &Transform3D::from_translation([corner.x as f32, corner.y as f32, 0.0])
                .with_scale(res as f32),
        )
        .map_err(write_err)?;
        rec.log(
            "planner/costmap",
            &Image::from_rgba32(self.pixels.clone(), [pw as u32, ph as u32]).with_draw_order(-10.0),
        )
        .map_err(write_err)?;
        let mut unmapped = Vec::new();
        let mut cells = Vec::new();
        layer.marked_cells(time, &mut cells);
        unmapped.extend(cells.iter().map(|c| p32(*c)));
        rec.log(
            "planner/map_diff/unmapped",
            &Points2D::new(unmapped)
                .with_radii([(0.5 * res) as f32])
                .with_colors([[255u8, 0, 255, 200]]),
        )
        .map_err(write_err)?;
        if let Some(stale) = perception.stale_map().filter(|s| s.cleared() > 0) {
            let cleared: Vec<_> = stale.cleared_centres().map(p32).collect();
            rec.log(
                "planner/map_diff/cleared",
                &Points2D::new(cleared)
                    .with_radii([(0.5 * stale.cell()) as f32])
                    .with_colors([[0u8, 200, 120, 200]]),
            )
            .map_err(write_err)?;
        }
        Ok(())
    }

    /// Sends the buffered rows of the per-step entities as columns.
    fn send_columns(&mut self) -> Result<(), RecordError> {
        let c = &mut self.columns;
        if c.times.steps.is_empty() {
            return Ok(());
        }
        let rec = &self.rec;
        let n = c.times.steps.len();
        let robot = Points2D::update_fields()
            .with_positions(std::mem::take(&mut c.robot))
            .columns_of_unit_batches()
            .map_err(write_err)?;
        rec.send_columns("planner/robot", c.times.columns(), robot)
            .map_err(write_err)?;
        let pose = Arrows2D::update_fields()
            .with_origins(std::mem::take(&mut c.pose_origins))
            .with_vectors(std::mem::take(&mut c.pose_vectors))
            .columns(std::iter::repeat_n(2, n))
            .map_err(write_err)?;
        rec.send_columns("planner/pose", c.times.columns(), pose)
            .map_err(write_err)?;
        if !c.footprint.is_empty() {
            let strips = LineStrips2D::update_fields()
                .with_strips(std::mem::take(&mut c.footprint))
                .columns_of_unit_batches()
                .map_err(write_err)?;
            rec.send_columns("planner/footprint", c.times.columns(), strips)
                .map_err(write_err)?;
        }
        if !c.sensed_circle_lengths.is_empty() {
            let circles = Ellipses2D::update_fields()
                .with_centers(std::mem::take(&mut c.sensed_circles))
                .with_half_sizes(std::mem::take(&mut c.sensed_radii))
                .columns(std::mem::take(&mut c.sensed_circle_lengths))
                .map_err(write_err)?;
            rec.send_columns("planner/sensed/circles", c.circles_times.columns(), circles)
                .map_err(write_err)?;
        }
        if !c.sensed_lengths.is_empty() {
            let outlines = LineStrips2D::update_fields()
                .with_strips(std::mem::take(&mut c.sensed))
                .columns(std::mem::take(&mut c.sensed_lengths))
                .map_err(write_err)?;
            rec.send_columns(
                "planner/sensed/outlines",
                c.outlines_times.columns(),
                outlines,
            )
            .map_err(write_err)?;
        }
        c.attractive
            .send(rec, "planner/forces/attractive", &c.times)?;
        if !c.repulsive.lengths.is_empty() {
            c.repulsive
                .send(rec, "planner/forces/repulsive", &c.repulsive_times)?;
        }
        c.resultant
            .send(rec, "planner/forces/resultant", &c.times)?;
        if !c.mode.is_empty() {
            let mode = TextLog::update_fields()
                .with_many_text(std::mem::take(&mut c.mode))
                .columns_of_unit_batches()
                .map_err(write_err)?;
            rec.send_columns("planner/mode", c.mode_times.columns(), mode)
                .map_err(write_err)?;
        }
        if !c.target_lengths.is_empty() {
            if !std::mem::replace(&mut self.sized.target, true) {
                rec.log_static(
                    "planner/virtual_target",
                    &Points2D::update_fields().with_radii([TARGET_RADIUS]),
                )
                .map_err(write_err)?;
            }
            let cols = Points2D::update_fields()
                .with_positions(std::mem::take(&mut c.target))
                .with_labels(std::mem::take(&mut c.target_labels))
                .columns(std::mem::take(&mut c.target_lengths))
                .map_err(write_err)?;
            rec.send_columns("planner/virtual_target", c.target_times.columns(), cols)
                .map_err(write_err)?;
        }
        if !c.contour_lengths.is_empty() {
            let cols = LineStrips2D::update_fields()
                .with_strips(std::mem::take(&mut c.contour))
                .columns(std::mem::take(&mut c.contour_lengths))
                .map_err(write_err)?;
            rec.send_columns("planner/contour", c.contour_times.columns(), cols)
                .map_err(write_err)?;
        }
        for ((path, _), values) in PLOTS.iter().zip([&mut c.forces, &mut c.motion]) {
            let cols = Scalars::update_fields()
                .with_scalars(std::mem::take(values))
                .columns(std::iter::repeat_n(3, n))
                .map_err(write_err)?;
            rec.send_columns(*path, c.times.columns(), cols)
                .map_err(write_err)?;
        }
        if !c.circle.is_empty() {
            if !std::mem::replace(&mut self.sized.circle, true) {
                let r = self.detection_radius.unwrap_or(0.0) as f32;
                rec.log_static(
                    "planner/detection_circle",
                    &Ellipses2D::update_fields().with_half_sizes([(r, r)]),
                )
                .map_err(write_err)?;
            }
            let cols = Ellipses2D::update_fields()
                .with_centers(std::mem::take(&mut c.circle))
                .columns_of_unit_batches()
                .map_err(write_err)?;
            rec.send_columns("planner/detection_circle", c.circle_times.columns(), cols)
                .map_err(write_err)?;
        }
        if !c.lookahead.is_empty() {
            if !std::mem::replace(&mut self.sized.lookahead, true) {
                rec.log_static(
                    "planner/lookahead",
                    &Points2D::update_fields().with_radii([LOOKAHEAD_RADIUS]),
                )
                .map_err(write_err)?;
            }
            let cols = Points2D::update_fields()
                .with_positions(std::mem::take(&mut c.lookahead))
                .columns_of_unit_batches()
                .map_err(write_err)?;
            rec.send_columns("planner/lookahead", c.lookahead_times.columns(), cols)
                .map_err(write_err)?;
        }
        c.times = Times::default();
        c.circle_times = Times::default();
        c.lookahead_times = Times::default();
        c.mode_times = Times::default();
        c.circles_times = Times::default();
        c.repulsive_times = Times::default();
        c.outlines_times = Times::default();
        c.target_times = Times::default();
        c.contour_times = Times::default();
        Ok(())
    }

    /// Records one control step: the robot at `x` heading `heading` (before the step's
    /// motion), what it was told of, and everything the planner computed.
    pub fn step(
        &mut self,
        step: u64,
        time: f64,
        x: DVec2,
        heading: f64,
        sensed: &[SensedObstacle],
        out: &StepOutput,
    ) -> Result<(), RecordError> {
        let at = p32(x);
        let c = &mut self.columns;
        c.times.push(step, time);
        c.robot.push(at);
        c.pose_origins.extend([at; 2]);
        c.pose_vectors.extend(frame_axes(self.radius, heading));
        if let Some(f) = &self.footprint {
            let (sin, cos) = heading.sin_cos();
            let mut strip: Vec<[f32; 2]> = f
                .iter()
                .map(|p| p32(x + DVec2::new(cos * p.x - sin * p.y, sin * p.x + cos * p.y)))
                .collect();
            strip.push(strip[0]);
            c.footprint.push(strip);
        }
        if self.last_sensed.as_deref() != Some(sensed) {
            let (mut circles, mut others) = (0, 0);
            for s in sensed {
                if let Shape::Circle { center, radius } = &s.shape {
                    c.sensed_circles.push(p32(*center));
                    c.sensed_radii.push([*radius as f32; 2]);
                    circles += 1;
                } else {
                    c.sensed.push(outline(&s.shape));
                    others += 1;
                }
            }
            if circles > 0 || c.had_circles {
                c.circles_times.push(step, time);
                c.sensed_circle_lengths.push(circles);
                c.had_circles = circles > 0;
            }
            if others > 0 || c.had_outlines {
                c.outlines_times.push(step, time);
                c.sensed_lengths.push(others);
                c.had_outlines = others > 0;
            }
            let last = self.last_sensed.get_or_insert_with(Vec::new);
            last.clear();
            last.extend_from_slice(sensed);
        }
        c.attractive.push_one(at, out.f_att);
        if !out.rep_terms.is_empty() || c.had_repulsive {
            c.repulsive_times.push(step, time);
            c.repulsive.push(
                at,
                out.rep_terms
                    .iter()
                    .map(|(r, f)| (*f, format!("{}: {:.3}", obstacle_label(*r), f.length()))),
            );
            c.had_repulsive = !out.rep_terms.is_empty();
        }
        c.resultant.push_one(at, out.f_total);
        let mode = out.mode.map_or("none", |m| m.label());
        if self.last_mode != Some(mode) {
            c.mode_times.push(step, time);
            c.mode.push(mode.to_string());
            self.last_mode = Some(mode);
        }
        c.forces
            .extend([out.f_att.length(), out.f_rep.length(), out.f_total.length()]);
        c.motion.extend([
            out.clearance,
            out.velocity.length(),
            (self.goal - x).length(),
        ]);
        if self.detection_radius.is_some() {
            c.circle_times.push(step, time);
            c.circle.push(at);
        }
        if let Some(l) = out.lookahead {
            c.lookahead_times.push(step, time);
            c.lookahead.push(p32(l));
        }
        // The virtual target and the contour: a row each step while there is one, and an
        // empty row when it goes.
        match &out.virtual_target {
            Some(vt) => {
                c.target_times.push(step, time);
                c.target.push(p32(vt.point));
                c.target_labels.push(vt.reason.clone());
                c.target_lengths.push(1);
                self.had_target = true;
            }
            None if self.had_target => {
                c.target_times.push(step, time);
                c.target_lengths.push(0);
                self.had_target = false;
            }
            None => {}
        }
        if !out.contour.is_empty() {
            c.contour_times.push(step, time);
            c.contour
                .push(out.contour.iter().map(|p| p32(*p)).collect());
            c.contour_lengths.push(1);
            self.had_contour = true;
        } else if self.had_contour {
            c.contour_times.push(step, time);
            c.contour_lengths.push(0);
            self.had_contour = false;
        }
        if c.times.steps.len() >= BATCH_STEPS
            || self.last_send.elapsed().as_secs_f64() >= BATCH_SECONDS
        {
            self.send_columns()?;
            self.last_send = std::time::Instant::now();
        }
        // The rare entities are logged as they happen (the batcher groups them), at this
        // step's time, which is set only when one is.
        let rare = out.path.is_some() || !out.attracting.is_empty() || !out.events.is_empty();
        if !rare {
            return Ok(());
        }
        let rec = &self.rec;
        rec.set_time_sequence("step", step as i64);
        rec.set_duration_secs("sim_time", time);
        if let Some(path) = &out.path {
            rec.log(
                "planner/path",
                &LineStrips2D::new([path.key_points.iter().map(|p| p32(*p)).collect::<Vec<_>>()]),
            )
            .map_err(write_err)?;
            rec.log(
                "planner/waypoints",
                &Points2D::new(path.waypoints.iter().map(|p| p32(*p))).with_radii([0.05f32]),
            )
            .map_err(write_err)?;
        }
        if !out.attracting.is_empty() {
            rec.log(
                "planner/attracting",
                &Points2D::new(out.attracting.iter().map(|p| p32(*p))).with_radii([0.08f32]),
            )
            .map_err(write_err)?;
        }
        for e in &out.events {
            let (level, text) = match e {
                Event::LocalMinimum {
                    criterion,
                    position,
                } => (
                    "WARN",
                    format!(
                        "local minimum ({}) at ({:.2}, {:.2})",
                        criterion.label(),
                        position.x,
                        position.y
                    ),
                ),
                Event::VirtualTargetPlaced { point, reason, .. } => (
                    "INFO",
                    format!(
                        "virtual target placed at ({:.2}, {:.2}): {reason}",
                        point.x, point.y
                    ),
                ),
                Event::VirtualTargetReleased { point, reason } => (
                    "INFO",
                    format!(
                        "virtual target at ({:.2}, {:.2}) released: {reason}",
                        point.x, point.y
                    ),
                ),
                Event::ModeChanged { from, to, reason } => (
                    "INFO",
                    format!("mode {} -> {}: {reason}", from.label(), to.label()),
                ),
                Event::BackedOff { position, overlap } => (
                    "WARN",
                    format!(
                        "backed off at ({:.2}, {:.2}): the body was {overlap:.3} m inside the shield's margin",
                        position.x, position.y
                    ),
                ),
                Event::Manoeuvre {
                    position,
                    moves,
                    length,
                    margin,
                } => (
                    "INFO",
                    format!(
                        "manoeuvre out of a wedge at ({:.2}, {:.2}): {moves} moves, {length:.2} m of driving, keeping {margin:.3} m",
                        position.x, position.y
                    ),
                ),
                Event::ReplanFailed { reason, error, .. } => (
                    "WARN",
                    format!(
                        "replan ({}) failed, the plan is kept: {error}",
                        reason.describe()
                    ),
                ),
                Event::Replanned {
                    reason,
                    key_points,
                    length,
                    ..
                } => (
                    "INFO",
                    format!(
                        "plan ({}): {key_points} key points, {length:.2} m",
                        reason.describe()
                    ),
                ),
            };
            rec.log("planner/events", &TextLog::new(text).with_level(level))
                .map_err(write_err)?;
        }
        Ok(())
    }

    /// Logs a bus sample the planner rejected (and did not plan on).
    pub fn rejected(&mut self, step: u64, time: f64, why: &str) -> Result<(), RecordError> {
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("sim_time", time);
        self.rec
            .log(
                "planner/events",
                &TextLog::new(format!("rejected: {why}")).with_level("ERROR"),
            )
            .map_err(write_err)
    }

    /// Logs how the run ended, flushes, and closes the file (its footer is written when the
    /// last handle of the stream is dropped).
    pub fn finish(mut self, outcome: &str, reason: &str) -> Result<(), RecordError> {
        self.send_columns()?;
        self.rec
            .log(
                "planner/events",
                &TextLog::new(format!("run ended: {outcome} ({reason})")).with_level("INFO"),
            )
            .map_err(write_err)?;
        self.rec.flush_blocking().map_err(write_err)?;
        drop(self.rec);
        Ok(())
    }
}
