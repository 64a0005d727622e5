//! `docs/interface.md` against the Rust wire layouts: each message's type name, size and
//! alignment, and every field's offset and size as its table lists them, in memory order.
//! A layout change that the document does not follow (or a document edit that the layout
//! does not have) fails here.

use std::collections::BTreeMap;

use shared_types::messages::wire_layouts;

/// One message as the document describes it.
#[derive(Debug, Default)]
struct Documented {
    type_name: String,
    size: usize,
    align: usize,
    /// (field, offset, type), in table order.
    fields: Vec<(String, usize, String)>,
}

/// The size of a documented type: `u8`, `u32`, `u64`, `i64`, `f64` and arrays `[T; N]`.
fn type_size(t: &str) -> Result<usize, String> {
    let t = t.trim();
    if let Some(inner) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
        let (elem, n) = inner
            .rsplit_once(';')
            .ok_or_else(|| format!("array type {t:?} without `; N`"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("array length in {t:?}"))?;
        return Ok(n * type_size(elem)?);
    }
    match t {
        "u8" => Ok(1),
        "u32" => Ok(4),
        "u64" | "i64" | "f64" => Ok(8),
        _ => Err(format!("unknown type {t:?}")),
    }
}

/// The number after `word` in `line` (`size 160 bytes` -> 160).
fn number_after(line: &str, word: &str) -> Option<usize> {
    let rest = &line[line.find(word)? + word.len()..];
    rest.split(|c: char| !c.is_ascii_digit())
        .find(|s| !s.is_empty())?
        .parse()
        .ok()
}

/// Reads the `### <Message>` sections of the document: the type-name line and the table.
fn parse(doc: &str) -> Result<BTreeMap<String, Documented>, String> {
    let mut out = BTreeMap::new();
    let mut current: Option<(String, Documented)> = None;
    for line in doc.lines() {
        if let Some(name) = line.strip_prefix("### ") {
            out.extend(current.take());
            current = Some((name.trim().to_string(), Documented::default()));
            continue;
        }
        if line.starts_with("## ") {
            out.extend(current.take());
            continue;
        }
        let Some((_, d)) = current.as_mut() else {
            continue;
        };
        if let Some(rest) = line.strip_prefix("Type name `") {
            d.type_name = rest.split('`').next().unwrap_or("").to_string();
            d.size = number_after(line, "size").ok_or("no size on the type-name line")?;
            d.align = number_after(line, "alignment").ok_or("no alignment")?;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | offset | `field` | type | unit | meaning |
        if cells.len() >= 6 && cells[2].starts_with('`') {
            let offset = cells[1]
                .parse()
                .map_err(|_| format!("offset {:?} of {}", cells[1], cells[2]))?;
            d.fields.push((
                cells[2].trim_matches('`').to_string(),
                offset,
                cells[3].to_string(),
            ));
        }
    }
    out.extend(current);
    Ok(out
        .into_iter()
        .filter(|(_, d)| !d.type_name.is_empty())
        .collect())
}

/// Every difference between the document and the Rust layouts, one line each.
fn differences(doc: &str) -> Vec<String> {
    let documented = match parse(doc) {
        Ok(d) => d,
        Err(e) => return vec![format!("cannot read the document: {e}")],
    };
    let mut diffs = Vec::new();
    for rust in wire_layouts() {
        let name = rust.name;
        let Some(d) = documented.get(name) else {
            diffs.push(format!(
                "{name}: no section `### {name}` with a type-name line"
            ));
            continue;
        };
        if d.type_name != rust.type_name {
            diffs.push(format!(
                "{name}: type name {:?}, Rust {:?}",
                d.type_name, rust.type_name
            ));
        }
        if (d.size, d.align) != (rust.size, rust.align) {
            diffs.push(format!(
                "{name}: size {} alignment {}, Rust {} and {}",
                d.size, d.align, rust.size, rust.align
            ));
        }
        let doc_names: Vec<&str> = d.fields.iter().map(|f| f.0.as_str()).collect();
        let rust_names: Vec<&str> = rust.fields.iter().map(|f| f.name).collect();
        if doc_names != rust_names {
            diffs.push(format!("{name}: fields {doc_names:?}, Rust {rust_names:?}"));
        }
        for (field, offset, ty) in &d.fields {
            let Some(r) = rust.fields.iter().find(|f| f.name == field) else {
                continue;
            };
            let (r_off, r_size) = (r.offset, r.size);
            if *offset != r_off {
                diffs.push(format!("{name}.{field}: offset {offset}, Rust {r_off}"));
            }
            match type_size(ty) {
                Ok(s) if s == r_size => {}
                Ok(s) => diffs.push(format!(
                    "{name}.{field}: type {ty} is {s} bytes, Rust {r_size}"
                )),
                Err(e) => diffs.push(format!("{name}.{field}: {e}")),
            }
        }
        // The table must cover the struct without gaps: the last field ends at the size.
        if let Some((field, offset, ty)) = d.fields.last()
            && let Ok(s) = type_size(ty)
            && offset + s != rust.size
        {
            diffs.push(format!(
                "{name}: the table ends at {} ({field}), the struct at {}",
                offset + s,
                rust.size
            ));
        }
    }
    diffs
}

fn document() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/interface.md");
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {path}: {e}"))
}

#[test]
fn the_document_matches_the_rust_layouts() {
    let diffs = differences(&document());
    assert!(
        diffs.is_empty(),
        "docs/interface.md differs from the wire layouts:\n{}",
        diffs.join("\n")
    );
}

/// The comparison can fail: a moved offset, a retyped field, a wrong type name and a
/// missing row are each found.
#[test]
fn an_edited_document_is_caught() {
    let doc = document();
    let edits = [
        (
            "| 1640 | `n_nodes` | u32 |",
            "| 1640 | `n_nodes` | u64 |",
            "GuidanceCommand.n_nodes: type u64",
        ),
        (
            "| 24 | `t_s` | f64 |",
            "| 28 | `t_s` | f64 |",
            "StateSample.t_s: offset 28",
        ),
        (
            "pmpc_cosim::CycleReport::v2",
            "pmpc_cosim::CycleReport::v1",
            "CycleReport: type name",
        ),
        (
            "| 105 | `saturated` | u8 | bool | 1 if a control hit its magnitude or rate limit |\n",
            "",
            "TickReport: fields",
        ),
    ];
    for (from, to, expected) in edits {
        assert!(doc.contains(from), "the document has no {from:?}");
        let diffs = differences(&doc.replacen(from, to, 1));
        assert!(
            diffs.iter().any(|d| d.starts_with(expected)),
            "editing {from:?} gave {diffs:?}"
        );
    }
}
