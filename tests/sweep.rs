//! Ensembles (`keelsim sweep`) end to end on tiny scenes: the cross-check (generation, both
//! engines, the report), a reduced Table 2 ensemble and a speed–accuracy study — the
//! machinery that the full-scale ensembles use, kept working in CI.

mod common;

use common::TINY_SWEEP;
use keelsim::experiment::phase::Control;

/// The tiny Table 2 ensemble (two rubbles, μ 0.1 and 0.3, an as-saved variant), also run on a
/// SLURM cluster by tests/slurm/run.sh.
const T2_MANIFEST: &str = include_str!("data/t2.toml");

/// A fresh folder holding the tiny scenario (as `tiny.toml`) and the manifest `text` (as
/// `NAME.toml`); returns the folder and the manifest's path.
fn sweep_folder(name: &str, text: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("keelsim_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tiny.toml"), TINY_SWEEP).unwrap();
    let manifest = dir.join(format!("{name}.toml"));
    std::fs::write(&manifest, text).unwrap();
    (dir, manifest)
}

/// A manifest of one tiny rubble `a` punched at μ = 0.3 with variant `base` and the
/// variants `more` (TOML), for the report `report`.
fn one_rubble_manifest(name: &str, report: &str, header: &str, more: &str) -> String {
    format!(
        "name = \"{name}\"\nreport = \"{report}\"\n{header}frictions = [0.3]\n[[rubbles]]\nname = \"a\"\nscenario = \"tiny.toml\"\n[[variants]]\nname = \"base\"\n{more}"
    )
}

/// The cross-check end to end: the sweep generates the rubble once, punches it with both
/// engines, writes the results table and the report; run again, it keeps what is finished.
#[test]
fn crosscheck_sweep_runs_end_to_end_on_a_tiny_scene() {
    let (dir, manifest) = sweep_folder(
        "tiny_sweep",
        r#"
name = "tiny_sweep"
report = "crosscheck"
frictions = [0.3]
engines = ["native", "rapier"]
[[rubbles]]
name = "r1"
scenario = "tiny.toml"
"#,
    );
    // One engine first: the report says what is missing.
    let one = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &["r1/base/0.3/native".into()]).unwrap();
    assert_eq!(one.len(), 1);
    let report = std::fs::read_to_string(dir.join("tiny_sweep.md")).unwrap();
    assert!(
        report.contains("1 of the manifest's 2 cases are finished") && report.contains("r1/base/0.3/rapier"),
        "{report}"
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 2, &[]).unwrap();
    assert_eq!(done.len(), 2);
    for f in &done {
        let s = &f.summary;
        assert_eq!(s.engine, f.case.engine);
        assert_eq!(s.blocks, 16);
        // 30 mm at 1 mm per record, and a force: the indenter holds blocks down from the start.
        let force = std::fs::read_to_string(f.case.dir.join("force.csv")).unwrap();
        assert_eq!(force.lines().count(), 31, "{}", f.case.dir.display());
        assert!(s.f_max_n.is_some_and(|f| f > 0.0), "{s:?}");
        // The cut-away views, coloured by y₀, as punched and at the field δ.
        for view in ["side_view.svg", "cutaway_030mm.svg"] {
            let svg = std::fs::read_to_string(f.case.dir.join(view)).unwrap();
            assert!(svg.contains("y₀ [m]") && svg.contains("<polygon"), "{view}");
        }
    }
    let rapier = done.iter().find(|f| f.case.engine == "rapier").unwrap();
    assert_eq!(rapier.summary.rapier.unwrap().settle, 0.2);
    let table = std::fs::read_to_string(dir.join("tiny_sweep_results.csv")).unwrap();
    assert_eq!(table.lines().count(), 3);
    let report = std::fs::read_to_string(dir.join("tiny_sweep.md")).unwrap();
    assert!(
        report.contains("| r1 | base | 16 |") && report.contains("rapier / native"),
        "{report}"
    );
    // The ratio of the one pair, and the failure at the last δ (30 mm) from both engines.
    let f_ratio = rapier.summary.f_max_n.unwrap() / done[0].summary.f_max_n.unwrap();
    assert!(report.contains(&format!("| all | 1 | {f_ratio:.3} |")), "{report}");
    assert!(report.contains("| r1 | base | 0.3 | 30 |"), "{report}");
    assert!(dir.join("tiny_sweep_force_r1.svg").exists());

    // A second run reruns nothing.
    let stamp = |f: &keelsim::sweep::Finished| {
        std::fs::metadata(f.case.dir.join("summary.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = done.iter().map(stamp).collect();
    let again = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(again.iter().map(stamp).collect::<Vec<_>>(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reduced Table 2 ensemble: two tiny rubbles (seeds 5 and 6) × μ = 0.1, 0.3, native; the
/// report gives each μ its mean over two runs with a finite confidence interval.
#[test]
fn table2_sweep_reports_means_over_a_tiny_ensemble() {
    let (dir, manifest) = sweep_folder("t2", T2_MANIFEST);
    // In pieces: first one case of rubble "a", then the rest of "a" ("b" is not even
    // generated), then everything.
    let sweep_only = |only: &str| keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[only.to_string()]);
    let cases_of = |done: &[keelsim::sweep::Finished]| {
        done.iter()
            .map(|f| format!("{}/{}/{}", f.case.rubble, f.case.variant, f.case.friction))
            .collect::<Vec<_>>()
    };
    assert_eq!(cases_of(&sweep_only("a/as_saved/0.1").unwrap()), ["a/as_saved/0.1"]);
    assert_eq!(
        cases_of(&sweep_only("a").unwrap()),
        ["a/base/0.1", "a/base/0.3", "a/as_saved/0.1"]
    );
    assert!(!dir.join("runs/b").exists());
    let unknown = sweep_only("c");
    assert!(unknown.is_err_and(|e| e.contains("--only c") && e.contains("a, b")));
    // An entry that selects nothing lists the rubble's cases, in the syntax it takes.
    let none = sweep_only("b/as_saved").unwrap_err();
    assert!(
        none.contains("selects no case") && none.contains("b/base/0.1/native, b/base/0.3/native"),
        "{none}"
    );
    let bad_mu = sweep_only("a/base/low").unwrap_err();
    assert!(bad_mu.contains("\"low\" is not a friction"), "{bad_mu}");
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 5);
    // Two different rubbles: the seed override took effect. At μ = 0.1, below the μ = 0.3 the
    // rubbles formed with, each re-settled first, so its keel is measured on that rubble.
    let run = |rubble: &str, variant: &str, mu: f64| {
        done.iter()
            .find(|f| f.case.rubble == rubble && f.case.variant == variant && f.case.friction == mu)
            .unwrap()
    };
    let h = |rubble: &str, mu: f64| {
        let f = run(rubble, "base", mu);
        assert_eq!(f.summary.settle.is_some(), mu < 0.3, "{:?}", f.case);
        f.summary.h_delta0_m
    };
    assert!(h("a", 0.3) != h("b", 0.3) && h("a", 0.1) != h("b", 0.1));
    // The reference's protocol: the saved rubble punched at μ = 0.1 as it is, so its keel is
    // the one the μ = 0.3 run measured (bitwise: the same state, the same rule).
    let saved = run("a", "as_saved", 0.1);
    assert!(saved.summary.settle.is_none());
    assert_eq!(saved.summary.h_delta0_m, h("a", 0.3));
    let md = std::fs::read_to_string(dir.join("t2.md")).unwrap();
    for mu in ["0.1", "0.3"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {mu} | 2 |")))
            .unwrap_or_else(|| panic!("{md}"));
        assert!(row.contains(" … "), "no confidence interval: {row}");
        // The same mean, with its runs, in the protocols' summary at the top.
        let mean = row.split('|').nth(3).unwrap().trim();
        let glance = md
            .lines()
            .find(|l| l.starts_with("| keelsim's default"))
            .unwrap_or_else(|| panic!("{md}"));
        assert!(
            glance.contains(&format!(" {mean} kPa, ")) && glance.contains("(2 runs)"),
            "{glance}"
        );
    }
    assert!(
        md.contains("re-settled rubble: a at μ 0.1") && md.contains("(re-settle + punch)"),
        "{md}"
    );
    // Its table: μ = 0.1 from the one as-saved run, μ = 0.3 from the two base runs.
    let protocol = md
        .split("## The reference's protocol")
        .nth(1)
        .unwrap_or_else(|| panic!("{md}"));
    assert!(
        protocol.contains("\n| 0.1 | 1 |") && protocol.contains("\n| 0.3 | 2 |"),
        "{protocol}"
    );
    assert!(
        md.contains("| a | 0.1 | as saved (μ 0.3) |") && md.contains("| a | 0.1 | re-settled at μ 0.1 |"),
        "{md}"
    );
    assert!(md.contains("μ 0.1 as saved: "), "{md}");
    for p in ["t2_fmax_h.svg", "t2_tau_h.svg", "t2_tau_porosity.svg", "t2_results.csv"] {
        assert!(dir.join(p).exists(), "{p}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rubble formed again at μ = 0.1 and punched at μ = 0.3 re-settles exactly as the μ = 0.1
/// punch of the same rubble did, so the sweep copies that re-settled rubble rather than
/// computing it again; the copy gives the punch bit for bit what computing it gives, and a
/// case whose scene differs outside `[punch]` (here the sheet's friction) computes its own.
/// The report sets the μ = 0.3 punch of the rubble formed at 0.1 beside the μ = 0.3 punch of
/// the rubble as it formed, with the change of τ_δ0 between them.
#[test]
fn a_re_settle_that_another_case_already_ran_is_reused() {
    let (dir, manifest) = sweep_folder(
        "reuse",
        r#"
name = "reuse"
report = "table2"
frictions = [0.1, 0.3]
[[rubbles]]
name = "a"
scenario = "tiny.toml"
[[variants]]
name = "base"
[[variants]]
name = "formed"
frictions = [0.3]
overrides = { punch = { settle_friction = 0.1 } }
[[variants]]
name = "formed_sheet"
frictions = [0.3]
overrides = { punch = { settle_friction = 0.1 }, sheet = { friction = 0.3 } }
"#,
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 4);
    let (base, as_formed, formed, sheet) = (&done[0], &done[1], &done[2], &done[3]);
    assert_eq!(
        (base.case.friction, as_formed.case.friction, formed.case.friction),
        (0.1, 0.3, 0.3)
    );
    assert_eq!(as_formed.summary.rubble_friction, Some(0.3));
    assert_eq!(
        formed.summary.settle_reused_from.as_deref(),
        Some(base.case.dir.display().to_string().as_str())
    );
    assert_eq!(formed.summary.rubble_friction, Some(0.1));
    assert!(sheet.summary.settle.is_some() && sheet.summary.settle_reused_from.is_none());
    // The same case computed on its own, without a donor.
    let alone = dir.join("alone");
    let text = std::fs::read_to_string(formed.case.dir.join("scenario.toml")).unwrap();
    let plan: keelsim::experiment::Plan =
        serde_json::from_str(&std::fs::read_to_string(formed.case.dir.join("plan.json")).unwrap()).unwrap();
    keelsim::experiment::start(&text, "alone", plan, &alone, &Control::default()).unwrap();
    let bodies = |d: &std::path::Path| {
        let s = keelsim::checkpoint::SavedState::load(&d.join("settle").join("rubble.json")).unwrap();
        serde_json::to_string(&s.bodies).unwrap()
    };
    assert!(
        bodies(&alone) == bodies(&formed.case.dir),
        "the re-settle computed differs from the copy"
    );
    let force = |d: &std::path::Path| std::fs::read_to_string(d.join("force.csv")).unwrap();
    assert!(
        force(&alone) == force(&formed.case.dir),
        "the punch of the copy differs"
    );
    // The report's protocol of every μ on the rubble formed at μ = 0.1: the base run at 0.1
    // and one run at 0.3 (the first variant's), and the compute table says what was copied.
    let md = std::fs::read_to_string(dir.join("reuse.md")).unwrap();
    let formed_table = md
        .split("## Every μ on the rubble formed at μ = 0.1")
        .nth(1)
        .unwrap_or_else(|| panic!("{md}"));
    assert!(
        formed_table.contains("\n| 0.1 | 1 |") && formed_table.contains("\n| 0.3 | 1 |"),
        "{formed_table}"
    );
    assert!(formed_table.contains("`formed`") && !formed_table.contains("`formed_sheet`"));
    // Beside the same rubble punched at μ = 0.3 as it formed: the change that formation makes.
    let change = keelsim::sweep::percent(keelsim::stats::relative_change(
        formed.summary.tau_delta0_pa,
        as_formed.summary.tau_delta0_pa,
    ));
    let pair = formed_table
        .lines()
        .find(|l| l.starts_with("| a | 0.3 | 0.3 |"))
        .unwrap_or_else(|| panic!("no pair row: {formed_table}"));
    assert!(pair.contains(&format!("| {change} |")), "{pair}");
    assert!(
        formed_table.contains(&format!("over 1 pair on 1 rubble: {change}")),
        "{formed_table}"
    );
    assert!(md.contains("the re-settle copied from"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A punch that starts from a re-settle the sweep copied, interrupted and resumed, is still
/// measured on the re-settled rubble: its keel is the one the donor (the base run at μ = 0.1,
/// punched on the same re-settled rubble) measured, to the last bit. The donor's rubble is
/// kept compressed, as a full-scale one is.
#[test]
fn a_punch_on_a_copied_re_settle_resumes_on_that_rubble() {
    let header = "name = \"resume_copy\"\nreport = \"none\"\nfrictions = [0.1, 0.3]\n[[rubbles]]\nname = \"a\"\nscenario = \"tiny.toml\"\n[[variants]]\nname = \"base\"\nfrictions = [0.1]\n";
    let (dir, manifest) = sweep_folder("resume_copy", header);
    let donor = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(donor.len(), 1);
    // The donor's re-settled rubble compressed, as keelsim keeps a full-scale one
    // (`rubble.json.gz`): the copy must read and carry that form too.
    let settled = donor[0].case.dir.join("settle/rubble.json");
    let mut gz = flate2::write::GzEncoder::new(
        std::fs::File::create(keelsim::checkpoint::compressed(&settled)).unwrap(),
        flate2::Compression::default(),
    );
    std::io::Write::write_all(&mut gz, &std::fs::read(&settled).unwrap()).unwrap();
    gz.finish().unwrap();
    std::fs::remove_file(&settled).unwrap();
    let formed =
        "[[variants]]\nname = \"formed\"\nfrictions = [0.3]\noverrides = { punch = { settle_friction = 0.1 } }\n";
    std::fs::write(&manifest, format!("{header}{formed}")).unwrap();
    let ctl = Control {
        checkpoint_every: std::time::Duration::from_secs(3600),
        ..Control::default()
    };
    ctl.interrupt.store(true, std::sync::atomic::Ordering::SeqCst);
    let e = keelsim::sweep::run(&manifest, &ctl, true, 1, &[]).unwrap_err();
    let case = dir.join("runs/a/native-formed-mu0p30");
    assert!(keelsim::checkpoint::exists(&case.join("checkpoint.json")), "{e}");
    assert!(
        case.join("settle/reused_from.txt").exists(),
        "the re-settle was not copied: {e}"
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    let resumed = done.iter().find(|f| f.case.variant == "formed").unwrap();
    let s = &resumed.summary;
    assert!(
        s.settle.is_some() && s.rubble_friction == Some(0.1),
        "{:?}",
        s.rubble_friction
    );
    assert_eq!(
        (s.h_delta0_m, s.porosity),
        (donor[0].summary.h_delta0_m, donor[0].summary.porosity)
    );
    // A record as keelsim wrote it before this was mended (no re-settle, the saved rubble as
    // the punch's): `keelsim analyse` recovers the re-settle and measures the same keel.
    let path = case.join("experiment.json");
    let mut record: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    record["settle"] = serde_json::Value::Null;
    record["rubble"] = serde_json::json!(dir.join("runs/a/generate/rubble.json"));
    std::fs::write(&path, record.to_string()).unwrap();
    let again = keelsim::report::analyse(&case).unwrap();
    assert_eq!((again.h_delta0_m, again.tau_delta0_pa), (s.h_delta0_m, s.tau_delta0_pa));
    assert!(std::fs::read_to_string(&path).unwrap().contains("settle/rubble.json"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// An interrupted sweep stops with the case in progress saved and says how to go on; run
/// again, it resumes that case and finishes the ensemble.
#[test]
fn an_interrupted_sweep_says_how_to_go_on_and_resumes() {
    let (dir, manifest) = sweep_folder("stop", &one_rubble_manifest("stop", "none", "", ""));
    let ctl = Control {
        checkpoint_every: std::time::Duration::from_secs(3600),
        ..Control::default()
    };
    // The rubble first (where the sweep keeps it), so that the interruption falls in the punch.
    let generate = dir.join("runs/a/generate");
    keelsim::experiment::start(
        &std::fs::read_to_string(dir.join("tiny.toml")).unwrap(),
        "tiny",
        keelsim::experiment::Plan::Generate,
        &generate,
        &Control::default(),
    )
    .unwrap();
    ctl.interrupt.store(true, std::sync::atomic::Ordering::SeqCst);
    let e = keelsim::sweep::run(&manifest, &ctl, true, 1, &[]).unwrap_err();
    assert!(e.contains("run the same sweep again"), "{e}");
    let case = dir.join("runs/a/native-base-mu0p30");
    assert!(keelsim::checkpoint::exists(&case.join("checkpoint.json")), "{e}");
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 1);
    assert!(!keelsim::checkpoint::exists(&case.join("checkpoint.json")));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two sweeps never run one case folder: a case whose lock names a running process (here
/// this test's own) is skipped with that process named, the lock of a process that no longer
/// runs is taken over, and a generation held by another sweep stops this one with a message.
#[test]
fn a_case_another_sweep_runs_is_skipped_and_a_stale_lock_taken_over() {
    use keelsim::sweep::CASE_LOCK;
    let (dir, manifest) = sweep_folder("lk", &one_rubble_manifest("lk", "none", "", ""));
    let sweep = || keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]);
    let me = std::process::id();
    // No process has a pid above the kernel's pid_max (at most 2^22): a stale lock.
    let gone = 4_294_967_294_u32;
    let lock = |folder: &std::path::Path, pid: u32| {
        std::fs::create_dir_all(folder).unwrap();
        std::fs::write(folder.join(CASE_LOCK), format!("{pid}\n")).unwrap();
    };
    let generate = dir.join("runs/a/generate");
    let case = dir.join("runs/a/native-base-mu0p30");
    lock(&generate, me);
    let e = sweep().unwrap_err();
    assert!(
        e.contains("the generation in") && e.contains(&format!("process {me}")),
        "{e}"
    );
    lock(&generate, gone);
    lock(&case, me);
    let skipped = sweep().unwrap();
    assert!(skipped.is_empty() && !case.join("summary.json").exists());
    assert!(!generate.join(CASE_LOCK).exists(), "the generation's lock is released");
    lock(&case, gone);
    assert_eq!(sweep().unwrap().len(), 1);
    assert!(!case.join(CASE_LOCK).exists(), "the case's lock is released");
    let _ = std::fs::remove_dir_all(&dir);
}

/// On a file system shared by the nodes of a cluster, a lock written on another host cannot
/// be judged by its process id: it is held while its holder renews it, whatever process runs
/// here under that number, and taken over (saying so) only once its lease has run out.
#[test]
fn a_lock_of_another_host_is_held_until_its_lease_runs_out() {
    use keelsim::sweep::{lock::LEASE_S, CASE_LOCK};
    let (dir, manifest) = sweep_folder("lh", &one_rubble_manifest("lh", "none", "", ""));
    let sweep = || keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]);
    let case = dir.join("runs/a/native-base-mu0p30");
    std::fs::create_dir_all(&case).unwrap();
    let path = case.join(CASE_LOCK);
    // A process number that runs on this host: this test's own.
    let text = format!(
        "host = \"another-node\"\npid = {}\nstarted_unix_s = 1\n",
        std::process::id()
    );
    std::fs::write(&path, &text).unwrap();
    assert!(
        sweep().unwrap().is_empty(),
        "a renewed lock of another host was taken over"
    );
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        text,
        "the lock is left as it was"
    );
    let expired = std::time::SystemTime::now() - std::time::Duration::from_secs(LEASE_S + 60);
    std::fs::File::options()
        .write(true)
        .open(&path)
        .unwrap()
        .set_modified(expired)
        .unwrap();
    assert_eq!(sweep().unwrap().len(), 1);
    assert!(!path.exists(), "the case's lock is released");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A job array runs line N of `--list` as task N: the lines name every case once, in the
/// manifest's order, in the form `--only` takes; the generate stage makes only rubbles, and
/// the punch stage refuses to generate one.
#[test]
fn the_list_names_each_case_once_and_the_stages_split_the_work() {
    use keelsim::sweep::{list, run_stage, Stage};
    let (dir, manifest) = sweep_folder("st", T2_MANIFEST);
    let cases = list(&manifest, Stage::Punch, &[]).unwrap();
    assert_eq!(
        cases,
        [
            "a/base/0.1/native",
            "a/base/0.3/native",
            "a/as_saved/0.1/native",
            "b/base/0.1/native",
            "b/base/0.3/native"
        ]
    );
    assert_eq!(list(&manifest, Stage::Generate, &[]).unwrap(), ["a", "b"]);
    let ctl = Control::default();
    let only = |o: &str| vec![o.to_string()];
    let e = run_stage(&manifest, &ctl, true, 1, &only(&cases[1]), Stage::Punch).unwrap_err();
    assert!(
        e.contains("not generated yet") && e.contains("--stage generate --only a"),
        "{e}"
    );
    assert!(run_stage(&manifest, &ctl, true, 1, &only("a"), Stage::Generate)
        .unwrap()
        .is_empty());
    assert!(keelsim::checkpoint::exists(&dir.join("runs/a/generate/rubble.json")));
    assert!(!dir.join("runs/a/native-base-mu0p30").exists() && !dir.join("runs/b").exists());
    let done = run_stage(&manifest, &ctl, true, 1, &only(&cases[1]), Stage::Punch).unwrap();
    assert_eq!(
        done.iter().map(|f| f.case.selection()).collect::<Vec<_>>(),
        [cases[1].clone()]
    );
    let e = run_stage(&manifest, &ctl, true, 1, &only("a/base/0.3/bullet"), Stage::Punch).unwrap_err();
    assert!(e.contains("engine \"bullet\""), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two sweeps at once on different cases of one rubble: each writes the results table from
/// the run folders, so whichever writes it last lists both cases (it used to list only the
/// cases finished when it started and its own, dropping the other's).
#[test]
fn two_sweeps_at_once_each_write_every_finished_case() {
    let (dir, manifest) = sweep_folder(
        "two",
        "name = \"two\"\nfrictions = [0.3, 0.45, 0.6]\n[[rubbles]]\nname = \"a\"\nscenario = \"tiny.toml\"\n",
    );
    let sweep = |only: &str| keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[only.to_string()]);
    // The rubble and one case first (a generation held by one sweep stops the other).
    assert_eq!(sweep("a/base/0.3").unwrap().len(), 1);
    let (x, y) = std::thread::scope(|s| {
        let x = s.spawn(|| sweep("a/base/0.45"));
        let y = s.spawn(|| sweep("a/base/0.6"));
        (x.join().unwrap().unwrap(), y.join().unwrap().unwrap())
    });
    // The one that finished second has read the other's summary.
    assert_eq!(x.len().max(y.len()), 3);
    let table = std::fs::read_to_string(dir.join("two_results.csv")).unwrap();
    assert_eq!(table.lines().count(), 1 + 3, "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A speed–accuracy study on the tiny rubble: the base numerics against a halved Δt and a
/// fixed far field; the report measures the error against the finer variant and picks by its
/// rule.
#[test]
fn tradeoff_sweep_measures_error_and_cost_on_a_tiny_rubble() {
    let (dir, manifest) = sweep_folder(
        "to",
        &one_rubble_manifest(
            "to",
            "tradeoff",
            // Bounds far below any change of the numerics: only the reference is within
            // them, and the report names each other variant beyond them with its worst run.
            "reference_variant = \"dt_half\"\nquick_look_error = 1e-9\npaper_error = 1e-9\n",
            r#"
[[variants]]
name = "dt_half"
overrides = { numerics = { dt_s = 1.0e-4 }, punch = { resettle_s = 0.05 } }
[[variants]]
name = "active_0p8m"
overrides = { punch = { active_radius_m = 0.8 } }
[[variants]]
name = "slip_2e-3"
overrides = { numerics = { slip_epsilon_m_s = 2.0e-3 }, punch = { resettle_s = 0.05 } }
"#,
        ),
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 4);
    assert_eq!(done[1].summary.dt_s, 1e-4);
    assert_eq!(done[0].summary.slip_epsilon_m_s, 1e-3);
    assert_eq!(done[3].summary.slip_epsilon_m_s, 2e-3);
    // The far field: some of the 16 blocks (centroids beyond 0.8 m of the axis in a 3 m
    // pool) held fixed, the others moving; the kernel's work is counted in both. (Whether
    // it is smaller depends on the scene: here the few moving blocks are pressed harder into
    // the fixed ones, so the remaining contacts clip more.)
    let (full, far) = (
        done[0].summary.punch.as_ref().unwrap(),
        done[2].summary.punch.as_ref().unwrap(),
    );
    assert!(far.fixed_blocks > 0 && far.fixed_blocks < 16, "{far:?}");
    assert_eq!(full.fixed_blocks, 0);
    assert!(far.element_pair_tests > 0 && full.element_pair_tests > 0);
    let md = std::fs::read_to_string(dir.join("to.md")).unwrap();
    let row = md
        .lines()
        .find(|l| l.starts_with("| a | dt_half |"))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(row.contains("+0.0 %"), "the reference against itself: {row}");
    let slip = md
        .lines()
        .find(|l| l.starts_with("| a | slip_2e-3 |"))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(slip.contains("| 2e-3 |"), "v_ε column: {slip}");
    assert!(md.contains("- quick look: `a / dt_half` ("), "{md}");
    let quick = md.lines().find(|l| l.starts_with("- quick look:")).unwrap();
    let (_, beyond) = quick
        .split_once("; beyond the bound: ")
        .unwrap_or_else(|| panic!("{quick}"));
    for v in ["base", "active_0p8m", "slip_2e-3"] {
        // Each variant with its own worst run: "`v` (X.X % on a at μ = 0.3)".
        let (_, after) = beyond
            .split_once(&format!("`{v}` ("))
            .unwrap_or_else(|| panic!("{v}: {quick}"));
        let entry = after.split(')').next().unwrap();
        assert!(entry.ends_with(" % on a at μ = 0.3"), "{v}: {entry}");
    }
    assert!(dir.join("to_cost.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A control variant (the reference's Δt changed by a rounding's worth, so that it re-settles
/// as a tier does) is tabled and its error listed as the scatter to read the tiers against,
/// but never picked, though with these bounds it is within both and as cheap as the reference.
#[test]
fn tradeoff_report_lists_a_control_but_never_picks_it() {
    let (dir, manifest) = sweep_folder(
        "tc",
        &one_rubble_manifest(
            "tc",
            "tradeoff",
            "quick_look_error = 0.9\npaper_error = 0.9\n",
            r#"
[[variants]]
name = "resettled"
control = true
overrides = { numerics = { dt_s = 2.0000001e-4 }, punch = { resettle_s = 0.05 } }
"#,
        ),
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 2);
    assert_eq!(done[1].summary.dt_s, 2.0000001e-4);
    let md = std::fs::read_to_string(dir.join("tc.md")).unwrap();
    assert!(md.lines().any(|l| l.starts_with("| a | resettled |")), "{md}");
    for line in md
        .lines()
        .filter(|l| l.starts_with("- quick look:") || l.starts_with("- paper:"))
    {
        assert!(line.contains("`a / base`") && !line.contains("resettled"), "{line}");
    }
    let controls = md
        .lines()
        .find(|l| l.starts_with("- controls, never picked"))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(
        controls.contains("`resettled` ") && controls.ends_with(" on a at μ = 0.3"),
        "{controls}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Modelling choices (`report = "sensitivity"`): the sheet's μ and the indenter speed of a
/// punch scenario reach the punch of a saved rubble (they used to come from the saved state,
/// which gave the base run's numbers bit for bit), and the report measures them against base.
#[test]
fn sensitivity_sweep_changes_the_scene_of_a_saved_rubble_against_base() {
    let (dir, manifest) = sweep_folder(
        "se",
        &one_rubble_manifest(
            "se",
            "sensitivity",
            "",
            r#"
[[variants]]
name = "sheet_mu"
overrides = { sheet = { friction = 0.3 } }
[[variants]]
name = "speed_25mm"
overrides = { indenter = { speed_m_s = 0.025 } }
"#,
        ),
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 3);
    let (base, sheet, slow) = (&done[0].summary, &done[1].summary, &done[2].summary);
    assert_eq!((base.sheet_friction, sheet.sheet_friction), (0.0, 0.3));
    assert_eq!((base.indenter_speed_m_s, slow.indenter_speed_m_s), (0.05, 0.025));
    assert!(sheet.f_max_n != base.f_max_n, "the sheet's μ did not reach the punch");
    // The same 30 mm take longer at 25 mm/s: 1 s to reach it, then 0.0175 m at 0.025 m/s
    // (1.7 s), against √(2 · 0.03 / 0.025) = 1.549 s at 50 mm/s (never reached in 30 mm);
    // exact to a step, and 0.01 s is 15 times smaller than the difference.
    let steps = |s: &keelsim::report::Summary| s.punch.as_ref().unwrap().steps as f64 * s.dt_s;
    assert!((steps(slow) - 1.7).abs() < 0.01 && (steps(base) - 1.549).abs() < 0.01);
    let md = std::fs::read_to_string(dir.join("se.md")).unwrap();
    let row = |v: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("| a | 0.3 | {v} |")))
            .unwrap_or_else(|| panic!("no row {v}: {md}"))
            .to_string()
    };
    assert!(row("base").contains("+0.0 %"), "base against itself: {}", row("base"));
    assert!(row("sheet_mu").contains("| 0.3 | 50 |"), "{}", row("sheet_mu"));
    assert!(row("speed_25mm").contains("| 0 | 25 | 30 |"), "{}", row("speed_25mm"));
    assert!(md.contains("| sheet_mu | 1 |"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The kernel comparison on one tiny rubble: a variant that runs the base case again with the
/// same kernel gives bitwise the same punch, so every difference is exactly zero and the
/// report finds it within the bound.
#[test]
fn kernel_sweep_sets_a_rerun_beside_its_base_and_judges_it() {
    let (dir, manifest) = sweep_folder(
        "ke",
        &one_rubble_manifest("ke", "kernel", "", "[[variants]]\nname = \"again\"\n"),
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 2);
    assert_eq!(done[0].summary.f_max_n, done[1].summary.f_max_n);
    let md = std::fs::read_to_string(dir.join("ke.md")).unwrap();
    let again = md
        .lines()
        .find(|l| l.starts_with("| a | 0.3 | again |"))
        .unwrap_or_else(|| panic!("no rerun row: {md}"));
    assert_eq!(again.matches("+0.000 %").count(), 4, "{again}");
    assert!(again.contains("| 0.00e0 | 0.00e0 |"), "{again}");
    assert!(
        md.contains("Runs compared: 1;") && md.contains("within the bound"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Generations only (`report = "rubbles"`): two tiny seeds at the scenario's Δt and one of them
/// again with a generation-only Δt; the report tabulates each keel, groups them by generation
/// numerics and sets the seed's change beside the groups' spread.
#[test]
fn rubbles_sweep_generates_and_compares_generation_numerics() {
    let (dir, manifest) = sweep_folder(
        "gen",
        r#"
name = "gen"
report = "rubbles"
frictions = []
[[rubbles]]
name = "s5"
scenario = "tiny.toml"
[[rubbles]]
name = "s6"
scenario = "tiny.toml"
overrides = { rubble = { seed = 6 } }
[[rubbles]]
name = "s5_dt3"
scenario = "tiny.toml"
overrides = { rubble = { dt_s = 3.0e-4 } }
"#,
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert!(done.is_empty(), "no punches");
    let csv = std::fs::read_to_string(dir.join("gen_results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    let md = std::fs::read_to_string(dir.join("gen.md")).unwrap();
    assert!(
        md.contains("| 2e-4 | 1e7 | 400 | 2 |") && md.contains("| 3e-4 | 1e7 | 400 | 1 |"),
        "{md}"
    );
    assert!(md.contains("seed by seed (1 seed;"), "{md}");
    // Each generation folder keeps its keel in experiment.json.
    let rec = std::fs::read_to_string(dir.join("runs/s6/generate/experiment.json")).unwrap();
    assert!(rec.contains("\"porosity\""), "{rec}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// What sets the porosity (`report = "porosity"`): two tiny seeds released at 0.1 m/s and two
/// at 0.5 m/s. The report groups them by setting, names the changed key, draws
/// η against it, and `--report-only` rewrites it byte for byte.
#[test]
fn porosity_sweep_groups_rubbles_by_the_settings_they_change() {
    let (dir, manifest) = sweep_folder(
        "poro",
        r#"
name = "poro"
report = "porosity"
frictions = []
[[rubbles]]
name = "s5"
scenario = "tiny.toml"
overrides = { rubble = { release_speed_m_s = 0.1 } }
[[rubbles]]
name = "s6"
scenario = "tiny.toml"
overrides = { rubble = { seed = 6, release_speed_m_s = 0.1 } }
[[rubbles]]
name = "fast5"
scenario = "tiny.toml"
overrides = { rubble = { release_speed_m_s = 0.5 } }
[[rubbles]]
name = "fast6"
scenario = "tiny.toml"
overrides = { rubble = { seed = 6, release_speed_m_s = 0.5 } }
"#,
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert!(done.is_empty(), "no punches");
    let md = std::fs::read_to_string(dir.join("poro.md")).unwrap();
    assert!(md.contains("| base | 2 | 0."), "{md}");
    assert!(md.contains("| rubble.release_speed_m_s = 0.5 | 2 | 0."), "{md}");
    // The η of each rubble, as its generation folder measured it, and the group's mean.
    let eta = |r: &str| -> f64 {
        let rec: keelsim::experiment::ExperimentRecord = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("runs/{r}/generate/experiment.json"))).unwrap(),
        )
        .unwrap();
        rec.keel.unwrap().porosity
    };
    let fast = (eta("fast5") + eta("fast6")) / 2.0;
    let line = md
        .lines()
        .find(|l| l.starts_with("`rubble.release_speed_m_s`"))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(line.contains(&format!("0.5: {fast:.3} ± ")), "{line}");
    assert!(dir.join("poro_rubble_release_speed_m_s.svg").exists());
    keelsim::sweep::run(&manifest, &Control::default(), false, 1, &[]).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("poro.md")).unwrap(), md);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A case that fails (here a Δt far above the critical estimate, refused at its start) does
/// not stop the others, and the sweep fails at the end naming it, after writing the results
/// of the cases that finished.
#[test]
fn a_sweep_with_a_failed_case_fails_naming_it_and_keeps_the_rest() {
    let (dir, manifest) = sweep_folder(
        "fail",
        &one_rubble_manifest(
            "fail",
            "none",
            "",
            "[[variants]]\nname = \"dt_huge\"\noverrides = { numerics = { dt_s = 0.5 } }\n",
        ),
    );
    let e = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap_err();
    assert!(
        e.contains("1 of the 2 cases run failed") && e.contains("dt_huge"),
        "{e}"
    );
    let table = std::fs::read_to_string(dir.join("fail_results.csv")).unwrap();
    assert_eq!(
        table.lines().count(),
        2,
        "the header and the finished base case: {table}"
    );
    assert!(table.lines().nth(1).unwrap().starts_with("a,native,base,"), "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The study's report path on a reduced study (`tests/data/study.toml`): Table 2 over three
/// tiny rubbles with the paired rise, the fits, the deformation set (the two rubbles punched
/// farthest), the penalty study, F_MAX of every run over the common travel, homogeneous
/// rubbles marked; `--report-only` rewrites it byte for byte.
#[test]
fn study_sweep_reports_the_whole_study_on_tiny_rubbles() {
    let (dir, manifest) = sweep_folder("study", include_str!("data/study.toml"));
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 2, &[]).unwrap();
    assert_eq!(done.len(), 9);
    let md = std::fs::read_to_string(dir.join("study.md")).unwrap();
    assert!(md.contains("δ ≤ 20 mm"), "{md}");
    // At a glance: each mean against the reference, judged by its confidence interval.
    let glance = md.split("## At a glance").nth(1).unwrap_or_else(|| panic!("{md}"));
    assert!(
        glance.contains("τ̄_δ0 at μ = 0.1: ") && glance.contains("against the reference's 1.17: "),
        "{glance}"
    );
    assert!(
        glance.contains("τ̄_δ0 at μ = 0.6: ") && glance.contains("too few runs to tell"),
        "{glance}"
    );
    // Rubble c formed of equal blocks, as formed at μ = 0.1 (no re-settle at any μ).
    let c_row = md
        .lines()
        .find(|l| l.starts_with("| c | "))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(c_row.contains("| equal | as formed at μ 0.1 | 7 |"), "{c_row}");
    assert!(md.contains("| b | ") && md.contains("| 6 | 0.1 |"), "{md}");
    // Table 2: three runs at 0.1 and 0.3, one at 0.6; the paired rises over 3 and 1 rubbles.
    for row in ["| 0.1 | 3 |", "| 0.3 | 3 |", "| 0.6 | 1 |"] {
        assert!(md.contains(row), "{row}: {md}");
    }
    assert!(md.contains("| 0.1 → 0.3 | ") && md.contains("3 values)"), "{md}");
    assert!(md.contains("| 0.3 → 0.6 | ") && md.contains("(1 value)"), "{md}");
    assert!(md.contains("mixed rubbles only, μ = 0.1: τ_δ0 = "), "{md}");
    // F_MAX over the common travel: c ends there and keeps its own; a's is its plateau rule
    // over δ ≤ 20 mm of its 30 mm record.
    let cols = |rubble: &str, mu: &str| -> Vec<String> {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {rubble} | base | {mu} | ")))
            .unwrap_or_else(|| panic!("{rubble} {mu}: {md}"));
        row.split('|').map(|c| c.trim().to_string()).collect()
    };
    let c = cols("c", "0.3");
    assert_eq!((c[6].as_str(), &c[10]), ("20", &c[13]));
    let a = cols("a", "0.1");
    assert_eq!(a[6], "30");
    let run_a = done
        .iter()
        .find(|f| f.case.rubble == "a" && f.case.variant == "base" && f.case.friction == 0.1)
        .unwrap();
    let (d, f) = keelsim::report::read_force(&run_a.case.dir).unwrap();
    let k = d.iter().take_while(|&&x| x <= 0.02 + 1e-9).count();
    assert!(k < d.len());
    let p = keelsim::analysis::plateau(&d[..k], &f[..k], &run_a.summary.plateau_rule).unwrap();
    assert_eq!(a[10], format!("{:.3}", p.f_max / 1e3));
    assert_eq!(a[13], format!("{:.3}", run_a.summary.f_max_n.unwrap() / 1e3));
    // The deformation set: a and b, at both μ, with their pictures.
    assert!(
        md.contains("## Deformation to δ = 30 mm") && md.contains("(a, b)"),
        "{md}"
    );
    assert!(md.contains("| a | 0.3 | "), "{md}");
    assert!(
        md.contains("μ = 0.3, v̄_b under the indenter (mean ± sd over configurations) and where"),
        "{md}"
    );
    // The penalty study: a and b at s = 1e6 beside their base runs.
    let penalty = md.split("## Penalty study").nth(1).unwrap_or_else(|| panic!("{md}"));
    assert!(
        penalty.contains("| a | 0.3 | 1e-4, ") || penalty.contains("| a | 0.3 | 2e-4, "),
        "{penalty}"
    );
    assert!(
        penalty.contains("τ_δ0 from s = 1e6 to 1e7: ") && penalty.contains("2 values)"),
        "{penalty}"
    );
    // The start of the failure from every run's fine keel-bottom record (10, 20, 30 mm):
    // v_b never reaches v_t = 100 mm this early, so α_t is nowhere defined.
    let start = md
        .split("## The start of the failure")
        .nth(1)
        .unwrap_or_else(|| panic!("{md}"));
    assert!(start.contains("of 7 runs (variant base)"), "{start}");
    assert!(
        start.contains("μ = 0.1: not within 30 mm; μ = 0.3: not within 30 mm; μ = 0.6: not within 30 mm"),
        "{start}"
    );
    for svg in [
        "study_failure_start.svg",
        "study_fmax_h.svg",
        "study_tau_h.svg",
        "study_tau_porosity.svg",
        "study_keel_bottom_mu0p10.svg",
        "study_keel_bottom_mu0p30.svg",
        "study_compaction.svg",
        "study_failure_angle.svg",
    ] {
        assert!(dir.join(svg).exists(), "{svg}");
    }
    let tau_h = std::fs::read_to_string(dir.join("study_tau_h.svg")).unwrap();
    assert!(tau_h.contains("homogeneous"), "the equal-block rubble is not marked");
    // The report alone, again: byte for byte.
    keelsim::sweep::run(&manifest, &Control::default(), false, 1, &[]).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("study.md")).unwrap(), md);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `keelsim sweep M --list | head -1`: a reader that has gone ends the listing quietly with
/// the status of a broken pipe, not with a panic.
#[test]
fn a_list_read_by_a_reader_that_goes_ends_quietly() {
    let (dir, manifest) = sweep_folder("pipe", T2_MANIFEST);
    // The reader has gone before the program starts, so its first line meets a closed pipe
    // whatever the timing.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_keelsim"))
        .args(["sweep", manifest.to_str().unwrap(), "--list"])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.status.success());
    assert!(out.status.code().is_none_or(|c| c == 141), "{:?}: {stderr}", out.status);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The cohesion report (`report = "cohesion"`): the tiny rubble unbonded and frozen into
/// strong bonds; the report sets the bonded case beside the base with its bonds and draws
/// F(δ) and the bonds broken.
#[test]
fn cohesion_sweep_reports_the_bonds_beside_the_unbonded_run() {
    let (dir, manifest) = sweep_folder(
        "co",
        &one_rubble_manifest(
            "co",
            "cohesion",
            "",
            "[[variants]]\nname = \"strong\"\noverrides = { bonds = { cohesion_pa = 1.0e5, to_sheet = true, gap_m = 0.02 } }\n",
        ),
    );
    let done = keelsim::sweep::run(&manifest, &Control::default(), true, 1, &[]).unwrap();
    assert_eq!(done.len(), 2);
    let md = std::fs::read_to_string(dir.join("co.md")).unwrap();
    let base = md.lines().find(|l| l.starts_with("| a | 0.3 | base | 0 | – | – |"));
    assert!(base.is_some(), "no unbonded row: {md}");
    let strong = md
        .lines()
        .find(|l| l.starts_with("| a | 0.3 | strong | 100 | 100 |"))
        .unwrap_or_else(|| panic!("no bonded row: {md}"));
    let bonds: usize = strong.split('|').nth(6).unwrap().trim().parse().unwrap();
    assert!(bonds > 0, "{strong}");
    assert!(dir.join("co_force_a.svg").exists() && dir.join("co_broken_a.svg").exists());
    assert!(md.contains("| Heinonen 2004: 1.3–18 kPa | a |"), "{md}");
    // The findings compare the bonded case with `base`; the failure pattern lists both.
    let finding = md
        .lines()
        .find(|l| l.starts_with("| a | strong | 100 |"))
        .unwrap_or_else(|| panic!("no findings row: {md}"));
    assert_eq!(finding.split('|').count(), 10, "{finding}");
    assert!(
        md.lines()
            .filter(|l| l.starts_with("| a | base | 30 |") || l.starts_with("| a | strong | 30 |"))
            .count()
            == 2,
        "no failure-pattern rows: {md}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_pick_bound_outside_zero_to_one_is_refused() {
    let text = one_rubble_manifest("pb", "tradeoff", "paper_error = 1.5\n", "");
    let (dir, manifest) = sweep_folder("pb", &text);
    let e = keelsim::sweep::Manifest::load(&manifest).unwrap_err();
    assert!(
        e.contains("pb.toml") && e.contains("paper_error = 1.5") && e.contains("(0, 1)"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
