//! The message of a scenario the TOML reader rejected: the key by its dotted path, what the
//! key takes (its allowed range, the keys of its table or the names it accepts) and what to
//! do, instead of the Rust type serde names (`expected usize`, `expected struct Vehicle`).
//!
//! The allowed range is the validator's own: the value is replaced by a few values far
//! outside any range and the range the validator reports for that key is quoted, so the
//! message and [`Scenario::validate`] cannot disagree.

use std::ops::Range;

use toml::de::{DeTable, DeValue};

use super::*;

/// The message for `err`, which reading `text` as a scenario gave. A syntax error keeps
/// toml's own message (it shows the line and what is wrong there).
pub(super) fn explain(text: &str, err: &toml::de::Error) -> String {
    let (Some(span), Ok(doc)) = (err.span(), DeTable::parse(text)) else {
        return err.to_string();
    };
    let found = locate(doc.get_ref(), span.start, Vec::new());
    let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
    let reason = err.message().trim_end();
    let Some(found) = found else {
        return format!("line {line}: {reason}");
    };
    let path = found.path.join(".");
    // The tagged tables' and condition lists' own messages already name the dotted key.
    if reason.starts_with(path.as_str()) {
        return format!("{reason} (line {line})");
    }
    let (what, rest) = reason.split_once(", expected ").unwrap_or((reason, ""));
    let names = backticked(rest);
    let written = found.value.map(|v| format!(" = {}", text[v].trim()));
    let written = written.unwrap_or_default();
    if what.starts_with("unknown field") {
        let table = match &found.path[..found.path.len() - 1] {
            [] => "the top level".to_owned(),
            parent => format!("[{}]", parent.join(".")),
        };
        return format!(
            "{path} (line {line}): unknown key; {table} takes {}; check its spelling or remove it",
            names.join(", ")
        );
    }
    let default = default_at(&found.path);
    let keep = match &default {
        Some(d) if d.is_table() => " or leave it out for its defaults".to_owned(),
        Some(d) => format!(" or leave the key out for its default {d}"),
        None => String::new(),
    };
    if what.starts_with("unknown variant") {
        let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
        return format!(
            "{path}{written} (line {line}): expected one of {}; write one of them{keep}",
            quoted.join(", ")
        );
    }
    let expected = expected(text, &found.path, rest, default.as_ref());
    let todo = if expected.starts_with("a table") {
        format!("write [{path}] as a table of those keys")
    } else {
        "change the value".to_owned()
    };
    format!("{path}{written} (line {line}): expected {expected}; {todo}{keep}")
}

/// The key an error points at: its dotted path and, for a value that is not a table, where
/// the value is written.
struct Found {
    path: Vec<String>,
    value: Option<Range<usize>>,
}

/// The innermost key of `table` (at `path`) whose name or value holds the byte `at`.
fn locate(table: &DeTable, at: usize, path: Vec<String>) -> Option<Found> {
    let holds = |r: Range<usize>| r.start <= at && at < r.end.max(r.start + 1);
    for (key, value) in table {
        let mut here = path.clone();
        here.push(key.get_ref().to_string());
        let here_holds = holds(key.span()) || holds(value.span());
        match value.get_ref() {
            // A table's span may not cover its keys (a `[header]` table): look inside first.
            DeValue::Table(inner) => {
                if let Some(deeper) = locate(inner, at, here.clone()) {
                    return Some(deeper);
                }
                if here_holds {
                    return Some(Found {
                        path: here,
                        value: None,
                    });
                }
            }
            _ if here_holds => {
                return Some(Found {
                    path: here,
                    value: Some(value.span()),
                });
            }
            _ => {}
        }
    }
    None
}

/// The names between backticks in serde's "expected" text (`` `a` or `b` ``, `` one of `a`,
/// `b` ``).
fn backticked(s: &str) -> Vec<&str> {
    s.split('`').skip(1).step_by(2).collect()
}

/// The default scenario as TOML values.
fn defaults() -> toml::Table {
    toml::Table::try_from(Scenario::default()).unwrap_or_default()
}

/// The default value at `path`, if the default scenario writes one.
fn default_at(path: &[String]) -> Option<toml::Value> {
    let mut value = toml::Value::Table(defaults());
    for key in path {
        value = value.get(key)?.clone();
    }
    Some(value)
}

/// What the key at `path` takes, in words: the allowed range of a number, the keys of a
/// table, or the kind of value. `serde_expected` is serde's text (`usize`, `f64`,
/// `struct Vehicle`, ...), for keys the default scenario does not write.
fn expected(
    text: &str,
    path: &[String],
    serde_expected: &str,
    default: Option<&toml::Value>,
) -> String {
    let integer = matches!(default, Some(toml::Value::Integer(_)))
        || serde_expected.starts_with('u')
        || serde_expected.starts_with('i');
    let real = matches!(default, Some(toml::Value::Float(_))) || serde_expected.starts_with('f');
    if let Some(toml::Value::Table(t)) = default {
        let keys: Vec<&str> = t.keys().map(String::as_str).collect();
        return format!("a table with the keys {}", keys.join(", "));
    }
    if integer || real {
        let probes: &[toml::Value] = if integer {
            &[toml::Value::Integer(0), toml::Value::Integer(1 << 40)]
        } else {
            &[
                toml::Value::Float(-1e300),
                toml::Value::Float(1e300),
                toml::Value::Float(0.0),
            ]
        };
        let allowed = allowed_range(text, path, probes);
        return match (integer, allowed) {
            (true, Some(r)) if r.starts_with("integer") => format!("an {r}"),
            (true, Some(r)) => format!("an integer {r}"),
            (true, None) => "a whole number".to_owned(),
            (false, Some(r)) if r.starts_with(['(', '[']) => format!("a number in {r}"),
            (false, Some(r)) => format!("a number {r}"),
            (false, None) => "a number".to_owned(),
        };
    }
    match default {
        Some(toml::Value::String(_)) => "a string".to_owned(),
        Some(toml::Value::Boolean(_)) => "true or false".to_owned(),
        Some(toml::Value::Array(_)) => "a list".to_owned(),
        _ if serde_expected.starts_with("struct") || serde_expected.contains("map") => {
            "a table".to_owned()
        }
        _ if serde_expected.contains("sequence") => "a list".to_owned(),
        _ if serde_expected.contains("bool") => "true or false".to_owned(),
        _ if serde_expected.contains("string") => "a string".to_owned(),
        _ => serde_expected.to_owned(),
    }
}

/// The range the validator allows at `path`: each probe in turn replaces the value, in the
/// user's scenario and then in the default one, until the validator rejects it at `path` as
/// out of range.
fn allowed_range(text: &str, path: &[String], probes: &[toml::Value]) -> Option<String> {
    let field = path.join(".");
    let mine = toml::from_str::<toml::Table>(text).ok();
    let docs = mine.into_iter().chain(std::iter::once(defaults()));
    docs.into_iter().find_map(|doc| {
        probes.iter().find_map(|probe| {
            let mut doc = doc.clone();
            set(&mut doc, path, probe.clone())?;
            let scenario: Scenario = toml::Value::Table(doc).try_into().ok()?;
            match scenario.validate() {
                Err(ConfigError::OutOfRange {
                    field: f, allowed, ..
                }) if f == field => Some(allowed),
                _ => None,
            }
        })
    })
}

/// Sets the value at `path` of `doc` (creating the tables on the way); `None` if a key on
/// the way is not a table.
fn set(doc: &mut toml::Table, path: &[String], value: toml::Value) -> Option<()> {
    let (last, tables) = path.split_last()?;
    let mut table = doc;
    for key in tables {
        table = table
            .entry(key.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()?;
    }
    table.insert(last.clone(), value);
    Some(())
}
