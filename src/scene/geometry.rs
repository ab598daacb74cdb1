//! Obstacles: boxes, convex polyhedra and closed triangle meshes, in one structure that
//! answers a robot part's pose quickly.

use parry3d::bounding_volume::{Aabb, BoundingVolume};
#[cfg(test)]
use parry3d::math::Rot3;
use parry3d::math::{Mat3, Pose, Vector};
use parry3d::partitioning::{Bvh, BvhNode};
use parry3d::query::{self, PointQuery, Ray, RayCast};
use parry3d::shape::{Capsule, Compound, Cuboid, Shape, SharedShape, TriMesh, TriMeshFlags};
use std::collections::HashMap;

/// One obstacle of a scene, in world coordinates (3-D; the planar robots see obstacles
/// extruded along z, see [`Obstacle::extruded`]).
///
/// ```
/// use roadmap_monitor::scene::Obstacle;
/// let wall = Obstacle::Box { lower: [0.0, 0.0, 0.0], upper: [0.1, 1.0, 1.0] };
/// assert_eq!(wall.bounds(), ([0.0, 0.0, 0.0], [0.1, 1.0, 1.0]));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    /// A closed axis-aligned box.
    Box {
        /// Lower corner.
        lower: [f64; 3],
        /// Upper corner.
        upper: [f64; 3],
    },
    /// The convex hull of a set of points (at least 4, not all in one plane).
    Convex {
        /// The points.
        points: Vec<[f64; 3]>,
    },
    /// A closed triangle mesh, solid inside: every edge must be shared by exactly two
    /// triangles. Triangles may be wound either way as long as all are wound alike.
    Mesh {
        /// Vertex positions.
        vertices: Vec<[f64; 3]>,
        /// Vertex indices of each triangle.
        triangles: Vec<[u32; 3]>,
    },
}

impl Obstacle {
    /// The axis-aligned bounding box, as (lower, upper).
    ///
    /// ```
    /// use roadmap_monitor::scene::Obstacle;
    /// let c = Obstacle::Convex { points: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]] };
    /// assert_eq!(c.bounds().1, [1.0, 2.0, 3.0]);
    /// ```
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Obstacle::Box { lower, upper } => (*lower, *upper),
            Obstacle::Convex { points: v } | Obstacle::Mesh { vertices: v, .. } => {
                let mut lo = [f64::INFINITY; 3];
                let mut hi = [f64::NEG_INFINITY; 3];
                for p in v {
                    for i in 0..3 {
                        lo[i] = lo[i].min(p[i]);
                        hi[i] = hi[i].max(p[i]);
                    }
                }
                (lo, hi)
            }
        }
    }

    /// A 2-D obstacle (a box or a convex polygon of the plane) extruded along z over
    /// `[z_lower, z_upper]`; this is how planar scenes store their obstacles.
    ///
    /// ```
    /// use roadmap_monitor::scene::Obstacle;
    /// let o = Obstacle::extruded(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], -1.0, 1.0);
    /// assert_eq!(o.bounds(), ([0.0, 0.0, -1.0], [1.0, 1.0, 1.0]));
    /// ```
    pub fn extruded(polygon: &[[f64; 2]], z_lower: f64, z_upper: f64) -> Obstacle {
        let mut points = Vec::with_capacity(polygon.len() * 2);
        for p in polygon {
            points.push([p[0], p[1], z_lower]);
            points.push([p[0], p[1], z_upper]);
        }
        Obstacle::Convex { points }
    }
}

/// The solids of a convex obstacle: the hull of its points; or, when parry cannot build
/// that hull and the points are an extruded convex polygon ([`Obstacle::extruded`]), the
/// polygon's pieces of [`extruded_polygon_solids`]. `None` when neither builds.
fn convex_solids(points: &[[f64; 3]]) -> Option<Vec<SharedShape>> {
    let pts: Vec<Vector> = points.iter().map(|p| v3(*p)).collect();
    if let Some(hull) = SharedShape::convex_hull(&pts) {
        return Some(vec![hull]);
    }
    let (polygon, z_lower, z_upper) = as_extruded_polygon(points)?;
    fan_prisms(&polygon, z_lower, z_upper)
}

/// The polygon and its z range when `points` are those of [`Obstacle::extruded`]: each
/// point of the polygon at `z_lower`, then at `z_upper`.
fn as_extruded_polygon(points: &[[f64; 3]]) -> Option<(Vec<[f64; 2]>, f64, f64)> {
    if points.len() < 6 || !points.len().is_multiple_of(2) {
        return None;
    }
    let (z_lower, z_upper) = (points[0][2], points[1][2]);
    // NaN is not ordered: no z range.
    if z_lower.partial_cmp(&z_upper) != Some(std::cmp::Ordering::Less) {
        return None;
    }
    points
        .chunks_exact(2)
        .map(|pair| {
            let (a, b) = (pair[0], pair[1]);
            (a[0] == b[0] && a[1] == b[1] && a[2] == z_lower && b[2] == z_upper)
                .then_some([a[0], a[1]])
        })
        .collect::<Option<Vec<_>>>()
        .map(|polygon| (polygon, z_lower, z_upper))
}

/// The solids of a convex polygon extruded over `[z_lower, z_upper]`: one hull when parry
/// builds it; else the triangles from the vertices' mean (inside a convex polygon) to each
/// edge, each extruded and built as a hull of 6 points. Their union is the extrusion
/// itself, so queries against the obstacles (which take their union) are unchanged; it is
/// what lets a polygon of thousands of points, whose neighbouring points are too nearly in
/// line for parry's single-precision hull, be an obstacle. `None` when a piece does not
/// build either (a polygon too thin for single precision). O(points).
///
/// The polygon must be convex, in order, with area (`scene::file` checks it).
pub(crate) fn extruded_polygon_solids(
    polygon: &[[f64; 2]],
    z_lower: f64,
    z_upper: f64,
) -> Option<Vec<SharedShape>> {
    let pts: Vec<Vector> = polygon
        .iter()
        .flat_map(|p| [z_lower, z_upper].map(|z| v3([p[0], p[1], z])))
        .collect();
    match SharedShape::convex_hull(&pts) {
        Some(hull) => Some(vec![hull]),
        None => fan_prisms(polygon, z_lower, z_upper),
    }
}

/// The extruded triangles of [`extruded_polygon_solids`].
fn fan_prisms(polygon: &[[f64; 2]], z_lower: f64, z_upper: f64) -> Option<Vec<SharedShape>> {
    let n = polygon.len();
    if n < 3 {
        return None;
    }
    let mean = polygon
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p[0], m[1] + p[1]])
        .map(|x| x / n as f64);
    (0..n)
        .map(|i| {
            let corners = [mean, polygon[i], polygon[(i + 1) % n]];
            let pts: Vec<Vector> = corners
                .iter()
                .flat_map(|p| [z_lower, z_upper].map(|z| v3([p[0], p[1], z])))
                .collect();
            SharedShape::convex_hull(&pts)
        })
        .collect()
}

/// Up to this many boxes and convex obstacles, a box part scans their bounding boxes
/// instead of walking the tree.
const LINEAR_SCAN: usize = 24;

pub(crate) fn v3(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

/// Checks a mesh and returns its triangles wound outward, or what is wrong.
pub(crate) fn check_mesh(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
) -> Result<Vec<[u32; 3]>, String> {
    if triangles.len() < 4 {
        return Err("a closed mesh needs at least 4 triangles".into());
    }
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    for (i, t) in triangles.iter().enumerate() {
        for &k in t {
            if k as usize >= vertices.len() {
                return Err(format!(
                    "triangle {i} uses vertex {k}, there are {}",
                    vertices.len()
                ));
            }
        }
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(format!("triangle {i} repeats a vertex"));
        }
        for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if directed.insert(e, i).is_some() {
                return Err(format!(
                    "edge {}-{} is used twice in the same direction (triangle {i}): the mesh is not closed and consistently wound",
                    e.0, e.1
                ));
            }
        }
    }
    for (&(a, b), &i) in &directed {
        if !directed.contains_key(&(b, a)) {
            return Err(format!(
                "edge {a}-{b} of triangle {i} belongs to one triangle only: the mesh is not closed"
            ));
        }
    }
    // Signed volume: positive when wound counter-clockwise seen from outside.
    let mut volume = 0.0;
    for t in triangles {
        let [a, b, c] = t.map(|k| vertices[k as usize]);
        volume += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]);
    }
    if volume.abs() < 1e-12 {
        return Err("the mesh encloses no volume".into());
    }
    Ok(if volume > 0.0 {
        triangles.to_vec()
    } else {
        triangles.iter().map(|t| [t[0], t[2], t[1]]).collect()
    })
}

/// The obstacles of a scene, ready for queries: boxes and convex polyhedra in one
/// parry `Compound` (a bounding-volume tree), closed meshes kept apart with
/// pseudo-normals so that a point inside one can be told.
pub(crate) struct World {
    pub(crate) obstacles: Vec<Obstacle>,
    solids: Option<Compound>,
    /// Centre and half extents of each part of `solids` that is an axis-aligned box.
    solid_boxes: Vec<Option<(Vector, Vector)>>,
    meshes: Vec<TriMesh>,
}

impl World {
    /// Builds the query structure; `Err((index, message))` names a bad obstacle.
    pub(crate) fn new(obstacles: Vec<Obstacle>) -> Result<World, (usize, String)> {
        let mut solids: Vec<(Pose, SharedShape)> = Vec::new();
        let mut meshes = Vec::new();
        for (i, o) in obstacles.iter().enumerate() {
            match o {
                Obstacle::Box { lower, upper } => {
                    let mut half = [0.0f64; 3];
                    let mut centre = [0.0f64; 3];
                    for k in 0..3 {
                        if !(lower[k].is_finite() && upper[k].is_finite()) {
                            return Err((i, "a corner value is not finite".into()));
                        }
                        if lower[k] > upper[k] {
                            return Err((i, format!("lower[{k}] exceeds upper[{k}]")));
                        }
                        half[k] = (upper[k] - lower[k]) / 2.0;
                        centre[k] = (upper[k] + lower[k]) / 2.0;
                    }
                    solids.push((
                        Pose::from_translation(v3(centre)),
                        SharedShape::new(Cuboid::new(v3(half))),
                    ));
                }
                Obstacle::Convex { points } => {
                    if points.iter().flatten().any(|x| !x.is_finite()) {
                        return Err((i, "points: a value is not finite".into()));
                    }
                    let pieces = convex_solids(points).ok_or((
                        i,
                        "points: the hull is degenerate (need 4 points not in one plane)"
                            .to_string(),
                    ))?;
                    solids.extend(pieces.into_iter().map(|piece| (Pose::IDENTITY, piece)));
                }
                Obstacle::Mesh {
                    vertices,
                    triangles,
                } => {
                    if vertices.iter().flatten().any(|x| !x.is_finite()) {
                        return Err((i, "vertices: a value is not finite".into()));
                    }
                    let tris = check_mesh(vertices, triangles)
                        .map_err(|m| (i, format!("triangles: {m}")))?;
                    let verts: Vec<Vector> = vertices.iter().map(|p| v3(*p)).collect();
                    let mesh = TriMesh::with_flags(verts, tris, TriMeshFlags::ORIENTED)
                        .map_err(|e| (i, format!("triangles: {e}")))?;
                    meshes.push(mesh);
                }
            }
        }
        let solid_boxes = solids
            .iter()
            .map(|(pose, shape)| {
                shape
                    .as_cuboid()
                    .map(|c| (pose.translation, c.half_extents))
            })
            .collect();
        // parry panics on an empty compound.
        let solids = if solids.is_empty() {
            None
        } else {
            Some(Compound::new(solids))
        };
        Ok(World {
            obstacles,
            solids,
            solid_boxes,
            meshes,
        })
    }

    /// Whether a shape at `pose` meets an obstacle; `inner` is a point of the shape (world
    /// coordinates) used to tell a shape wholly inside a closed mesh.
    /// `half` is the half extents when the shape is a box: box-box pairs then take a
    /// fast separating-axis test instead of parry's (which computes the separation).
    #[inline]
    pub(crate) fn intersects(
        &self,
        pose: &Pose,
        shape: &dyn Shape,
        inner: Vector,
        half: Option<Vector>,
    ) -> bool {
        if let Some(c) = &self.solids {
            let hit = match half {
                Some(h) => {
                    let rot = Mat3::from_quat(pose.rotation);
                    let abs = Mat3::from_cols(rot.x_axis.abs(), rot.y_axis.abs(), rot.z_axis.abs());
                    let ext = abs * h;
                    let aabb = Aabb::new(pose.translation - ext, pose.translation + ext);
                    let narrow = |leaf: usize| match self.solid_boxes[leaf] {
                        Some((centre, half_b)) => {
                            obb_meets_aabb(pose.translation - centre, &rot, h, half_b)
                        }
                        None => {
                            let (p, s) = &c.shapes()[leaf];
                            query::intersection_test(pose, shape, p, &**s)
                                .map_or(true, |r| r.intersecting)
                        }
                    };
                    if c.aabbs().len() <= LINEAR_SCAN {
                        // A few obstacles: a flat scan beats the tree walk.
                        c.aabbs()
                            .iter()
                            .enumerate()
                            .any(|(leaf, b)| b.intersects(&aabb) && narrow(leaf))
                    } else {
                        c.bvh()
                            .leaves(|node| node.aabb().intersects(&aabb))
                            .any(|leaf| narrow(leaf as usize))
                    }
                }
                None => query::intersection_test(pose, shape, &Pose::IDENTITY, c)
                    .map_or(true, |r| r.intersecting),
            };
            if hit {
                return true;
            }
        }
        for m in &self.meshes {
            if query::intersection_test(pose, shape, &Pose::IDENTITY, m)
                .map_or(true, |r| r.intersecting)
                || mesh_contains(m, inner)
            {
                return true;
            }
        }
        false
    }

    /// Whether the closed segment from `a` to `b` meets an obstacle (a ray cast against
    /// the obstacles' bounding-volume trees, in f32). `false` for a segment of length 0,
    /// whose ray would have no direction. O(log obstacles) for well-spread obstacles.
    pub(crate) fn segment_meets(&self, a: Vector, b: Vector) -> bool {
        let direction = b - a;
        if direction == Vector::ZERO {
            return false;
        }
        let ray = Ray::new(a, direction);
        self.solids
            .as_ref()
            .is_some_and(|c| c.intersects_ray(&Pose::IDENTITY, &ray, 1.0))
            || self
                .meshes
                .iter()
                .any(|m| m.intersects_ray(&Pose::IDENTITY, &ray, 1.0))
    }

    /// Whether the capsule of `radius` around the segment from `a` to `b` meets an
    /// obstacle (GJK against the leaves near it, in f32). A pair parry cannot test counts
    /// as not meeting. O(leaves whose boxes meet the capsule's box).
    pub(crate) fn capsule_meets(&self, a: Vector, b: Vector, radius: f32) -> bool {
        let capsule = Capsule::new(a, b, radius);
        let meets = |shape: &dyn Shape| {
            query::intersection_test(&Pose::IDENTITY, &capsule, &Pose::IDENTITY, shape)
                .is_ok_and(|r| r.intersecting)
        };
        self.solids.as_ref().is_some_and(|c| meets(c)) || self.meshes.iter().any(|m| meets(m))
    }

    /// Distance from a shape at `pose` to the nearest obstacle: 0 when touching or
    /// penetrating (also when wholly inside a mesh). `f32::MAX` without obstacles.
    #[inline]
    pub(crate) fn distance(&self, pose: &Pose, shape: &dyn Shape, inner: Vector) -> f32 {
        let mut best = f32::MAX;
        if let Some(c) = &self.solids {
            best = tree_distance(c.bvh(), pose, shape, |leaf| {
                let (p, s) = &c.shapes()[leaf as usize];
                convex_distance(&p.inv_mul(pose), &**s, shape)
            });
        }
        for m in &self.meshes {
            if best <= 0.0 {
                break;
            }
            if mesh_contains(m, inner) {
                return 0.0;
            }
            let d = tree_distance(m.bvh(), pose, shape, |leaf| {
                convex_distance(pose, &m.triangle(leaf), shape)
            });
            best = best.min(d);
        }
        best.max(0.0)
    }

    /// Signed distance: positive clearance, or minus the penetration depth.
    pub(crate) fn signed_distance(&self, pose: &Pose, shape: &dyn Shape, inner: Vector) -> f32 {
        let d = self.distance(pose, shape, inner);
        if d > 0.0 {
            return d;
        }
        let mut depth = 0.0f32;
        if let Some(c) = &self.solids
            && let Ok(Some(ct)) = query::contact(pose, shape, &Pose::IDENTITY, c, 0.0)
        {
            depth = depth.min(ct.dist);
        }
        for m in &self.meshes {
            if mesh_contains(m, inner) {
                let to_surface = m.distance_to_point(&Pose::IDENTITY, inner, false).abs();
                depth = depth.min(-to_surface);
            } else if let Ok(Some(ct)) = query::contact(pose, shape, &Pose::IDENTITY, m, 0.0) {
                depth = depth.min(ct.dist);
            }
        }
        depth
    }
}

/// Distance between two convex shapes by GJK (`pos12` places `b` in `a`'s frame).
///
/// Not parry's dispatcher: its cuboid-cuboid distance (`closest_points_cuboid_cuboid`,
/// which picks closest features from the best separating axis) overestimated the
/// distance by up to 0.19 for boxes 0.015 apart in our tests, which would let the safe
/// planner step over a collision.
fn convex_distance(pos12: &Pose, a: &dyn Shape, b: &dyn Shape) -> f32 {
    match (a.as_support_map(), b.as_support_map()) {
        (Some(sa), Some(sb)) => query::details::distance_support_map_support_map(pos12, sa, sb),
        _ => query::distance(&Pose::IDENTITY, a, pos12, b).map_or(0.0, |r| r.distance),
    }
}

/// Smallest distance from `shape` at `pose` to the leaves of a tree, best first.
fn tree_distance(
    bvh: &Bvh,
    pose: &Pose,
    shape: &dyn Shape,
    leaf_distance: impl Fn(u32) -> f32,
) -> f32 {
    let aabb = shape.compute_aabb(pose);
    let (shift, margin) = (-aabb.center(), aabb.half_extents());
    bvh.find_best(
        f32::MAX,
        |node: &BvhNode, _| {
            Aabb::new(node.mins() + shift - margin, node.maxs() + shift + margin)
                .distance_to_origin()
        },
        |leaf, _| Some(leaf_distance(leaf)),
    )
    .map_or(f32::MAX, |(_, d)| d)
}

/// Whether a box (centre `t` relative to the other box's centre, axes the columns of
/// `rot`, half extents `a`) meets an axis-aligned box of half extents `b`: the 15 axes of
/// the separating-axis test with early exit (Ericson, Real-Time Collision Detection,
/// 4.4.1). Touching counts as meeting; a small epsilon on the rotation terms keeps
/// near-parallel edges conservative.
#[inline]
pub(crate) fn obb_meets_aabb(t: Vector, rot: &Mat3, a: Vector, b: Vector) -> bool {
    const EPS: f32 = 1e-6;
    // Here the AABB plays Ericson's box A and the oriented box plays B:
    // r[i][j] = component i of the oriented box's axis j.
    let c = [rot.x_axis, rot.y_axis, rot.z_axis];
    let r = |i: usize, j: usize| c[j][i];
    let mut ar = [[0.0f32; 3]; 3];
    for (i, row) in ar.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = r(i, j).abs() + EPS;
        }
    }
    let (ea, eb) = ([b.x, b.y, b.z], [a.x, a.y, a.z]);
    let t = [t.x, t.y, t.z];
    for i in 0..3 {
        let rb = eb[0] * ar[i][0] + eb[1] * ar[i][1] + eb[2] * ar[i][2];
        if t[i].abs() > ea[i] + rb {
            return false;
        }
    }
    for j in 0..3 {
        let ra = ea[0] * ar[0][j] + ea[1] * ar[1][j] + ea[2] * ar[2][j];
        let d = t[0] * r(0, j) + t[1] * r(1, j) + t[2] * r(2, j);
        if d.abs() > ra + eb[j] {
            return false;
        }
    }
    // Cross products A_i x B_j.
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let ra = ea[i1] * ar[i2][j] + ea[i2] * ar[i1][j];
            let rb = eb[j1] * ar[i][j2] + eb[j2] * ar[i][j1];
            let d = t[i2] * r(i1, j) - t[i1] * r(i2, j);
            if d.abs() > ra + rb {
                return false;
            }
        }
    }
    true
}

#[inline]
fn mesh_contains(m: &TriMesh, p: Vector) -> bool {
    let aabb = m.local_aabb();
    if p.x < aabb.mins.x
        || p.y < aabb.mins.y
        || p.z < aabb.mins.z
        || p.x > aabb.maxs.x
        || p.y > aabb.maxs.y
        || p.z > aabb.maxs.z
    {
        return false;
    }
    m.contains_point(&Pose::IDENTITY, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The fast box-box test agrees with parry's on random pairs away from touching.
    #[test]
    fn obb_test_matches_parry() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut hits = 0;
        for _ in 0..20_000 {
            let mut r = || rng.random_range(-1.0f32..1.0);
            let a = Vector::new(r().abs() + 0.05, r().abs() + 0.05, r().abs() + 0.05);
            let b = Vector::new(r().abs() + 0.05, r().abs() + 0.05, r().abs() + 0.05);
            let t = Vector::new(r() * 2.0, r() * 2.0, r() * 2.0);
            let q = Rot3::from_scaled_axis(Vector::new(r() * 3.0, r() * 3.0, r() * 3.0));
            let pose = Pose::from_parts(t, q);
            let d = query::distance(&pose, &Cuboid::new(a), &Pose::IDENTITY, &Cuboid::new(b))
                .unwrap()
                .distance;
            let fast = obb_meets_aabb(t, &Mat3::from_quat(q), a, b);
            if d > 1e-4 {
                assert!(!fast, "separated by {d} but the fast test says they meet");
            } else if d == 0.0 {
                let deep = query::contact(
                    &pose,
                    &Cuboid::new(a),
                    &Pose::IDENTITY,
                    &Cuboid::new(b),
                    0.0,
                )
                .unwrap()
                .map_or(0.0, |c| c.dist);
                if deep < -1e-4 {
                    hits += 1;
                    assert!(fast, "penetrating by {deep} but the fast test says apart");
                }
            }
        }
        assert!(hits > 1000);
    }
}
