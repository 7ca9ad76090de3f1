//! Gazebo SDF worlds (`.world`, SDF 1.4-1.9 XML) as 2D obstacles.
//!
//! Every `<model>` of the `<world>` that is static contributes the collision geometry of its
//! links: a `<cylinder>` becomes a circle (its radius), a `<box>` a rotated rectangle (its x and
//! y sizes), placed at the model's pose composed with its link's and its collision's poses (x, y
//! and yaw; a tilted shape is no footprint and is skipped). Models nested in models compose the
//! same way. Anything else is skipped, each with a note that says what and why: meshes,
//! spheres, planes (the ground), non-static models, `<include>`s, tilted shapes. Identical
//! obstacles (the same shape at the same pose, as BARN's files hold each cylinder twice) are
//! kept once. The `<state>` section (saved poses) is not read: the models' own poses are used.
//!
//! Bad input (not XML, no `<world>`, a pose that is not six numbers, a non-positive size) is an
//! [`SdfError`] naming the file, the element (with its line) and the rule.

use std::path::{Path, PathBuf};

use glam::DVec2;

use crate::world::Shape;

/// Why a world file cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {element}: {rule}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct SdfError {
    /// The file.
    pub file: PathBuf,
    /// The line of the element, where known.
    pub line: Option<u32>,
    /// The element, as a path such as `model[unit_cylinder_3]/link/collision/pose`.
    pub element: String,
    /// The rule it breaks.
    pub rule: String,
}

/// The obstacles of a world and what was left out.
#[derive(Debug, Clone, PartialEq)]
pub struct SdfWorld {
    /// The world's name attribute.
    pub name: String,
    /// One per distinct collision shape, in file order.
    pub obstacles: Vec<Shape>,
    /// Exact duplicates dropped.
    pub duplicates: usize,
    /// What was skipped and why, one line each (`model[ground_plane]/link/collision: plane: ...`).
    pub skipped: Vec<String>,
}

/// A 2D pose: position and yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pose2 {
    at: DVec2,
    yaw: f64,
}

impl Pose2 {
    const IDENTITY: Pose2 = Pose2 {
        at: DVec2::ZERO,
        yaw: 0.0,
    };

    /// `self` then `child` (the child's pose is relative to `self`).
    fn then(self, child: Pose2) -> Pose2 {
        Pose2 {
            at: self.at + DVec2::from_angle(self.yaw).rotate(child.at),
            yaw: self.yaw + child.yaw,
        }
    }
}

/// Reads a world file.
pub fn load(path: &Path) -> Result<SdfWorld, SdfError> {
    let text = std::fs::read_to_string(path).map_err(|e| SdfError {
        file: path.to_path_buf(),
        line: None,
        element: "file".into(),
        rule: format!("cannot read it: {e}"),
    })?;
    parse(&text, path)
}

struct Reader<'a> {
    doc: &'a roxmltree::Document<'a>,
    file: &'a Path,
    out: SdfWorld,
}

impl Reader<'_> {
    fn err(&self, node: roxmltree::Node, element: &str, rule: String) -> SdfError {
        SdfError {
            file: self.file.to_path_buf(),
            line: Some(self.doc.text_pos_at(node.range().start).row),
            element: element.to_string(),
            rule,
        }
    }

    /// The `<pose>` child of `node` (identity without one); tilted poses are `Ok(None)`.
    fn pose(&self, node: roxmltree::Node, path: &str) -> Result<Option<Pose2>, SdfError> {
        let Some(p) = child(node, "pose") else {
            return Ok(Some(Pose2::IDENTITY));
        };
        let at = format!("{path}/pose");
        let text = p.text().unwrap_or("").trim();
        let values: Vec<f64> = text
            .split_whitespace()
            .map(str::parse::<f64>)
            .collect::<Result<_, _>>()
            .map_err(|_| self.err(p, &at, format!("`{text}` is not six numbers")))?;
        if values.len() != 6 || !values.iter().all(|v| v.is_finite()) {
            return Err(self.err(
                p,
                &at,
                format!("must be six finite numbers (x y z roll pitch yaw), found `{text}`"),
            ));
        }
        if values[3].abs() > 1e-6 || values[4].abs() > 1e-6 {
            return Ok(None);
        }
        Ok(Some(Pose2 {
            at: DVec2::new(values[0], values[1]),
            yaw: values[5],
        }))
    }

    /// A positive finite number in the text of `node`'s child `name`.
    fn positive(&self, node: roxmltree::Node, name: &str, path: &str) -> Result<f64, SdfError> {
        let at = format!("{path}/{name}");
        let Some(c) = child(node, name) else {
            return Err(self.err(node, &at, "is missing".into()));
        };
        let text = c.text().unwrap_or("").trim();
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            _ => Err(self.err(c, &at, format!("must be a number > 0, found `{text}`"))),
        }
    }

    fn model(&mut self, model: roxmltree::Node, parent: Pose2, path: &str) -> Result<(), SdfError> {
        let name = model.attribute("name").unwrap_or("?");
        let path = format!("{path}model[{name}]");
        let Some(pose) = self.pose(model, &path)? else {
            self.out
                .skipped
                .push(format!("{path}: tilted (roll or pitch is not 0)"));
            return Ok(());
        };
        let pose = parent.then(pose);
        let is_static = child(model, "static")
            .and_then(|s| s.text())
            .is_some_and(|t| matches!(t.trim(), "1" | "true"));
        for nested in children(model, "model") {
            self.model(nested, pose, &format!("{path}/"))?;
        }
        for include in children(model, "include") {
            self.out.skipped.push(format!(
                "{path}/include: included models are not resolved ({})",
                child(include, "uri")
                    .and_then(|u| u.text())
                    .unwrap_or("no uri")
            ));
        }
        let links: Vec<_> = children(model, "link").collect();
        if links.is_empty() {
            return Ok(());
        }
        if !is_static {
            self.out.skipped.push(format!(
                "{path}: not static (`<static>` is not 1): it may move, and is not a map obstacle"
            ));
            return Ok(());
        }
        for link in links {
            let lname = link.attribute("name").unwrap_or("?");
            let lpath = format!("{path}/link[{lname}]");
            let Some(lpose) = self.pose(link, &lpath)? else {
                self.out
                    .skipped
                    .push(format!("{lpath}: tilted (roll or pitch is not 0)"));
                continue;
            };
            let lpose = pose.then(lpose);
            for collision in children(link, "collision") {
                let cname = collision.attribute("name").unwrap_or("?");
                let cpath = format!("{lpath}/collision[{cname}]");
                let Some(cpose) = self.pose(collision, &cpath)? else {
                    self.out
                        .skipped
                        .push(format!("{cpath}: tilted (roll or pitch is not 0)"));
                    continue;
                };
                let at = lpose.then(cpose);
                let Some(geometry) = child(collision, "geometry") else {
                    return Err(self.err(collision, &cpath, "has no `<geometry>`".into()));
                };
                let gpath = format!("{cpath}/geometry");
                let Some(shape) = geometry.children().find(|n| n.is_element()) else {
                    return Err(self.err(geometry, &gpath, "is empty".into()));
                };
                let spath = format!("{gpath}/{}", shape.tag_name().name());
                match shape.tag_name().name() {
                    "cylinder" => {
                        let radius = self.positive(shape, "radius", &spath)?;
                        self.push(Shape::Circle {
                            center: at.at,
                            radius,
                        });
                    }
                    "box" => {
                        let spath_size = format!("{spath}/size");
                        let Some(size) = child(shape, "size") else {
                            return Err(self.err(shape, &spath_size, "is missing".into()));
                        };
                        let text = size.text().unwrap_or("").trim();
                        let v: Vec<f64> = text
                            .split_whitespace()
                            .filter_map(|s| s.parse().ok())
                            .collect();
                        if v.len() != 3 || !v.iter().all(|x| x.is_finite() && *x > 0.0) {
                            return Err(self.err(
                                size,
                                &spath_size,
                                format!("must be three numbers > 0 (x y z), found `{text}`"),
                            ));
                        }
                        self.push(Shape::Rect {
                            center: at.at,
                            half_extents: DVec2::new(v[0], v[1]) * 0.5,
                            angle: at.yaw.rem_euclid(std::f64::consts::TAU),
                        });
                    }
                    other => {
                        let why = match other {
                            "plane" => "a plane is the ground, not an obstacle",
                            "mesh" => "meshes are not imported (no 2D footprint)",
                            "sphere" => "spheres are not imported",
                            _ => "this geometry is not imported",
                        };
                        self.out.skipped.push(format!("{spath}: {why}"));
                    }
                }
            }
        }
        Ok(())
    }

    fn push(&mut self, shape: Shape) {
        if self.out.obstacles.iter().any(|s| same(s, &shape)) {
            self.out.duplicates += 1;
        } else {
            self.out.obstacles.push(shape);
        }
    }
}

/// Whether two shapes are the same obstacle (to 1e-9 m).
fn same(a: &Shape, b: &Shape) -> bool {
    const EPS: f64 = 1e-9;
    match (a, b) {
        (
            Shape::Circle {
                center: c1,
                radius: r1,
            },
            Shape::Circle {
                center: c2,
                radius: r2,
            },
        ) => (*c1 - *c2).length() < EPS && (r1 - r2).abs() < EPS,
        (
            Shape::Rect {
                center: c1,
                half_extents: h1,
                angle: a1,
            },
            Shape::Rect {
                center: c2,
                half_extents: h2,
                angle: a2,
            },
        ) => (*c1 - *c2).length() < EPS && (*h1 - *h2).length() < EPS && (a1 - a2).abs() < EPS,
        _ => false,
    }
}

fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|n| n.has_tag_name(name))
}

fn children<'a, 'i: 'a>(
    node: roxmltree::Node<'a, 'i>,
    name: &'a str,
) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> + 'a {
    node.children().filter(move |n| n.has_tag_name(name))
}

/// Parses world-file text; `file` names it in errors and notes.
pub fn parse(text: &str, file: &Path) -> Result<SdfWorld, SdfError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| SdfError {
        file: file.to_path_buf(),
        line: Some(e.pos().row),
        element: "file".into(),
        rule: format!("not well-formed XML: {e}"),
    })?;
    let root = doc.root_element();
    let world = if root.has_tag_name("world") {
        Some(root)
    } else {
        child(root, "world")
    };
    let Some(world) = world else {
        return Err(SdfError {
            file: file.to_path_buf(),
            line: Some(1),
            element: root.tag_name().name().to_string(),
            rule: "no `<world>` element (an SDF world file is `<sdf><world>...`)".into(),
        });
    };
    let mut reader = Reader {
        doc: &doc,
        file,
        out: SdfWorld {
            name: world.attribute("name").unwrap_or("world").to_string(),
            obstacles: Vec::new(),
            duplicates: 0,
            skipped: Vec::new(),
        },
    };
    for model in children(world, "model") {
        reader.model(model, Pose2::IDENTITY, "")?;
    }
    for include in children(world, "include") {
        reader.out.skipped.push(format!(
            "include: included models are not resolved ({})",
            child(include, "uri")
                .and_then(|u| u.text())
                .unwrap_or("no uri")
        ));
    }
    Ok(reader.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(models: &str) -> String {
        format!("<?xml version='1.0'?><sdf version='1.6'><world name='w'>{models}</world></sdf>")
    }

    #[test]
    fn cylinders_and_boxes_compose_their_poses_and_duplicates_go() {
        let text = world(
            "<model name='c'><static>1</static><pose>1 2 0 0 0 0</pose>\
               <link name='l'><collision name='k'><geometry><cylinder><radius>0.5</radius><length>1</length></cylinder></geometry></collision></link></model>\
             <model name='c2'><static>1</static><pose>1 2 0 0 0 0</pose>\
               <link name='l'><collision name='k'><geometry><cylinder><radius>0.5</radius><length>1</length></cylinder></geometry></collision></link></model>\
             <model name='b'><static>true</static><pose>10 0 0 0 0 1.5707963267948966</pose>\
               <link name='l'><pose>1 0 0 0 0 0</pose><collision name='k'><pose>0 0 0 0 0 0.5</pose>\
               <geometry><box><size>2 1 3</size></box></geometry></collision></link></model>\
             <model name='ground_plane'><static>1</static><link name='l'><collision name='c'><geometry><plane><normal>0 0 1</normal></plane></geometry></collision></link></model>\
             <model name='m'><static>0</static><link name='l'><collision name='c'><geometry><cylinder><radius>1</radius><length>1</length></cylinder></geometry></collision></link></model>",
        );
        let w = parse(&text, Path::new("w.world")).expect("valid");
        assert_eq!(w.duplicates, 1);
        assert_eq!(w.obstacles.len(), 2, "{:?}", w.obstacles);
        assert_eq!(
            w.obstacles[0],
            Shape::Circle {
                center: DVec2::new(1.0, 2.0),
                radius: 0.5
            }
        );
        let Shape::Rect {
            center,
            half_extents,
            angle,
        } = w.obstacles[1]
        else {
            panic!("a rect");
        };
        // The link's 1 m along x is rotated by the model's 90 degrees: +y.
        assert!(
            (center - DVec2::new(10.0, 1.0)).length() < 1e-12,
            "{center}"
        );
        assert_eq!(half_extents, DVec2::new(1.0, 0.5));
        assert!((angle - (std::f64::consts::FRAC_PI_2 + 0.5)).abs() < 1e-12);
        assert_eq!(w.skipped.len(), 2, "{:?}", w.skipped);
        assert!(w.skipped[0].contains("plane"), "{:?}", w.skipped);
        assert!(w.skipped[1].contains("not static"), "{:?}", w.skipped);
    }

    #[test]
    fn bad_worlds_name_the_element_and_rule() {
        let cases = [
            ("<sdf><world", "not well-formed XML"),
            ("<sdf version='1.6'><model name='x'/></sdf>", "no `<world>`"),
            (
                &world("<model name='a'><static>1</static><pose>1 2 3</pose></model>"),
                "model[a]/pose: must be six finite numbers",
            ),
            (
                &world(
                    "<model name='a'><static>1</static><link name='l'><collision name='c'><geometry><cylinder><radius>-1</radius></cylinder></geometry></collision></link></model>",
                ),
                "cylinder/radius: must be a number > 0, found `-1`",
            ),
            (
                &world(
                    "<model name='a'><static>1</static><link name='l'><collision name='c'><geometry><box><size>1 x 1</size></box></geometry></collision></link></model>",
                ),
                "box/size: must be three numbers > 0",
            ),
        ];
        for (text, needle) in cases {
            let e = parse(text, Path::new("bad.world")).expect_err(text);
            let msg = e.to_string();
            assert!(msg.starts_with("bad.world:"), "{msg}");
            assert!(msg.contains(needle), "{msg} should contain {needle}");
        }
    }
}
