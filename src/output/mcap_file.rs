//! `run.mcap` for Foxglove: every frame as a `foxglove.PointCloud` (protobuf, the schema of the `foxglove`
//! crate) on [`PARTICLES`], every series row as a JSON object (schema: JSON Schema with every column) on
//! [`SERIES`], and a metadata record `ringsph` saying how time is scaled. Chunks are zstd-compressed.
//!
//! Time: [`NS_PER_SIMULATED_S`] nanoseconds of log time per second of simulated time, i.e. 1 us of
//! simulated time is 1 s of recording, so that Foxglove's timeline plays a run at a watchable pace; the
//! true simulated time is the `t_s` of each series message.
//!
//! The file grows as `.run.mcap.partial` during the run (flushed after every frame) and is renamed to
//! `run.mcap` when finished.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Write as _};
use std::path::{Path, PathBuf};

use foxglove::messages::{packed_element_field::NumericType, PackedElementField, PointCloud, Pose, Quaternion, Timestamp, Vector3};
use foxglove::Encode as _;

use super::frames::{Frame, Mark, FIELDS, POINT_LEN};
use crate::scene::Scene;

/// The point cloud topic.
pub const PARTICLES: &str = "/particles";
/// The series topic.
pub const SERIES: &str = "/series";
/// The name of the series' JSON schema.
pub const SERIES_SCHEMA: &str = "ringsph.SeriesRow";
/// Log time [ns] per simulated second: 1 us simulated = 1 s of recording.
pub const NS_PER_SIMULATED_S: f64 = 1e15;
/// The frame of reference of the point clouds (positions in metres).
pub const FRAME_ID: &str = "world";

const PARTIAL: &str = ".run.mcap.partial";
const REBUILT: &str = ".run.mcap.rebuilt";

/// The log time [ns] of simulated time `t` [s].
pub fn log_time(t: f64) -> u64 {
    (t * NS_PER_SIMULATED_S).round().max(0.0) as u64
}

fn mcap_err(e: ::mcap::McapError) -> io::Error {
    io::Error::other(format!("run.mcap: {e}"))
}

/// An open recording (see the module doc).
pub struct McapRecording {
    dir: PathBuf,
    writer: ::mcap::Writer<BufWriter<File>>,
    header: Vec<String>,
    particles: u16,
    series: u16,
    /// Messages written per channel (each message's sequence number).
    sequence: [u32; 2],
}

impl McapRecording {
    /// Starts `.run.mcap.partial` in `dir`, with its schemas, channels and metadata.
    pub fn create(dir: &Path, scene: &Scene, frame_every: f64, header: &[&str]) -> io::Result<McapRecording> {
        Self::open(dir, PARTIAL, scene, frame_every, header)
    }

    /// The recording of a run resumed at `mark`: the first `mark.frames` frames and `mark.rows` series rows
    /// of the existing recording in `dir` (`.run.mcap.partial` if there is one, read up to where it is readable:
    /// it is the newest; else `run.mcap`; else none), then whatever comes next. The finished run.mcap, if
    /// any, stays until [`McapRecording::finish`] replaces it.
    pub fn resume(dir: &Path, scene: &Scene, frame_every: f64, header: &[&str], mark: Mark) -> io::Result<McapRecording> {
        let bytes = match std::fs::read(dir.join(PARTIAL)) {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::NotFound => match std::fs::read(dir.join("run.mcap")) {
                Ok(b) => b,
                Err(e) if e.kind() == io::ErrorKind::NotFound => vec![],
                Err(e) => return Err(e),
            },
            Err(e) => return Err(e),
        };
        let mut rec = Self::open(dir, REBUILT, scene, frame_every, header)?;
        let mut left = [mark.frames, mark.rows];
        if !bytes.is_empty() {
            let stream = ::mcap::MessageStream::new_with_options(&bytes, ::mcap::read::Options::IgnoreEndMagic.into()).map_err(mcap_err)?;
            // A partial file ends in an unfinished chunk or record: keep what reads before it.
            for m in stream.map_while(Result::ok) {
                let k = match m.channel.topic.as_str() {
                    PARTICLES => 0,
                    SERIES => 1,
                    _ => continue,
                };
                if left[k] > 0 {
                    left[k] -= 1;
                    rec.write(k, m.log_time, &m.data)?;
                }
            }
        }
        rec.flush()?;
        std::fs::rename(dir.join(REBUILT), dir.join(PARTIAL))?;
        Ok(rec)
    }

    fn open(dir: &Path, name: &str, scene: &Scene, frame_every: f64, header: &[&str]) -> io::Result<McapRecording> {
        let file = BufWriter::new(File::create(dir.join(name))?);
        let opts = ::mcap::WriteOptions::new().compression(Some(::mcap::Compression::Zstd)).compression_threads(0).library(format!("ringsph {}", env!("CARGO_PKG_VERSION")));
        let mut writer = opts.create(file).map_err(mcap_err)?;
        let schema = PointCloud::get_schema().expect("foxglove.PointCloud has a schema");
        let cloud = writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(mcap_err)?;
        let particles = writer.add_channel(cloud, PARTICLES, &PointCloud::get_message_encoding(), &BTreeMap::new()).map_err(mcap_err)?;
        let row = writer.add_schema(SERIES_SCHEMA, "jsonschema", series_schema(header).as_bytes()).map_err(mcap_err)?;
        let series = writer.add_channel(row, SERIES, "json", &BTreeMap::new()).map_err(mcap_err)?;
        let metadata = BTreeMap::from([
            ("case".to_string(), scene.name.clone()),
            ("particles".to_string(), scene.len().to_string()),
            ("frame_every_s".to_string(), format!("{frame_every:e}")),
            ("log_time_ns_per_simulated_s".to_string(), format!("{NS_PER_SIMULATED_S:e}")),
            ("time_scale".to_string(), "1 s of log time = 1 us of simulated time; the series' t_s is the simulated time [s]".to_string()),
            ("position_unit".to_string(), "m".to_string()),
        ]);
        writer.write_metadata(&::mcap::records::Metadata { name: "ringsph".into(), metadata }).map_err(mcap_err)?;
        Ok(McapRecording { dir: dir.to_path_buf(), writer, header: header.iter().map(|s| s.to_string()).collect(), particles, series, sequence: [0; 2] })
    }

    fn write(&mut self, k: usize, log_time: u64, data: &[u8]) -> io::Result<()> {
        let header = ::mcap::records::MessageHeader {
            channel_id: [self.particles, self.series][k],
            sequence: self.sequence[k],
            log_time,
            publish_time: log_time,
        };
        self.sequence[k] += 1;
        self.writer.write_to_known_channel(&header, data).map_err(mcap_err)
    }

    /// A series row (values in the header's order) as a JSON object; NaN as null.
    pub fn series(&mut self, values: &[f64]) -> io::Result<()> {
        let row: serde_json::Map<String, serde_json::Value> = self.header.iter().cloned().zip(values.iter().map(|&v| serde_json::Value::from(v))).collect();
        let json = serde_json::to_vec(&row).expect("serialisable row");
        self.write(1, log_time(values[0]), &json)
    }

    /// A frame as a point cloud; then the file is flushed.
    pub fn frame(&mut self, frame: &Frame) -> io::Result<()> {
        self.write(0, log_time(frame.time), frame.message())?;
        self.flush()
    }

    /// Ends the current chunk and flushes the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.writer.flush().map_err(mcap_err)
    }

    /// Writes the summary and renames the file to `run.mcap`.
    pub fn finish(mut self) -> io::Result<()> {
        self.writer.finish().map_err(mcap_err)?;
        let mut file = self.writer.into_inner();
        file.flush()?;
        file.get_ref().sync_all()?;
        std::fs::rename(self.dir.join(PARTIAL), self.dir.join("run.mcap"))
    }
}

/// The start of the foxglove.PointCloud message of a frame at simulated time `t` [s] whose points take
/// `bytes` (of [`POINT_LEN`] little-endian f32 each), with room for them: the message's fields 1-5 and the
/// key and length of field 6 (`data`), so that the points, appended, end the message. This is prost's own
/// encoding of the message, which writes the fields in tag order and `data` (tag 6) last.
pub fn cloud_head(t: f64, bytes: usize) -> Vec<u8> {
    let names = ["x", "y", "z"].into_iter().chain(FIELDS);
    let fields = names
        .enumerate()
        .map(|(k, name)| PackedElementField { name: name.into(), offset: 4 * k as u32, r#type: NumericType::Float32 as i32 })
        .collect();
    let ns = log_time(t);
    let cloud = PointCloud {
        timestamp: Some(Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)),
        frame_id: FRAME_ID.into(),
        pose: Some(Pose { position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) }),
        point_stride: (4 * POINT_LEN) as u32,
        fields,
        data: Default::default(),
    };
    let mut head = Vec::with_capacity(cloud.encoded_len().unwrap_or(0) + 11 + bytes);
    cloud.encode(&mut head).expect("a Vec takes any message");
    // Field 6, length-delimited (wire type 2), then the length as a varint.
    head.push(6 << 3 | 2);
    let mut len = bytes as u64;
    while len >= 0x80 {
        head.push((len as u8 & 0x7f) | 0x80);
        len >>= 7;
    }
    head.push(len as u8);
    head
}

/// The JSON Schema of a series row: an object with every column as a number (null for NaN).
fn series_schema(header: &[&str]) -> String {
    let properties: serde_json::Map<String, serde_json::Value> =
        header.iter().map(|h| (h.to_string(), serde_json::json!({ "type": ["number", "null"] }))).collect();
    serde_json::json!({ "title": "ringsph series row (t_s: simulated time [s])", "type": "object", "properties": properties }).to_string()
}
