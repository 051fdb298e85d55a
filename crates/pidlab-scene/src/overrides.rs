//! `--set key.path=value` overrides, applied to the TOML text before it is parsed.

use crate::SceneError;

/// Applies `key.path=value` overrides to TOML text: the value is parsed as TOML (a number,
/// bool, array, quoted string) and, failing that, taken as a bare string.
pub fn apply_overrides(text: &str, sets: &[String]) -> Result<String, SceneError> {
    let err =
        |key: &str, value: &str, allowed: &str| SceneError::one("--set", key, value, allowed, None);
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| err("<file>", "", &e.to_string()))?;
    for s in sets {
        let Some((key, raw)) = s.split_once('=') else {
            return Err(err(s, "", "expected KEY=VALUE (e.g. particles.count=100)"));
        };
        let (key, raw) = (key.trim(), raw.trim());
        let value: toml_edit::Value = raw
            .parse::<toml_edit::Value>()
            .unwrap_or_else(|_| toml_edit::Value::from(raw));
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err(key, raw, "a dotted key path such as particles.count"));
        }
        let mut table = doc.as_table_mut();
        for p in &parts[..parts.len() - 1] {
            let entry = table.entry(p).or_insert(toml_edit::table());
            table = match entry.as_table_mut() {
                Some(t) => t,
                None => return Err(err(key, raw, &format!("'{p}' is not a table"))),
            };
        }
        table.insert(parts[parts.len() - 1], toml_edit::Item::Value(value));
    }
    Ok(doc.to_string())
}
