//! Seeded fuzz of the scenario and parameter file parsers: thousands of
//! mutated TOML documents (lines dropped, doubled or cut, keys misspelt,
//! values swapped for strings, arrays, tables, huge, tiny, negative or
//! non-finite numbers). The parsers never panic, and every refusal either
//! names a key, points at a line, or says why. The generator is a fixed
//! xorshift, so a failure is the same on every run; the documents are small
//! and random roads short, so the test takes a few seconds.

use halfcar_core::Params;
use halfcar_sim::paramfile::{apply_toml, render_toml};
use halfcar_sim::Scenario;

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len())]
    }
}

/// Values to put where a value was.
const VALUES: [&str; 24] = [
    "\"red\"",
    "[]",
    "[1.0]",
    "[[0.0, 1.0, 2.0]]",
    "{ a = 1 }",
    "true",
    "0",
    "-1",
    "-1.0e300",
    "1e300",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "1e3",
    "1e6",
    "0.001",
    "3",
    "4000000000",
    "\"iso8608\"",
    "\"table\"",
    "\"bump\"",
    "1979-05-27T07:32:00Z",
    "\"\"",
];

/// One mutation of `doc`.
fn mutate(rng: &mut XorShift, doc: &str) -> String {
    let mut lines: Vec<String> = doc.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return String::new();
    }
    for _ in 0..1 + rng.below(3) {
        let i = rng.below(lines.len());
        match rng.below(7) {
            0 => {
                lines.remove(i);
                if lines.is_empty() {
                    break;
                }
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => {
                let l = &lines[i];
                let cut = rng.below(l.len() + 1);
                lines[i] = l.chars().take(cut).collect();
            }
            3 | 4 => {
                if let Some((k, _)) = lines[i].split_once('=') {
                    lines[i] = format!("{k}= {}", rng.pick(&VALUES));
                }
            }
            5 => {
                if let Some((k, v)) = lines[i].split_once('=') {
                    let mut k: Vec<char> = k.trim().chars().collect();
                    if !k.is_empty() {
                        let at = rng.below(k.len());
                        k[at] = (b'a' + rng.below(26) as u8) as char;
                    }
                    lines[i] = format!("{} ={v}", k.into_iter().collect::<String>());
                }
            }
            _ => {
                let extra = rng.pick(&[
                    "[road]",
                    "[drive]",
                    "[initial]",
                    "kind = \"table\"",
                    "kind = \"state\"",
                    "colour = \"red\"",
                    "q = [0.0]",
                    "rows = [[0.0, 0.0]]",
                    "points = []",
                    "wings = 1",
                    "[drive.extra]",
                    "dt = 1e-12",
                ]);
                lines.insert(i, extra.to_string());
            }
        }
    }
    lines.join("\n")
}

/// A refusal that tells the user something: a key in backticks, a TOML
/// parse position, or a hint.
fn says_why(err: &str) -> bool {
    err.contains('`') || err.contains("line ") || err.contains("looks like")
}

/// Scenario documents: the examples with fast roads, and a short ISO 8608 road.
fn scenario_seeds() -> Vec<String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut docs: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| !p.to_string_lossy().contains("iso8608"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    assert!(docs.len() >= 5, "examples/*.toml are the seeds");
    docs.push(
        "duration = 2.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 300.0]\n\
         [road]\nkind = \"iso8608\"\nclass = \"C\"\nseed = 7\nlength = 20.0\n\
         n_min = 0.05\nn_max = 2.0\ndx = 0.1\n"
            .into(),
    );
    docs
}

#[test]
fn mutated_scenario_files_never_panic_and_every_refusal_says_why() {
    let seeds = scenario_seeds();
    let mut rng = XorShift(0x2545_F491_4F6C_DD1D);
    let (mut ok, mut refused) = (0, 0);
    for i in 0..3000 {
        let doc = mutate(&mut rng, &seeds[i % seeds.len()]);
        let result = std::panic::catch_unwind(|| Scenario::from_toml(&doc, "fuzz"));
        match result {
            Err(_) => panic!("document {i} panicked the scenario parser:\n{doc}"),
            Ok(Ok(s)) => {
                ok += 1;
                assert!(
                    s.check_steps().is_ok(),
                    "document {i} passed unbounded:\n{doc}"
                );
            }
            Ok(Err(e)) => {
                refused += 1;
                let err = format!("{e:#}");
                assert!(says_why(&err), "document {i}: `{err}` says nothing:\n{doc}");
            }
        }
    }
    assert!(
        ok > 100 && refused > 500,
        "{ok} accepted, {refused} refused"
    );
}

#[test]
fn mutated_parameter_files_never_panic_and_every_refusal_names_a_key() {
    let seed_doc = render_toml(&Params::default());
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let (mut ok, mut refused) = (0, 0);
    for i in 0..3000 {
        let doc = mutate(&mut rng, &seed_doc);
        let result = std::panic::catch_unwind(|| apply_toml(&Params::default(), &doc));
        match result {
            Err(_) => panic!("document {i} panicked the parameter parser:\n{doc}"),
            Ok(Ok(p)) => {
                ok += 1;
                assert!(p.validate().is_ok());
            }
            Ok(Err(err)) => {
                refused += 1;
                assert!(says_why(&err), "document {i}: `{err}` says nothing:\n{doc}");
            }
        }
    }
    assert!(
        ok > 100 && refused > 500,
        "{ok} accepted, {refused} refused"
    );
}
