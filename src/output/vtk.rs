//! ParaView files: each frame as a VTK XML UnstructuredGrid of vertex cells (`frames/NNNNNN.vtu`, arrays
//! inline as base64 binary with a UInt32 byte-count header, little-endian) and `run.pvd`, the Collection
//! listing every frame with its simulated time [s] as its timestep. Every file is written atomically.

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;


use super::frames::{Frame, FIELDS};
use super::{write_atomic, write_atomic_with};

/// The VTK cell type of a single point.
const VTK_VERTEX: u8 = 1;

/// One `<DataArray>` of binary data: base64 of the byte count (UInt32) followed by the bytes, encoded as it
/// is written (the 366k bar's frame is 20 MB of text: never held whole).
fn data_array(w: &mut impl Write, kind: &str, name: &str, components: usize, bytes: &[u8]) -> io::Result<()> {
    let name = if name.is_empty() { String::new() } else { format!(" Name=\"{name}\"") };
    write!(w, "        <DataArray type=\"{kind}\"{name} NumberOfComponents=\"{components}\" format=\"binary\">")?;
    {
        let mut b64 = base64::write::EncoderWriter::new(&mut *w, &base64::engine::general_purpose::STANDARD);
        b64.write_all(&(bytes.len() as u32).to_le_bytes())?;
        b64.write_all(bytes)?;
        b64.finish()?;
    }
    writeln!(w, "</DataArray>")
}

fn le_f32(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}

fn le_i32(values: impl Iterator<Item = i32>) -> Vec<u8> {
    values.flat_map(i32::to_le_bytes).collect()
}

/// Writes the VTU text of a frame to `w`: points, one vertex cell per point, and [`FIELDS`] as point data
/// (Float32).
pub fn write_vtu_to(w: &mut impl Write, frame: &Frame) -> io::Result<()> {
    let n = frame.len();
    w.write_all(b"<?xml version=\"1.0\"?>\n")?;
    w.write_all(b"<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n")?;
    w.write_all(b"  <UnstructuredGrid>\n")?;
    writeln!(w, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">")?;
    w.write_all(b"      <Points>\n")?;
    data_array(w, "Float32", "Points", 3, &le_f32(frame.points().flat_map(|p| [p[0], p[1], p[2]])))?;
    w.write_all(b"      </Points>\n      <Cells>\n")?;
    data_array(w, "Int32", "connectivity", 1, &le_i32(0..n as i32))?;
    data_array(w, "Int32", "offsets", 1, &le_i32(1..=n as i32))?;
    data_array(w, "UInt8", "types", 1, &vec![VTK_VERTEX; n])?;
    w.write_all(b"      </Cells>\n")?;
    writeln!(w, "      <PointData Scalars=\"{}\">", FIELDS[0])?;
    for (k, name) in FIELDS.iter().enumerate() {
        data_array(w, "Float32", name, 1, &le_f32(frame.points().map(|p| p[3 + k])))?;
    }
    w.write_all(b"      </PointData>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n")
}

/// Writes `dir/name` as the VTU of `frame`, streamed into the file.
pub fn write_vtu(dir: &Path, name: &str, frame: &Frame) -> io::Result<()> {
    write_atomic_with(dir, name, |w| write_vtu_to(w, frame))
}

/// Writes `dir/run.pvd` listing `frames` (`(time [s], file name under frames/)`).
pub fn write_pvd(dir: &Path, frames: &[(f64, String)]) -> io::Result<()> {
    let mut xml = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (t, name) in frames {
        let _ = writeln!(xml, "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"frames/{name}\"/>");
    }
    xml.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(dir, "run.pvd", xml.as_bytes())
}

/// The frames listed in `dir/run.pvd` as written by [`write_pvd`] (none if there is no run.pvd).
pub fn read_pvd(dir: &Path) -> io::Result<Vec<(f64, String)>> {
    let text = match std::fs::read_to_string(dir.join("run.pvd")) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(vec![]),
        Err(e) => return Err(e),
    };
    let bad = |line: &str| io::Error::new(io::ErrorKind::InvalidData, format!("run.pvd: unreadable entry {line}"));
    let attr = |line: &str, key: &str| -> Option<String> {
        let start = line.find(&format!(" {key}=\""))? + key.len() + 3;
        let len = line[start..].find('"')?;
        Some(line[start..start + len].to_string())
    };
    let mut frames = vec![];
    for line in text.lines().filter(|l| l.trim_start().starts_with("<DataSet")) {
        let t = attr(line, "timestep").and_then(|t| t.parse::<f64>().ok()).ok_or_else(|| bad(line))?;
        let file = attr(line, "file").and_then(|f| f.strip_prefix("frames/").map(str::to_string)).ok_or_else(|| bad(line))?;
        frames.push((t, file));
    }
    Ok(frames)
}
