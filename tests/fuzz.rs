//! Mutated scenes: random keys, values, types, `extends` and events on the shipped
//! scenes. Each mutant is refused with one clean line, or runs (cut to 0.05 s)
//! to a finite end or a clean error; never a panic. `scripts/fuzz-scenes.sh` runs
//! this for ten minutes (PROPTEST_CASES).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::PathBuf;

use proptest::prelude::*;
use vibrogrind::sim;

/// Values of every type, plausible and hostile.
fn value() -> impl Strategy<Value = toml::Value> {
    prop_oneof![
        prop::sample::select(vec![
            0.0, -1.0, 1.0, 1e-300, 5e-324, 1e308, -1e308, 0.5, 140.0, 1e9, 2000.0, 1e-12,
        ])
        .prop_map(toml::Value::Float),
        any::<f64>().prop_map(toml::Value::Float),
        any::<i64>().prop_map(toml::Value::Integer),
        any::<bool>().prop_map(toml::Value::Boolean),
        "[a-z_.]{0,12}".prop_map(toml::Value::String),
        Just(toml::Value::Array(vec![toml::Value::Integer(1)])),
        Just(toml::Value::Table(toml::Table::new())),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    Set {
        key: usize,
        value: toml::Value,
    },
    Remove {
        key: usize,
    },
    Add {
        section: usize,
        name: String,
        value: toml::Value,
    },
    Extends(String),
    Event {
        t_s: f64,
        key: usize,
        value: toml::Value,
    },
}

const SECTIONS: [&str; 8] = [
    "table",
    "oscillating_table",
    "spindle",
    "wheel",
    "contact",
    "process",
    "exciter",
    "solver",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), value()).prop_map(|(key, value)| Mutation::Set { key, value }),
        1 => any::<usize>().prop_map(|key| Mutation::Remove { key }),
        1 => (any::<usize>(), "[a-z_]{1,10}", value())
            .prop_map(|(section, name, value)| Mutation::Add { section, name, value }),
        1 => prop::sample::select(vec![
            "".to_string(),
            "/dev/zero".into(),
            "paper-conventional.toml".into(),
            "missing.toml".into(),
            "../scenes/paper-vibratory.toml".into(),
            ".".into(),
        ])
        .prop_map(Mutation::Extends),
        2 => (prop::sample::select(vec![0.0, 0.01, 0.5, -1.0, 1e9]), any::<usize>(), value())
            .prop_map(|(t_s, key, value)| Mutation::Event { t_s, key, value }),
    ]
}

/// Every `section.key` of a scene table.
fn keys(table: &toml::Table) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (section, v) in table {
        match v {
            toml::Value::Table(inner) => {
                out.extend(inner.keys().map(|k| (section.clone(), k.clone())));
            }
            _ => out.push((String::new(), section.clone())),
        }
    }
    out
}

fn mutate(base: &toml::Table, mutations: &[Mutation]) -> toml::Table {
    let mut t = base.clone();
    let all = keys(base);
    let set = |t: &mut toml::Table, (section, key): &(String, String), v: Option<toml::Value>| {
        let target = if section.is_empty() {
            Some(t)
        } else {
            t.get_mut(section).and_then(toml::Value::as_table_mut)
        };
        if let Some(target) = target {
            match v {
                Some(v) => {
                    target.insert(key.clone(), v);
                }
                None => {
                    target.remove(key);
                }
            }
        }
    };
    for m in mutations {
        match m {
            Mutation::Set { key, value } => set(&mut t, &all[key % all.len()], Some(value.clone())),
            Mutation::Remove { key } => set(&mut t, &all[key % all.len()], None),
            Mutation::Add {
                section,
                name,
                value,
            } => set(
                &mut t,
                &(SECTIONS[section % SECTIONS.len()].to_string(), name.clone()),
                Some(value.clone()),
            ),
            Mutation::Extends(to) => {
                t.insert("extends".into(), toml::Value::String(to.clone()));
            }
            Mutation::Event { t_s, key, value } => {
                let (_, name) = &all[key % all.len()];
                let mut event = toml::Table::new();
                event.insert("t_s".into(), toml::Value::Float(*t_s));
                event.insert(name.clone(), value.clone());
                let events = t
                    .entry("events")
                    .or_insert_with(|| toml::Value::Array(Vec::new()));
                if let toml::Value::Array(list) = events {
                    list.push(toml::Value::Table(event));
                }
            }
        }
    }
    t
}

fn scenes() -> Vec<(PathBuf, toml::Table)> {
    [
        "paper-conventional.toml",
        "paper-vibratory.toml",
        "lesson-depth-step.toml",
    ]
    .iter()
    .map(|name| {
        let path = common::root().join("scenes").join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        (path, toml::from_str(&text).unwrap())
    })
    .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn a_mutated_scene_is_refused_cleanly_or_runs_to_a_finite_end(
        which in 0usize..3,
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let (path, base) = &scenes()[which];
        let mutant = mutate(base, &mutations);
        let text = toml::to_string(&mutant).unwrap();
        // Next to the shipped scenes, so that a relative `extends` resolves there.
        let file = path.with_file_name(format!(".fuzz-{}-{which}.toml", std::process::id()));
        std::fs::write(&file, &text).unwrap();
        let outcome = std::panic::catch_unwind(|| match sim::load(&file) {
            Err(e) => {
                let message = e.to_string();
                assert!(!message.contains('\n') && message.len() < 2000, "{message}");
                None
            }
            Ok(mut scene) => {
                scene.t_end_s = scene.t_end_s.min(0.05);
                scene.events.retain(|e| e.t_s <= scene.t_end_s);
                Some(sim::run(&scene, scene.mode, usize::MAX, |_| {}).map(|m| m.mean_fn_n))
            }
        });
        let _ = std::fs::remove_file(&file);
        let outcome = outcome.map_err(|_| TestCaseError::fail(format!("panicked on:\n{text}")))?;
        if let Some(Ok(mean_fn_n)) = outcome {
            prop_assert!(mean_fn_n.is_finite(), "non-finite mean force on:\n{}", text);
        }
    }
}
