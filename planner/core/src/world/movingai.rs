//! MovingAI grid benchmark files: `.map` (octile grid) and `.scen` (problems with optimal
//! lengths). Formats: <https://www.movingai.com/benchmarks/formats.html>.

use std::path::{Path, PathBuf};

/// An error in a `.map` or `.scen` file, naming the file, the line and the rule broken.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {rule}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct GridFileError {
    /// The file.
    pub file: PathBuf,
    /// The line, when one is to blame.
    pub line: Option<usize>,
    /// The rule it breaks.
    pub rule: String,
}

impl GridFileError {
    fn new(file: &Path, line: Option<usize>, rule: impl Into<String>) -> Self {
        GridFileError {
            file: file.to_path_buf(),
            line,
            rule: rule.into(),
        }
    }
}

/// An octile grid map. Cell (x, y) has x the column, y the row, (0, 0) the top-left corner.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GridMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major, `true` where blocked.
    pub blocked: Vec<bool>,
}

impl GridMap {
    /// Whether (x, y) is inside the map and passable.
    pub fn passable(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && !self.blocked[y as usize * self.width + x as usize]
    }

    /// Reads a `.map` file.
    pub fn load(path: &Path) -> Result<GridMap, GridFileError> {
        let bytes = std::fs::read(path)
            .map_err(|e| GridFileError::new(path, None, format!("cannot read the map: {e}")))?;
        let text = String::from_utf8(bytes)
            .map_err(|_| GridFileError::new(path, None, "the map is not valid UTF-8 text"))?;
        GridMap::parse(&text, path)
    }

    /// Parses the text of a `.map` file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<GridMap, GridFileError> {
        let mut lines = text.lines().enumerate();
        let mut header = |key: &str| -> Result<String, GridFileError> {
            let (n, line) = lines.next().ok_or_else(|| {
                GridFileError::new(path, None, format!("the header ends before `{key}`"))
            })?;
            let line = line.trim_end_matches('\r');
            let mut parts = line.split_whitespace();
            if parts.next() != Some(key) {
                return Err(GridFileError::new(
                    path,
                    Some(n + 1),
                    format!("expected the header line `{key} ...`, found `{line}`"),
                ));
            }
            Ok(parts.collect::<Vec<_>>().join(" "))
        };
        let kind = header("type")?;
        if kind != "octile" {
            return Err(GridFileError::new(
                path,
                Some(1),
                format!("map type must be `octile`, found `{kind}`"),
            ));
        }
        let parse_dim = |s: String, key: &str, line: usize| -> Result<usize, GridFileError> {
            match s.parse::<usize>() {
                Ok(v) if (1..=100_000).contains(&v) => Ok(v),
                _ => Err(GridFileError::new(
                    path,
                    Some(line),
                    format!("`{key}` must be a whole number from 1 to 100000, found `{s}`"),
                )),
            }
        };
        let height = parse_dim(header("height")?, "height", 2)?;
        let width = parse_dim(header("width")?, "width", 3)?;
        header("map")?;
        if width.saturating_mul(height) > 50_000_000 {
            return Err(GridFileError::new(
                path,
                Some(3),
                "map larger than 50 million cells",
            ));
        }
        let mut blocked = Vec::with_capacity(width * height);
        let mut rows = 0;
        for (n, line) in lines {
            let line = line.trim_end_matches('\r');
            if rows == height {
                if line.trim().is_empty() {
                    continue;
                }
                return Err(GridFileError::new(
                    path,
                    Some(n + 1),
                    format!("more than the {height} rows the header declares"),
                ));
            }
            if line.chars().count() != width {
                return Err(GridFileError::new(
                    path,
                    Some(n + 1),
                    format!(
                        "row {rows} has {} cells, the header declares width {width}",
                        line.chars().count()
                    ),
                ));
            }
            for (col, ch) in line.chars().enumerate() {
                blocked.push(match ch {
                    '.' | 'G' => false,
                    '@' | 'O' | 'T' | 'S' | 'W' => true,
                    other => {
                        return Err(GridFileError::new(
                            path,
                            Some(n + 1),
                            format!(
                                "cell ({col}, {rows}) is `{other}`; allowed: . G (passable), @ O T S W (blocked)"
                            ),
                        ));
                    }
                });
            }
            rows += 1;
        }
        if rows != height {
            return Err(GridFileError::new(
                path,
                None,
                format!("the map has {rows} rows, the header declares height {height}"),
            ));
        }
        Ok(GridMap {
            width,
            height,
            blocked,
        })
    }

    /// The blocked cells merged into axis-aligned rectangles of cells
    /// `(x0, y0, x1, y1)`, inclusive, rows merged where their column runs coincide.
    pub fn blocked_rects(&self) -> Vec<(usize, usize, usize, usize)> {
        let mut open: Vec<(usize, usize, usize, usize)> = Vec::new(); // runs still growing
        let mut done = Vec::new();
        for y in 0..self.height {
            let mut runs = Vec::new();
            let mut x = 0;
            while x < self.width {
                if self.blocked[y * self.width + x] {
                    let x0 = x;
                    while x < self.width && self.blocked[y * self.width + x] {
                        x += 1;
                    }
                    runs.push((x0, x - 1));
                } else {
                    x += 1;
                }
            }
            let mut next = Vec::with_capacity(runs.len());
            for (x0, x1) in runs {
                if let Some(pos) = open.iter().position(|r| r.0 == x0 && r.2 == x1) {
                    let r = open.swap_remove(pos);
                    next.push((r.0, r.1, r.2, y));
                } else {
                    next.push((x0, y, x1, y));
                }
            }
            done.append(&mut open);
            open = next;
        }
        done.append(&mut open);
        done.sort_unstable_by_key(|r| (r.1, r.0));
        done
    }
}

/// One problem of a `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenProblem {
    /// The problem's bucket.
    pub bucket: u32,
    /// The map it names.
    pub map: String,
    /// The map's width.
    pub width: usize,
    /// The map's height.
    pub height: usize,
    /// Start cell (column, row).
    pub start: (usize, usize),
    /// Goal cell (column, row).
    pub goal: (usize, usize),
    /// The optimal cost the file gives.
    pub optimal_length: f64,
}

/// Reads a `.scen` file and checks each problem against `map` (size, cells in range and
/// passable, map name matching `map_path`'s file name).
pub fn load_scen(
    path: &Path,
    map: &GridMap,
    map_path: &Path,
) -> Result<Vec<ScenProblem>, GridFileError> {
    let bytes = std::fs::read(path).map_err(|e| {
        GridFileError::new(path, None, format!("cannot read the scenario file: {e}"))
    })?;
    let text = String::from_utf8(bytes)
        .map_err(|_| GridFileError::new(path, None, "the scenario file is not valid UTF-8 text"))?;
    let map_name = map_path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, l)) if l.trim().starts_with("version") => {}
        _ => {
            return Err(GridFileError::new(
                path,
                Some(1),
                "the first line must be `version 1`",
            ));
        }
    }
    for (n, line) in lines {
        let line = line.trim_end_matches('\r');
        if line.trim().is_empty() {
            continue;
        }
        let err = |rule: String| GridFileError::new(path, Some(n + 1), rule);
        let f: Vec<&str> = line.split('\t').collect();
        let f: Vec<&str> = if f.len() == 9 {
            f
        } else {
            line.split_whitespace().collect()
        };
        if f.len() != 9 {
            return Err(err(format!(
                "expected 9 fields (bucket map width height start_x start_y goal_x goal_y optimal_length), found {}",
                f.len()
            )));
        }
        let num = |i: usize, name: &str| -> Result<usize, GridFileError> {
            f[i].parse::<usize>()
                .map_err(|_| err(format!("`{name}` must be a whole number, found `{}`", f[i])))
        };
        let bucket = f[0]
            .parse::<u32>()
            .map_err(|_| err(format!("`bucket` must be a whole number, found `{}`", f[0])))?;
        let (width, height) = (num(2, "width")?, num(3, "height")?);
        let start = (num(4, "start_x")?, num(5, "start_y")?);
        let goal = (num(6, "goal_x")?, num(7, "goal_y")?);
        let optimal_length: f64 = f[8]
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| {
                err(format!(
                    "`optimal_length` must be a finite number >= 0, found `{}`",
                    f[8]
                ))
            })?;
        let named = Path::new(f[1])
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        if named != map_name {
            return Err(err(format!(
                "the problem names map `{}`, but the map given is `{map_name}`",
                f[1]
            )));
        }
        if width != map.width || height != map.height {
            return Err(err(format!(
                "the problem's map size {width}x{height} differs from the map's {}x{}",
                map.width, map.height
            )));
        }
        for (what, (x, y)) in [("start", start), ("goal", goal)] {
            if !map.passable(x as i64, y as i64) {
                return Err(err(format!(
                    "the {what} ({x}, {y}) is outside the map or on a blocked cell"
                )));
            }
        }
        out.push(ScenProblem {
            bucket,
            map: f[1].to_string(),
            width,
            height,
            start,
            goal,
            optimal_length,
        });
    }
    Ok(out)
}

/// How far an A* cost may be from a `.scen` file's `optimal_length` (written to 8 decimals).
pub const SCEN_TOLERANCE: f64 = 1e-4;

#[cfg(test)]
mod tests {
    use super::*;

    const MAP: &str = "type octile\nheight 3\nwidth 4\nmap\n..@.\n.@@.\n....\n";

    #[test]
    fn parses_and_merges_rects() {
        let m = GridMap::parse(MAP, Path::new("t.map")).expect("valid");
        assert_eq!((m.width, m.height), (4, 3));
        assert!(m.passable(0, 0));
        assert!(!m.passable(2, 0));
        assert!(!m.passable(4, 0));
        let rects = m.blocked_rects();
        let cells: usize = rects
            .iter()
            .map(|r| (r.2 - r.0 + 1) * (r.3 - r.1 + 1))
            .sum();
        assert_eq!(cells, 3);
    }

    #[test]
    fn rejects_bad_maps() {
        let cases = [
            (
                "type octile\nheight 3\nwidth 4\nmap\n....\n",
                "declares height 3",
            ),
            ("type octile\nheight 1\nwidth 4\nmap\n..x.\n", "cell (2, 0)"),
            ("type octile\nheight 1\nwidth 4\nmap\n...\n", "width 4"),
            ("type grid\nheight 1\nwidth 1\nmap\n.\n", "octile"),
            ("type octile\nheight 0\nwidth 1\nmap\n", "from 1 to 100000"),
            ("", "header"),
        ];
        for (text, needle) in cases {
            let e = GridMap::parse(text, Path::new("bad.map")).expect_err(text);
            let msg = e.to_string();
            assert!(msg.contains(needle), "{msg} should contain {needle}");
            assert!(msg.starts_with("bad.map"), "{msg}");
        }
    }
}
