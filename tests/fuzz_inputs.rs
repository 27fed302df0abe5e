//! Mutation fuzzing of what a user hands keelsim: the shipped scenarios and a committed saved
//! state, changed at random (seeded, so a failure reproduces) — keys dropped, values replaced
//! by numbers of every extreme, non-finite numbers, other types, files cut short. Every
//! mutant must give a clean error or a usable result, never a panic. Each mutant only goes
//! through the checks and cheap construction (no generation), so the test takes seconds.

use keelsim::checkpoint::SavedState;
use keelsim::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};

const SCENARIOS: [(&str, &str); 5] = [
    ("default.toml", include_str!("../scenarios/default.toml")),
    ("quick.toml", include_str!("../scenarios/quick.toml")),
    ("raft_demo.toml", include_str!("../scenarios/raft_demo.toml")),
    ("detailed.toml", include_str!("../scenarios/full_scale/detailed.toml")),
    (
        "homogeneous.toml",
        include_str!("../scenarios/full_scale/homogeneous.toml"),
    ),
];

/// A TOML value a user might type where another belongs.
fn odd_toml(rng: &mut ChaCha8Rng) -> toml::Value {
    use toml::Value::*;
    match rng.random_range(0..16) {
        0 => Float(f64::NAN),
        1 => Float(f64::INFINITY),
        2 => Float(f64::NEG_INFINITY),
        3 => Float(0.0),
        4 => Float(-1.0),
        5 => Float(1e308),
        6 => Float(1e-300),
        7 => Integer(i64::MAX),
        8 => Integer(-1),
        9 => Integer(0),
        10 => String("x".into()),
        11 => Boolean(true),
        12 => Array(vec![]),
        13 => Array(vec![Float(1.0); 7]),
        14 => Table(toml::Table::new()),
        _ => Float(rng.random_range(-1e3..1e3)),
    }
}

/// Replaces or drops one entry somewhere in `t` (a random path through its tables and arrays).
fn mutate_table(t: &mut toml::Table, rng: &mut ChaCha8Rng) {
    if t.is_empty() {
        t.insert("x".into(), odd_toml(rng));
        return;
    }
    let key = t.keys().nth(rng.random_range(0..t.len())).unwrap().clone();
    let descend = rng.random_bool(0.6);
    match t.get_mut(&key).unwrap() {
        toml::Value::Table(inner) if descend => mutate_table(inner, rng),
        toml::Value::Array(items) if descend && !items.is_empty() => {
            let i = rng.random_range(0..items.len());
            match &mut items[i] {
                toml::Value::Table(inner) => mutate_table(inner, rng),
                v if rng.random_bool(0.8) => *v = odd_toml(rng),
                _ => {
                    items.remove(i);
                }
            }
        }
        v if rng.random_bool(0.75) => *v = odd_toml(rng),
        _ => {
            t.remove(&key);
        }
    }
}

/// Every check a run makes of its scenario before the first step, and the cheap part of
/// building it (explicit blocks; a generated rubble's size and settings, not its layout).
/// Returns whether the text parsed as a scenario.
fn check(text: &str) -> bool {
    let Ok(s) = Scenario::parse(text, "fuzz.toml") else {
        return false;
    };
    let f = "fuzz.toml";
    let physics = s.physics(f);
    let numerics = s.numerics(f);
    if let (Ok(p), Ok(n)) = (&physics, &numerics) {
        let _ = s.boundaries(f, n);
        match s.generation(f, p) {
            Ok(Some(_)) | Err(_) => {}
            Ok(None) => {
                if s.blocks(f, p).is_ok() {
                    let _ = s.build(f);
                }
            }
        }
        let _ = s.run_settings(f, n.dt);
    }
    let _ = s.punch_settings(f);
    let _ = s.rapier_settings(f);
    true
}

#[test]
fn mutated_scenarios_give_errors_not_panics() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut parsed = 0;
    for (name, text) in SCENARIOS {
        let table: toml::Table = text.parse().unwrap();
        for k in 0..300 {
            let mut t = table.clone();
            for _ in 0..rng.random_range(1..4) {
                mutate_table(&mut t, &mut rng);
            }
            let mutant = toml::to_string(&t).unwrap();
            match catch_unwind(AssertUnwindSafe(|| check(&mutant))) {
                Ok(ok) => parsed += usize::from(ok),
                Err(_) => panic!("{name}, mutant {k} panicked:\n{mutant}"),
            }
        }
        // Cut short anywhere (on a character boundary).
        for k in 0..60 {
            let mut cut = rng.random_range(0..text.len());
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            let short = &text[..cut];
            if catch_unwind(AssertUnwindSafe(|| check(short))).is_err() {
                panic!("{name}, cut {k} at byte {cut} panicked:\n{short}");
            }
        }
    }
    // Most mutants of a type are refused by the parser already; enough must get through to
    // the checks behind it (468 of 1500 at this seed).
    assert!(parsed > 300, "only {parsed} of 1500 mutants parsed");
}

/// A JSON value a damaged or hand-edited state might hold.
fn odd_json(rng: &mut ChaCha8Rng) -> serde_json::Value {
    use serde_json::{json, Value};
    match rng.random_range(0..12) {
        0 => json!(0.0),
        1 => json!(-1.0),
        2 => json!(1e308),
        3 => json!(-1e308),
        4 => json!(1e-320),
        5 => json!(u64::MAX),
        6 => json!(-5),
        7 => Value::Null,
        8 => json!("x"),
        9 => json!([]),
        10 => json!({}),
        _ => json!(rng.random_range(-1e3..1e3)),
    }
}

/// Replaces or drops one entry at a random path of `v`.
fn mutate_json(v: &mut serde_json::Value, rng: &mut ChaCha8Rng) {
    use serde_json::Value;
    match v {
        Value::Object(m) if !m.is_empty() => {
            let key = m.keys().nth(rng.random_range(0..m.len())).unwrap().clone();
            if rng.random_bool(0.1) {
                m.remove(&key);
            } else if rng.random_bool(0.8) {
                mutate_json(m.get_mut(&key).unwrap(), rng);
            } else {
                m.insert(key, odd_json(rng));
            }
        }
        Value::Array(a) if !a.is_empty() => {
            let i = rng.random_range(0..a.len());
            match rng.random_range(0..10) {
                0 => {
                    a.remove(i);
                }
                1 => a.truncate(i),
                2..=6 => mutate_json(&mut a[i], rng),
                _ => a[i] = odd_json(rng),
            }
        }
        _ => *v = odd_json(rng),
    }
}

#[test]
fn mutated_saved_states_give_errors_not_panics() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/rubbles/keel_1p2m/rubble.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let state: serde_json::Value = serde_json::from_str(&text).unwrap();
    let file = std::env::temp_dir().join(format!("keelsim_fuzz_state_{}.json", std::process::id()));
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut usable = 0;
    for k in 0..200 {
        let mutant = if k % 10 == 9 {
            // Cut short.
            text[..rng.random_range(0..text.len())].to_string()
        } else {
            let mut v = state.clone();
            for _ in 0..rng.random_range(1..4) {
                mutate_json(&mut v, &mut rng);
            }
            serde_json::to_string(&v).unwrap()
        };
        std::fs::write(&file, &mutant).unwrap();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let Ok(s) = SavedState::load(&file) else { return false };
            let Ok(mut w) = s.restore() else { return false };
            // One step: an absurd but accepted state may go unstable, which is an error.
            let _ = w.step();
            true
        }));
        match outcome {
            Ok(ok) => usable += usize::from(ok),
            Err(_) => {
                let keep = std::env::temp_dir().join(format!("keelsim_fuzz_state_panic_{k}.json"));
                std::fs::copy(&file, &keep).unwrap();
                panic!("mutant {k} panicked (kept as {})", keep.display());
            }
        }
    }
    let _ = std::fs::remove_file(&file);
    // Some mutants change only what the step tolerates (a velocity, a force): the test must
    // also have exercised restored worlds, not only refusals (18 of 200 at this seed).
    assert!(usable > 10, "only {usable} of 200 mutants were usable");
}
