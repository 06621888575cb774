//! `docs/case-reference.md`, the reference of every case key, generated from the text of
//! `src/case/schema.rs`: its `pub struct`s and `pub enum`s with their `///` doc comments and
//! `#[serde(...)]` attributes, walked from `CaseFile` (the top-level table) through the field
//! types, one section per table.
//!
//! The test `case_reference_is_current` fails while the committed file differs from what the
//! schema says; `PIPESPH_BLESS=1 cargo test --lib case_reference_is_current` rewrites it.
//!
//! The parser knows the schema's own style (rustfmt'd, one item, field or variant per line,
//! attributes that may wrap) and nothing more. On anything it does not understand it panics
//! with the line, so a new construct fails the test instead of silently dropping out of the
//! reference.

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use super::{BASE_KEY, MAX_BASE_DEPTH};

/// The schema's source text.
const SCHEMA: &str = include_str!("schema.rs");

/// The generated file, relative to the crate root.
const REFERENCE: &str = "docs/case-reference.md";

/// The command that regenerates [`REFERENCE`].
const BLESS: &str = "PIPESPH_BLESS=1 cargo test --lib case_reference_is_current";

/// The entries of an item's `#[serde(...)]` attributes: `default`, `rename = "x"`, ...
#[derive(Clone, Debug, Default)]
struct Serde(Vec<(String, Option<String>)>);

impl Serde {
    /// The entries of the `#[serde(...)]` attributes among `attrs`.
    fn of(attrs: &[String]) -> Serde {
        let mut entries = Vec::new();
        for attr in attrs {
            let Some(inner) = attr
                .strip_prefix("#[serde(")
                .and_then(|a| a.strip_suffix(")]"))
            else {
                continue;
            };
            for entry in split_top(inner, ',') {
                let (key, value) = match entry.split_once('=') {
                    Some((k, v)) => (k.trim(), Some(v.trim().trim_matches('"').to_string())),
                    None => (entry.trim(), None),
                };
                if !key.is_empty() {
                    entries.push((key.to_string(), value));
                }
            }
        }
        Serde(entries)
    }

    /// `Some(None)` for a bare `key`, `Some(Some(v))` for `key = "v"`.
    fn entry(&self, key: &str) -> Option<Option<&str>> {
        self.0
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_deref())
    }

    fn has(&self, key: &str) -> bool {
        self.entry(key).is_some()
    }

    fn value(&self, key: &str) -> Option<&str> {
        self.entry(key).flatten()
    }
}

/// A Rust type as a case key sees it.
#[derive(Clone, Debug, PartialEq)]
enum Ty {
    /// `"float"`, `"integer"`, `"boolean"` or `"string"`.
    Scalar(&'static str),
    /// A struct or enum of the schema.
    Named(String),
    Option(Box<Ty>),
    Vec(Box<Ty>),
    /// `[T; N]`.
    Array(Box<Ty>, usize),
    /// A map with string keys.
    Map(Box<Ty>),
}

/// A struct field or a field of a struct variant.
#[derive(Debug)]
struct Field {
    name: String,
    ty: Ty,
    doc: Vec<String>,
    serde: Serde,
}

#[derive(Debug)]
enum Shape {
    Unit,
    Struct(Vec<Field>),
    Tuple(Vec<Ty>),
}

#[derive(Debug)]
struct Variant {
    name: String,
    doc: Vec<String>,
    serde: Serde,
    /// Marked `#[default]`.
    is_default: bool,
    shape: Shape,
}

#[derive(Debug)]
enum Body {
    Struct(Vec<Field>),
    Enum(Vec<Variant>),
}

/// A `pub struct` or `pub enum`.
#[derive(Debug)]
struct Item {
    name: String,
    doc: Vec<String>,
    serde: Serde,
    body: Body,
}

/// How an item appears in a case file.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Form {
    /// A struct: a table of its fields.
    Table,
    /// An enum with `tag = "..."`: a table whose tag key selects the variant.
    Tagged,
    /// An `untagged` enum: any one of its variants' forms.
    Untagged,
    /// An enum of unit variants: one of their names, as a string.
    Strings,
}

/// The parsed schema.
#[derive(Debug)]
struct Schema {
    items: Vec<Item>,
    /// Body of each free function whose body is one line (the `default = "..."` functions).
    fns: HashMap<String, String>,
}

/// Splits at `sep` outside quotes, brackets, parentheses and angle brackets.
fn split_top(text: &str, sep: char) -> Vec<&str> {
    let (mut parts, mut depth, mut quoted, mut start) = (Vec::new(), 0i32, false, 0);
    for (i, c) in text.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '(' | '[' | '<' | '{' if !quoted => depth += 1,
            ')' | ']' | '>' | '}' if !quoted => depth -= 1,
            c if c == sep && !quoted && depth == 0 => {
                parts.push(text[start..i].trim());
                start = i + c.len_utf8();
            }
            _ => {}
        }
    }
    let last = text[start..].trim();
    if !last.is_empty() {
        parts.push(last);
    }
    parts
}

/// Net count of `open` minus `close` in a line of code, outside strings, char literals and
/// `//` comments.
fn delta(line: &str, open: char, close: char) -> i32 {
    let mut depth = 0;
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => quoted = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => quoted = true,
            '/' if chars.peek() == Some(&'/') => break,
            // A char literal such as '{' (a lifetime has no closing quote two chars on).
            '\'' if chars.clone().nth(1) == Some('\'') => {
                chars.next();
                chars.next();
            }
            c if c == open => depth += 1,
            c if c == close => depth -= 1,
            _ => {}
        }
    }
    depth
}

/// The text of a `///` line, without the marker and its one space.
fn doc_line(line: &str) -> Option<String> {
    let text = line.strip_prefix("///")?;
    if text.starts_with('/') {
        return None; // `////` is a plain comment.
    }
    Some(
        text.strip_prefix(' ')
            .unwrap_or(text)
            .trim_end()
            .to_string(),
    )
}

/// The identifier at the start of `text`.
fn ident(text: &str) -> &str {
    let end = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(text.len());
    &text[..end]
}

/// Line-by-line reader of the schema.
struct Reader<'a> {
    lines: Vec<&'a str>,
    /// Index of the next line.
    at: usize,
}

impl<'a> Reader<'a> {
    /// The next line, trimmed, or `None` at the end.
    fn next(&mut self) -> Option<&'a str> {
        let line = self.lines.get(self.at)?.trim();
        self.at += 1;
        Some(line)
    }

    /// The 1-based number of the line last read, for messages.
    fn line_no(&self) -> usize {
        self.at
    }

    /// An attribute starting with `first`, with the lines it wraps onto.
    fn attribute(&mut self, first: &str) -> String {
        let mut text = first.to_string();
        let mut depth = delta(first, '[', ']');
        while depth > 0 {
            let Some(line) = self.next() else {
                panic!("schema.rs: attribute `{first}` is not closed");
            };
            depth += delta(line, '[', ']');
            text.push(' ');
            text.push_str(line);
        }
        text
    }

    /// Fields up to the `}` closing their struct or variant.
    fn fields(&mut self) -> Vec<Field> {
        let (mut fields, mut doc, mut attrs) = (Vec::new(), Vec::new(), Vec::new());
        while let Some(line) = self.next() {
            if line.starts_with('}') {
                return fields;
            }
            if let Some(d) = doc_line(line) {
                doc.push(d);
            } else if line.starts_with("#[") {
                attrs.push(self.attribute(line));
            } else if line.is_empty() || line.starts_with("//") {
                continue;
            } else {
                let mut text = line.to_string();
                while !text.ends_with(',') {
                    match self.lines.get(self.at).map(|l| l.trim()) {
                        Some(next) if !next.starts_with('}') => {
                            text.push(' ');
                            text.push_str(next);
                            self.at += 1;
                        }
                        _ => break,
                    }
                }
                let text = text.trim_end_matches(',');
                let text = text
                    .strip_prefix("pub(crate) ")
                    .or_else(|| text.strip_prefix("pub "))
                    .unwrap_or(text);
                let Some((name, ty)) = text.split_once(':') else {
                    panic!("schema.rs:{}: `{line}` is not a field", self.line_no());
                };
                let name = name.trim().trim_start_matches("r#");
                assert!(
                    !name.is_empty() && ident(name) == name,
                    "schema.rs:{}: `{line}` is not a field",
                    self.line_no()
                );
                fields.push(Field {
                    name: name.to_string(),
                    ty: parse_ty(ty, self.line_no()),
                    doc: std::mem::take(&mut doc),
                    serde: Serde::of(&std::mem::take(&mut attrs)),
                });
            }
        }
        panic!("schema.rs: a struct body is not closed");
    }

    /// Variants up to the `}` closing their enum.
    fn variants(&mut self) -> Vec<Variant> {
        let (mut variants, mut doc, mut attrs) = (Vec::new(), Vec::new(), Vec::<String>::new());
        while let Some(line) = self.next() {
            if line.starts_with('}') {
                return variants;
            }
            if let Some(d) = doc_line(line) {
                doc.push(d);
                continue;
            }
            if line.starts_with("#[") {
                attrs.push(self.attribute(line));
                continue;
            }
            if line.is_empty() || line.starts_with("//") {
                continue;
            }
            let name = ident(line);
            let rest = line[name.len()..].trim();
            let shape = if rest == "{" {
                Shape::Struct(self.fields())
            } else if let Some(inner) = rest
                .strip_prefix('(')
                .and_then(|r| r.trim_end_matches(',').strip_suffix(')'))
            {
                let types = split_top(inner, ',');
                Shape::Tuple(types.iter().map(|t| parse_ty(t, self.line_no())).collect())
            } else if rest.is_empty() || rest == "," || rest.starts_with('=') {
                Shape::Unit
            } else {
                panic!("schema.rs:{}: `{line}` is not a variant", self.line_no());
            };
            assert!(
                !name.is_empty(),
                "schema.rs:{}: `{line}` is not a variant",
                self.line_no()
            );
            variants.push(Variant {
                name: name.to_string(),
                doc: std::mem::take(&mut doc),
                serde: Serde::of(&attrs),
                is_default: attrs.iter().any(|a| a == "#[default]"),
                shape,
            });
            attrs.clear();
        }
        panic!("schema.rs: an enum body is not closed");
    }
}

/// Parses a Rust type.
fn parse_ty(text: &str, line: usize) -> Ty {
    let text = text.trim();
    if let Some(inner) = text.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let parsed = inner
            .rsplit_once(';')
            .and_then(|(elem, n)| Some((elem, n.trim().parse().ok()?)));
        let Some((elem, n)) = parsed else {
            panic!("schema.rs:{line}: cannot read the array type `{text}`");
        };
        return Ty::Array(Box::new(parse_ty(elem, line)), n);
    }
    let (head, args) = match text.find('<') {
        Some(p) => {
            let Some(args) = text[p + 1..].strip_suffix('>') else {
                panic!("schema.rs:{line}: cannot read the type `{text}`");
            };
            (&text[..p], split_top(args, ','))
        }
        None => (text, Vec::new()),
    };
    let head = head.rsplit("::").next().unwrap_or(head).trim();
    let arg = |k: usize| match args.get(k) {
        Some(a) => Box::new(parse_ty(a, line)),
        None => panic!("schema.rs:{line}: `{text}` lacks a type argument"),
    };
    match head {
        "Option" => Ty::Option(arg(0)),
        "Vec" | "VecDeque" | "BTreeSet" | "HashSet" => Ty::Vec(arg(0)),
        "Box" | "Rc" | "Arc" => *arg(0),
        "HashMap" | "BTreeMap" => Ty::Map(arg(1)),
        "f32" | "f64" => Ty::Scalar("float"),
        "u8" | "u16" | "u32" | "u64" | "u128" | "usize" | "i8" | "i16" | "i32" | "i64" | "i128"
        | "isize" => Ty::Scalar("integer"),
        "bool" => Ty::Scalar("boolean"),
        "String" | "PathBuf" | "char" => Ty::Scalar("string"),
        _ if args.is_empty() && !head.is_empty() && ident(head) == head => {
            Ty::Named(head.to_string())
        }
        _ => panic!("schema.rs:{line}: the type `{text}` is not supported"),
    }
}

impl Schema {
    /// Parses the text of `schema.rs`.
    fn parse(text: &str) -> Schema {
        let mut reader = Reader {
            lines: text.lines().collect(),
            at: 0,
        };
        let (mut items, mut fns) = (Vec::new(), HashMap::new());
        let (mut doc, mut attrs) = (Vec::new(), Vec::new());
        while let Some(line) = reader.next() {
            if let Some(d) = doc_line(line) {
                doc.push(d);
                continue;
            }
            if line.starts_with("#[") {
                attrs.push(reader.attribute(line));
                continue;
            }
            if line.is_empty() || line.starts_with("//") {
                continue;
            }
            let doc = std::mem::take(&mut doc);
            let attrs = std::mem::take(&mut attrs);
            let at = reader.line_no();
            let (kind, rest) = if let Some(rest) = line.strip_prefix("pub struct ") {
                ("struct", rest)
            } else if let Some(rest) = line.strip_prefix("pub enum ") {
                ("enum", rest)
            } else {
                // Any other item: skip its block, keeping one-line function bodies.
                let start = reader.at;
                let mut depth = delta(line, '{', '}');
                while depth > 0 {
                    let Some(next) = reader.next() else {
                        panic!("schema.rs:{at}: the block is not closed");
                    };
                    depth += delta(next, '{', '}');
                }
                let name = line
                    .strip_prefix("pub fn ")
                    .or_else(|| line.strip_prefix("fn "))
                    .map(ident);
                if let (Some(name), true) = (name, reader.at == start + 2) {
                    fns.insert(name.to_string(), reader.lines[start].trim().to_string());
                }
                continue;
            };
            let name = ident(rest);
            assert!(
                rest.trim_end().ends_with('{') && rest[name.len()..].trim() == "{",
                "schema.rs:{at}: `{line}`: only non-generic {kind}s with braces are supported"
            );
            let body = if kind == "struct" {
                Body::Struct(reader.fields())
            } else {
                Body::Enum(reader.variants())
            };
            items.push(Item {
                name: name.to_string(),
                doc,
                serde: Serde::of(&attrs),
                body,
            });
        }
        Schema { items, fns }
    }

    fn item(&self, name: &str) -> &Item {
        match self.items.iter().find(|i| i.name == name) {
            Some(item) => item,
            None => panic!("schema.rs: no `pub struct` or `pub enum` named `{name}`"),
        }
    }

    fn form(&self, item: &Item) -> Form {
        match &item.body {
            Body::Struct(_) => Form::Table,
            Body::Enum(variants) => {
                if item.serde.has("tag") {
                    assert!(
                        !item.serde.has("content"),
                        "schema.rs: `{}`: adjacently tagged enums are not supported",
                        item.name
                    );
                    Form::Tagged
                } else if item.serde.has("untagged") {
                    Form::Untagged
                } else {
                    assert!(
                        variants.iter().all(|v| matches!(v.shape, Shape::Unit)),
                        "schema.rs: `{}`: externally tagged enums with data are not supported",
                        item.name
                    );
                    Form::Strings
                }
            }
        }
    }

    /// The item a key of type `ty` is a section for, and whether it is an array of tables.
    fn section_of(&self, ty: &Ty) -> Option<(&Item, bool)> {
        match ty {
            Ty::Option(t) => self.section_of(t),
            Ty::Named(n) => {
                let item = self.item(n);
                (self.form(item) != Form::Strings).then_some((item, false))
            }
            Ty::Vec(t) => match &**t {
                Ty::Named(_) => self.section_of(t).map(|(item, _)| (item, true)),
                _ => None,
            },
            _ => None,
        }
    }

    /// The string enum a key of type `ty` takes its values from.
    fn strings_of(&self, ty: &Ty) -> Option<&Item> {
        match ty {
            Ty::Option(t) | Ty::Vec(t) => self.strings_of(t),
            Ty::Named(n) => {
                let item = self.item(n);
                (self.form(item) == Form::Strings).then_some(item)
            }
            _ => None,
        }
    }

    /// The keys of a struct or struct variant whose fields are renamed by `style` (its
    /// `rename_all`), `flatten`ed fields replaced by the keys they hold.
    fn keys<'s>(&'s self, fields: &'s [Field], style: Option<&'s str>, out: &mut Vec<Key<'s>>) {
        for field in fields {
            if field.serde.has("flatten") {
                let Some((item, false)) = self.section_of(&field.ty) else {
                    panic!("schema.rs: `flatten` field `{}` is not a table", field.name);
                };
                match &item.body {
                    Body::Struct(inner) => self.keys(inner, item.serde.value("rename_all"), out),
                    Body::Enum(_) => panic!(
                        "schema.rs: `flatten` of the enum `{}` is not supported",
                        item.name
                    ),
                }
            } else {
                let name = match field.serde.value("rename") {
                    Some(r) => r.to_string(),
                    None => renamed(&field.name, style),
                };
                out.push(Key { name, field });
            }
        }
    }

    /// Every key an item's table can hold (each variant's, for an enum).
    fn all_keys<'s>(&'s self, item: &'s Item) -> Vec<Key<'s>> {
        let mut out = Vec::new();
        match &item.body {
            Body::Struct(fields) => self.keys(fields, item.serde.value("rename_all"), &mut out),
            Body::Enum(variants) => {
                for v in variants {
                    if let Shape::Struct(fields) = &v.shape {
                        self.keys(fields, field_style(item, v), &mut out);
                    }
                }
            }
        }
        out
    }
}

/// Lower-case words of a snake_case or PascalCase name.
fn words(name: &str) -> Vec<String> {
    let mut words: Vec<String> = Vec::new();
    for part in name.split('_').filter(|p| !p.is_empty()) {
        let mut word = String::new();
        for c in part.chars() {
            if c.is_uppercase() && !word.is_empty() {
                words.push(std::mem::take(&mut word));
            }
            word.extend(c.to_lowercase());
        }
        words.push(word);
    }
    words
}

/// A Rust name under `rename_all = "style"`.
fn renamed(name: &str, style: Option<&str>) -> String {
    let w = words(name);
    let capitalised = |s: &String| {
        let mut c = s.chars();
        c.next()
            .map(|f| f.to_uppercase().chain(c).collect::<String>())
            .unwrap_or_default()
    };
    match style {
        None => name.to_string(),
        Some("snake_case") => w.join("_"),
        Some("kebab-case") => w.join("-"),
        Some("SCREAMING_SNAKE_CASE") => w.join("_").to_uppercase(),
        Some("SCREAMING-KEBAB-CASE") => w.join("-").to_uppercase(),
        Some("lowercase") => name.to_lowercase(),
        Some("UPPERCASE") => name.to_uppercase(),
        Some("PascalCase") => w.iter().map(capitalised).collect(),
        Some("camelCase") => {
            let pascal: String = w.iter().map(capitalised).collect();
            let mut c = pascal.chars();
            c.next()
                .map(|f| f.to_lowercase().chain(c).collect())
                .unwrap_or_default()
        }
        Some(other) => panic!("schema.rs: `rename_all = \"{other}\"` is not supported"),
    }
}

/// A key of a table: its TOML name and its field.
struct Key<'s> {
    name: String,
    field: &'s Field,
}

/// The `rename_all` of the fields of a struct variant: the variant's own, or the enum's
/// `rename_all_fields` (the enum's `rename_all` renames the variants only).
fn field_style<'s>(item: &'s Item, variant: &'s Variant) -> Option<&'s str> {
    variant
        .serde
        .value("rename_all")
        .or_else(|| item.serde.value("rename_all_fields"))
}

/// The TOML spelling of a variant of `container`.
fn variant_name(variant: &Variant, container: &Item) -> String {
    match variant.serde.value("rename") {
        Some(r) => r.to_string(),
        None => renamed(&variant.name, container.serde.value("rename_all")),
    }
}

/// Doc lines joined into paragraphs, rustdoc links made plain code.
fn paragraphs(doc: &[String]) -> Vec<String> {
    doc.split(|l| l.trim().is_empty())
        .map(|p| plain_links(&p.join(" ")))
        .filter(|p| !p.is_empty())
        .collect()
}

/// Doc lines joined into one line.
fn one_line(doc: &[String]) -> String {
    paragraphs(doc).join(" ")
}

/// Rustdoc links, [`X`] and [`X`](path), as the code span `X`: their targets are Rust paths.
fn plain_links(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("[`") {
        let Some(end) = rest[start..].find("`]").map(|e| start + e) else {
            break;
        };
        out.push_str(&rest[..start]);
        out.push_str(&rest[start + 1..end + 1]);
        rest = &rest[end + 2..];
        if rest.starts_with('(') {
            if let Some(close) = rest.find(')') {
                rest = &rest[close + 1..];
            }
        }
    }
    out.push_str(rest);
    out
}

/// Width of the prose lines.
const WIDTH: usize = 100;

/// Whether a line of a paragraph may start with `word`: not a list marker, heading, quote,
/// table row, HTML, fence or underline.
fn may_start_line(word: &str) -> bool {
    let digits = word.trim_start_matches(|c: char| c.is_ascii_digit());
    let ordered = digits.len() < word.len() && (digits == "." || digits == ")");
    let repeated = ['-', '+', '*', '#', '=', '_'].map(|m| word.chars().all(|c| c == m));
    !(ordered
        || repeated.contains(&true)
        || word.starts_with(['>', '<', '|'])
        || word.starts_with("```")
        || word.starts_with("~~~"))
}

/// `text` wrapped at [`WIDTH`], continuation lines indented by `indent`, with a final newline.
fn wrapped(text: &str, indent: &str) -> String {
    let mut out = String::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let fits = line.chars().count() + 1 + word.chars().count() <= WIDTH;
        if !line.is_empty() && !fits && may_start_line(word) {
            out.push_str(&line);
            out.push('\n');
            line = indent.to_string();
        } else if !line.is_empty() && !line.ends_with(' ') {
            line.push(' ');
        }
        line.push_str(word);
    }
    out.push_str(&line);
    out.push('\n');
    out
}

/// `text` as a wrapped paragraph and a blank line.
fn paragraph(out: &mut String, text: &str) {
    out.push_str(&wrapped(text, ""));
    out.push('\n');
}

/// A table cell: `|` escaped.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The default a doc comment states: the text after "(default" or "; default" (and an
/// optional colon), up to a `;` or the `)` that closes it.
fn doc_default(doc: &str) -> Option<String> {
    let mut from = 0;
    while let Some(p) = doc[from..].find("default").map(|p| from + p) {
        from = p + "default".len();
        let before = &doc[..p];
        if !(before.ends_with('(') || before.ends_with("; ")) {
            continue;
        }
        let after = &doc[from..];
        let after = after.strip_prefix(':').unwrap_or(after);
        let Some(after) = after.strip_prefix(' ') else {
            continue;
        };
        let mut depth = 0;
        let mut end = after.len();
        for (i, c) in after.char_indices() {
            match c {
                '(' => depth += 1,
                ')' if depth == 0 => {
                    end = i;
                    break;
                }
                ')' => depth -= 1,
                ';' | ':' if depth == 0 => {
                    end = i;
                    break;
                }
                _ => {}
            }
        }
        let phrase = after[..end].trim().trim_end_matches(['.', ',']).trim();
        if !phrase.is_empty() {
            return Some(phrase.to_string());
        }
    }
    None
}

/// A one-line function body that is a literal.
fn literal(body: &str) -> Option<&str> {
    let is_literal =
        body.parse::<f64>().is_ok() || body == "true" || body == "false" || body.starts_with('"');
    is_literal.then_some(body)
}

/// One section of the reference: a table of keys.
struct Section<'s> {
    item: &'s Item,
    /// Dotted key path ("" for the top level).
    path: String,
    /// An array of tables.
    array: bool,
    /// Its key is `#[serde(default)]`: left out, it is the type's `Default`.
    takes_default: bool,
    depth: usize,
}

impl Section<'_> {
    fn heading(&self) -> String {
        match (self.path.is_empty(), self.array) {
            (true, _) => "Top level".into(),
            (false, false) => format!("`[{}]`", self.path),
            (false, true) => format!("`[[{}]]`", self.path),
        }
    }

    fn anchor(&self) -> String {
        anchor(&self.heading())
    }
}

/// GitHub's anchor of a heading.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn join_path(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// The renderer: the schema and its sections in order (depth first, in field order).
struct Reference<'s> {
    schema: &'s Schema,
    sections: Vec<Section<'s>>,
}

impl<'s> Reference<'s> {
    fn new(schema: &'s Schema) -> Self {
        let mut r = Reference {
            schema,
            sections: Vec::new(),
        };
        r.collect(schema.item("CaseFile"), String::new(), false, 0, false);
        let mut anchors = BTreeSet::new();
        for s in &r.sections {
            assert!(
                anchors.insert(s.anchor()),
                "two sections have the anchor #{}",
                s.anchor()
            );
        }
        r
    }

    fn collect(
        &mut self,
        item: &'s Item,
        path: String,
        array: bool,
        depth: usize,
        takes_default: bool,
    ) {
        assert!(depth < 16, "schema.rs: `{}` nests without end", item.name);
        self.sections.push(Section {
            item,
            path: path.clone(),
            array,
            takes_default,
            depth,
        });
        for key in self.schema.all_keys(item) {
            if let Some((child, array)) = self.schema.section_of(&key.field.ty) {
                let takes_default = key.field.serde.entry("default") == Some(None);
                let path = join_path(&path, &key.name);
                self.collect(child, path, array, depth + 1, takes_default);
            }
        }
    }

    fn section(&self, path: &str) -> &Section<'s> {
        match self.sections.iter().find(|s| s.path == path) {
            Some(s) => s,
            None => panic!("no section for `{path}`"),
        }
    }

    /// `one of "a" | "b"` for a string enum.
    fn one_of(&self, item: &Item) -> String {
        let Body::Enum(variants) = &item.body else {
            unreachable!("a string enum is an enum");
        };
        let names: Vec<String> = variants
            .iter()
            .map(|v| format!("\"{}\"", variant_name(v, item)))
            .collect();
        format!("one of {}", names.join(" | "))
    }

    /// The type column of a key at `path`.
    fn type_text(&self, ty: &Ty, path: &str) -> String {
        let link = || {
            let s = self.section(path);
            format!("[{}](#{})", s.heading(), s.anchor())
        };
        match ty {
            Ty::Option(t) => self.type_text(t, path),
            Ty::Scalar(s) => s.to_string(),
            Ty::Named(n) => match self.schema.form(self.schema.item(n)) {
                Form::Strings => self.one_of(self.schema.item(n)),
                Form::Untagged => format!("one of the forms of {}", link()),
                Form::Table | Form::Tagged => format!("table, see {}", link()),
            },
            Ty::Vec(t) => match &**t {
                Ty::Scalar(s) => format!("array of {s}s"),
                Ty::Array(e, 2) if matches!(**e, Ty::Scalar(_)) => {
                    let e = self.type_text(e, path);
                    format!("array of [{e}, {e}] pairs")
                }
                Ty::Named(n) if self.schema.form(self.schema.item(n)) == Form::Strings => {
                    format!(
                        "array of strings, each {}",
                        self.one_of(self.schema.item(n))
                    )
                }
                Ty::Named(_) => format!("array of tables, see {}", link()),
                other => format!("array of ({})", self.type_text(other, path)),
            },
            Ty::Array(t, n) => format!("array of {n} {}s", self.type_text(t, path)),
            Ty::Map(t) => format!("table of {}s", self.type_text(t, path)),
        }
    }

    /// The default a `#[serde(default)]` key of type `ty` takes from the type's `Default`,
    /// where the text tells it.
    fn type_default(&self, ty: &Ty) -> Option<String> {
        match ty {
            Ty::Scalar("float") | Ty::Scalar("integer") => Some("0".into()),
            Ty::Scalar("boolean") => Some("false".into()),
            Ty::Scalar("string") => Some("\"\"".into()),
            Ty::Vec(t) if self.schema.section_of(t).is_some() => Some("none".into()),
            Ty::Vec(_) => Some("[]".into()),
            Ty::Named(n) => {
                let item = self.schema.item(n);
                let Body::Enum(variants) = &item.body else {
                    return None;
                };
                let v = variants.iter().find(|v| v.is_default)?;
                let name = variant_name(v, item);
                match (self.schema.form(item), &v.shape) {
                    (Form::Strings, _) => Some(format!("\"{name}\"")),
                    (Form::Tagged, Shape::Unit) => Some(format!(
                        "{{ {} = \"{name}\" }}",
                        item.serde.value("tag").unwrap_or_default()
                    )),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    /// The "required or default" column.
    fn default_text(&self, field: &Field) -> String {
        let serde_default = field.serde.entry("default");
        let is_option = matches!(field.ty, Ty::Option(_));
        if serde_default.is_none() && !is_option {
            return "**required**".into();
        }
        if let Some(phrase) = doc_default(&one_line(&field.doc)) {
            return format!("optional (default {phrase})");
        }
        if is_option {
            return "optional".into();
        }
        let known = match serde_default {
            Some(Some(f)) => self
                .schema
                .fns
                .get(f)
                .and_then(|b| literal(b))
                .map(str::to_string),
            _ => self.type_default(&field.ty),
        };
        match known {
            Some(value) => format!("optional (default {value})"),
            None => "optional (default)".into(),
        }
    }

    /// The table of `fields` (renamed by `style`, at `path`) and the values of their string
    /// enums. `extra` rows go first.
    fn key_table(
        &self,
        out: &mut String,
        fields: &[Field],
        style: Option<&str>,
        path: &str,
        extra: &[[String; 4]],
    ) {
        let mut keys = Vec::new();
        self.schema.keys(fields, style, &mut keys);
        if keys.is_empty() && extra.is_empty() {
            out.push_str("No other keys.\n\n");
            return;
        }
        out.push_str("| key | type | required or default | description |\n");
        out.push_str("|---|---|---|---|\n");
        for row in extra {
            out.push_str(&format!(
                "| {} |\n",
                row.iter().map(|c| cell(c)).collect::<Vec<_>>().join(" | ")
            ));
        }
        let mut values = Vec::new();
        for Key { name: key, field } in keys {
            let ty = self.type_text(&field.ty, &join_path(path, &key));
            out.push_str(&format!(
                "| `{key}` | {} | {} | {} |\n",
                cell(&ty),
                cell(&self.default_text(field)),
                cell(&one_line(&field.doc))
            ));
            if let Some(strings) = self.schema.strings_of(&field.ty) {
                values.push((key, strings, field.serde.entry("default") == Some(None)));
            }
        }
        out.push('\n');
        for (key, item, takes_default) in values {
            let Body::Enum(variants) = &item.body else {
                continue;
            };
            out.push_str(&format!("Values of `{key}`:\n\n"));
            for v in variants {
                let mark = if v.is_default && takes_default {
                    " (the default)"
                } else {
                    ""
                };
                out.push_str(&wrapped(
                    &format!(
                        "- `\"{}\"`{mark}: {}",
                        variant_name(v, item),
                        one_line(&v.doc)
                    ),
                    "  ",
                ));
            }
            out.push('\n');
        }
    }

    fn render_section(&self, out: &mut String, s: &Section<'_>) {
        let item = s.item;
        out.push_str(&format!("## {}\n\n", s.heading()));
        for p in paragraphs(&item.doc) {
            paragraph(out, &p);
        }
        let mut note = format!("Schema type: `{}`.", item.name);
        if s.array {
            note.push_str(&format!(
                " An array of tables: one `[[{}]]` section per element.",
                s.path
            ));
        }
        match (&item.body, self.schema.form(item)) {
            (Body::Struct(fields), _) => {
                paragraph(out, &note);
                let base = [
                    format!("`{BASE_KEY}`"),
                    "string".into(),
                    "optional".into(),
                    "Path of a base case file, relative to this file: the case inherits its keys \
                     ([Base cases](#base-cases))."
                        .into(),
                ];
                let extra = if s.path.is_empty() {
                    vec![base]
                } else {
                    vec![]
                };
                self.key_table(out, fields, item.serde.value("rename_all"), &s.path, &extra);
            }
            (Body::Enum(variants), Form::Tagged) => {
                let tag = item.serde.value("tag").unwrap_or_default();
                paragraph(
                    out,
                    &format!(
                        "{note} The key `{tag}` selects the variant; the other keys depend on it."
                    ),
                );
                let row = [
                    format!("`{tag}`"),
                    self.one_of(item),
                    "**required**".into(),
                    "The variant, one of the subsections below.".into(),
                ];
                self.key_table(out, &[], None, &s.path, &[row]);
                for v in variants {
                    let name = variant_name(v, item);
                    let mark = if v.is_default && s.takes_default {
                        " (the default)"
                    } else {
                        ""
                    };
                    out.push_str(&format!("### `{tag} = \"{name}\"`{mark}\n\n"));
                    for p in paragraphs(&v.doc) {
                        paragraph(out, &p);
                    }
                    match &v.shape {
                        Shape::Unit => out.push_str("No other keys.\n\n"),
                        Shape::Struct(fields) => {
                            self.key_table(out, fields, field_style(item, v), &s.path, &[])
                        }
                        Shape::Tuple(_) => panic!(
                            "schema.rs: `{}::{}`: tuple variants of a tagged enum are not \
                             supported",
                            item.name, v.name
                        ),
                    }
                }
            }
            (Body::Enum(variants), _) => {
                paragraph(out, &format!("{note} Untagged: any one of these forms."));
                for v in variants {
                    out.push_str(&format!("### Form `{}`\n\n", v.name));
                    for p in paragraphs(&v.doc) {
                        paragraph(out, &p);
                    }
                    match &v.shape {
                        Shape::Unit => out.push_str("An empty value.\n\n"),
                        Shape::Struct(fields) => {
                            self.key_table(out, fields, field_style(item, v), &s.path, &[])
                        }
                        Shape::Tuple(types) => {
                            let t: Vec<String> =
                                types.iter().map(|t| self.type_text(t, &s.path)).collect();
                            out.push_str(&format!("A value of type: {}.\n\n", t.join(", ")));
                        }
                    }
                }
            }
        }
    }

    /// The whole reference.
    fn render(&self) -> String {
        let mut tags = Vec::new();
        for s in &self.sections {
            if let Some(tag) = s.item.serde.value("tag") {
                if !tags.contains(&tag) {
                    tags.push(tag);
                }
            }
        }
        let tags: Vec<String> = tags.iter().map(|t| format!("`{t}`")).collect();
        let tags = tags.join(", ");
        let mut out = format!(
            "# Case reference\n\n<!-- Generated from src/case/schema.rs by the test \
             case_reference_is_current in src/case/reference.rs. Do not edit: {BLESS} -->\n\n"
        );
        for p in [
            format!(
                "Every key of a case file, generated from the doc comments of the schema, \
                 [`src/case/schema.rs`](../src/case/schema.rs), by the test \
                 `case_reference_is_current` in [`src/case/reference.rs`](../src/case/reference.rs). \
                 Do not edit this file: change the doc comments and run `{BLESS}`; the test fails \
                 while this file is stale. How cases are written and run is in the \
                 [user guide](user-guide.md#case-files)."
            ),
            format!(
                "**Reading the tables.** A case is one TOML file; unknown keys are rejected. \
                 Dimensional keys carry their unit in their name (`_m`, `_s`, `_m_s`, `_m_s2`, \
                 `_kg_m3`, `_pa`, `_pa_s`); other units are in brackets in the description. A \
                 float key also takes an integer (`end_s = 2`). A key of type table is written as \
                 its own `[section]` or inline (`equation_of_state = {{ kind = \"tait\", gamma = \
                 7.0 }}`); an array of tables is one `[[section]]` per element. A choice between \
                 variants is a table whose tag key ({tags}) selects the variant and with it the \
                 other keys. A **required** key must be given whenever its table is; an optional \
                 key left out takes the default shown or, where none is shown, does what its \
                 description says. `pipesph run` writes the resolved `case.toml` next to the \
                 results, with every value it used."
            ),
            "### Base cases".into(),
            format!(
                "`{BASE_KEY} = \"PATH\"` at the top level names a base case file, relative to the \
                 file that names it: the case inherits every key of its base and states only what \
                 differs. Tables are merged key by key, recursively; any other value, an array or \
                 an array of tables such as `[[phase]]` included, replaces the base's whole. A base \
                 may name a base of its own, at most {MAX_BASE_DEPTH} in a chain; a cycle is \
                 refused. An error names the file of the chain that sets the key."
            ),
            "### Overrides".into(),
            "`--set KEY=VALUE` (repeatable, on `pipesph check` and `pipesph run`) sets a key by its \
             dotted path after the base is merged, arrays of tables indexed from 0: \
             `--set time.end_s=0.5`, `--set phase.1.rest_density_kg_m3=100`, \
             `--set 'physics.wall_function={kind=\"log_law\"}'`. VALUE is read as TOML (a bare \
             word that is not TOML is a string); missing tables are created, unknown keys are \
             still rejected."
                .into(),
            "### Sections".into(),
        ] {
            paragraph(&mut out, &p);
        }
        for s in &self.sections {
            out.push_str(&format!(
                "{}- [{}](#{})\n",
                "  ".repeat(s.depth),
                s.heading(),
                s.anchor()
            ));
        }
        out.push('\n');
        for s in &self.sections {
            self.render_section(&mut out, s);
        }
        while out.ends_with("\n\n") {
            out.pop();
        }
        out
    }
}

/// The struct names reachable from `CaseFile`, found by reading field types as words (not
/// through the parser's types, so that a mistake there shows).
fn reachable_structs(schema: &Schema) -> BTreeSet<String> {
    let structs: BTreeSet<&str> = schema
        .items
        .iter()
        .filter(|i| matches!(i.body, Body::Struct(_)))
        .map(|i| i.name.as_str())
        .collect();
    let enums: BTreeSet<&str> = schema
        .items
        .iter()
        .filter(|i| matches!(i.body, Body::Enum(_)))
        .map(|i| i.name.as_str())
        .collect();
    let mut seen = BTreeSet::new();
    let mut todo = vec!["CaseFile".to_string()];
    while let Some(name) = todo.pop() {
        if !seen.insert(name.clone()) {
            continue;
        }
        // The item's text: from its declaration to the first line that closes it.
        let decl = SCHEMA
            .lines()
            .position(|l| {
                let l = l.trim();
                l == format!("pub struct {name} {{") || l == format!("pub enum {name} {{")
            })
            .unwrap_or_else(|| panic!("schema.rs: `{name}` is not declared"));
        for line in SCHEMA.lines().skip(decl + 1) {
            if line.starts_with('}') {
                break;
            }
            let code = line.trim();
            if code.starts_with("//") || code.starts_with('#') {
                continue;
            }
            for word in code.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
                if structs.contains(word) || enums.contains(word) {
                    todo.push(word.to_string());
                }
            }
        }
    }
    seen.retain(|n| structs.contains(n.as_str()));
    seen
}

#[test]
fn case_reference_is_current() {
    let schema = Schema::parse(SCHEMA);
    let text = Reference::new(&schema).render();

    // The parser found every item.
    let count = |prefix: &str| {
        SCHEMA
            .lines()
            .filter(|l| l.trim_start().starts_with(prefix))
            .count()
    };
    let parsed = |is_struct: bool| {
        schema
            .items
            .iter()
            .filter(|i| matches!(i.body, Body::Struct(_)) == is_struct)
            .count()
    };
    assert_eq!(parsed(true), count("pub struct "), "structs parsed");
    assert_eq!(parsed(false), count("pub enum "), "enums parsed");

    // Every struct reachable from CaseFile has its section, and every key its row.
    let reachable = reachable_structs(&schema);
    assert!(reachable.len() >= 10, "{reachable:?}");
    // (A `flatten`ed struct has no section of its own: its keys are its parent's rows.)
    let flattened: BTreeSet<String> = schema
        .items
        .iter()
        .filter_map(|i| match &i.body {
            Body::Struct(fields) => Some(fields),
            Body::Enum(_) => None,
        })
        .flatten()
        .filter(|f| f.serde.has("flatten"))
        .filter_map(|f| schema.section_of(&f.ty).map(|(item, _)| item.name.clone()))
        .collect();
    for name in &reachable {
        assert!(
            flattened.contains(name) || text.contains(&format!("\n\nSchema type: `{name}`.")),
            "no section for `{name}`"
        );
        let item = schema.item(name);
        for key in schema.all_keys(item) {
            let row = format!("\n| `{}` | ", key.name);
            assert!(
                text.contains(&row),
                "no row for `{name}.{}`",
                key.field.name
            );
        }
    }

    // A few facts a broken parser would miss.
    for needle in [
        "| `spacing_m` | float | **required** | Initial particle spacing Δx [m]. |",
        "| `rest_density_kg_m3` | float | **required** |",
        "| `smoothing_length_ratio` | float | optional (default 1.3) | ",
        "| `description` | string | optional (default \"\") |",
        "| `phase` | array of tables, see [`[[phase]]`](#phase) | **required** |",
        "\n## `[[phase]]`\n",
        "\n## `[physics.shifting]`\n",
        "\n## `[phase.equation_of_state]`\n",
        "\n## `[[open_boundary.inflow.phase]]`\n",
        "\n### `kind = \"tait\"`\n",
        "one of \"x-\" \\| \"x+\" \\| \"y-\" \\| \"y+\" \\| \"z-\" \\| \"z+\"",
        "- `\"hydrostatic\"`: p = p_b + the weight",
        "| `initial_pressure` | one of \"uniform\" \\| \"hydrostatic\" | optional (default \"uniform\") |",
        "| `turbulence` | table, see [`[physics.turbulence]`](#physicsturbulence) | optional (default { model = \"none\" }) |",
        "| `points` | array of [float, float] pairs | optional |",
    ] {
        assert!(text.contains(needle), "the reference lacks {needle:?}");
    }
    for rustdoc in ["[`crate::", "[`super::", "](crate::", "](super::"] {
        assert!(!text.contains(rustdoc), "a rustdoc link is left: {rustdoc}");
    }

    // A default a doc comment states agrees with its `default = "..."` function.
    let mut disagree = Vec::new();
    for item in &schema.items {
        for Key { field, .. } in schema.all_keys(item) {
            let Some(f) = field.serde.value("default") else {
                continue;
            };
            let (Some(body), Some(phrase)) = (
                schema.fns.get(f).and_then(|b| literal(b)),
                doc_default(&one_line(&field.doc)),
            ) else {
                continue;
            };
            let first = phrase
                .split(|c: char| c.is_whitespace() || c == ':' || c == ',')
                .next()
                .unwrap_or_default();
            let same = match (body.parse::<f64>(), first.parse::<f64>()) {
                (Ok(a), Ok(b)) => a == b,
                _ => body == first,
            };
            if !same {
                disagree.push(format!(
                    "{}.{}: {body} vs {phrase:?}",
                    item.name, field.name
                ));
            }
        }
    }
    assert!(disagree.is_empty(), "doc defaults disagree: {disagree:?}");

    // The header's claim that a float key takes an integer.
    let spec: Result<super::schema::ParticleSpec, _> = toml::from_str("spacing_m = 2");
    assert_eq!(spec.map(|s| s.spacing_m).ok(), Some(2.0));

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(REFERENCE);
    if std::env::var("PIPESPH_BLESS").as_deref() == Ok("1") {
        if let Err(e) = std::fs::write(&path, &text) {
            panic!("cannot write {}: {e}", path.display());
        }
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let first_difference = committed
        .lines()
        .zip(text.lines())
        .position(|(a, b)| a != b)
        .unwrap_or(committed.lines().count().min(text.lines().count()))
        + 1;
    assert!(
        committed == text,
        "docs/case-reference.md is stale: {BLESS} (first difference at line {first_difference})"
    );
}
