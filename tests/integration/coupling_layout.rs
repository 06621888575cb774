//! The coupling interface's four descriptions agree: the Rust crate `pipesph-interfaces`, the C
//! header `interfaces/c/pipesph_coupling_v1.h`, the Python module
//! `interfaces/python/pipesph_coupling_v1.py` and the JSON `interfaces/pipesph-coupling-v1.json`.
//!
//! For every payload struct: size, alignment, iceoryx2 type name, and every field's offset, size
//! and element type (plus its shape in Python and JSON, its unit in JSON); every enum value,
//! numeric and text constant. Rust computes its side with `offset_of!` (the crate's layout
//! tables); a C program compiled with the system `cc` (`-Wpadded -Werror`: no implicit padding)
//! prints the C side; `python3` prints the ctypes side and checks the numpy dtype, and the module
//! must import and work without numpy.
//!
//! `cc` (or `$CC`) and Python 3 are required (numpy comes from `common::python`, which makes a
//! virtual environment when the system python3 lacks it): without them the test fails with a
//! message naming what is missing; it never skips.

use crate::common;

use pipesph_interfaces::payload::{all_layouts, PayloadLayout};
use pipesph_interfaces::{service_name, Channel, ENUMS, ICEORYX2_VERSION, NUMBERS, STRINGS};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn interfaces_dir() -> PathBuf {
    common::repo().join("interfaces")
}

/// `MsgHeaderV1` → `MSG_HEADER_V1`, the C spelling of a struct in macro names.
fn upper_snake(name: &str) -> String {
    let mut out = String::new();
    let mut previous_lower = false;
    for c in name.chars() {
        if c.is_ascii_uppercase() && previous_lower {
            out.push('_');
        }
        previous_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        out.push(c.to_ascii_uppercase());
    }
    out
}

/// `[[u8; 16]; 4]` → (`u8`, [4, 16]): element type and shape, outermost first.
fn split_type(rust_type: &str) -> (String, Vec<usize>) {
    let mut t = rust_type.trim();
    let mut shape = Vec::new();
    while let Some(inner) = t.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
        let (elem, n) = inner.rsplit_once(';').expect("array type");
        shape.push(n.trim().parse().expect("array length"));
        t = elem.trim();
    }
    (t.to_owned(), shape)
}

fn shape_text(shape: &[usize]) -> String {
    if shape.is_empty() {
        "scalar".into()
    } else {
        shape
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join("x")
    }
}

/// The unit a field name's suffix states, if any.
fn unit_from_name(field: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_kg_m3", "kg/m3"),
        ("_kg_s", "kg/s"),
        ("_m3_s", "m3/s"),
        ("_m_s", "m/s"),
        ("_pa", "Pa"),
        ("_ns", "ns"),
        ("_m", "m"),
        ("_s", "s"),
        ("_k", "K"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| field.ends_with(suffix))
        .map(|&(_, unit)| unit)
}

/// Which lines of `expected` are missing from `actual` and which are extra.
fn diff(what: &str, expected: &BTreeSet<String>, actual: &BTreeSet<String>) -> Vec<String> {
    let mut problems = Vec::new();
    for line in expected.difference(actual) {
        problems.push(format!("{what}: missing or different: {line}"));
    }
    for line in actual.difference(expected) {
        problems.push(format!("{what}: unexpected: {line}"));
    }
    problems
}

fn assert_no_problems(problems: Vec<String>) {
    assert!(
        problems.is_empty(),
        "the coupling interface descriptions disagree:\n  {}",
        problems.join("\n  ")
    );
}

/// Runs `cmd`, failing the test with a clear message when the program is missing or fails.
fn run(cmd: &mut Command, program: &str, install_hint: &str) -> Output {
    let output = cmd.output().unwrap_or_else(|e| {
        panic!(
            "the coupling layout test needs `{program}` and could not run it ({e}); {install_hint}"
        )
    });
    assert!(
        output.status.success(),
        "`{program}` failed ({})\n--- stdout ---\n{}\n--- stderr ---\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// The program's output lines, numeric constants rewritten as Rust formats them
/// ([`number_text`]), so that `1e-06` (Python), `9.9999999999999995e-07` (C) and `1e-6` compare
/// as the f64 they are.
fn stdout_lines(output: &Output) -> BTreeSet<String> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|line| {
            let number = line
                .strip_prefix("K ")
                .and_then(|kv| kv.split_once('='))
                .and_then(|(name, value)| Some((name, value.parse::<f64>().ok()?)));
            match number {
                Some((name, value)) => format!("K {name}={}", number_text(value)),
                None => line.to_owned(),
            }
        })
        .collect()
}

/// Lines `T`/`F` shared by C and Python: struct size, alignment and type name; field offset, size
/// and element type, with the shape when `with_shape`.
fn layout_lines(layouts: &[PayloadLayout], with_shape: bool) -> BTreeSet<String> {
    let mut lines = BTreeSet::new();
    for l in layouts {
        lines.insert(format!(
            "T {} size={} align={} type_name={}",
            l.name, l.size, l.align, l.type_name
        ));
        for f in l.fields {
            let (elem, shape) = split_type(f.rust_type);
            let mut line = format!(
                "F {}.{} offset={} size={} elem={elem}",
                l.name, f.name, f.offset, f.size
            );
            if with_shape {
                line.push_str(&format!(" shape={}", shape_text(&shape)));
            }
            lines.insert(line);
        }
    }
    lines
}

/// Every constant as `K NAME=value` with its binding name (`GROUP_NAME` for enum values):
/// integers as integers, other numbers with `{:?}` of the f64, text in quotes.
fn constant_lines() -> BTreeSet<String> {
    let mut lines = BTreeSet::new();
    for (group, values) in ENUMS {
        for (name, value) in *values {
            lines.insert(format!("K {}_{name}={value}", group.to_uppercase()));
        }
    }
    for (name, value) in NUMBERS {
        lines.insert(format!("K {name}={}", number_text(*value)));
    }
    for (name, value) in STRINGS {
        lines.insert(format!("K {name}={value:?}"));
    }
    lines
}

fn number_text(value: f64) -> String {
    if value.fract() == 0.0 && value.abs() < 1e15 {
        format!("{}", value as i64)
    } else {
        format!("{value:?}")
    }
}

// --- C ---

/// A C program printing the header's side in the line formats above.
fn c_program(layouts: &[PayloadLayout]) -> String {
    let mut c = String::from(
        "#include <stdio.h>\n#include <string.h>\n#include \"pipesph_coupling_v1.h\"\n\n\
         #define ELEM(x) _Generic((x), char: \"u8\", uint8_t: \"u8\", uint16_t: \"u16\", \
         uint32_t: \"u32\", uint64_t: \"u64\", float: \"f32\", double: \"f64\", default: \"?\")\n\n\
         static void number(const char *name, double v) {\n\
         \x20   if (v == (double)(long long)v) printf(\"K %s=%lld\\n\", name, (long long)v);\n\
         \x20   else printf(\"K %s=%.17g\\n\", name, v);\n}\n\n\
         int main(void) {\n",
    );
    for l in layouts {
        let t = l.type_name;
        c.push_str(&format!(
            "    printf(\"T {} size=%zu align=%zu type_name=%s\\n\", sizeof({t}), \
             (size_t)_Alignof({t}), PIPESPH_{}_TYPE_NAME);\n",
            l.name,
            upper_snake(l.name)
        ));
        for f in l.fields {
            let dims = split_type(f.rust_type).1.len();
            let elem = format!("((({t} *)0)->{}{})", f.name, "[0]".repeat(dims));
            c.push_str(&format!(
                "    printf(\"F {}.{} offset=%zu size=%zu elem=%s\\n\", offsetof({t}, {}), \
                 sizeof((({t} *)0)->{}), ELEM({elem}));\n",
                l.name, f.name, f.name, f.name
            ));
        }
    }
    for (group, values) in ENUMS {
        for (name, _) in *values {
            let n = format!("{}_{name}", group.to_uppercase());
            c.push_str(&format!(
                "    printf(\"K {n}=%llu\\n\", (unsigned long long)PIPESPH_{n});\n"
            ));
        }
    }
    for (name, _) in NUMBERS {
        c.push_str(&format!(
            "    number(\"{name}\", (double)PIPESPH_{name});\n"
        ));
    }
    for (name, _) in STRINGS {
        c.push_str(&format!(
            "    printf(\"K {name}=\\\"%s\\\"\\n\", PIPESPH_{name});\n"
        ));
    }
    c.push_str("    return 0;\n}\n");
    c
}

fn c_side(layouts: &[PayloadLayout], dir: &Path) -> BTreeSet<String> {
    std::fs::create_dir_all(dir).unwrap();
    let source = dir.join("layout.c");
    let binary = dir.join("layout");
    std::fs::write(&source, c_program(layouts)).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    run(
        Command::new(&cc)
            .args([
                "-std=c11",
                "-Wall",
                "-Wextra",
                "-Wpadded",
                "-Werror",
                "-pedantic",
            ])
            .arg("-I")
            .arg(interfaces_dir().join("c"))
            .arg(&source)
            .arg("-o")
            .arg(&binary),
        &cc,
        "install a C compiler (Debian: apt-get install gcc) or set CC",
    );
    stdout_lines(&run(
        &mut Command::new(&binary),
        "the compiled C layout program",
        "",
    ))
}

// --- Python ---

/// Prints the module's side: `T`/`F` lines with shapes, every upper-case constant as `K`, the
/// service names as `SN`, and checks the numpy dtype (`NUMPY ok`).
const PYTHON_DUMP: &str = r#"
import ctypes, inspect, sys
sys.path.insert(0, sys.argv[1])
import pipesph_coupling_v1 as pc

ELEM = {ctypes.c_uint8: "u8", ctypes.c_char: "u8", ctypes.c_uint16: "u16", ctypes.c_uint32: "u32",
        ctypes.c_uint64: "u64", ctypes.c_float: "f32", ctypes.c_double: "f64"}

def elem_shape(t):
    shape = []
    while hasattr(t, "_length_"):
        shape.append(t._length_)
        t = t._type_
    return ELEM.get(t, "?" + t.__name__), shape

for s in pc.STRUCTS:
    if not isinstance(inspect.getattr_static(s, "type_name"), staticmethod):
        print(f"ERROR {s.__name__}.type_name is not a staticmethod")
    size, align = ctypes.sizeof(s), ctypes.alignment(s)
    print(f"T {s.__name__} size={size} align={align} type_name={s.type_name()}")
    for name, t in s._fields_:
        d = getattr(s, name)
        elem, shape = elem_shape(t)
        shape = "x".join(map(str, shape)) if shape else "scalar"
        print(f"F {s.__name__}.{name} offset={d.offset} size={d.size} elem={elem} shape={shape}")

for name, value in sorted(vars(pc).items()):
    if not name.isupper() or name.startswith("_") or isinstance(value, (tuple, frozenset)):
        continue
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        print(f"ERROR constant {name} has type {type(value).__name__}")
    elif isinstance(value, str):
        print(f'K {name}="{value}"')
    elif isinstance(value, float) and value.is_integer():
        print(f"K {name}={int(value)}")
    else:
        print(f"K {name}={value!r}")

for channel in pc.CHANNELS:
    print(f"SN {channel} {pc.service_name(sys.argv[2], channel)}")

try:
    import numpy as np
except ImportError:
    print("NUMPY missing")
else:
    dt = pc.profile_point_dtype()
    fields = [(n, getattr(pc.ProfilePointV1, n)) for n, _ in pc.ProfilePointV1._fields_]
    ok = (dt.itemsize == ctypes.sizeof(pc.ProfilePointV1)
          and list(dt.names) == [n for n, _ in fields]
          and all(dt.fields[n][1] == d.offset and dt.fields[n][0].itemsize == d.size
                  for n, d in fields)
          and np.dtype(pc.ProfilePointV1).itemsize == dt.itemsize)
    points = (pc.ProfilePointV1 * 3)()
    points[2].vel_m_s[1] = 2.5
    view = np.frombuffer(points, dtype=dt)
    ok = ok and view.shape == (3,) and view["vel_m_s"][2, 1] == 2.5
    print("NUMPY ok" if ok else f"NUMPY mismatch {dt}")
"#;

/// Without numpy: the module imports, ctypes and the text helpers work, and the numpy helper
/// raises ImportError.
const PYTHON_NO_NUMPY: &str = r#"
import ctypes, sys
sys.modules["numpy"] = None  # any `import numpy` now raises ImportError
sys.path.insert(0, sys.argv[1])
import pipesph_coupling_v1 as pc

hello = pc.HelloV1(schema_major=pc.SCHEMA_MAJOR, role=pc.ROLE_INLET_PROVIDER)
pc.set_text(hello, "participant", "a-longer-name")
pc.set_text(hello, "participant", "upstream")
pc.set_text(hello, "phase_names", "water", 0)
assert pc.get_text(hello, "participant") == "upstream"
assert bytes(memoryview(hello))[192 + 8:224] == bytes(24), "set_text left old bytes"
assert pc.get_text(hello, "phase_names", 0) == "water"
assert not pc.set_text(hello, "phase_names", "x" * 17, 1)
header = pc.make_header(pc.KIND_PROFILE, 3, 0.1, 0.2, n_points=5)
assert (header.schema_major, header.window, header.n_points) == (1, 3, 5)
try:
    pc.profile_point_dtype()
except ImportError:
    print("no-numpy ok")
"#;

fn python_side(dir: &Path, case: &str) -> BTreeSet<String> {
    let module_dir = interfaces_dir().join("python");
    let hint = "install Python 3 (Debian: apt-get install python3); the harness adds numpy";
    let no_numpy = run(
        Command::new(common::python::python())
            .arg("-B")
            .arg("-c")
            .arg(PYTHON_NO_NUMPY)
            .arg(&module_dir)
            .current_dir(dir),
        "python3",
        hint,
    );
    assert_eq!(
        String::from_utf8_lossy(&no_numpy.stdout).trim(),
        "no-numpy ok",
        "the Python module must work without numpy"
    );
    let lines = stdout_lines(&run(
        Command::new(common::python::python())
            .arg("-B")
            .arg("-c")
            .arg(PYTHON_DUMP)
            .arg(&module_dir)
            .arg(case)
            .current_dir(dir),
        "python3",
        hint,
    ));
    assert!(
        lines.contains("NUMPY ok"),
        "numpy check of the Python module failed ({hint}): {:?}",
        lines
            .iter()
            .filter(|l| l.starts_with("NUMPY"))
            .collect::<Vec<_>>()
    );
    let errors: Vec<_> = lines.iter().filter(|l| l.starts_with("ERROR")).collect();
    assert!(errors.is_empty(), "Python module: {errors:?}");
    lines
}

// --- JSON ---

/// Problems found on the JSON side, one line each.
#[derive(Default)]
struct JsonProblems(Vec<String>);

impl JsonProblems {
    /// Records `what` unless `ok`.
    fn that(&mut self, ok: bool, what: String) {
        if !ok {
            self.0.push(format!("JSON: {what}"));
        }
    }
}

fn json_side(layouts: &[PayloadLayout]) -> Vec<String> {
    let path = interfaces_dir().join("pipesph-coupling-v1.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let json: Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not valid JSON: {e}", path.display()));
    let mut check = JsonProblems::default();
    check.that(
        json["schema_major"] == pipesph_interfaces::SCHEMA_MAJOR
            && json["schema_minor"] == pipesph_interfaces::SCHEMA_MINOR,
        "schema_major/schema_minor".into(),
    );
    check.that(
        json["iceoryx2"]["version"] == ICEORYX2_VERSION,
        format!("iceoryx2.version is not {ICEORYX2_VERSION}"),
    );

    json_structs(&json, layouts, &mut check);
    json_enums_and_constants(&json, &mut check);
    json_services(&json, layouts, &mut check);
    check.0
}

/// The structs: names, type names, sizes, alignments, and every field's type, shape, offset,
/// size, description and unit.
fn json_structs(json: &Value, layouts: &[PayloadLayout], check: &mut JsonProblems) {
    let structs = json["structs"].as_array().cloned().unwrap_or_default();
    let names: Vec<_> = structs.iter().map(|s| s["name"].clone()).collect();
    let expected: Vec<Value> = layouts.iter().map(|l| l.name.into()).collect();
    check.that(
        names == expected,
        format!("structs {names:?}, expected {expected:?}"),
    );
    for l in layouts {
        let Some(s) = structs.iter().find(|s| s["name"] == l.name) else {
            continue;
        };
        let n = l.name;
        check.that(s["type_name"] == l.type_name, format!("{n}.type_name"));
        check.that(
            json["type_names"][n] == l.type_name,
            format!("type_names.{n}"),
        );
        check.that(s["c_name"] == l.type_name, format!("{n}.c_name"));
        check.that(s["python_name"] == n, format!("{n}.python_name"));
        check.that(s["size"] == l.size, format!("{n}.size is not {}", l.size));
        check.that(
            s["align"] == l.align,
            format!("{n}.align is not {}", l.align),
        );
        check.that(
            s["description"].as_str().is_some_and(|d| !d.is_empty()),
            format!("{n}.description"),
        );
        let fields = s["fields"].as_array().cloned().unwrap_or_default();
        check.that(
            fields.len() == l.fields.len(),
            format!("{n} has {} fields, Rust {}", fields.len(), l.fields.len()),
        );
        for (jf, f) in fields.iter().zip(l.fields) {
            let at = format!("{n}.{}", f.name);
            let (elem, shape) = split_type(f.rust_type);
            let count: usize = shape.iter().product();
            check.that(
                jf["name"] == f.name,
                format!("{at}: name is {}", jf["name"]),
            );
            check.that(
                jf["type"] == elem.as_str(),
                format!("{at}.type is not {elem}"),
            );
            check.that(
                jf["shape"] == serde_json::json!(shape),
                format!("{at}.shape is not {shape:?}"),
            );
            check.that(jf["count"] == count, format!("{at}.count is not {count}"));
            check.that(
                jf["offset"] == f.offset,
                format!("{at}.offset is not {}", f.offset),
            );
            check.that(jf["size"] == f.size, format!("{at}.size is not {}", f.size));
            check.that(
                jf["description"].as_str().is_some_and(|d| !d.is_empty()),
                format!("{at}.description"),
            );
            let unit = jf["unit"].as_str().unwrap_or("missing");
            match unit_from_name(f.name) {
                Some(expected) => check.that(
                    unit == expected,
                    format!("{at}.unit {unit:?}, the name says {expected:?}"),
                ),
                None => check.that(
                    ["", "1", "1 or m (coord_kind)"].contains(&unit),
                    format!("{at}.unit {unit:?} but the name has no unit suffix"),
                ),
            }
        }
    }
}

/// The enums, the numeric constants and the strings.
fn json_enums_and_constants(json: &Value, check: &mut JsonProblems) {
    let enums = json["enums"].as_object().cloned().unwrap_or_default();
    let groups: BTreeSet<&str> = enums.keys().map(String::as_str).collect();
    let rust_groups: BTreeSet<&str> = ENUMS.iter().map(|(g, _)| *g).collect();
    check.that(groups == rust_groups, format!("enum groups {groups:?}"));
    for (group, values) in ENUMS {
        let jv = &enums.get(*group).cloned().unwrap_or_default()["values"];
        let keys: BTreeSet<String> = jv
            .as_object()
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default();
        let rust_keys: BTreeSet<String> = values.iter().map(|(n, _)| n.to_string()).collect();
        check.that(keys == rust_keys, format!("enums.{group} names {keys:?}"));
        for (name, value) in *values {
            check.that(
                jv[name]["value"] == *value,
                format!("enums.{group}.{name} is not {value}"),
            );
        }
    }
    let numbers: Vec<(&str, Value)> = NUMBERS.iter().map(|&(n, v)| (n, v.into())).collect();
    let texts: Vec<(&str, Value)> = STRINGS.iter().map(|&(n, v)| (n, v.into())).collect();
    for (section, expected) in [("constants", numbers), ("strings", texts)] {
        let table = json[section].as_object().cloned().unwrap_or_default();
        check.that(
            table.len() == expected.len(),
            format!("{} {section}, Rust {}", table.len(), expected.len()),
        );
        for (name, value) in expected {
            let got = table.get(name).map_or(&Value::Null, |c| &c["value"]);
            // Numbers compare as f64: the JSON writes 120 where Rust has 120.0.
            let same = match (got.as_f64(), value.as_f64()) {
                (Some(a), Some(b)) => a == b,
                _ => *got == value,
            };
            check.that(same, format!("{section}.{name} is {got}, Rust {value}"));
        }
    }
}

/// The services (every channel, known types) and the constants their QoS, timeouts and
/// validation name.
fn json_services(json: &Value, layouts: &[PayloadLayout], check: &mut JsonProblems) {
    let constants = json["constants"].as_object().cloned().unwrap_or_default();

    let services = json["services"].as_array().cloned().unwrap_or_default();
    let channels: Vec<_> = services.iter().map(|s| s["channel"].clone()).collect();
    let rust_channels: Vec<Value> = Channel::ALL.iter().map(|c| c.path().into()).collect();
    check.that(
        channels == rust_channels,
        format!("service channels {channels:?}"),
    );
    for s in &services {
        for key in ["payload", "user_header", "request", "response"] {
            if let Some(t) = s[key].as_str() {
                check.that(
                    layouts.iter().any(|l| l.name == t),
                    format!("service {}: {key} {t} is no struct", s["channel"]),
                );
            }
        }
    }
    let mut referenced = Vec::new();
    collect_constant_refs(&json["services"], &mut referenced);
    collect_constant_refs(&json["timeouts"], &mut referenced);
    collect_constant_refs(&json["validation"], &mut referenced);
    for name in referenced {
        check.that(
            constants.contains_key(&name),
            format!("{name} is referenced but not a constant"),
        );
    }
}

/// Every string value that names a constant (`QOS_*`, `TIMEOUT_*`, `*_TOLERANCE`).
fn collect_constant_refs(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::String(s)
            if s.starts_with("QOS_") || s.starts_with("TIMEOUT_") || s.ends_with("_TOLERANCE") =>
        {
            out.push(s.clone())
        }
        Value::Array(a) => a.iter().for_each(|x| collect_constant_refs(x, out)),
        Value::Object(o) => o.values().for_each(|x| collect_constant_refs(x, out)),
        _ => {}
    }
}

#[test]
fn rust_c_python_and_json_agree() {
    let layouts = all_layouts();
    let dir = common::unique_dir("coupling-layout", "bindings");
    std::fs::create_dir_all(&dir).unwrap();
    let mut problems = Vec::new();

    let mut c_expected = layout_lines(&layouts, false);
    c_expected.extend(constant_lines());
    problems.extend(diff("C header", &c_expected, &c_side(&layouts, &dir)));

    let case = "layout_case";
    let mut py_expected = layout_lines(&layouts, true);
    py_expected.extend(constant_lines());
    py_expected.insert("NUMPY ok".into());
    for channel in Channel::ALL {
        py_expected.insert(format!(
            "SN {} {}",
            channel.path(),
            service_name(case, channel).unwrap()
        ));
    }
    problems.extend(diff(
        "Python module",
        &py_expected,
        &python_side(&dir, case),
    ));

    problems.extend(json_side(&layouts));
    let _ = std::fs::remove_dir_all(&dir);
    assert_no_problems(problems);
}

/// The crate pins iceoryx2 exactly, at the version the bindings name, and the lock file has it.
#[test]
fn iceoryx2_is_pinned_exactly() {
    let manifest = std::fs::read_to_string(interfaces_dir().join("Cargo.toml")).unwrap();
    let pin = format!("iceoryx2 = \"={ICEORYX2_VERSION}\"");
    assert!(
        manifest.lines().any(|l| l.trim() == pin),
        "interfaces/Cargo.toml must depend on `{pin}`"
    );
    let deps: Vec<&str> = manifest
        .split("[dependencies]")
        .nth(1)
        .unwrap_or("")
        .split("\n[")
        .next()
        .unwrap_or("")
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    assert_eq!(deps, [pin.as_str()], "iceoryx2 must be the only dependency");
    let lock = std::fs::read_to_string(common::repo().join("Cargo.lock")).unwrap();
    let versions: BTreeMap<_, _> = lock
        .split("[[package]]")
        .filter_map(|p| {
            let name = p.lines().find_map(|l| l.strip_prefix("name = "))?;
            let version = p.lines().find_map(|l| l.strip_prefix("version = "))?;
            Some((name.trim_matches('"'), version.trim_matches('"')))
        })
        .collect();
    assert_eq!(versions.get("iceoryx2"), Some(&ICEORYX2_VERSION));
}

/// The protocol document's tables state the same layouts: its summary table (size, alignment,
/// type name) and, under each struct's heading, one row per field with its offset.
#[test]
fn readme_tables_match_the_layouts() {
    let readme = std::fs::read_to_string(interfaces_dir().join("README.md")).unwrap();
    let mut problems = Vec::new();
    for l in all_layouts() {
        let summary = format!(
            "| `{}` | `{}` | {} | {} |",
            l.name, l.type_name, l.size, l.align
        );
        if !readme.lines().any(|line| line.starts_with(&summary)) {
            problems.push(format!("README: no summary row `{summary}`"));
        }
        let heading = format!(
            "### `{}` — `{}`, {} bytes, align {}",
            l.name, l.type_name, l.size, l.align
        );
        let Some(section) = readme.split(&heading).nth(1) else {
            problems.push(format!("README: no heading `{heading}`"));
            continue;
        };
        let rows: Vec<(usize, String)> = section
            .split("\n#")
            .next()
            .unwrap_or("")
            .lines()
            .filter_map(|line| {
                let cells: Vec<&str> = line.split('|').map(str::trim).collect();
                let offset = cells.get(1)?.parse().ok()?;
                Some((offset, cells.get(2)?.trim_matches('`').to_owned()))
            })
            .collect();
        let expected: Vec<(usize, String)> = l
            .fields
            .iter()
            .map(|f| (f.offset, f.name.to_owned()))
            .collect();
        if rows != expected {
            problems.push(format!(
                "README: {} field rows {rows:?}, expected {expected:?}",
                l.name
            ));
        }
    }
    assert_no_problems(problems);
}

/// Every payload declares no implicit padding: the fields tile the struct.
#[test]
fn payloads_have_no_implicit_padding() {
    for l in all_layouts() {
        let mut end = 0;
        for f in l.fields {
            assert_eq!(f.offset, end, "{}: padding before {}", l.name, f.name);
            end += f.size;
        }
        assert_eq!(end, l.size, "{}: tail padding", l.name);
    }
}
