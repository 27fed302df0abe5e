//! The compliant loading rig (docs/method.md §3): the indenter driven through a spring from
//! its prescribed motion.

mod common;

use common::TINY;
use keelsim::scenario::Scenario;
use keelsim::scene::BoundaryKind;
use keelsim::world::World;

/// An indenter on a rig of k = 1e4 N/m and m = 100 kg (ω = 10 rad/s) in an empty pool, one
/// block far away so the scene is not empty (its contact limit on Δt does not matter, as it
/// touches nothing); the drive accelerates at 0.025 m/s² from t = 0.
fn free_rig(dt: f64, damping_ratio: f64) -> World {
    let text = format!(
        "[numerics]\ndt_s = {dt:e}\nallow_dt_above_estimate = true\n[indenter]\ndiameter_m = 1.0\nbottom_y_m = -1.0\nspeed_m_s = 0.05\n\
         acceleration_m_s2 = 0.025\nrig_stiffness_n_m = 1.0e4\nmass_kg = 100.0\nrig_damping_ratio = {damping_ratio}\n\
         [[blocks]]\nsize_m = [0.2, 0.2, 0.2]\nposition_m = [20.0, -5.0, 20.0]\n"
    );
    Scenario::parse(&text, "rig.toml").unwrap().build("rig.toml").unwrap().0
}

fn own_delta(w: &World) -> f64 {
    w.boundaries
        .iter()
        .find_map(|b| match &b.kind {
            BoundaryKind::Indenter { rig: Some(r), .. } => Some(r.delta),
            _ => None,
        })
        .expect("a rigged indenter")
}

/// The lag e = δ_d − δ of the rigged indenter after `t` s, simulated and exact.
fn lag(dt: f64, t: f64) -> (f64, f64) {
    let mut w = free_rig(dt, 0.0);
    for _ in 0..(t / dt).round() as usize {
        w.step().unwrap();
    }
    let (a, omega) = (0.025, 10.0);
    let drive = 0.5 * a * w.time * w.time;
    // ë + ω² e = a from rest: e = (a/ω²)(1 − cos ωt).
    (
        drive - own_delta(&w),
        a / (omega * omega) * (1.0 - (omega * w.time).cos()),
    )
}

#[test]
fn a_rigged_indenter_lags_its_drive_as_the_driven_oscillator_and_converges_at_second_order() {
    // 1.5 s into the drive's 2 s ramp: the lag oscillates about a/ω² = 0.25 mm.
    let t = 1.5;
    let (coarse, exact) = lag(2e-3, t);
    let (fine, _) = lag(1e-3, t);
    // The leapfrog's frequency error (ωΔt)²/24 shifts the phase by ω t (ωΔt)²/24 by time t,
    // moving the lag by at most (a/ω²) times that: 2.5e-4 × 15 × 4e-4/24 = 6.3e-8 m at
    // Δt = 2 ms. Twice that bounds the error; halving Δt quarters it.
    let bound = 2.0 * 2.5e-4 * 15.0 * (10.0f64 * 2e-3).powi(2) / 24.0;
    assert!(
        (coarse - exact).abs() < bound,
        "lag {coarse:e} m, exact {exact:e} m, bound {bound:e}"
    );
    let ratio = (coarse - exact).abs() / (fine - exact).abs();
    assert!((3.5..4.5).contains(&ratio), "error ratio {ratio} on halving Δt");
}

#[test]
fn rig_damping_makes_the_indenter_settle_to_the_quasi_static_lag() {
    // With e = δ_d − δ: ë + 2ζω ė + ω² e = a, so under a steady ramp the lag settles to a/ω²
    // (the dashpot acts on ė only). Critically damped (ζ = 1), the transient
    // (1 + ωt) e^{−ωt} a/ω² is 1e-7 of a/ω² at ωt = 19.
    let dt = 1e-3;
    let mut w = free_rig(dt, 1.0);
    for _ in 0..1900 {
        w.step().unwrap();
    }
    let drive = 0.5 * 0.025 * w.time * w.time;
    let e = drive - own_delta(&w);
    // The second half kick's dashpot sees the half-step speed, behind the drive's by a Δt/2
    // (first order in Δt, as the blocks' contact damping): a force error of at most c a Δt/2,
    // a lag error of at most ζ a Δt/ω = 2.5e-6 m here.
    let (a, omega, zeta) = (0.025, 10.0, 1.0);
    let bound = zeta * a * dt / omega;
    assert!((e - a / (omega * omega)).abs() < bound, "lag {e:e} m, bound {bound:e}");
}

#[test]
fn a_rigged_punch_records_the_indenter_behind_its_drive_and_resumes_bitwise() {
    use keelsim::experiment::phase::Control;
    use keelsim::experiment::{self, Plan};
    use std::sync::atomic::Ordering;
    let tmp = |name: &str| {
        let d = std::env::temp_dir().join(format!("keelsim_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    };
    let gen = tmp("rig_gen");
    experiment::start(TINY, "tiny", Plan::Generate, &gen, &Control::default()).unwrap();
    let plan = Plan::Punch {
        rubble: gen.join("rubble.json"),
        friction: None,
    };
    // k = 2e4 N/m, m = 20 kg: ω = 32 rad/s, resolved by Δt = 2e-4 s (ωΔt = 0.006).
    let rigged = TINY.replace(
        "acceleration_m_s2 = 0.025\n",
        "acceleration_m_s2 = 0.025\nrig_stiffness_n_m = 2.0e4\nmass_kg = 20.0\nrig_damping_ratio = 0.2\n",
    );
    assert_ne!(rigged, TINY);
    let rigid = tmp("rig_rigid");
    experiment::start(TINY, "tiny", plan.clone(), &rigid, &Control::default()).unwrap();
    let soft = tmp("rig_soft");
    experiment::start(&rigged, "tiny", plan.clone(), &soft, &Control::default()).unwrap();
    let rows = |d: &std::path::Path| -> Vec<Vec<f64>> {
        std::fs::read_to_string(d.join("force.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let header = std::fs::read_to_string(soft.join("force.csv")).unwrap();
    assert!(header.starts_with(
        "delta_m,time_s,indenter_force_n,sheet_force_n,wall_force_n,samples,indenter_delta_m,rig_force_n\n"
    ));
    let (r, s) = (rows(&rigid), rows(&soft));
    assert_eq!(r.len(), s.len());
    assert!(r.iter().all(|row| row.len() == 6), "the rigid record keeps its columns");
    // The indenter's own δ is not the drive's: the spring lets it lag and swing (this
    // 24-block rubble is still moving, so its force swings too and the lag takes both signs).
    let last = s.last().unwrap();
    assert!(s.iter().any(|row| (row[6] - row[0]).abs() > 1e-3), "{last:?}");
    // The rig's force and the rubble's balance but for the indenter's inertia m δ̈: summed
    // over the record's steps, Σ (F_rig − F) Δt = m (δ̇_end − δ̇_0) (δ̇_0 = 0), and δ̇_end is
    // within twice the drive's top speed (0.05 m/s), so |m δ̇_end| < m × 0.1 m/s = 2 N s.
    let dt = 2e-4;
    let impulse: f64 = s.iter().map(|row| (row[7] - row[2]) * row[5] * dt).sum();
    let total: f64 = s.iter().map(|row| row[2] * row[5] * dt).sum();
    assert!(
        impulse.abs() < 2.0,
        "Σ (F_rig − F) Δt = {impulse} N s of Σ F Δt = {total} N s"
    );
    assert!(
        total > 50.0 * 2.0,
        "the rubble's impulse {total} N s must dwarf the bound"
    );
    eprintln!(
        "Σ (F_rig − F) Δt = {impulse} N s of Σ F Δt = {total} N s; lag at the end {} m",
        last[0] - last[6]
    );
    // Interrupted at its first step and resumed: the same record.
    let broken = tmp("rig_broken");
    let ctl = Control {
        checkpoint_every: std::time::Duration::from_secs(3600),
        ..Control::default()
    };
    ctl.interrupt.store(true, Ordering::SeqCst);
    assert!(experiment::start(&rigged, "tiny", plan.clone(), &broken, &ctl).is_err());
    experiment::resume(&broken, &Control::default()).unwrap();
    assert!(
        std::fs::read(soft.join("force.csv")).unwrap() == std::fs::read(broken.join("force.csv")).unwrap(),
        "force.csv differs after resume"
    );
    for d in [gen, rigid, soft, broken] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_rig_keys_are_refused_naming_the_key() {
    let base = "[numerics]\ndt_s = 1e-3\n[indenter]\ndiameter_m = 1.0\nbottom_y_m = -1.0\n";
    for (keys, key, allowed) in [
        (
            "rig_stiffness_n_m = 1.0e4",
            "indenter.rig_stiffness_n_m",
            "indenter.mass_kg",
        ),
        ("mass_kg = 100.0", "indenter.mass_kg", "rig_stiffness_n_m"),
        (
            "rig_damping_ratio = 0.1",
            "indenter.rig_damping_ratio",
            "rig_stiffness_n_m",
        ),
        (
            "rig_stiffness_n_m = -1.0\nmass_kg = 1.0",
            "indenter.rig_stiffness_n_m",
            "> 0",
        ),
        ("rig_stiffness_n_m = 1.0e4\nmass_kg = 0.0", "indenter.mass_kg", "> 0"),
        (
            "rig_stiffness_n_m = 1.0e4\nmass_kg = 1.0\nrig_damping_ratio = -0.5",
            "indenter.rig_damping_ratio",
            "≥ 0",
        ),
        // ω = 1e4 rad/s: Δt = 1 ms is far beyond 2/ω.
        (
            "rig_stiffness_n_m = 1.0e8\nmass_kg = 1.0",
            "indenter.rig_stiffness_n_m",
            "numerics.dt_s",
        ),
    ] {
        let text = format!("{base}{keys}\n");
        let e = match Scenario::parse(&text, "rig.toml").and_then(|s| s.build("rig.toml").map(|_| ())) {
            Ok(()) => panic!("expected an error for {keys}"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains("rig.toml") && e.contains(key) && e.contains(allowed),
            "{keys}: {e}"
        );
    }
}
