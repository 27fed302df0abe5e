//! The freeze-bond law (method §2.7): a bond glues two blocks over a flat patch and acts
//! beside the contact law, as the parallel bond of Potyondy & Cundall (2004). It is a pure
//! function of the bond's geometry, its parameters and the relative displacement and rotation
//! of the two blocks at the patch since the bond formed; it keeps no state but its damage.
//!
//! In the patch frame (unit normal n from A towards B, in-plane axes t₁, t₂ along the
//! patch's principal axes, origin at its centroid), with the bond's area A_b, second moments
//! I₁, I₂ about t₁, t₂ and polar moment J = I₁ + I₂, an opening u_n, a slide u_s (in the
//! plane), a twist θ_n and bending rotations θ₁, θ₂ of B relative to A give
//!
//! ```text
//! F_n = −k_n A_b u_n,  F_s = −k_s A_b u_s,  M_n = −k_s J θ_n,  M_i = −k_n I_i θ_i
//! ```
//!
//! (the force and moment on B; A receives the opposite), the gradient of the elastic energy
//! E = ½ k_n (A_b u_n² + Σ I_i θ_i²) + ½ k_s (A_b |u_s|² + J θ_n²). The opening at patch
//! point x is u_n + θ₁ x₂ − θ₂ x₁, so the normal stress, tension positive, is linear over
//! the patch, σ(x) = −F_n/A_b − M₁ x₂/I₁ + M₂ x₁/I₂, and peaks at a vertex of the (convex)
//! patch; the peak shear stress is
//! τ = |F_s|/A_b + |M_n| r / J with r the patch's largest distance from its centroid.
//! Both criteria take the stress across the bonded interface: the bond's own and the
//! pressure p_c = N_c/A_b of the blocks' contact force N_c, which a freeze bond formed where
//! the blocks press together has across its patch (a direct shear test of a freeze bond
//! measures its strength against the whole normal stress across the bonded interface).
//! The bond fails in tension when the peak net tension σ − p_c exceeds σ_t, in shear when τ
//! exceeds τ_c = c + max(σ̄_c, 0) tan φ_b, σ̄_c = p_c + F_n/A_b the mean compression. The
//! contact's force itself is the contact law's; p_c only enters the criteria.
//!
//! Brittle by default: the bond is gone once a criterion is met. With a fracture energy G_f
//! it softens linearly: once the load ratio s (the larger of σ/σ_t and τ/τ_c at the elastic
//! state) passes 1, the transmitted stress falls linearly to zero at s_c = 2 G_f k / σ_f²
//! (σ_f, k: the strength and stiffness of the mode that governs), so that the work of a
//! uniform opening or slide to failure is G_f A_b. The damage D is the share of the elastic
//! force not transmitted; it only grows, and unloading follows the secant (1 − D).

use nalgebra::Vector3;

/// The bond law's parameters (the scenario's `[bonds]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondLaw {
    /// k_n: normal stiffness per unit area (N/m³).
    pub normal_stiffness: f64,
    /// k_s: shear stiffness per unit area (N/m³).
    pub shear_stiffness: f64,
    /// σ_t: tensile strength (Pa).
    pub tensile_strength: f64,
    /// c: cohesion of the Mohr–Coulomb shear strength (Pa).
    pub cohesion: f64,
    /// φ_b: friction angle of the shear strength (rad).
    pub friction_angle: f64,
    /// G_f: fracture energy of linear softening (J/m²); `None`: brittle.
    pub softening_energy: Option<f64>,
}

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FailureMode {
    /// Its peak normal stress reached the tensile strength.
    Tension,
    /// Its peak shear stress reached the Mohr–Coulomb strength.
    Shear,
}

/// The bonded patch: its area, principal second moments and extent, and its vertices in the
/// patch's principal frame (m), from which the peak normal stress is taken.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondPatch {
    /// A_b (m²).
    pub area: f64,
    /// I₁, I₂ about the in-plane principal axes through the centroid (m⁴).
    pub second_moments: [f64; 2],
    /// r: the largest distance of a vertex from the centroid (m).
    pub radius: f64,
    /// The patch's vertices (x₁, x₂) in its principal frame (m).
    pub vertices: Vec<[f64; 2]>,
}

impl BondPatch {
    /// The patch of a convex polygon given by its vertices in any in-plane frame, scaled about
    /// its centroid by √`area_ratio` (so that its area is `area_ratio` times the polygon's),
    /// returned with its centroid in that frame and the rotation angle of its principal
    /// axes against that frame (rad). `None` for a polygon without area.
    pub fn of_polygon(vertices: &[[f64; 2]], area_ratio: f64) -> Option<(BondPatch, [f64; 2], f64)> {
        let n = vertices.len();
        if n < 3 || !(area_ratio > 0.0) {
            return None;
        }
        // Area, centroid and second moments by the shoelace sums over the edges.
        let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (p, q) = (vertices[i], vertices[(i + 1) % n]);
            let w = p[0] * q[1] - q[0] * p[1];
            a2 += w;
            cx += (p[0] + q[0]) * w;
            cy += (p[1] + q[1]) * w;
        }
        if !(a2.abs() > 0.0) {
            return None;
        }
        let (cx, cy) = (cx / (3.0 * a2), cy / (3.0 * a2));
        let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (p, q) = (vertices[i], vertices[(i + 1) % n]);
            let (x0, y0, x1, y1) = (p[0] - cx, p[1] - cy, q[0] - cx, q[1] - cy);
            let w = x0 * y1 - x1 * y0;
            ixx += (y0 * y0 + y0 * y1 + y1 * y1) * w; // ∫ y²
            iyy += (x0 * x0 + x0 * x1 + x1 * x1) * w; // ∫ x²
            ixy += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * w; // ∫ x y
        }
        let sign = a2.signum();
        let (ixx, iyy, ixy) = (sign * ixx / 12.0, sign * iyy / 12.0, sign * ixy / 24.0);
        // Principal axes: the rotation that makes ∫ x y vanish.
        let angle = 0.5 * (2.0 * ixy).atan2(iyy - ixx);
        let (s, c) = angle.sin_cos();
        let scale = area_ratio.sqrt();
        let local: Vec<[f64; 2]> = vertices
            .iter()
            .map(|p| {
                let (x, y) = (p[0] - cx, p[1] - cy);
                [scale * (c * x + s * y), scale * (-s * x + c * y)]
            })
            .collect();
        // ∫ x₂² and ∫ x₁² in the principal frame, scaled by area_ratio² (lengths by √ratio).
        let r2 = area_ratio * area_ratio;
        let i1 = r2 * (ixx * c * c + iyy * s * s - 2.0 * ixy * s * c); // about t₁: ∫ x₂²
        let i2 = r2 * (ixx * s * s + iyy * c * c + 2.0 * ixy * s * c); // about t₂: ∫ x₁²
        let radius = local.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
        Some((
            BondPatch {
                area: area_ratio * 0.5 * a2.abs(),
                second_moments: [i1, i2],
                radius,
                vertices: local,
            },
            [cx, cy],
            angle,
        ))
    }

    /// J = I₁ + I₂ (m⁴).
    pub fn polar_moment(&self) -> f64 {
        self.second_moments[0] + self.second_moments[1]
    }
}

/// Relative motion of B against A at the patch since the bond formed, in the patch frame:
/// displacement `[u_n, u_s1, u_s2]` (m) and rotation `[θ_n, θ_1, θ_2]` (rad); and the
/// contact's pressure across the patch, p_c = N_c/A_b (Pa, compression positive, ≥ 0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondMotion {
    pub displacement: Vector3<f64>,
    pub rotation: Vector3<f64>,
    pub contact_pressure: f64,
}

/// What the bond transmits: the force `[F_n, F_s1, F_s2]` (N) and moment `[M_n, M_1, M_2]`
/// (N m) on B in the patch frame, the peak stresses of its elastic state, and its damage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondResponse {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
    /// Peak net normal stress across the interface, tension positive (the bond's less the
    /// contact pressure, Pa), and peak shear stress (Pa), of the undamaged bond at this motion.
    pub peak_normal: f64,
    pub peak_shear: f64,
    /// The shear strength τ_c at this motion (Pa).
    pub shear_strength: f64,
    /// Damage after this motion, in [0, 1].
    pub damage: f64,
    /// The mode that broke the bond, if it broke.
    pub broken: Option<FailureMode>,
}

impl BondLaw {
    /// The elastic energy of the undamaged bond at `m` (J).
    pub fn elastic_energy(&self, patch: &BondPatch, m: &BondMotion) -> f64 {
        let (u, th) = (&m.displacement, &m.rotation);
        let [i1, i2] = patch.second_moments;
        0.5 * self.normal_stiffness * (patch.area * u.x * u.x + i1 * th.y * th.y + i2 * th.z * th.z)
            + 0.5 * self.shear_stiffness * (patch.area * (u.y * u.y + u.z * u.z) + patch.polar_moment() * th.x * th.x)
    }

    /// The bond's response to motion `m`, given the damage `damage` it had before.
    pub fn respond(&self, patch: &BondPatch, m: &BondMotion, damage: f64) -> BondResponse {
        let (u, th) = (&m.displacement, &m.rotation);
        let (a, [i1, i2], j) = (patch.area, patch.second_moments, patch.polar_moment());
        let (kn, ks) = (self.normal_stiffness, self.shear_stiffness);
        let force = Vector3::new(-kn * a * u.x, -ks * a * u.y, -ks * a * u.z);
        let moment = Vector3::new(-ks * j * th.x, -kn * i1 * th.y, -kn * i2 * th.z);
        // Normal stress on B's side, tension positive: an opening u_n > 0 pulls (F_n < 0).
        let mean_tension = -force.x / a;
        let peak_normal = patch
            .vertices
            .iter()
            .map(|p| mean_tension + bending_stress(&moment, [i1, i2], p))
            .fold(f64::NEG_INFINITY, f64::max)
            - m.contact_pressure;
        let peak_shear = force.yz().norm() / a + moment.x.abs() * patch.radius / j;
        let compression = (m.contact_pressure - mean_tension).max(0.0);
        let shear_strength = self.cohesion + compression * self.friction_angle.tan();
        let tension_ratio = load_ratio(peak_normal, self.tensile_strength);
        let shear_ratio = load_ratio(peak_shear, shear_strength);
        let (ratio, mode, strength, stiffness) = if tension_ratio >= shear_ratio {
            (tension_ratio, FailureMode::Tension, self.tensile_strength, kn)
        } else {
            (shear_ratio, FailureMode::Shear, shear_strength, ks)
        };
        let (damage, broken) = match self.softening_energy {
            None => (damage, (ratio >= 1.0).then_some(mode)),
            Some(gf) => {
                let s_c = (2.0 * gf * stiffness / (strength * strength)).max(1.0);
                let d = if ratio <= 1.0 {
                    0.0
                } else if ratio >= s_c {
                    1.0
                } else {
                    1.0 - (s_c - ratio) / ((s_c - 1.0) * ratio)
                };
                let d = d.max(damage);
                (d, (d >= 1.0).then_some(mode))
            }
        };
        let keep = if broken.is_some() { 0.0 } else { 1.0 - damage };
        BondResponse {
            force: force * keep,
            moment: moment * keep,
            peak_normal,
            peak_shear,
            shear_strength,
            damage: if broken.is_some() { 1.0 } else { damage },
            broken,
        }
    }
}

/// The normal stress (tension positive) that the bending moments `m` (components 1 and 2,
/// about t₁ and t₂, on B) carry at patch point `p`: k_n (θ₁ x₂ − θ₂ x₁) with M_i = −k_n I_i θ_i,
/// that is −M₁ x₂/I₁ + M₂ x₁/I₂.
/// How far `stress` has gone towards `strength`: 0 for no load, +∞ for any load on a
/// strength of zero (a bond of zero strength breaks at once).
#[inline]
fn load_ratio(stress: f64, strength: f64) -> f64 {
    if stress <= 0.0 {
        0.0
    } else if strength > 0.0 {
        stress / strength
    } else {
        f64::INFINITY
    }
}

#[inline]
fn bending_stress(m: &Vector3<f64>, i: [f64; 2], p: &[f64; 2]) -> f64 {
    -m.y * p[1] / i[0] + m.z * p[0] / i[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 0.3 × 0.2 m rectangle.
    fn rectangle() -> BondPatch {
        BondPatch::of_polygon(&[[0.0, 0.0], [0.3, 0.0], [0.3, 0.2], [0.0, 0.2]], 1.0)
            .unwrap()
            .0
    }

    fn law(softening: Option<f64>) -> BondLaw {
        BondLaw {
            normal_stiffness: 1e9,
            shear_stiffness: 4e8,
            tensile_strength: 20e3,
            cohesion: 10e3,
            friction_angle: 25f64.to_radians(),
            softening_energy: softening,
        }
    }

    fn opening(u: f64) -> BondMotion {
        BondMotion {
            displacement: Vector3::new(u, 0.0, 0.0),
            ..BondMotion::default()
        }
    }

    #[test]
    fn a_rectangle_has_the_textbook_area_and_second_moments() {
        let p = rectangle();
        assert!((p.area - 0.06).abs() < 1e-15);
        // b h³/12 about the long axis (t₁ along the 0.3 m side), h b³/12 about the other.
        let [i1, i2] = p.second_moments;
        let (lo, hi) = (0.3 * 0.2f64.powi(3) / 12.0, 0.2 * 0.3f64.powi(3) / 12.0);
        assert!((i1.min(i2) - lo).abs() < 1e-15 && (i1.max(i2) - hi).abs() < 1e-15);
        assert!((p.radius - 0.5 * 0.3f64.hypot(0.2)).abs() < 1e-15);
        // A third of the area: moments scale with its square.
        let third = BondPatch::of_polygon(&[[0.0, 0.0], [0.3, 0.0], [0.3, 0.2], [0.0, 0.2]], 1.0 / 3.0)
            .unwrap()
            .0;
        assert!((third.area - 0.02).abs() < 1e-15);
        assert!((third.polar_moment() - p.polar_moment() / 9.0).abs() < 1e-15);
    }

    #[test]
    fn a_tilted_patch_has_the_principal_moments_of_the_upright_one() {
        let (s, c) = 0.4f64.sin_cos();
        let tilted: Vec<[f64; 2]> = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.2], [0.0, 0.2]]
            .iter()
            .map(|p| [c * p[0] - s * p[1] + 1.0, s * p[0] + c * p[1] - 2.0])
            .collect();
        let (p, centroid, angle) = BondPatch::of_polygon(&tilted, 1.0).unwrap();
        let upright = rectangle();
        for k in 0..2 {
            assert!((p.second_moments[k] - upright.second_moments[k]).abs() < 1e-15, "{k}");
        }
        assert!((angle - 0.4).abs() < 1e-12, "principal axes at {angle} rad");
        let (cx, cy) = (c * 0.15 - s * 0.1 + 1.0, s * 0.15 + c * 0.1 - 2.0);
        assert!((centroid[0] - cx).abs() < 1e-12 && (centroid[1] - cy).abs() < 1e-12);
    }

    #[test]
    fn a_bond_of_zero_strength_breaks_under_any_load_and_not_without_one() {
        let l = BondLaw {
            tensile_strength: 0.0,
            cohesion: 0.0,
            ..law(None)
        };
        let p = rectangle();
        assert!(l.respond(&p, &BondMotion::default(), 0.0).broken.is_none());
        assert_eq!(l.respond(&p, &opening(1e-12), 0.0).broken, Some(FailureMode::Tension));
        let slide = BondMotion {
            displacement: Vector3::new(0.0, 1e-12, 0.0),
            ..BondMotion::default()
        };
        assert_eq!(l.respond(&p, &slide, 0.0).broken, Some(FailureMode::Shear));
    }

    #[test]
    fn pulled_apart_it_follows_the_normal_stiffness_and_lets_go_at_the_tensile_strength() {
        let (l, p) = (law(None), rectangle());
        let u0 = l.tensile_strength / l.normal_stiffness; // the opening at σ = σ_t
        let r = l.respond(&p, &opening(0.5 * u0), 0.0);
        assert!((r.force.x + l.normal_stiffness * p.area * 0.5 * u0).abs() < 1e-9);
        assert!(r.broken.is_none());
        let r = l.respond(&p, &opening(0.999 * u0), 0.0);
        assert!(r.broken.is_none() && (-r.force.x - 0.999 * l.tensile_strength * p.area).abs() < 1e-6);
        let r = l.respond(&p, &opening(1.001 * u0), 0.0);
        assert_eq!(r.broken, Some(FailureMode::Tension));
        assert_eq!(r.force, Vector3::zeros());
        // Pressed by its contact, it holds until the tension has overcome that pressure too.
        let pressed = |u: f64| BondMotion {
            contact_pressure: 10e3,
            ..opening(u)
        };
        let u1 = (l.tensile_strength + 10e3) / l.normal_stiffness;
        assert!(l.respond(&p, &pressed(0.999 * u1), 0.0).broken.is_none());
        assert_eq!(
            l.respond(&p, &pressed(1.001 * u1), 0.0).broken,
            Some(FailureMode::Tension)
        );
    }

    #[test]
    fn sheared_it_lets_go_at_the_mohr_coulomb_strength_which_rises_with_compression() {
        let (l, p) = (law(None), rectangle());
        let slide = |us: f64, un: f64| BondMotion {
            displacement: Vector3::new(un, us, 0.0),
            ..BondMotion::default()
        };
        // Without compression: τ_c = c.
        let u_c = l.cohesion / l.shear_stiffness;
        assert!(l.respond(&p, &slide(0.999 * u_c, 0.0), 0.0).broken.is_none());
        assert_eq!(
            l.respond(&p, &slide(1.001 * u_c, 0.0), 0.0).broken,
            Some(FailureMode::Shear)
        );
        // Pressed by σ_n = 30 kPa: τ_c = c + σ_n tan φ_b.
        let un = -30e3 / l.normal_stiffness;
        let tau_c = l.cohesion + 30e3 * l.friction_angle.tan();
        let r = l.respond(&p, &slide(0.999 * tau_c / l.shear_stiffness, un), 0.0);
        assert!((r.shear_strength - tau_c).abs() < 1e-6 && r.broken.is_none());
        let r = l.respond(&p, &slide(1.001 * tau_c / l.shear_stiffness, un), 0.0);
        assert_eq!(r.broken, Some(FailureMode::Shear));
        // The same compression from the contact across the patch instead of the bond.
        let pressed = |us: f64| BondMotion {
            contact_pressure: 30e3,
            ..slide(us, 0.0)
        };
        let r = l.respond(&p, &pressed(0.999 * tau_c / l.shear_stiffness), 0.0);
        assert!((r.shear_strength - tau_c).abs() < 1e-6 && r.broken.is_none());
        assert_eq!(
            l.respond(&p, &pressed(1.001 * tau_c / l.shear_stiffness), 0.0).broken,
            Some(FailureMode::Shear)
        );
    }

    #[test]
    fn bent_it_lets_go_when_the_edge_stress_reaches_the_tensile_strength() {
        let (l, p) = (law(None), rectangle());
        // Bending about t₁: σ at the edge = M c / I₁ with c the half depth across t₁.
        let half = p.vertices.iter().map(|v| v[1].abs()).fold(0.0, f64::max);
        let theta = l.tensile_strength / (l.normal_stiffness * half);
        let bend = |t: f64| BondMotion {
            rotation: Vector3::new(0.0, t, 0.0),
            ..BondMotion::default()
        };
        let r = l.respond(&p, &bend(0.999 * theta), 0.0);
        assert!(r.broken.is_none());
        let m = r.moment.y.abs();
        assert!((m * half / p.second_moments[0] - 0.999 * l.tensile_strength).abs() < 1e-6);
        assert_eq!(
            l.respond(&p, &bend(1.001 * theta), 0.0).broken,
            Some(FailureMode::Tension)
        );
        // For a rectangle of depth h across t₁ the failing moment is σ_t A h / 6.
        assert!((m / 0.999 - l.tensile_strength * p.area * (2.0 * half) / 6.0).abs() < 1e-6);
    }

    #[test]
    fn the_force_is_the_gradient_of_the_elastic_energy() {
        let (l, p) = (law(None), rectangle());
        let m = BondMotion {
            displacement: Vector3::new(3e-6, -2e-6, 1e-6),
            rotation: Vector3::new(1e-5, -2e-5, 3e-5),
            contact_pressure: 0.0,
        };
        let r = l.respond(&p, &m, 0.0);
        let h = 1e-9;
        for k in 0..3 {
            let mut plus = m;
            plus.displacement[k] += h;
            let mut minus = m;
            minus.displacement[k] -= h;
            let g = (l.elastic_energy(&p, &plus) - l.elastic_energy(&p, &minus)) / (2.0 * h);
            assert!((g + r.force[k]).abs() < 1e-6 * r.force.norm(), "force {k}");
            let (mut plus, mut minus) = (m, m);
            plus.rotation[k] += h;
            minus.rotation[k] -= h;
            let g = (l.elastic_energy(&p, &plus) - l.elastic_energy(&p, &minus)) / (2.0 * h);
            assert!((g + r.moment[k]).abs() < 1e-6 * r.moment.norm(), "moment {k}");
        }
    }

    #[test]
    fn with_softening_the_work_to_break_it_is_the_fracture_energy_times_its_area() {
        let gf = 5.0; // J/m²: s_c = 2 G_f k_n / σ_t² = 25
        let (l, p) = (law(Some(gf)), rectangle());
        // Open it in small steps; the work is ∫ F du by the trapezoid rule, exact for the
        // piecewise-linear law up to the step that holds the peak.
        let (u_end, steps) = (2.0 * gf / l.tensile_strength * 1.01, 200_000);
        let (mut work, mut damage, mut f_prev, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
        for i in 1..=steps {
            let u = u_end * i as f64 / steps as f64;
            let r = l.respond(&p, &opening(u), damage);
            damage = r.damage;
            let f = -r.force.x;
            work += 0.5 * (f + f_prev) * u_end / steps as f64;
            peak = peak.max(f);
            f_prev = f;
        }
        assert_eq!(damage, 1.0, "broken by δ_c = 2 G_f / σ_t");
        assert!((work / (gf * p.area) - 1.0).abs() < 1e-3, "work {work} J");
        assert!((peak / (l.tensile_strength * p.area) - 1.0).abs() < 1e-3);
        // Damage never heals: back at a small opening the bond carries (1 − D) of the elastic force.
        let half_way = l.respond(&p, &opening(0.6 * u_end), 0.0);
        let back = l.respond(&p, &opening(0.01 * u_end), half_way.damage);
        let elastic = l.normal_stiffness * p.area * 0.01 * u_end;
        assert!(half_way.damage > 0.9 && back.damage == half_way.damage);
        assert!((-back.force.x - (1.0 - half_way.damage) * elastic).abs() < 1e-9 * elastic);
    }
}
