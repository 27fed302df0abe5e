//! Determinism: the same scenario gives bitwise the same records on 1 and 2 threads.

use keelsim::scenario::Scenario;
use keelsim::world::Parallelism;

use std::path::Path;

/// 48 blocks pressed into each other (1 mm overlaps, small random tilts) against the walls,
/// the sheet and a punching indenter: every kind of contact is active from the first step.
const DENSE: &str = r#"
[run]
steps = 1000
output_interval_s = 0.01
[numerics]
dt_s = 2e-4
friction = 0.3
[pool]
side_m = 4.098
[sheet]
bottom_y_m = 0.0
[indenter]
diameter_m = 1.6
bottom_y_m = -0.03
speed_m_s = 0.05
acceleration_m_s2 = 0.025
[[block_lattice]]
size_m = [1.0, 0.2, 1.0]
origin_m = [-1.5495, -0.533, -1.5495]
count = [4, 3, 4]
spacing_m = [1.033, 0.199, 1.033]
tilt_deg = 0.2
seed = 5
"#;

/// The dense scene with its contacts held under the contact refresh (method §2.8), at a
/// tolerance (1 mm) at which most pair steps in contact are held after the first 200.
fn dense_refreshed() -> String {
    DENSE.replace("[numerics]\n", "[numerics]\ncontact_refresh_m = 1e-3\n")
}

fn run_with_threads(text: &str, threads: usize, parallelism: Parallelism, dir: &Path) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let sc = Scenario::parse(text, "dense").unwrap();
        let (mut world, settings) = sc.build("dense").unwrap();
        world.parallelism = parallelism;
        keelsim::run::run(&mut world, &settings, dir, None).unwrap();
        assert!(
            world.stats.active_element_pairs > 0,
            "the scene must be dense: blocks in contact"
        );
        // Every boundary was pushed at some record.
        let text = std::fs::read_to_string(dir.join("boundaries.csv")).unwrap();
        for b in &world.boundaries {
            let pushed = text
                .lines()
                .filter(|l| l.split(',').nth(2) == Some(b.name.as_str()))
                .any(|l| l.split(',').skip(3).take(3).any(|v| v.parse::<f64>().unwrap() != 0.0));
            assert!(pushed, "boundary {} never touched", b.name);
        }
    });
    std::fs::read(dir.join("blocks.csv")).unwrap()
}

/// The records on 1 and 2 threads through the pool, and on the calling thread's path.
fn records_on_each_path(text: &str, name: &str) {
    // The pool's path is forced for the 1- and 2-thread runs (whatever the scene's size), and
    // the calling thread's path is compared with them.
    let base = std::env::temp_dir().join(format!("keelsim_determinism_{name}_{}", std::process::id()));
    let one = run_with_threads(text, 1, Parallelism::ALWAYS, &base.join("t1"));
    let two = run_with_threads(text, 2, Parallelism::ALWAYS, &base.join("t2"));
    let serial = run_with_threads(text, 2, Parallelism::NEVER, &base.join("serial"));
    assert!(one.len() > 10_000);
    assert!(one == two, "blocks.csv differs between 1 and 2 threads");
    assert!(
        two == serial,
        "blocks.csv differs between the pool's path and the serial one"
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn dense_run_is_bitwise_identical_on_one_and_two_threads() {
    records_on_each_path(DENSE, "exact");
}

#[test]
fn dense_run_with_held_contacts_is_bitwise_identical_on_one_and_two_threads() {
    records_on_each_path(&dense_refreshed(), "held");
}

/// Steps the scene 300 steps, saves and reloads it (in a file of its own `name`: the tests
/// run at once in one process), and steps both 300 more.
fn saved_and_reloaded(text: &str, name: &str) {
    use keelsim::checkpoint::SavedState;
    let sc = Scenario::parse(text, "dense").unwrap();
    let (mut straight, _) = sc.build("dense").unwrap();
    straight.drag = Some(keelsim::scene::drag::WaterDrag {
        coefficient: 1.0,
        water_density: 1010.0,
    });
    let (mut first, _) = sc.build("dense").unwrap();
    first.drag = straight.drag;
    let mut held = 0;
    for _ in 0..300 {
        straight.step().unwrap();
        first.step().unwrap();
        held += first.stats.held_block_pairs;
    }
    assert_eq!(
        held > 0,
        !first.numerics.contact_refresh.is_exact(),
        "{held} pair steps held"
    );
    let path = std::env::temp_dir().join(format!("keelsim_state_{name}_{}.json", std::process::id()));
    SavedState::capture(&first, "checkpoint", serde_json::Value::Null)
        .save(&path)
        .unwrap();
    drop(first);
    let mut resumed = SavedState::load(&path).unwrap().restore().unwrap();
    for _ in 0..300 {
        straight.step().unwrap();
        resumed.step().unwrap();
    }
    assert_eq!(straight.time.to_bits(), resumed.time.to_bits());
    let b = (&straight.bodies, &resumed.bodies);
    for j in 0..b.0.len() {
        assert_eq!(b.0.position[j], b.1.position[j], "block {j} position");
        assert_eq!(b.0.velocity[j], b.1.velocity[j], "block {j} velocity");
        assert_eq!(
            b.0.angular_momentum[j], b.1.angular_momentum[j],
            "block {j} angular momentum"
        );
        assert_eq!(b.0.orientation[j], b.1.orientation[j], "block {j} orientation");
    }
    assert_eq!(straight.boundary_force, resumed.boundary_force);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn a_saved_and_reloaded_state_continues_bitwise() {
    saved_and_reloaded(DENSE, "exact");
}

#[test]
fn a_saved_state_with_held_contacts_continues_bitwise() {
    saved_and_reloaded(&dense_refreshed(), "held");
}

#[test]
fn the_neighbour_list_never_misses_a_touching_pair() {
    // A loose cloud of fast, spinning blocks in a box: at every step, every pair that the
    // contact kernel finds touching (checked for all pairs) must be in the neighbour list,
    // while the list is rebuilt only now and then.
    use keelsim::contact::{block_pair, FaceSet, PairScratch};
    let text = r#"
[run]
steps = 0
[numerics]
dt_s = 2e-4
neighbour_margin_m = 0.02
[physics]
water_density_kg_m3 = 920.0
[pool]
side_m = 3.0
[[walls]]
point_m = [0.0, -1.5, 0.0]
normal = [0.0, 1.0, 0.0]
[[walls]]
point_m = [0.0, 1.5, 0.0]
normal = [0.0, -1.0, 0.0]
[[block_lattice]]
size_m = [0.5, 0.2, 0.4]
origin_m = [-1.0, -1.0, -1.0]
count = [4, 5, 4]
spacing_m = [0.66, 0.5, 0.66]
tilt_deg = 40.0
seed = 2
"#;
    let (mut w, _) = Scenario::parse(text, "cloud").unwrap().build("cloud").unwrap();
    let mut rng = 12345u64;
    let mut next = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for j in 0..w.bodies.len() {
        w.bodies.velocity[j] = nalgebra::Vector3::new(next(), next(), next()) * 4.0;
        w.bodies.angular_momentum[j] = nalgebra::Vector3::new(next(), next(), next()) * 20.0;
    }
    let law = w.contact_law();
    let mut scratch = PairScratch::default();
    let mut touching = 0;
    for _ in 0..400 {
        w.step().unwrap();
        let listed: std::collections::HashSet<(u32, u32)> = w.neighbour_pairs().iter().cloned().collect();
        let n = w.bodies.len();
        for i in 0..n {
            for j in i + 1..n {
                let wr = block_pair(&law, &w.body_view(i), &w.body_view(j), FaceSet::Boundary, &mut scratch);
                if wr.active_element_pairs > 0 {
                    touching += 1;
                    assert!(
                        listed.contains(&(i as u32, j as u32)),
                        "pair ({i}, {j}) touches but is not listed at step {}",
                        w.step_count
                    );
                }
            }
        }
    }
    assert!(touching > 100, "the cloud must collide, {touching} touching pair-steps");
    assert!(
        w.neighbour_rebuilds() > 5 && w.neighbour_rebuilds() < 400,
        "rebuilds: {}",
        w.neighbour_rebuilds()
    );
}

#[test]
fn a_compressed_saved_state_reads_as_the_uncompressed_one_by_either_name() {
    use keelsim::checkpoint::{self, SavedState};
    use std::io::Write as _;
    let sc = Scenario::parse(DENSE, "dense").unwrap();
    let (mut w, _) = sc.build("dense").unwrap();
    for _ in 0..20 {
        w.step().unwrap();
    }
    let path = std::env::temp_dir().join(format!("keelsim_gz_{}.json", std::process::id()));
    SavedState::capture(&w, "checkpoint", serde_json::Value::Null)
        .save(&path)
        .unwrap();
    let plain = serde_json::to_string(&SavedState::load(&path).unwrap()).unwrap();
    let gz = checkpoint::compressed(&path);
    let mut enc = flate2::write::GzEncoder::new(std::fs::File::create(&gz).unwrap(), flate2::Compression::default());
    enc.write_all(&std::fs::read(&path).unwrap()).unwrap();
    enc.finish().unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(checkpoint::exists(&path), "only {} is there", gz.display());
    let unpacked = serde_json::to_string(&SavedState::load(&path).unwrap()).unwrap();
    assert!(unpacked == plain, "the compressed state reads differently");
    let named = serde_json::to_string(&SavedState::load(&gz).unwrap()).unwrap();
    assert!(
        named == plain,
        "the compressed state named by its own path reads differently"
    );
    checkpoint::remove(&path);
    assert!(!checkpoint::exists(&path) && !gz.exists());
}

#[test]
fn a_state_over_the_size_limit_is_written_compressed_and_replaces_the_other_form() {
    use keelsim::checkpoint::{self, SavedState};
    let sc = Scenario::parse(DENSE, "dense").unwrap();
    let (mut w, _) = sc.build("dense").unwrap();
    let path = std::env::temp_dir().join(format!("keelsim_gz_limit_{}.json", std::process::id()));
    let gz = checkpoint::compressed(&path);
    let first = SavedState::capture(&w, "checkpoint", serde_json::Value::Null);
    assert_eq!(first.save(&path).unwrap(), path, "save names the file it wrote");
    assert!(path.exists() && !gz.exists(), "a small state is written as plain JSON");
    for _ in 0..5 {
        w.step().unwrap();
    }
    // A limit of 0 bytes makes any state "large": written as NAME.gz, the plain form removed
    // (else `load`, which reads the plain form first, would return the older state).
    let second = SavedState::capture(&w, "checkpoint", serde_json::Value::Null);
    assert_eq!(second.save_compressing_above(&path, 0).unwrap(), gz);
    assert!(
        gz.exists() && !path.exists(),
        "the compressed form replaces the plain one"
    );
    assert_eq!(checkpoint::existing(&path), gz, "messages name the compressed file");
    let text = |s: &SavedState| serde_json::to_string(s).unwrap();
    assert!(text(&SavedState::load(&path).unwrap()) == text(&second));
    // And back: the small state again as plain JSON, the compressed one removed.
    first.save(&path).unwrap();
    assert!(path.exists() && !gz.exists());
    assert!(text(&SavedState::load(&path).unwrap()) == text(&first));
    checkpoint::remove(&path);
}

#[test]
fn the_contact_cache_leaves_every_step_bitwise_unchanged() {
    // The dense scene stepped with every pair searched in full at every step, with the
    // default skin, and with a skin so small that pairs are searched nearly every step.
    let run = |skin: Option<f64>| {
        let sc = Scenario::parse(DENSE, "dense").unwrap();
        let (mut w, _) = sc.build("dense").unwrap();
        w.contact_skin = skin;
        let (mut searches, mut evaluations) = (0, 0);
        for _ in 0..600 {
            w.step().unwrap();
            searches += w.stats.pair_searches;
            evaluations += w.stats.candidate_pairs as u64;
        }
        (w.bodies.clone(), w.boundary_force.clone(), (searches, evaluations))
    };
    let (full, full_boundaries, _) = run(None);
    for skin in [Some(keelsim::world::DEFAULT_CONTACT_SKIN), Some(1e-6)] {
        let (cached, boundaries, (searches, evaluations)) = run(skin);
        // Both paths must be exercised for the comparison to mean anything. With the 2 mm skin
        // a pair's blocks, which move a few to a few hundred µm a step here, stay within the
        // skin for several steps, so most evaluations reuse the cache (76 % when this test was
        // written; below half would mean the validity bound had become far too tight). With
        // 1 µm nearly every evaluation is a search.
        let reused = evaluations - searches;
        assert!(
            searches > 0 && (skin == Some(1e-6) || reused > evaluations / 2),
            "skin {skin:?}: {searches} searches in {evaluations} pair evaluations"
        );
        assert_eq!(boundaries, full_boundaries, "skin {skin:?}: boundary forces");
        for j in 0..full.len() {
            assert_eq!(
                full.position[j], cached.position[j],
                "skin {skin:?}: block {j} position"
            );
            assert_eq!(
                full.velocity[j], cached.velocity[j],
                "skin {skin:?}: block {j} velocity"
            );
            assert_eq!(
                full.angular_momentum[j], cached.angular_momentum[j],
                "skin {skin:?}: block {j} angular momentum"
            );
        }
    }
}
