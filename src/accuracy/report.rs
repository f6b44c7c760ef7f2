//! The markdown table and the Pareto plot of `bench accuracy`.

use std::fmt::Write;
use std::path::Path;

use super::{cases, Report, Row};
use crate::output::plot::{write_png, Mark, Panel};

fn sci(x: Option<f64>) -> String {
    x.map_or("-".into(), |e| format!("{e:.2e}"))
}

/// The table of a report, one line per row.
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| case | dx [mm] | particles | engine | precision | kernel | hourglass | wall [s] | steps | error | error (end force) | energy residual |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let error = if row.reference { "reference".into() } else { sci(row.error) };
        let force = if row.reference { "reference".into() } else { sci(row.error_force) };
        let status = if row.status == "completed" { String::new() } else { format!(" ({})", row.status) };
        let _ = writeln!(
            s,
            "| {} | {:.4} | {} | {} | {} | {} | {} | {:.2} | {} | {error}{status} | {force} | {:.1e} |",
            row.case,
            row.dx_mm,
            row.particles,
            row.engine,
            row.precision,
            row.kernel_mode,
            crate::output::plot::tick(row.hourglass),
            row.wall_s,
            row.steps,
            row.energy_residual
        );
    }
    if let Some(why) = &r.gpu_skipped {
        let _ = writeln!(s, "\ngpu rows skipped: {why}");
    }
    s
}

/// One engine + variant curve: `(label, engine, variant index, points by wall time)`.
type Line = (String, String, usize, Vec<(f64, f64)>);

/// Which error of a row a panel shows.
type ErrorOf = fn(&Row) -> Option<f64>;

/// The engine + variant curves of one case.
fn curves(rows: &[&Row], error: ErrorOf) -> Vec<Line> {
    let mut out: Vec<Line> = Vec::new();
    let mut variants: Vec<String> = Vec::new();
    for row in rows {
        let Some(e) = error(row).filter(|e| e.is_finite() && *e > 0.0) else { continue };
        let key = row.numerics.clone();
        let vi = variants.iter().position(|k| *k == key).unwrap_or_else(|| {
            variants.push(key.clone());
            variants.len() - 1
        });
        let label = format!("{} {} {}", row.engine, row.precision, row.numerics);
        match out.iter_mut().find(|c| c.0 == label) {
            Some(c) => c.3.push((row.wall_s, e)),
            None => out.push((label, row.engine.clone(), vi, vec![(row.wall_s, e)])),
        }
    }
    for c in &mut out {
        c.3.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

/// `DIR/accuracy.png`: one log-log panel per case (the bar twice: neck_ep and end force), wall time against
/// error; colour = kernel mode and hourglass, solid with points = cpu (f64), dashed = gpu (f32)
/// (a single gpu point: a dot).
pub fn plot(r: &Report, dir: &Path) -> Result<(), String> {
    let mut panels = Vec::new();
    let of = |case: &str| r.rows.iter().filter(|row| row.case == case).collect::<Vec<_>>();
    let specs: [(&str, &str, &str, ErrorOf); 4] = [
        (cases::PULSE, "elastic pulse: speed", "|c / sqrt(E/rho) - 1|", |row| row.error),
        (cases::RING, "breathing ring: period", "|T / T_thin - 1|", |row| row.error),
        (cases::BAR, "bar: neck_ep vs finest f64", "rms / max (neck_ep)", |row| row.error),
        (cases::BAR, "bar: end force vs finest f64", "rms / max (end_force_N)", |row| row.error_force),
    ];
    for (case, title, y, error) in specs {
        let rows = of(case);
        if rows.is_empty() {
            continue;
        }
        let mut p = Panel::new(title, "wall time [s]", y);
        p.log_x = true;
        p.log_y = true;
        for (label, engine, vi, points) in curves(&rows, error) {
            let mark = match (engine.as_str(), points.len()) {
                ("gpu", 1) => Mark::Points,
                ("gpu", _) => Mark::Dashed,
                _ => Mark::LinePoints,
            };
            p = p.curve(&label, points, mark, vi);
        }
        panels.push(p);
    }
    if panels.is_empty() {
        return Ok(());
    }
    let columns = panels.len().min(2);
    write_png(dir, "accuracy.png", &panels, columns, (640, 480))
}
