//! The recordings of a run (issue 8): run.mcap read back with the mcap crate (channels, schemas, counts,
//! decoded point clouds and series rows), frames/*.vtu and run.pvd parsed and decoded, the last good frame
//! of a diverged run, resuming a recording, and a bad `output.frame_every`. Tiny bars (192 particles).

mod common;

use std::path::Path;
use std::sync::Arc;

use base64::Engine as _;
use foxglove::Decode as _;
use ringsph::config::Config;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, EngineKind};
use ringsph::output::frames::{Frame, Mark, Recorder, FIELDS, POINT_LEN};
use ringsph::output::mcap_file::{log_time, NS_PER_SIMULATED_S, PARTICLES, SERIES};
use ringsph::output::Summary;
use ringsph::run::{run, RunOptions};

use common::{mcap_messages as messages, Msg};

/// The coarse 6 mm bar-5k (dx = 0.25 mm: 192 particles) with `sets`, to 2 us, frames every 0.5 us.
fn config(sets: &[&str]) -> Config {
    let mut all = vec!["bar.dx=\"0.25 mm\"", "bar.length=\"6 mm\"", "model=model1", "numerics.preset=paper", "time.end=\"2 us\"", "output.frame_every=\"0.5 us\""];
    all.extend_from_slice(sets);
    Config::shipped("bar-5k", &all.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
}

fn run_in(cfg: &Config, name: &str) -> (Summary, std::path::PathBuf) {
    let out = common::scratch(name);
    let s = run(cfg, &RunOptions { engine: EngineKind::Cpu, out: out.clone(), steps: None, quiet: true }).unwrap();
    (s, out)
}

/// series.csv: header and rows.
fn series(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect())
}

fn on<'a>(msgs: &'a [Msg], topic: &'a str) -> impl Iterator<Item = &'a Msg> + 'a {
    msgs.iter().filter(move |m| m.0 == topic)
}

/// A `foxglove.PointCloud` message decoded into its time [ns] and points; checks its layout.
fn cloud(data: &[u8]) -> (u64, Vec<[f32; POINT_LEN]>) {
    let pc = foxglove::messages::PointCloud::decode(data).unwrap();
    assert_eq!(pc.frame_id, "world");
    assert_eq!(pc.point_stride as usize, 4 * POINT_LEN);
    let names: Vec<&str> = pc.fields.iter().map(|f| f.name.as_str()).collect();
    let expected: Vec<&str> = ["x", "y", "z"].into_iter().chain(FIELDS).collect();
    assert_eq!(names, expected);
    for (k, f) in pc.fields.iter().enumerate() {
        assert_eq!((f.offset as usize, f.r#type), (4 * k, foxglove::messages::packed_element_field::NumericType::Float32 as i32));
    }
    let ts = pc.timestamp.unwrap();
    let ns = ts.sec() as u64 * 1_000_000_000 + ts.nsec() as u64;
    let floats: Vec<f32> = pc.data.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
    (ns, floats.chunks_exact(POINT_LEN).map(|p| p.try_into().unwrap()).collect())
}

/// A decoded VTU frame: points, and the fields by name.
type Vtu = (Vec<[f32; 3]>, Vec<(String, Vec<f32>)>);

/// A VTU frame decoded, after checking cells and array headers.
fn vtu(path: &Path) -> Vtu {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let root = doc.root_element();
    assert_eq!((root.attribute("type"), root.attribute("byte_order"), root.attribute("header_type")), (Some("UnstructuredGrid"), Some("LittleEndian"), Some("UInt32")));
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    let n: usize = piece.attribute("NumberOfPoints").unwrap().parse().unwrap();
    assert_eq!(piece.attribute("NumberOfCells").unwrap().parse::<usize>().unwrap(), n);
    let decode = |node: roxmltree::Node| -> Vec<u8> {
        assert_eq!(node.attribute("format"), Some("binary"));
        let bytes = base64::engine::general_purpose::STANDARD.decode(node.text().unwrap().trim()).unwrap();
        let len = u32::from_le_bytes(bytes[..4].try_into().unwrap()) as usize;
        assert_eq!(len, bytes.len() - 4, "byte-count header");
        bytes[4..].to_vec()
    };
    let array = |parent: &str, name: &str| {
        let p = doc.descendants().find(|x| x.has_tag_name(parent)).unwrap();
        p.children().find(|x| x.has_tag_name("DataArray") && x.attribute("Name") == Some(name)).unwrap_or_else(|| panic!("no {name}"))
    };
    let f32s = |b: Vec<u8>| b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect::<Vec<f32>>();
    let i32s = |b: Vec<u8>| b.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect::<Vec<i32>>();
    assert_eq!(i32s(decode(array("Cells", "connectivity"))), (0..n as i32).collect::<Vec<_>>());
    assert_eq!(i32s(decode(array("Cells", "offsets"))), (1..=n as i32).collect::<Vec<_>>());
    assert_eq!(decode(array("Cells", "types")), vec![1u8; n], "VTK_VERTEX cells");
    let pts = array("Points", "Points");
    assert_eq!((pts.attribute("type"), pts.attribute("NumberOfComponents")), (Some("Float32"), Some("3")));
    let points: Vec<[f32; 3]> = f32s(decode(pts)).chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let fields = FIELDS.iter().map(|&f| (f.to_string(), f32s(decode(array("PointData", f))))).collect();
    (points, fields)
}

/// run.pvd: `(timestep, file)` of every data set.
fn pvd(dir: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(dir.join("run.pvd")).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert_eq!(doc.root_element().attribute("type"), Some("Collection"));
    doc.descendants().filter(|n| n.has_tag_name("DataSet")).map(|n| (n.attribute("timestep").unwrap().parse().unwrap(), n.attribute("file").unwrap().to_string())).collect()
}

/// The VTU of a frame equals the point cloud's points.
fn assert_vtu_is(path: &Path, points: &[[f32; POINT_LEN]]) {
    let (pos, fields) = vtu(path);
    assert_eq!(pos, points.iter().map(|p| [p[0], p[1], p[2]]).collect::<Vec<_>>(), "{}", path.display());
    for (k, (name, values)) in fields.iter().enumerate() {
        assert_eq!(values, &points.iter().map(|p| p[3 + k]).collect::<Vec<_>>(), "{name} of {}", path.display());
    }
}

#[test]
fn a_run_records_its_frames_and_rows_in_mcap_and_vtk() {
    let cfg = config(&[]);
    let (summary, dir) = run_in(&cfg, "rec-run");
    let (header, rows) = series(&dir);
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let msgs = messages(&bytes);

    // Schemas, encodings, counts, compression and the time scale from the file's summary.
    let sum = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut chans: Vec<(String, String, String, String)> =
        sum.channels.values().map(|c| { let s = c.schema.as_ref().unwrap(); (c.topic.clone(), c.message_encoding.clone(), s.name.clone(), s.encoding.clone()) }).collect();
    chans.sort();
    assert_eq!(chans, vec![
        (PARTICLES.into(), "protobuf".into(), "foxglove.PointCloud".into(), "protobuf".into()),
        (SERIES.into(), "json".into(), "ringsph.SeriesRow".into(), "jsonschema".into()),
    ]);
    let series_schema = sum.channels.values().find(|c| c.topic == SERIES).unwrap().schema.clone().unwrap();
    let schema: serde_json::Value = serde_json::from_slice(&series_schema.data).unwrap();
    for h in &header {
        assert!(schema["properties"][h].is_object(), "series schema lacks {h}");
    }
    assert!(sum.chunk_indexes.iter().all(|c| c.compression == "zstd"));
    let meta = sum.metadata_indexes.iter().map(|i| mcap::read::metadata(&bytes, i).unwrap()).find(|m| m.name == "ringsph").unwrap();
    assert_eq!(meta.metadata["log_time_ns_per_simulated_s"].parse::<f64>().unwrap(), NS_PER_SIMULATED_S);

    // Every row on /series, exactly as in series.csv, at its scaled time.
    let json: Vec<&Msg> = on(&msgs, SERIES).collect();
    assert_eq!(json.len(), rows.len());
    for (m, row) in json.iter().zip(&rows) {
        let v: serde_json::Value = serde_json::from_slice(&m.2).unwrap();
        for (h, x) in header.iter().zip(row) {
            // serde_json's default parser may miss the last bit of the exact text written.
            let y = v[h].as_f64().unwrap_or_else(|| panic!("{h}: {}", v[h]));
            assert!((y - x).abs() <= 1e-15 * x.abs(), "{h}: {y} vs {x}");
        }
        assert_eq!(m.1, log_time(row[0]));
    }

    // Frames: the first row at or after each multiple of 0.5 us (the last is the final row at 2 us).
    let fe = 0.5e-6;
    let expected: Vec<f64> = (0..=4).map(|k| rows.iter().map(|r| r[0]).find(|&t| t >= k as f64 * fe * (1.0 - 1e-9)).unwrap()).collect();
    assert_eq!(*expected.last().unwrap(), rows.last().unwrap()[0]);
    let clouds: Vec<(u64, Vec<[f32; POINT_LEN]>)> = on(&msgs, PARTICLES).map(|m| { let c = cloud(&m.2); assert_eq!(c.0, m.1); c }).collect();
    assert_eq!(clouds.iter().map(|c| c.0).collect::<Vec<_>>(), expected.iter().map(|&t| log_time(t)).collect::<Vec<_>>());
    assert_eq!(sum.stats.as_ref().unwrap().message_count as usize, rows.len() + 5);

    // The first and last frames against the states, from the library's engine.
    let scene = Arc::new(cfg.build_scene());
    let mut eng = CpuEngine::new(scene.clone());
    assert_eq!(clouds[0].1, Frame::new(&scene, &eng.observe()).points().collect::<Vec<_>>(), "initial frame");
    eng.set_dt(summary.dt_s);
    eng.advance(summary.steps).unwrap();
    let last = Frame::new(&scene, &eng.observe());
    assert_eq!(last.time, summary.end_time_s);
    let worst = last.points().zip(&clouds[4].1).flat_map(|(a, b)| a.into_iter().zip(b).map(|(x, y)| ((x - y) / x.abs().max(1e-3)).abs())).fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "final frame against the final state: {worst:e}");
    assert!(clouds[4].1.iter().any(|p| p[7] > 100.0), "speeds in m/s (the grips move at up to 220 m/s)");

    // ParaView: run.pvd lists the same frames at the simulated times; each VTU holds the same points.
    let sets = pvd(&dir);
    assert_eq!(sets.iter().map(|s| s.0).collect::<Vec<_>>(), expected);
    for (k, (s, c)) in sets.iter().zip(&clouds).enumerate() {
        assert_eq!(s.1, format!("frames/{k:06}.vtu"));
        assert_vtu_is(&dir.join(&s.1), &c.1);
    }
    assert_eq!(std::fs::read_dir(dir.join("frames")).unwrap().count(), 5);
    assert!(!dir.join(".run.mcap.partial").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_diverged_run_keeps_the_last_good_frame() {
    // Energy residual above 1e-3 from about 2.4 us: the row that fails is in the series, not a frame.
    let cfg = config(&["numerics.max_energy_residual=1e-3", "time.end=\"20 us\"", "output.frame_every=\"100 us\""]);
    let (summary, dir) = run_in(&cfg, "rec-diverged");
    assert_eq!((summary.status.as_str(), summary.diverged_quantity.as_deref()), ("diverged", Some("energy_residual")));
    let (_, rows) = series(&dir);
    let good = rows[rows.len() - 2][0];
    let msgs = messages(&std::fs::read(dir.join("run.mcap")).unwrap());
    let times: Vec<u64> = on(&msgs, PARTICLES).map(|m| m.1).collect();
    assert_eq!(times, vec![0, log_time(good)], "initial frame and the last good row's");
    assert_eq!(on(&msgs, SERIES).count(), rows.len());
    let sets = pvd(&dir);
    assert_eq!(sets.iter().map(|s| s.0).collect::<Vec<_>>(), vec![0.0, good]);
    let (_, points) = cloud(&on(&msgs, PARTICLES).last().unwrap().2);
    assert!(points.iter().flatten().all(|x| x.is_finite()));
    assert_vtu_is(&dir.join(&sets[1].1), &points);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_resumed_recording_keeps_what_came_before_and_goes_on() {
    let cfg = config(&[]);
    let (_, dir) = run_in(&cfg, "rec-resume");
    let (header, rows) = series(&dir);
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let before = messages(&bytes);
    let scene = cfg.build_scene();

    // Resume at a row between frames: frames at 0, ~0.6 and ~1.2 us stay; 1.6 and 2.0 go.
    let t = rows[7][0];
    let kept = pvd(&dir).into_iter().filter(|s| s.0 <= t).collect::<Vec<_>>();
    assert_eq!(kept.len(), 3);
    // The checkpoint of row 7: 8 rows and 3 frames recorded; its state becomes the last good frame.
    let mut at = CpuEngine::new(Arc::new(scene.clone())).observe();
    at.time = t;
    let mut rec = Recorder::resume(&dir, &scene, cfg.frame_every, &header, Mark { rows: 8, frames: 3 }, &at).unwrap();
    assert_eq!(pvd(&dir), kept);
    let mut names: Vec<String> = std::fs::read_dir(dir.join("frames")).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, vec!["000000.vtu", "000001.vtu", "000002.vtu"]);

    // Go on: one row and a state at 1.7 us (no multiple due: it becomes the final frame).
    let mut row = rows[8].clone();
    row[0] = 1.7e-6;
    rec.series(&row).unwrap();
    let mut st = CpuEngine::new(Arc::new(scene.clone())).observe();
    st.time = 1.7e-6;
    st.u[3] = [1e-5, 2e-5, 3e-5];
    rec.good(&scene, &st).unwrap();
    rec.finish().unwrap();
    let after = messages(&std::fs::read(dir.join("run.mcap")).unwrap());
    let old: Vec<&Msg> = before.iter().filter(|m| m.1 <= log_time(t)).collect();
    assert_eq!(after.len(), old.len() + 2);
    assert!(after.iter().zip(&old).all(|(a, b)| a == *b), "the messages up to t, as they were");
    let (ns, points) = cloud(&on(&after, PARTICLES).last().unwrap().2);
    assert_eq!((ns, &points), (log_time(1.7e-6), &Frame::new(&scene, &st).points().collect::<Vec<_>>()));
    assert_eq!(on(&after, SERIES).count(), 9);
    let sets = pvd(&dir);
    assert_eq!((sets.len(), sets[3].0, sets[3].1.as_str()), (4, 1.7e-6, "frames/000003.vtu"));
    assert_vtu_is(&dir.join(&sets[3].1), &points);

    // An unfinished recording (a partial file cut mid-chunk) is read up to where it is readable.
    let cut = common::scratch("rec-resume-cut");
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::write(cut.join(".run.mcap.partial"), &bytes[..bytes.len() * 3 / 5]).unwrap();
    let all = Mark { rows: usize::MAX, frames: usize::MAX };
    Recorder::resume(&cut, &scene, cfg.frame_every, &header, all, &at).unwrap().finish().unwrap();
    let mut read = messages(&std::fs::read(cut.join("run.mcap")).unwrap());
    // The last message is the final frame of `at` that finish adds.
    assert_eq!(read.pop().map(|m| (m.0, m.1)), Some((PARTICLES.to_string(), log_time(t))));
    assert!(!read.is_empty() && read.len() < before.len(), "{} of {}", read.len(), before.len());
    assert!(on(&read, PARTICLES).count() >= 2);
    assert!(read.iter().zip(&before).all(|(a, b)| a == b), "a prefix of the original");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&cut);
}

#[test]
fn a_bad_frame_every_is_refused_naming_the_key() {
    for bad in ["0", "\"-1 us\""] {
        let out = common::scratch("rec-bad");
        let res = common::cli().args(["--case", "bar-5k", "--set", &format!("output.frame_every={bad}"), "--out"]).arg(&out).output().unwrap();
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{err}");
        assert!(err.contains("output.frame_every"), "{err}");
        assert!(!out.exists());
    }
}
