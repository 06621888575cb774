//! TOML read through serde with the key path of an error taken from the deserialiser
//! (`serde_path_to_error`), not recovered from the text: `phase[1].rest_density_kg_m3`, tables
//! by name joined with `.`, array elements by 0-based index in brackets. Case and study errors
//! alike name their keys this way: public for the study files of the command line's `sweep`,
//! which are read as cases are.

use serde::de::{DeserializeOwned, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
use serde_path_to_error::Segment;
use std::fmt;
use std::marker::PhantomData;

/// One step of a [`KeyPath`].
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Part {
    /// A key of a table.
    Key(String),
    /// An element of an array (0-based).
    Index(usize),
}

/// Where a value sits in a TOML document, from the top-level table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KeyPath(Vec<Part>);

impl KeyPath {
    /// This path followed by a table key.
    pub fn key(&self, key: impl Into<String>) -> Self {
        self.then(Part::Key(key.into()))
    }

    /// This path followed by an array index.
    pub fn index(&self, index: usize) -> Self {
        self.then(Part::Index(index))
    }

    fn then(&self, part: Part) -> Self {
        let mut parts = self.0.clone();
        parts.push(part);
        Self(parts)
    }

    /// Whether `table` holds a value at this path.
    pub(crate) fn is_set_in(&self, table: &toml::Table) -> bool {
        self.value_in(table).is_some()
    }

    /// The value of `table` at this path.
    fn value_in<'v>(&self, table: &'v toml::Table) -> Option<&'v toml::Value> {
        let Some((Part::Key(first), rest)) = self.0.split_first() else {
            return None;
        };
        let mut value = table.get(first);
        for part in rest {
            value = match (part, value) {
                (Part::Key(k), Some(toml::Value::Table(t))) => t.get(k),
                (Part::Index(i), Some(toml::Value::Array(a))) => a.get(*i),
                _ => None,
            };
        }
        value
    }

    fn from_serde(path: &serde_path_to_error::Path) -> Self {
        Self(
            path.iter()
                .map(|segment| match segment {
                    Segment::Seq { index } => Part::Index(*index),
                    // An enum variant is the key of its single-entry table; TOML keys are
                    // strings, so `Unknown` (a key of another type) does not occur.
                    Segment::Map { key } | Segment::Enum { variant: key } => Part::Key(key.clone()),
                    Segment::Unknown => Part::Key("?".into()),
                })
                .collect(),
        )
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("(top level)");
        }
        for (n, part) in self.0.iter().enumerate() {
            match part {
                Part::Key(k) => {
                    if n > 0 {
                        f.write_str(".")?;
                    }
                    write_key(f, k)?;
                }
                Part::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// A key as TOML writes it: bare when it can be (`rest_density_kg_m3`), else quoted (`""`,
/// `"a.b"`), so that every part of a path shows.
fn write_key(f: &mut fmt::Formatter<'_>, key: &str) -> fmt::Result {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        f.write_str(key)
    } else {
        write!(f, "{}", toml::Value::String(key.to_string()))
    }
}

/// A document whose values do not fit the schema: the key and what is wrong.
#[derive(Debug)]
pub struct Rejection {
    /// The key (for a missing field, the field itself).
    pub key: KeyPath,
    /// The deserialiser's message, first line.
    pub message: String,
}

/// Deserialises `T` from TOML text that parses (see [`parse_table`]) through the document
/// deserialiser, as a file's text is read (a datetime is not a string, say), naming the key of
/// any error.
pub fn from_text<T: DeserializeOwned>(text: &str) -> Result<T, Rejection> {
    let document = toml::de::Deserializer::parse(text).map_err(|e| Rejection {
        key: KeyPath::default(),
        message: first_line(e.message()),
    })?;
    from_deserializer(document).map_err(|mut e| {
        if let Ok(table) = text.parse::<toml::Table>() {
            e.message = datetime_named(e.message, e.key.value_in(&table));
        }
        e
    })
}

/// Deserialises `T` from a parsed table (a merged case, a table in an array) as from its text
/// ([`from_text`]: a datetime is not a string), naming the key of any error below `at`, the
/// table's own path.
pub fn from_table<T: DeserializeOwned>(table: &toml::Table, at: &KeyPath) -> Result<T, Rejection> {
    let text = toml::to_string(table).map_err(|e| Rejection {
        key: at.clone(),
        message: first_line(&e.to_string()),
    })?;
    from_text(&text).map_err(|mut e| {
        let mut key = at.clone();
        key.0.append(&mut e.key.0);
        e.key = key;
        e
    })
}

fn from_deserializer<'de, T, D>(deserializer: D) -> Result<T, Rejection>
where
    T: serde::Deserialize<'de>,
    D: serde::Deserializer<'de, Error = toml::de::Error>,
{
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let mut key = KeyPath::from_serde(e.path());
        let message = first_line(e.inner().message());
        // serde places a missing field at its table and names it only in the message.
        if let Some(field) = missing_field(&message) {
            key = key.key(field);
        }
        Rejection { key, message }
    })
}

/// `message` about `value`, a datetime named as one: the deserialiser hands a datetime over as
/// a table of one private key, and says "invalid type: map" where it is not wanted.
fn datetime_named(message: String, value: Option<&toml::Value>) -> String {
    match (value, message.strip_prefix("invalid type: map")) {
        (Some(toml::Value::Datetime(d)), Some(rest)) => {
            format!("invalid type: datetime `{d}`{rest}")
        }
        _ => message,
    }
}

/// An array of `T` (`#[serde(deserialize_with)]`), its elements' errors named by index as a
/// `Vec`'s are, whose message for a value that is not an array says it expected `expecting`.
pub fn array_of<'de, D, T>(deserializer: D, expecting: &'static str) -> Result<Vec<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct Array<T>(&'static str, PhantomData<T>);
    impl<'de, T: Deserialize<'de>> Visitor<'de> for Array<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(self.0)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let mut items = Vec::new();
            while let Some(item) = seq.next_element()? {
                items.push(item);
            }
            Ok(items)
        }
    }
    deserializer.deserialize_seq(Array(expecting, PhantomData))
}

/// The field of serde's "missing field `x`".
fn missing_field(message: &str) -> Option<&str> {
    message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next())
        .filter(|f| !f.is_empty())
}

/// A TOML syntax error: where in the text (the parser's own position) and what.
#[derive(Debug)]
pub struct SyntaxError {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// The parser's message, first line.
    pub message: String,
}

/// The table of TOML text, or where its syntax is wrong.
pub fn parse_table(text: &str) -> Result<toml::Table, SyntaxError> {
    text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = e.span().map_or((1, 1), |s| {
            let before = &text[..s.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            (line, column)
        });
        SyntaxError {
            line,
            column,
            message: first_line(e.message()),
        }
    })
}

fn first_line(message: &str) -> String {
    message.lines().next().unwrap_or("").trim().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        name: String,
        #[serde(default)]
        item: Vec<Item>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Item {
        size: f64,
    }

    fn key_of(text: &str) -> String {
        match from_text::<Doc>(text) {
            Ok(doc) => format!("accepted {doc:?}"),
            Err(e) => e.key.to_string(),
        }
    }

    #[test]
    fn keys_are_named_with_their_tables_and_indices() {
        let items = "[[item]]\nsize = 1.0\n[[item]]\n";
        assert_eq!(key_of("name = 1"), "name");
        assert_eq!(key_of("name = \"a\"\nbogus = 1"), "bogus");
        assert_eq!(key_of(""), "name");
        assert_eq!(
            key_of(&format!("name = \"a\"\n{items}sise = 2.0")),
            "item[1].sise"
        );
        assert_eq!(
            key_of(&format!("name = \"a\"\n{items}size = \"2\"")),
            "item[1].size"
        );
        assert_eq!(key_of(&format!("name = \"a\"\n{items}")), "item[1].size");
        // A datetime is not a string, as in the text, and is called a datetime.
        assert_eq!(key_of("name = 1979-05-27"), "name");
        let message =
            from_text::<Doc>("name = 1979-05-27").map_or_else(|e| e.message, |_| "".into());
        assert_eq!(
            message,
            "invalid type: datetime `1979-05-27`, expected a string"
        );
        // The same in a table read on its own.
        let item: toml::Table = "size = 1979-05-27".parse().unwrap_or_default();
        let message = from_table::<Item>(&item, &KeyPath::default())
            .map_or_else(|e| e.message, |_| "".into());
        assert_eq!(message, "invalid type: datetime `1979-05-27`, expected f64");
        // Keys that are not bare are quoted, so that an empty one shows.
        assert_eq!(key_of("name = \"a\"\n\"\" = 1"), "\"\"");
        assert_eq!(key_of("name = \"a\"\n\"b.c\" = 1"), "\"b.c\"");
        assert_eq!(
            key_of(&format!("name = \"a\"\n{items}\"si ze\" = 1")),
            "item[1].\"si ze\""
        );
        let at = KeyPath::default().key("item").index(3);
        let e = from_table::<Item>(&toml::Table::new(), &at);
        assert_eq!(
            e.map_err(|e| e.key.to_string()).err().as_deref(),
            Some("item[3].size")
        );
    }

    #[test]
    fn a_path_is_set_in_the_table_that_holds_it() {
        let table: toml::Table = "[[item]]\nsize = 1.0\n[[item]]\n[t]\nu = 1"
            .parse()
            .unwrap_or_default();
        let item = |i| KeyPath::default().key("item").index(i).key("size");
        assert!(item(0).is_set_in(&table));
        assert!(!item(1).is_set_in(&table));
        assert!(!item(2).is_set_in(&table));
        assert!(KeyPath::default().key("t").key("u").is_set_in(&table));
        assert!(!KeyPath::default().key("t").index(0).is_set_in(&table));
        assert!(!KeyPath::default().is_set_in(&table));
    }
}
