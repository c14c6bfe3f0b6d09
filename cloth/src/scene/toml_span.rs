//! From TOML text to what a message needs: the 1-based line and column of a byte offset, the key
//! path at a parse error's span, and the span of the value at a key path.

use std::ops::Range;

use toml::de::{DeTable, DeValue};

use super::validate::Seg;
use crate::error::Error;

/// Turn a toml error into ours: 1-based line and column from the span, and the key path found
/// by walking the spanned document to the innermost key whose key or value covers the span.
pub(super) fn toml_error(src: &str, source_name: &str, e: &toml::de::Error) -> Error {
    let span = e.span();
    let (line, column) = match &span {
        Some(s) => {
            let (l, c) = line_col(src, s.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    let key = match (&span, DeTable::parse(src)) {
        (Some(s), Ok(doc)) => {
            let mut path = String::new();
            key_at(doc.get_ref(), s, &mut path);
            path
        }
        _ => String::new(),
    };
    Error::Scene {
        source_name: source_name.to_string(),
        line,
        column,
        key,
        message: e.message().trim().to_string(),
    }
}

fn covers(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.start < outer.end.max(outer.start + 1)
}

fn key_at(table: &DeTable<'_>, span: &Range<usize>, path: &mut String) {
    for (k, v) in table.iter() {
        let in_key = covers(&k.span(), span);
        let in_val = covers(&v.span(), span);
        if in_key || in_val {
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(k.get_ref());
            if in_val {
                value_key_at(v.get_ref(), span, path);
            }
            return;
        }
    }
    // Header tables (`[cloth]`) may span only their header; fall back to the nearest table whose
    // contents come before the span, so an unknown key inside `[cloth]` still names `cloth`.
    let mut best: Option<(usize, &toml::Spanned<toml::de::DeString<'_>>, &DeValue<'_>)> = None;
    for (k, v) in table.iter() {
        let start = k.span().start;
        if start <= span.start
            && matches!(v.get_ref(), DeValue::Table(_) | DeValue::Array(_))
            && best.is_none_or(|(b, _, _)| start > b)
        {
            best = Some((start, k, v.get_ref()));
        }
    }
    if let Some((_, k, v)) = best {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(k.get_ref());
        value_key_at(v, span, path);
    }
}

fn value_key_at(v: &DeValue<'_>, span: &Range<usize>, path: &mut String) {
    match v {
        DeValue::Table(t) => key_at(t, span, path),
        DeValue::Array(a) => {
            // Array of tables: the element whose start is the last one before the span.
            let mut pick = None;
            for (i, e) in a.iter().enumerate() {
                if covers(&e.span(), span) {
                    pick = Some(i);
                    break;
                }
                if e.span().start <= span.start {
                    pick = Some(i);
                }
            }
            if let Some(i) = pick {
                path.push_str(&format!("[{i}]"));
                if let Some(e) = a.get(i) {
                    value_key_at(e.get_ref(), span, path);
                }
            }
        }
        _ => {}
    }
}

/// The span of the value at `path`, or of the deepest table on the way when the key is absent.
pub(super) fn span_of(table: &DeTable<'_>, path: &[Seg]) -> Option<Range<usize>> {
    let mut cur_table = table;
    let mut cur_array: Option<&toml::de::DeArray<'_>> = None;
    let mut last: Option<Range<usize>> = None;
    for seg in path {
        let next = match (seg, cur_array) {
            (Seg::Key(k), None) => cur_table
                .iter()
                .find(|(key, _)| key.get_ref() == k)
                .map(|(key, v)| (key.span(), v)),
            (Seg::Index(i), Some(a)) => a.get(*i).map(|v| (v.span(), v)),
            _ => None,
        };
        let (key_span, v) = next?;
        // Point at the key for scalars (its line is where the value is), at the value for items.
        last = Some(if matches!(seg, Seg::Key(_)) {
            key_span
        } else {
            v.span()
        });
        match v.get_ref() {
            DeValue::Table(t) => {
                cur_table = t;
                cur_array = None;
            }
            DeValue::Array(a) => cur_array = Some(a),
            _ => cur_array = None,
        }
    }
    last
}

pub(super) fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
}
