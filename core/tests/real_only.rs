//! The core computes in `Real` and calls elementary functions only through
//! `core/src/real.rs`, so a single-precision build changes that one module.
//! This reads every source file of `core/src` outside the host-side
//! analyses that stay `f64` (docs/embedded.md) and fails, naming the file
//! and line, on a `libm::` call, an `f64` in code, or an elementary
//! function called as a float method (`x.sqrt()`: on a std host that is
//! not `libm`, so its bits could differ from the firmware's).

use std::fs;
use std::path::{Path, PathBuf};

/// Files (relative to `core/src`) that may use `f64` and `libm` directly:
/// the number type itself, the record row at the boundary (CSV, IPC), and
/// the host-side analyses (equilibrium, linearization and the linear
/// plant, modes, FRF).
const STAYS_F64: [&str; 5] = [
    "real.rs",
    "record.rs",
    "equilibrium.rs",
    "modal.rs",
    "frf.rs",
];
/// Folders (relative to `core/src`) that stay `f64`, as `STAYS_F64`.
const STAYS_F64_DIRS: [&str; 1] = ["linear"];

/// Float methods that are elementary functions (`crate::real` has them).
const ELEMENTARY_METHODS: [&str; 24] = [
    "sqrt", "cbrt", "sin", "cos", "tan", "sin_cos", "asin", "acos", "atan", "atan2", "sinh",
    "cosh", "tanh", "exp", "exp2", "exp_m1", "ln", "log", "log2", "log10", "ln_1p", "powf", "powi",
    "hypot",
];

/// The code of one line, without comments and string literals; `in_string`
/// carries a string literal that goes on over the line's end.
fn code_of(line: &str, in_string: &mut bool) -> String {
    let mut code = String::new();
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        if *in_string {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => *in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => {
                *in_string = true;
                code.push(' ');
            }
            // A char literal (`'"'`, `'\''`), not a lifetime (`'a`): skipped,
            // so that its quote does not open a string.
            '\'' => {
                let mut ahead = chars.clone();
                let literal = match ahead.next() {
                    Some('\\') => {
                        ahead.next();
                        ahead.find(|&c| c == '\'').is_some()
                    }
                    Some(_) => ahead.next() == Some('\''),
                    None => false,
                };
                if literal {
                    chars = ahead;
                    code.push(' ');
                } else {
                    code.push(c);
                }
            }
            '/' if chars.peek() == Some(&'/') => break,
            _ => code.push(c),
        }
    }
    code
}

/// `word` occurs in `code` as a whole identifier.
fn has_word(code: &str, word: &str) -> bool {
    code.match_indices(word).any(|(at, _)| {
        let ident = |c: char| c.is_alphanumeric() || c == '_';
        let before = code[..at].chars().next_back().is_some_and(ident);
        let after = code[at + word.len()..].chars().next().is_some_and(ident);
        !before && !after
    })
}

/// What is wrong with one line of code, if anything.
fn problem(code: &str) -> Option<String> {
    if code.contains("libm::") {
        return Some("calls `libm` directly: use `crate::real::…`".into());
    }
    if has_word(code, "f64") {
        return Some(
            "names `f64`: write `Real` (`crate::real::Real`, `crate::real::consts`)".into(),
        );
    }
    ELEMENTARY_METHODS
        .iter()
        .find(|m| code.contains(&format!(".{m}(")))
        .map(|m| format!("calls `.{m}()` as a float method: use `crate::real::…`"))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn stays_f64(relative: &Path) -> bool {
    STAYS_F64.iter().any(|f| relative == Path::new(f))
        || STAYS_F64_DIRS.iter().any(|d| relative.starts_with(d))
}

/// Every problem in the converted files under `src`, as `file:line: why`.
fn problems(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    sources(src, &mut files);
    files.sort();
    let mut found = Vec::new();
    for file in files {
        let relative = file.strip_prefix(src).unwrap();
        if stays_f64(relative) {
            continue;
        }
        let text = fs::read_to_string(&file).unwrap();
        let mut in_string = false;
        for (n, line) in text.lines().enumerate() {
            if let Some(why) = problem(&code_of(line, &mut in_string)) {
                found.push(format!("core/src/{}:{}: {why}", relative.display(), n + 1));
            }
        }
    }
    found
}

#[test]
fn converted_modules_compute_in_real_through_the_real_module() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let found = problems(&src);
    assert!(
        found.is_empty(),
        "not through `Real`:\n{}",
        found.join("\n")
    );
    // The scan saw the modules it guards.
    for guarded in ["model/forces.rs", "events.rs", "plant.rs", "signals/rng.rs"] {
        assert!(
            src.join(guarded).is_file(),
            "{guarded} moved: update this test"
        );
    }
}

#[test]
fn the_scan_finds_each_kind_of_direct_use_and_skips_comments_and_strings() {
    let line = |text: &str| problem(&code_of(text, &mut false));
    assert!(line("    let r = libm::sqrt(x);").is_some());
    assert!(line("    let r: f64 = x;").is_some());
    assert!(line("    let pi = core::f64::consts::PI;").is_some());
    assert!(line("    let y = x.sqrt() + z.sin_cos().0;").is_some());
    assert!(line("    let y = crate::real::sqrt(x); // not libm::sqrt(x), f64").is_none());
    // A quote in a char literal opens no string; a lifetime is code.
    assert!(line("    let q = '\"'; let r = libm::sqrt(x);").is_some());
    assert!(line("    let q = '\\''; let r = libm::sqrt(x);").is_some());
    assert!(line("    fn f<'a>(x: &'a f64) {}").is_some());
    assert!(line("    f.write_str(\"an f64 from libm::\")").is_none());
    assert!(line("    let f64_bits = x.abs().to_bits();").is_none());
    // A string that goes on over the line's end hides the next line too.
    let mut in_string = false;
    assert!(problem(&code_of("    let s = \"first line", &mut in_string)).is_none());
    assert!(problem(&code_of("    f64 libm:: x.sqrt() \";", &mut in_string)).is_none());
    assert!(!in_string);
}
