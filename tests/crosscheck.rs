//! The rapier cross-check model: forces read from the solver's impulses balance the loads,
//! and the whole cross-check (generation, both engines, the report) runs on a tiny scene; so
//! does a reduced Table 2 ensemble (the machinery of `keelsim sweep`).

mod common;

use common::at_rest;
use keelsim::crosscheck::{RapierScene, RapierSettings};
use keelsim::dynamics::{Numerics, Physics};
use keelsim::geometry::BlockShape;
use keelsim::punch::{Control, PunchEngine};
use keelsim::scene::{Boundary, IndenterMotion};
use keelsim::world::World;
use nalgebra::Vector3;

/// A column of three 1 × 0.2 × 1 m blocks under a held indenter (bottom at y = 0, radius
/// 1.5 m) and one block under the sheet outside the hole, in an 8 m pool.
fn stacks() -> World {
    let n = Numerics::default();
    let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
    let mut blocks: Vec<_> = (0..3)
        .map(|i| at_rest(0, Vector3::new(0.0, -0.1 - 0.2 * i as f64, 0.0)))
        .collect();
    blocks.push(at_rest(0, Vector3::new(2.8, -0.1, 0.0)));
    let mut boundaries = Boundary::pool_walls(8.0);
    boundaries.push(Boundary::sheet(0.0, 1.5, n.polygon_sides));
    boundaries.push(Boundary::indenter(0.0, 1.5, n.polygon_sides, IndenterMotion::fixed()));
    World::new(vec![shape], &blocks, boundaries, Physics::default(), n).unwrap()
}

/// At rest the solver's impulse per step on the indenter equals the buoyancy it holds down,
/// (ρ_w − ρ_i) V g for each of the three blocks (the probe in `../shared/notes/rapier.md`
/// closed this to 0.04 %); the sheet holds the fourth block. Tolerance 0.1 %: at rest the
/// impulses balance the applied loads exactly, and what is left after 3 s is the decay of
/// rapier's over-damped soft contacts (damping ratio 10), averaged over the last second.
#[test]
fn rapier_indenter_force_on_a_settled_stack_equals_the_load_it_carries() {
    let w = stacks();
    let b = w.buoyancy(0).y;
    let (k_sheet, k_ind) = (w.boundaries.len() - 2, w.boundaries.len() - 1);
    let settings = RapierSettings::default();
    let mut s = RapierScene::new(w, &settings).unwrap();
    let steps = (3.0 / settings.dt).round() as usize;
    let avg_from = (2.0 / settings.dt).round() as usize;
    let (mut f_ind, mut f_sheet, mut n) = (0.0, 0.0, 0.0);
    for i in 0..steps {
        s.advance().unwrap();
        if i >= avg_from {
            f_ind += s.boundary_force(k_ind).y;
            f_sheet += s.boundary_force(k_sheet).y;
            n += 1.0;
        }
    }
    let (f_ind, f_sheet) = (f_ind / n, f_sheet / n);
    println!(
        "stack: indenter F / 3B − 1 = {:.2e}, sheet F / B − 1 = {:.2e}",
        f_ind / (3.0 * b) - 1.0,
        f_sheet / b - 1.0
    );
    assert!(
        (f_ind / (3.0 * b) - 1.0).abs() < 1e-3,
        "indenter {f_ind} N, load {} N",
        3.0 * b
    );
    assert!((f_sheet / b - 1.0).abs() < 1e-3, "sheet {f_sheet} N, load {b} N");
    // Nothing pushes the walls.
    for k in 0..4 {
        assert!(
            s.boundary_force(k).norm() < 1e-6 * b,
            "wall {k}: {:?}",
            s.boundary_force(k)
        );
    }
}

/// 16 blocks in a 3 m pool under a 0.8 m indenter; punched 30 mm.
const TINY: &str = r#"
name = "tiny_crosscheck"
[numerics]
dt_s = 2e-4
[pool]
side_m = 3.0
[sheet]
[indenter]
diameter_m = 0.8
bottom_y_m = -0.05
speed_m_s = 0.05
acceleration_m_s2 = 0.025
[rubble]
seed = 5
blocks = 16
side_mean_m = 0.5
side_half_range_m = 0.15
release_fraction = 0.2
settle_speed_m_s = 0.03
min_duration_s = 0.5
max_duration_s = 3.0
[punch]
friction = 0.3
delta_max_m = 0.03
field_deltas_m = [0.03]
snapshot_interval_m = 0.0
[rapier]
settle_s = 0.2
"#;

/// The cross-check end to end: the sweep generates the rubble once, punches it with both
/// engines, writes the results table and the report; run again, it keeps what is finished.
#[test]
fn crosscheck_sweep_runs_end_to_end_on_a_tiny_scene() {
    let dir = std::env::temp_dir().join(format!("keelsim_crosscheck_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let manifest = dir.join("tiny_sweep.toml");
    std::fs::write(
        &manifest,
        r#"
name = "tiny_sweep"
report = "crosscheck"
frictions = [0.3]
engines = ["native", "rapier"]
[[rubbles]]
name = "r1"
scenario = "tiny.toml"
"#,
    )
    .unwrap();
    let done = keelsim::sweep::run(&manifest, &Control::default(), true).unwrap();
    assert_eq!(done.len(), 2);
    for f in &done {
        let s = &f.summary;
        assert_eq!(s.engine, f.case.engine);
        assert_eq!(s.blocks, 16);
        // 30 mm at 1 mm per record, and a force: the indenter holds blocks down from the start.
        let force = std::fs::read_to_string(f.case.dir.join("force.csv")).unwrap();
        assert_eq!(force.lines().count(), 31, "{}", f.case.dir.display());
        assert!(s.f_max_n.is_some_and(|f| f > 0.0), "{s:?}");
    }
    let rapier = done.iter().find(|f| f.case.engine == "rapier").unwrap();
    assert_eq!(rapier.summary.rapier.unwrap().settle, 0.2);
    let table = std::fs::read_to_string(dir.join("tiny_sweep_results.csv")).unwrap();
    assert_eq!(table.lines().count(), 3);
    let report = std::fs::read_to_string(dir.join("tiny_sweep.md")).unwrap();
    assert!(
        report.contains("| r1 | 16 |") && report.contains("rapier / native"),
        "{report}"
    );
    assert!(dir.join("tiny_sweep_force_r1.svg").exists());

    // A second run reruns nothing.
    let stamp = |f: &keelsim::sweep::Finished| {
        std::fs::metadata(f.case.dir.join("summary.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = done.iter().map(stamp).collect();
    let again = keelsim::sweep::run(&manifest, &Control::default(), true).unwrap();
    assert_eq!(again.iter().map(stamp).collect::<Vec<_>>(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

/// One floating block held by each kind of boundary of the rapier model — the indenter (a
/// kinematic cylinder), the sheet without a hole, a wall used as a ceiling — settles with the
/// boundary force equal to its buoyancy, to 0.1 % (as above). This caught a convex-hull prism
/// indenter (64 sides) that rapier's polyhedron contact could not hold: the block sank into
/// it at F ≈ 0.15 B.
#[test]
fn each_rapier_boundary_holds_a_floating_block() {
    let n = Numerics::default();
    for b in [
        Boundary::indenter(0.0, 1.5, n.polygon_sides, IndenterMotion::fixed()),
        Boundary::sheet(0.0, 0.0, n.polygon_sides),
        Boundary::wall("ceiling", nalgebra::Point3::origin(), -Vector3::y()),
    ] {
        let name = b.name.clone();
        let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
        let blocks = [at_rest(0, Vector3::new(0.0, -0.1, 0.0))];
        let w = World::new(vec![shape], &blocks, vec![b], Physics::default(), n).unwrap();
        let load = w.buoyancy(0).y;
        let mut s = RapierScene::new(w, &RapierSettings::default()).unwrap();
        let mut f = 0.0;
        for i in 0..1000 {
            s.advance().unwrap();
            if i >= 500 {
                f += s.boundary_force(0).y / 500.0;
            }
        }
        println!("{name}: F / B − 1 = {:.2e}", f / load - 1.0);
        assert!((f / load - 1.0).abs() < 1e-3, "{name}: {f} N against {load} N");
    }
}

/// A reduced Table 2 ensemble: two tiny rubbles (seeds 5 and 6) × μ = 0.1, 0.3, native; the
/// report gives each μ its mean over two runs with a finite confidence interval.
#[test]
fn table2_sweep_reports_means_over_a_tiny_ensemble() {
    let dir = std::env::temp_dir().join(format!("keelsim_table2_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    let manifest = dir.join("t2.toml");
    std::fs::write(
        &manifest,
        r#"
name = "t2"
report = "table2"
frictions = [0.1, 0.3]
[[rubbles]]
name = "a"
scenario = "tiny.toml"
[[rubbles]]
name = "b"
scenario = "tiny.toml"
overrides = { rubble = { seed = 6 } }
"#,
    )
    .unwrap();
    let done = keelsim::sweep::run(&manifest, &Control::default(), true).unwrap();
    assert_eq!(done.len(), 4);
    // Two different rubbles: the seed override took effect.
    let h: Vec<f64> = done.iter().map(|f| f.summary.h_delta0_m).collect();
    assert!(h[0] == h[1] && h[2] == h[3] && h[0] != h[2], "{h:?}");
    let md = std::fs::read_to_string(dir.join("t2.md")).unwrap();
    for mu in ["0.1", "0.3"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {mu} | 2 |")))
            .unwrap_or_else(|| panic!("{md}"));
        assert!(row.contains(" … "), "no confidence interval: {row}");
    }
    for p in ["t2_fmax_h.svg", "t2_tau_h.svg", "t2_tau_porosity.svg", "t2_results.csv"] {
        assert!(dir.join(p).exists(), "{p}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
