//! The figures written at the end of a run (src/output/figures.rs): a tiny bar and a tiny ring run write
//! their PNGs (decoded: size, not blank, the curves' colours drawn), and the damage map's grid and markers
//! against a hand-made ring state.

mod common;

use std::f64::consts::TAU;
use std::path::Path;

use common::scratch;
use ringsph::config::Config;
use ringsph::engine::{EngineKind, State};
use ringsph::output::figures::{self, DamageGrid};
use ringsph::output::Summary;
use ringsph::run::{run, RunOptions};

/// A decoded PNG: width, height and RGB pixels.
struct Image {
    w: usize,
    h: usize,
    rgb: Vec<[u8; 3]>,
}

impl Image {
    fn open(path: &Path) -> Image {
        let decoder = png::Decoder::new(std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let step = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            c => panic!("colour type {c:?}"),
        };
        let rgb = buf[..info.buffer_size()].chunks(step).map(|p| [p[0], p[1], p[2]]).collect();
        Image { w: info.width as usize, h: info.height as usize, rgb }
    }

    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.w + x]
    }

    fn count(&self, c: [u8; 3]) -> usize {
        self.rgb.iter().filter(|&&p| p == c).count()
    }

    /// Fraction of pixels that are not white.
    fn inked(&self) -> f64 {
        self.rgb.iter().filter(|&&p| p != [255, 255, 255]).count() as f64 / self.rgb.len() as f64
    }
}

const BLUE: [u8; 3] = [31, 119, 180]; // palette 0
const RED: [u8; 3] = [214, 39, 40]; // palette 1
const GREEN: [u8; 3] = [44, 160, 44]; // palette 2
const PURPLE: [u8; 3] = [148, 103, 189]; // palette 4: the first fracture line
const VIRIDIS_LOW: [u8; 3] = [68, 1, 84];
const VIRIDIS_HIGH: [u8; 3] = [254, 232, 37];
const FIRST_CUT: [u8; 3] = [255, 30, 30];

/// Runs a shipped case for `steps` cpu steps (a series row every step) into a scratch directory.
fn run_steps(case: &str, sets: &[&str], steps: u64, tag: &str) -> (Config, std::path::PathBuf, Summary) {
    let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    all.push("output.interval=\"1 ns\"".into());
    let cfg = Config::shipped(case, &all).unwrap();
    let out = scratch(tag);
    let summary = run(&cfg, &RunOptions { engine: EngineKind::Cpu, out: out.clone(), steps: Some(steps), quiet: true }).unwrap();
    (cfg, out, summary)
}

fn series(out: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect())
}

#[test]
fn a_bar_run_writes_bar_png_with_both_panels() {
    let t0 = std::time::Instant::now();
    let (cfg, out, summary) = run_steps("bar-5k", &["bar.length=\"6 mm\""], 30, "fig-bar");
    let img = Image::open(&out.join(figures::BAR));
    assert_eq!((img.w, img.h), (1440, 480));
    assert!(img.inked() > 0.02, "blank: {:.4} inked", img.inked());
    // The two strain curves and the force curve, no fracture line (the bar has not broken).
    for (c, what) in [(BLUE, "neck strain"), (RED, "outside strain"), (GREEN, "end force")] {
        assert!(img.count(c) > 100, "{what}: {} pixels", img.count(c));
    }
    assert_eq!(summary.first_fracture_time_s, None);
    assert_eq!(img.count(PURPLE), 0);
    assert!(!out.join(figures::RING).exists() && !out.join(figures::DAMAGE_MAP).exists());
    assert!(!out.join(".bar.png.partial.png").exists());

    // The same rows with a first fracture time: the dashed line appears in both panels.
    let (header, rows) = series(&out);
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut broken = summary.clone();
    broken.first_fracture_time_s = Some(rows[rows.len() / 2][0]);
    let again = scratch("fig-bar-broken");
    std::fs::create_dir_all(&again).unwrap();
    figures::write(&again, &cfg.build_scene(), &broken, &header, &rows, None).unwrap();
    let marked = Image::open(&again.join(figures::BAR));
    let left = (0..marked.h).flat_map(|y| (0..720).map(move |x| (x, y))).filter(|&(x, y)| marked.at(x, y) == PURPLE).count();
    let right = marked.count(PURPLE) - left;
    assert!(left > 50 && right > 50, "fracture line pixels: {left} left, {right} right");

    // A missing column is an error, not a panic.
    let e = figures::write(&again, &cfg.build_scene(), &broken, &header[..13], &rows, None).unwrap_err();
    assert!(e.contains("end_force_N") || e.contains("outside_ep"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&again);
    println!("bar figures: {:.2} s", t0.elapsed().as_secs_f64());
}

#[test]
fn a_ring_run_writes_ring_png_and_the_damage_map() {
    let t0 = std::time::Instant::now();
    let (_, out, summary) = run_steps("8kv", &["ring.dx=\"0.25 mm\""], 20, "fig-ring");
    let img = Image::open(&out.join(figures::RING));
    assert_eq!((img.w, img.h), (1800, 840));
    assert!(img.inked() > 0.02, "blank: {:.4} inked", img.inked());
    assert!(img.count(BLUE) > 100 && img.count(RED) > 100 && img.count(GREEN) > 50, "curves missing");
    let map = Image::open(&out.join(figures::DAMAGE_MAP));
    assert_eq!((map.w, map.h), (1800, 460));
    // model6's random initial damage: the map is filled with more than the two ends of the scale.
    let mut colours: Vec<[u8; 3]> = map.rgb.clone();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 40, "{} colours", colours.len());
    assert!(summary.max_damage > 0.0);
    assert!(!out.join(figures::BAR).exists());
    let _ = std::fs::remove_dir_all(&out);
    println!("ring figures: {:.2} s", t0.elapsed().as_secs_f64());
}

/// A summary for figures drawn from a hand-made state.
fn summary(first: Option<(f64, Vec<f64>)>, necks: Vec<f64>) -> Summary {
    Summary {
        case: "hand-made".into(),
        version: String::new(),
        engine: "none".into(),
        adapter: String::new(),
        particles: 0,
        pairs: 0,
        steps: 0,
        dt_s: 0.0,
        end_time_s: 0.0,
        wall_s: 0.0,
        particle_steps_per_s: 0.0,
        energy_residual: 0.0,
        status: "completed".into(),
        message: None,
        diverged_step: None,
        diverged_particle: None,
        diverged_quantity: None,
        kernel_fallbacks: 0,
        engine_choice: String::new(),
        passes_run: Vec::new(),
        passes_skipped: Vec::new(),
        first_fracture_time_s: first.as_ref().map(|f| f.0),
        first_fracture_at: first.map(|f| f.1).unwrap_or_default(),
        first_fracture_resolution_s: 0.0,
        fragments: 1,
        failed_particles: 1,
        max_damage: 0.0,
        necks: necks.len(),
        neck_at: necks,
        ring: None,
    }
}

#[test]
fn the_damage_grid_puts_each_particle_in_its_cell_and_the_markers_at_their_angles() {
    // The coarse ring: dx = 0.25 mm, 4 planes of 2 circles (386 and 392 particles), M = int(2 pi 15.5 / 0.25)
    // = 389 bins; rows plane * 2 + circle.
    let cfg = Config::shipped("8kv", &["ring.dx=\"0.25 mm\"".into()]).unwrap();
    let scene = cfg.build_scene();
    let (dx, m) = (0.25e-3, 389usize);
    let w = TAU / m as f64;
    let mut st = State::initial(&scene);
    st.d.fill(0.0);
    // Where particle i must land, from its reference position alone.
    let cell = |i: usize| {
        let x = scene.x0[i];
        let col = (x[1].atan2(x[0]).rem_euclid(TAU) / w).round() as usize % m;
        let plane = ((x[2] + 0.5e-3) / dx).floor() as usize;
        let circle = ((x[0].hypot(x[1]) - (15.5e-3 - 0.25e-3)) / dx).floor() as usize;
        (col, plane * 2 + circle)
    };
    // Both on outer circles (392 particles: every bin holds one of them; the particles run plane by plane,
    // inner circle first).
    let (hot, dead) = (1234, 2800);
    st.d[hot] = 0.3;
    st.failed[dead] = true;
    st.d[dead] = 0.5;
    let g = DamageGrid::of(&scene, &st).unwrap();
    assert_eq!((g.columns, g.rows, g.circles), (m, 8, 2));
    assert_eq!((cell(hot).1, cell(dead).1), (3, 7));
    assert!((g.z.0 + 0.5e-3).abs() < 1e-12 && (g.z.1 - 0.5e-3).abs() < 1e-12, "{:?}", g.z);
    let (hc, hr) = cell(hot);
    let (dc, dr) = cell(dead);
    assert_ne!((hc, hr), (dc, dr));
    assert_eq!(g.damage[hr * m + hc], 0.3);
    assert!(g.failed[dr * m + dc]);
    assert_eq!(g.failed.iter().filter(|&&f| f).count(), 1);
    // Every other cell holds intact particles at D = 0, or shows its nearest (the inner circles' gaps).
    let others = (0..m * 4).filter(|&k| k != hr * m + hc && k != dr * m + dc);
    assert!(others.clone().all(|k| g.damage[k] == 0.0), "stray damage");
    assert!(g.damage[dr * m + dc].is_nan(), "a cell whose only particle failed has no intact damage");
    assert!(g.cuts_rad.is_empty(), "all pairs active: no cut");

    // Markers: at the given angles, on the map's axis [-w/2, 360 - w/2) deg.
    let wd = 360.0 / m as f64;
    let cut = (100.0 + 0.5) * w; // the plane between bins 100 and 101
    let necks = vec![0.0, 37.0 * w, TAU - 0.2 * w];
    let lines = g.markers(&[cut], Some(12.5e-6), &necks);
    assert_eq!(lines.len(), 3);
    assert!(lines[0].label.contains("12.50 µs"), "{}", lines[0].label);
    assert!((lines[0].at[0] - 100.5 * wd).abs() < 1e-9, "{:?}", lines[0].at);
    assert!(lines[1].at.is_empty());
    let expected = [0.0, 37.0 * wd, -0.2 * wd];
    for (a, e) in lines[2].at.iter().zip(expected) {
        assert!((a - e).abs() < 1e-9, "neck at {a} deg, expected {e}");
    }

    // Drawn: the damaged cell in the top colour and the first cut in its colour, each at its angle along the
    // map (measured from the map's extent, the D = 0 cells, in a pixel row through the map's middle).
    let out = scratch("fig-grid");
    std::fs::create_dir_all(&out).unwrap();
    figures::write_damage_map(&out, &summary(Some((12.5e-6, vec![cut])), necks), &g).unwrap();
    let img = Image::open(&out.join(figures::DAMAGE_MAP));
    let map_rows: Vec<usize> = (0..img.h).filter(|&y| (0..img.w).filter(|&x| img.at(x, y) == VIRIDIS_LOW).count() > 1000).collect();
    assert!(map_rows.len() > 200, "{} map rows", map_rows.len());
    let y = map_rows[map_rows.len() / 2];
    let img = &img;
    let xs = |c: [u8; 3]| (0..img.w).filter(move |&x| img.at(x, y) == c).collect::<Vec<_>>();
    let low = xs(VIRIDIS_LOW);
    let (x0, x1) = (low[0] as f64, *low.last().unwrap() as f64 + 1.0);
    let fraction = |px: &[usize]| (px.iter().sum::<usize>() as f64 / px.len() as f64 + 0.5 - x0) / (x1 - x0);
    let red = xs(FIRST_CUT);
    assert!(!red.is_empty(), "no first-cut line");
    assert!((fraction(&red) - 101.0 / m as f64).abs() < 2.0 / (x1 - x0), "cut line at {}", fraction(&red));
    // The hot cell: its row's pixels somewhere in the image.
    let hot_px: Vec<(usize, usize)> = (0..img.h).flat_map(|y| (0..img.w).map(move |x| (x, y))).filter(|&(x, y)| img.at(x, y) == VIRIDIS_HIGH).collect();
    assert!(!hot_px.is_empty(), "hot cell not drawn");
    let hx: Vec<usize> = hot_px.iter().map(|p| p.0).collect();
    assert!((fraction(&hx) - (hc as f64 + 0.5) / m as f64).abs() < 2.0 / (x1 - x0), "hot cell at {}", fraction(&hx));
    // Row hr counted from the bottom of the map.
    let (top, bottom) = (map_rows[0] as f64, *map_rows.last().unwrap() as f64 + 1.0);
    let hy = hot_px.iter().map(|p| p.1 as f64 + 0.5).sum::<f64>() / hot_px.len() as f64;
    assert!(((bottom - hy) / (bottom - top) - (hr as f64 + 0.5) / 8.0).abs() < 0.03, "hot cell at height {hy} in [{top}, {bottom}]");
    let _ = std::fs::remove_dir_all(&out);
}
