//! Case files: TOML → [`CaseFile`] (schema) → [`ResolvedCase`] (every derived quantity computed
//! and checked).
//!
//! Loading reads the file, merges it over its base case when it names one (`base = "PATH"`,
//! relative to the file: the case states only what differs), applies `--set KEY=VALUE`
//! overrides to the parsed table by dotted path, and deserialises with unknown keys rejected.
//! Every failure is a [`CaseError`] that names the file, the key and what is wrong, in one
//! paragraph; the deserialiser gives the key path, array elements by index
//! (`phase[1].rest_density_kg_m3`, [`keys`]).

mod coupling;
pub mod keys;
pub mod limits;
pub mod open;
mod overrides;
#[cfg(test)]
mod reference;
mod resolve;
pub mod schema;

pub use overrides::apply_override;
pub use resolve::{resolve, ResolvedCase, ResolvedPhase, TimeStepLimits};
pub use schema::CaseFile;

use keys::{KeyPath, Rejection};
use std::path::{Path, PathBuf};

/// A case that cannot be used, with the file, the key and the reason.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file cannot be read.
    #[error("{file}: cannot read the case file: {source}")]
    Read {
        /// The case file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax error.
    #[error("{file}: TOML syntax error at line {line}, column {column}: {message}")]
    Syntax {
        /// The case file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser says.
        message: String,
    },
    /// A key is unknown, missing or has the wrong type or value.
    #[error("{file}: key `{key}`: {message}")]
    Invalid {
        /// The case file.
        file: PathBuf,
        /// Key path: tables joined by `.`, array elements by 0-based index
        /// (`phase[1].rest_density_kg_m3`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A `--set` override cannot be applied.
    #[error("{file}: --set {assignment}: {message}")]
    Override {
        /// The case file.
        file: PathBuf,
        /// The `KEY=VALUE` text.
        assignment: String,
        /// What is wrong.
        message: String,
    },
}

/// Largest case file [bytes]. Cases are a few kilobytes; the cap stops a device, a pipe or a
/// huge file named by mistake (`pipesph check /dev/zero`) before it fills the memory.
pub const MAX_CASE_BYTES: u64 = 64 * 1024 * 1024;

/// The text of a case file (a regular file of at most [`MAX_CASE_BYTES`]).
fn read_case_text(path: &Path) -> Result<String, CaseError> {
    let read_error = |source| CaseError::Read {
        file: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(read_error)?;
    if !meta.is_file() {
        return Err(read_error(std::io::Error::other("not a regular file")));
    }
    if meta.len() > MAX_CASE_BYTES {
        return Err(read_error(std::io::Error::other(format!(
            "{} bytes; a case file may have at most {MAX_CASE_BYTES}",
            meta.len()
        ))));
    }
    let mut text = String::new();
    let file = std::fs::File::open(path).map_err(read_error)?;
    std::io::Read::read_to_string(&mut std::io::Read::take(file, MAX_CASE_BYTES), &mut text)
        .map_err(read_error)?;
    Ok(text)
}

/// Reads, merges over its base, overrides and deserialises a case file (a regular file of at
/// most [`MAX_CASE_BYTES`]).
pub fn load(path: &Path, overrides: &[String]) -> Result<CaseFile, CaseError> {
    parse(&read_case_text(path)?, path, overrides)
}

/// The key that names a case's base case.
pub const BASE_KEY: &str = "base";

/// Longest chain of base cases (a case, its base, the base's base, ...).
pub const MAX_BASE_DEPTH: usize = 8;

/// The TOML table of case text, merged over its chain of base cases. `chain` receives each
/// file of the chain with its own table, this case first (a cycle is refused, and an error
/// names the file that sets the key).
fn merged_table(
    text: &str,
    path: &Path,
    chain: &mut Vec<(PathBuf, toml::Table)>,
) -> Result<toml::Table, CaseError> {
    let mut table = syntax_checked(text, path)?;
    let base = table.remove(BASE_KEY);
    chain.push((path.to_path_buf(), table.clone()));
    let Some(base) = base else {
        return Ok(table);
    };
    let invalid = |message: String| CaseError::Invalid {
        file: path.to_path_buf(),
        key: BASE_KEY.into(),
        message,
    };
    let toml::Value::String(base) = base else {
        return Err(invalid(format!(
            "must be the path of the base case file (a string), not {}",
            base.type_str()
        )));
    };
    let base_path = path.parent().unwrap_or(Path::new("")).join(&base);
    if chain.len() > MAX_BASE_DEPTH {
        return Err(invalid(format!(
            "more than {MAX_BASE_DEPTH} base cases in a chain"
        )));
    }
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if chain.iter().any(|(c, _)| same(c, &base_path)) {
        return Err(invalid(format!(
            "`{base}` includes this case again (a cycle of base cases)"
        )));
    }
    let base_text = read_case_text(&base_path).map_err(|e| match e {
        CaseError::Read { file, source } => invalid(format!(
            "cannot read the base case {}: {source}",
            file.display()
        )),
        other => other,
    })?;
    // An error in the chain is reported at this case's `base` key: the file the user gave.
    let mut merged = merged_table(&base_text, &base_path, chain)
        .map_err(|e| invalid(format!("in the base case: {e}")))?;
    merge_into(&mut merged, table);
    Ok(merged)
}

/// Merges `over` into `base`: tables key by key, recursively; any other value (numbers,
/// strings, arrays, arrays of tables such as `[[phase]]`) replaces the base's whole.
fn merge_into(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_into(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

fn syntax_checked(text: &str, path: &Path) -> Result<toml::Table, CaseError> {
    keys::parse_table(text).map_err(|e| CaseError::Syntax {
        file: path.to_path_buf(),
        line: e.line,
        column: e.column,
        message: e.message,
    })
}

/// Whether `recorded` (the resolved case text a run wrote, e.g. into its checkpoints) describes
/// `case`. Both are read with today's schema and compared as resolved cases, so the text of an
/// earlier pipesph, which lacks the keys added since, matches when those keys hold their
/// defaults (a new key's default keeps the behaviour it had before the key existed). Every key
/// the recorded text has must hold the same value; a key today's schema no longer knows makes
/// the cases differ.
pub fn same_case(recorded: &str, case: &ResolvedCase, source: &Path) -> bool {
    let as_recorded = parse(recorded, source, &[]).and_then(|file| resolve(file, source));
    match (as_recorded, toml::to_string(&case.file)) {
        (Ok(recorded), Ok(current)) => toml::to_string(&recorded.file).is_ok_and(|r| r == current),
        _ => false,
    }
}

/// Parses case text (`path` locates its base case, if it names one, and is used in messages),
/// applying `--set` style overrides.
///
/// ```
/// use std::path::Path;
/// let text = std::fs::read_to_string("cases/poiseuille_2d.toml").unwrap();
/// let file = pipesph::case::parse(&text, Path::new("p.toml"), &["time.end_s=0.5".into()]).unwrap();
/// assert_eq!(file.time.end_s, 0.5);
/// let case = pipesph::case::resolve(file, Path::new("p.toml")).unwrap();
/// assert!(case.phases[0].mach <= 0.1);
///
/// let err = pipesph::case::parse(&text, Path::new("p.toml"), &["physics.foo=1".into()]).unwrap_err();
/// assert!(err.to_string().contains("physics.foo"));
/// ```
pub fn parse(text: &str, path: &Path, overrides: &[String]) -> Result<CaseFile, CaseError> {
    let mut chain = Vec::new();
    let mut table = merged_table(text, path, &mut chain)?;
    for assignment in overrides {
        apply_override(&mut table, assignment).map_err(|message| CaseError::Override {
            file: path.to_path_buf(),
            assignment: assignment.clone(),
            message,
        })?;
    }
    keys::from_table::<CaseFile>(&table, &KeyPath::default()).map_err(
        |Rejection { key, message }| {
            // A key that this case inherits: say which base case sets it (the first of the chain
            // to set it is the one whose value the merge kept).
            let message = match chain.iter().find(|(_, t)| key.is_set_in(t)) {
                Some((base, _)) if base != path => {
                    format!(
                        "{message} (the key is set in the base case {})",
                        base.display()
                    )
                }
                _ => message,
            };
            CaseError::Invalid {
                file: path.to_path_buf(),
                key: key.to_string(),
                message,
            }
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder with the given files (name, text).
    fn folder(tag: &str, files: &[(&str, &str)]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pipesph-case-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub")).unwrap_or_default();
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap_or_default();
        }
        dir
    }

    #[test]
    fn a_case_with_a_base_is_the_base_with_its_own_keys_on_top() {
        let base = std::fs::read_to_string("cases/poiseuille_2d.toml").unwrap_or_default();
        let dir = folder(
            "base",
            &[
                ("base.toml", &base),
                (
                    "sub/case.toml",
                    "base = \"../base.toml\"\nname = \"derived\"\n[time]\nend_s = 0.25\n",
                ),
            ],
        );
        let derived = load(&dir.join("sub/case.toml"), &[]);
        let plain = parse(&base, Path::new("base.toml"), &[]);
        let (Ok(derived), Ok(mut plain)) = (derived, plain) else {
            panic!("the cases do not load");
        };
        assert_eq!(derived.name, "derived");
        assert_eq!(derived.time.end_s, 0.25);
        // Every other key is the base's, [time]'s other keys included.
        plain.name = "derived".into();
        plain.time.end_s = 0.25;
        assert_eq!(toml::to_string(&derived).ok(), toml::to_string(&plain).ok());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_bad_base_is_named_with_its_file_and_key() {
        let base = std::fs::read_to_string("cases/poiseuille_2d.toml").unwrap_or_default();
        let bad_base = base.replace("[physics]", "[physics]\nretired_key = 1");
        let two_layer =
            std::fs::read_to_string("cases/hydrostatic_two_layer.toml").unwrap_or_default();
        let bad_phase = two_layer.replace(
            "dynamic_viscosity_pa_s = 1.0e-5",
            "dynamic_viscosity_pa_s = 1.0e-5\nsound_speed = 3.0",
        );
        let dir = folder(
            "badbase",
            &[
                ("loop_a.toml", "base = \"loop_b.toml\"\n"),
                ("loop_b.toml", "base = \"loop_a.toml\"\n"),
                ("number.toml", "base = 3\n"),
                ("missing.toml", "base = \"nowhere.toml\"\n"),
                ("bad_base.toml", &bad_base),
                ("on_bad.toml", "base = \"bad_base.toml\"\nname = \"x\"\n"),
                ("phases.toml", &bad_phase),
                (
                    "on_bad_phase.toml",
                    "base = \"phases.toml\"\nname = \"x\"\n",
                ),
            ],
        );
        let message = |name: &str| match load(&dir.join(name), &[]) {
            Ok(_) => panic!("{name} loads"),
            Err(e) => e.to_string(),
        };
        let cycle = message("loop_a.toml");
        assert!(
            cycle.contains("key `base`") && cycle.contains("cycle"),
            "{cycle}"
        );
        let number = message("number.toml");
        assert!(
            number.contains("number.toml: key `base`: must be the path"),
            "{number}"
        );
        let missing = message("missing.toml");
        assert!(
            missing.contains("missing.toml: key `base`: cannot read the base case")
                && missing.contains("nowhere.toml"),
            "{missing}"
        );
        // The unknown key sits in the base: the message names the case and the base file.
        let on_bad = message("on_bad.toml");
        assert!(
            on_bad.contains("on_bad.toml: key `physics.retired_key`")
                && on_bad.contains("set in the base case")
                && on_bad.contains("bad_base.toml"),
            "{on_bad}"
        );
        // So is a key in an element of an array of tables of the base, by its index.
        let on_bad_phase = message("on_bad_phase.toml");
        assert!(
            on_bad_phase.contains("on_bad_phase.toml: key `phase[1].sound_speed`: unknown field")
                && on_bad_phase.contains("set in the base case")
                && on_bad_phase.contains("phases.toml"),
            "{on_bad_phase}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_recorded_case_without_the_keys_added_since_is_the_same_case() {
        let source = Path::new("cases/poiseuille_2d.toml");
        let Ok(case) = load(source, &[]).and_then(|file| resolve(file, source)) else {
            panic!("cases/poiseuille_2d.toml does not load");
        };
        // The body of `case.toml` as a run records it (its comment header does not count).
        let recorded = toml::to_string(&case.file).unwrap_or_default();
        assert!(same_case(&recorded, &case, source));
        // An earlier pipesph wrote no `open_boundary.inflow.acoustics` (added 2026-12-19):
        // a case without an open boundary has no such table, so drop a defaulted key that
        // every case has instead.
        let dropped = "tensile_instability_control = false\n";
        assert_eq!(recorded.matches(dropped).count(), 1, "{recorded}");
        assert!(same_case(&recorded.replace(dropped, ""), &case, source));
        // A recorded value that differs, and a key today's schema does not know.
        let changed = recorded.replace(dropped, "tensile_instability_control = true\n");
        assert!(!same_case(&changed, &case, source));
        let unknown = recorded.replace(dropped, "retired_key = 1\n");
        assert!(!same_case(&unknown, &case, source));
    }

    /// The key of the error in `text` with one of its lines replaced.
    fn key_with(text: &str, line: &str, by: &str) -> String {
        assert_eq!(
            text.matches(line).count(),
            1,
            "`{line}` is not one line of the case"
        );
        match parse(&text.replace(line, by), Path::new("p.toml"), &[]) {
            Err(CaseError::Invalid { key, .. }) => key,
            other => format!("{other:?}"),
        }
    }

    #[test]
    fn keys_in_arrays_of_tables_are_named_with_their_index() {
        let text = std::fs::read_to_string("cases/hydrostatic_two_layer.toml").unwrap_or_default();
        let light = "rest_density_kg_m3 = 1.0\n";
        assert_eq!(
            key_with(&text, light, "rest_density_kg_m3 = \"1.0\"\n"),
            "phase[1].rest_density_kg_m3"
        );
        assert_eq!(
            key_with(&text, light, "rest_density = 1.0\n"),
            "phase[1].rest_density"
        );
        // A missing field is named in its element.
        assert_eq!(key_with(&text, light, ""), "phase[1].rest_density_kg_m3");
        assert_eq!(
            key_with(&text, "face = \"y+\"", "face = \"w+\""),
            "wall[3].face"
        );
        assert_eq!(
            key_with(&text, "phase = \"light\"", "phase = 2"),
            "fill[1].phase"
        );
        // The same through an override.
        let err = parse(&text, Path::new("p.toml"), &["wall.2.layers=-1".into()]);
        assert!(
            matches!(&err, Err(CaseError::Invalid { key, .. }) if key == "wall[2].layers"),
            "{err:?}"
        );
    }

    #[test]
    fn missing_fields_are_named_with_their_table() {
        let text = std::fs::read_to_string("cases/poiseuille_2d.toml").unwrap_or_default();
        let without = |key: &str| {
            let mut t: toml::Table = text.parse().unwrap_or_default();
            match key.split_once('.') {
                Some((table, field)) => {
                    if let Some(toml::Value::Table(inner)) = t.get_mut(table) {
                        inner.remove(field);
                    }
                }
                None => {
                    t.remove(key);
                }
            }
            let text = toml::to_string(&t).unwrap_or_default();
            match parse(&text, Path::new("p.toml"), &[]) {
                Err(CaseError::Invalid { key, .. }) => key,
                other => format!("{other:?}"),
            }
        };
        assert_eq!(without("name"), "name");
        assert_eq!(without("domain.lower_m"), "domain.lower_m");
        assert_eq!(without("time.end_s"), "time.end_s");
    }
}
