//! The scenario parser, fuzzed: arbitrary text, arbitrary TOML, and the shipped scenarios with
//! fields deleted, added or given values of any type and size. Parsing, validation and (for
//! what validates) building the model and its report must never panic, and a rejection must
//! name a field or say what is wrong; an edit of one field that is rejected must name that
//! field.
//!
//! CI runs a few thousand cases; `VIBROBED_FUZZ_CASES=1000000 cargo test --release --test
//! fuzz_scenario` runs a long campaign.

use proptest::prelude::*;
use toml::Value;
use vibrobed::common::scenario::Scenario;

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
                let m = vibrobed::common::model::Model::new(&s);
                assert!(
                    m.delta_t.is_finite() && m.delta_t > 0.0,
                    "Δt = {}",
                    m.delta_t
                );
                let _ = m.report();
                if s.particles.count <= 300 {
                    let _ = vibrobed::sim::fill::fill(&m);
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

/// A place in a scenario's TOML tree: table keys and array indices from the root.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// Every leaf (a value that is neither a table nor an array of tables) with its path, and
/// every table's path.
fn leaves_and_tables(
    v: &Value,
    at: &mut Vec<Step>,
    leaves: &mut Vec<Vec<Step>>,
    tables: &mut Vec<Vec<Step>>,
) {
    match v {
        Value::Table(t) => {
            tables.push(at.clone());
            for (k, x) in t {
                at.push(Step::Key(k.clone()));
                leaves_and_tables(x, at, leaves, tables);
                at.pop();
            }
        }
        Value::Array(a) if a.iter().all(|x| x.is_table()) && !a.is_empty() => {
            for (i, x) in a.iter().enumerate() {
                at.push(Step::Index(i));
                leaves_and_tables(x, at, leaves, tables);
                at.pop();
            }
        }
        _ => leaves.push(at.clone()),
    }
}

fn at_mut<'a>(v: &'a mut Value, path: &[Step]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        Step::Key(k) => v.as_table_mut().unwrap().get_mut(k).unwrap(),
        Step::Index(i) => &mut v.as_array_mut().unwrap()[*i],
    })
}

/// The path as the validator names fields: `species[1].density`.
fn dotted(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Parses and validates; None when the scenario is accepted, else the rejection's message and
/// whether it came from parsing.
fn rejection(text: &str) -> Option<(String, bool)> {
    match Scenario::from_toml(text) {
        Err(e) => Some((e.to_string(), true)),
        Ok(s) => s.validate().err().map(|e| (e.to_string(), false)),
    }
}

/// Edits of the shipped scenarios (every field spelled out, the defaults too), one at a time,
/// each at every place it can go: every leaf given NaN, ±∞, ±1e300, a string, a boolean, an
/// array or a table in place of its value, or deleted; every table given a key it does not
/// have. A rejection must name what was edited: a parse error its key (the line it quotes, the
/// unknown or missing field, or a table's header just above the quoted line), a validation
/// error the key and its table or array (`species[1].density = NaN: ...`, `species[].name`
/// for a check across the species, or for a deleted one of a pair `contact.wall.restitution =
/// (missing): give exactly one of restitution and damping_ratio`). A number not finite or
/// beyond the engine's f32 (1e300) in place of a number must be rejected. (Random TOML rarely
/// gets past parsing: of these 15 272 edits, 5 292 reach a validation error.) Mutation-checked:
/// FieldError's Display without the field fails with "contact.particle.cohesion = nan: the
/// rejection names neither: ... NaN: must be zero or positive (N)"; before the validator held
/// gas.inflow and gas.wen_yu_exponent to f32, it failed with "gas.inflow = 1e300: accepted",
/// and before tracer.species named species[].name with "species[1].name = "text": ...
/// tracer.species = "bronze": no such species (have glass, text)".
#[test]
fn every_edit_of_a_shipped_scenario_is_rejected_naming_the_edited_key() {
    let values = [
        Value::Float(f64::NAN),
        Value::Float(f64::INFINITY),
        Value::Float(f64::NEG_INFINITY),
        Value::Float(1e300),
        Value::Float(-1e300),
        Value::String("text".into()),
        Value::Boolean(true),
        Value::Array(vec![Value::Float(1.0)]),
        Value::Table([("x".to_string(), Value::Float(1.0))].into_iter().collect()),
    ];
    let (mut edits, mut parse, mut invalid, mut accepted) = (0, 0, 0, 0);
    let mut failures = Vec::new();
    for (file, text) in shipped().iter().enumerate() {
        // every field spelled out, the defaults too
        let full = Scenario::from_toml(text).unwrap().to_toml();
        let doc: Value = toml::from_str(&full).unwrap();
        let (mut leaves, mut tables) = (Vec::new(), Vec::new());
        leaves_and_tables(&doc, &mut Vec::new(), &mut leaves, &mut tables);
        let mut cases: Vec<(Vec<Step>, Option<Value>, bool)> = Vec::new();
        for path in &leaves {
            let old = at_mut(&mut doc.clone(), path).clone();
            let numeric = matches!(old, Value::Integer(_) | Value::Float(_));
            for v in &values {
                // a number too big or not finite in place of a number must be rejected
                let must = numeric && matches!(v, Value::Float(_));
                cases.push((path.clone(), Some(v.clone()), must));
            }
            cases.push((path.clone(), None, false));
        }
        for path in &tables {
            let mut p = path.clone();
            p.push(Step::Key("not_a_field".into()));
            cases.push((p, Some(Value::Integer(1)), true));
        }
        for (path, value, must) in cases {
            let mut v = doc.clone();
            let (parent, last) = path.split_at(path.len() - 1);
            let Step::Key(key) = &last[0] else {
                unreachable!("leaves are keyed")
            };
            let table = at_mut(&mut v, parent).as_table_mut().unwrap();
            match &value {
                Some(x) => {
                    table.insert(key.clone(), x.clone());
                }
                None => {
                    table.remove(key);
                }
            }
            let edited = toml::to_string(&v).unwrap();
            edits += 1;
            let what = format!(
                "file {file}, {} {}",
                dotted(&path),
                value
                    .as_ref()
                    .map_or("deleted".into(), |x| format!("= {x}"))
            );
            match rejection(&edited) {
                None => {
                    accepted += 1;
                    if must {
                        failures.push(format!("{what}: accepted"));
                    }
                }
                Some((msg, from_parse)) => {
                    let named = if from_parse {
                        parse += 1;
                        // the key, or the line it quotes one below the key's (a table in
                        // place of a value: `[fill.mix]` then `x = 1.0`)
                        let line = msg
                            .split("at line ")
                            .nth(1)
                            .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
                            .and_then(|n| n.parse::<usize>().ok());
                        let lines: Vec<&str> = edited.lines().collect();
                        let header = line
                            .filter(|&n| n >= 2)
                            .is_some_and(|n| lines[n - 2].contains(&format!(".{key}]")));
                        msg.contains(key.as_str()) || header
                    } else {
                        invalid += 1;
                        // the element of an array of tables, or all of them (`species[].name`)
                        let any = dotted(parent)
                            .split('[')
                            .next()
                            .map(|a| format!("{a}[]"))
                            .filter(|_| matches!(parent.last(), Some(Step::Index(_))));
                        (msg.contains(&dotted(parent)) || any.is_some_and(|a| msg.contains(&a)))
                            && msg.contains(key.as_str())
                    };
                    if !named {
                        failures.push(format!("{what}: the rejection names neither:\n{msg}"));
                    }
                }
            }
        }
    }
    println!(
        "{edits} edits of {} scenarios: {parse} rejected by the parser, {invalid} by validation, {accepted} accepted; {} rejections not naming the key or bad values accepted",
        shipped().len(),
        failures.len()
    );
    for f in failures.iter().take(10) {
        println!("{f}");
    }
    assert!(
        failures.is_empty(),
        "{} edits: {}",
        failures.len(),
        failures[0]
    );
}
