//! `--set KEY=VALUE`: change any case key by its dotted path before deserialisation.
//!
//! The path walks tables by name and arrays of tables by index, dotted or in brackets as error
//! messages print it (`phase.0.dynamic_viscosity_pa_s` or `phase[0].dynamic_viscosity_pa_s`).
//! VALUE is read as a TOML value (`1e-3`, `true`, `[0.0, 1.0]`, `"text"`, `{ kind = "tait", gamma = 7.0 }`);
//! a bare word that is not valid TOML is taken as a string. Missing tables and keys are created
//! (so optional sections such as `health` can be set); the deserialiser then rejects any key the
//! schema does not know, with its path.

use toml::{Table, Value};

/// Most parts a KEY path may have. The deepest case key has six
/// (`open_boundary.inflow.velocity.points.0.1`); a longer path only builds nested tables that
/// every later pass (serialisation, drop) walks recursively, and tens of thousands of levels
/// overflow the stack.
pub const MAX_PATH_PARTS: usize = 16;

/// Applies one `KEY=VALUE` assignment to `table`.
pub fn apply_override(table: &mut Table, assignment: &str) -> Result<(), String> {
    let (path, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected KEY=VALUE, for example time.end_s=0.5".to_string())?;
    let path = path.trim();
    let parts = path_parts(path).ok_or_else(|| format!("`{path}` is not a dotted key path"))?;
    let parts: Vec<&str> = parts.iter().map(String::as_str).collect();
    if parts.len() > MAX_PATH_PARTS {
        return Err(format!(
            "the key path has {} parts; case keys are at most {MAX_PATH_PARTS} deep",
            parts.len()
        ));
    }
    let value = parse_value(raw.trim());
    let (last, parents) = parts.split_last().ok_or("the key is empty")?;
    let Some((first, rest)) = parents.split_first() else {
        table.insert((*last).to_string(), value);
        return Ok(());
    };
    let mut current = table
        .entry((*first).to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    for (depth, part) in rest.iter().enumerate() {
        let here = parts[..depth + 2].join(".");
        let parent = parts[..depth + 1].join(".");
        let entries = match &*current {
            Value::Array(a) => Some(a.len()),
            _ => None,
        };
        current = step(current, part).ok_or_else(|| match entries {
            Some(n) => format!(
                "no key `{here}` in the case: index {part} is past the end of `{parent}` ({n} entries, counted from 0)"
            ),
            None => format!("no key `{here}` in the case"),
        })?;
    }
    match current {
        Value::Table(t) => {
            t.insert((*last).to_string(), value);
            Ok(())
        }
        Value::Array(a) => {
            let idx: usize = last
                .parse()
                .map_err(|_| format!("`{path}`: `{last}` is not an array index"))?;
            let slot = a
                .get_mut(idx)
                .ok_or_else(|| format!("`{path}`: index {idx} is past the end of the array"))?;
            *slot = value;
            Ok(())
        }
        _ => Err(format!("`{path}`: the parent is not a table")),
    }
}

/// The parts of a key path: dotted names, each optionally followed by bracketed array indices
/// (`points[0][1]` is `points.0.1`). `None` for an empty part or a malformed bracket.
fn path_parts(path: &str) -> Option<Vec<String>> {
    let mut parts = Vec::new();
    for dotted in path.split('.').map(str::trim) {
        let (name, mut brackets) = dotted.split_at(dotted.find('[').unwrap_or(dotted.len()));
        let name = name.trim();
        if name.is_empty() || name.contains(']') {
            return None;
        }
        parts.push(name.to_string());
        while !brackets.is_empty() {
            let (index, after) = brackets.strip_prefix('[')?.split_once(']')?;
            let index = index.trim();
            if index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            parts.push(index.to_string());
            brackets = after;
        }
    }
    Some(parts)
}

fn step<'a>(value: &'a mut Value, part: &str) -> Option<&'a mut Value> {
    match value {
        Value::Table(t) => Some(
            t.entry(part.to_string())
                .or_insert_with(|| Value::Table(Table::new())),
        ),
        Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
        _ => None,
    }
}

fn parse_value(raw: &str) -> Value {
    let doc = format!("v = {raw}");
    match doc.parse::<Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_nested_and_indexed_keys() {
        let mut t: Table = "[time]\nend_s = 1.0\n[[phase]]\nname = \"w\"\n"
            .parse()
            .unwrap_or_default();
        apply_override(&mut t, "time.end_s=0.25").unwrap_or_default();
        apply_override(&mut t, "phase.0.sound_speed_m_s = 3e-3").unwrap_or_default();
        apply_override(&mut t, "name=poiseuille").unwrap_or_default();
        assert_eq!(t["time"]["end_s"].as_float(), Some(0.25));
        assert_eq!(t["phase"][0]["sound_speed_m_s"].as_float(), Some(3e-3));
        assert_eq!(t["name"].as_str(), Some("poiseuille"));
        apply_override(&mut t, "health.max_density_deviation=0.5").unwrap_or_default();
        assert_eq!(t["health"]["max_density_deviation"].as_float(), Some(0.5));
        assert!(apply_override(&mut t, "phase.3.name=x").is_err());
        assert!(apply_override(&mut t, "time.end_s").is_err());
        // The bracketed form that error messages print.
        apply_override(&mut t, "phase[0].sound_speed_m_s=4e-3").unwrap_or_default();
        assert_eq!(t["phase"][0]["sound_speed_m_s"].as_float(), Some(4e-3));
        for bad in [
            "phase[].x=1",
            "phase[a].x=1",
            "phase[0.x=1",
            "phase]0[.x=1",
            "[0].x=1",
            "phase[0]x.y=1",
        ] {
            assert!(apply_override(&mut t, bad).is_err(), "{bad}");
        }
        let deep = vec!["a"; 100_000].join(".");
        let err = apply_override(&mut t, &format!("{deep}=1")).unwrap_err();
        assert!(err.contains("100000 parts"), "{err}");
    }
}
