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
    for (line, key, allowed) in [
        (
            "contact_refresh_m = -0.0001",
            "numerics.contact_refresh_m",
            "[0, 0.001] m",
        ),
        ("contact_refresh_m = 0.02", "numerics.contact_refresh_m", "[0, 0.001] m"),
        (
            "contact_refresh_max_steps = 0",
            "numerics.contact_refresh_max_steps",
            "[1, 1000]",
        ),
    ] {
        let e = build_err(&GOOD.replace("dt_s = 1e-4", &format!("dt_s = 1e-4\n{line}")));
        let value = line.split(" = ").nth(1).unwrap();
        assert!(
            e.contains(key) && e.contains(allowed) && e.contains(value),
            "{line}: {e}"
        );
    }
    let quick = include_str!("../scenarios/quick.toml");
    let e = build_err(&quick.replace("release_fraction = 0.25", "release_fraction = 0.25\nrelease_tries = 0"));
    assert!(e.contains("rubble.release_tries") && e.contains("1 … 1 000 000"), "{e}");
    let e = build_err(&quick.replace(
        "release_fraction = 0.25",
        "release_fraction = 0.25\ncontact_refresh_m = 0.002",
    ));
    assert!(
        e.contains("rubble.contact_refresh_m") && e.contains("0.002") && e.contains("[0, 0.001] m"),
        "{e}"
    );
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
        GOOD.replace(
            "[sheet]",
            "[sheet]\n[indenter]\ndiameter_m = 2.0\nbottom_y_m = -0.05\nspeed_m_s = 0.05",
        ) + &format!("\n[punch]\nactive_radius_m = {r}\n")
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

#[test]
fn the_fine_keel_bottom_record_defaults_to_250_mm_and_refuses_a_span_past_the_travel() {
    let text = |keys: &str| {
        GOOD.replace(
            "[sheet]",
            "[sheet]\n[indenter]\ndiameter_m = 2.0\nbottom_y_m = -0.05\nspeed_m_s = 0.05",
        ) + &format!("\n[punch]\n{keys}\n")
    };
    let settings = |keys: &str| {
        Scenario::parse(&text(keys), "case.toml")
            .unwrap()
            .punch_settings("case.toml")
    };
    let p = settings("").unwrap().unwrap();
    assert_eq!((p.bottom_profile_interval, p.bottom_profile_until), (0.01, 0.25));
    let p = settings("delta_max_m = 0.1\nfield_deltas_m = [0.1]").unwrap().unwrap();
    assert_eq!(p.bottom_profile_until, 0.1);
    assert_eq!(
        settings("bottom_profile_until_m = 0.0")
            .unwrap()
            .unwrap()
            .bottom_profile_until,
        0.0
    );
    for (keys, key, value, allowed) in [
        (
            "bottom_profile_until_m = 0.8",
            "punch.bottom_profile_until_m",
            "0.8",
            "[0, delta_max_m = 0.7]",
        ),
        (
            "bottom_profile_until_m = -0.1",
            "punch.bottom_profile_until_m",
            "-0.1",
            "[0, delta_max_m",
        ),
        (
            "bottom_profile_interval_m = 0.0",
            "punch.bottom_profile_interval_m",
            "0",
            "> 0",
        ),
    ] {
        let e = settings(keys).unwrap_err().to_string();
        assert!(
            e.contains("case.toml") && e.contains(key) && e.contains(value) && e.contains(allowed),
            "{keys}: {e}"
        );
    }
}

/// The sections of a legacy VTK file keelsim wrote: name → its lines of values.
fn vtk_sections(text: &str) -> std::collections::HashMap<String, Vec<String>> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = std::collections::HashMap::new();
    let cells: usize = lines
        .iter()
        .find_map(|l| l.strip_prefix("CELL_DATA "))
        .unwrap()
        .parse()
        .unwrap();
    for (i, l) in lines.iter().enumerate() {
        let words: Vec<&str> = l.split_whitespace().collect();
        match words.as_slice() {
            ["SCALARS", name, ..] => {
                out.insert(
                    name.to_string(),
                    lines[i + 2..i + 2 + cells].iter().map(|s| s.to_string()).collect(),
                );
            }
            ["VECTORS", name, ..] => {
                out.insert(
                    name.to_string(),
                    lines[i + 1..i + 1 + cells].iter().map(|s| s.to_string()).collect(),
                );
            }
            ["time_s", "1", "1", "double"] => {
                out.insert("time_s".into(), vec![lines[i + 1].to_string()]);
            }
            _ => {}
        }
    }
    out
}

/// The VTK snapshots of a plain run read back for ParaView: one tetrahedron cell per element,
/// and per block its id, the height of its centroid at the first snapshot, its displacement
/// from there, its velocity and the magnitude of its contact force — each equal to what
/// blocks.csv records for the same step (the same numbers, written the same way).
#[test]
fn vtk_snapshots_carry_each_blocks_motion_and_force() {
    let dir = std::env::temp_dir().join(format!("keelsim_vtk_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/raft_demo.toml")).unwrap();
    let mut sc = keelsim::scenario::Scenario::parse(&text, "raft_demo").unwrap();
    sc.run.steps = Some(200);
    sc.run.duration_s = None;
    let (mut w, settings) = sc.build("raft_demo").unwrap();
    keelsim::run::run(&mut w, &settings, &dir, None).unwrap();
    let tets: usize = w.bodies.shape.iter().map(|&s| w.shapes[s as usize].tets.len()).sum();
    let csv = std::fs::read_to_string(dir.join("blocks.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let n = w.bodies.len();
    let (first, last) = (&rows[..n], &rows[rows.len() - n..]);
    let s = vtk_sections(&std::fs::read_to_string(dir.join("blocks_000001.vtk")).unwrap());
    assert_eq!(s["time_s"][0].parse::<f64>().unwrap(), last[0][0]);
    for name in ["block", "y0_m", "displacement_m", "velocity_m_s", "contact_force_n"] {
        assert_eq!(s[name].len(), tets, "{name}");
    }
    // Cell k belongs to block j: the first cell of each block (6 elements to a box here).
    let per_block = tets / n;
    // The check has something to compare: blocks have moved and touch.
    assert!((0..n).any(|j| last[j][4] != first[j][4]) && (0..n).any(|j| last[j][17] != 0.0));
    for j in 0..n {
        let k = j * per_block;
        let v = |name: &str| -> Vec<f64> { s[name][k].split(' ').map(|x| x.parse().unwrap()).collect() };
        assert_eq!(s["block"][k], j.to_string());
        assert_eq!(v("y0_m"), [first[j][4]]);
        let d = v("displacement_m");
        for a in 0..3 {
            assert_eq!(d[a], last[j][3 + a] - first[j][3 + a], "block {j} displacement {a}");
        }
        assert_eq!(v("velocity_m_s"), last[j][10..13]);
        let f = (last[j][16].powi(2) + last[j][17].powi(2) + last[j][18].powi(2)).sqrt();
        assert!((v("contact_force_n")[0] - f).abs() <= 1e-12 * f.max(1.0), "block {j}");
    }
    // The boundaries' surfaces of the same step: polygons (VTK type 7) of every boundary,
    // each carrying the magnitude of the force boundaries.csv records for it.
    let text = std::fs::read_to_string(dir.join("boundaries_000001.vtk")).unwrap();
    let b = vtk_sections(&text);
    let ids: std::collections::BTreeSet<usize> = b["boundary"].iter().map(|x| x.parse().unwrap()).collect();
    assert_eq!(ids, (0..w.boundaries.len()).collect());
    let types = text.split("CELL_TYPES ").nth(1).unwrap();
    assert!(types.lines().skip(1).take(b["boundary"].len()).all(|l| l == "7"));
    let records = std::fs::read_to_string(dir.join("boundaries.csv")).unwrap();
    let last: Vec<Vec<String>> = records
        .lines()
        .rev()
        .take(w.boundaries.len())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    for (cell, k) in b["boundary"].iter().enumerate() {
        let k: usize = k.parse().unwrap();
        let row = last.iter().find(|r| r[2] == w.boundaries[k].name).unwrap();
        let f: Vec<f64> = row[3..6].iter().map(|x| x.parse().unwrap()).collect();
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let got: f64 = b["force_n"][cell].parse().unwrap();
        assert!((got - norm).abs() <= 1e-12 * norm.max(1.0), "boundary {k}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The field names a struct's `Deserialize` asks for: a deserializer that records the list
/// `deserialize_struct` is given, then stops.
fn fields_of<T: serde::de::DeserializeOwned>() -> Vec<&'static str> {
    use serde::de::{self, Visitor};
    struct Names(Vec<&'static str>);
    impl<'de> de::Deserializer<'de> for &mut Names {
        type Error = de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            self.0 = fields.to_vec();
            Err(de::Error::custom("fields recorded"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 u8 u16 u32 u64 f32 f64 char str string bytes byte_buf option unit
            unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
        }
    }
    let mut names = Names(Vec::new());
    let _ = T::deserialize(&mut names);
    names.0
}

/// docs/scenario.md documents every key a scenario may hold, and no other: its tables list
/// exactly the fields of the scenario's schema.
#[test]
fn the_scenario_reference_lists_exactly_the_schemas_keys() {
    use keelsim::scenario::*;
    let tables: Vec<(&str, Vec<&str>)> = vec![
        ("run", fields_of::<RunSpec>()),
        ("physics", fields_of::<PhysicsSpec>()),
        ("numerics", fields_of::<NumericsSpec>()),
        ("pool", fields_of::<PoolSpec>()),
        ("walls", fields_of::<WallSpec>()),
        ("sheet", fields_of::<SheetSpec>()),
        ("indenter", fields_of::<IndenterSpec>()),
        ("blocks", fields_of::<BlockSpec>()),
        ("block_lattice", fields_of::<LatticeSpec>()),
        ("rubble", fields_of::<RubbleSection>()),
        ("punch", fields_of::<PunchSection>()),
        ("rapier", fields_of::<RapierSection>()),
        ("bonds", fields_of::<BondsSection>()),
    ];
    // Every table of the schema is mapped above (a new one must be added, and documented).
    let mut top = fields_of::<Scenario>();
    top.retain(|t| *t != "name");
    let mapped: Vec<&str> = tables.iter().map(|t| t.0).collect();
    assert_eq!(top, mapped);
    let mut schema: Vec<String> = tables
        .iter()
        .flat_map(|(t, fields)| fields.iter().map(move |f| format!("{t}.{f}")))
        .collect();
    schema.push("name".into());
    schema.sort();
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scenario.md")).unwrap();
    let mut documented: Vec<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `")?.split('`').next().map(str::to_string))
        .collect();
    documented.sort();
    assert_eq!(documented, schema);
}

#[test]
fn bad_bond_keys_are_refused_naming_the_key_and_what_is_allowed() {
    let bonded = |keys: &str| format!("{GOOD}[bonds]\nfreeze_at = \"start\"\n{keys}\n");
    for (keys, key, allowed) in [
        ("cohesion_pa = -1.0", "bonds.cohesion_pa", "≥ 0"),
        ("tensile_strength_pa = nan", "bonds.tensile_strength_pa", "≥ 0"),
        ("friction_angle_deg = 90.0", "bonds.friction_angle_deg", "[0, 90)"),
        ("normal_stiffness_n_m3 = 0.0", "bonds.normal_stiffness_n_m3", "> 0"),
        ("area_ratio = 1.5", "bonds.area_ratio", "(0, 1]"),
        ("fraction = -0.1", "bonds.fraction", "[0, 1]"),
        ("softening_energy_j_m2 = 0.0", "bonds.softening_energy_j_m2", "> 0"),
        ("freeze_at = \"later\"", "bonds.freeze_at", "punch_start"),
    ] {
        let text = if key == "bonds.freeze_at" {
            format!("{GOOD}[bonds]\n{keys}\n")
        } else {
            bonded(keys)
        };
        let e = build_err(&text);
        assert!(
            e.contains("case.toml") && e.contains(key) && e.contains(allowed),
            "{keys}: {e}"
        );
    }
    // Freezing at the punch's start needs a punch.
    let e = build_err(&format!("{GOOD}[bonds]\n"));
    assert!(e.contains("bonds.freeze_at") && e.contains("[punch]"), "{e}");
    // Bonds too stiff for the time step are refused with the estimate.
    let e = build_err(&bonded("normal_stiffness_n_m3 = 1e14"));
    assert!(
        e.contains("critical time step") && e.contains("bonds.normal_stiffness_n_m3"),
        "{e}"
    );
    // A good [bonds] on touching blocks freezes them at the start.
    let two = GOOD.replace(
        "position_m = [0.0, -0.1, 0.0]",
        "position_m = [0.0, -0.1, 0.0]\n[[blocks]]\nsize_m = [1.1, 0.2, 1.1]\nposition_m = [0.0, -0.2999, 0.0]",
    );
    let sc = Scenario::parse(&format!("{two}[bonds]\nfreeze_at = \"start\"\n"), "two.toml").unwrap();
    let (w, _) = sc.build("two.toml").unwrap();
    assert_eq!(w.bonds.as_ref().unwrap().bonds.len(), 1);
}

/// Every `.toml` under `dir`, depth first, sorted.
fn toml_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    let mut files = Vec::new();
    for path in entries {
        if path.is_dir() {
            files.extend(toml_files(&path));
        } else if path.extension().is_some_and(|e| e == "toml") {
            files.push(path);
        }
    }
    files
}

#[test]
fn every_shipped_scenario_passes_its_checks() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios"));
    let files = toml_files(dir);
    // The folder ships 12 scenarios; fewer than 10 found means the walk is broken, not that
    // every scenario passed.
    assert!(files.len() >= 10, "{files:?}");
    for path in &files {
        let file = path.display().to_string();
        let sc = Scenario::load(path).unwrap_or_else(|e| panic!("{file}: {e}"));
        let numerics = sc.numerics(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
        sc.physics(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
        sc.boundaries(&file, &numerics)
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        sc.punch_settings(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
        sc.bonds(&file).unwrap_or_else(|e| panic!("{file}: {e}"));
    }
}
