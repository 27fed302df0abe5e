//! Analytic boundaries: fixed or kinematic solids bounded by planes, with the penalty
//! potential of method §2.2 carried over to a solid: φ_b(x) = 4 d(x) / h_b, where d is the
//! depth below the nearest bounding plane and h_b the boundary's *potential depth*
//! (`Numerics::boundary_potential_depth`, default 0.1 m). Only the boundary's potential is
//! integrated (one role), so a block face of area A pressed a distance d into a boundary
//! feels F = 4 s d A / h_b: with h_b = 0.1 m that is the stiffness of two 0.2 m blocks face
//! to face (4 s d A (1/0.2 + 1/0.2)). The potential is not capped: it keeps rising with depth,
//! so nothing can tunnel through a wall.
//!
//! Circles (the indenter, the sheet's hole) are regular polygons with `polygon_sides` sides
//! whose area equals the circle's.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A plane bounding a solid: inside is where `depth(x) = offset − normal·x ≥ 0`; `normal`
/// is the solid's outward unit normal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub offset: f64,
}

impl Plane {
    /// The plane through `point` bounding a solid whose outward normal is `normal`.
    pub fn through(point: &Point3<f64>, normal: &Vector3<f64>) -> Self {
        let n = normal.normalize();
        Plane {
            normal: n,
            offset: n.dot(&point.coords),
        }
    }
    #[inline]
    pub fn depth(&self, x: &Point3<f64>) -> f64 {
        self.offset - self.normal.dot(&x.coords)
    }

    /// Whether two planes agree to within `tol` in normal and offset (m).
    fn near(&self, other: &Plane, tol: f64) -> bool {
        (self.normal - other.normal).amax() <= tol && (self.offset - other.offset).abs() <= tol
    }
}

/// Prescribed vertical motion of the indenter (method §3): held until `start_time`, then
/// accelerated at `acceleration` down to `speed`, then moving down at constant speed until
/// its displacement reaches `max_displacement`, where it stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndenterMotion {
    /// Time at which the punch starts (s).
    pub start_time: f64,
    /// Target speed (m/s, > 0 means downward).
    pub speed: f64,
    /// Acceleration to reach it (m/s²).
    pub acceleration: f64,
    /// Displacement at which it stops (m).
    pub max_displacement: f64,
}

impl IndenterMotion {
    /// Held in place for ever.
    pub fn fixed() -> Self {
        IndenterMotion {
            start_time: f64::INFINITY,
            speed: 0.0,
            acceleration: 1.0,
            max_displacement: 0.0,
        }
    }

    /// Time after `start_time` (s) at which the displacement reaches `delta` (m), the inverse
    /// of [`Self::displacement_and_speed`] below `max_displacement`: √(2δ/a) during the
    /// acceleration, v/a + (δ − v²/2a)/v after it; infinite when the indenter does not move.
    pub fn time_to_reach(&self, delta: f64) -> f64 {
        if self.speed <= 0.0 {
            return f64::INFINITY;
        }
        let ramp = self.speed * self.speed / (2.0 * self.acceleration);
        if delta <= ramp {
            (2.0 * delta / self.acceleration).sqrt()
        } else {
            self.speed / self.acceleration + (delta - ramp) / self.speed
        }
    }

    /// Downward displacement δ(t) (m) and downward speed (m/s) at time t.
    pub fn displacement_and_speed(&self, t: f64) -> (f64, f64) {
        if !(t > self.start_time) || self.speed <= 0.0 {
            return (0.0, 0.0);
        }
        let tau = t - self.start_time;
        let t_acc = self.speed / self.acceleration;
        let (d, v) = if tau < t_acc {
            (0.5 * self.acceleration * tau * tau, self.acceleration * tau)
        } else {
            (0.5 * self.speed * t_acc + self.speed * (tau - t_acc), self.speed)
        };
        if d >= self.max_displacement {
            (self.max_displacement, 0.0)
        } else {
            (d, v)
        }
    }
}

/// A compliant loading rig (method §3): the indenter, of mass `mass`, is driven through a
/// spring of stiffness `stiffness` and a dashpot `damping` from the prescribed motion (the
/// drive, δ_d(t) of [`IndenterMotion`]) instead of following it exactly:
///
/// ```text
/// m δ̈ = F_0 + k (δ_d − δ) + c (δ̇_d − δ̇) − F_up
/// ```
///
/// with δ the indenter's own downward displacement, F_up the rubble's upward force on it and
/// F_0 the `preload`: the force the rig held it with before the drive set off, so that the
/// indenter starts in balance (the punch holds the indenter and takes the mean force,
/// `experiment::punch::RIG_PRELOAD_WINDOW_S`; otherwise the step takes the force at the
/// drive's start). Before the drive's start the indenter is held where it is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// k (N/m).
    pub stiffness: f64,
    /// The indenter's mass m (kg).
    pub mass: f64,
    /// c (N s/m).
    pub damping: f64,
    /// δ (m, downward).
    pub delta: f64,
    /// δ̇ (m/s, downward).
    pub speed: f64,
    /// F_0 (N, upward on the indenter); `None` until the drive starts.
    pub preload: Option<f64>,
}

impl Rig {
    /// A rig at rest, not yet engaged.
    pub fn new(stiffness: f64, mass: f64, damping: f64) -> Self {
        Rig {
            stiffness,
            mass,
            damping,
            delta: 0.0,
            speed: 0.0,
            preload: None,
        }
    }

    /// The rig's force on the indenter, downward (N): F_0 + k (δ_d − δ) + c (δ̇_d − δ̇), for
    /// the drive's `(δ_d, δ̇_d)`.
    pub fn force(&self, drive: (f64, f64)) -> f64 {
        self.preload.unwrap_or(0.0) + self.stiffness * (drive.0 - self.delta) + self.damping * (drive.1 - self.speed)
    }

    /// The indenter's downward acceleration δ̈ (m/s²) under the drive and the rubble's upward
    /// force `up_force` (N).
    pub fn acceleration(&self, drive: (f64, f64), up_force: f64) -> f64 {
        (self.force(drive) - up_force) / self.mass
    }

    /// The rig's angular frequency ω = √(k/m) (rad/s) and damping ratio ζ = c/(2 m ω).
    pub fn omega_zeta(&self) -> (f64, f64) {
        let omega = (self.stiffness / self.mass).sqrt();
        (omega, self.damping / (2.0 * self.mass * omega))
    }
}

/// What kind of solid a boundary is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum BoundaryKind {
    /// A half-space (pool wall, floor, or any fixed plane).
    HalfSpace { plane: Plane },
    /// The level ice sheet: the half-space y ≥ `bottom_y`, with a vertical prismatic hole
    /// around the y axis (the indenter's plug), bounded by `hole` planes (outward normals of
    /// the hole prism). Empty `hole` means no hole.
    Sheet {
        bottom_y: f64,
        hole: Vec<Plane>,
        hole_radius: f64,
    },
    /// The indenter: a vertical prism around the y axis, infinite upward, bottom face at
    /// `bottom_y0 − δ(t)`; `sides` are its side planes at rest (vertical, so they do not move).
    /// δ(t) is the prescribed `motion`, or with a `rig` the indenter's own displacement, which
    /// the rig's spring drives from that motion.
    Indenter {
        bottom_y0: f64,
        radius: f64,
        sides: Vec<Plane>,
        motion: IndenterMotion,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        rig: Option<Rig>,
    },
}

fn planes_near(a: &[Plane], b: &[Plane], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.near(q, tol))
}

impl BoundaryKind {
    /// Whether two boundaries are the same solid at rest, to within `tol` (m) in every plane
    /// offset, height and radius (and in the components of the unit normals). The indenter's
    /// motion is not geometry and is not compared.
    pub fn same_geometry(&self, other: &BoundaryKind, tol: f64) -> bool {
        use BoundaryKind::*;
        let near = |a: f64, b: f64| (a - b).abs() <= tol;
        match (self, other) {
            (HalfSpace { plane: a }, HalfSpace { plane: b }) => a.near(b, tol),
            (
                Sheet {
                    bottom_y: ya,
                    hole: ha,
                    hole_radius: ra,
                },
                Sheet {
                    bottom_y: yb,
                    hole: hb,
                    hole_radius: rb,
                },
            ) => near(*ya, *yb) && near(*ra, *rb) && planes_near(ha, hb, tol),
            (
                Indenter {
                    bottom_y0: ya,
                    radius: ra,
                    sides: sa,
                    ..
                },
                Indenter {
                    bottom_y0: yb,
                    radius: rb,
                    sides: sb,
                    ..
                },
            ) => near(*ya, *yb) && near(*ra, *rb) && planes_near(sa, sb, tol),
            _ => false,
        }
    }
}

/// One boundary of the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    pub name: String,
    pub kind: BoundaryKind,
    /// Coulomb friction against blocks (–). The scene's walls, sheet and indenter are
    /// frictionless (0) unless a scenario says otherwise.
    pub friction: f64,
}

/// Side planes of a vertical regular prism around the vertical line through (cx, cz) whose
/// cross-section area equals π r²: inradius r_in = r √(π / (N tan(π/N))).
pub fn prism_sides(cx: f64, cz: f64, radius: f64, sides: usize) -> Vec<Plane> {
    let n = sides as f64;
    let r_in = radius * (std::f64::consts::PI / (n * (std::f64::consts::PI / n).tan())).sqrt();
    (0..sides)
        .map(|g| {
            let th = 2.0 * std::f64::consts::PI * (g as f64 + 0.5) / n;
            let m = Vector3::new(th.cos(), 0.0, th.sin());
            Plane {
                normal: m,
                offset: r_in + m.x * cx + m.z * cz,
            }
        })
        .collect()
}

impl Boundary {
    /// A fixed half-space wall; `normal` points from the wall into the pool.
    pub fn wall(name: &str, point: Point3<f64>, normal_into_pool: Vector3<f64>) -> Self {
        Boundary {
            name: name.into(),
            kind: BoundaryKind::HalfSpace {
                plane: Plane::through(&point, &normal_into_pool),
            },
            friction: 0.0,
        }
    }

    /// The four walls of a square pool of side `side` centred on the y axis.
    pub fn pool_walls(side: f64) -> Vec<Self> {
        let h = side / 2.0;
        vec![
            Self::wall("wall_x_min", Point3::new(-h, 0.0, 0.0), Vector3::x()),
            Self::wall("wall_x_max", Point3::new(h, 0.0, 0.0), -Vector3::x()),
            Self::wall("wall_z_min", Point3::new(0.0, 0.0, -h), Vector3::z()),
            Self::wall("wall_z_max", Point3::new(0.0, 0.0, h), -Vector3::z()),
        ]
    }

    /// The level ice sheet with its bottom at `bottom_y` and a hole of radius `hole_radius`
    /// (0: no hole) around the y axis.
    pub fn sheet(bottom_y: f64, hole_radius: f64, sides: usize) -> Self {
        let hole = if hole_radius > 0.0 {
            prism_sides(0.0, 0.0, hole_radius, sides)
        } else {
            Vec::new()
        };
        Boundary {
            name: "sheet".into(),
            kind: BoundaryKind::Sheet {
                bottom_y,
                hole,
                hole_radius,
            },
            friction: 0.0,
        }
    }

    /// The indenter of radius `radius` around the y axis with its bottom at `bottom_y0` at rest.
    pub fn indenter(bottom_y0: f64, radius: f64, sides: usize, motion: IndenterMotion) -> Self {
        Boundary {
            name: "indenter".into(),
            kind: BoundaryKind::Indenter {
                bottom_y0,
                radius,
                sides: prism_sides(0.0, 0.0, radius, sides),
                motion,
                rig: None,
            },
            friction: 0.0,
        }
    }

    /// Whether the boundary stands still for ever (a wall, the sheet): its contact with a
    /// block depends on the block alone, not on the time.
    pub fn is_static(&self) -> bool {
        !matches!(self.kind, BoundaryKind::Indenter { .. })
    }

    /// Velocity of the boundary's material at time t (m/s).
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        match &self.kind {
            BoundaryKind::Indenter { .. } => Vector3::new(0.0, -self.indenter_displacement_and_speed(t).1, 0.0),
            _ => Vector3::zeros(),
        }
    }

    /// The indenter's own downward displacement and speed at time t (m, m/s): its prescribed
    /// motion, or the rig's state; (0, 0) for other boundaries.
    pub fn indenter_displacement_and_speed(&self, t: f64) -> (f64, f64) {
        match &self.kind {
            BoundaryKind::Indenter { rig: Some(r), .. } => (r.delta, r.speed),
            BoundaryKind::Indenter { motion, .. } => motion.displacement_and_speed(t),
            _ => (0.0, 0.0),
        }
    }

    /// The point about which the boundary's torque is reported (m).
    pub fn reference_point(&self, t: f64) -> Point3<f64> {
        match &self.kind {
            BoundaryKind::HalfSpace { plane } => Point3::from(plane.normal * plane.offset),
            BoundaryKind::Sheet { bottom_y, .. } => Point3::new(0.0, *bottom_y, 0.0),
            BoundaryKind::Indenter { .. } => Point3::new(0.0, self.indenter_bottom(t).unwrap_or(0.0), 0.0),
        }
    }

    /// Current bottom height of an indenter (m); `None` for other boundaries.
    pub fn indenter_bottom(&self, t: f64) -> Option<f64> {
        match &self.kind {
            BoundaryKind::Indenter { bottom_y0, .. } => Some(bottom_y0 - self.indenter_displacement_and_speed(t).0),
            _ => None,
        }
    }

    /// Radius of an indenter (m); `None` for other boundaries.
    pub fn indenter_radius(&self) -> Option<f64> {
        match &self.kind {
            BoundaryKind::Indenter { radius, .. } => Some(*radius),
            _ => None,
        }
    }

    /// Can a block with world bounding box [lo, hi] touch this boundary at time t?
    pub fn may_touch(&self, lo: &Point3<f64>, hi: &Point3<f64>, t: f64) -> bool {
        match &self.kind {
            BoundaryKind::HalfSpace { plane } => {
                // The corner of the box deepest inside the solid (smallest n·x).
                let n = plane.normal;
                let corner = Point3::new(
                    if n.x > 0.0 { lo.x } else { hi.x },
                    if n.y > 0.0 { lo.y } else { hi.y },
                    if n.z > 0.0 { lo.z } else { hi.z },
                );
                plane.depth(&corner) >= 0.0
            }
            BoundaryKind::Sheet { bottom_y, .. } => hi.y >= *bottom_y,
            BoundaryKind::Indenter { radius, .. } => {
                let r = radius * 1.1; // the polygon's circumradius is below 1.1 r for ≥ 8 sides
                hi.y >= self.indenter_bottom(t).unwrap() && lo.x <= r && hi.x >= -r && lo.z <= r && hi.z >= -r
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_to_reach_a_displacement_inverts_the_motion() {
        let m = IndenterMotion {
            start_time: 1.0,
            speed: 0.05,
            acceleration: 0.025,
            max_displacement: 10.0,
        };
        // 0.02 m falls in the 2 s ramp (0.05 m), 0.5 m after it.
        for delta in [0.02, 0.5] {
            let (d, _) = m.displacement_and_speed(m.start_time + m.time_to_reach(delta));
            assert!((d - delta).abs() < 1e-12, "{delta}: {d}");
        }
        let held = IndenterMotion { speed: 0.0, ..m };
        assert_eq!(held.time_to_reach(0.1), f64::INFINITY);
    }

    #[test]
    fn indenter_accelerates_then_moves_at_constant_speed() {
        let m = IndenterMotion {
            start_time: 1.0,
            speed: 0.05,
            acceleration: 0.025,
            max_displacement: 0.7,
        };
        assert_eq!(m.displacement_and_speed(0.5), (0.0, 0.0));
        // 2 s to reach 50 mm/s, covering ½ a t² = 50 mm.
        let (d, v) = m.displacement_and_speed(2.0);
        assert!((d - 0.0125).abs() < 1e-15 && (v - 0.025).abs() < 1e-15);
        let (d, v) = m.displacement_and_speed(5.0);
        assert!((d - (0.05 + 0.05 * 2.0)).abs() < 1e-15 && v == 0.05);
        assert_eq!(m.displacement_and_speed(100.0), (0.7, 0.0));
    }

    #[test]
    fn polygon_of_a_circle_has_the_circle_area() {
        let sides = prism_sides(0.0, 0.0, 2.35, 64);
        let r_in = sides[0].offset;
        let area = 64.0 * r_in * r_in * (std::f64::consts::PI / 64.0).tan();
        assert!((area - std::f64::consts::PI * 2.35 * 2.35).abs() < 1e-12 * area);
    }
}
