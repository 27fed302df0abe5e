//! Freeze bonds in the world (method §2.7): the analytic two-block cases (pulled, sheared,
//! bent, softened), energy of an undamped bonded pair, a bonded cantilever against the beam
//! sum, bitwise determinism and resume of a bonded scene, a bonded punch's records, and the
//! strong limit: a raft bonded at a strength nothing reaches goes down as one body.
//!
//! The two-block cases drive the blocks quasi-statically (poses set, forces re-evaluated)
//! and take the bond's share of the force as the difference from the same world without
//! bonds, so the penalty contact of the overlap they were frozen at drops out exactly. Where
//! the contact still presses, its pressure across the patch, p_c = N_c/A_b (taken from the
//! unbonded world), enters the expected strength as the law says (method §2.7).

mod common;

use common::at_rest;
use keelsim::contact::bond::{BondLaw, FailureMode};
use keelsim::contact::bond_set::{Bond, BondEnd, BondSet, BondState, Freezing, Pose};
use keelsim::dynamics::{Numerics, Physics};
use keelsim::geometry::BlockShape;
use keelsim::world::{BlockInit, World};
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// The overlap the pair is frozen at (m): light, so that the contact is open once the bond
/// has opened by a twentieth of its failure opening.
const OVERLAP_M: f64 = 1e-7;
const AREA_RATIO: f64 = 1.0 / 3.0;

fn law(softening: Option<f64>) -> BondLaw {
    BondLaw {
        normal_stiffness: 1e10,
        shear_stiffness: 4e9,
        tensile_strength: 20e3,
        cohesion: 10e3,
        friction_angle: 25f64.to_radians(),
        softening_energy: softening,
    }
}

fn weightless() -> Physics {
    Physics {
        gravity: 0.0,
        ..Physics::default()
    }
}

/// Two 1 × 0.2 × 1 m boxes, B on A overlapping by `OVERLAP_M` and shifted 0.3 m along x:
/// their common patch is 0.7 × 1 m, centred at x = 0.15 on the overlap's mid-plane.
fn pair(bonded: Option<BondLaw>) -> World {
    let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
    let mut w = World::new(
        vec![shape],
        &[
            at_rest(0, Vector3::zeros()),
            at_rest(0, Vector3::new(0.3, 0.2 - OVERLAP_M, 0.0)),
        ],
        vec![],
        weightless(),
        Numerics::default(),
    )
    .unwrap();
    if let Some(law) = bonded {
        let counts = w
            .freeze_bonds(&Freezing {
                law,
                area_ratio: AREA_RATIO,
                gap: 0.0,
                fraction: 1.0,
                seed: 1,
                to_sheet: false,
            })
            .unwrap();
        assert_eq!(counts.intact, 1, "one bond for one contact");
    }
    w
}

const PATCH_AREA_M2: f64 = 0.7 * AREA_RATIO;
const PATCH_CENTRE: [f64; 3] = [0.15, 0.1 - OVERLAP_M / 2.0, 0.0];

/// Places block B at `position` with `orientation` in both worlds and returns the bond's
/// force on B and torque on B about its centroid (bonded minus unbonded).
fn bond_share(
    bonded: &mut World,
    plain: &mut World,
    position: Vector3<f64>,
    orientation: UnitQuaternion<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    for w in [&mut *bonded, &mut *plain] {
        w.bodies.position[1] = position;
        w.bodies.orientation[1] = orientation;
        w.bodies.rotation[1] = orientation.to_rotation_matrix().into_inner();
        w.refresh();
    }
    (
        bonded.bodies.contact_force[1] - plain.bodies.contact_force[1],
        bonded.bodies.contact_torque[1] - plain.bodies.contact_torque[1],
    )
}

/// The contact's pressure across the patch in the unbonded world as last evaluated (Pa).
fn contact_pressure(plain: &World) -> f64 {
    (-plain.bodies.contact_force[0].y).max(0.0) / PATCH_AREA_M2
}

fn state(w: &World) -> BondState {
    w.bonds.as_ref().unwrap().bonds[0].state
}

fn b_start() -> Vector3<f64> {
    Vector3::new(0.3, 0.2 - OVERLAP_M, 0.0)
}

#[test]
fn freezing_bonds_the_contact_over_its_share_of_the_common_patch() {
    let w = pair(Some(law(None)));
    let bond = &w.bonds.as_ref().unwrap().bonds[0];
    assert_eq!((bond.a, bond.b), (0, BondEnd::Block(1)));
    assert!(
        (bond.patch.area - PATCH_AREA_M2).abs() < 1e-12,
        "A_b = {}",
        bond.patch.area
    );
    let centre = Vector3::from(bond.anchor_a);
    assert!((centre - Vector3::from(PATCH_CENTRE)).norm() < 1e-12, "anchor {centre}");
    // At the poses it formed at, it transmits nothing.
    let (m, _, frame) = bond.motion(
        &Pose::WORLD,
        &Pose {
            position: b_start(),
            orientation: UnitQuaternion::identity(),
        },
    );
    assert!(m.displacement.norm() < 1e-15 && m.rotation.norm() < 1e-15);
    assert!(
        (frame * Vector3::x() - Vector3::y()).norm() < 1e-12,
        "normal from A to B"
    );
    // Without contacts there is nothing to bond; with a fraction of 0, nothing bonds.
    let mut none = pair(None);
    let counts = none
        .freeze_bonds(&Freezing {
            law: law(None),
            area_ratio: AREA_RATIO,
            gap: 0.0,
            fraction: 0.0,
            seed: 1,
            to_sheet: false,
        })
        .unwrap();
    assert_eq!(counts.intact, 0);
}

#[test]
fn pulled_apart_a_bonded_pair_follows_the_normal_stiffness_and_lets_go_at_the_tensile_strength() {
    let l = law(None);
    let (mut bonded, mut plain) = (pair(Some(l)), pair(None));
    let u_t = l.tensile_strength / l.normal_stiffness;
    for frac in [0.25, 0.5, 0.999] {
        let u = frac * u_t;
        let (f, _) = bond_share(
            &mut bonded,
            &mut plain,
            b_start() + Vector3::y() * u,
            UnitQuaternion::identity(),
        );
        let expected = -l.normal_stiffness * PATCH_AREA_M2 * u;
        assert!(
            (f.y - expected).abs() < 1e-6 * expected.abs(),
            "u = {u:e}: F = {f}, expected {expected}"
        );
        assert!(f.xz().norm() < 1e-6 * expected.abs());
        assert!(matches!(state(&bonded), BondState::Intact { .. }));
    }
    let (f, _) = bond_share(
        &mut bonded,
        &mut plain,
        b_start() + Vector3::y() * 1.001 * u_t,
        UnitQuaternion::identity(),
    );
    assert_eq!(f, Vector3::zeros(), "the bond let go at σ_t A_b");
    assert!(matches!(
        state(&bonded),
        BondState::Broken {
            mode: FailureMode::Tension,
            ..
        }
    ));
    // Gone for good: back at its formation pose it carries nothing.
    let (f, _) = bond_share(&mut bonded, &mut plain, b_start(), UnitQuaternion::identity());
    assert_eq!(f, Vector3::zeros());
}

#[test]
fn sheared_a_bonded_pair_lets_go_at_a_strength_that_rises_with_compression() {
    let l = law(None);
    for sigma in [0.0, 30e3] {
        let (mut bonded, mut plain) = (pair(Some(l)), pair(None));
        let u_n = -sigma / l.normal_stiffness;
        let at = |s: f64| b_start() + Vector3::new(s, u_n, 0.0);
        // τ_c = c + (σ_n + p_c) tan φ_b, p_c the contact's pressure at that opening.
        bond_share(&mut bonded, &mut plain, at(0.0), UnitQuaternion::identity());
        let p_c = contact_pressure(&plain);
        let tau_c = l.cohesion + (sigma + p_c) * l.friction_angle.tan();
        let s_c = tau_c / l.shear_stiffness;
        let (f, _) = bond_share(&mut bonded, &mut plain, at(0.5 * s_c), UnitQuaternion::identity());
        let expected = -l.shear_stiffness * PATCH_AREA_M2 * 0.5 * s_c;
        assert!(
            (f.x - expected).abs() < 1e-6 * expected.abs(),
            "σ_n = {sigma}: F_s = {}, expected {expected}",
            f.x
        );
        if sigma > 0.0 {
            let f_n = l.normal_stiffness * PATCH_AREA_M2 * -u_n;
            assert!((f.y - f_n).abs() < 1e-6 * f_n, "pressed: F_n = {}", f.y);
        }
        bond_share(&mut bonded, &mut plain, at(0.999 * s_c), UnitQuaternion::identity());
        assert!(matches!(state(&bonded), BondState::Intact { .. }), "σ_n = {sigma}");
        bond_share(&mut bonded, &mut plain, at(1.001 * s_c), UnitQuaternion::identity());
        assert!(
            matches!(
                state(&bonded),
                BondState::Broken {
                    mode: FailureMode::Shear,
                    ..
                }
            ),
            "σ_n = {sigma}: τ_c = c + σ_n tan φ_b"
        );
    }
}

#[test]
fn bent_a_bonded_pair_lets_go_when_the_edge_stress_reaches_the_tensile_strength() {
    let l = law(None);
    let (mut bonded, mut plain) = (pair(Some(l)), pair(None));
    // Rotation about z through the patch centre; the patch (scaled by √ratio about its
    // centre) spans ±0.35 √ratio in x, so its edge opens by θ × 0.35 √ratio.
    let half = 0.35 * AREA_RATIO.sqrt();
    let i_z = AREA_RATIO * AREA_RATIO * 1.0 * 0.7f64.powi(3) / 12.0;
    let centre = Vector3::from(PATCH_CENTRE);
    let turned = |theta: f64| {
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta);
        (centre + q * (b_start() - centre), q)
    };
    // The edge fails when k_n θ × half − p_c reaches σ_t; p_c (the turned block's edge digs
    // into A on the other side) taken at the first estimate of θ_f.
    let theta_0 = l.tensile_strength / (l.normal_stiffness * half);
    let (p, q) = turned(theta_0);
    bond_share(&mut pair(None), &mut plain, p, q);
    let theta_f = (l.tensile_strength + contact_pressure(&plain)) / (l.normal_stiffness * half);
    let (p, q) = turned(theta_f);
    bond_share(&mut pair(None), &mut plain, p, q);
    let theta_f = (l.tensile_strength + contact_pressure(&plain)) / (l.normal_stiffness * half);
    let (p, q) = turned(0.5 * theta_f);
    let (f, torque) = bond_share(&mut bonded, &mut plain, p, q);
    let moment = -l.normal_stiffness * i_z * 0.5 * theta_f;
    // The torque about B's centroid is the bond's moment plus its force's (small) lever.
    let lever = (centre - p).cross(&f);
    assert!(
        (torque.z - lever.z - moment).abs() < 1e-6 * moment.abs(),
        "M = {}, expected {moment}",
        torque.z - lever.z
    );
    let (p, q) = turned(0.999 * theta_f);
    bond_share(&mut bonded, &mut plain, p, q);
    assert!(matches!(state(&bonded), BondState::Intact { .. }));
    let (p, q) = turned(1.001 * theta_f);
    bond_share(&mut bonded, &mut plain, p, q);
    assert!(matches!(
        state(&bonded),
        BondState::Broken {
            mode: FailureMode::Tension,
            ..
        }
    ));
}

#[test]
fn with_softening_the_work_to_pull_a_bonded_pair_apart_is_the_fracture_energy_times_the_bonded_area() {
    let gf = 5.0;
    let l = law(Some(gf));
    let (mut bonded, mut plain) = (pair(Some(l)), pair(None));
    // Opened past δ_c = 2 G_f / σ_t; work = ∫ F du by the trapezoid rule.
    let (u_end, steps) = (1.01 * 2.0 * gf / l.tensile_strength, 20_000);
    let (mut work, mut f_prev) = (0.0, 0.0);
    for i in 1..=steps {
        let u = u_end * i as f64 / steps as f64;
        let (f, _) = bond_share(
            &mut bonded,
            &mut plain,
            b_start() + Vector3::y() * u,
            UnitQuaternion::identity(),
        );
        work += 0.5 * (-f.y + f_prev) * u_end / steps as f64;
        f_prev = -f.y;
    }
    assert!(!bonded.bonds.as_ref().unwrap().bonds[0].is_intact());
    let expected = gf * PATCH_AREA_M2;
    // The trapezoid rule misses at most a step's share at the peak: 1/steps of the area
    // under the elastic branch, which here is σ_t/(k_n) ≪ δ_c, so 1e-3 is generous.
    assert!(
        (work - expected).abs() < 1e-3 * expected,
        "work {work} J, G_f A_b = {expected} J"
    );
}

/// Two boxes 10 mm apart (no contact) joined by a bond across the gap, as `Bond::new`
/// forms one; B starts moving and spinning, no damping anywhere.
fn oscillating_pair(dt: f64) -> World {
    let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
    let b = BlockInit {
        velocity: Vector3::new(1e-3, 2e-3, 5e-4),
        angular_velocity: Vector3::new(2e-3, 1e-3, 3e-3),
        ..at_rest(0, Vector3::new(0.3, 0.21, 0.0))
    };
    let mut w = World::new(
        vec![shape],
        &[at_rest(0, Vector3::zeros()), b],
        vec![],
        weightless(),
        Numerics {
            dt,
            damping: 0.0,
            ..Numerics::default()
        },
    )
    .unwrap();
    let strong = BondLaw {
        tensile_strength: 1e12,
        cohesion: 1e12,
        ..law(None)
    };
    // The 0.7 (x) × 1 (z) m outline in the coordinates (z, x) of the axes t₁ = z, t₂ = x.
    let outline = [[-0.5, -0.35], [0.5, -0.35], [0.5, 0.35], [-0.5, 0.35]];
    let (patch, _, angle) = keelsim::contact::bond::BondPatch::of_polygon(&outline, AREA_RATIO).unwrap();
    // Patch frame: n = +y, t₁, t₂ the principal axes in the x–z plane (x turned by angle).
    let base = UnitQuaternion::from_basis_unchecked(&[Vector3::y(), Vector3::z(), Vector3::x()]);
    let frame = base * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle);
    let pose = |j: usize| Pose {
        position: w.bodies.position[j],
        orientation: w.bodies.orientation[j],
    };
    let bond = Bond::new(
        0,
        BondEnd::Block(1),
        (&pose(0), &pose(1)),
        &Point3::new(0.15, 0.105, 0.0),
        &frame,
        &patch,
    );
    w.bonds = Some(BondSet {
        law: (&strong).into(),
        area_ratio: AREA_RATIO,
        formed_at_s: 0.0,
        bonds: vec![bond],
    });
    w.refresh();
    w
}

fn bonded_energy(w: &World) -> f64 {
    let set = w.bonds.as_ref().unwrap();
    let bond = &set.bonds[0];
    let pose = |j: usize| Pose {
        position: w.bodies.position[j],
        orientation: w.bodies.orientation[j],
    };
    let (m, _, _) = bond.motion(&pose(0), &pose(1));
    w.kinetic_energy() + set.law.law().elastic_energy(&bond.patch, &m)
}

#[test]
fn an_undamped_bonded_pair_keeps_its_energy_to_second_order_in_the_time_step() {
    // The stiffest mode, opening: ω = √(k_n A_b / m_red) ≈ 5000 rad/s.
    let deviation = |dt: f64| {
        let mut w = oscillating_pair(dt);
        let e0 = bonded_energy(&w);
        let mut worst = 0.0f64;
        for _ in 0..(0.02 / dt).round() as u64 {
            w.step().unwrap();
            worst = worst.max((bonded_energy(&w) - e0).abs() / e0);
        }
        assert!(w.bonds.as_ref().unwrap().bonds[0].is_intact());
        worst
    };
    let (coarse, fine) = (deviation(4e-5), deviation(2e-5));
    // Leapfrog's energy error of a linear oscillator is (ω Δt)²/8 of its energy: 5e-3 at
    // ω Δt = 0.2. A force that is not the gradient of the bond's energy would drift with time
    // instead, and not fall four-fold with Δt.
    assert!(coarse < 1e-2, "energy deviation {coarse:e} at Δt = 4e-5 s");
    let order = (coarse / fine).log2();
    assert!((order - 2.0).abs() < 0.3, "order {order} ({coarse:e} → {fine:e})");
}

/// A row of `n` boxes 1 × 0.2 × 1 m along x, 10 mm apart, each gap bridged by a bond over
/// the whole 0.2 × 1 m end face; block 0 is held; net buoyancy lifts the others.
fn cantilever(n: usize, l: &BondLaw) -> World {
    let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
    let pitch = 1.01;
    let inits: Vec<BlockInit> = (0..n)
        .map(|j| at_rest(0, Vector3::new(j as f64 * pitch, 0.0, 0.0)))
        .collect();
    let mut w = World::new(
        vec![shape],
        &inits,
        vec![],
        Physics::default(),
        Numerics {
            dt: 2e-5,
            ..Numerics::default()
        },
    )
    .unwrap();
    // End face in (y, z): 0.2 × 1 m. Frame n = +x, t₁ = y, t₂ = z (the face's principal axes).
    let outline = [[-0.1, -0.5], [0.1, -0.5], [0.1, 0.5], [-0.1, 0.5]];
    let (patch, _, angle) = keelsim::contact::bond::BondPatch::of_polygon(&outline, 1.0).unwrap();
    // t₁, t₂: the outline's principal axes, (y, z) turned about n by `angle`.
    let frame = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle);
    let bonds = (1..n)
        .map(|j| {
            let pose = |k: usize| Pose {
                position: w.bodies.position[k],
                orientation: w.bodies.orientation[k],
            };
            let at = Point3::new((j as f64 - 0.5) * pitch, 0.0, 0.0);
            Bond::new(
                (j - 1) as u32,
                BondEnd::Block(j as u32),
                (&pose(j - 1), &pose(j)),
                &at,
                &frame,
                &patch,
            )
        })
        .collect();
    w.bonds = Some(BondSet {
        law: l.into(),
        area_ratio: 1.0,
        formed_at_s: 0.0,
        bonds,
    });
    let mut mask = vec![false; n];
    mask[0] = true;
    w.fix_blocks(mask).unwrap();
    w.refresh();
    w
}

#[test]
fn a_bonded_cantilever_under_its_net_buoyancy_deflects_as_its_joints_predict() {
    let l = BondLaw {
        tensile_strength: 1e12,
        cohesion: 1e12,
        ..law(None)
    };
    let n = 5;
    let mut w = cantilever(n, &l);
    // Static equilibrium by kinetic damping: every time the kinetic energy passes a peak,
    // all velocities are set to zero (a static solver's device; it changes no equilibrium).
    let mut last = 0.0;
    for _ in 0..200_000 {
        w.step().unwrap();
        let e = w.kinetic_energy();
        if e < last {
            for j in 0..n {
                w.bodies.velocity[j] = Vector3::zeros();
                w.bodies.angular_momentum[j] = Vector3::zeros();
            }
            last = 0.0;
        } else {
            last = e;
        }
    }
    // The joints as springs: joint k (between blocks k−1 and k, at x_k) carries the shear
    // V_k = Σ_{j≥k} F and moment M_k = Σ_{j≥k} F (x_j − x_k) of the blocks beyond it, with
    // F the net buoyancy of a block; it turns by M_k / (k_n I) (I = 1 × 0.2³/12 m⁴ about z)
    // and slides by V_k / (k_s A) (A = 0.2 m²). Block j's centroid rises by
    // Σ_{k≤j} [V_k/(k_s A) + M_k (x_j − x_k)/(k_n I)].
    let f = common::buoyancy_of(0.2);
    let (area, i_z) = (0.2, 1.0 * 0.2f64.powi(3) / 12.0);
    let x = |j: usize| j as f64 * 1.01;
    let joint = |k: usize| (k as f64 - 0.5) * 1.01;
    let rise = |j: usize| -> f64 {
        (1..=j)
            .map(|k| {
                let v: f64 = (k..n).map(|_| f).sum();
                let m: f64 = (k..n).map(|i| f * (x(i) - joint(k))).sum();
                v / (l.shear_stiffness * area) + m * (x(j) - joint(k)) / (l.normal_stiffness * i_z)
            })
            .sum()
    };
    for j in 1..n {
        let got = w.bodies.position[j].y;
        // 0.1 %: the sum is linear; the bonded row turns by ~1e-4 rad, so the terms it leaves
        // out (second order in the rotation) are 1e-4 of it.
        assert!(
            (got - rise(j)).abs() < 1e-3 * rise(j),
            "block {j}: rose {got:e} m, joints predict {:e} m",
            rise(j)
        );
    }
    // Beam theory with EI = k_n I ℓ and GA = k_s A ℓ (one joint per pitch ℓ) for a uniform
    // load q = F/ℓ over the span L from the root joint to the free end: w = qL⁴/(8EI) +
    // qL²/(2GA), which four joints approach within their discreteness.
    let (pitch, span) = (1.01, (n as f64 - 0.5) * 1.01);
    let q = f / pitch;
    let beam = q * span.powi(4) / (8.0 * l.normal_stiffness * i_z * pitch)
        + q * span * span / (2.0 * l.shear_stiffness * area * pitch);
    // The tip block's centroid sits half a pitch in from the free end: its rise against the
    // beam's at that point, w(x) = q/(24EI)(x⁴ − 4Lx³ + 6L²x²) + q/(GA)(Lx − x²/2).
    let xt = span - 0.5 * pitch;
    let ei = l.normal_stiffness * i_z * pitch;
    let ga = l.shear_stiffness * area * pitch;
    let beam_tip = q / (24.0 * ei) * (xt.powi(4) - 4.0 * span * xt.powi(3) + 6.0 * span * span * xt * xt)
        + q / ga * (span * xt - xt * xt / 2.0);
    let got = w.bodies.position[n - 1].y;
    eprintln!("tip block rose {got:e} m; beam theory {beam_tip:e} m there ({beam:e} m at the free end)");
    // Four joints come within 2.7 % of the continuum; 5 % holds that with room for nothing else.
    assert!(
        (got / beam_tip - 1.0).abs() < 0.05,
        "four joints against the beam: {got:e} vs {beam_tip:e}"
    );
}

/// 32 boxes in two layers pressed 10 µm into each other, into the sheet above and the
/// indenter (which then pushes down): near rest, so the bonds frozen on it first carry only
/// the small transient of those overlaps, then the indenter's push.
const DENSE: &str = r#"
[numerics]
dt_s = 1e-4
friction = 0.3
[pool]
side_m = 4.002
[sheet]
bottom_y_m = 0.0
[indenter]
diameter_m = 1.6
bottom_y_m = 0.0
speed_m_s = 0.05
acceleration_m_s2 = 0.5
[[block_lattice]]
size_m = [1.0, 0.2, 1.0]
origin_m = [-1.49998, -0.29998, -1.49998]
count = [4, 2, 4]
spacing_m = [0.99999, 0.19999, 0.99999]
seed = 5
"#;

/// The dense scene with its contacts (and those with the sheet) frozen into bonds, which
/// the indenter breaks as it pushes the middle blocks down: at k_n = 1e9 N/m³ the 10 µm
/// overlaps' transient strains them by ~10 kPa, the indenter by 50 kPa per 50 µm.
fn bonded_dense(parallelism: keelsim::world::Parallelism) -> World {
    let sc = keelsim::scenario::Scenario::parse(DENSE, "dense").unwrap();
    let (mut w, _) = sc.build("dense").unwrap();
    w.parallelism = parallelism;
    let counts = w
        .freeze_bonds(&Freezing {
            law: BondLaw {
                normal_stiffness: 1e9,
                shear_stiffness: 4e8,
                tensile_strength: 50e3,
                cohesion: 50e3,
                friction_angle: 25f64.to_radians(),
                softening_energy: Some(100.0),
            },
            area_ratio: 0.5,
            gap: 0.005,
            fraction: 0.8,
            seed: 3,
            to_sheet: true,
        })
        .unwrap();
    assert!(counts.intact > 30, "{counts:?}");
    let sheet = w.boundary_index("sheet").unwrap();
    assert!(
        w.bonds
            .as_ref()
            .unwrap()
            .bonds
            .iter()
            .any(|b| b.b == BondEnd::Boundary(sheet as u32)),
        "the top layer bonds to the sheet"
    );
    w
}

fn assert_same(a: &World, b: &World) {
    assert_eq!(a.time.to_bits(), b.time.to_bits());
    for j in 0..a.bodies.len() {
        assert_eq!(a.bodies.position[j], b.bodies.position[j], "block {j} position");
        assert_eq!(a.bodies.velocity[j], b.bodies.velocity[j], "block {j} velocity");
        assert_eq!(
            a.bodies.angular_momentum[j], b.bodies.angular_momentum[j],
            "block {j} spin"
        );
    }
    assert_eq!(a.boundary_force, b.boundary_force);
    assert_eq!(a.bonds, b.bonds, "bond states");
}

#[test]
fn a_bonded_scene_is_bitwise_the_same_on_one_and_two_threads_and_after_a_resume() {
    use keelsim::world::Parallelism;
    let run = |threads: usize, parallelism: Parallelism| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut w = bonded_dense(parallelism);
            common::advance(&mut w, 1500);
            w
        })
    };
    let one = run(1, Parallelism::ALWAYS);
    let two = run(2, Parallelism::ALWAYS);
    let serial = run(2, Parallelism::NEVER);
    let counts = one.bonds.as_ref().unwrap().counts();
    assert!(
        counts.broken_tension + counts.broken_shear > 0,
        "some bonds broke: {counts:?}"
    );
    assert!(counts.intact > 0, "{counts:?}");
    assert_same(&one, &two);
    assert_same(&two, &serial);
    // Saved half way and restored: the rest of the run is bitwise the same.
    use keelsim::checkpoint::SavedState;
    let mut first = bonded_dense(Parallelism::default());
    common::advance(&mut first, 700);
    let path = std::env::temp_dir().join(format!("keelsim_bonded_state_{}.json", std::process::id()));
    SavedState::capture(&first, "checkpoint", serde_json::Value::Null)
        .save(&path)
        .unwrap();
    let mut resumed = SavedState::load(&path).unwrap().restore().unwrap();
    common::advance(&mut first, 800);
    common::advance(&mut resumed, 800);
    assert_same(&first, &resumed);
    assert_same(&first, &one);
    let _ = std::fs::remove_file(&path);
}

use common::TINY;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("keelsim_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_bonded_punch_records_its_bonds_and_zero_strength_bonds_change_no_force() {
    use keelsim::experiment::phase::Control;
    use keelsim::experiment::{self, Plan};
    use std::sync::atomic::Ordering;
    let gen = tmp("bonds_gen");
    experiment::start(TINY, "tiny", Plan::Generate, &gen, &Control::default()).unwrap();
    let plan = Plan::Punch {
        rubble: gen.join("rubble.json"),
        friction: None,
    };
    let punch = |bonds: &str, name: &str| {
        let dir = tmp(name);
        let text = format!("{TINY}\n{bonds}");
        experiment::start(&text, "tiny", plan.clone(), &dir, &Control::default()).unwrap();
        dir
    };
    let plain = punch("", "bonds_plain");
    // Bonds of zero strength (and φ_b = 0, else compression alone would give them shear
    // strength) break at the first load, before they transmit anything.
    let zero = punch(
        "[bonds]\ncohesion_pa = 0.0\ntensile_strength_pa = 0.0\nfriction_angle_deg = 0.0\nto_sheet = true",
        "bonds_zero",
    );
    let force = |d: &std::path::Path| std::fs::read(d.join("force.csv")).unwrap();
    assert!(force(&plain) == force(&zero), "zero-strength bonds changed force.csv");
    assert!(!plain.join("bonds.csv").exists());
    let rows = std::fs::read_to_string(zero.join("bonds.csv")).unwrap();
    let last = rows
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse::<f64>().unwrap())
        .collect::<Vec<_>>();
    assert_eq!(rows.lines().count(), 41, "a row per force record");
    assert_eq!(last[2], 0.0, "no zero-strength bond survives: {rows}");
    assert!(last[4] + last[5] > 10.0, "{rows}");
    // Strong bonds: some hold to the end and change the record (this 24-block rubble is
    // still moving when punched, so it is no test of how much: validation/cohesion.md is).
    let strong = punch("[bonds]\ncohesion_pa = 1.0e6\nto_sheet = true", "bonds_strong");
    let s = keelsim::report::analyse(&strong).unwrap();
    let p = keelsim::report::analyse(&plain).unwrap();
    let bonded = s.bonded.as_ref().expect("a bonded summary");
    assert!(p.bonded.is_none());
    assert!(bonded.bonds_formed > 10, "{bonded:?}");
    assert!(
        bonded.broken_tension + bonded.broken_shear < bonded.bonds_formed,
        "{bonded:?}"
    );
    assert!(bonded.peak.is_some_and(|p| p.f_peak_n > 0.0), "{bonded:?}");
    assert!(force(&plain) != force(&strong), "bonds that hold change the record");
    let vtk = std::fs::read_to_string(strong.join("punch_000mm_bonds.vtk")).unwrap();
    assert!(vtk.contains(&format!("POINTS {} double", bonded.bonds_formed)) && vtk.contains("delta_broken_m"));
    assert!(!plain.join("punch_000mm_bonds.vtk").exists());
    // Interrupted at its first step and resumed: the same records.
    let broken = tmp("bonds_broken");
    let ctl = Control {
        checkpoint_every: std::time::Duration::from_secs(3600),
        ..Control::default()
    };
    ctl.interrupt.store(true, Ordering::SeqCst);
    let text = format!("{TINY}\n[bonds]\ncohesion_pa = 1.0e6\nto_sheet = true");
    assert!(experiment::start(&text, "tiny", plan.clone(), &broken, &ctl).is_err());
    experiment::resume(&broken, &Control::default()).unwrap();
    for file in ["force.csv", "bonds.csv"] {
        assert!(
            std::fs::read(strong.join(file)).unwrap() == std::fs::read(broken.join(file)).unwrap(),
            "{file} differs after resume"
        );
    }
    for d in [gen, plain, zero, strong, broken] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A 3 × 3 raft of 1 × 0.2 × 1 m plates at `pitch` (m) pressed up against the sheet, with a
/// 0.5 m indenter pushing the centre plate down through the sheet's hole; frictionless.
/// Blocks are always fully submerged (method §2.5), so a plate pushed down keeps its net
/// buoyancy B = (ρ_w − ρ_i) V g.
fn raft(pitch: f64, bonds: &str) -> World {
    let mut text = String::from(
        "[numerics]\ndt_s = 1e-4\nfriction = 0.0\n[sheet]\n[indenter]\ndiameter_m = 0.5\nbottom_y_m = 0.0\nspeed_m_s = 0.05\n\
         acceleration_m_s2 = 0.025\nstart_s = 0.2\n",
    );
    for i in -1..=1 {
        for k in -1..=1 {
            text += &format!(
                "[[blocks]]\nsize_m = [1.0, 0.2, 1.0]\nposition_m = [{}, -0.0999996, {}]\n",
                pitch * i as f64,
                pitch * k as f64
            );
        }
    }
    text += bonds;
    keelsim::scenario::Scenario::parse(&text, "raft.toml")
        .unwrap()
        .build("raft.toml")
        .unwrap()
        .0
}

/// Steps the raft to t = 1.5 s (δ = 21 mm) and returns, over the last 0.3 s: the mean
/// indenter force (N) and the mean rate of change of the plates' momentum Σ m Δv_y / T (N,
/// downward), then the plates' final centroids.
fn push_raft(mut w: World) -> (f64, f64, Vec<Vector3<f64>>) {
    let k = w.boundaries.iter().position(|b| b.name == "indenter").unwrap();
    let m = 920.0 * 0.2;
    let (mut sum, mut n) = (0.0, 0);
    let mut v0 = 0.0;
    let steps = (1.5 / w.numerics.dt).round() as usize;
    let window = (0.3 / w.numerics.dt).round() as usize;
    for step in 0..steps {
        if step == steps - window {
            v0 = w.bodies.velocity.iter().map(|v| v.y).sum::<f64>();
        }
        w.step().unwrap();
        if step >= steps - window {
            sum += w.boundary_force[k].y;
            n += 1;
        }
    }
    let v1 = w.bodies.velocity.iter().map(|v| v.y).sum::<f64>();
    let t = n as f64 * w.numerics.dt;
    (sum / n as f64, -m * (v1 - v0) / t, w.bodies.position.clone())
}

#[test]
fn a_huge_bond_strength_makes_the_raft_go_down_as_one_body() {
    let physics = Physics::default();
    let b = (physics.water_density - physics.ice_density) * 0.2 * physics.gravity;
    // Down is positive: over a window where nothing but the indenter and buoyancy acts on the
    // plates, the indenter's mean force is F = n B + Σ m Δv/T, the plates' momentum balance
    // (n plates pushed down). The plate chatters on the indenter's stiff penalty contact
    // (F swings 0–2 kN about B), so Σ m Δv/T is not the drive's m a and is measured; the
    // balance then holds to the sampling's rectangle rule, Δt ΔF/(2T) < 1 N.
    let before = raft(1.001, "").bodies.position.clone();
    // Unbonded plates 1 mm apart: only the centre plate goes down. (Touching plates sheared
    // past each other would add the penalty overlap's own push, which drives a sheared
    // overlap further apart: a bonded raft does not shear, so it has none.)
    let (free, inertia, after) = push_raft(raft(1.001, ""));
    assert!(
        (free - (b + inertia)).abs() < 1.0,
        "unbonded F = {free} N, B + Σ m Δv/T = {} N",
        b + inertia
    );
    let down: Vec<f64> = before.iter().zip(&after).map(|(p, q)| p.y - q.y).collect();
    assert!(
        down[4] > 0.015 && down.iter().enumerate().all(|(j, d)| j == 4 || d.abs() < 2e-4),
        "{down:?}"
    );
    // Overlapping by 1 mm and bonded at a strength nothing reaches and ten times the default
    // stiffness, the nine plates go down together: F = 9 B + Σ m Δv/T, and the raft stays
    // rigid to the bonds' elastic bending. A joint beside the centre carries at most three
    // plates' buoyancy at 1.5 m, M = 800 N m, over the second moment of its bonded area
    // I = ⅓ × 1 m × (0.2 m)³/12 = 2.2e-4 m⁴: it turns by M/(k_n I) = 3.6e-4 rad and opens by
    // that times h/2 = 36 µm at its edge, 72 µm across the raft's two joints; 0.1 mm bounds
    // the change of any centroid distance.
    let bonded_raft = || {
        raft(
            0.999,
            "[bonds]\nfreeze_at = \"start\"\ncohesion_pa = 1e9\ntensile_strength_pa = 1e9\nnormal_stiffness_n_m3 = 1e10\n",
        )
    };
    let before = bonded_raft().bodies.position.clone();
    let (bonded, inertia, after) = push_raft(bonded_raft());
    assert!(
        (bonded - (9.0 * b + inertia)).abs() < 1.0,
        "bonded F = {bonded} N, 9 B + Σ m Δv/T = {} N",
        9.0 * b + inertia
    );
    assert!(after.iter().zip(&before).all(|(q, p)| p.y - q.y > 0.015), "{after:?}");
    let mut worst: f64 = 0.0;
    for i in 0..9 {
        for j in 0..i {
            worst = worst.max(((after[i] - after[j]).norm() - (before[i] - before[j]).norm()).abs());
        }
    }
    assert!(worst < 1e-4, "the raft deformed by {worst} m");
}
