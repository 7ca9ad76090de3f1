//! ROS occupancy-grid maps as `map_server` (ROS 1) and Nav2's `nav2_map_server` load them: a
//! YAML file naming a PGM or PNG image, its resolution, the origin of its lower-left corner, and
//! the thresholds that turn grey levels into occupancy. These are the maps SLAM tools
//! (slam_toolbox, gmapping, cartographer) write.
//!
//! The loading semantics are Nav2's (`nav2_map_server/src/map_io.cpp`):
//! - each pixel's grey level v (0-255; a colour pixel is the mean of its red, green and blue,
//!   as ROS's map_server averages the channels) gives p = (255 - v) / 255, or p = v / 255 with
//!   `negate`;
//! - `trinary` (the default): p >= `occupied_thresh` is occupied (100), p <= `free_thresh` is
//!   free (0), anything between is unknown (-1);
//! - `scale`: the same, but p strictly between the thresholds becomes
//!   round(100 (p - free) / (occ - free));
//! - `raw`: the grey value itself, anything above 100 unknown;
//! - in trinary and scale modes a pixel with alpha below 255 is unknown;
//! - the image's top row is the map's highest y; the origin's yaw is ignored, as Nav2's grid
//!   ignores it.
//!
//! For planning, a cell is an obstacle when it is occupied (100 in trinary and scale modes; in
//! raw mode a value of at least 100 x `occupied_thresh`), and unknown cells are obstacles too
//! unless the scenario says otherwise ([`Unknown`]): a planner must not drive into the unknown.

use std::path::{Path, PathBuf};

use glam::DVec2;
use serde::Deserialize;

use super::movingai::GridMap;

/// The largest image accepted (pixels): 64 megapixels, far beyond any SLAM map of a building.
pub const MAX_PIXELS: u64 = 64 << 20;

/// A map file error, naming the file, the key and the rule broken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{rule}", file.display(), if key.is_empty() { String::new() } else { format!("`{key}`: ") })]
pub struct RosMapError {
    /// The file.
    pub file: PathBuf,
    /// The YAML key (`occupied_thresh`, `image`, ...); empty for the file as a whole.
    pub key: String,
    /// The rule it breaks.
    pub rule: String,
}

/// How grey levels become occupancy (the YAML's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RosMode {
    #[default]
    /// Occupied, free or unknown by the thresholds (the default).
    Trinary,
    /// As trinary, with the values between the thresholds scaled to 1-99.
    Scale,
    /// The grey value itself; outside 0-100 unknown.
    Raw,
}

/// What unknown cells (-1) are for the planners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Unknown {
    /// Obstacles (the default): never plan through what the map has not seen.
    #[default]
    Obstacle,
    /// Free space.
    Free,
}

/// `negate` as the files write it: `0`/`1` or `false`/`true`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Flag {
    Bool(bool),
    Int(i64),
}

#[derive(Debug, Deserialize)]
struct RawYaml {
    image: Option<String>,
    resolution: Option<f64>,
    origin: Option<serde_norway::Value>,
    negate: Option<Flag>,
    occupied_thresh: Option<f64>,
    free_thresh: Option<f64>,
    mode: Option<String>,
}

/// A loaded occupancy grid: row 0 is the image's top row (the map's highest y).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// The YAML file it came from.
    pub yaml: PathBuf,
    /// The image the YAML names.
    pub image: PathBuf,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Metres per cell.
    pub resolution: f64,
    /// The world position of the lower-left corner of the lower-left cell.
    pub origin: DVec2,
    /// The origin's yaw, as written (ignored for the grid, as Nav2 ignores it).
    pub yaw: f64,
    /// How grey values become occupancy.
    pub mode: RosMode,
    /// The occupancy threshold (0-1).
    pub occupied_thresh: f64,
    /// Row-major occupancy: 0-100, or -1 unknown.
    pub cells: Vec<i8>,
}

impl OccupancyGrid {
    /// Reads a map_server YAML file and the image it names.
    pub fn load(yaml: &Path) -> Result<OccupancyGrid, RosMapError> {
        let err = |key: &str, rule: String| RosMapError {
            file: yaml.to_path_buf(),
            key: key.to_string(),
            rule,
        };
        let text = std::fs::read_to_string(yaml)
            .map_err(|e| err("", format!("cannot read the map file: {e}")))?;
        let raw: RawYaml = serde_norway::from_str(&text)
            .map_err(|e| err("", format!("not a map_server YAML file: {e}")))?;
        let image = raw.image.ok_or_else(|| {
            err(
                "image",
                "is required (the PGM or PNG file of the map)".into(),
            )
        })?;
        let resolution = raw
            .resolution
            .ok_or_else(|| err("resolution", "is required (metres per pixel)".into()))?;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(err(
                "resolution",
                format!("must be a number of metres per pixel > 0, found {resolution}"),
            ));
        }
        let origin = raw.origin.ok_or_else(|| {
            err(
                "origin",
                "is required ([x, y, yaw] of the lower-left corner)".into(),
            )
        })?;
        let o: Vec<f64> = match &origin {
            serde_norway::Value::Sequence(s) => s.iter().filter_map(|v| v.as_f64()).collect(),
            _ => Vec::new(),
        };
        let three = matches!(&origin, serde_norway::Value::Sequence(s) if s.len() == 3);
        if !three || o.len() != 3 || o.iter().any(|v| !v.is_finite()) {
            return Err(err(
                "origin",
                format!("must be three numbers [x, y, yaw], found {}", show(&origin)),
            ));
        }
        let negate = match raw.negate {
            None | Some(Flag::Bool(false)) | Some(Flag::Int(0)) => false,
            Some(Flag::Bool(true)) | Some(Flag::Int(1)) => true,
            Some(Flag::Int(n)) => {
                return Err(err(
                    "negate",
                    format!("must be 0, 1, false or true, found {n}"),
                ));
            }
        };
        let occ = raw
            .occupied_thresh
            .ok_or_else(|| err("occupied_thresh", "is required (0 to 1)".into()))?;
        let free = raw
            .free_thresh
            .ok_or_else(|| err("free_thresh", "is required (0 to 1)".into()))?;
        for (key, v) in [("occupied_thresh", occ), ("free_thresh", free)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(err(
                    key,
                    format!("must be a probability from 0 to 1, found {v}"),
                ));
            }
        }
        if free >= occ {
            return Err(err(
                "free_thresh",
                format!("must be below occupied_thresh ({occ}), found {free}"),
            ));
        }
        let mode = match raw.mode.as_deref() {
            None | Some("trinary") => RosMode::Trinary,
            Some("scale") => RosMode::Scale,
            Some("raw") => RosMode::Raw,
            Some(m) => {
                return Err(err(
                    "mode",
                    format!("must be trinary, scale or raw, found {m:?}"),
                ));
            }
        };
        let image_path = yaml.parent().unwrap_or(Path::new(".")).join(&image);
        let img = decode(&image_path).map_err(|rule| err("image", rule))?;
        let (width, height) = (img.width() as usize, img.height() as usize);
        let mut cells = Vec::with_capacity(width * height);
        for px in img.pixels() {
            let [r, g, b, a] = px.0;
            let v = ((u32::from(r) + u32::from(g) + u32::from(b)) as f64 / 3.0).round();
            cells.push(occupancy(v, a, negate, occ, free, mode));
        }
        Ok(OccupancyGrid {
            yaml: yaml.to_path_buf(),
            image: image_path,
            width,
            height,
            resolution,
            origin: DVec2::new(o[0], o[1]),
            yaw: o[2],
            mode,
            occupied_thresh: occ,
            cells,
        })
    }

    /// Occupancy of cell (column `x`, row `y` counted from the top).
    pub fn at(&self, x: usize, y: usize) -> i8 {
        self.cells[y * self.width + x]
    }

    /// Whether a cell is an obstacle for the planners.
    pub fn blocks(&self, value: i8, unknown: Unknown) -> bool {
        match value {
            -1 => unknown == Unknown::Obstacle,
            v => match self.mode {
                RosMode::Trinary | RosMode::Scale => v >= 100,
                RosMode::Raw => f64::from(v) >= 100.0 * self.occupied_thresh,
            },
        }
    }

    /// The planners' grid: blocked where [`OccupancyGrid::blocks`]; row 0 at the top, as a
    /// MovingAI map.
    pub fn to_grid_map(&self, unknown: Unknown) -> GridMap {
        GridMap {
            width: self.width,
            height: self.height,
            blocked: self
                .cells
                .iter()
                .map(|&v| self.blocks(v, unknown))
                .collect(),
        }
    }
}

/// A YAML value as it would be written inline (`[2.0, x]`), for error messages.
fn show(v: &serde_norway::Value) -> String {
    match v {
        serde_norway::Value::Sequence(items) => {
            let parts: Vec<String> = items.iter().map(show).collect();
            format!("[{}]", parts.join(", "))
        }
        other => serde_norway::to_string(other)
            .unwrap_or_default()
            .trim()
            .to_string(),
    }
}

/// Nav2's rule for one pixel (grey level `v`, alpha `a`).
fn occupancy(v: f64, a: u8, negate: bool, occ: f64, free: f64, mode: RosMode) -> i8 {
    if mode == RosMode::Raw {
        return if v <= 100.0 { v as i8 } else { -1 };
    }
    if a < 255 {
        return -1;
    }
    let p = if negate {
        v / 255.0
    } else {
        (255.0 - v) / 255.0
    };
    if p >= occ {
        100
    } else if p <= free {
        0
    } else if mode == RosMode::Scale {
        (100.0 * (p - free) / (occ - free)).round() as i8
    } else {
        -1
    }
}

fn decode(path: &Path) -> Result<image::RgbaImage, String> {
    let reader = image::ImageReader::open(path)
        .map_err(|e| format!("{}: cannot open the image: {e}", path.display()))?
        .with_guessed_format()
        .map_err(|e| format!("{}: cannot read the image: {e}", path.display()))?;
    if reader.format().is_none() {
        return Err(format!(
            "{}: not a PGM or PNG image (unknown format)",
            path.display()
        ));
    }
    // One opening: the header's dimensions are checked before any pixel is decoded.
    let decoder = reader
        .into_decoder()
        .map_err(|e| format!("{}: not a readable PGM or PNG image: {e}", path.display()))?;
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(format!(
            "{}: {w} x {h} pixels is more than the {MAX_PIXELS} accepted",
            path.display()
        ));
    }
    if w == 0 || h == 0 {
        return Err(format!("{}: the image is empty", path.display()));
    }
    let img = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| format!("{}: not a readable PGM or PNG image: {e}", path.display()))?;
    Ok(img.to_rgba8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nav2s_rules_per_pixel() {
        // Trinary: black is occupied, white free, mid grey unknown.
        assert_eq!(
            occupancy(0.0, 255, false, 0.65, 0.196, RosMode::Trinary),
            100
        );
        assert_eq!(
            occupancy(255.0, 255, false, 0.65, 0.196, RosMode::Trinary),
            0
        );
        assert_eq!(
            occupancy(205.0, 255, false, 0.65, 0.196, RosMode::Trinary),
            -1
        );
        // Negate flips the reading; transparent pixels are unknown.
        assert_eq!(occupancy(0.0, 255, true, 0.65, 0.196, RosMode::Trinary), 0);
        assert_eq!(
            occupancy(0.0, 100, false, 0.65, 0.196, RosMode::Trinary),
            -1
        );
        // Scale: between the thresholds, a linear value.
        let v = 255.0 * (1.0 - 0.4);
        let s = occupancy(v, 255, false, 0.6, 0.2, RosMode::Scale);
        assert_eq!(s, 50);
        // Raw: the value itself, above 100 unknown; alpha does not matter.
        assert_eq!(occupancy(42.0, 0, false, 0.65, 0.2, RosMode::Raw), 42);
        assert_eq!(occupancy(101.0, 255, false, 0.65, 0.2, RosMode::Raw), -1);
    }
}
