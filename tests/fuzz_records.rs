//! Damaged records through `analyze` and `report` (issue 45): a few hundred seeded cases, each
//! a copy of one short run with its series.csv or one strobe snapshot damaged at random — a
//! field set to NaN, ±inf, a huge or an empty value, the file cut at a byte, a line repeated,
//! dropped or moved, a strobe snapshot copied to another cycle's name, its header changed.
//! Each command must end (a time limit per case, far above the second it takes), exit 0 or 1
//! (a panic exits 101, a signal otherwise), and each refusal must name the damaged file.
//! Damage that leaves a readable record is read and listed (a dropped series row between two
//! others: rows are samples, and a run resumed with another `output.series_interval` has rows
//! at two spacings; a finite value out of the ordinary, as a speed of 1e30).

use common::bounded;
use std::path::{Path, PathBuf};
use std::time::Duration;

mod common;

const CASE: &str = "mixture-c-200-45hz-g2.25";
/// Cases, and the seed of the first: case k uses seed FIRST + k.
const CASES: u64 = 300;
const FIRST: u64 = 0x5eed_0045;
/// One in this many cases is also given to `report`.
const REPORT_EVERY: u64 = 3;
const HANG: Duration = Duration::from_secs(120);

/// splitmix64: the cases' random numbers, the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

const VALUES: [&str; 10] = [
    "NaN", "inf", "-inf", "1e30", "-1e300", "1e308", "", "abc", "0", "-0.5",
];

/// Damages `file` (series.csv or a strobe snapshot of `dir`) once; what it did, in words.
fn damage(rng: &mut Rng, dir: &Path, file: &Path) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let strobe = file.parent().unwrap().ends_with("strobe");
    // the first line of numbers: series.csv has its header, a snapshot three lines
    let first = if strobe { 3 } else { 1 };
    let line = first + rng.below(lines.len() - first);
    let what = match rng.below(7) {
        0 => {
            let mut f: Vec<String> = lines[line].split(',').map(String::from).collect();
            let (k, v) = (rng.below(f.len()), VALUES[rng.below(VALUES.len())]);
            f[k] = v.into();
            lines[line] = f.join(",");
            format!("line {} field {k} = {v:?}", line + 1)
        }
        1 => {
            let cut = rng.below(text.len());
            std::fs::write(file, &text.as_bytes()[..cut]).unwrap();
            return format!("cut at byte {cut} of {}", text.len());
        }
        2 => {
            lines.insert(line, lines[line].clone());
            format!("line {} repeated", line + 1)
        }
        3 => {
            let other = first + rng.below(lines.len() - first);
            lines.swap(line, other);
            format!("lines {} and {} swapped", line + 1, other + 1)
        }
        4 => {
            lines.remove(line);
            format!("line {} dropped", line + 1)
        }
        5 if strobe => {
            let copy = dir.join(format!("strobe/strobe-{:06}.csv", 10 + rng.below(5)));
            std::fs::copy(file, &copy).unwrap();
            return format!("copied to {}", copy.file_name().unwrap().to_str().unwrap());
        }
        6 if strobe => {
            let field = ["t", "step", "base_z"][rng.below(3)];
            let v = VALUES[rng.below(VALUES.len())];
            let header: Vec<String> = lines[1]
                .split(' ')
                .map(|w| {
                    if w.starts_with(&format!("{field}=")) {
                        format!("{field}={v}")
                    } else {
                        w.into()
                    }
                })
                .collect();
            lines[1] = header.join(" ");
            format!("header {field}={v}")
        }
        _ => {
            let k = rng.below(lines.len());
            lines.truncate(k.max(1));
            format!("only the first {} lines kept", k.max(1))
        }
    };
    std::fs::write(file, lines.join("\n") + "\n").unwrap();
    what
}

/// The one run every case copies: Mixture C of 200 with air, 0.05 s on one CPU thread (three
/// strobe snapshots, six snapshots with their gas grids).
fn base(root: &Path) -> PathBuf {
    let dir = root.join("base");
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{CASE}.toml"));
    let (code, _, err) = common::vibrobed(&[
        "run",
        s(&scenario),
        "--duration",
        "0.05",
        "--threads",
        "1",
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        s(&dir),
    ]);
    assert_eq!(code, 0, "{err}");
    dir
}

#[test]
fn damaged_series_and_strobe_files_are_refused_by_name_never_with_a_panic_or_a_hang() {
    let root = common::Scratch::new("fuzz-records");
    let base = base(&root);
    let strobes: Vec<String> = {
        let mut v: Vec<String> = std::fs::read_dir(base.join("strobe"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let (mut refused, mut accepted, mut reported) = (0, Vec::new(), 0);
    for k in 0..CASES {
        let mut rng = Rng(FIRST + k);
        let cases = root.join(format!("case-{k}"));
        let dir = cases.join(CASE);
        copy_dir(&base, &dir);
        let name = if rng.below(2) == 0 {
            "series.csv".to_string()
        } else {
            strobes[rng.below(strobes.len())].clone()
        };
        let file = if name == "series.csv" {
            dir.join(&name)
        } else {
            dir.join("strobe").join(&name)
        };
        let mut what = vec![damage(&mut rng, &dir, &file)];
        if rng.below(4) == 0 {
            what.push(damage(&mut rng, &dir, &file));
        }
        let case = format!("case {k}: {name}: {}", what.join("; "));
        let (code, err) =
            bounded(&["analyze", s(&dir)], HANG).unwrap_or_else(|| panic!("{case}: analyze hangs"));
        assert!(
            code == 0 || code == 1,
            "{case}: analyze exited {code}\n{err}"
        );
        if code == 1 {
            refused += 1;
            assert!(
                err.contains(&name),
                "{case}: the refusal does not name {name}:\n{err}"
            );
            assert!(
                !dir.join("analysis.json").exists(),
                "{case}: analysis.json after a refusal"
            );
        } else {
            accepted.push(case.clone());
        }
        if k % REPORT_EVERY == 0 {
            reported += 1;
            let _ = std::fs::remove_file(dir.join("analysis.json"));
            let out = root.join(format!("doc-{k}/results.md"));
            let (rc, rerr) = bounded(&["report", s(&cases), "--out", s(&out)], HANG)
                .unwrap_or_else(|| panic!("{case}: report hangs"));
            assert!(rc == 0 || rc == 1, "{case}: report exited {rc}\n{rerr}");
            if code == 1 {
                // the run is left out (or the report refused) naming the file analyze named
                let md = std::fs::read_to_string(&out).unwrap_or_default();
                assert!(
                    rerr.contains(&name) || md.contains(&name),
                    "{case}: the report (exit {rc}) does not name {name}:\n{rerr}\n{md}"
                );
            }
        }
        if k < 8 || code == 1 && refused <= 4 {
            println!("{case}: exit {code}: {}", err.lines().last().unwrap_or(""));
        }
        std::fs::remove_dir_all(&cases).unwrap();
        let _ = std::fs::remove_dir_all(root.join(format!("doc-{k}")));
    }
    println!(
        "{CASES} cases: {refused} refused by name, {} analysed, {reported} also reported; \
         the damage the analysis read:\n  {}",
        accepted.len(),
        accepted.join("\n  ")
    );
    assert!(
        refused > CASES / 3,
        "most damage must be refused: {refused} of {CASES}"
    );
}
