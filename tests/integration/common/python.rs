//! The Python interpreter the tests run: one that has the packages of
//! `tests/py/requirements.txt`. The system `python3` when it has them; otherwise a virtual
//! environment under the target folder that the first test to ask for it creates (a file lock
//! keeps concurrent test binaries from building it twice). So the README's test command needs
//! nothing installed by hand beyond Python 3 itself.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// `PIPESPH_PYTHON` names an interpreter to use as it is (it must have the packages).
const PYTHON_ENV: &str = "PIPESPH_PYTHON";

fn requirements() -> PathBuf {
    super::repo()
        .join("tests")
        .join("py")
        .join("requirements.txt")
}

/// `name==version` pins from the requirements file.
fn pins() -> Vec<(String, String)> {
    let path = requirements();
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .map(|l| {
            let (name, version) = l
                .split_once("==")
                .unwrap_or_else(|| panic!("{}: `{l}` is not `name==version`", path.display()));
            (name.trim().to_string(), version.trim().to_string())
        })
        .collect()
}

/// True when `python` imports every pinned package at its pinned version.
fn has_pins(python: &Path) -> bool {
    let pins = pins();
    let checks: Vec<String> = pins
        .iter()
        .map(|(name, version)| {
            format!("assert importlib.metadata.version('{name}') == '{version}'")
        })
        .collect();
    let imports: Vec<String> = pins
        .iter()
        .map(|(name, _)| format!("import {name}"))
        .collect();
    let script = format!(
        "import importlib.metadata\n{}\n{}\n",
        imports.join("\n"),
        checks.join("\n")
    );
    Command::new(python)
        .args(["-c", &script])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn run_or_panic(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e} (is Python 3 installed?)"));
    assert!(
        out.status.success(),
        "{what} failed ({:?})\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Builds (once, under a lock) the virtual environment and returns its interpreter.
fn venv_python() -> PathBuf {
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
    let python = venv.join("bin").join("python");
    std::fs::create_dir_all(env!("CARGO_TARGET_TMPDIR")).expect("create the target tmp folder");
    let lock_path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-venv.lock");
    let lock = File::create(&lock_path)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", lock_path.display()));
    lock.lock()
        .unwrap_or_else(|e| panic!("cannot lock {}: {e}", lock_path.display()));
    if !has_pins(&python) {
        run_or_panic(
            Command::new("python3")
                .args(["-m", "venv", "--clear"])
                .arg(&venv),
            "python3 -m venv",
        );
        run_or_panic(
            Command::new(&python)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "--quiet",
                    "--disable-pip-version-check",
                    "-r",
                ])
                .arg(requirements()),
            "pip install -r tests/py/requirements.txt",
        );
        assert!(
            has_pins(&python),
            "{} still lacks the packages of {}",
            python.display(),
            requirements().display()
        );
    }
    python
}

/// The interpreter with the pinned packages (see the module doc).
pub fn python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        if let Some(given) = std::env::var_os(PYTHON_ENV) {
            let given = PathBuf::from(given);
            assert!(
                has_pins(&given),
                "{PYTHON_ENV}={} lacks the packages of {}",
                given.display(),
                requirements().display()
            );
            return given;
        }
        let system = PathBuf::from("python3");
        if has_pins(&system) {
            system
        } else {
            venv_python()
        }
    })
}
