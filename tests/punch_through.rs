//! The punch-through experiment end to end on a tiny scene: generation, the punch, the
//! analysis and its files; interruption and resume; and the refusal of impossible scenes.

mod common;

use keelsim::experiment::phase::Control;
use keelsim::experiment::{self, Plan};
use keelsim::scenario::Scenario;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

/// 24 blocks of 0.6 ± 0.2 m in a 4 m pool under a 1 m indenter; punched 40 mm.
const TINY: &str = common::TINY;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("keelsim_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn tiny_punch_through_runs_end_to_end_and_reports_every_quantity() {
    let dir = tmp("tiny_e2e");
    let rec = experiment::start(TINY, "tiny", Plan::Full, &dir, &Control::default()).unwrap();
    let g = rec.generation.unwrap();
    assert!(g.steps > 0 && g.simulated_time >= 0.5);
    let s = keelsim::report::analyse(&dir).unwrap();
    assert_eq!(s.blocks, 24);
    assert_eq!(s.tetrahedra, 144);
    // 40 mm at 1 mm per record.
    let force = std::fs::read_to_string(dir.join("force.csv")).unwrap();
    assert_eq!(force.lines().count(), 41);
    assert!(
        s.h_m > 0.0 && s.h_delta0_m >= 0.0 && (0.0..1.0).contains(&s.porosity),
        "{s:?}"
    );
    // The indenter pushes into the rubble: the force on it is upward (positive) and F_MAX
    // is positive; τ follows from it by its formula.
    let f_max = s.f_max_n.unwrap();
    assert!(f_max > 0.0);
    if s.h_delta0_m > 0.0 {
        let tau = f_max / (std::f64::consts::PI * 1.0 * s.h_delta0_m);
        assert!((s.tau_delta0_pa.unwrap() - tau).abs() <= 1e-12 * tau);
    }
    assert_eq!(s.cone_buoyancy_n.len(), 3);
    for f in [
        "summary.json",
        "force.svg",
        "field_020mm.csv",
        "field_040mm.svg",
        "keel_bottom_040mm.csv",
        "keel_bottom.svg",
        "failure_angle.csv",
        "failure_angle.svg",
        "side_view.svg",
        "rubble.json",
        "rubble.vtk",
        "punch_000mm.vtk",
        "punch_040mm.vtk",
        "punch.vtk.series",
        "generation.csv",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    // The fine keel-bottom record (every 10 mm up to δ_max here) holds at each field δ the
    // profile the analysis found from that δ's poses: the same points, bins and poses.
    let fine = std::fs::read_to_string(dir.join("bottom_fine.csv")).unwrap();
    let fine = keelsim::experiment::punch::read_fine_bottom(&fine).unwrap();
    let deltas: Vec<f64> = fine.iter().map(|(d, _)| *d).collect();
    assert_eq!(deltas.len(), 4, "{deltas:?}");
    for (k, d) in deltas.iter().enumerate() {
        assert!((d - 0.01 * (k + 1) as f64).abs() < 1e-12, "{deltas:?}");
    }
    for (k, mm) in [(1, "020"), (3, "040")] {
        let at_field = std::fs::read_to_string(dir.join(format!("keel_bottom_{mm}mm.csv"))).unwrap();
        let at_field = keelsim::analysis::BottomProfile::from_csv(&at_field).unwrap();
        assert!(!at_field.r.is_empty());
        assert_eq!(fine[k].1, at_field, "δ = {mm} mm");
    }
    // A folder stored without its poses (as the sweeps commit their small cases) rewrites
    // its report without losing what was found at each field δ.
    let keel_bottom = std::fs::read_to_string(dir.join("keel_bottom.svg")).unwrap();
    let failure_csv = std::fs::read_to_string(dir.join("failure_angle.csv")).unwrap();
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.file_name().unwrap().to_string_lossy().starts_with("poses_delta_") {
            std::fs::remove_file(path).unwrap();
        }
    }
    let again = keelsim::report::analyse(&dir).unwrap();
    assert_eq!(
        serde_json::to_string(&again.at_delta).unwrap(),
        serde_json::to_string(&s.at_delta).unwrap()
    );
    assert!(!again.at_delta.is_empty());
    assert_eq!(
        std::fs::read_to_string(dir.join("failure_angle.csv")).unwrap(),
        failure_csv
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("keel_bottom.svg")).unwrap(),
        keel_bottom
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_generation_resumes_to_the_same_rubble() {
    let straight = tmp("tiny_straight");
    let whole = experiment::start(TINY, "tiny", Plan::Generate, &straight, &Control::default()).unwrap();
    // Interrupt at the first check (the flag is already set), then resume.
    let broken = tmp("tiny_broken");
    let ctl = Control {
        checkpoint_every: Duration::from_secs(3600),
        ..Control::default()
    };
    ctl.interrupt.store(true, Ordering::SeqCst);
    let e = experiment::start(TINY, "tiny", Plan::Generate, &broken, &ctl).unwrap_err();
    assert!(e.to_string().contains("keelsim resume"), "{e}");
    let saved = broken.join("checkpoint.json");
    assert!(saved.exists());
    assert!(
        e.to_string().contains(&saved.display().to_string()),
        "names the file: {e}"
    );
    // A kill while a later checkpoint was being written leaves its unfinished copy beside
    // the complete one; the resume removes it and goes on from the complete one.
    let partial = broken.join("checkpoint.json.partial");
    std::fs::write(&partial, "{\"truncated").unwrap();
    let resumed = experiment::resume(&broken, &Control::default()).unwrap();
    assert!(!partial.exists(), "the unfinished save is removed");
    // The resumed phase reports the totals of both legs.
    assert_eq!(resumed.generation.unwrap().steps, whole.generation.unwrap().steps);
    assert_eq!(resumed.scenario, "tiny");
    let a = std::fs::read_to_string(straight.join("rubble.json")).unwrap();
    let b = std::fs::read_to_string(broken.join("rubble.json")).unwrap();
    // Same state bit for bit (the phase record inside differs only in wall time).
    let (sa, sb): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&a).unwrap(), serde_json::from_str(&b).unwrap());
    assert_eq!(sa["bodies"], sb["bodies"]);
    assert_eq!(sa["time"], sb["time"]);
    let (ga, gb) = (
        std::fs::read_to_string(straight.join("generation.csv")).unwrap(),
        std::fs::read_to_string(broken.join("generation.csv")).unwrap(),
    );
    assert!(ga == gb, "generation.csv differs after resume");
    let _ = std::fs::remove_dir_all(&straight);
    let _ = std::fs::remove_dir_all(&broken);
}

#[test]
fn impossible_scenes_are_refused_before_any_step() {
    let bad = |from: &str, to: &str| -> String {
        let text = TINY.replace(from, to);
        match Scenario::parse(&text, "bad.toml").and_then(|s| s.build("bad.toml").map(|_| ())) {
            Ok(()) => panic!("accepted: {from} → {to}"),
            Err(e) => e.to_string(),
        }
    };
    let e = bad("diameter_m = 1.0", "diameter_m = 4.5");
    assert!(e.contains("indenter.diameter_m") && e.contains("pool.side_m"), "{e}");
    let e = bad("bottom_y_m = -0.05", "bottom_y_m = 0.05");
    assert!(e.contains("δ0"), "{e}");
    let e = bad("blocks = 24", "target_keel_depth_m = 0.04");
    assert!(e.contains("δ0") && e.contains("keel depth"), "{e}");
    let e = bad("side_half_range_m = 0.2", "side_half_range_m = 0.6");
    assert!(e.contains("rubble.side_half_range_m"), "{e}");
    let e = bad("side_mean_m = 0.6", "side_mean_m = 0.0");
    assert!(e.contains("rubble.side_mean_m") && e.contains("> 0"), "{e}");
    let e = bad("side_m = 4.0", "side_m = 0.5");
    assert!(e.contains("pool"), "{e}");
}

/// Start time of the punch recorded in a run folder (s).
fn rec_start(dir: &std::path::Path) -> f64 {
    let rec: keelsim::experiment::ExperimentRecord =
        serde_json::from_str(&std::fs::read_to_string(dir.join("experiment.json")).unwrap()).unwrap();
    rec.punch.unwrap().start_time
}

#[test]
fn an_interrupted_punch_resumes_to_the_same_force_record() {
    let gen = tmp("tiny_gen_for_punch");
    experiment::start(TINY, "tiny", Plan::Generate, &gen, &Control::default()).unwrap();
    let rubble = gen.join("rubble.json");
    // The same rubble punched twice with another μ (as the reference did), once straight
    // and once interrupted after its first step and resumed.
    let plan = Plan::Punch {
        rubble: rubble.clone(),
        friction: Some(0.6),
    };
    let straight = tmp("tiny_punch_straight");
    let rec = experiment::start(TINY, "tiny", plan.clone(), &straight, &Control::default()).unwrap();
    let outcome = rec.punch.unwrap();
    assert_eq!(outcome.friction, 0.6);
    // Where the wall time went: the stages add up to no more than the punch's wall time,
    // and a punch of touching blocks spends some of it in their contacts.
    let stages = outcome.stage_wall_s.expect("the native punch records its stages");
    assert!(stages.block_contacts > 0.0 && stages.total() <= outcome.wall_time_s);
    assert_eq!(outcome.threads, Some(rayon::current_num_threads()));
    let broken = tmp("tiny_punch_broken");
    let ctl = Control {
        checkpoint_every: Duration::from_secs(3600),
        ..Control::default()
    };
    ctl.interrupt.store(true, Ordering::SeqCst);
    assert!(experiment::start(TINY, "tiny", plan, &broken, &ctl).is_err());
    let resumed = experiment::resume(&broken, &Control::default()).unwrap().punch.unwrap();
    let stages = resumed.stage_wall_s.expect("a resumed punch keeps its stages");
    assert!(stages.block_contacts > 0.0 && stages.total() <= resumed.wall_time_s);
    let (a, b) = (
        std::fs::read_to_string(straight.join("force.csv")).unwrap(),
        std::fs::read_to_string(broken.join("force.csv")).unwrap(),
    );
    assert_eq!(a.lines().count(), 41);
    assert!(a == b, "force.csv differs after resume");
    assert_eq!(
        std::fs::read_to_string(straight.join("bottom_fine.csv")).unwrap(),
        std::fs::read_to_string(broken.join("bottom_fine.csv")).unwrap(),
        "bottom_fine.csv differs after resume"
    );
    let start = rec_start(&straight);

    // The same rubble punched with other numerics (a speed–accuracy study): it re-settles
    // with them for punch.resettle_s first, and the summary reports the numerics of the punch.
    let other = TINY
        .replace("dt_s = 2e-4", "dt_s = 1e-4\npenalty_n_m2 = 2e7")
        .replace("[punch]", "[punch]\nresettle_s = 0.1");
    let changed = tmp("tiny_punch_other_numerics");
    let plan = Plan::Punch {
        rubble: rubble.clone(),
        friction: None,
    };
    experiment::start(&other, "tiny", plan, &changed, &Control::default()).unwrap();
    let s = keelsim::report::analyse(&changed).unwrap();
    assert_eq!((s.dt_s, s.penalty_n_m2), (1e-4, 2e7));
    assert!(
        (rec_start(&changed) - (start + 0.1)).abs() < 1e-9,
        "punch started after the re-settling"
    );
    assert_eq!(
        std::fs::read_to_string(changed.join("force.csv"))
            .unwrap()
            .lines()
            .count(),
        41
    );
    for d in [gen, straight, broken, changed] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn generation_only_numerics_are_undone_before_the_rubble_is_saved() {
    // A softer penalty and a 2.5× longer step while the rubble forms; the saved rubble must
    // carry the scenario's own numerics, and a too long generation step is refused.
    let text = TINY.replace(
        "[rubble]",
        "[rubble]\npenalty_n_m2 = 1e6\ndt_s = 5e-4\nresettle_s = 0.1",
    );
    let dir = tmp("tiny_gen_numerics");
    let rec = experiment::start(&text, "tiny", Plan::Generate, &dir, &Control::default()).unwrap();
    let state = keelsim::checkpoint::SavedState::load(&dir.join("rubble.json")).unwrap();
    assert_eq!(state.numerics.dt, 2e-4);
    assert_eq!(state.numerics.penalty, 1e7);
    let g = rec.generation.unwrap();
    assert!(
        g.simulated_time >= 0.5 + 0.1 - 1e-9,
        "generation plus the re-settling: {}",
        g.simulated_time
    );
    let _ = std::fs::remove_dir_all(&dir);
    let too_long = TINY.replace("[rubble]", "[rubble]\ndt_s = 5e-3");
    let e = experiment::start(
        &too_long,
        "tiny",
        Plan::Generate,
        &tmp("tiny_gen_bad"),
        &Control::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("rubble.dt_s") && e.contains("critical time step"), "{e}");
}

#[test]
fn a_rubble_formed_with_exact_contacts_under_a_refreshed_punch_is_the_exact_rubble() {
    // rubble.contact_refresh_m = 0 forms the rubble with exact contacts though the scenario
    // refreshes them, with or without other generation-only numerics (whose re-settle it
    // covers too); the refresh is then switched on without a re-settle, so the saved blocks
    // are those of the exact scenario bit for bit, saved with the refresh on. Formed with
    // the refresh, the same seed gives another rubble (so the comparison can fail).
    let formed = |text: &str, name: &str| {
        let dir = tmp(name);
        let rec = experiment::start(text, "tiny", Plan::Generate, &dir, &Control::default()).unwrap();
        let state = keelsim::checkpoint::SavedState::load(&dir.join("rubble.json")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        (state, rec.generation.unwrap().simulated_time)
    };
    let poses = |s: &keelsim::checkpoint::SavedState| {
        s.bodies
            .iter()
            .map(|b| (b.position, b.orientation, b.velocity))
            .collect::<Vec<_>>()
    };
    for generation_only in ["", "penalty_n_m2 = 1e6\ndt_s = 5e-4\nresettle_s = 0.1"] {
        let exact_text = TINY.replace("[rubble]", &format!("[rubble]\n{generation_only}"));
        let refreshed = exact_text.replace("[numerics]", "[numerics]\ncontact_refresh_m = 1e-4");
        let (exact, t_exact) = formed(&exact_text, "tiny_formed_exact");
        let (held, _) = formed(&refreshed, "tiny_formed_refreshed");
        let (mixed, t_mixed) = formed(
            &refreshed.replace("[rubble]", "[rubble]\ncontact_refresh_m = 0.0"),
            "tiny_formed_exact_under_refresh",
        );
        assert_eq!(mixed.numerics.contact_refresh.tolerance, 1e-4);
        assert_eq!(t_mixed, t_exact, "{generation_only}: no re-settle for the refresh");
        assert!(
            poses(&mixed) == poses(&exact),
            "{generation_only}: the exact rubble, bit for bit"
        );
        assert!(
            poses(&held) != poses(&exact),
            "{generation_only}: the refresh forms another rubble"
        );
    }
}

/// The tiny rubble generated in the folder `name`: (folder, its rubble.json, the μ it formed with).
fn tiny_rubble(name: &str) -> (std::path::PathBuf, std::path::PathBuf, f64) {
    let gen = tmp(name);
    experiment::start(TINY, "tiny", Plan::Generate, &gen, &Control::default()).unwrap();
    let rubble = gen.join("rubble.json");
    let saved_mu = keelsim::checkpoint::SavedState::load(&rubble)
        .unwrap()
        .numerics
        .friction;
    (gen, rubble, saved_mu)
}

#[test]
fn a_rubble_punched_below_its_friction_re_settles_at_the_punch_friction_first() {
    let (gen, rubble, saved_mu) = tiny_rubble("tiny_gen_for_settle");
    assert!(saved_mu > 0.1, "the tiny rubble forms at μ = {saved_mu}");
    let low = Plan::Punch {
        rubble: rubble.clone(),
        friction: Some(0.05),
    };
    // Straight, and interrupted at the settle's first check and resumed: the same record.
    let straight = tmp("tiny_settle_straight");
    let rec = experiment::start(TINY, "tiny", low.clone(), &straight, &Control::default()).unwrap();
    let settle = rec.settle.expect("no re-settle at a μ below the rubble's");
    // (The tiny scene keeps moving to rubble.max_duration_s; the rule is the generation's.)
    assert!(settle.steps > 0 && settle.simulated_time >= 0.5, "{settle:?}");
    let settled = straight.join("settle").join("rubble.json");
    assert_eq!(rec.rubble.as_deref(), Some(settled.as_path()));
    let again = keelsim::checkpoint::SavedState::load(&settled).unwrap();
    assert_eq!(again.numerics.friction, 0.05);
    // The punch starts where the settle ended, and the analysis measures that rubble.
    assert!((rec_start(&straight) - again.time).abs() < 1e-12);
    keelsim::report::analyse(&straight).unwrap();
    let broken = tmp("tiny_settle_broken");
    let ctl = Control {
        checkpoint_every: Duration::from_secs(3600),
        ..Control::default()
    };
    ctl.interrupt.store(true, Ordering::SeqCst);
    let e = experiment::start(TINY, "tiny", low, &broken, &ctl).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("settle") && msg.ends_with(&format!("keelsim resume {}", broken.display())),
        "{msg}"
    );
    let resumed = experiment::resume(&broken, &Control::default()).unwrap().punch.unwrap();
    let stages = resumed.stage_wall_s.expect("a resumed punch keeps its stages");
    assert!(stages.block_contacts > 0.0 && stages.total() <= resumed.wall_time_s);
    let (a, b) = (
        std::fs::read_to_string(straight.join("force.csv")).unwrap(),
        std::fs::read_to_string(broken.join("force.csv")).unwrap(),
    );
    assert!(a == b, "force.csv differs after a resumed settle");

    // The rapier model starts from the same re-settled rubble.
    let cross = tmp("tiny_settle_rapier");
    let plan = Plan::Crosscheck {
        rubble: rubble.clone(),
        friction: Some(0.05),
    };
    let rec = experiment::start(TINY, "tiny", plan, &cross, &Control::default()).unwrap();
    assert_eq!(rec.engine.as_deref(), Some("rapier"));
    let theirs = keelsim::checkpoint::SavedState::load(&cross.join("settle").join("rubble.json")).unwrap();
    assert_eq!(
        serde_json::to_value(&theirs.bodies).unwrap(),
        serde_json::to_value(&again.bodies).unwrap()
    );
    let _ = std::fs::remove_dir_all(&cross);

    // At the rubble's own μ or above, and with the option off, the punch starts from the
    // saved rubble itself.
    for (text, mu) in [
        (TINY.to_string(), saved_mu),
        (
            TINY.replace("[punch]", "[punch]\nsettle_at_lower_friction = false"),
            0.05,
        ),
    ] {
        let d = tmp("tiny_no_settle");
        let plan = Plan::Punch {
            rubble: rubble.clone(),
            friction: Some(mu),
        };
        let rec = experiment::start(&text, "tiny", plan, &d, &Control::default()).unwrap();
        assert!(rec.settle.is_none() && !d.join("settle").exists());
        assert_eq!(rec.rubble.as_deref(), Some(rubble.as_path()));
        let _ = std::fs::remove_dir_all(&d);
    }
    for d in [gen, straight, broken] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn a_rubble_formed_again_at_another_friction_is_punched_at_the_punch_friction() {
    let (gen, rubble, saved_mu) = tiny_rubble("tiny_gen_for_settle_friction");
    assert_eq!(saved_mu, 0.3);
    let punch_at = |text: &str, dir: &std::path::Path| {
        let plan = Plan::Punch {
            rubble: rubble.clone(),
            friction: Some(0.3),
        };
        experiment::start(text, "tiny", plan, dir, &Control::default())
    };
    // Formed again at μ = 0.1, punched at μ = 0.3 (above the settle μ: no re-settle by the
    // default rule would happen here).
    let text = TINY.replace("[punch]", "[punch]\nsettle_friction = 0.1");
    let dir = tmp("tiny_settle_friction");
    let rec = punch_at(&text, &dir).unwrap();
    assert!(rec.settle.is_some(), "no re-settle at punch.settle_friction");
    let settled = keelsim::checkpoint::SavedState::load(&dir.join("settle").join("rubble.json")).unwrap();
    assert_eq!(settled.numerics.friction, 0.1);
    assert_eq!(rec.punch.as_ref().unwrap().friction, 0.3, "the punch runs at punch μ");
    let s = keelsim::report::analyse(&dir).unwrap();
    assert_eq!((s.friction, s.rubble_friction), (0.3, Some(0.1)));
    let _ = std::fs::remove_dir_all(&dir);
    // At the saved rubble's own μ nothing re-settles.
    let same = tmp("tiny_settle_friction_same");
    let rec = punch_at(&TINY.replace("[punch]", "[punch]\nsettle_friction = 0.3"), &same).unwrap();
    assert!(rec.settle.is_none() && !same.join("settle").exists());
    let _ = std::fs::remove_dir_all(&same);
    // The explicit μ and the default rule together are ambiguous; a μ out of range is refused.
    let both = TINY.replace(
        "[punch]",
        "[punch]\nsettle_friction = 0.1\nsettle_at_lower_friction = false",
    );
    let e = punch_at(&both, &tmp("tiny_settle_friction_both"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("punch.settle_friction") && e.contains("punch.settle_at_lower_friction"),
        "{e}"
    );
    let e = punch_at(
        &TINY.replace("[punch]", "[punch]\nsettle_friction = -0.1"),
        &tmp("tiny_settle_friction_bad"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("punch.settle_friction") && e.contains("-0.1"), "{e}");
    let _ = std::fs::remove_dir_all(&gen);
}

#[test]
fn a_saved_rubble_is_punched_with_the_scenario_s_sheet_friction_and_indenter_speed() {
    let gen = tmp("tiny_gen_for_boundaries");
    experiment::start(TINY, "tiny", Plan::Generate, &gen, &Control::default()).unwrap();
    let rubble = gen.join("rubble.json");
    let text = TINY
        .replace("speed_m_s = 0.05", "speed_m_s = 0.025")
        .replace("[sheet]", "[sheet]\nfriction = 0.3");
    // What the punch takes from the scenario rather than from the saved state.
    let sc = Scenario::parse(&text, "tiny").unwrap();
    let mut w = keelsim::checkpoint::SavedState::load(&rubble)
        .unwrap()
        .restore()
        .unwrap();
    let numerics = sc.numerics("tiny").unwrap();
    let changes =
        keelsim::experiment::phase::adopt_boundaries(&mut w, &sc.boundaries("tiny", &numerics).unwrap()).unwrap();
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert!(changes[0].starts_with("sheet: friction 0 → 0.3"), "{changes:?}");
    assert!(
        changes[1].starts_with("indenter: speed 0.05 → 0.025 m/s"),
        "{changes:?}"
    );
    // End to end: at 0.025 m/s (reached after 1 s at 0.025 m/s²) the 40 mm punch takes
    // 1 s + (0.04 − 0.0125) m / 0.025 m/s = 2.1 s; at the saved 0.05 m/s, never reached
    // within 40 mm, it would take √(2 · 0.04 / 0.025) = 1.79 s.
    let dir = tmp("tiny_punch_slow");
    let plan = Plan::Punch {
        rubble: rubble.clone(),
        friction: None,
    };
    let rec = experiment::start(&text, "tiny", plan.clone(), &dir, &Control::default()).unwrap();
    let p = rec.punch.unwrap();
    let simulated = p.steps as f64 * 2e-4;
    // The punch ends at the first step at which δ reaches δ_max, so the duration is exact to
    // a step (2e-4 s); the bound of 0.01 s is loose on purpose and still 30 times smaller
    // than the 0.31 s between the two speeds.
    assert!((simulated - 2.1).abs() < 0.01, "punch lasted {simulated} s");
    // Another pool is not the scene the rubble formed in: refused, naming the boundary.
    let e = experiment::start(
        &TINY.replace("side_m = 4.0", "side_m = 5.0"),
        "tiny",
        plan,
        &tmp("tiny_punch_other_pool"),
        &Control::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("wall") && e.contains("saved"), "{e}");
    for d in [gen, dir] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// `rubble.target_porosity`: the quick scene's rubble formed at μ = 0.3 (η ≈ 0.46) is
/// compacted to η = 0.42 by forming it again at lower μ; the rubble saved is the compacted
/// one, at rest at the μ of its last step, and its keel is measured on it. A target looser
/// than the rubble as formed stops the run naming both; one outside the range the mode
/// accepts is refused before any step.
#[test]
fn a_rubble_is_compacted_to_its_target_porosity_or_the_target_refused() {
    let quick = include_str!("../scenarios/quick.toml");
    assert!(quick.contains("settle_speed_m_s = 0.01") && quick.contains("max_duration_s = 30.0"));
    let text = |target: f64| {
        quick
            .replace(
                "[rubble]\n",
                &format!("[rubble]\nrelease_tries = 20000\ndt_s = 4.0e-4\ntarget_porosity = {target}\nporosity_tolerance = 0.015\n"),
            )
            .replace("settle_speed_m_s = 0.01", "settle_speed_m_s = 0.02")
            .replace("max_duration_s = 30.0", "max_duration_s = 15.0")
    };
    let dir = tmp("compaction");
    let rec = experiment::start(&text(0.42), "quick", Plan::Generate, &dir, &Control::default()).unwrap();
    let c = rec.compaction.expect("a compaction record");
    assert!(c.formed_porosity > 0.42 + 0.015, "formed at η = {}", c.formed_porosity);
    assert!(!c.steps.is_empty() && c.steps.iter().all(|s| s.friction < c.formed_friction));
    assert!((c.porosity - 0.42).abs() <= 0.015, "compacted to η = {}", c.porosity);
    assert_eq!(rec.keel.unwrap().porosity, c.porosity);
    let saved = keelsim::checkpoint::SavedState::load(&dir.join("rubble.json")).unwrap();
    assert_eq!(saved.numerics.friction, c.friction);
    assert_eq!(c.friction, c.steps.last().unwrap().friction);

    // Looser than formed (the tiny rubble, a layer or two, forms at η ≈ 0.15): refused once
    // the rubble has formed, naming what it formed at.
    let loose = TINY.replace("[rubble]\n", "[rubble]\ntarget_porosity = 0.5\n");
    let e = experiment::start(
        &loose,
        "tiny",
        Plan::Generate,
        &tmp("compaction_loose"),
        &Control::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("rubble.target_porosity = 0.5:")
            && e.contains("already denser than the target")
            && e.contains("numerics.friction"),
        "{e}"
    );
    // Outside the range compaction reaches: refused before any step.
    let (lo, hi) = keelsim::scenario::REACHABLE_POROSITY;
    let e = experiment::start(
        &text(hi + 0.05),
        "quick",
        Plan::Generate,
        &tmp("compaction_far"),
        &Control::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("rubble.target_porosity") && e.contains(&format!("[{lo}, {hi}]")),
        "{e}"
    );
    for d in [dir, tmp("compaction_loose"), tmp("compaction_far")] {
        let _ = std::fs::remove_dir_all(&d);
    }
}
