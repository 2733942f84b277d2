//! Path-tracking helpers for reading JSON values.

use serde_json::{Map, Value};

use crate::error::{Error, Result};

/// Parses JSON text; syntax errors name the line and column.
pub fn parse(text: &str) -> Result<Value> {
    serde_json::from_str(text).map_err(|e| {
        let what = match e.classify() {
            serde_json::error::Category::Eof => "unexpected end of input (truncated JSON?)",
            _ => "invalid JSON",
        };
        Error::format(
            "$",
            format!("{what} at line {} column {}", e.line(), e.column()),
        )
    })
}

/// The JSON type of a value, for messages.
pub(crate) fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

pub(crate) fn join(path: &str, key: &str) -> String {
    if path == "$" || path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

pub(crate) fn object<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>> {
    v.as_object()
        .ok_or_else(|| Error::format(path, format!("expected an object, got {}", kind(v))))
}

pub(crate) fn array<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>> {
    v.as_array()
        .ok_or_else(|| Error::format(path, format!("expected an array, got {}", kind(v))))
}

/// `obj[key]` as a string, `default` when absent (a present non-string,
/// `null` included, is an error).
pub(crate) fn opt_str<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    default: &'a str,
) -> Result<&'a str> {
    match obj.get(key) {
        None => Ok(default),
        Some(Value::String(s)) => Ok(s),
        Some(v) => Err(Error::format(
            key,
            format!("expected a string, got {}", kind(v)),
        )),
    }
}

pub(crate) fn field<'a>(obj: &'a Map<String, Value>, key: &str, path: &str) -> Result<&'a Value> {
    obj.get(key)
        .ok_or_else(|| Error::format(join(path, key), "missing field"))
}

/// A non-negative integer that fits in `u32`.
pub(crate) fn uint(v: &Value, path: &str) -> Result<u32> {
    match v {
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u32::try_from(u).map_err(|_| Error::range(path, format!("{u} is too large")))
            } else if n.as_i64().is_some() {
                Err(Error::range(
                    path,
                    format!("expected a non-negative integer, got {n}"),
                ))
            } else {
                match n.as_f64() {
                    Some(f) if f.fract() == 0.0 && f >= 0.0 && f <= u32::MAX as f64 => Ok(f as u32),
                    _ => Err(Error::format(path, format!("expected an integer, got {n}"))),
                }
            }
        }
        other => Err(Error::format(
            path,
            format!("expected an integer, got {}", kind(other)),
        )),
    }
}

pub(crate) fn uint_field(obj: &Map<String, Value>, key: &str, path: &str) -> Result<u32> {
    uint(field(obj, key, path)?, &join(path, key))
}

pub(crate) fn number(v: &Value, path: &str) -> Result<f64> {
    v.as_f64()
        .filter(|f| f.is_finite())
        .ok_or_else(|| Error::format(path, format!("expected a number, got {}", kind(v))))
}

/// An id written as a JSON key (`"12"`).
pub(crate) fn key_id(key: &str, path: &str) -> Result<u32> {
    // Digits only: `parse` alone would also take `+1`, which the documents'
    // schemas (`^[0-9]+$`) do not allow.
    key.bytes()
        .all(|b| b.is_ascii_digit())
        .then(|| key.parse::<u32>().ok())
        .flatten()
        .ok_or_else(|| Error::format(path, format!("expected a numeric key, got {key:?}")))
}
