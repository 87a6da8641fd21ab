//! The layers of the two crates (core/src/lib.rs, src/lib.rs, docs/architecture.md): the
//! core's five, then the native crate's three, which re-exports the core's at its root (so
//! that one module tree holds both). Each file imports only from its own layer and those below
//! it, no two files import each other (no circle of imports), no module re-exports another's
//! items by a glob, and every import stands at the top of its file (no `crate::` path in
//! code). And the core uses no operating system: no files, threads, clocks, signals,
//! environment or processes, and no dependency beyond its own short list. Read from the source
//! text: comments and strings are left out, `use` trees are expanded, and `super::` paths are
//! resolved to the module they name.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, bottom first: a file's layer is its first folder (or file) under core/src/ (the
/// first five) or src/ (the rest).
const LAYERS: [&str; 8] = [
    "common", "measure", "cpu", "gpu", "sim", "host", "io", "app",
];

/// The core's layers.
const CORE_LAYERS: usize = 5;

/// A source file of the library: its path under src/ and its module path.
struct File {
    rel: String,
    module: Vec<String>,
    /// The code without comments and strings.
    code: String,
}

/// The files of both crates' libraries.
fn library_files() -> Vec<File> {
    let mut files = crate_files(&core_src());
    files.extend(crate_files(&src()));
    files
}

fn crate_files(src: &Path) -> Vec<File> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut paths = Vec::new();
    walk(src, &mut paths);
    paths.sort();
    paths
        .into_iter()
        .filter_map(|p| {
            let rel = p
                .strip_prefix(src)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            // the binary (main.rs, cli/) sits on top of the library
            if rel == "main.rs" || rel.starts_with("cli/") {
                return None;
            }
            let mut module: Vec<String> = rel
                .trim_end_matches(".rs")
                .split('/')
                .map(String::from)
                .collect();
            if module.last().is_some_and(|m| m == "mod" || m == "lib") {
                module.pop();
            }
            let code = strip(&std::fs::read_to_string(&p).unwrap());
            Some(File { rel, module, code })
        })
        .collect()
}

/// The text without comments, string and character literals (each replaced by a space, so
/// that no path runs across one).
fn strip(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == 'r'
            && (next == Some('"') || next == Some('#'))
            && !ident(b.get(i.wrapping_sub(1)))
        {
            // a raw string r"…" or r#"…"#
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            i = j;
            out.push(' ');
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push(' ');
        } else if c == '\'' {
            // a character literal ('x', '\n', '\u{..}'), or a lifetime ('a) left as it is
            if next == Some('\\') {
                let mut j = i + 2;
                while j < b.len() && b[j] != '\'' {
                    j += 1;
                }
                i = j + 1;
                out.push(' ');
            } else if b.get(i + 2) == Some(&'\'') {
                i += 3;
                out.push(' ');
            } else {
                out.push(c);
                i += 1;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn ident(c: Option<&char>) -> bool {
    c.is_some_and(|c| c.is_alphanumeric() || *c == '_')
}

/// The `use` declarations of a file's code, each as (its text, where it starts and ends).
fn uses(code: &str) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut at = 0;
    while let Some(k) = code[at..].find("use ") {
        let start = at + k;
        at = start + 4;
        // a `use` keyword: at a line's start, or after `pub`/`pub(…)`
        let before = code[..start].trim_end_matches([' ', '\t']);
        let ok = before.is_empty()
            || before.ends_with('\n')
            || before.ends_with('{')
            || before.ends_with(';')
            || before.ends_with("pub")
            || before.ends_with(')')
            // after an attribute on the same line: `#[cfg(test)] use …;`
            || before.ends_with(']');
        if !ok || (start > 0 && ident(Some(&(bytes[start - 1] as char)))) {
            continue;
        }
        let end = start + code[start..].find(';').expect("a use ends with ;");
        out.push((code[start + 4..end].trim().to_string(), start, end));
        at = end;
    }
    out
}

/// The full paths of a use tree (`a::{b, c::{d, e as f}}` → a::b, a::c::d, a::c::e).
fn expand(tree: &str) -> Vec<String> {
    let tree: String = tree.split_whitespace().collect::<Vec<_>>().join(" ");
    fn go(prefix: &str, t: &str, out: &mut Vec<String>) {
        let t = t.trim();
        if let Some(open) = t.find('{') {
            let head = t[..open].trim_end_matches("::").trim();
            let inner = &t[open + 1..t.rfind('}').unwrap()];
            let base = join(prefix, head);
            let mut depth = 0;
            let mut cur = String::new();
            for ch in inner.chars() {
                match ch {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => {}
                }
                if ch == ',' && depth == 0 {
                    go(&base, &cur, out);
                    cur.clear();
                } else {
                    cur.push(ch);
                }
            }
            if !cur.trim().is_empty() {
                go(&base, &cur, out);
            }
        } else {
            let name = t.split(" as ").next().unwrap().trim();
            if name == "self" {
                out.push(prefix.to_string());
            } else if !name.is_empty() {
                out.push(join(prefix, name));
            }
        }
    }
    fn join(a: &str, b: &str) -> String {
        match (a.is_empty(), b.is_empty()) {
            (true, _) => b.to_string(),
            (_, true) => a.to_string(),
            _ => format!("{a}::{b}"),
        }
    }
    let mut out = Vec::new();
    go("", &tree, &mut out);
    out
}

/// A path as written in `file` (crate::…, super::…, self::…) as a module path from the crate
/// root, or None for a path outside the crate.
fn resolve(file: &File, path: &str) -> Option<Vec<String>> {
    let mut parts = path.split("::").map(str::trim);
    let first = parts.next()?;
    let mut at: Vec<String> = match first {
        "crate" => Vec::new(),
        "self" => file.module.clone(),
        "super" => {
            let mut m = file.module.clone();
            m.pop();
            m
        }
        _ => return None,
    };
    for p in parts {
        if p == "super" {
            at.pop();
        } else {
            at.push(p.to_string());
        }
    }
    Some(at)
}

/// The file a module path lands in: the longest prefix that is a file of the library.
fn file_of<'a>(files: &'a [File], path: &[String]) -> Option<&'a File> {
    (1..=path.len())
        .rev()
        .find_map(|k| files.iter().find(|f| f.module == path[..k]))
}

fn layer(module: &[String]) -> Option<usize> {
    let top = module.first()?;
    LAYERS.iter().position(|l| l == top)
}

/// Where a path is written.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Written {
    /// In a `use` tree.
    Use,
    /// In code (`crate::x::f()`).
    Code,
    /// In a macro's body as `$crate::…`, which a macro needs (it expands in other files).
    Macro,
}

/// Every path a file's code names inside the crate: those of its `use` trees, those written
/// in its code and those a macro's body names through `$crate::` (read as `crate::`).
fn paths(file: &File) -> Vec<(String, Written)> {
    let mut out = Vec::new();
    let decls = uses(&file.code);
    for (tree, _, _) in &decls {
        for p in expand(tree) {
            out.push((p, Written::Use));
        }
    }
    let mut rest = file.code.clone();
    for (_, a, b) in decls.iter().rev() {
        rest.replace_range(*a..=*b, &" ".repeat(b - a + 1));
    }
    let mut i = 0;
    let chars: Vec<char> = rest.chars().collect();
    while i < chars.len() {
        let dollar = i > 0 && chars[i - 1] == '$';
        let at_word = i == 0 || dollar || !ident(chars.get(i - 1));
        let word: String = chars[i..].iter().take(7).collect();
        if at_word
            && (word.starts_with("crate::")
                || (!dollar && (word.starts_with("super::") || word.starts_with("self::"))))
        {
            let mut j = i;
            while j < chars.len() && (ident(chars.get(j)) || chars[j] == ':') {
                j += 1;
            }
            let p: String = chars[i..j].iter().collect();
            let how = if dollar {
                Written::Macro
            } else {
                Written::Code
            };
            out.push((p.trim_end_matches(':').to_string(), how));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// The macros a file exports (`#[macro_export] macro_rules! name`), which stand at the crate's
/// root wherever they are written: each name with the module of the file that defines it.
fn exported_macros(files: &[File]) -> BTreeMap<String, Vec<String>> {
    let mut out = BTreeMap::new();
    for f in files {
        let mut rest = f.code.as_str();
        while let Some(k) = rest.find("#[macro_export]") {
            rest = &rest[k + "#[macro_export]".len()..];
            let after = rest.trim_start();
            if let Some(def) = after.strip_prefix("macro_rules!") {
                let name: String = def
                    .trim_start()
                    .chars()
                    .take_while(|c| ident(Some(c)))
                    .collect();
                out.insert(name, f.module.clone());
            }
        }
    }
    out
}

struct Verdict {
    upward: Vec<String>,
    /// Paths into the crate that land in no layer (a crate-root name the check cannot place,
    /// or a `#[path]` module), which would otherwise pass unjudged.
    unplaced: Vec<String>,
    globs: Vec<String>,
    inline: Vec<String>,
    circles: Vec<Vec<String>>,
    layers: BTreeMap<String, usize>,
}

fn judge(files: &[File]) -> Verdict {
    let macros = exported_macros(files);
    let mut upward = Vec::new();
    let mut unplaced = Vec::new();
    let mut globs = Vec::new();
    let mut inline = Vec::new();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut layers = BTreeMap::new();
    for f in files {
        let own = layer(&f.module);
        if let Some(l) = own {
            *layers.entry(LAYERS[l].to_string()).or_insert(0) += 1;
        } else if f.rel != "lib.rs" {
            upward.push(format!(
                "{} is in no layer (core/src/{{{}}}/ or src/{{{}}}/)",
                f.rel,
                LAYERS[..CORE_LAYERS].join(","),
                LAYERS[CORE_LAYERS..].join(",")
            ));
        }
        for (tree, _, _) in uses(&f.code) {
            let public = f.code.contains(&format!("pub use {tree}"))
                || f.code.contains(&format!("pub(crate) use {tree}"))
                || f.code.contains(&format!("pub(super) use {tree}"));
            if public && tree.trim_end().ends_with('*') {
                globs.push(format!("{}: pub use {tree}", f.rel));
            }
        }
        if f.code.contains("#[path") {
            unplaced.push(format!(
                "{}: a #[path] module (the check places a file by where it sits)",
                f.rel
            ));
        }
        for (p, how) in paths(f) {
            let Some(mut target) = resolve(f, &p) else {
                continue;
            };
            if how == Written::Code && p.starts_with("crate::") {
                inline.push(format!("{}: {p}", f.rel));
            }
            // a crate-root macro is the layer of the file that defines it
            if let [name] = target.as_slice() {
                if let Some(m) = macros.get(name) {
                    target = m.clone();
                }
            }
            if own.is_some() && layer(&target).is_none() {
                unplaced.push(format!("{}: {p} names no layer", f.rel));
            }
            if let (Some(a), Some(b)) = (own, layer(&target)) {
                if b > a {
                    upward.push(format!(
                        "{} ({}) imports {p} ({})",
                        f.rel, LAYERS[a], LAYERS[b]
                    ));
                }
            }
            if let Some(g) = file_of(files, &target) {
                // a file's own children are below it; what it names of itself is no arrow
                if g.rel != f.rel && !g.module.starts_with(&f.module) {
                    edges
                        .entry(f.rel.clone())
                        .or_default()
                        .insert(g.rel.clone());
                }
            }
        }
    }
    Verdict {
        upward,
        unplaced,
        globs,
        inline,
        circles: circles(&edges),
        layers,
    }
}

/// The strongly connected groups of more than one file (Tarjan).
fn circles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let k = t.index.len();
        t.index.insert(v, k);
        t.low.insert(v, k);
        t.stack.push(v);
        t.on.insert(v);
        if let Some(ws) = t.edges.get(v) {
            for w in ws {
                let w = w.as_str();
                if !t.index.contains_key(w) {
                    visit(t, w);
                    let lw = t.low[w];
                    let lv = t.low[v];
                    t.low.insert(v, lv.min(lw));
                } else if t.on.contains(w) {
                    let iw = t.index[w];
                    let lv = t.low[v];
                    t.low.insert(v, lv.min(iw));
                }
            }
        }
        if t.low[v] == t.index[v] {
            let mut group = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(w);
                group.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if group.len() > 1 {
                group.sort();
                t.out.push(group);
            }
        }
    }
    let mut t = T {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    let nodes: Vec<&str> = edges.keys().map(String::as_str).collect();
    for v in nodes {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn core_src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("core/src")
}

#[test]
fn every_file_imports_only_from_its_layer_and_below_and_no_circle_is_left() {
    let files = library_files();
    let v = judge(&files);
    println!("layers (files): {:?}", v.layers);
    println!(
        "{} files; imports into a higher layer: {}; paths that land in no layer: {}; circles: {}; glob re-exports: {}; crate:: paths in code: {}",
        files.len(),
        v.upward.len(),
        v.unplaced.len(),
        v.circles.len(),
        v.globs.len(),
        v.inline.len()
    );
    let mut problems = Vec::new();
    problems.extend(v.upward.iter().map(|u| format!("upward: {u}")));
    problems.extend(v.unplaced.iter().map(|u| format!("unplaced: {u}")));
    problems.extend(
        v.circles
            .iter()
            .map(|c| format!("circle: {}", c.join(" -> "))),
    );
    problems.extend(v.globs.iter().map(|g| format!("glob re-export: {g}")));
    problems.extend(
        v.inline
            .iter()
            .map(|i| format!("import in code (not at the top): {i}")),
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(v.layers.len(), LAYERS.len(), "every layer holds files");
}

/// The check itself: an import into a higher layer, a circle, a glob re-export and an inline
/// path, each written into a copy of a file, are found.
#[test]
fn the_check_finds_an_upward_import_a_circle_a_glob_and_an_inline_path() {
    let mut files = library_files();
    let at = |files: &[File], rel: &str| files.iter().position(|f| f.rel == rel).unwrap();
    let layout = at(&files, "common/layout.rs");
    let model = at(&files, "common/model.rs");
    files[layout].code = format!("use crate::app::run::RunOptions;\n{}", files[layout].code);
    // model imports layout already: layout importing model closes a circle
    files[layout].code = format!("use crate::common::model::Model;\n{}", files[layout].code);
    files[model].code = format!("pub use crate::common::rng::*;\n{}", files[model].code);
    files[model].code += "\nfn stray() -> f64 { crate::common::model::G }\n";
    let v = judge(&files);
    println!(
        "found: {:?}; {:?}; {:?}; {:?}",
        v.upward, v.circles, v.globs, v.inline
    );
    assert!(v.upward.iter().any(|u| u.contains("app::run::RunOptions")));
    assert!(v
        .circles
        .iter()
        .any(|c| c.contains(&"common/layout.rs".to_string())
            && c.contains(&"common/model.rs".to_string())));
    assert!(v.globs.iter().any(|g| g.contains("common::rng::*")));
    assert!(v
        .inline
        .iter()
        .any(|i| i.contains("crate::common::model::G")));
}

/// Four ways an earlier check was fooled, each written into a copy of a file of the lowest
/// layer: a `#[path]` module (files are placed by where they sit), a crate-root macro of a
/// higher layer (`use crate::say;`), a `use` after an attribute on the same line, and a
/// macro's `$crate::` path into a higher layer. Each is found.
#[test]
fn the_check_is_not_fooled_by_path_modules_macros_attributes_or_dollar_crate() {
    let files = library_files();
    let at = |rel: &str| files.iter().position(|f| f.rel == rel).unwrap();
    let found = |rel: &str, line: &str| {
        let mut copy = library_files();
        copy[at(rel)].code = format!("{line}\n{}", copy[at(rel)].code);
        let v = judge(&copy);
        let all: Vec<String> = v.upward.into_iter().chain(v.unplaced).collect();
        println!("{line:?}: {all:?}");
        all.into_iter()
            .filter(|m| m.starts_with(rel))
            .collect::<Vec<_>>()
    };
    // each line written into common/layout.rs, and what the finding must name
    for (line, named) in [
        ("#[path =  ] mod elsewhere;", "#[path]"),
        ("use crate::say;", "crate::say (io)"),
        (
            "#[cfg(test)] use crate::{app::run::RunOptions};",
            "app::run::RunOptions",
        ),
        (
            "macro_rules! up { () => { $crate::app::run::RunOptions::default() }; }",
            "crate::app::run::RunOptions",
        ),
    ] {
        let got = found("common/layout.rs", line);
        assert!(got.iter().any(|m| m.contains(named)), "{line:?}: {got:?}");
    }
    // and the real library has each of these only where it is sound: the io layer's macros
    // name the io layer through $crate::
    let v = judge(&files);
    assert!(v.unplaced.is_empty(), "{:?}", v.unplaced);
}

#[test]
fn use_trees_expand_and_super_resolves() {
    assert_eq!(
        expand("crate::a::{b, c::{d, e as f}, self}"),
        [
            "crate::a::b",
            "crate::a::c::d",
            "crate::a::c::e",
            "crate::a"
        ]
    );
    let f = File {
        rel: "app/run/records.rs".into(),
        module: vec!["app".into(), "run".into(), "records".into()],
        code: String::new(),
    };
    assert_eq!(
        resolve(&f, "super::Place").unwrap(),
        ["app", "run", "Place"]
    );
    assert_eq!(
        resolve(&f, "super::super::sweep::Member").unwrap(),
        ["app", "sweep", "Member"]
    );
    assert_eq!(
        strip("let s = \"crate::x\"; // crate::y\nlet c = 'a'; fn f<'a>() {}"),
        "let s =  ; \nlet c =  ; fn f<'a>() {}"
    );
}

/// What the core may not name: the standard library's ways to the operating system (files,
/// threads, clocks, the environment, processes, the network, the platform's own modules,
/// the standard streams) and the crates that wrap one (a thread pool, a blocking executor,
/// signals).
const OS: [&str; 16] = [
    "std::fs",
    "std::thread",
    "std::time",
    "std::env",
    "std::process",
    "std::net",
    "std::os",
    "std::io::stdin",
    "std::io::stdout",
    "std::io::stderr",
    "Instant",
    "SystemTime",
    "rayon",
    "pollster",
    "ctrlc",
    "libc",
];

/// The crates the core may depend on: memory, arithmetic, formats and wgpu.
const CORE_DEPENDENCIES: [&str; 7] = [
    "anyhow",
    "bytemuck",
    "naga",
    "serde",
    "serde_json",
    "toml",
    "wgpu",
];

/// Where a core file names the operating system: each `use` path and each path in its code
/// that begins with (or, for a crate's or a type's name, holds as a word) one of [`OS`].
fn os_uses(files: &[File]) -> Vec<String> {
    let mut found = Vec::new();
    for f in files
        .iter()
        .filter(|f| layer(&f.module).is_some_and(|l| l < CORE_LAYERS))
    {
        let mut names: Vec<String> = uses(&f.code)
            .into_iter()
            .flat_map(|(tree, _, _)| expand(&tree))
            .collect();
        // every path written in code, `a::b::c` as one word
        let chars: Vec<char> = f.code.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            if ident(chars.get(i)) && (i == 0 || !ident(chars.get(i - 1))) {
                let mut j = i;
                while j < chars.len() && (ident(chars.get(j)) || chars[j] == ':') {
                    j += 1;
                }
                names.push(chars[i..j].iter().collect());
                i = j;
            } else {
                i += 1;
            }
        }
        for name in names {
            let name = name.trim_start_matches("::");
            let words: Vec<&str> = name.split("::").collect();
            for os in OS {
                let hit = if os.contains("::") {
                    name == os || name.starts_with(&format!("{os}::"))
                } else {
                    words.contains(&os)
                };
                if hit {
                    found.push(format!("{}: {name}", f.rel));
                }
            }
        }
    }
    found.sort();
    found.dedup();
    found
}

/// The core's dependencies, as core/Cargo.toml names them.
fn core_dependencies() -> Vec<String> {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("core/Cargo.toml"))
            .unwrap();
    let mut out = Vec::new();
    let mut inside = false;
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            inside = line == "[dependencies]";
        } else if inside && !line.is_empty() && !line.starts_with('#') {
            out.push(line.split('=').next().unwrap().trim().to_string());
        }
    }
    out
}

/// The core builds for a browser because it needs no operating system: none of its files
/// names one, and it depends on no crate beyond [`CORE_DEPENDENCIES`] (.ci/run builds it for
/// wasm32-unknown-unknown besides). The check itself: a clock, a thread pool and a file read,
/// each written into a copy of a core file, are found.
#[test]
fn the_core_names_no_operating_system() {
    let files = library_files();
    let core = files
        .iter()
        .filter(|f| layer(&f.module).is_some_and(|l| l < CORE_LAYERS))
        .count();
    let found = os_uses(&files);
    let deps = core_dependencies();
    println!("{core} core files; names of the operating system: {found:?}; dependencies: {deps:?}");
    assert!(core > 50, "the core's files are read ({core})");
    assert!(
        found.is_empty(),
        "the core names the OS:\n{}",
        found.join("\n")
    );
    let stray: Vec<&String> = deps
        .iter()
        .filter(|d| !CORE_DEPENDENCIES.contains(&d.as_str()))
        .collect();
    assert!(stray.is_empty(), "the core depends on {stray:?}");
    assert!(
        deps.iter().any(|d| d == "wgpu"),
        "the manifest is read: {deps:?}"
    );
    let at = |rel: &str| files.iter().position(|f| f.rel == rel).unwrap();
    for (rel, line, named) in [
        (
            "cpu/engine.rs",
            "use std::time::{Duration, Instant};",
            "std::time::Instant",
        ),
        (
            "cpu/mod.rs",
            "fn f() { rayon::join(|| 1, || 2); }",
            "rayon::join",
        ),
        ("common/model.rs", "use std::{fs, path::Path};", "std::fs"),
        (
            "sim/driver.rs",
            "fn g() -> std::thread::JoinHandle<()> { todo!() }",
            "std::thread::JoinHandle",
        ),
    ] {
        let mut copy = library_files();
        let k = at(rel);
        copy[k].code = format!("{}\n{line}\n", strip(&copy[k].code));
        let got = os_uses(&copy);
        assert!(
            got.iter().any(|m| m == &format!("{rel}: {named}")),
            "{line:?} in {rel}: {got:?}"
        );
    }
}
