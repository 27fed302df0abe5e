//! Input that does not make sense is refused where it enters, with the file or option named
//! and what is allowed, and the process exits non-zero: command-line values and saved
//! states (the scenario keys are covered by tests/scenario_input.rs).

use keelsim::checkpoint::SavedState;
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

const QUICK_RUBBLE: &str = "validation/rubbles/keel_1p2m/rubble.json";

/// Runs the keelsim binary; returns (exit code, stderr).
fn keelsim(args: &[&str]) -> (Option<i32>, String) {
    let (code, _, err) = keelsim_output(args);
    (code, err)
}

/// Runs the keelsim binary; returns (exit code, stdout, stderr).
fn keelsim_output(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_keelsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the keelsim binary runs");
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code(), text(&out.stdout), text(&out.stderr))
}

#[test]
fn command_line_values_outside_their_range_are_refused() {
    let punch = [
        "punch",
        "scenarios/quick.toml",
        "--rubble",
        QUICK_RUBBLE,
        "--out",
        "/nonexistent/x",
    ];
    for (extra, option, allowed) in [
        (vec!["--friction", "5"], "--friction", "[0, 2]"),
        (vec!["--friction=-0.3"], "--friction", "[0, 2]"),
        (vec!["--friction", "nan"], "--friction", "[0, 2]"),
        (vec!["--threads", "10000"], "--threads", "at most 1024"),
    ] {
        let args: Vec<&str> = punch.iter().copied().chain(extra.iter().copied()).collect();
        let (code, err) = keelsim(&args);
        assert_eq!(code, Some(2), "{extra:?} must be refused: {err}");
        assert!(err.contains(option) && err.contains(allowed), "{extra:?}: {err}");
    }
    // A folder that is not there is named as such, not by a file inside it.
    let (code, err) = keelsim(&["analyse", "/nonexistent/run"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("/nonexistent/run: no such folder"), "{err}");
    for option in ["--repeats", "--steps", "--kernel-samples"] {
        let (code, err) = keelsim(&["bench", "--blocks", option, "0"]);
        assert_eq!(code, Some(2), "bench {option} 0 must be refused: {err}");
        assert!(err.contains(option) && err.contains("at least 1"), "{option}: {err}");
    }
}

/// The quick case's rubble, changed by `edit`, written to a file of its own.
fn edited_state(name: &str, edit: impl Fn(&mut Value)) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(QUICK_RUBBLE);
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut v);
    let out = std::env::temp_dir().join(format!("keelsim_bad_state_{name}_{}.json", std::process::id()));
    std::fs::write(&out, serde_json::to_string(&v).unwrap()).unwrap();
    out
}

#[test]
fn inconsistent_saved_states_are_refused_naming_file_and_field() {
    let good = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(QUICK_RUBBLE);
    SavedState::load(&good).expect("the committed state loads");
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: [(&str, Edit, &str); 5] = [
        (
            "no_boundary_force",
            Box::new(|v| v["boundary_force"] = Value::Array(vec![])),
            "boundary_force",
        ),
        (
            "fixed_length",
            Box::new(|v| v["fixed"] = Value::Array(vec![Value::Bool(true)])),
            "fixed has 1 entries",
        ),
        (
            "shape_index",
            Box::new(|v| v["bodies"][3]["shape"] = 100000.into()),
            "block 3 names shape",
        ),
        (
            "quaternion",
            Box::new(|v| v["bodies"][5]["orientation"] = serde_json::json!([2.0, 0.0, 0.0, 0.0])),
            "block 5's orientation",
        ),
        ("dt", Box::new(|v| v["numerics"]["dt"] = (-1.0).into()), "numerics.dt"),
    ];
    for (name, edit, says) in cases {
        let path = edited_state(name, edit);
        let err = match SavedState::load(&path) {
            Ok(_) => panic!("{name}: the state must be refused"),
            Err(e) => e,
        };
        let _ = std::fs::remove_file(&path);
        assert!(
            err.contains(&path.display().to_string()),
            "{name}: names the file: {err}"
        );
        assert!(err.contains(says), "{name}: says what is wrong ({says}): {err}");
    }
}

#[test]
fn a_punch_from_an_inconsistent_state_exits_non_zero_naming_the_file() {
    let path = edited_state("cli", |v| v["boundary_torque"] = Value::Array(vec![]));
    let out = std::env::temp_dir().join(format!("keelsim_bad_state_out_{}", std::process::id()));
    let p = path.display().to_string();
    let (code, err) = keelsim(&[
        "punch",
        "scenarios/quick.toml",
        "--rubble",
        &p,
        "--out",
        &out.display().to_string(),
        "--quiet",
    ]);
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_dir_all(&out);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&p) && err.contains("boundary_torque"), "{err}");
}

/// `keelsim bench` of one step of the saved state `path` and no packed rubble, with `extra`;
/// returns (exit code, stdout, stderr).
fn one_step_bench(path: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec![
        "bench",
        "--blocks",
        "--kernel-samples",
        "1",
        "--steps",
        "1",
        "--repeats",
        "1",
    ];
    args.extend(["--state", path]);
    args.extend(extra);
    keelsim_output(&args)
}

#[test]
fn a_bench_of_a_state_that_turns_unstable_exits_non_zero_naming_it() {
    let path = edited_state("bench", |v| v["numerics"]["dt"] = 0.05.into());
    let p = path.display().to_string();
    let (code, _, err) = one_step_bench(&p, &[]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&p) && err.contains("unstable"), "{err}");
}

#[test]
fn a_bench_far_field_fixes_the_blocks_beyond_it_and_is_refused_inside_the_indenter() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(QUICK_RUBBLE);
    let state = SavedState::load(&path).unwrap().restore().unwrap();
    // The punch's own far field (`punch.active_radius_m`) of the same state.
    let beyond = |r: f64| {
        keelsim::experiment::punch::far_field_mask(&state, r)
            .iter()
            .filter(|&&f| f)
            .count()
    };
    let setting = keelsim::bench::StateSetting {
        contact_skin: Some(keelsim::world::DEFAULT_CONTACT_SKIN),
        active_radius_m: Some(2.0),
        ..Default::default()
    };
    let w = keelsim::bench::saved_state(&path, &setting).unwrap();
    let b = keelsim::bench::saved_state_timing(&path, w, 0, 1, 1).unwrap();
    assert!(b.fixed > 0 && b.fixed < b.blocks, "{b}");
    assert_eq!(
        b.fixed,
        beyond(2.0),
        "the blocks the punch fixes beyond 2 m of the axis"
    );
    // The quick case's indenter has a radius of 0.95 m.
    let p = path.display().to_string();
    // Refused before anything is timed: not a line of the kernel's timings is printed.
    let (code, printed, err) = one_step_bench(&p, &["--active-radius-m", "0.5"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&p) && err.contains("indenter of radius 0.95 m"), "{err}");
    assert!(printed.is_empty(), "{printed}");
    let (code, err) = keelsim(&["bench", "--blocks", "--state", &p, "--active-radius-m=0"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--active-radius-m") && err.contains("> 0"), "{err}");
}

/// A copy of the committed quick case's run records (no checkpoint) in a folder of its own.
fn finished_run_folder(name: &str) -> PathBuf {
    let from = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/quick_case");
    let dir = std::env::temp_dir().join(format!("keelsim_finished_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["scenario.toml", "plan.json", "experiment.json", "force.csv"] {
        std::fs::copy(from.join(f), dir.join(f)).unwrap();
    }
    dir
}

#[test]
fn resume_refuses_a_finished_run_and_a_damaged_record_and_keeps_their_results() {
    let dir = finished_run_folder("done");
    let force = std::fs::read(dir.join("force.csv")).unwrap();
    let (code, err) = keelsim(&["resume", &dir.display().to_string(), "--quiet"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("the run is finished") && err.contains("nothing to resume"),
        "{err}"
    );
    // A truncated record is not taken for an empty one (which would run the punch again).
    let record = std::fs::read_to_string(dir.join("experiment.json")).unwrap();
    std::fs::write(dir.join("experiment.json"), &record[..record.len() / 2]).unwrap();
    let (code, err) = keelsim(&["resume", &dir.display().to_string(), "--quiet"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("experiment.json") && err.contains("not a keelsim run record"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.join("force.csv")).unwrap(),
        force,
        "force.csv untouched"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The build error of the quick case's scenario with `from` replaced by `to`.
fn quick_with(from: &str, to: &str) -> String {
    let text = include_str!("../scenarios/quick.toml");
    assert!(text.contains(from), "quick.toml has {from}");
    let edited = text.replace(from, to);
    match keelsim::scenario::Scenario::parse(&edited, "q.toml").and_then(|s| s.build("q.toml").map(|_| ())) {
        Ok(()) => panic!("{to}: must be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn scenes_that_make_no_physical_sense_are_refused_before_any_step() {
    let e = match keelsim::scenario::Scenario::parse("", "empty.toml").and_then(|s| s.build("empty.toml")) {
        Ok(_) => panic!("an empty scenario must be refused"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("empty.toml") && e.contains("no blocks"), "{e}");
    let e = quick_with("ice_density_kg_m3 = 920.0", "ice_density_kg_m3 = 1100.0");
    assert!(
        e.contains("physics.ice_density_kg_m3") && e.contains("water_density"),
        "{e}"
    );
    // Block counts past the limit, given or implied, are refused before anything is allocated.
    let limit = keelsim::scenario::MAX_BLOCKS.to_string();
    for (from, to, key) in [
        (
            "target_keel_depth_m = 1.2",
            "target_keel_depth_m = 1.0e6",
            "rubble.target_keel_depth_m",
        ),
        (
            "thickness_m = 0.2",
            "thickness_m = 1e-300",
            "rubble.target_keel_depth_m",
        ),
        ("target_keel_depth_m = 1.2", "blocks = 1000000000", "rubble.blocks"),
    ] {
        let e = quick_with(from, to);
        assert!(e.contains(key) && e.contains(&limit), "{to}: {e}");
    }
}

#[test]
fn a_bad_punch_key_fails_before_the_generation_starts() {
    let text = include_str!("../scenarios/quick.toml").replace("delta_max_m = 0.3", "delta_max_m = -1.0");
    let dir = std::env::temp_dir().join(format!("keelsim_bad_punch_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let (code, err) = keelsim(&[
        "run",
        &file.display().to_string(),
        "--out",
        &out.display().to_string(),
        "--quiet",
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("punch.delta_max_m"), "{err}");
    assert!(!out.join("generation.csv").exists(), "no generation step was taken");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_override_is_held_to_the_rule_of_its_key_and_the_error_names_both() {
    use keelsim::experiment::{setup::Setup, Plan};
    let text = include_str!("../scenarios/quick.toml");
    let punch = |friction| Plan::Punch {
        rubble: QUICK_RUBBLE.into(),
        friction,
    };
    // The library path (a sweep, a resumed run) takes the override through the same rule as
    // `punch.friction`, whoever parsed the command line.
    let err = Setup::resolve(text, "quick.toml", &punch(Some(5.0)))
        .unwrap_err()
        .to_string();
    for part in ["quick.toml", "--friction (for punch.friction)", "5", "[0, 2]"] {
        assert!(err.contains(part), "{part:?} missing from: {err}");
    }
    // A valid override is the punch's μ, and the scenario's own is kept without one.
    let set = Setup::resolve(text, "quick.toml", &punch(Some(0.6))).unwrap();
    assert_eq!(set.punch().friction, Some(0.6));
    let own = Setup::resolve(text, "quick.toml", &punch(None)).unwrap();
    assert_eq!(
        own.punch().friction,
        Some(0.3),
        "scenarios/quick.toml punches at μ = 0.3"
    );
    // What the plan needs must be there: a punch without [punch], a generation without [rubble].
    let no_punch = text.split("[punch]").next().unwrap();
    let err = Setup::resolve(no_punch, "quick.toml", &punch(None))
        .unwrap_err()
        .to_string();
    assert!(err.contains("punch") && err.contains("missing"), "{err}");
    let err = Setup::resolve(no_punch.split("[rubble]").next().unwrap(), "quick.toml", &Plan::Full)
        .unwrap_err()
        .to_string();
    assert!(err.contains("rubble") && err.contains("missing"), "{err}");
}

/// A scene of two 1.1 × 0.2 × 1.1 m boxes, the second's centroid at `second` (m), with
/// `header` (TOML) before them, built: the world and its run settings.
fn two_boxes(header: &str, second: [f64; 3]) -> (keelsim::world::World, keelsim::scenario::RunSettings) {
    let [x, y, z] = second;
    let text = format!(
        "{header}[[blocks]]\nsize_m = [1.1, 0.2, 1.1]\nposition_m = [0.0, 0.0, 0.0]\n[[blocks]]\nsize_m = [1.1, 0.2, 1.1]\nposition_m = [{x:?}, {y:?}, {z:?}]\n"
    );
    keelsim::scenario::Scenario::parse(&text, "two.toml")
        .unwrap()
        .build("two.toml")
        .unwrap()
}

/// Whether any warning of `w` contains `text`.
fn warns(w: &keelsim::world::World, text: &str) -> bool {
    w.warnings.iter().any(|m| m.contains(text))
}

#[test]
fn an_instability_at_a_bad_start_blames_the_start_not_the_time_step() {
    // Two boxes placed half into each other, at a Δt within the estimate.
    let (mut w, settings) = two_boxes("[run]\nsteps = 200\n", [0.0, 0.1, 0.0]);
    assert!(
        warns(&w, "blocks 0 and 1 overlap by more than 0.02 m"),
        "flagged before the run: {:?}",
        w.warnings
    );
    let dir = std::env::temp_dir().join(format!("keelsim_overlap_{}", std::process::id()));
    let e = keelsim::run::run(&mut w, &settings, &dir, None)
        .unwrap_err()
        .to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        e.contains("unstable") && e.contains("start is the likely cause") && e.contains("overlap"),
        "{e}"
    );
}

#[test]
fn blocks_touching_inside_the_pool_raise_no_placement_warning_and_a_block_outside_does() {
    let pool = "[pool]\nside_m = 4.0\n";
    let (w, _) = two_boxes(pool, [0.0, 0.195, 0.0]);
    assert!(!warns(&w, "overlap") && !warns(&w, "outside"), "{:?}", w.warnings);
    let (w, _) = two_boxes(pool, [1.6, 0.5, 0.0]);
    assert!(warns(&w, "block 1 reaches outside the pool"), "{:?}", w.warnings);
}

#[test]
fn a_termination_signal_checkpoints_the_run_like_ctrl_c_even_if_repeated() {
    let dir = std::env::temp_dir().join(format!("keelsim_sigterm_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let child = Command::new(env!("CARGO_BIN_EXE_keelsim"))
        .args([
            "generate",
            "scenarios/quick.toml",
            "--quiet",
            "--out",
            &dir.display().to_string(),
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the generation is stepping (its CSV has rows), then send SIGTERM.
    let csv = dir.join("generation.csv");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 3 {
        assert!(t0.elapsed().as_secs() < 60, "the generation did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // Twice, a moment apart: a batch system's cancel reaches keelsim and its batch shell,
    // which passes it on; the two are one request to stop.
    for _ in 0..2 {
        let kill = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // 75 (EX_TEMPFAIL): stopped with the state saved, as a batch script requeues on.
    assert_eq!(out.status.code(), Some(75), "{err}");
    assert!(err.contains("keelsim resume"), "says how to go on: {err}");
    assert!(keelsim::checkpoint::exists(&dir.join("checkpoint.json")), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Off a terminal (a batch job's log), progress comes as lines: with `--progress-every-s 0`
/// one at each millimetre of the punch, in order, and a last line when the phase ends; with
/// a period far longer than the run (an hour: no line is due before 5 min even at a new
/// percent), only that last line, however loaded the machine.
#[test]
fn off_a_terminal_progress_comes_as_lines_at_a_steady_interval() {
    let dir = std::env::temp_dir().join(format!("keelsim_progress_{}", std::process::id()));
    let run = |extra: &[&str]| {
        let _ = std::fs::remove_dir_all(&dir);
        let out = Command::new(env!("CARGO_BIN_EXE_keelsim"))
            .args(extra)
            .args(["run", "tests/data/tiny_sweep.toml", "--out", &dir.display().to_string()])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{err}");
        err.lines()
            .filter(|l| l.starts_with("keelsim punch ("))
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let lines = run(&["--progress-every-s", "0"]);
    let mm: Vec<u64> = lines
        .iter()
        .map(|l| {
            let at = l.split("): ").nth(1).unwrap().trim_start_matches("ended at ");
            at.split('/').next().unwrap().parse().unwrap()
        })
        .collect();
    assert!(mm.len() >= 30 && mm.windows(2).all(|w| w[0] <= w[1]), "{lines:?}");
    assert!(
        lines.last().unwrap().contains("ended at 30/30 mm (100 %), F = "),
        "{lines:?}"
    );
    let lines = run(&["--progress-every-s", "3600"]);
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(lines[0].contains("ended at 30/30 mm"), "{lines:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run into a folder holding keelsim's files of an earlier run is refused (their records
/// would mix), naming --force; with --force those files go and the user's stay.
#[test]
fn a_run_into_the_folder_of_an_earlier_run_needs_force() {
    let dir = std::env::temp_dir().join(format!("keelsim_force_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |force: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_keelsim"));
        c.args([
            "run",
            "scenarios/raft_demo.toml",
            "--steps",
            "2",
            "--quiet",
            "--out",
            &dir.display().to_string(),
        ]);
        if force {
            c.arg("--force");
        }
        c.current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
    };
    assert!(run(false).status.success());
    std::fs::write(dir.join("notes.md"), "mine").unwrap();
    std::fs::write(dir.join("blocks_000099.vtk"), "stale").unwrap();
    let refused = run(false);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && err.contains("--force") && err.contains("earlier run"),
        "{err}"
    );
    assert!(run(true).status.success());
    assert!(!dir.join("blocks_000099.vtk").exists(), "a stale snapshot was kept");
    assert_eq!(std::fs::read_to_string(dir.join("notes.md")).unwrap(), "mine");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fresh folder for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("keelsim_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A fresh folder holding the tiny scenario as `tiny.toml`.
fn tiny_folder(name: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::write(dir.join("tiny.toml"), include_str!("data/tiny_sweep.toml")).unwrap();
    dir
}

/// A folder holding the tiny scenario (`tiny.toml`) and the manifest `m.toml` of one rubble
/// of it, with `rubble_keys` added to its entry; returns the folder and the manifest's path.
fn tiny_manifest(name: &str, frictions: &str, rubble_keys: &str) -> (PathBuf, String) {
    let dir = tiny_folder(name);
    std::fs::write(
        dir.join("m.toml"),
        format!(
            "name = \"m\"\nfrictions = {frictions}\n[[rubbles]]\nname = \"a\"\nscenario = \"tiny.toml\"\n{rubble_keys}"
        ),
    )
    .unwrap();
    let manifest = dir.join("m.toml").display().to_string();
    (dir, manifest)
}

/// Exit 75 tells a batch script the state is saved and the task can be requeued: a sweep
/// whose case can never succeed (its saved rubble is missing) stops its other jobs but must
/// exit 1, or SLURM would requeue it for ever.
#[test]
fn a_sweep_case_that_fails_for_good_exits_1_not_the_requeue_status() {
    let (dir, manifest) = tiny_manifest(
        "sweep_missing_rubble",
        "[0.1, 0.3]",
        "rubble = \"no_such_rubble.json\"\n",
    );
    let (code, err) = keelsim(&["sweep", &manifest, "--jobs", "2", "--quiet"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("no_such_rubble.json"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Manifest, rubble and variant names become files and folders beside the manifest: one
/// that would reach outside it is refused, naming the key.
#[test]
fn names_that_would_escape_the_manifests_folder_are_refused() {
    let dir = tiny_folder("escaping_names");
    let rubble = "[[rubbles]]\nname = \"a\"\nscenario = \"tiny.toml\"\n";
    for (manifest, key, name) in [
        (
            format!("name = \"../../../tmp/x\"\nfrictions = [0.3]\n{rubble}"),
            "name",
            "../../../tmp/x",
        ),
        (
            "name = \"m\"\nfrictions = [0.3]\n[[rubbles]]\nname = \"../../escape\"\nscenario = \"tiny.toml\"\n"
                .to_string(),
            "[[rubbles]] name",
            "../../escape",
        ),
        (
            format!("name = \"m\"\nfrictions = [0.3]\n{rubble}[[variants]]\nname = \"a/b\"\n"),
            "[[variants]] name",
            "a/b",
        ),
        (format!("name = \"..\"\nfrictions = [0.3]\n{rubble}"), "name", ".."),
        (format!("name = \"\"\nfrictions = [0.3]\n{rubble}"), "name", ""),
    ] {
        std::fs::write(dir.join("m.toml"), &manifest).unwrap();
        let m = dir.join("m.toml").display().to_string();
        for args in [vec!["sweep", &m, "--report-only"], vec!["sweep", &m, "--list"]] {
            let (code, err) = keelsim(&args);
            assert_eq!(code, Some(1), "{name:?} must be refused: {err}");
            assert!(
                err.contains(&format!("{key} = {name:?}")) && err.contains("allowed"),
                "{err}"
            );
        }
    }
    assert!(
        !dir.join("runs").exists() && !dir.join("m.md").exists(),
        "nothing was written"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A punch whose indenter cannot reach δ_max never ends: refused before any step, naming
/// the key, the bound and the simulated time.
#[test]
fn a_punch_that_could_never_end_is_refused_before_any_step() {
    let e = quick_with("speed_m_s = 0.05  ", "speed_m_s = 0.0  ");
    assert!(
        e.contains("indenter.speed_m_s") && e.contains("punch.delta_max_m"),
        "{e}"
    );
    // Beyond the reach of a saved rubble (the quick case's keel is about 1.2 m deep), and of
    // a fresh release, whose blocks only float up from where they start.
    let dir = scratch("endless_punch");
    let text = include_str!("../scenarios/quick.toml").replace("delta_max_m = 0.3", "delta_max_m = 1.0e6");
    let file = dir.join("far.toml");
    std::fs::write(&file, text).unwrap();
    let file = file.display().to_string();
    let out = dir.join("out").display().to_string();
    for args in [
        vec!["punch", &file, "--rubble", QUICK_RUBBLE, "--out", &out, "--quiet"],
        vec!["run", &file, "--out", &out, "--quiet", "--force"],
    ] {
        let (code, err) = keelsim(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        for part in ["punch.delta_max_m", "1000000", "the rubble's reach", "s simulated"] {
            assert!(err.contains(part), "{part:?} missing from: {err}");
        }
        assert!(
            !dir.join("out").join("force.csv").exists() && !dir.join("out").join("generation.csv").exists(),
            "no step was taken"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every section present is checked, whatever the run uses: `[rapier]` in a native run.
#[test]
fn a_bad_rapier_key_is_refused_in_a_native_run() {
    let dir = scratch("bad_rapier");
    for (key, value) in [("substeps", "0"), ("dt_s", "-1.0")] {
        let text = format!(
            "{}\n[rapier]\n{key} = {value}\n",
            include_str!("../scenarios/raft_demo.toml")
        );
        let file = dir.join("r.toml");
        std::fs::write(&file, text).unwrap();
        let out = dir.join("out").display().to_string();
        let (code, err) = keelsim(&[
            "run",
            &file.display().to_string(),
            "--steps",
            "1",
            "--out",
            &out,
            "--quiet",
        ]);
        assert_eq!(code, Some(1), "rapier.{key} = {value}: {err}");
        assert!(err.contains(&format!("rapier.{key}")), "{err}");
        let q = format!(
            "{}\n[rapier]\n{key} = {value}\n",
            include_str!("../scenarios/quick.toml")
        );
        std::fs::write(dir.join("q.toml"), q).unwrap();
        let (code, err) = keelsim(&[
            "punch",
            &format!("{}", dir.join("q.toml").display()),
            "--rubble",
            QUICK_RUBBLE,
            "--out",
            &out,
            "--quiet",
        ]);
        assert_eq!(code, Some(1), "native punch with rapier.{key} = {value}: {err}");
        assert!(err.contains(&format!("rapier.{key}")), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The cluster options go into `#SBATCH` lines: a time limit in none of SLURM's forms, or a
/// name that would start a directive of its own, is refused and no script is written.
#[test]
fn cluster_options_that_would_write_other_directives_are_refused() {
    let (dir, m) = tiny_manifest("slurm_options", "[0.3]", "");
    let scripts = dir.join("slurm").display().to_string();
    for (option, value) in [
        ("--time", "abc"),
        ("--time", "1:2:3:4"),
        ("--account", "a\n#SBATCH --uid=0"),
        ("--partition", "long queue"),
        ("--sbatch", "--mem=8G\n#SBATCH --uid=0"),
    ] {
        let (code, err) = keelsim(&["sweep", &m, "--slurm", &scripts, &format!("{option}={value}")]);
        assert_eq!(code, Some(1), "{option} {value:?}: {err}");
        assert!(err.contains(option) && err.contains("allowed"), "{err}");
        assert!(
            !dir.join("slurm").join("punch.sbatch").exists(),
            "no script was written"
        );
    }
    // The scripts cover the whole manifest: --only would be silently ignored, so it is refused.
    let (code, err) = keelsim(&["sweep", &m, "--slurm", &scripts, "--only", "a"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--only") && err.contains("--slurm"), "{err}");
    let (code, err) = keelsim(&["sweep", &m, "--slurm", &scripts, "--time=1-12:00:00"]);
    assert_eq!(code, Some(0), "{err}");
    let script = std::fs::read_to_string(dir.join("slurm").join("punch.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --time=1-12:00:00\n"), "{script}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--list` lists what `--only` selects, and refuses what it does not know, as a run does.
#[test]
fn the_list_honours_only_and_refuses_an_unknown_name() {
    let dir = tiny_folder("list_only");
    std::fs::write(dir.join("t2.toml"), include_str!("data/t2.toml")).unwrap();
    let m = dir.join("t2.toml").display().to_string();
    let list = |only: &str, stage: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_keelsim"))
            .args(["sweep", &m, "--list", "--stage", stage, "--only", only])
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, _, err) = list("zz", "all");
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("--only zz") && err.contains("no such rubble"), "{err}");
    let (code, out, err) = list("b", "all");
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out, "b/base/0.1/native\nb/base/0.3/native\n");
    let (_, out, _) = list("a/as_saved", "punch");
    assert_eq!(out, "a/as_saved/0.1/native\n");
    let (_, out, _) = list("b/base/0.3", "generate");
    assert_eq!(out, "b\n");
    let _ = std::fs::remove_dir_all(&dir);
}
