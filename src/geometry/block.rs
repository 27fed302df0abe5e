//! A rigid convex block split into tetrahedra, with its exact mass properties (method §2.1).

use super::tetra::{Tetra, FACE_VERTICES};
use nalgebra::{Matrix3, Point3, SymmetricEigen, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A face triangle of an element that lies on the block's boundary. Only these are clipped
/// in the contact kernel: the internal faces cancel in pairs (method §2.3; proven by the test
/// `internal_faces_cancel_exactly` in `contact`).
#[derive(Clone, Debug)]
pub struct BoundaryTriangle {
    /// Indices into [`BlockShape::vertices`], ordered so the right-hand normal points out.
    pub vertices: [u32; 3],
    /// Outward unit normal (local frame).
    pub normal: Vector3<f64>,
    /// Element the triangle belongs to.
    pub tet: u32,
    /// Height of that element's opposite vertex above this face (m).
    pub height: f64,
}

/// How a block was described; enough to rebuild it exactly (saved states store this).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ShapeSource {
    /// A box of side lengths [lx, ly, lz] (m).
    Cuboid { size: [f64; 3] },
    /// The convex hull of these points (m).
    Hull { points: Vec<[f64; 3]> },
    /// Explicit vertices (m) and elements.
    Elements {
        vertices: Vec<[f64; 3]>,
        tets: Vec<[u32; 4]>,
    },
}

/// A rigid block: vertices, tetrahedral elements, boundary triangles and mass properties,
/// all in the *principal frame* (origin at the centroid, axes along the principal axes).
#[derive(Clone, Debug)]
pub struct BlockShape {
    pub vertices: Vec<Point3<f64>>,
    pub tets: Vec<Tetra>,
    /// Vertex indices of each element (into `vertices`).
    pub tet_vertices: Vec<[u32; 4]>,
    pub boundary: Vec<BoundaryTriangle>,
    /// `boundary[tet_boundary[e].0 .. tet_boundary[e].1]` are the boundary triangles of element e.
    pub tet_boundary: Vec<(u32, u32)>,
    /// Volume (m³).
    pub volume: f64,
    /// Density (kg/m³).
    pub density: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments of inertia about the centroid (kg m²).
    pub inertia: Vector3<f64>,
    /// Rotation from the frame the block was described in to its principal frame:
    /// a point p of the description frame sits at `principal_rotation⁻¹ (p − centroid)`
    /// in the principal frame, so a body orientation q_user becomes `q_user * principal_rotation`.
    pub principal_rotation: UnitQuaternion<f64>,
    /// Centroid in the description frame (m).
    pub description_centroid: Vector3<f64>,
    /// Largest distance from the centroid to a vertex (m).
    pub bounding_radius: f64,
    /// Local bounding box.
    pub aabb_min: Point3<f64>,
    pub aabb_max: Point3<f64>,
    /// The planes of the block's faces (outward unit normal n, offset o: inside is
    /// o − n·x ≥ 0), one per flat face. The contact kernel cuts a face of the other block
    /// to the part inside this block before it visits the elements.
    pub face_planes: Vec<(Vector3<f64>, f64)>,
    /// The description it was built from.
    pub source: ShapeSource,
}

/// Why a block could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ShapeError {
    #[error("block dimensions must be finite and > 0, got {0:?} m")]
    BadDimensions([f64; 3]),
    #[error("density must be finite and > 0, got {0} kg/m³")]
    BadDensity(f64),
    #[error("{0}")]
    Hull(String),
    #[error("the point set is flat or too small to enclose a volume")]
    Degenerate,
}

impl BlockShape {
    /// A rectangular box of side lengths `size = [lx, ly, lz]` (m), split into the 6
    /// tetrahedra that share the main diagonal from (−,−,−) to (+,+,+) (Kuhn split).
    pub fn cuboid(size: [f64; 3], density: f64) -> Result<Self, ShapeError> {
        if size.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(ShapeError::BadDimensions(size));
        }
        let h = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
        // Vertex index bits: bit 0 → +x, bit 1 → +y, bit 2 → +z.
        let vertices: Vec<Point3<f64>> = (0..8)
            .map(|i| {
                let s = |b: usize, hh: f64| if i & (1 << b) != 0 { hh } else { -hh };
                Point3::new(s(0, h[0]), s(1, h[1]), s(2, h[2]))
            })
            .collect();
        // One element per ordering of the axes: 0 → e_i → e_i + e_j → 7.
        let orders = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        let tets: Vec<[u32; 4]> = orders
            .iter()
            .map(|o| {
                let a = 1u32 << o[0];
                [0, a, a | (1 << o[1]), 7]
            })
            .collect();
        let mut b = Self::from_elements(vertices, tets, density)?;
        b.source = ShapeSource::Cuboid { size };
        Ok(b)
    }

    /// Rebuilds a block from its description.
    pub fn from_source(source: &ShapeSource, density: f64) -> Result<Self, ShapeError> {
        match source {
            ShapeSource::Cuboid { size } => Self::cuboid(*size, density),
            ShapeSource::Hull { points } => {
                Self::convex_hull(&points.iter().map(|p| Point3::from(*p)).collect::<Vec<_>>(), density)
            }
            ShapeSource::Elements { vertices, tets } => Self::from_elements(
                vertices.iter().map(|p| Point3::from(*p)).collect(),
                tets.clone(),
                density,
            ),
        }
    }

    /// A convex block from a point set: parry's convex hull, split by a fan of tetrahedra
    /// from the hull's vertex centroid (an interior point of a convex hull).
    pub fn convex_hull(points: &[Point3<f64>], density: f64) -> Result<Self, ShapeError> {
        let (mut verts, tris) = crate::adapter::convex_hull(points).map_err(ShapeError::Hull)?;
        if verts.len() < 4 || tris.len() < 4 {
            return Err(ShapeError::Degenerate);
        }
        let c = verts.iter().fold(Vector3::zeros(), |a, v| a + v.coords) / verts.len() as f64;
        let ci = verts.len() as u32;
        verts.push(Point3::from(c));
        let tets = tris.iter().map(|t| [ci, t[0], t[1], t[2]]).collect();
        let mut b = Self::from_elements(verts, tets, density)?;
        b.source = ShapeSource::Hull {
            points: points.iter().map(|p| [p.x, p.y, p.z]).collect(),
        };
        Ok(b)
    }

    /// Builds a block from vertices and elements given in any frame: computes mass
    /// properties, moves everything to the principal frame, and finds the boundary faces
    /// (faces that belong to exactly one element).
    pub fn from_elements(vertices: Vec<Point3<f64>>, tets: Vec<[u32; 4]>, density: f64) -> Result<Self, ShapeError> {
        if !(density.is_finite() && density > 0.0) {
            return Err(ShapeError::BadDensity(density));
        }
        let raw: Vec<Tetra> = tets
            .iter()
            .map(|t| Tetra::new(t.map(|i| vertices[i as usize])).ok_or(ShapeError::Degenerate))
            .collect::<Result<_, _>>()?;
        // Mass properties: exact sums over the elements (method §2.1).
        let volume: f64 = raw.iter().map(|t| t.volume).sum();
        let first: Vector3<f64> = raw.iter().map(|t| t.centroid().coords * t.volume).sum();
        let centroid = first / volume;
        let second: Matrix3<f64> = raw.iter().map(|t| t.second_moment()).sum();
        let c_centroid = second - centroid * centroid.transpose() * volume;
        let inertia_tensor = (Matrix3::identity() * c_centroid.trace() - c_centroid) * density;
        let (rotation, inertia) = principal_axes(&inertia_tensor);

        // Local (principal-frame) vertices.
        let rinv = rotation.inverse();
        let local: Vec<Point3<f64>> = vertices
            .iter()
            .map(|p| Point3::from(rinv * (p.coords - centroid)))
            .collect();
        let mut elems = Vec::with_capacity(tets.len());
        let mut tet_vertices = Vec::with_capacity(tets.len());
        for t in &tets {
            // Tetra::new may reorder to a positive orientation; keep the index order in step.
            let mut idx = *t;
            if super::tetra::signed_volume(
                &local[idx[0] as usize],
                &local[idx[1] as usize],
                &local[idx[2] as usize],
                &local[idx[3] as usize],
            ) < 0.0
            {
                idx.swap(2, 3);
            }
            elems.push(Tetra::new(idx.map(|i| local[i as usize])).ok_or(ShapeError::Degenerate)?);
            tet_vertices.push(idx);
        }

        // Boundary faces: those that occur in exactly one element.
        let mut count: HashMap<[u32; 3], u32> = HashMap::new();
        for idx in &tet_vertices {
            for f in FACE_VERTICES {
                let mut key = f.map(|k| idx[k]);
                key.sort_unstable();
                *count.entry(key).or_insert(0) += 1;
            }
        }
        let mut boundary = Vec::new();
        let mut tet_boundary = Vec::with_capacity(elems.len());
        for (e, (idx, tet)) in tet_vertices.iter().zip(&elems).enumerate() {
            let start = boundary.len() as u32;
            for (k, f) in FACE_VERTICES.iter().enumerate() {
                let tri = f.map(|j| idx[j]);
                let mut key = tri;
                key.sort_unstable();
                if count[&key] != 1 {
                    continue;
                }
                let [a, b, c] = tri.map(|i| local[i as usize]);
                let mut n = (b - a).cross(&(c - a)).normalize();
                let mut tri = tri;
                if n.dot(&(tet.vertices[k] - a)) > 0.0 {
                    tri.swap(1, 2);
                    n = -n;
                }
                boundary.push(BoundaryTriangle {
                    vertices: tri,
                    normal: n,
                    tet: e as u32,
                    height: tet.heights[k],
                });
            }
            tet_boundary.push((start, boundary.len() as u32));
        }

        let mut aabb_min = local[0];
        let mut aabb_max = local[0];
        for p in &local {
            aabb_min = aabb_min.inf(p);
            aabb_max = aabb_max.sup(p);
        }
        let bounding_radius = local.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let source = ShapeSource::Elements {
            vertices: vertices.iter().map(|p| [p.x, p.y, p.z]).collect(),
            tets: tets.clone(),
        };
        let face_planes = group_faces(&local, &boundary, bounding_radius)
            .into_iter()
            .map(|(n, o, _)| (n, o))
            .collect();
        Ok(BlockShape {
            vertices: local,
            tets: elems,
            tet_vertices,
            boundary,
            tet_boundary,
            volume,
            density,
            mass: density * volume,
            inertia,
            principal_rotation: rotation,
            description_centroid: centroid,
            bounding_radius,
            aabb_min,
            aabb_max,
            face_planes,
            source,
        })
    }

    /// Smallest height of an element's vertex above one of its boundary faces (m): it sets
    /// the steepest potential gradient a touching face meets, 4/h (method §2.3).
    pub fn min_boundary_height(&self) -> f64 {
        self.boundary.iter().map(|b| b.height).fold(f64::INFINITY, f64::min)
    }

    /// Area of the largest flat face (m²): coplanar boundary triangles are summed.
    pub fn max_face_area(&self) -> f64 {
        group_faces(&self.vertices, &self.boundary, self.bounding_radius)
            .iter()
            .map(|f| f.2)
            .fold(0.0, f64::max)
    }
}

/// Boundary triangles grouped into flat faces: (outward normal, plane offset, area).
fn group_faces(vertices: &[Point3<f64>], boundary: &[BoundaryTriangle], radius: f64) -> Vec<(Vector3<f64>, f64, f64)> {
    let mut faces: Vec<(Vector3<f64>, f64, f64)> = Vec::new();
    let tol = 1e-9 * radius.max(1e-9);
    for b in boundary {
        let [p, q, r] = b.vertices.map(|i| vertices[i as usize]);
        let area = 0.5 * (q - p).cross(&(r - p)).norm();
        let off = b.normal.dot(&p.coords);
        match faces
            .iter_mut()
            .find(|f| (f.0 - b.normal).norm() < 1e-9 && (f.1 - off).abs() < tol)
        {
            Some(f) => f.2 += area,
            None => faces.push((b.normal, off, area)),
        }
    }
    faces
}

/// Principal axes of a symmetric inertia tensor: the rotation whose columns are the axes
/// (right-handed) and the principal moments. A tensor that is already diagonal (a box in
/// its own axes) keeps the identity, so box blocks keep their description axes.
fn principal_axes(i: &Matrix3<f64>) -> (UnitQuaternion<f64>, Vector3<f64>) {
    let off = i[(0, 1)].abs() + i[(0, 2)].abs() + i[(1, 2)].abs();
    if off <= 1e-12 * i.trace().abs() {
        return (UnitQuaternion::identity(), i.diagonal());
    }
    let eig = SymmetricEigen::new(*i);
    let mut axes = eig.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let rot = nalgebra::Rotation3::from_matrix_unchecked(axes);
    (UnitQuaternion::from_rotation_matrix(&rot), eig.eigenvalues)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_mass_properties_are_exact() {
        let (lx, ly, lz, rho) = (1.1, 0.2, 0.7, 920.0);
        let b = BlockShape::cuboid([lx, ly, lz], rho).unwrap();
        let m = rho * lx * ly * lz;
        assert_eq!(b.tets.len(), 6);
        assert_eq!(b.boundary.len(), 12, "a box face is 2 triangles");
        assert!((b.mass - m).abs() < 1e-12 * m);
        let expect = Vector3::new(
            m * (ly * ly + lz * lz) / 12.0,
            m * (lx * lx + lz * lz) / 12.0,
            m * (lx * lx + ly * ly) / 12.0,
        );
        assert!((b.inertia - expect).norm() < 1e-12 * expect.norm());
        for t in &b.tets {
            assert!((t.volume - lx * ly * lz / 6.0).abs() < 1e-14);
        }
        // The boundary faces' opposite vertices sit across the box: heights are box sides.
        assert!((b.min_boundary_height() - ly).abs() < 1e-12);
        assert!((b.max_face_area() - lx * lz).abs() < 1e-12);
    }

    #[test]
    fn hull_of_box_corners_matches_the_box() {
        let pts: Vec<Point3<f64>> = (0..8)
            .map(|i| {
                Point3::new(
                    if i & 1 != 0 { 1.3 } else { 0.2 },
                    if i & 2 != 0 { 0.2 } else { 0.0 },
                    if i & 4 != 0 { 0.5 } else { -0.4 },
                )
            })
            .collect();
        let hull = BlockShape::convex_hull(&pts, 920.0).unwrap();
        let bx = BlockShape::cuboid([1.1, 0.2, 0.9], 920.0).unwrap();
        assert!((hull.mass - bx.mass).abs() < 1e-10 * bx.mass);
        let mut a = hull.inertia.as_slice().to_vec();
        let mut b = bx.inertia.as_slice().to_vec();
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-10 * y);
        }
        assert!((hull.description_centroid - Vector3::new(0.75, 0.1, 0.05)).norm() < 1e-12);
    }

    #[test]
    fn every_boundary_normal_points_out_of_the_block() {
        let pts: Vec<Point3<f64>> = [
            [0.0, 0.0, 0.0],
            [1.0, 0.1, 0.0],
            [0.3, 0.9, 0.2],
            [0.2, 0.3, 1.1],
            [0.8, 0.7, 0.9],
        ]
        .iter()
        .map(|p| Point3::new(p[0], p[1], p[2]))
        .collect();
        let b = BlockShape::convex_hull(&pts, 900.0).unwrap();
        for t in &b.boundary {
            let p = b.vertices[t.vertices[0] as usize];
            assert!(t.normal.dot(&p.coords) > 0.0, "centroid lies behind every face");
        }
    }
}
