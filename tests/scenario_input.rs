//! Scenario files: bad input is refused with the file, the key, the value and what is
//! allowed; the time step is checked against the critical estimate.

use keelsim::scenario::{LoadError, Scenario};

const GOOD: &str = r#"
[run]
steps = 0
[numerics]
dt_s = 1e-4
[sheet]
[[blocks]]
size_m = [1.1, 0.2, 1.1]
position_m = [0.0, -0.1, 0.0]
"#;

fn build_err(text: &str) -> String {
    match Scenario::parse(text, "case.toml").and_then(|s| s.build("case.toml").map(|_| ())) {
        Ok(()) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_good_scenario_builds_and_runs_zero_steps() {
    let sc = Scenario::parse(GOOD, "good.toml").unwrap();
    let (mut w, settings) = sc.build("good.toml").unwrap();
    assert_eq!(settings.steps, 0);
    let dir = std::env::temp_dir().join(format!("keelsim_zero_{}", std::process::id()));
    let out = keelsim::run::run(&mut w, &settings, &dir, None).unwrap();
    assert_eq!(out.records, 1);
    let csv = std::fs::read_to_string(dir.join("blocks.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "header and the initial state");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_keys_are_rejected_with_their_name() {
    let e = build_err(&GOOD.replace("dt_s = 1e-4", "dt_s = 1e-4\ntime_step = 2"));
    assert!(e.contains("case.toml") && e.contains("time_step"), "{e}");
}

#[test]
fn bad_values_name_file_key_value_and_range() {
    let e = build_err(&GOOD.replace("dt_s = 1e-4", "dt_s = -1e-4"));
    assert!(
        e.contains("case.toml") && e.contains("numerics.dt_s") && e.contains("-0.0001") && e.contains("> 0"),
        "{e}"
    );
    let e = build_err(&GOOD.replace("size_m = [1.1, 0.2, 1.1]", "size_m = [1.1, 0.0, 1.1]"));
    assert!(e.contains("blocks[0].size_m[1]") && e.contains("> 0"), "{e}");
    let e = build_err(&format!("{GOOD}\n[numerics2]\n"));
    assert!(e.contains("numerics2"), "{e}");
    let e = build_err(&GOOD.replace(
        "[sheet]",
        "[sheet]\n[pool]\nside_m = 4.0\n[indenter]\ndiameter_m = 4.7\nbottom_y_m = -0.03",
    ));
    assert!(e.contains("indenter.diameter_m") && e.contains("pool.side_m"), "{e}");
    let e = build_err(&GOOD.replace("[sheet]", "[sheet]\n[indenter]\ndiameter_m = 2.0\nbottom_y_m = 0.05"));
    assert!(e.contains("indenter.bottom_y_m") && e.contains("δ0"), "{e}");
    let e = build_err(
        &GOOD
            .replace("friction", "x")
            .replace("dt_s = 1e-4", "dt_s = 1e-4\nfriction = 3.0"),
    );
    assert!(e.contains("numerics.friction") && e.contains("[0, 2]"), "{e}");
    let quick = include_str!("../scenarios/quick.toml");
    let e = build_err(&quick.replace("release_fraction = 0.25", "release_fraction = 0.25\nrelease_tries = 0"));
    assert!(e.contains("rubble.release_tries") && e.contains("1 … 1 000 000"), "{e}");
}

#[test]
fn a_time_step_above_the_estimate_is_refused_unless_overridden() {
    let sc = Scenario::parse(GOOD, "good.toml").unwrap();
    let (w, _) = sc.build("good.toml").unwrap();
    let est = w.critical_step.clone().unwrap().dt;
    let above = GOOD.replace("dt_s = 1e-4", &format!("dt_s = {}", est * 1.01));
    let e = build_err(&above);
    assert!(
        e.contains("numerics.dt_s") && e.contains("critical time step") && e.contains("allow_dt_above_estimate"),
        "{e}"
    );
    let forced = above.replace("[numerics]", "[numerics]\nallow_dt_above_estimate = true");
    let (w, _) = Scenario::parse(&forced, "f.toml").unwrap().build("f.toml").unwrap();
    assert!(w.warnings.iter().any(|m| m.contains("above the critical time step")));
    // Just below the estimate is accepted without a warning.
    let below = GOOD.replace("dt_s = 1e-4", &format!("dt_s = {}", est * 0.99));
    let (w, _) = Scenario::parse(&below, "b.toml").unwrap().build("b.toml").unwrap();
    assert!(w.warnings.is_empty());
}

#[test]
fn the_built_in_scenario_parses_and_builds() {
    let sc = Scenario::default_scenario();
    assert!(
        sc.rubble.is_some() && sc.punch.is_some(),
        "the built-in case is a punch-through"
    );
    let (w, _) = sc.build("default").unwrap();
    assert!(w.bodies.len() > 100);
    let raft = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/raft_demo.toml"
    )))
    .unwrap();
    let (w, s) = raft.build("raft_demo").unwrap();
    assert_eq!(w.bodies.len(), 75);
    assert!(s.steps > 0);
    assert!(matches!(
        Scenario::parse("[run]\nsteps = -1", "x.toml"),
        Err(LoadError::Parse(..))
    ));
}

#[test]
fn an_unstable_run_stops_with_a_message_and_keeps_its_records() {
    // Two blocks pressed 5 mm into each other with Δt forced to 20 × the estimate: the
    // penalty oscillation explodes within a few steps.
    let text = r#"
[run]
steps = 2000
output_interval_s = 0.002
[numerics]
dt_s = 0.009
damping_n_s_m3 = 0.0
allow_dt_above_estimate = true
[[blocks]]
size_m = [1.1, 0.2, 1.1]
position_m = [0.0, 0.0, 0.0]
[[blocks]]
size_m = [1.1, 0.2, 1.1]
position_m = [0.0, 0.195, 0.0]
"#;
    let sc = Scenario::parse(text, "unstable.toml").unwrap();
    let (mut w, settings) = sc.build("unstable.toml").unwrap();
    assert!(!w.warnings.is_empty());
    let dir = std::env::temp_dir().join(format!("keelsim_unstable_{}", std::process::id()));
    let e = keelsim::run::run(&mut w, &settings, &dir, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unstable") && e.contains("dt_s") && e.contains("Records"),
        "{e}"
    );
    let csv = std::fs::read_to_string(dir.join("blocks.csv")).unwrap();
    assert!(csv.lines().count() >= 3, "the records before the blow-up are kept");
    assert!(csv.lines().skip(1).all(|l| l.split(',').all(|v| !v.contains("NaN"))));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_rapier_numerics_name_the_key_and_what_is_allowed() {
    let err = |extra: &str| {
        let text = format!("{GOOD}\n[rapier]\n{extra}\n");
        Scenario::parse(&text, "case.toml")
            .unwrap()
            .rapier_settings("case.toml")
            .unwrap_err()
            .to_string()
    };
    let e = err("friction_model = \"exact\"");
    assert!(e.contains("rapier.friction_model") && e.contains("\"coulomb\""), "{e}");
    let e = err("substeps = 0");
    assert!(e.contains("rapier.substeps") && e.contains("[1, 1000]"), "{e}");
    let e = err("dt_s = -1e-3");
    assert!(e.contains("rapier.dt_s") && e.contains("-0.001"), "{e}");
    let ok = Scenario::parse(&format!("{GOOD}\n[rapier]\nsubsteps = 3\n"), "case.toml")
        .unwrap()
        .rapier_settings("case.toml")
        .unwrap();
    assert_eq!(ok.substeps, 3);
}

#[test]
fn a_far_field_radius_inside_the_indenter_is_refused() {
    let text = |r: f64| {
        GOOD.replace("[sheet]", "[sheet]\n[indenter]\ndiameter_m = 2.0\nbottom_y_m = -0.05")
            + &format!("\n[punch]\nactive_radius_m = {r}\n")
    };
    let settings = |r: f64| {
        Scenario::parse(&text(r), "case.toml")
            .unwrap()
            .punch_settings("case.toml")
    };
    let e = settings(0.8).unwrap_err().to_string();
    assert!(
        e.contains("case.toml")
            && e.contains("punch.active_radius_m")
            && e.contains("0.8")
            && e.contains("indenter radius 1 m"),
        "{e}"
    );
    assert_eq!(settings(3.0).unwrap().unwrap().active_radius, Some(3.0));
}
