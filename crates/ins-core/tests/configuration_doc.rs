//! `docs/configuration.md` against `Config`: every key of the default
//! configuration (`ins-cli config --default`, i.e. `Config::default().to_toml()`)
//! has a row in the key table, with the default that `Config` really has, and
//! every row names a key that exists.
//!
//! A row is `| `dotted.key` | `default` | meaning |`; the default is a TOML
//! value (`0.01`, `1e6`, `"eskf"`, `true`), a bare word for a string (`eskf`),
//! a fraction `a/b`, or `none` for an optional key that the default leaves
//! out.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

fn leaves(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, toml::Value>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                leaves(&key, v, out);
            }
        }
        _ => {
            out.insert(prefix.to_string(), v.clone());
        }
    }
}

/// The documented default as a TOML value (`None` for `none`).
fn parse_default(cell: &str) -> Option<toml::Value> {
    let s = cell.trim().trim_matches('`');
    if s == "none" {
        return None;
    }
    if let Some((a, b)) = s.split_once('/')
        && let (Ok(a), Ok(b)) = (a.trim().parse::<f64>(), b.trim().parse::<f64>())
    {
        return Some(toml::Value::Float(a / b));
    }
    let parsed: Result<toml::Table, _> = format!("x = {s}").parse();
    Some(match parsed {
        Ok(mut t) => t.remove("x").unwrap(),
        Err(_) => toml::Value::String(s.to_string()),
    })
}

fn same(doc: &toml::Value, real: &toml::Value) -> bool {
    let num = |v: &toml::Value| match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    };
    match (num(doc), num(real)) {
        (Some(a), Some(b)) => (a - b).abs() <= 1e-6 * b.abs().max(1e-12),
        _ => doc == real,
    }
}

#[test]
fn every_key_is_documented_with_its_real_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/configuration.md");
    let text = std::fs::read_to_string(path).unwrap();
    let mut documented: BTreeMap<String, Option<toml::Value>> = BTreeMap::new();
    let mut problems = Vec::new();
    for line in text.lines() {
        let Some(rest) = line.strip_prefix("| `") else { continue };
        let cells: Vec<&str> = rest.splitn(3, " | ").collect();
        let [key, default, _] = cells[..] else { continue };
        let key = key.trim_end_matches('`');
        if documented.insert(key.to_string(), parse_default(default)).is_some() {
            problems.push(format!("`{key}` is documented twice"));
        }
    }
    let real: toml::Table = ins_core::Config::default().to_toml().parse().unwrap();
    let mut keys = BTreeMap::new();
    leaves("", &toml::Value::Table(real), &mut keys);
    // issue 18: at most 60 keys (the rest are fixed values, FIXED_KEYS)
    assert!((50..=60).contains(&keys.len()), "the default configuration has {} keys", keys.len());
    for (k, v) in &keys {
        match documented.get(k) {
            None => problems.push(format!("`{k}` (default {v}) is not documented")),
            Some(None) => problems.push(format!("`{k}` is documented as `none` but defaults to {v}")),
            Some(Some(d)) if !same(d, v) => problems.push(format!("`{k}`: documented {d}, real default {v}")),
            Some(Some(_)) => {}
        }
    }
    for (k, d) in &documented {
        if !keys.contains_key(k) && d.is_some() {
            problems
                .push(format!("`{k}` is documented with a default but is not a key of the configuration"));
        }
    }
    // optional keys documented as `none` must parse as configuration keys
    for (k, d) in &documented {
        if d.is_none() {
            let (table, field) = k.rsplit_once('.').unwrap_or(("", k));
            let probe =
                if table.is_empty() { format!("{field} = 0\n") } else { format!("[{table}]\n{field} = 0\n") };
            if let Err(e) = ins_core::Config::from_toml(&probe)
                && e.to_string().contains("unknown field")
            {
                problems.push(format!("`{k}` is documented but is not a key of the configuration: {e}"));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "docs/configuration.md against Config::default():\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn every_fixed_value_is_documented_with_its_value() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/configuration.md");
    let text = std::fs::read_to_string(path).unwrap();
    let section = text.split("## Fixed values").nth(1).expect("a Fixed values section");
    let section = section.split("\n## ").next().unwrap_or(section);
    let mut problems = Vec::new();
    for (key, value) in ins_core::config::FIXED_KEYS {
        let Some(row) = section.lines().find(|l| l.contains(&format!("| `{key}` |"))) else {
            problems.push(format!("`{key}` has no row"));
            continue;
        };
        let doc = row.trim_start_matches("| ").split(" | ").next().unwrap_or("").trim_matches('`');
        let same = match (doc.parse::<f64>(), value.parse::<f64>()) {
            (Ok(a), Ok(b)) => (a - b).abs() <= 1e-9 * b.abs().max(1e-12),
            _ => doc == *value || doc.trim_matches('"') == *value,
        };
        if !same && !value.contains(' ') {
            problems.push(format!("`{key}`: documented {doc}, fixed at {value}"));
        }
    }
    assert!(problems.is_empty(), "docs/configuration.md, Fixed values:\n  {}", problems.join("\n  "));
}
