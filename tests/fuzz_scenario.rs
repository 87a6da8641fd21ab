//! The scenario parser, fuzzed: arbitrary text, arbitrary TOML, and the shipped scenarios with
//! fields deleted, added or given values of any type and size. Parsing, validation and (for
//! what validates) building the model and its report must never panic, and a rejection must
//! name a field or say what is wrong.
//!
//! CI runs a few thousand cases; `VIBROBED_FUZZ_CASES=1000000 cargo test --release --test
//! fuzz_scenario` runs a long campaign.

use proptest::prelude::*;
use toml::Value;
use vibrobed::scenario::Scenario;

fn cases() -> u32 {
    std::env::var("VIBROBED_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1500)
}

fn shipped() -> Vec<String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "toml").then(|| std::fs::read_to_string(p).unwrap())
        })
        .collect();
    v.sort();
    v
}

/// Parses, validates and, when valid, builds the model (and a small fill): nothing may panic.
fn exercise(text: &str) {
    match Scenario::from_toml(text) {
        Err(e) => assert!(!e.to_string().is_empty()),
        Ok(s) => match s.validate() {
            Err(e) => assert!(!e.to_string().is_empty()),
            Ok(()) => {
                let m = vibrobed::model::Model::new(&s);
                assert!(
                    m.delta_t.is_finite() && m.delta_t > 0.0,
                    "Δt = {}",
                    m.delta_t
                );
                let _ = m.report();
                if s.particles.count <= 300 {
                    let _ = vibrobed::fill::fill(&m);
                }
            }
        },
    }
}

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<i64>().prop_map(Value::Integer),
        (-3i64..3).prop_map(Value::Integer),
        any::<f64>().prop_map(Value::Float),
        prop::sample::select(vec![
            0.0,
            -0.0,
            -1.0,
            1e-300,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            0.5,
            1.0,
            2.0,
            1e-6,
            1e6,
        ])
        .prop_map(Value::Float),
    ]
}

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => number(),
        1 => any::<bool>().prop_map(Value::Boolean),
        1 => "[a-z#0-9 ]{0,12}".prop_map(Value::String),
    ]
}

fn value() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(3, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,10}", inner, 0..4)
                .prop_map(|m| Value::Table(m.into_iter().collect())),
        ]
    })
}

/// One edit of a TOML tree, steered by `pick` (which key) and `what`.
#[derive(Debug, Clone)]
enum Edit {
    Replace(Value),
    Delete,
    Add(String, Value),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => value().prop_map(Edit::Replace),
        2 => Just(Edit::Delete),
        1 => ("[a-z_]{1,12}", value()).prop_map(|(k, v)| Edit::Add(k, v)),
    ]
}

/// Applies `e` at the `pick`-th place of the tree, in a depth-first walk.
fn apply(v: &mut Value, pick: &mut usize, e: &Edit) -> bool {
    match v {
        Value::Table(t) => {
            if *pick == 0 {
                if let Edit::Add(k, x) = e {
                    t.insert(k.clone(), x.clone());
                    return true;
                }
            }
            let keys: Vec<String> = t.keys().cloned().collect();
            for k in keys {
                if *pick == 0 {
                    match e {
                        Edit::Replace(x) => {
                            t.insert(k, x.clone());
                        }
                        Edit::Delete => {
                            t.remove(&k);
                        }
                        Edit::Add(..) => continue,
                    }
                    return true;
                }
                *pick -= 1;
                if apply(t.get_mut(&k).unwrap(), pick, e) {
                    return true;
                }
            }
            false
        }
        Value::Array(a) => {
            for x in a.iter_mut() {
                if *pick == 0 {
                    if let Edit::Replace(y) = e {
                        *x = y.clone();
                        return true;
                    }
                }
                if apply(x, pick, e) {
                    return true;
                }
            }
            false
        }
        _ => false,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        exercise(&text);
    }

    #[test]
    fn arbitrary_toml_never_panics(t in prop::collection::btree_map("[a-z_]{1,10}", value(), 0..6)) {
        let v = Value::Table(t.into_iter().collect());
        exercise(&toml::to_string(&v).unwrap_or_default());
    }

    #[test]
    fn edited_scenarios_never_panic(
        which in any::<prop::sample::Index>(),
        edits in prop::collection::vec((0usize..120, edit()), 1..4),
    ) {
        let files = shipped();
        let mut v: Value = toml::from_str(&files[which.index(files.len())]).unwrap();
        for (pick, e) in &edits {
            let mut p = *pick;
            apply(&mut v, &mut p, e);
        }
        let text = toml::to_string(&v).unwrap_or_default();
        exercise(&text);
    }
}

#[test]
fn every_shipped_scenario_survives_the_harness() {
    // the harness itself must accept what is valid
    for text in shipped() {
        let s = Scenario::from_toml(&text).unwrap();
        s.validate().unwrap();
        exercise(&text);
    }
}
