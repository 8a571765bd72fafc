//! Parameter files (TOML): flat `name = value` lines that override the
//! docs/model.md defaults by the names of `Params::FIELDS` (SI units, listed in
//! docs/scenarios.md and by `halfcar params`), plus `wings = true|false`.
//!
//! Unknown keys and bad values are errors that name the file, the key and
//! the reason; the result is checked with `Params::validate()`.

use anyhow::{anyhow, Context, Result};
use halfcar_core::Params;
use std::fmt::Write as _;
use std::path::Path;

/// `params` with the overrides of the file at `path` applied and validated.
pub fn apply_file(params: &Params, path: &Path) -> Result<Params> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read parameter file {}", path.display()))?;
    apply_toml(params, &text).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// `params` with the overrides in TOML `text` applied and validated.
pub fn apply_toml(params: &Params, text: &str) -> Result<Params, String> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| e.to_string().trim_end().to_string())?;
    if let Some(hint) = looks_like_a_scenario(&table) {
        return Err(hint);
    }
    let mut out = *params;
    for (key, value) in &table {
        let fail = |reason: String| format!("key `{key}`: {reason}");
        if key == "wings" {
            out.wings = value.as_bool().ok_or_else(|| {
                fail(format!(
                    "must be true or false, not {}",
                    with_article(value.type_str())
                ))
            })?;
            continue;
        }
        // An unknown key is unknown whatever its value.
        if out.get(key).is_none() {
            return Err(fail(unknown_reason(key)));
        }
        let number = match value {
            toml::Value::Float(v) => *v,
            toml::Value::Integer(v) => *v as f64,
            other => {
                return Err(fail(format!(
                    "must be a number, not {}",
                    with_article(other.type_str())
                )))
            }
        };
        out.set(key, number).map_err(|e| fail(e.reason.into()))?;
    }
    out.validate()
        .map_err(|e| format!("key `{}`: {}", e.field, e.reason))?;
    Ok(out)
}

/// "a string", "an array", "an integer": a TOML type name with its article.
pub fn with_article(type_str: &str) -> String {
    let vowel = type_str.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {type_str}", if vowel { "an" } else { "a" })
}

/// Keys that only a scenario file has.
const SCENARIO_KEYS: [&str; 6] = ["duration", "drive", "road", "initial", "integrator", "dt"];

/// A hint when a scenario file was given where a parameter file belongs.
fn looks_like_a_scenario(table: &toml::Table) -> Option<String> {
    let found: Vec<&str> = SCENARIO_KEYS
        .iter()
        .copied()
        .filter(|k| table.contains_key(*k))
        .collect();
    (found.iter().any(|k| ["duration", "drive"].contains(k))).then(|| {
        format!(
            "this looks like a scenario file (it has {}), not a parameter file; use --scenario",
            found
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    })
}

/// True if most top-level keys of `text` are parameter names: a parameter
/// file given where a scenario belongs.
pub fn looks_like_params(text: &str) -> bool {
    let Ok(table) = text.parse::<toml::Table>() else {
        return false;
    };
    let params = Params::default();
    let known = table
        .keys()
        .filter(|k| params.get(k).is_some() || *k == "wings")
        .count();
    !table.contains_key("drive") && known > 0 && known * 2 >= table.len()
}

/// "unknown parameter", with the closest names if any is close.
pub fn unknown_reason(key: &str) -> String {
    let names: Vec<String> = closest_names(key)
        .iter()
        .map(|n| format!("`{n}`"))
        .collect();
    if names.is_empty() {
        "unknown parameter (`halfcar params` lists them all)".into()
    } else {
        format!("unknown parameter (did you mean {}?)", names.join(" or "))
    }
}

/// The parameter names closest to `key` (ties all given), if plausibly a typo.
pub fn closest_names(key: &str) -> Vec<&'static str> {
    let names = || Params::FIELDS.iter().map(|f| f.name).chain(["wings"]);
    let key = key.to_lowercase();
    let distance = |name: &str| strsim::damerau_levenshtein(&key, &name.to_lowercase());
    let Some(best) = names().map(distance).min() else {
        return Vec::new();
    };
    names()
        .filter(|name| distance(name) == best && best <= 2.max(name.len() / 3))
        .collect()
}

/// A TOML value that reads back as the same `f64`.
fn toml_float(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// `params` as a ready-to-edit parameter file, each line with its meaning
/// and unit as a comment.
pub fn render_toml(params: &Params) -> String {
    let mut out = String::new();
    out.push_str(
        "# halfcar parameter file: the car of docs/model.md, SI units.\n\
         # Keep only the lines you change; unknown names are errors.\n\
         # Use it with `halfcar simulate --params FILE` (or any command that builds a model).\n\n",
    );
    for f in Params::FIELDS {
        let value = params.get(f.name).unwrap_or(f64::NAN);
        let _ = writeln!(out, "# {} [{}]", f.doc, f.unit);
        let _ = writeln!(out, "{} = {}\n", f.name, toml_float(value));
    }
    out.push_str("# Wings on (true) or off (false); docs/model.md §4.9.\n");
    let _ = writeln!(out, "wings = {}", params.wings);
    out
}

/// The Markdown table of every parameter (name, unit, default, meaning), as
/// it appears in docs/scenarios.md.
pub fn markdown_table() -> String {
    let defaults = Params::default();
    let mut out = String::from("| name | unit | default | meaning |\n|---|---|---|---|\n");
    for f in Params::FIELDS {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} |",
            f.name,
            f.unit,
            toml_float(defaults.get(f.name).unwrap_or(f64::NAN)),
            f.doc
        );
    }
    out.push_str("| `wings` | true/false | false | Wings on (docs/model.md §4.9) |\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rendered_defaults_read_back_unchanged() {
        let p = Params::default();
        assert_eq!(apply_toml(&Params::default(), &render_toml(&p)), Ok(p));
        let mut q = p;
        q.k_s_r = 1600.0;
        q.c_b = 3.5e-5;
        q.wings = true;
        assert_eq!(apply_toml(&Params::default(), &render_toml(&q)), Ok(q));
    }

    #[test]
    fn overrides_apply_and_integers_are_numbers() {
        let p = apply_toml(
            &Params::default(),
            "k_s_r = 1600\nwings = true\nm_f = 120.5\n",
        )
        .unwrap();
        assert_eq!((p.k_s_r, p.m_f, p.wings), (1600.0, 120.5, true));
        assert_eq!(p.k_s_f, Params::default().k_s_f);
    }

    #[test]
    fn errors_name_the_key_and_the_reason() {
        let err = |text: &str| apply_toml(&Params::default(), text).unwrap_err();
        assert_eq!(
            err("k_s_rr = 1.0"),
            "key `k_s_rr`: unknown parameter (did you mean `k_s_r`?)"
        );
        assert_eq!(err("m_f = -3.0"), "key `m_f`: must be > 0");
        assert_eq!(
            err("m_f = \"heavy\""),
            "key `m_f`: must be a number, not a string"
        );
        assert_eq!(
            err("wings = 1"),
            "key `wings`: must be true or false, not an integer"
        );
        assert!(err("[car]\nm_f = 1.0").starts_with("key `car`: unknown parameter"));
        assert_eq!(
            err("colour = \"red\""),
            "key `colour`: unknown parameter (`halfcar params` lists them all)"
        );
        assert_eq!(
            err("m_f = [1.0]"),
            "key `m_f`: must be a number, not an array"
        );
        assert_eq!(
            err("M_F = 1.0"),
            "key `M_F`: unknown parameter (did you mean `m_f`?)"
        );
        assert!(err("zzzzzzzzzzzz = 1.0").contains("`halfcar params` lists them all"));
        assert!(err("m_f = ").contains("line 1"));
    }

    #[test]
    fn a_scenario_given_as_parameters_gets_a_hint_and_the_reverse_is_told() {
        let scenario = "duration = 2.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 300.0]\n";
        let err = apply_toml(&Params::default(), scenario).unwrap_err();
        assert!(
            err.contains("scenario file") && err.contains("--scenario"),
            "{err}"
        );
        assert!(looks_like_params(
            "m_f = 120.0\nk_s_r = 1600.0\nwings = true\n"
        ));
        assert!(!looks_like_params(scenario));
    }
}
