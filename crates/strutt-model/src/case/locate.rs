//! Where in a TOML case file an error is: the line and column of the key it is about.
//!
//! The `toml` crate locates syntax errors and unknown keys itself, but two kinds of error
//! come back at the wrong place or unnamed:
//! - a value checked after parsing (`[gear]` is read through `GearInput` and validated as a
//!   whole, e.g. a rectangular stiffness given both as `stiffness_ratio` and `variation_pp`)
//!   is reported at the start of its table (`[gear]`, line 1 column 1) — the message names
//!   the field (`gear.stiffness`), so the error is moved to that key;
//! - a key given twice is reported as "duplicate key" without its name — the name and the
//!   line of its first definition are added.

use std::ops::Range;
use toml::de::{DeTable, DeValue};

/// The message of a TOML deserialisation error, located as described in the module docs and
/// formatted like the `toml` crate's own errors ("TOML parse error at line L, column C",
/// the line, a caret under the span, the message).
pub fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim_end();
    let Some(span) = e.span() else {
        return e.to_string().trim_end().to_string();
    };
    if msg == "duplicate key" {
        return duplicate_key(text, span);
    }
    if let Some(field) = named_field(msg)
        && let Ok(doc) = DeTable::parse(text)
        && let Some(key) = deepest_key(doc.get_ref(), &field)
        && key.start > span.start
    {
        return render(text, key, msg);
    }
    e.to_string().trim_end().to_string()
}

/// The first `a.b.c` in backquotes of a message: the field an error is about.
fn named_field(msg: &str) -> Option<Vec<String>> {
    let mut parts = msg.split('`');
    parts.next()?;
    while let Some(inside) = parts.next() {
        let path: Vec<String> = inside.split('.').map(str::to_string).collect();
        if !inside.is_empty()
            && path.len() >= 2
            && path.iter().all(|p| {
                !p.is_empty()
                    && p.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            })
        {
            return Some(path);
        }
        parts.next();
    }
    None
}

/// The span of the deepest key of `path` present in the document, if it is more than the
/// top-level table.
fn deepest_key(doc: &DeTable<'_>, path: &[String]) -> Option<Range<usize>> {
    let mut table = doc;
    let mut found = None;
    for (depth, name) in path.iter().enumerate() {
        let (k, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == name)?;
        if depth >= 1 {
            found = Some(k.span());
        }
        match v.get_ref() {
            DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    found
}

/// "duplicate key": name it (with its table) and give the line of the first definition.
fn duplicate_key(text: &str, span: Range<usize>) -> String {
    let key = text.get(span.clone()).unwrap_or("").trim();
    let path = dotted_path(text, span.clone());
    let line_start = text[..span.start].rfind('\n').map_or(0, |i| i + 1);
    let msg = match first_definition(text, &path, key, line_start) {
        Some(f) => format!(
            "duplicate key `{path}`: `{key}` is given twice (first at line {}, again here); give it once",
            line_col(text, f).0
        ),
        None => format!("duplicate key `{path}`: `{key}` is given twice; give it once"),
    };
    render(text, span, &msg)
}

/// The dotted path of the key at `span`: the enclosing `[table]` header (or the header
/// itself when the key is in one) and the key, e.g. `gear.stiffness`.
fn dotted_path(text: &str, span: Range<usize>) -> String {
    let line_start = text[..span.start].rfind('\n').map_or(0, |i| i + 1);
    let head = text[line_start..span.end].trim();
    let clean = |s: &str| {
        s.trim_start_matches('[')
            .trim_end_matches(']')
            .split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect::<Vec<_>>()
            .join(".")
    };
    if head.starts_with('[') {
        return clean(head);
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| clean(l.split(']').next().unwrap_or(l)));
    match table {
        Some(t) if !t.is_empty() => format!("{t}.{}", clean(head)),
        _ => clean(head),
    }
}

/// The first place before `before` where the key `path` is defined: a `key =` line in its
/// table, or its `[path]` header.
fn first_definition(text: &str, path: &str, key: &str, before: usize) -> Option<usize> {
    let mut offset = 0;
    for line in text[..before].split_inclusive('\n') {
        let lead = line.len() - line.trim_start().len();
        let t = line.trim_start();
        let at = offset + lead;
        offset += line.len();
        let end = if t.starts_with('[') {
            // A header: the span of the path in it, up to the key.
            let inner = t.trim_start_matches('[');
            inner
                .find(key)
                .map(|i| at + (t.len() - inner.len()) + i + key.len())
        } else if let Some(rest) = t.strip_prefix(key)
            && rest.trim_start().starts_with(['=', '.'])
        {
            Some(at + key.len())
        } else {
            None
        };
        if let Some(end) = end
            && dotted_path(text, at..end) == path
        {
            return Some(at);
        }
    }
    None
}

/// 1-based line and column (in characters) of a byte offset.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count()
        + 1;
    (line, col)
}

/// The `toml` crate's error layout at `span` with `msg`.
fn render(text: &str, span: Range<usize>, msg: &str) -> String {
    let (line, col) = line_col(text, span.start);
    let content = text.lines().nth(line - 1).unwrap_or("");
    let gutter = " ".repeat(line.to_string().len());
    let width = text
        .get(span.clone())
        .map_or(1, |s| s.lines().next().unwrap_or("").chars().count())
        .max(1);
    format!(
        "TOML parse error at line {line}, column {col}\n{gutter} |\n{line} | {content}\n{gutter} | {}{}\n{msg}",
        " ".repeat(col - 1),
        "^".repeat(width)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        let e = toml::from_str::<crate::case::CaseFile>(text).unwrap_err();
        toml_error(text, &e)
    }

    const GEAR: &str = "[gear]\npinion_teeth = 19\ngear_teeth = 87\nmodule_mm = 4.0\n\
        pinion_inertia = 2.0e-3\ngear_inertia = 0.35\nmesh_stiffness = 2.9e8\n";

    #[test]
    fn a_validated_field_is_located_at_its_key() {
        // Line 8: the stiffness given by two forms at once (the toml crate alone says line 1).
        let text = format!(
            "{GEAR}stiffness = {{ kind = \"rectangular\", contact_ratio = 1.6, variation_pp = 25.0, stiffness_ratio = 0.7 }}\ntorque = 180.0\n"
        );
        let m = err(&text);
        assert!(m.starts_with("TOML parse error at line 8, column 1"), "{m}");
        assert!(m.contains("8 | stiffness = {"), "{m}");
        assert!(m.contains("`gear.stiffness`"), "{m}");
    }

    #[test]
    fn a_duplicate_key_is_named_with_both_lines() {
        let m = err(&format!("{GEAR}torque = 180.0\nmesh_stiffness = 3e8\n"));
        assert!(m.starts_with("TOML parse error at line 9, column 1"), "{m}");
        assert!(
            m.contains("duplicate key `gear.mesh_stiffness`") && m.contains("first at line 7"),
            "{m}"
        );
        // An inline table and a [gear.stiffness] table for the same key.
        let m = err(&format!(
            "{GEAR}stiffness = {{ kind = \"cosine\", kappa = 0.1 }}\n\n[gear.stiffness]\nkind = \"cosine\"\nkappa = 0.2\n"
        ));
        assert!(
            m.starts_with("TOML parse error at line 10, column 7"),
            "{m}"
        );
        assert!(
            m.contains("duplicate key `gear.stiffness`") && m.contains("first at line 8"),
            "{m}"
        );
    }

    #[test]
    fn syntax_errors_keep_the_crate_location() {
        let m = err("[model]\nzeta = = 1\n");
        assert!(m.contains("line 2"), "{m}");
    }
}
