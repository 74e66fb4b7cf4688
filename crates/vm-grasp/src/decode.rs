//! Decoding a profile's TOML into the structs it configures, every failure pinned to the one
//! key that causes it (`parameters.grip.ramp_s`), so that an error names the item.

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::rules::{join_key, Bad};

/// The error of a TOML syntax error, keyed by the line's `table.key` where it can be told.
pub(crate) fn syntax_error(text: &str, e: &toml::de::Error) -> Bad {
    let message = e.message().trim().to_string();
    let Some(span) = e.span() else {
        return ("(toml)".into(), message);
    };
    let line_no = text[..span.start.min(text.len())].matches('\n').count();
    let lines: Vec<&str> = text.lines().collect();
    let mut table = String::new();
    for l in lines.iter().take(line_no + 1).rev() {
        let t = l.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            break;
        }
    }
    let line = lines.get(line_no).copied().unwrap_or("").trim();
    let key = if line.starts_with('[') {
        line.trim_matches(|c| c == '[' || c == ']').trim().to_string()
    } else {
        match line.split_once('=') {
            Some((k, _)) if !k.trim().is_empty() => {
                let k = k.trim().trim_matches('"');
                if table.is_empty() {
                    k.to_string()
                } else {
                    format!("{table}.{k}")
                }
            }
            _ if !table.is_empty() => table,
            _ => "(toml)".into(),
        }
    };
    (key, format!("{message} (line {})", line_no + 1))
}

/// Every float of the document must be finite (TOML has `inf` and `nan`).
pub(crate) fn check_finite(table: &toml::Table, prefix: &str) -> std::result::Result<(), Bad> {
    fn value(v: &toml::Value, key: &str) -> std::result::Result<(), Bad> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Err((key.to_string(), format!("must be finite, got {f}"))),
            toml::Value::Array(a) => a.iter().enumerate().try_for_each(|(i, x)| value(x, &format!("{key}[{i}]"))),
            toml::Value::Table(t) => check_finite(t, key),
            _ => Ok(()),
        }
    }
    table.iter().try_for_each(|(k, v)| value(v, &join_key(prefix, k)))
}

/// Paths of the user's leaves: values that are not tables, or tables where the defaults have
/// none (unknown sub-tables, tables in place of scalars).
fn leaves(user: &toml::Table, defaults: Option<&toml::Table>, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    for (k, v) in user {
        path.push(k.clone());
        let default_table = defaults.and_then(|d| d.get(k)).and_then(|d| d.as_table());
        match (v.as_table(), default_table) {
            (Some(t), Some(d)) => leaves(t, Some(d), path, out),
            _ => out.push(path.clone()),
        }
        path.pop();
    }
}

fn set_path(table: &mut toml::Table, path: &[String], value: toml::Value) {
    if path.len() == 1 {
        table.insert(path[0].clone(), value);
        return;
    }
    let entry = table
        .entry(path[0].clone())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !entry.is_table() {
        *entry = toml::Value::Table(toml::Table::new());
    }
    set_path(entry.as_table_mut().expect("table"), &path[1..], value);
}

fn get_path<'a>(table: &'a toml::Table, path: &[String]) -> &'a toml::Value {
    let v = &table[&path[0]];
    if path.len() == 1 {
        v
    } else {
        get_path(v.as_table().expect("leaves walk tables"), &path[1..])
    }
}

/// Decodes a section into `T` (deny_unknown_fields, default). Any failure is pinned to the one
/// key that causes it: each of the user's leaves is tried alone on top of the defaults.
pub(crate) fn decode_section<T: DeserializeOwned + Serialize>(
    section: &str,
    user: Option<&toml::Value>,
    defaults: T,
) -> std::result::Result<T, Bad> {
    let Some(user) = user else { return Ok(defaults) };
    let Some(user_table) = user.as_table() else {
        return Err((section.to_string(), format!("must be a table, got a {}", user.type_str())));
    };
    let default_table = toml::Table::try_from(&defaults).expect("defaults serialise to TOML");
    let mut paths = Vec::new();
    leaves(user_table, Some(&default_table), &mut Vec::new(), &mut paths);
    for path in &paths {
        let mut candidate = default_table.clone();
        set_path(&mut candidate, path, get_path(user_table, path).clone());
        if let Err(e) = toml::Value::Table(candidate).try_into::<T>() {
            let key = format!("{section}.{}", path.join("."));
            let mut message = e.message().trim().to_string();
            // serde: "unknown field `x`, expected one of `a`, `b`".
            if let Some(rest) = message.strip_prefix("unknown field") {
                let expected = rest.split_once(", ").map(|(_, e)| e).unwrap_or("");
                message = format!("unknown key; {expected}").trim_end_matches("; ").to_string();
            }
            return Err((key, message));
        }
    }
    user.clone()
        .try_into::<T>()
        .map_err(|e| (section.to_string(), e.message().trim().to_string()))
}
