//! XDMF temporal collection over the per-snapshot H5Part files.
//!
//! `DIR/particles.xmf` is what ParaView should open (XDMF2 reader,
//! `vtkXdmfReader`): unlike the H5Part reader, it reliably reports the true
//! simulation times. The file is a small XML index; the particle data stays in
//! the HDF5 snapshot files written by `snapshot.rs`, referenced by relative
//! path (`particles/particles_000003.h5part:/Step#0/x`).
//!
//! # Layout
//!
//! ```text
//! <Xdmf Version="3.0">
//!  <Domain>
//!   <Grid Name="particles" GridType="Collection" CollectionType="Temporal">
//!    <Grid Name="particles_000003" GridType="Uniform">   one per snapshot file
//!     <Time Value="..."/>                               17 significant digits
//!     <Topology TopologyType="Polyvertex" NumberOfElements="N" NodesPerElement="1"/>
//!     <Geometry GeometryType="X_Y_Z">                   x, y, z (f64)
//!     <Attribute Name="velocity" AttributeType="Vector"> JOIN($0, $1, $2) of vel_*
//!     <Attribute Name="rho">                            Float/8
//!     <Attribute Name="p|mass">                         Float/4
//!     <Attribute Name="phase|kind">                     UChar/1
//!     <Attribute Name="id">                             Int/8
//! ```
//!
//! * 2D: `GeometryType="X_Y"` from the `x` and `y` datasets. It is part of the
//!   XDMF2 model and `vtkXdmfHeavyData::ReadPoints` accepts it. Checked with
//!   `vtkXdmfReader` (VTK 9.7 wheel): points get z = 0, and the velocity,
//!   `JOIN($0, $1)`, arrives as a 3-component vector with a zero third
//!   component.
//! * Checked with `vtkXdmfReader` in 3D as well: true times, one
//!   `VTK_POLY_VERTEX` cell per point, `velocity` (3 floats), `rho`, `p`,
//!   `mass` (float), `phase`, `kind` (unsigned char), `id` (64-bit `long`),
//!   coordinates and ids bit-identical to the HDF5 files.
//! * An empty snapshot (`n = 0`) keeps the full grid with `Dimensions="0"`.
//!   VTK's XDMF2 reader logs "Error in Update() of Geometry" for it but
//!   returns an empty dataset and reads the other time steps normally;
//!   dropping the Geometry element instead makes that reader segfault.
//! * Ids are declared `NumberType="Int" Precision="8"`: `UInt`/8 becomes a VTK
//!   `unsigned int` and saturates ids >= 2^32.
//! * The number of particles may differ from one grid to the next (inflow and
//!   outflow), so every grid carries its own `NumberOfElements`.
//! * File names are XML-escaped. A `:` in a file name is rejected, because XDMF
//!   separates the HDF5 file from the dataset path with the first `:`.
//!
//! # Crash safety
//!
//! The index is rewritten in full after each snapshot: written to a hidden
//! temporary file in the same directory, fsynced, renamed over `particles.xmf`,
//! then the directory is fsynced. ParaView reloading while the solver runs
//! sees the previous or the new index, never a half-written XML file.

use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::Path;

/// HDF5 group holding the particle datasets in each snapshot file.
const STEP_GROUP: &str = "Step#0";

/// One entry of the temporal collection: the snapshot file name relative to the .xmf's folder (e.g. "particles/particles_000003.h5part"), its time, particle count and dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct XdmfEntry {
    /// Snapshot file, relative to the folder of the `.xmf` file.
    pub file: String,
    /// Simulation time, s (must equal the file's `TimeValue`).
    pub time_s: f64,
    /// Number of particles in the file.
    pub n_particles: usize,
    /// Spatial dimension, 2 or 3.
    pub dimension: u32,
}

/// Rewrites `path` (e.g. DIR/particles.xmf) atomically (tmp + rename) listing all entries.
///
/// Fails with [`io::ErrorKind::InvalidInput`] (and leaves `path` untouched)
/// for a dimension other than 2 or 3, a non-finite time, or a file name that
/// is empty or contains `:`.
pub fn write_xdmf(path: &Path, entries: &[XdmfEntry]) -> io::Result<()> {
    let xml = render(entries).map_err(|message| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: {message}", path.display()),
        )
    })?;
    write_atomically(path, xml.as_bytes())
}

/// Reads back the entries of an index written by [`write_xdmf`] (file, time, particle count
/// and dimension of every snapshot, in order).
///
/// This is a reader for our own layout, not a general XDMF parser. Fails with
/// [`io::ErrorKind::InvalidData`], naming `path` and the entry, for a grid that lacks one of
/// those values.
pub fn read_xdmf(path: &Path) -> io::Result<Vec<XdmfEntry>> {
    let with_path = |kind: io::ErrorKind, message: String| {
        io::Error::new(kind, format!("{}: {message}", path.display()))
    };
    let xml = fs::read_to_string(path).map_err(|e| with_path(e.kind(), e.to_string()))?;
    parse(&xml).map_err(|message| with_path(io::ErrorKind::InvalidData, message))
}

/// The entries of the XML text [`render`] writes.
fn parse(xml: &str) -> Result<Vec<XdmfEntry>, String> {
    let mut entries = Vec::new();
    for grid in xml.split("<Grid ").skip(1) {
        let tag = grid.split('>').next().unwrap_or_default();
        if !tag.contains("GridType=\"Uniform\"") {
            continue;
        }
        let k = entries.len();
        let value = |key: &str| {
            quoted_after(grid, key).ok_or_else(|| format!("grid {k} has no {key}\"...\""))
        };
        let number = |key: &str| {
            let v = value(key)?;
            v.parse::<f64>()
                .map_err(|e| format!("grid {k}: {key}\"{v}\" is not a number: {e}"))
        };
        let time_s = number("<Time Value=")?;
        let n = value("NumberOfElements=")?;
        let n_particles = n
            .parse()
            .map_err(|e| format!("grid {k}: NumberOfElements=\"{n}\": {e}"))?;
        let dimension = match value("GeometryType=")? {
            "X_Y" => 2,
            "X_Y_Z" => 3,
            g => return Err(format!("grid {k}: unknown GeometryType \"{g}\"")),
        };
        let item = grid
            .split_once("Format=\"HDF\">")
            .and_then(|(_, rest)| rest.split_once(':'))
            .map(|(file, _)| unescape(file))
            .ok_or_else(|| format!("grid {k} has no HDF data item"))?;
        entries.push(XdmfEntry {
            file: item,
            time_s,
            n_particles,
            dimension,
        });
    }
    Ok(entries)
}

/// The text between the quotes that follow the first `key` in `s` (`key` ends with `=`).
fn quoted_after<'a>(s: &'a str, key: &str) -> Option<&'a str> {
    let rest = &s[s.find(key)? + key.len()..];
    let rest = rest.strip_prefix('"')?;
    rest.split_once('"').map(|(v, _)| v)
}

/// Undoes [`escape`].
fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Builds the XML text of the index.
fn render(entries: &[XdmfEntry]) -> Result<String, String> {
    let mut out = String::with_capacity(512 + entries.len() * 2048);
    out.push_str("<?xml version=\"1.0\" ?>\n");
    out.push_str("<Xdmf Version=\"3.0\">\n <Domain>\n");
    out.push_str(
        "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
    );
    for (k, e) in entries.iter().enumerate() {
        render_grid(&mut out, e).map_err(|m| format!("entry {k} ({:?}): {m}", e.file))?;
    }
    out.push_str("  </Grid>\n </Domain>\n</Xdmf>\n");
    Ok(out)
}

fn render_grid(out: &mut String, e: &XdmfEntry) -> Result<(), String> {
    let dim = e.dimension as usize;
    if dim != 2 && dim != 3 {
        return Err(format!("dimension must be 2 or 3, got {}", e.dimension));
    }
    if !e.time_s.is_finite() {
        return Err(format!("time must be finite, got {}", e.time_s));
    }
    if e.file.is_empty() || e.file.contains(':') {
        return Err("file name must be non-empty and must not contain ':'".to_owned());
    }
    let n = e.n_particles;
    let file = escape(&e.file);
    let stem = e
        .file
        .rsplit(['/', '\\'])
        .next()
        .unwrap_or(&e.file)
        .trim_end_matches(".h5part");
    let item = |out: &mut String, indent: &str, name: &str, ty: &str, prec: u32| {
        // `fmt::Write` for `String` cannot fail.
        let _ = writeln!(
            out,
            "{indent}<DataItem Dimensions=\"{n}\" NumberType=\"{ty}\" Precision=\"{prec}\" \
             Format=\"HDF\">{file}:/{STEP_GROUP}/{name}</DataItem>"
        );
    };
    let scalar = |out: &mut String, name: &str, ty: &str, prec: u32| {
        let _ = writeln!(
            out,
            "    <Attribute Name=\"{name}\" AttributeType=\"Scalar\" Center=\"Node\">"
        );
        item(out, "     ", name, ty, prec);
        out.push_str("    </Attribute>\n");
    };

    let _ = writeln!(
        out,
        "   <Grid Name=\"{}\" GridType=\"Uniform\">",
        escape(stem)
    );
    let _ = writeln!(out, "    <Time Value=\"{}\"/>", format_time(e.time_s));
    let _ = writeln!(
        out,
        "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\" NodesPerElement=\"1\"/>"
    );
    let geometry = if dim == 3 { "X_Y_Z" } else { "X_Y" };
    let _ = writeln!(out, "    <Geometry GeometryType=\"{geometry}\">");
    for axis in ["x", "y", "z"].iter().take(dim) {
        item(out, "     ", axis, "Float", 8);
    }
    out.push_str("    </Geometry>\n");

    out.push_str("    <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n");
    let args: Vec<String> = (0..dim).map(|k| format!("${k}")).collect();
    let _ = writeln!(
        out,
        "     <DataItem ItemType=\"Function\" Function=\"JOIN({})\" Dimensions=\"{n} {dim}\">",
        args.join(", ")
    );
    for k in 0..dim {
        item(out, "      ", &format!("vel_{k}"), "Float", 4);
    }
    out.push_str("     </DataItem>\n    </Attribute>\n");

    scalar(out, "rho", "Float", 8);
    scalar(out, "p", "Float", 4);
    scalar(out, "mass", "Float", 4);
    scalar(out, "phase", "UChar", 1);
    scalar(out, "kind", "UChar", 1);
    scalar(out, "id", "Int", 8);
    out.push_str("   </Grid>\n");
    Ok(())
}

/// Formats a time with 17 significant digits (exact `f64` round trip).
fn format_time(t: f64) -> String {
    format!("{t:.16e}")
}

/// Escapes the five XML special characters for text and attribute values.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// [`crate::io::write_atomic`] with the error message naming `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    crate::io::write_atomic(path, bytes)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn test_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("pipesph_xdmf_{name}_{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entry(i: usize, t: f64, n: usize, dim: u32) -> XdmfEntry {
        XdmfEntry {
            file: format!("particles/particles_{i:06}.h5part"),
            time_s: t,
            n_particles: n,
            dimension: dim,
        }
    }

    #[test]
    fn three_d_layout() {
        let xml = render(&[entry(0, 0.0, 1010, 3), entry(1, 0.01, 1012, 3)]).unwrap();
        assert!(xml.starts_with("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">"));
        assert!(xml.contains(
            "<Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">"
        ));
        assert_eq!(xml.matches("GridType=\"Uniform\"").count(), 2);
        assert!(xml.contains("<Time Value=\"1.0000000000000000e-2\"/>"));
        assert!(xml.contains("<Time Value=\"0.0000000000000000e0\"/>"));
        assert!(xml.contains(
            "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"1012\" NodesPerElement=\"1\"/>"
        ));
        assert!(xml.contains("<Geometry GeometryType=\"X_Y_Z\">"));
        assert!(xml.contains(
            "<DataItem Dimensions=\"1010\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">\
             particles/particles_000000.h5part:/Step#0/z</DataItem>"
        ));
        assert!(xml.contains("Function=\"JOIN($0, $1, $2)\" Dimensions=\"1012 3\""));
        assert!(xml.contains(
            "Precision=\"4\" Format=\"HDF\">particles/particles_000001.h5part:/Step#0/vel_2<"
        ));
        assert!(xml.contains("NumberType=\"UChar\" Precision=\"1\" Format=\"HDF\">particles/particles_000001.h5part:/Step#0/kind<"));
        assert!(xml.contains("NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">particles/particles_000001.h5part:/Step#0/id<"));
        for name in ["velocity", "rho", "p", "mass", "phase", "kind", "id"] {
            assert_eq!(
                xml.matches(&format!("Attribute Name=\"{name}\"")).count(),
                2
            );
        }
    }

    #[test]
    fn two_d_layout() {
        let xml = render(&[entry(3, 1.5, 7, 2)]).unwrap();
        assert!(xml.contains("<Geometry GeometryType=\"X_Y\">"));
        assert!(!xml.contains("/z<"));
        assert!(!xml.contains("vel_2"));
        assert!(xml.contains("Function=\"JOIN($0, $1)\" Dimensions=\"7 2\""));
    }

    #[test]
    fn time_round_trips_exactly() {
        for t in [0.1 + 0.2, 1.0 / 3.0, 1.0e-300, 12_345.678_901_234_567, -0.0] {
            let s = format_time(t);
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), t.to_bits(), "{s}");
            let mantissa = s.split('e').next().unwrap();
            let digits = mantissa.chars().filter(char::is_ascii_digit).count();
            assert_eq!(digits, 17, "{s}");
        }
    }

    #[test]
    fn escapes_file_names() {
        let mut e = entry(0, 0.0, 1, 3);
        e.file = "a&b/<c>'\"d.h5part".into();
        let xml = render(&[e]).unwrap();
        assert!(xml.contains("a&amp;b/&lt;c&gt;&apos;&quot;d.h5part:/Step#0/x<"));
        assert!(xml.contains("Name=\"&lt;c&gt;&apos;&quot;d\""));
        assert!(!xml.contains("a&b"));
    }

    #[test]
    fn empty_collection_and_empty_grid() {
        let xml = render(&[]).unwrap();
        assert!(xml.contains("CollectionType=\"Temporal\">\n  </Grid>"));
        let xml = render(&[entry(0, 0.0, 0, 3)]).unwrap();
        assert!(xml.contains("NumberOfElements=\"0\""));
    }

    #[test]
    fn index_reads_back() {
        let dir = test_dir("read_back");
        let path = dir.join("particles.xmf");
        let mut odd = entry(2, 1.0 / 3.0, 0, 3);
        odd.file = "a&b/<c>'\"d.h5part".into();
        let entries = vec![entry(0, 0.0, 1010, 2), entry(1, 0.1 + 0.2, 7, 2), odd];
        write_xdmf(&path, &entries).unwrap();
        assert_eq!(read_xdmf(&path).unwrap(), entries);
        write_xdmf(&path, &[]).unwrap();
        assert_eq!(read_xdmf(&path).unwrap(), []);

        let broken = render(&entries[..1])
            .unwrap()
            .replace("GeometryType=\"X_Y\"", "GeometryType=\"XY\"");
        fs::write(&path, broken).unwrap();
        let err = read_xdmf(&path).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        let msg = err.to_string();
        assert!(
            msg.contains("particles.xmf") && msg.contains("grid 0"),
            "{msg}"
        );
        let missing = read_xdmf(&dir.join("none.xmf")).unwrap_err();
        assert_eq!(missing.kind(), io::ErrorKind::NotFound);
        assert!(missing.to_string().contains("none.xmf"), "{missing}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rejects_bad_entries_without_touching_file() {
        let dir = test_dir("reject");
        let path = dir.join("particles.xmf");
        write_xdmf(&path, &[entry(0, 0.0, 5, 3)]).unwrap();
        let before = fs::read_to_string(&path).unwrap();
        let mut colon = entry(1, 1.0, 5, 3);
        colon.file = "C:particles.h5part".into();
        for bad in [entry(1, 1.0, 5, 1), entry(1, f64::NAN, 5, 3), colon] {
            let err = write_xdmf(&path, &[entry(0, 0.0, 5, 3), bad]).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
            assert!(err.to_string().contains("particles.xmf"), "{err}");
            assert!(err.to_string().contains("entry 1"), "{err}");
        }
        assert_eq!(fs::read_to_string(&path).unwrap(), before);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_rewrite_leaves_no_temporaries() {
        let dir = test_dir("rewrite");
        let path = dir.join("particles.xmf");
        let mut entries = Vec::new();
        for i in 0..5 {
            entries.push(entry(i, i as f64 * 0.01, 100 + i, 3));
            write_xdmf(&path, &entries).unwrap();
        }
        let xml = fs::read_to_string(&path).unwrap();
        assert_eq!(xml.matches("GridType=\"Uniform\"").count(), 5);
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("particles.xmf")]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_dir_is_an_error_naming_the_path() {
        let dir = test_dir("missing");
        let path = dir.join("no_such_subdir").join("particles.xmf");
        let err = write_xdmf(&path, &[]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::NotFound);
        assert!(err.to_string().contains("no_such_subdir"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
