//! The contact patch of two overlapping convex blocks, as a freeze bond takes it (method
//! §2.7): the vertices of their common volume, the plane across which that volume is
//! thinnest, and the volume's outline projected onto that plane.
//!
//! Not on the hot path: it runs once per contact when the bonds freeze.

use super::clip::Polygon;
use nalgebra::{Matrix3, Point3, Vector3};

/// A polygon of 3D positions with room for a triangle cut by 61 planes.
type Cut = Polygon<3, 64>;

/// A convex block placed in the world: its boundary triangles (world vertices) and its face
/// planes (outward unit normal n, offset o: inside is o − n·x ≥ 0), both in world coordinates.
pub struct PlacedBlock<'a> {
    pub vertices: &'a [Point3<f64>],
    pub triangles: Vec<[u32; 3]>,
    pub planes: Vec<(Vector3<f64>, f64)>,
}

/// The vertices of the common volume of two convex blocks, each grown by `gap` (m) across
/// its faces: each block's boundary triangles cut to the part within `gap` of the other
/// (inside its face planes moved out by `gap`). With no gap, the volume where they overlap;
/// empty when they are farther apart than `gap`.
pub fn overlap_vertices(a: &PlacedBlock, b: &PlacedBlock, gap: f64) -> Vec<Point3<f64>> {
    let mut out = Vec::new();
    for (from, into) in [(a, b), (b, a)] {
        for t in &from.triangles {
            let [p, q, r] = t.map(|i| from.vertices[i as usize].coords.into());
            let mut poly = Cut::triangle(p, q, r);
            for (n, o) in &into.planes {
                poly = poly.clip(|x| o + gap - (n.x * x[0] + n.y * x[1] + n.z * x[2]));
                if poly.is_empty() {
                    break;
                }
            }
            if !poly.is_empty() {
                out.extend(poly.verts[..poly.len].iter().map(|v| Point3::from(*v)));
            }
        }
    }
    out
}

/// A flat contact patch in the world: its outline in the plane's own coordinates, the point
/// those coordinates start from, and the plane's axes (e₁, e₂ in the plane, n its normal,
/// e₁ × e₂ = n).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarOutline {
    pub origin: Point3<f64>,
    pub axes: Matrix3<f64>,
    /// Counter-clockwise about n, coordinates along e₁, e₂ (m).
    pub outline: Vec<[f64; 2]>,
}

impl PlanarOutline {
    /// The normal n (third column of `axes`).
    pub fn normal(&self) -> Vector3<f64> {
        self.axes.column(2).into()
    }

    /// The world point of plane coordinates (x₁, x₂).
    pub fn point(&self, x: [f64; 2]) -> Point3<f64> {
        self.origin + self.axes.column(0) * x[0] + self.axes.column(1) * x[1]
    }
}

/// The patch of a common volume given by its vertices: the plane through their mean normal
/// to the direction in which the volume is thinnest among `normals` (the face normals of
/// both blocks: two blocks pressed together share a thin slab across the face that carries
/// the contact), n oriented along `towards`, and the convex outline of the vertices
/// projected onto it. `None` with fewer than three vertices or an outline without area.
pub fn planar_outline(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    towards: &Vector3<f64>,
) -> Option<PlanarOutline> {
    if points.len() < 3 {
        return None;
    }
    let width = |n: &Vector3<f64>| {
        let (lo, hi) = points
            .iter()
            .map(|p| n.dot(&p.coords))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
        hi - lo
    };
    let mut n = *normals.iter().min_by(|a, b| width(a).total_cmp(&width(b)))?;
    if n.dot(towards) < 0.0 {
        n = -n;
    }
    let mean = points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / points.len() as f64;
    // In-plane axes: any pair will do (the bond takes the outline's principal axes itself).
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    let projected: Vec<[f64; 2]> = points
        .iter()
        .map(|p| {
            let d = p.coords - mean;
            [d.dot(&e1), d.dot(&e2)]
        })
        .collect();
    let outline = convex_hull_2d(projected);
    (outline.len() >= 3).then(|| PlanarOutline {
        origin: Point3::from(mean),
        axes: Matrix3::from_columns(&[e1, e2, n]),
        outline,
    })
}

/// The convex hull of points in the plane, counter-clockwise, without collinear points
/// (Andrew's monotone chain).
pub fn convex_hull_2d(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|p, q| p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross =
        |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2 && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop(); // the last point of each chain starts the other
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    type Planes = Vec<(Vector3<f64>, f64)>;

    fn cube_block(centre: Vector3<f64>, half: f64) -> (Vec<Point3<f64>>, Planes) {
        let mut v = Vec::new();
        for &x in &[-half, half] {
            for &y in &[-half, half] {
                for &z in &[-half, half] {
                    v.push(Point3::from(centre + Vector3::new(x, y, z)));
                }
            }
        }
        let planes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
        ]
        .iter()
        .map(|n| (*n, half + n.dot(&centre)))
        .collect();
        (v, planes)
    }

    /// The 12 triangles of `cube_block`'s vertices (index = 4 ix + 2 iy + iz).
    const CUBE: [[u32; 3]; 12] = [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];

    fn placed(vertices: &[Point3<f64>], planes: Planes) -> PlacedBlock<'_> {
        PlacedBlock {
            vertices,
            triangles: CUBE.to_vec(),
            planes,
        }
    }

    #[test]
    fn two_cubes_pressed_face_to_face_share_the_overlap_of_their_faces() {
        // Unit cubes, B above A by 0.99 m and shifted 0.3 m along x: the common volume is a
        // 0.7 × 1 × 0.01 m slab, its patch a 0.7 × 1 m rectangle with normal +y.
        let (va, pa) = cube_block(Vector3::zeros(), 0.5);
        let (vb, pb) = cube_block(Vector3::new(0.3, 0.99, 0.0), 0.5);
        let (a, b) = (placed(&va, pa), placed(&vb, pb));
        let pts = overlap_vertices(&a, &b, 0.0);
        let normals: Vec<_> = a.planes.iter().chain(&b.planes).map(|(n, _)| *n).collect();
        let patch = planar_outline(&pts, &normals, &Vector3::y()).unwrap();
        assert!((patch.normal() - Vector3::y()).norm() < 1e-12);
        assert!((patch.origin.y - 0.495).abs() < 1e-12, "mid-plane of the slab");
        assert_eq!(patch.outline.len(), 4);
        let area = crate::contact::bond::BondPatch::of_polygon(&patch.outline, 1.0)
            .unwrap()
            .0
            .area;
        assert!((area - 0.7).abs() < 1e-12, "area {area}");
    }

    #[test]
    fn blocks_apart_have_no_common_volume_but_within_a_gap_they_share_a_patch() {
        let (va, pa) = cube_block(Vector3::zeros(), 0.5);
        let (vb, pb) = cube_block(Vector3::new(0.0, 1.01, 0.0), 0.5);
        let (a, b) = (placed(&va, pa), placed(&vb, pb));
        assert!(overlap_vertices(&a, &b, 0.0).is_empty());
        // Within a gap of 20 mm they share their whole 1 × 1 m faces, 10 mm apart.
        let pts = overlap_vertices(&a, &b, 0.02);
        let normals: Vec<_> = a.planes.iter().chain(&b.planes).map(|(n, _)| *n).collect();
        let patch = planar_outline(&pts, &normals, &Vector3::y()).unwrap();
        let area = crate::contact::bond::BondPatch::of_polygon(&patch.outline, 1.0)
            .unwrap()
            .0
            .area;
        assert!((area - 1.0).abs() < 1e-12, "area {area}");
    }

    #[test]
    fn the_hull_of_a_square_and_its_inner_points_is_the_square() {
        let pts = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.5],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.0],
            [1.0, 1.0],
        ];
        let hull = convex_hull_2d(pts);
        assert_eq!(hull, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    }
}
