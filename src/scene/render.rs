//! Pictures of scenes and roadmaps, as SVG (drawn with plotters' SVG backend; no fonts).
//!
//! A robot scene in 3-D is drawn in two views, top (x right, y up) and side (x right,
//! z up), one above the other; a planar scene and a 2-D `boxes` scene in one plane view;
//! a `boxes` scene of higher dimension as the projection on its first two coordinates.
//! Obstacles are grey and translucent (a darker grey is where several overlap in the
//! projection); the robot is drawn blue at the start and red at the goal, with its
//! known free path as a thin black line through the reference points. Roadmap nodes are
//! dots at their first coordinates (x and y, or x and z in the side view), and nodes and
//! edges take the colour of their connected component.

use super::Scene;
use super::robot::{PartShape, RobotKind};
use crate::space::BoxesSpace;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::collections::HashMap;
use std::fmt;

/// Pixels across a view.
const WIDTH: f64 = 900.0;
/// Pixels between and around views.
const PAD: f64 = 10.0;

/// What to draw.
///
/// ```
/// use roadmap_monitor::scene::render::Picture;
/// let s = roadmap_monitor::scene::builtin("hook").unwrap();
/// let _ = Picture::Robot(&s);
/// ```
#[derive(Clone, Copy, Debug)]
pub enum Picture<'a> {
    /// A robot scene.
    Robot(&'a Scene),
    /// A `boxes` scene.
    Boxes(&'a BoxesSpace),
}

/// A roadmap to draw over the scene: nodes with ids and configurations, edges by id.
///
/// ```
/// use roadmap_monitor::scene::render::Roadmap;
/// let r = Roadmap { nodes: vec![(0, vec![0.1, 0.1]), (7, vec![0.9, 0.1])], edges: vec![(0, 7)] };
/// assert_eq!(r.components(), vec![0, 0]);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Roadmap {
    /// `(id, configuration)` of each node.
    pub nodes: Vec<(u64, Vec<f64>)>,
    /// Edges as pairs of node ids.
    pub edges: Vec<(u64, u64)>,
}

impl Roadmap {
    /// The connected component of each node (in node order), numbered from 0 by first
    /// appearance. Edges to unknown ids are ignored here ([`render_svg`] refuses them).
    ///
    /// ```
    /// use roadmap_monitor::scene::render::Roadmap;
    /// let r = Roadmap { nodes: vec![(1, vec![0.0]), (2, vec![0.0]), (3, vec![0.0])], edges: vec![(3, 1)] };
    /// assert_eq!(r.components(), vec![0, 1, 0]);
    /// ```
    pub fn components(&self) -> Vec<usize> {
        let index: HashMap<u64, usize> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, (id, _))| (*id, i))
            .collect();
        let mut parent: Vec<usize> = (0..self.nodes.len()).collect();
        fn find(parent: &mut [usize], mut x: usize) -> usize {
            while parent[x] != x {
                parent[x] = parent[parent[x]];
                x = parent[x];
            }
            x
        }
        for (a, b) in &self.edges {
            if let (Some(&a), Some(&b)) = (index.get(a), index.get(b)) {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    parent[ra.max(rb)] = ra.min(rb);
                }
            }
        }
        let mut number = HashMap::new();
        (0..self.nodes.len())
            .map(|i| {
                let root = find(&mut parent, i);
                let next = number.len();
                *number.entry(root).or_insert(next)
            })
            .collect()
    }
}

/// Why a picture could not be drawn: names the field at fault.
///
/// ```
/// use roadmap_monitor::scene::render::{render_svg, Picture, Roadmap};
/// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
/// let r = Roadmap { nodes: vec![(0, vec![1.0])], edges: vec![] };
/// let err = render_svg(Picture::Robot(&s), Some(&r)).unwrap_err();
/// assert_eq!(err.field, "nodes[0].q");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RenderError {
    /// The field at fault, e.g. `nodes[3].q` or `edges[2]`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for RenderError {}

/// One view: which world axes go right and up, and the window shown.
struct View {
    axes: (usize, usize),
    lo: [f64; 2],
    hi: [f64; 2],
}

type Poly = Vec<[f64; 2]>;

/// What is drawn, in world coordinates, before projection.
struct Content {
    /// Obstacles as 3-D point sets drawn as projected convex hulls, and meshes' triangles.
    obstacles: Vec<Vec<[f64; 3]>>,
    /// Robot outlines (point sets per part) at the start and the goal.
    start: Vec<Vec<[f64; 3]>>,
    goal: Vec<Vec<[f64; 3]>>,
    /// Reference points of the waypoints.
    path: Vec<[f64; 3]>,
    /// Which configuration value gives each world axis (None: not drawn).
    coordinate_of_axis: [Option<usize>; 3],
}

fn hull(mut pts: Vec<[f64; 2]>) -> Poly {
    pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut out: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = out.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0
            {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

/// Sutherland-Hodgman clipping of a convex polygon to the view window.
fn clip(poly: Poly, lo: [f64; 2], hi: [f64; 2]) -> Poly {
    let mut out = poly;
    for (axis, bound, keep_below) in [
        (0, lo[0], false),
        (0, hi[0], true),
        (1, lo[1], false),
        (1, hi[1], true),
    ] {
        let inside = |p: &[f64; 2]| {
            if keep_below {
                p[axis] <= bound
            } else {
                p[axis] >= bound
            }
        };
        let input = std::mem::take(&mut out);
        for i in 0..input.len() {
            let (a, b) = (input[i], input[(i + 1) % input.len()]);
            let (ia, ib) = (inside(&a), inside(&b));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
    }
    out
}

fn part_points(shape: &PartShape) -> Vec<[f64; 3]> {
    let sphere = |centre: [f64; 3], r: f64| {
        let mut out = Vec::new();
        for i in 0..12 {
            for k in 0..6 {
                let (a, b) = (
                    i as f64 * std::f64::consts::PI / 6.0,
                    k as f64 * std::f64::consts::PI / 5.0,
                );
                out.push([
                    centre[0] + r * b.sin() * a.cos(),
                    centre[1] + r * b.sin() * a.sin(),
                    centre[2] + r * b.cos(),
                ]);
            }
        }
        out
    };
    match shape {
        PartShape::Box { half_extents: h } => {
            let mut out = Vec::new();
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        out.push([sx * h[0], sy * h[1], sz * h[2]]);
                    }
                }
            }
            out
        }
        PartShape::Ball { radius } => sphere([0.0; 3], *radius),
        PartShape::Capsule {
            half_length,
            radius,
        } => {
            let mut out = sphere([-half_length, 0.0, 0.0], *radius);
            out.extend(sphere([*half_length, 0.0, 0.0], *radius));
            out
        }
        PartShape::Convex { points } => points.clone(),
    }
}

fn robot_outline(scene: &Scene, q: &[f64]) -> Vec<Vec<[f64; 3]>> {
    let robot = scene.space().robot();
    let mut links = Vec::new();
    robot.link_poses(q, &mut links);
    robot
        .parts()
        .iter()
        .map(|part| {
            let local = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(part.position[0], part.position[1], part.position[2]),
                nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(
                    part.rotation[0],
                    part.rotation[1],
                    part.rotation[2],
                )),
            );
            let iso = links[part.link] * local;
            part_points(&part.shape)
                .into_iter()
                .map(|p| {
                    let w = iso.transform_point(&nalgebra::Point3::new(p[0], p[1], p[2]));
                    [w.x, w.y, w.z]
                })
                .collect()
        })
        .collect()
}

fn obstacle_points(o: &super::Obstacle) -> Vec<Vec<[f64; 3]>> {
    match o {
        super::Obstacle::Box { lower: l, upper: u } => {
            let mut out = Vec::new();
            for x in [l[0], u[0]] {
                for y in [l[1], u[1]] {
                    for z in [l[2], u[2]] {
                        out.push([x, y, z]);
                    }
                }
            }
            vec![out]
        }
        super::Obstacle::Convex { points } => vec![points.clone()],
        super::Obstacle::Mesh {
            vertices,
            triangles,
        } => triangles
            .iter()
            .map(|t| t.iter().map(|&k| vertices[k as usize]).collect())
            .collect(),
    }
}

fn colour(component: usize) -> RGBColor {
    // Golden-ratio hues, fairly saturated and dark enough on white.
    let h = (component as f64 * 0.618_033_988_75).fract() * 6.0;
    let (s, v) = (0.75, 0.85);
    let c = v * s;
    let x = c * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let f = |u: f64| ((u + m) * 255.0).round() as u8;
    RGBColor(f(r), f(g), f(b))
}

/// Draws the scene and, when given, a roadmap over it; returns the SVG text.
///
/// # Errors
///
/// [`RenderError`] when a node's configuration has the wrong number of values or is not
/// finite, an id repeats, or an edge names an unknown node.
///
/// ```
/// use roadmap_monitor::scene::render::{render_svg, Picture, Roadmap};
/// let s = roadmap_monitor::scene::builtin("hook").unwrap();
/// let w = s.waypoints();
/// let r = Roadmap { nodes: vec![(0, w[0].clone()), (1, w[1].clone())], edges: vec![(0, 1)] };
/// let svg = render_svg(Picture::Robot(&s), Some(&r))?;
/// assert!(svg.starts_with("<svg") && svg.contains("polygon"));
/// # Ok::<(), roadmap_monitor::scene::render::RenderError>(())
/// ```
pub fn render_svg(picture: Picture<'_>, roadmap: Option<&Roadmap>) -> Result<String, RenderError> {
    let dim = match picture {
        Picture::Robot(s) => crate::space::StateSpace::state_dimension(&**s.space()),
        Picture::Boxes(b) => b.dimension(),
    };
    if let Some(r) = roadmap {
        let mut seen = HashMap::new();
        for (i, (id, q)) in r.nodes.iter().enumerate() {
            if q.len() != dim {
                return Err(RenderError {
                    field: format!("nodes[{i}].q"),
                    message: format!("has {} values, the scene has {dim}", q.len()),
                });
            }
            if q.iter().any(|x| !x.is_finite()) {
                return Err(RenderError {
                    field: format!("nodes[{i}].q"),
                    message: "a value is not finite".into(),
                });
            }
            if let Some(j) = seen.insert(*id, i) {
                return Err(RenderError {
                    field: format!("nodes[{i}].id"),
                    message: format!("id {id} is also node {j}'s"),
                });
            }
        }
        for (i, (a, b)) in r.edges.iter().enumerate() {
            for id in [a, b] {
                if !seen.contains_key(id) {
                    return Err(RenderError {
                        field: format!("edges[{i}]"),
                        message: format!("node {id} does not exist"),
                    });
                }
            }
        }
    }
    let (content, views, title) = match picture {
        Picture::Robot(s) => robot_content(s),
        Picture::Boxes(b) => boxes_content(b),
    };
    Ok(draw(&content, &views, roadmap, &title))
}

fn robot_content(s: &Scene) -> (Content, Vec<View>, String) {
    let space = s.space();
    let planar = space.robot().kind() == RobotKind::Planar;
    let (lo, hi) = space.translation_bounds();
    let reach = space.robot().rotation_weight();
    let m = reach.max(0.05 * (hi[0] - lo[0]));
    let window = |a: usize| [lo[a] - m, hi[a] + m];
    let views = if planar {
        vec![View {
            axes: (0, 1),
            lo: [window(0)[0], window(1)[0]],
            hi: [window(0)[1], window(1)[1]],
        }]
    } else {
        vec![
            View {
                axes: (0, 1),
                lo: [window(0)[0], window(1)[0]],
                hi: [window(0)[1], window(1)[1]],
            },
            View {
                axes: (0, 2),
                lo: [window(0)[0], window(2)[0]],
                hi: [window(0)[1], window(2)[1]],
            },
        ]
    };
    let obstacles = space.obstacles().iter().flat_map(obstacle_points).collect();
    let reference = |q: &[f64]| {
        if planar {
            [q[0], q[1], 0.0]
        } else {
            [q[0], q[1], q[2]]
        }
    };
    let content = Content {
        obstacles,
        start: s.start().map(|q| robot_outline(s, q)).unwrap_or_default(),
        goal: s.goal().map(|q| robot_outline(s, q)).unwrap_or_default(),
        path: s.waypoints().iter().map(|q| reference(q)).collect(),
        coordinate_of_axis: if planar {
            [Some(0), Some(1), None]
        } else {
            [Some(0), Some(1), Some(2)]
        },
    };
    let title = format!(
        "{} ({}, {} DOF)",
        s.name(),
        space.robot().kind().name(),
        crate::space::StateSpace::state_dimension(&**space)
    );
    (content, views, title)
}

fn boxes_content(b: &BoxesSpace) -> (Content, Vec<View>, String) {
    let d = b.dimension();
    let bounds = b.bounds();
    let get = |v: &[f64], i: usize| if i < d { v[i] } else { 0.0 };
    let (lo, hi) = (
        [get(&bounds.lower, 0), get(&bounds.lower, 1)],
        [
            get(&bounds.upper, 0),
            get(&bounds.upper, 1).max(get(&bounds.lower, 1) + 1e-9),
        ],
    );
    let m = 0.02 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let obstacles = b
        .obstacles()
        .iter()
        .map(|o| {
            let (l, u) = (&o.lower, &o.upper);
            let (l1, u1) = (get(l, 1), if d > 1 { u[1] } else { hi[1] });
            vec![
                [l[0], l1, 0.0],
                [u[0], l1, 0.0],
                [u[0], u1, 0.0],
                [l[0], u1, 0.0],
            ]
        })
        .collect();
    let content = Content {
        obstacles,
        start: Vec::new(),
        goal: Vec::new(),
        path: Vec::new(),
        coordinate_of_axis: [Some(0), if d > 1 { Some(1) } else { None }, None],
    };
    let views = vec![View {
        axes: (0, 1),
        lo: [lo[0] - m, lo[1] - m],
        hi: [hi[0] + m, hi[1] + m],
    }];
    let title = if d > 2 {
        format!("boxes, {d}-D, projected on the first two coordinates")
    } else {
        format!("boxes, {d}-D")
    };
    (content, views, title)
}

fn draw(content: &Content, views: &[View], roadmap: Option<&Roadmap>, title: &str) -> String {
    let scale = |v: &View| (WIDTH - 2.0 * PAD) / (v.hi[0] - v.lo[0]);
    let heights: Vec<f64> = views
        .iter()
        .map(|v| ((v.hi[1] - v.lo[1]) * scale(v)).clamp(60.0, 3.0 * WIDTH))
        .collect();
    let caption = 24.0;
    let total = caption + heights.iter().sum::<f64>() + PAD * (views.len() as f64 + 1.0);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (WIDTH as u32, total as u32)).into_drawing_area();
        root.fill(&WHITE).expect("drawing into a string");
        let mut top = caption + PAD;
        let components = roadmap.map(|r| r.components());
        for (view, height) in views.iter().zip(&heights) {
            let px = (PAD as i32)..((WIDTH - PAD) as i32);
            let py = ((top + height) as i32)..(top as i32);
            let area = root.apply_coord_spec(Cartesian2d::<RangedCoordf64, RangedCoordf64>::new(
                view.lo[0]..view.hi[0],
                view.lo[1]..view.hi[1],
                (px, py),
            ));
            let project = |p: &[f64; 3]| [p[view.axes.0], p[view.axes.1]];
            let to = |p: [f64; 2]| (p[0], p[1]);
            let polygon = |pts: &Vec<[f64; 3]>| -> Vec<(f64, f64)> {
                clip(hull(pts.iter().map(project).collect()), view.lo, view.hi)
                    .into_iter()
                    .map(to)
                    .collect()
            };
            let _ = area.draw(&Polygon::new(
                vec![
                    (view.lo[0], view.lo[1]),
                    (view.hi[0], view.lo[1]),
                    (view.hi[0], view.hi[1]),
                    (view.lo[0], view.hi[1]),
                ],
                RGBColor(250, 250, 250).filled(),
            ));
            let grey = RGBColor(90, 90, 90).mix(0.35).filled();
            for o in &content.obstacles {
                let p = polygon(o);
                if p.len() >= 3 {
                    let _ = area.draw(&Polygon::new(p, grey));
                }
            }
            if let (Some(r), Some(comp)) = (roadmap, &components) {
                let pos: HashMap<u64, usize> = r
                    .nodes
                    .iter()
                    .enumerate()
                    .map(|(i, (id, _))| (*id, i))
                    .collect();
                let at = |q: &[f64]| -> Option<(f64, f64)> {
                    let a = content.coordinate_of_axis[view.axes.0]?;
                    let b = content.coordinate_of_axis[view.axes.1];
                    Some((q[a], b.map_or(0.0, |b| q[b])))
                };
                for (a, b) in &r.edges {
                    let (ia, ib) = (pos[a], pos[b]);
                    if let (Some(pa), Some(pb)) = (at(&r.nodes[ia].1), at(&r.nodes[ib].1)) {
                        let _ = area.draw(&PathElement::new(
                            vec![pa, pb],
                            colour(comp[ia]).mix(0.6).stroke_width(1),
                        ));
                    }
                }
                for (i, (_, q)) in r.nodes.iter().enumerate() {
                    if let Some(p) = at(q) {
                        let _ = area.draw(&Circle::new(p, 2, colour(comp[i]).filled()));
                    }
                }
            }
            if content.path.len() >= 2 {
                let line: Vec<(f64, f64)> = content.path.iter().map(|p| to(project(p))).collect();
                let _ = area.draw(&PathElement::new(line, BLACK.mix(0.7).stroke_width(1)));
            }
            for (parts, c) in [
                (&content.start, RGBColor(30, 80, 220)),
                (&content.goal, RGBColor(220, 40, 40)),
            ] {
                for part in parts {
                    let p = polygon(part);
                    if p.len() >= 3 {
                        let _ = area.draw(&Polygon::new(p.clone(), c.mix(0.5).filled()));
                        let mut outline = p;
                        outline.push(outline[0]);
                        let _ = area.draw(&PathElement::new(outline, c.stroke_width(1)));
                    }
                }
            }
            top += height + PAD;
        }
        root.present().expect("drawing into a string");
    }
    // A caption, written by hand: plotters needs a font library to lay out text.
    let mut text = String::from(title);
    if let Some(r) = roadmap {
        let n = r.components().iter().max().map_or(0, |m| m + 1);
        text.push_str(&format!(
            " - {} nodes, {} edges, {n} components",
            r.nodes.len(),
            r.edges.len()
        ));
    }
    let escaped = text
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    let label = if views.len() == 2 {
        " (top: x-y; bottom: x-z)"
    } else {
        ""
    };
    let caption_svg = format!(
        "<text x=\"{PAD}\" y=\"18\" font-family=\"sans-serif\" font-size=\"14\">{escaped}{label}</text>\n"
    );
    match svg.rfind("</svg>") {
        Some(end) => svg.insert_str(end, &caption_svg),
        None => svg.push_str(&caption_svg),
    }
    svg
}
