//! One-line parse errors: toml's multi-line report condensed to
//! `line L, column C: message (key a.b[2].c)`.
//!
//! toml 0.9's `de::Error` offers `message()` and `span()` (a byte range); its key path
//! is private. The key is found again by parsing the document into spanned values
//! ([`DeTable`]) and taking the deepest key or value whose span holds the error's.
//! Plan segments are internally tagged (`kind = "…"`), so serde reports their errors
//! on the whole `robot.plan` array: each segment is then deserialized again on its own
//! to find which one fails, and the field is read off the message.

use std::ops::Range;

use serde::Deserialize;
use toml::de::{DeTable, DeValue};

use crate::SceneError;
use crate::plan::PlanSegment;

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn render(path: &[Step]) -> String {
    let mut out = String::new();
    for step in path {
        match step {
            Step::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// The condensed, one-line form of a toml deserialization error.
pub(crate) fn parse_error(error: &toml::de::Error, text: &str, origin: &str) -> SceneError {
    let mut message = one_line(error.message());
    let mut at = error.span().map(|s| s.start);
    let mut path = Vec::new();
    if let (Some(span), Ok(document)) = (error.span(), DeTable::parse(text)) {
        if !span.is_empty() {
            search_table(document.get_ref(), &span, &mut Vec::new(), &mut path);
        }
        if is_plan(&path)
            && let Some((index, segment_at, segment_error)) = failing_segment(text, &document)
        {
            path.truncate(2);
            path.push(Step::Index(index));
            message = one_line(segment_error.message());
            at = Some(segment_at);
            if let Some((field, field_at)) = field_of(&message, text, &document, index) {
                path.push(Step::Key(field));
                at = field_at.or(at);
            }
        } else if let Some(field) = quoted_after(&message, "missing field `") {
            path.push(Step::Key(field));
        }
    }
    let (line, column) = at.map_or((None, None), |offset| {
        let (line, column) = line_column(text, offset);
        (Some(line), Some(column))
    });
    SceneError::Parse {
        origin: origin.to_owned(),
        line,
        column,
        key: (!path.is_empty()).then(|| render(&path)),
        message,
    }
}

fn one_line(message: &str) -> String {
    message
        .trim()
        .split('\n')
        .map(str::trim)
        .collect::<Vec<_>>()
        .join("; ")
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end
}

/// Depth-first search for the deepest key or value whose span holds `span`. Every
/// table is searched, not only those whose span holds it: a `[table]`'s span is its
/// header, its keys lie below.
fn search_table(table: &DeTable, span: &Range<usize>, route: &mut Vec<Step>, best: &mut Vec<Step>) {
    for (key, value) in table.iter() {
        route.push(Step::Key(key.get_ref().to_string()));
        if (contains(&key.span(), span) || contains(&value.span(), span))
            && route.len() > best.len()
        {
            best.clone_from(route);
        }
        search_value(value.get_ref(), span, route, best);
        route.pop();
    }
}

fn search_value(value: &DeValue, span: &Range<usize>, route: &mut Vec<Step>, best: &mut Vec<Step>) {
    match value {
        DeValue::Table(table) => search_table(table, span, route, best),
        DeValue::Array(array) => {
            for (i, element) in array.iter().enumerate() {
                route.push(Step::Index(i));
                if contains(&element.span(), span) && route.len() > best.len() {
                    best.clone_from(route);
                }
                search_value(element.get_ref(), span, route, best);
                route.pop();
            }
        }
        _ => {}
    }
}

/// `robot.plan` or `robot.plan[i]`: where serde puts a plan segment's errors (a
/// `[[robot.plan]]` array's span is its first header, that is, its first element's).
fn is_plan(path: &[Step]) -> bool {
    matches!(path, [Step::Key(a), Step::Key(b), ..] if a == "robot" && b == "plan")
        && path.len() <= 3
        && path
            .get(2)
            .is_none_or(|step| matches!(step, Step::Index(_)))
}

fn plan_elements<'a, 'i>(document: &'a DeTable<'i>) -> Option<&'a toml::de::DeArray<'i>> {
    document
        .get("robot")?
        .get_ref()
        .get("plan")?
        .get_ref()
        .as_array()
}

/// The first plan segment that fails on its own: its index, where it starts and why.
fn failing_segment(
    text: &str,
    document: &toml::Spanned<DeTable>,
) -> Option<(usize, usize, toml::de::Error)> {
    let table: toml::Table = toml::from_str(text).ok()?;
    let segments = table.get("robot")?.get("plan")?.as_array()?;
    let spans = plan_elements(document.get_ref())?;
    segments.iter().enumerate().find_map(|(i, segment)| {
        let error = PlanSegment::deserialize(segment.clone()).err()?;
        Some((i, spans.get(i).map_or(0, |s| s.span().start), error))
    })
}

/// The field of segment `index` a message is about, and where its key starts.
fn field_of(
    message: &str,
    text: &str,
    document: &toml::Spanned<DeTable>,
    index: usize,
) -> Option<(String, Option<usize>)> {
    let element = plan_elements(document.get_ref())?
        .get(index)?
        .get_ref()
        .as_table()?;
    let key_at = |field: &str| {
        element
            .iter()
            .find(|(k, _)| k.get_ref() == field)
            .map(|(k, _)| k.span().start)
    };
    for prefix in ["missing field `", "unknown field `"] {
        if let Some(field) = quoted_after(message, prefix) {
            let at = key_at(&field);
            return Some((field, at));
        }
    }
    // "invalid type: string \"a\", expected f64": the one field holding such a value.
    let unexpected = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "))
        .and_then(|rest| rest.split(", expected").next());
    let length = message
        .strip_prefix("invalid length ")
        .and_then(|rest| rest.split(',').next())
        .and_then(|n| n.parse::<usize>().ok());
    let mut candidates = element.iter().filter(|(k, v)| {
        k.get_ref() != "kind"
            && match (unexpected, length) {
                (Some(u), _) => describe(v.get_ref(), &text[v.span()]) == u,
                (None, Some(n)) => v.get_ref().as_array().is_some_and(|a| a.len() == n),
                (None, None) => false,
            }
    });
    let (key, _) = candidates.next()?;
    if candidates.next().is_some() {
        return None;
    }
    Some((key.get_ref().to_string(), Some(key.span().start)))
}

/// A value described as serde's `Unexpected` displays it.
fn describe(value: &DeValue, source: &str) -> String {
    match value {
        DeValue::String(s) => format!("string {s:?}"),
        DeValue::Integer(_) => format!("integer `{}`", source.replace('_', "")),
        DeValue::Float(_) => format!("floating point `{source}`"),
        DeValue::Boolean(b) => format!("boolean `{b}`"),
        DeValue::Array(_) => "sequence".to_owned(),
        DeValue::Table(_) => "map".to_owned(),
        DeValue::Datetime(_) => "datetime".to_owned(),
    }
}

/// The text between `prefix` (which ends in a backtick) and the next backtick.
fn quoted_after(message: &str, prefix: &str) -> Option<String> {
    let rest = message.strip_prefix(prefix)?;
    Some(rest.split('`').next()?.to_owned())
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_from_one_in_characters() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        assert_eq!(line_column(text, 9), (2, 3));
        assert_eq!(line_column(text, 100), (3, 1));
    }

    #[test]
    fn messages_become_one_line() {
        assert_eq!(one_line("a\n  b\n"), "a; b");
    }
}
