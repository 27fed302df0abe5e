//! The one place where keelsim's nalgebra types meet parry's glam types.
//!
//! parry 0.31 (and rapier 0.36) speak glam 0.33 (`DVec3`, `DQuat`); nalgebra's
//! `convert-glam033` feature provides the `From` impls used here. Nothing else in the
//! crate names a glam type.

use nalgebra::{Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector as GlamVector;

/// nalgebra vector → parry vector.
#[inline]
pub fn to_parry(v: &Vector3<f64>) -> GlamVector {
    (*v).into()
}

/// parry vector → nalgebra vector.
#[inline]
pub fn from_parry(v: GlamVector) -> Vector3<f64> {
    v.into()
}

/// Axis-aligned box (nalgebra corners) → parry `Aabb`.
#[inline]
pub fn aabb(mins: &Point3<f64>, maxs: &Point3<f64>) -> Aabb {
    Aabb::new(to_parry(&mins.coords), to_parry(&maxs.coords))
}

/// A convex hull: its vertices and its outward-oriented triangles (indices into the vertices).
pub type Hull = (Vec<Point3<f64>>, Vec<[u32; 3]>);

/// Convex hull of a point set through parry.
pub fn convex_hull(points: &[Point3<f64>]) -> Result<Hull, String> {
    let pts: Vec<GlamVector> = points.iter().map(|p| to_parry(&p.coords)).collect();
    let (verts, tris) =
        parry3d_f64::transformation::try_convex_hull(&pts).map_err(|e| format!("convex hull failed: {e:?}"))?;
    Ok((verts.into_iter().map(|v| Point3::from(from_parry(v))).collect(), tris))
}

/// nalgebra rotation → parry/rapier rotation.
#[inline]
pub fn to_parry_rotation(q: &nalgebra::UnitQuaternion<f64>) -> parry3d_f64::math::Rotation {
    (*q).into()
}

/// parry/rapier rotation → nalgebra rotation.
#[inline]
pub fn from_parry_rotation(q: parry3d_f64::math::Rotation) -> nalgebra::UnitQuaternion<f64> {
    q.into()
}
