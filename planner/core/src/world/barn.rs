//! The BARN benchmark (Perille et al. 2020; the ICRA BARN Navigation Challenge): its task, its
//! reference paths (`path_N.npy`) and its metric.
//!
//! The task: start (-2.25, 3.0), goal (-2.25, 13.0) 10 m ahead through the field of cylinders,
//! success with the robot's centre within 1 m of the goal before 100 s with no collision. The
//! robot here is a disc of radius 0.2 m (see [`RADIUS`]) at up to 2 m/s, sensing obstacles within
//! 2.5 m (the challenge's costmap range).
//!
//! The metric of a run: `success * t_opt / clip(t, 2 t_opt, 8 t_opt)`, with `t_opt = L / 2 m/s`
//! and `L` the length of the reference path from the start, through the path's cells, to the
//! goal.

use std::path::{Path, PathBuf};

use glam::DVec2;

/// The challenge's start.
pub const START: DVec2 = DVec2::new(-2.25, 3.0);
/// The challenge's goal, 10 m ahead.
pub const GOAL: DVec2 = DVec2::new(-2.25, 13.0);
/// Success: the centre within this distance of the goal (m).
pub const GOAL_TOLERANCE: f64 = 1.0;
/// The time limit (s).
pub const MAX_TIME: f64 = 100.0;
/// The Jackal's top speed (m/s), also the speed of the metric's optimal time.
pub const MAX_SPEED: f64 = 2.0;
/// The challenge's costmap obstacle range (m).
pub const SENSOR_RANGE: f64 = 2.5;
/// The disc that stands for the Jackal (m). The Jackal is 0.42 m x 0.33 m: its half-width is
/// 0.165 m and its circumscribed circle 0.267 m. A disc turns like a point, so the circumscribed
/// circle would close passages the Jackal drives through lengthwise; the half-width would let
/// the disc through gaps the Jackal's corners cannot clear when it turns. 0.2 m is the
/// half-width plus 0.035 m, and every BARN world stays passable for it.
pub const RADIUS: f64 = 0.2;
/// The lattice of the cylinders and of the reference paths' cells (m).
pub const CELL: f64 = 0.15;

/// The world point of a reference-path cell (column, row), as the challenge maps it.
pub fn cell_to_world(col: i64, row: i64) -> DVec2 {
    DVec2::new(col as f64 * CELL - 4.575, row as f64 * CELL + 5.075)
}

/// A `.npy` file that is not a BARN reference path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {rule}", file.display())]
pub struct NpyError {
    /// The file.
    pub file: PathBuf,
    /// The rule it breaks.
    pub rule: String,
}

/// Reads a reference path: a NumPy array, format version 1 or 2, little-endian `int64`, shape
/// `(K, 2)`, C order, of (column, row) cells; returns the cells as world points.
pub fn read_reference(path: &Path) -> Result<Vec<DVec2>, NpyError> {
    let bytes = std::fs::read(path).map_err(|e| NpyError {
        file: path.to_path_buf(),
        rule: format!("cannot read it: {e}"),
    })?;
    parse_npy(&bytes, path)
}

/// Parses the bytes of a reference path (see [`read_reference`]).
pub fn parse_npy(bytes: &[u8], file: &Path) -> Result<Vec<DVec2>, NpyError> {
    let bad = |rule: String| NpyError {
        file: file.to_path_buf(),
        rule,
    };
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a NumPy .npy file (no \\x93NUMPY magic)".into()));
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(format!("format version {v} is not supported (1 or 2)"))),
    };
    let Some(header) = bytes.get(start..start + header_len) else {
        return Err(bad(format!(
            "the header is cut short ({header_len} bytes announced)"
        )));
    };
    let header = std::str::from_utf8(header).map_err(|_| bad("the header is not text".into()))?;
    let value = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))? + key.len() + 2;
        let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest)
    };
    let descr = value("descr").ok_or_else(|| bad("the header has no 'descr'".into()))?;
    if !(descr.starts_with("'<i8'") || descr.starts_with("'<i8")) {
        return Err(bad(format!(
            "'descr' must be '<i8' (little-endian int64), found {}",
            descr.split(',').next().unwrap_or(descr)
        )));
    }
    let fortran = value("fortran_order").ok_or_else(|| bad("no 'fortran_order'".into()))?;
    if !fortran.starts_with("False") {
        return Err(bad("'fortran_order' must be False".into()));
    }
    let shape = value("shape").ok_or_else(|| bad("the header has no 'shape'".into()))?;
    let inner = shape
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad(format!("'shape' is not a tuple: {shape}")))?;
    let dims: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad(format!("'shape' is not a tuple of sizes: ({inner})")))?;
    if dims.len() != 2 || dims[1] != 2 {
        return Err(bad(format!("'shape' must be (K, 2), found ({inner})")));
    }
    let data = &bytes[start + header_len..];
    let n = dims[0];
    if data.len() != n * 16 {
        return Err(bad(format!(
            "{} data bytes for shape ({n}, 2) of int64, expected {}",
            data.len(),
            n * 16
        )));
    }
    if n == 0 {
        return Err(bad("the path has no cells".into()));
    }
    let int = |i: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&data[8 * i..8 * i + 8]);
        i64::from_le_bytes(b)
    };
    Ok((0..n)
        .map(|k| cell_to_world(int(2 * k), int(2 * k + 1)))
        .collect())
}

/// `L`: the length from `start` through `points` to `goal`.
pub fn reference_length(start: DVec2, points: &[DVec2], goal: DVec2) -> f64 {
    let mut at = start;
    let mut length = 0.0;
    for p in points.iter().chain(std::iter::once(&goal)) {
        length += (*p - at).length();
        at = *p;
    }
    length
}

/// The metric of one run: `success * t_opt / clip(t, 2 t_opt, 8 t_opt)`.
pub fn metric(success: bool, time: f64, optimal_time: f64) -> f64 {
    if !success || optimal_time <= 0.0 {
        return 0.0;
    }
    optimal_time / time.clamp(2.0 * optimal_time, 8.0 * optimal_time)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(header: &str, cells: &[[i64; 2]]) -> Vec<u8> {
        let mut h = header.to_string();
        while !(10 + h.len() + 1).is_multiple_of(64) {
            h.push(' ');
        }
        h.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(h.len() as u16).to_le_bytes());
        out.extend_from_slice(h.as_bytes());
        for c in cells {
            out.extend_from_slice(&c[0].to_le_bytes());
            out.extend_from_slice(&c[1].to_le_bytes());
        }
        out
    }

    #[test]
    fn a_reference_path_reads_as_world_points() {
        let bytes = npy(
            "{'descr': '<i8', 'fortran_order': False, 'shape': (2, 2), }",
            &[[15, 0], [15, 1]],
        );
        let pts = parse_npy(&bytes, Path::new("p.npy")).expect("valid");
        assert_eq!(pts.len(), 2);
        assert!((pts[0] - DVec2::new(15.0 * 0.15 - 4.575, 5.075)).length() < 1e-12);
        assert!((pts[1].y - pts[0].y - 0.15).abs() < 1e-12);
        let l = reference_length(START, &pts, GOAL);
        assert!(l > 10.0 - 1e-9, "{l}");
    }

    #[test]
    fn bad_npy_files_say_why() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"hello world".to_vec(), "magic"),
            (
                npy(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2), }",
                    &[[0, 0]],
                ),
                "'<i8'",
            ),
            (
                npy(
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (1, 3), }",
                    &[[0, 0]],
                ),
                "(K, 2)",
            ),
            (
                npy(
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (3, 2), }",
                    &[[0, 0]],
                ),
                "data bytes",
            ),
        ];
        for (bytes, needle) in cases {
            let e = parse_npy(&bytes, Path::new("bad.npy")).expect_err(needle);
            assert!(e.to_string().starts_with("bad.npy: "), "{e}");
            assert!(
                e.to_string().contains(needle),
                "{e} should contain {needle}"
            );
        }
    }

    #[test]
    fn the_metric_clips_the_time() {
        assert_eq!(metric(false, 10.0, 5.0), 0.0);
        assert!(
            (metric(true, 1.0, 5.0) - 0.5).abs() < 1e-12,
            "faster than 2 t_opt"
        );
        assert!((metric(true, 20.0, 5.0) - 0.25).abs() < 1e-12);
        assert!(
            (metric(true, 100.0, 5.0) - 0.125).abs() < 1e-12,
            "slower than 8 t_opt"
        );
    }
}
