//! The figures written into the run directory at the end of every run (completed, interrupted or diverged),
//! from the series rows and header already in memory and the final state's damage:
//!
//! * bars: `bar.png` (the paper's Fig. 7): the plastic strain at the neck (mid-defect section) and outside it
//!   (a quarter of the length) against time, and the end force against time; the first fracture marked.
//! * rings: `ring.png`: mean radius, radial velocity, the currents `I1`, `I2`, the mean temperature and the
//!   three plastic-strain probes (the paper's Figs. 17-18) against time; and `damage-map.png`: the unrolled
//!   damage map of the final state ([`DamageGrid`]), reference angle against axial height, with the first
//!   cut, the cuts at the end and the necks marked.

use std::f64::consts::TAU;
use std::path::Path;

use super::heatmap::{write_heatmap, HeatMap, VLine};
use super::plot::{write_png, Mark, Panel};
use super::Summary;
use crate::analysis::{fracture, necks};
use crate::engine::State;
use crate::scene::{Scene, SceneKind};

/// The bar figure's file name.
pub const BAR: &str = "bar.png";
/// The ring figure's file name.
pub const RING: &str = "ring.png";
/// The ring's damage map's file name.
pub const DAMAGE_MAP: &str = "damage-map.png";

/// The final damage of a ring, unrolled: column `k` holds the particles of angular bin `k` (the bins of
/// [`necks::bins`]: `M = int(2 pi R / dx)` bins of reference angle centred on `k 360/M` deg, whose edges are
/// the cut planes of [`fracture::cut_sections`]); the rows walk through the cross-section, radial-axial: one
/// band per particle plane (reference axial coordinate `z`, one per `dx`, lowest first), split into one row
/// per particle circle (reference radius, inner circle lowest). So every particle of the layout has its own
/// row and angle: a neck shows as a column of damage through all rows, a cut as a column of failed cells, a
/// failure of the section's corners or faces as rows. An inner circle holds fewer particles than there
/// are bins: a cell with no particle of its own shows the nearest cell of its row that has one.
#[derive(Clone, Debug, PartialEq)]
pub struct DamageGrid {
    pub columns: usize,
    /// `planes * circles`; row `plane * circles + circle`.
    pub rows: usize,
    /// Circles per plane (rows per `dx` of height).
    pub circles: usize,
    /// Reference `z` of the lower edge of the lowest plane and the upper edge of the highest [m].
    pub z: (f64, f64),
    /// Largest damage `D` of the cell's intact particles (`row * columns + column`); NaN where it has none
    /// (all of them failed, or a scene without particles in a row).
    pub damage: Vec<f64>,
    /// Whether the cell holds a failed particle.
    pub failed: Vec<bool>,
    /// The sections crossed by no active pair at the end (angle [rad], `fracture::cut_sections`).
    pub cuts_rad: Vec<f64>,
    pub time_s: f64,
}

impl DamageGrid {
    /// The grid of a ring's state; `None` for a bar.
    pub fn of(scene: &Scene, st: &State) -> Option<DamageGrid> {
        if !matches!(scene.kind, SceneKind::Ring { .. }) || scene.is_empty() {
            return None;
        }
        let bins = necks::bins(scene);
        let dx = scene.numerics.dx;
        let z0 = scene.x0.iter().map(|x| x[2]).fold(f64::INFINITY, f64::min);
        let radius = |i: usize| scene.x0[i][0].hypot(scene.x0[i][1]);
        let r0 = (0..scene.len()).map(radius).fold(f64::INFINITY, f64::min);
        let plane = |i: usize| ((scene.x0[i][2] - z0) / dx).round() as usize;
        let circle = |i: usize| ((radius(i) - r0) / dx).round() as usize;
        let planes = (0..scene.len()).map(plane).max().unwrap_or(0) + 1;
        let circles = (0..scene.len()).map(circle).max().unwrap_or(0) + 1;
        let rows = planes * circles;
        let row_of = |i: usize| plane(i) * circles + circle(i);
        let columns = bins.count;
        let mut damage = vec![f64::NAN; rows * columns];
        let mut failed = vec![false; rows * columns];
        for i in 0..scene.len() {
            let k = row_of(i) * columns + bins.of[i] as usize;
            if st.failed[i] {
                failed[k] = true;
            } else if damage[k].is_nan() || st.d[i] > damage[k] {
                damage[k] = st.d[i];
            }
        }
        let mut filled = vec![false; rows * columns];
        for i in 0..scene.len() {
            filled[row_of(i) * columns + bins.of[i] as usize] = true;
        }
        for r in 0..rows {
            let k = |c: usize| r * columns + c % columns;
            for c in 0..columns {
                if filled[k(c)] {
                    continue;
                }
                let near = (1..columns).flat_map(|d| [c + columns - d, c + d]).find(|&n| filled[k(n)]);
                if let Some(n) = near {
                    (damage[k(c)], failed[k(c)]) = (damage[k(n)], failed[k(n)]);
                }
            }
        }
        let cuts_rad = if st.failed.iter().any(|&f| f) { fracture::cut_sections(scene, &st.active) } else { Vec::new() };
        Some(DamageGrid { columns, rows, circles, z: (z0 - 0.5 * dx, z0 + (planes as f64 - 0.5) * dx), damage, failed, cuts_rad, time_s: st.time })
    }

    /// The width of a column [deg].
    pub fn width_deg(&self) -> f64 {
        360.0 / self.columns as f64
    }

    /// A reference angle [rad] as a position on the map's axis [deg], which runs over
    /// `[-w/2, 360 - w/2)` (`w` = [`DamageGrid::width_deg`]) so that column `k` spans `k w +- w/2`.
    pub fn position_deg(&self, angle_rad: f64) -> f64 {
        let w = self.width_deg();
        (angle_rad.rem_euclid(TAU).to_degrees() + 0.5 * w).rem_euclid(360.0) - 0.5 * w
    }

    /// The marker lines of the map: the first cut (summary's `first_fracture_at`), the cuts at the end and
    /// the necks (summary's `neck_at`), each at its [`DamageGrid::position_deg`].
    pub fn markers(&self, first_cut_rad: &[f64], first_time_s: Option<f64>, necks_rad: &[f64]) -> Vec<VLine> {
        let at = |a: &[f64]| a.iter().map(|&r| self.position_deg(r)).collect::<Vec<_>>();
        let first = match first_time_s {
            Some(t) => format!("first cut ({:.2} µs)", t * 1e6),
            None => "first cut: none".into(),
        };
        vec![
            VLine { label: first, at: at(first_cut_rad), colour: (255, 30, 30), dashed: false },
            VLine { label: format!("cuts at the end: {}", self.cuts_rad.len()), at: at(&self.cuts_rad), colour: (255, 165, 0), dashed: true },
            VLine { label: format!("necks: {}", necks_rad.len()), at: at(necks_rad), colour: (255, 255, 255), dashed: true },
        ]
    }
}

/// The case, engine and (when not completed) status, for titles.
fn heading(s: &Summary) -> String {
    let mut h = format!("{} ({} engine)", s.case, s.engine);
    if s.status != "completed" {
        h.push_str(&format!(", {} at {:.2} µs", s.status, s.end_time_s * 1e6));
    }
    h
}

/// Column `name` of the rows.
fn column(header: &[&str], rows: &[Vec<f64>], name: &str) -> Result<Vec<f64>, String> {
    let k = header.iter().position(|h| *h == name).ok_or_else(|| format!("no series column {name}"))?;
    Ok(rows.iter().map(|r| r.get(k).copied().unwrap_or(f64::NAN)).collect())
}

/// `(t [us], scale * y)` points.
fn against_time(t: &[f64], y: &[f64], scale: f64) -> Vec<(f64, f64)> {
    t.iter().zip(y).map(|(&t, &y)| (t * 1e6, y * scale)).collect()
}

/// Adds the first fracture time, a dashed vertical line over the panel's data range, when there is one.
fn mark_fracture(mut p: Panel, s: &Summary) -> Panel {
    let Some(t) = s.first_fracture_time_s else { return p };
    let ys = p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.1)).filter(|y| y.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    if lo.is_finite() {
        let t = t * 1e6;
        p = p.curve(&format!("first fracture ({t:.2} µs)"), vec![(t, lo), (t, hi)], Mark::Dashed, 4);
    }
    p
}

const T: &str = "t [µs]";

/// Writes the figures of a run into `dir`: `bar.png`, or `ring.png` and (with `grid`) `damage-map.png`.
pub fn write(dir: &Path, scene: &Scene, s: &Summary, header: &[&str], rows: &[Vec<f64>], grid: Option<&DamageGrid>) -> Result<(), String> {
    let col = |name: &str| column(header, rows, name);
    let t = col("t_s")?;
    let h = heading(s);
    match scene.kind {
        SceneKind::Bar { .. } => {
            let strain = Panel::new(&format!("{h}: plastic strain"), T, "effective plastic strain")
                .curve("neck (mid-defect section)", against_time(&t, &col("neck_ep")?, 1.0), Mark::Line, 0)
                .curve("outside (section at 1/4 of the length)", against_time(&t, &col("outside_ep")?, 1.0), Mark::Line, 1);
            let force = Panel::new(&format!("{h}: end force"), T, "force on the moving grip [N]").curve(
                "end force",
                against_time(&t, &col("end_force_N")?, 1.0),
                Mark::Line,
                2,
            );
            write_png(dir, BAR, &[mark_fracture(strain, s), mark_fracture(force, s)], 2, (720, 480))
        }
        SceneKind::Ring { .. } => {
            let probe = |k: usize| s.ring.as_ref().map_or(String::new(), |r| format!(" ({:.1} deg)", r.probe_angles_rad[k].to_degrees()));
            let panels = [
                Panel::new(&format!("{h}: mean radius"), T, "mean radius [mm]").curve("mean radius", against_time(&t, &col("mean_radius_m")?, 1e3), Mark::Line, 0),
                Panel::new(&format!("{h}: radial velocity"), T, "mean radial velocity [m/s]").curve(
                    "radial velocity",
                    against_time(&t, &col("radial_velocity_m_s")?, 1.0),
                    Mark::Line,
                    1,
                ),
                Panel::new(&format!("{h}: currents"), T, "current [kA]")
                    .curve("I1 (coil)", against_time(&t, &col("I1_A")?, 1e-3), Mark::Line, 0)
                    .curve("I2 (ring)", against_time(&t, &col("I2_A")?, 1e-3), Mark::Line, 1),
                Panel::new(&format!("{h}: mean temperature"), T, "mean temperature [K]").curve(
                    "mean temperature",
                    against_time(&t, &col("mean_temperature_K")?, 1.0),
                    Mark::Line,
                    3,
                ),
                Panel::new(&format!("{h}: plastic strain at the probes"), T, "effective plastic strain")
                    .curve(&format!("first neck to fracture{}", probe(0)), against_time(&t, &col("probe_neck_ep")?, 1.0), Mark::Line, 1)
                    .curve(&format!("near it{}", probe(1)), against_time(&t, &col("probe_near_ep")?, 1.0), Mark::Line, 0)
                    .curve(&format!("opposite{}", probe(2)), against_time(&t, &col("probe_opposite_ep")?, 1.0), Mark::Dashed, 2),
            ];
            let panels: Vec<Panel> = panels.into_iter().map(|p| mark_fracture(p, s)).collect();
            write_png(dir, RING, &panels, 3, (600, 420))?;
            match grid {
                Some(g) => write_damage_map(dir, s, g),
                None => Ok(()),
            }
        }
    }
}

/// `damage-map.png`: the grid, coloured by damage (the scale runs from the least to the most damaged intact
/// particle), failed cells black, with the markers of [`DamageGrid::markers`].
pub fn write_damage_map(dir: &Path, s: &Summary, g: &DamageGrid) -> Result<(), String> {
    let w = g.width_deg();
    let finite = || g.damage.iter().copied().filter(|d| d.is_finite());
    let (lo, hi) = (finite().fold(f64::INFINITY, f64::min), finite().fold(f64::NEG_INFINITY, f64::max));
    let map = HeatMap {
        title: format!(
            "{}: damage D at {:.2} µs, unrolled over the reference angle and the section (not to scale)",
            heading(s),
            g.time_s * 1e6
        ),
        x_label: "reference angle [deg]".into(),
        y_label: format!("z [mm]; per plane {} circles, inner lowest", g.circles),
        colour_label: "damage D (largest in the cell)".into(),
        x: (-0.5 * w, 360.0 - 0.5 * w),
        y: (g.z.0 * 1e3, g.z.1 * 1e3),
        columns: g.columns,
        rows: g.rows,
        values: g.damage.clone(),
        flagged: g.failed.clone(),
        flagged_label: format!("failed particle ({} failed)", s.failed_particles),
        scale: if hi > lo { (lo, hi) } else if hi > 0.0 { (0.0, hi) } else { (0.0, 1.0) },
        lines: g.markers(&s.first_fracture_at, s.first_fracture_time_s, &s.neck_at),
    };
    write_heatmap(dir, DAMAGE_MAP, &map, (1800, 460))
}
