//! compare.png: the runs on one figure, one colour per run (in the order given).
//!
//! Bars (2 x 2): neck (solid) and outside (dashed) plastic strain against time, with a point at each run's
//! first fracture; the force on the moving grip; the area ratio and the mean plastic strain of the final
//! cross-section profile along `x` (points: the necks found). Rings (3 x 2): mean radius, mean radial
//! velocity, the three probe strains (neck solid, near dashed, opposite points), the final area ratio and
//! plastic strain against the reference angle. Runs without `profile.csv` are left out of the profile panels.

use std::path::Path;

use super::metrics::interp;
use super::{Kind, Report, RunData};
use crate::output::plot::{write_png, Mark, Panel};

fn xy(t: &[f64], y: &[f64], sx: f64, sy: f64) -> Vec<(f64, f64)> {
    t.iter().zip(y).map(|(&a, &b)| (a * sx, b * sy)).collect()
}

/// Every `k`-th point, so that points stay apart (the last one kept).
fn thin(p: Vec<(f64, f64)>, at_most: usize) -> Vec<(f64, f64)> {
    let k = p.len().div_ceil(at_most.max(1)).max(1);
    let last = p.last().copied();
    let mut v: Vec<(f64, f64)> = p.into_iter().step_by(k).collect();
    if let Some(l) = last {
        if v.last() != Some(&l) {
            v.push(l);
        }
    }
    v
}

/// The first fracture of run `r` as a point on its curve `col` (scaled by `sy`), if it fractured.
fn fracture_point(r: &RunData, col: &str, sy: f64) -> Option<Vec<(f64, f64)>> {
    let t = r.first_fracture_time()?;
    Some(vec![(t * 1e6, interp(r.column("t_s"), r.column(col), t)? * sy)])
}

fn fracture_title(rep: &Report) -> String {
    let parts: Vec<String> = rep.runs.iter().map(|r| format!("{} {}", r.label, r.first_fracture_time_s.map_or("none".into(), |t| format!("{:.2} us", t * 1e6)))).collect();
    format!("first fracture: {}", parts.join(", "))
}

/// The two profile panels (area ratio, plastic strain) against position (`pos_col` scaled by `sx`).
fn profile_panels(runs: &[RunData], pos_col: &str, x_label: &str, sx: f64) -> [Panel; 2] {
    let mut area = Panel::new("cross-section at the end: area / reference area", x_label, "area ratio");
    let mut ep = Panel::new("cross-section at the end: mean plastic strain", x_label, "ep");
    for (k, r) in runs.iter().enumerate() {
        let Some(p) = &r.profile else { continue };
        let (Some(x), Some(a), Some(e)) = (p.get(pos_col), p.get("area_ratio"), p.get("ep_mean")) else { continue };
        area = area.curve(&r.label, xy(x, a, sx, 1.0), Mark::Line, k);
        let necks: Vec<(f64, f64)> = r.floats("neck_at").iter().filter_map(|&n| Some((n * sx, interp(x, a, n)?))).collect();
        if !necks.is_empty() {
            area = area.curve(&format!("{} necks", r.label), necks, Mark::Points, k);
        }
        ep = ep.curve(&r.label, xy(x, e, sx, 1.0), Mark::Line, k);
    }
    [area, ep]
}

fn bar_panels(runs: &[RunData], rep: &Report) -> Vec<Panel> {
    let mut strain = Panel::new("plastic strain: neck (solid), outside (dashed)", "t [us]", "ep");
    let mut force = Panel::new(&format!("grip force; {}", fracture_title(rep)), "t [us]", "end force [N]");
    for (k, r) in runs.iter().enumerate() {
        let t = r.column("t_s");
        strain = strain.curve(&format!("{} neck", r.label), xy(t, r.column("neck_ep"), 1e6, 1.0), Mark::Line, k);
        strain = strain.curve(&format!("{} outside", r.label), xy(t, r.column("outside_ep"), 1e6, 1.0), Mark::Dashed, k);
        if let Some(p) = fracture_point(r, "neck_ep", 1.0) {
            strain = strain.curve(&format!("{} first fracture", r.label), p, Mark::Points, k);
        }
        force = force.curve(&r.label, xy(t, r.column("end_force_N"), 1e6, 1.0), Mark::Line, k);
        if let Some(p) = fracture_point(r, "end_force_N", 1.0) {
            force = force.curve(&format!("{} first fracture", r.label), p, Mark::Points, k);
        }
    }
    let [area, ep] = profile_panels(runs, "x_m", "x [mm]", 1e3);
    vec![strain, force, area, ep]
}

fn ring_panels(runs: &[RunData], rep: &Report) -> Vec<Panel> {
    let mut radius = Panel::new(&format!("mean radius; {}", fracture_title(rep)), "t [us]", "radius [mm]");
    let mut speed = Panel::new("mean radial velocity", "t [us]", "v_r [m/s]");
    let mut probes = Panel::new("probe ep: neck (solid), near (dashed), opposite (points)", "t [us]", "ep");
    for (k, r) in runs.iter().enumerate() {
        let t = r.column("t_s");
        radius = radius.curve(&r.label, xy(t, r.column("mean_radius_m"), 1e6, 1e3), Mark::Line, k);
        speed = speed.curve(&r.label, xy(t, r.column("radial_velocity_m_s"), 1e6, 1.0), Mark::Line, k);
        probes = probes.curve(&format!("{} neck", r.label), xy(t, r.column("probe_neck_ep"), 1e6, 1.0), Mark::Line, k);
        probes = probes.curve(&format!("{} near", r.label), xy(t, r.column("probe_near_ep"), 1e6, 1.0), Mark::Dashed, k);
        probes = probes.curve(&format!("{} opposite", r.label), thin(xy(t, r.column("probe_opposite_ep"), 1e6, 1.0), 40), Mark::Points, k);
    }
    let [area, ep] = profile_panels(runs, "angle_rad", "reference angle [deg]", 180.0 / std::f64::consts::PI);
    vec![radius, speed, probes, area, ep]
}

/// Writes `dir/compare.png`.
pub fn write(dir: &Path, runs: &[RunData], rep: &Report) -> Result<(), String> {
    let (panels, columns) = match rep.kind {
        Kind::Bar => (bar_panels(runs, rep), 2),
        Kind::Ring => (ring_panels(runs, rep), 3),
    };
    write_png(dir, "compare.png", &panels, columns, (720, 480))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends_and_at_most_about_the_count() {
        let p: Vec<(f64, f64)> = (0..101).map(|k| (k as f64, 0.0)).collect();
        let v = thin(p, 10);
        assert_eq!(v.first().unwrap().0, 0.0);
        assert_eq!(v.last().unwrap().0, 100.0);
        assert!(v.len() <= 12, "{}", v.len());
        assert_eq!(thin(vec![(1.0, 2.0)], 40), vec![(1.0, 2.0)]);
    }
}
