//! The potential contact force between elements (method §2.3), checked on random element
//! pairs against the laws it must obey, and against the closed form of a thin flat overlap.

use keelsim::contact::{block_pair, BodyView, ContactLaw, FaceSet, PairScratch, PairWrench};
use keelsim::geometry::BlockShape;
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Potential only: no damping, no friction, so the force is exactly the method §2.3 integral.
const POTENTIAL_ONLY: ContactLaw = ContactLaw {
    penalty: 1e7,
    damping: 0.0,
    friction: 0.0,
    slip_epsilon: 1e-3,
};

/// A point uniformly inside the box [−h, h].
fn random_point(rng: &mut ChaCha8Rng, h: [f64; 3]) -> Point3<f64> {
    Point3::new(
        rng.random_range(-h[0]..h[0]),
        rng.random_range(-h[1]..h[1]),
        rng.random_range(-h[2]..h[2]),
    )
}

fn random_tet(rng: &mut ChaCha8Rng) -> BlockShape {
    loop {
        let pts: Vec<Point3<f64>> = (0..4).map(|_| random_point(rng, [0.5; 3])).collect();
        if let Ok(s) = BlockShape::from_elements(pts, vec![[0, 1, 2, 3]], 920.0) {
            // Keep reasonably shaped elements (every height above 5 % of the bounding radius).
            if s.tets[0].heights.iter().all(|&h| h > 0.05 * s.bounding_radius) {
                return s;
            }
        }
    }
}

fn view(shape: &BlockShape, position: Vector3<f64>, rotation: Matrix3<f64>) -> BodyView<'_> {
    BodyView {
        shape,
        position,
        rotation,
        velocity: Vector3::zeros(),
        omega: Vector3::zeros(),
    }
}

fn random_rotation(rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    Rotation3::from_scaled_axis(axis * 2.0).into_inner()
}

/// Two shapes and their poses: (shape a, shape b, centroid a, rotation a, centroid b, rotation b).
type PosedPair = (
    BlockShape,
    BlockShape,
    Vector3<f64>,
    Matrix3<f64>,
    Vector3<f64>,
    Matrix3<f64>,
);

/// ≥ 100 random element pairs that overlap (nonzero force), with their poses.
fn random_overlapping_pairs(n: usize, seed: u64) -> Vec<PosedPair> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let mut scratch = PairScratch::default();
    while out.len() < n {
        let (a, b) = (random_tet(&mut rng), random_tet(&mut rng));
        let (ra, rb) = (random_rotation(&mut rng), random_rotation(&mut rng));
        let pa = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let pb = pa
            + Vector3::new(
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
            );
        let w = block_pair(
            &POTENTIAL_ONLY,
            &view(&a, pa, ra),
            &view(&b, pb, rb),
            FaceSet::Boundary,
            &mut scratch,
        );
        if w.force.norm() > 0.0 {
            out.push((a, b, pa, ra, pb, rb));
        }
    }
    out
}

fn close(a: &Vector3<f64>, b: &Vector3<f64>, scale: f64, tol: f64) -> bool {
    (a - b).norm() <= tol * scale
}

#[test]
fn no_force_without_overlap() {
    // Separate each pair along a random direction until their bounding spheres are apart.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut scratch = PairScratch::default();
    for (a, b, pa, ra, _, rb) in random_overlapping_pairs(100, 2) {
        let dir = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let pb = pa + dir * (a.bounding_radius + b.bounding_radius + 1e-9);
        let w = block_pair(
            &POTENTIAL_ONLY,
            &view(&a, pa, ra),
            &view(&b, pb, rb),
            FaceSet::Boundary,
            &mut scratch,
        );
        assert_eq!(w, PairWrench::default());
    }
    // Two boxes exactly face to face (touching, zero overlap) feel nothing either.
    let bx = BlockShape::cuboid([1.1, 0.2, 1.1], 920.0).unwrap();
    let w = block_pair(
        &POTENTIAL_ONLY,
        &view(&bx, Vector3::zeros(), Matrix3::identity()),
        &view(&bx, Vector3::new(0.3, 0.2, 0.1), Matrix3::identity()),
        FaceSet::Boundary,
        &mut scratch,
    );
    assert_eq!(w.force, Vector3::zeros());
}

#[test]
fn newtons_third_law_for_force_and_torque() {
    // Evaluating (A, B) and (B, A) swaps the roles of every clipping: forces must be opposite
    // and torques swapped, and the total angular momentum change zero. Round-off bound:
    // ~100 clipped polygons summed with relative error ~1e-16 each → 1e-12 relative.
    let mut scratch = PairScratch::default();
    for (a, b, pa, ra, pb, rb) in random_overlapping_pairs(120, 3) {
        let (va, vb) = (view(&a, pa, ra), view(&b, pb, rb));
        let ab = block_pair(&POTENTIAL_ONLY, &va, &vb, FaceSet::Boundary, &mut scratch);
        let ba = block_pair(&POTENTIAL_ONLY, &vb, &va, FaceSet::Boundary, &mut scratch);
        let f = ab.force.norm();
        let arm = a.bounding_radius + b.bounding_radius;
        assert!(
            close(&ab.force, &-ba.force, f, 1e-12),
            "{:?} vs {:?}",
            ab.force,
            ba.force
        );
        assert!(close(&ab.torque_a, &ba.torque_b, f * arm, 1e-12));
        assert!(close(&ab.torque_b, &ba.torque_a, f * arm, 1e-12));
        let total = ab.torque_a + ab.torque_b + (pa - pb).cross(&ab.force);
        assert!(total.norm() <= 1e-12 * f * arm, "angular momentum balance {total:?}");
    }
}

#[test]
fn invariant_under_rigid_motion_and_relabelling() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut scratch = PairScratch::default();
    for (a, b, pa, ra, pb, rb) in random_overlapping_pairs(100, 5) {
        let base = block_pair(
            &POTENTIAL_ONLY,
            &view(&a, pa, ra),
            &view(&b, pb, rb),
            FaceSet::Boundary,
            &mut scratch,
        );
        let f = base.force.norm();
        let arm = a.bounding_radius + b.bounding_radius;
        // Move the whole pair rigidly: x → Q x + t. Forces and torques rotate with Q.
        let q = random_rotation(&mut rng);
        let t = Vector3::new(
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
        );
        let moved = block_pair(
            &POTENTIAL_ONLY,
            &view(&a, q * pa + t, q * ra),
            &view(&b, q * pb + t, q * rb),
            FaceSet::Boundary,
            &mut scratch,
        );
        // Positions of ~50 m carry absolute round-off ~1e-14 m against overlaps of ~0.1 m.
        assert!(close(&moved.force, &(q * base.force), f, 1e-9));
        assert!(close(&moved.torque_a, &(q * base.torque_a), f * arm, 1e-9));
        // Relabel the vertices of each element: the same solids, so the same action.
        let perm = |s: &BlockShape, p: [usize; 4]| {
            let world: Vec<Point3<f64>> = p.iter().map(|&i| s.tets[0].vertices[i]).collect();
            BlockShape::from_elements(world, vec![[0, 1, 2, 3]], 920.0).unwrap()
        };
        let (a2, b2) = (perm(&a, [2, 0, 3, 1]), perm(&b, [3, 2, 1, 0]));
        // The relabelled shapes are built from the principal-frame vertices of the first, so
        // their frames coincide with the first's up to round-off.
        let rel = block_pair(
            &POTENTIAL_ONLY,
            &view(
                &a2,
                pa + ra * a2.description_centroid,
                ra * a2.principal_rotation.to_rotation_matrix().into_inner(),
            ),
            &view(
                &b2,
                pb + rb * b2.description_centroid,
                rb * b2.principal_rotation.to_rotation_matrix().into_inner(),
            ),
            FaceSet::Boundary,
            &mut scratch,
        );
        assert!(
            close(&rel.force, &base.force, f, 1e-9),
            "{:?} vs {:?}",
            rel.force,
            base.force
        );
    }
}

#[test]
fn force_is_linear_in_the_penalty() {
    let mut scratch = PairScratch::default();
    for (a, b, pa, ra, pb, rb) in random_overlapping_pairs(100, 6) {
        let (va, vb) = (view(&a, pa, ra), view(&b, pb, rb));
        let one = block_pair(&POTENTIAL_ONLY, &va, &vb, FaceSet::Boundary, &mut scratch);
        let law = ContactLaw {
            penalty: 3.7e8,
            ..POTENTIAL_ONLY
        };
        let many = block_pair(&law, &va, &vb, FaceSet::Boundary, &mut scratch);
        assert!(close(&many.force, &(one.force * 37.0), many.force.norm(), 1e-13));
    }
}

#[test]
fn internal_faces_cancel_exactly() {
    // The solver clips only boundary triangles; the textbook sum clips every element face.
    // Their potential forces and torques on whole blocks must agree to round-off.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut scratch = PairScratch::default();
    let mut compared = 0;
    while compared < 100 {
        let sa = BlockShape::cuboid([rng.random_range(0.3..1.5), 0.2, rng.random_range(0.3..1.5)], 920.0).unwrap();
        let pts: Vec<Point3<f64>> = (0..9).map(|_| random_point(&mut rng, [0.5, 0.2, 0.5])).collect();
        let sb = BlockShape::convex_hull(&pts, 920.0).unwrap();
        let va = view(&sa, Vector3::zeros(), random_rotation(&mut rng));
        let vb = view(
            &sb,
            Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.5..0.5),
            ),
            random_rotation(&mut rng),
        );
        let boundary = block_pair(&POTENTIAL_ONLY, &va, &vb, FaceSet::Boundary, &mut scratch);
        if boundary.force.norm() == 0.0 {
            continue;
        }
        let all = block_pair(&POTENTIAL_ONLY, &va, &vb, FaceSet::All, &mut scratch);
        let f = all.force.norm();
        assert!(
            close(&boundary.force, &all.force, f, 1e-10),
            "{:?} vs {:?}",
            boundary.force,
            all.force
        );
        assert!(close(&boundary.torque_a, &all.torque_a, f, 1e-10));
        assert!(close(&boundary.torque_b, &all.torque_b, f, 1e-10));
        compared += 1;
    }
}

#[test]
fn thin_flat_overlap_has_the_predicted_stiffness() {
    // α: base triangle in y = 0, apex below at height h_α; β: the same triangle at y = −d,
    // apex above at height h_β. For small d, F = 4 s d A (1/h_α + 1/h_β) + O(d²): the
    // relative error is O(d / L) from the edges of the overlap (L ~ 1 m here).
    let tri = [
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 0.0, 0.1),
        Point3::new(0.2, 0.0, 0.9),
    ];
    let area = 0.5 * (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).norm();
    let (h_a, h_b) = (0.3, 0.5);
    let mk = |y: f64, apex: f64| {
        let mut v: Vec<Point3<f64>> = tri.iter().map(|p| Point3::new(p.x, y, p.z)).collect();
        v.push(Point3::new(0.4, y + apex, 0.33));
        let s = BlockShape::from_elements(v.clone(), vec![[0, 1, 2, 3]], 920.0).unwrap();
        let pos = s.description_centroid;
        (s, pos)
    };
    let mut scratch = PairScratch::default();
    let mut errors = Vec::new();
    for d in [1e-2, 1e-3, 1e-4] {
        let (a, pa) = mk(0.0, -h_a);
        let (b, pb) = mk(-d, h_b);
        let ra = a.principal_rotation.to_rotation_matrix().into_inner();
        let rb = b.principal_rotation.to_rotation_matrix().into_inner();
        let w = block_pair(
            &POTENTIAL_ONLY,
            &view(&a, pa, ra),
            &view(&b, pb, rb),
            FaceSet::Boundary,
            &mut scratch,
        );
        let predicted = 4.0 * POTENTIAL_ONLY.penalty * d * area * (1.0 / h_a + 1.0 / h_b);
        // A (below) is pushed down.
        errors.push((w.force.y + predicted).abs() / predicted);
        assert!(w.force.x.abs() < 0.1 * predicted && w.force.z.abs() < 0.1 * predicted);
    }
    // Relative error of order d / L: below 20 d, and falling tenfold with d.
    for (e, d) in errors.iter().zip([1e-2, 1e-3, 1e-4]) {
        assert!(*e < 20.0 * d, "relative error {e} at d = {d}");
    }
    assert!(errors[2] < errors[1] / 5.0 && errors[1] < errors[0] / 5.0, "{errors:?}");
}

#[test]
fn box_face_contact_matches_the_stiffness_the_time_step_estimate_uses() {
    // Two 0.2 m thick boxes face to face, overlap d: F ≈ 4 s d A (1/0.2 + 1/0.2) = 40 s A d.
    // The potential dips to zero along the face edges and along the element faces that
    // meet the contact face (its diagonal, lines from the corners), each over a strip of
    // width ~ d · h/h' (a few d): the relative loss is ~ (total line length) · few d / A,
    // about 8 m · 3 d / 1.21 m² ≈ 20 d per metre. It must stay below 30 d and scale with d.
    let bx = BlockShape::cuboid([1.1, 0.2, 1.1], 920.0).unwrap();
    let mut scratch = PairScratch::default();
    let mut errors = Vec::new();
    for d in [1e-3, 1e-4, 1e-5] {
        let w = block_pair(
            &POTENTIAL_ONLY,
            &view(&bx, Vector3::zeros(), Matrix3::identity()),
            &view(&bx, Vector3::new(0.0, 0.2 - d, 0.0), Matrix3::identity()),
            FaceSet::Boundary,
            &mut scratch,
        );
        let predicted = 40.0 * POTENTIAL_ONLY.penalty * 1.21 * d;
        let rel = (w.force.y + predicted).abs() / predicted;
        assert!(rel < 30.0 * d, "relative error {rel} at d = {d} m");
        errors.push(rel);
    }
    assert!(errors[1] < errors[0] / 5.0 && errors[2] < errors[1] / 5.0, "{errors:?}");
}
