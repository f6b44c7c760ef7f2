//! PNG figures (plotters, bitmap backend, text with an embedded DejaVu Sans so that no system font is
//! needed): panels of curves on linear or logarithmic axes, written atomically like every other output.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

/// The font every figure uses (DejaVu Sans, `assets/fonts`, its licence beside it).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded and known to parse; a failure would only lose the text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    Line,
    Dashed,
    Points,
    LinePoints,
    /// Points with vertical error bars (`Curve::y_err`, one half-length per point).
    ErrorBars,
}

/// One curve of a panel.
#[derive(Clone, Debug)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub mark: Mark,
    /// Index into the palette (curves of one colour belong together, e.g. one resolution).
    pub colour: usize,
    /// `Mark::ErrorBars`: each point's error bar reaches `y - e` to `y + e` (empty for other marks).
    pub y_err: Vec<f64>,
}

/// One set of axes.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub curves: Vec<Curve>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Panel { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Panel::default() }
    }

    pub fn curve(mut self, label: &str, points: Vec<(f64, f64)>, mark: Mark, colour: usize) -> Self {
        self.curves.push(Curve { label: label.into(), points, mark, colour, y_err: Vec::new() });
        self
    }

    /// Points with vertical error bars of half-length `y_err` (one per point).
    pub fn error_bars(mut self, label: &str, points: Vec<(f64, f64)>, y_err: Vec<f64>, colour: usize) -> Self {
        assert_eq!(points.len(), y_err.len(), "one error per point");
        self.curves.push(Curve { label: label.into(), points, mark: Mark::ErrorBars, colour, y_err });
        self
    }
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Writes `panels` side by side in a grid of `columns` to `dir/name` (PNG, `panel_px` per panel).
pub fn write_png(dir: &Path, name: &str, panels: &[Panel], columns: usize, panel_px: (u32, u32)) -> Result<(), String> {
    register_font();
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let size = (panel_px.0 * columns as u32, panel_px.1 * rows as u32);
    let tmp = dir.join(format!(".{name}.partial.png"));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (area, panel) in root.split_evenly((rows, columns)).iter().zip(panels) {
            draw_panel(area, panel).map_err(|e| format!("{name}: {e}"))?;
        }
        root.present().map_err(|e| format!("{name}: {e}"))?;
    }
    std::fs::rename(&tmp, dir.join(name)).map_err(|e| format!("{name}: {e}"))
}

/// The data range of a panel's curves on one axis, padded, positive where logarithmic.
fn range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let pad = ((b - a) * 0.05).max(0.05);
        (10f64.powf(a - pad), 10f64.powf(b + pad))
    } else {
        let pad = if hi > lo { (hi - lo) * 0.05 } else { lo.abs().max(1.0) * 0.05 };
        (lo - pad, hi + pad)
    }
}

/// An axis label: short, in scientific notation outside [1e-2, 1e4).
pub(crate) fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn draw_panel(area: &DrawingArea<BitMapBackend, Shift>, p: &Panel) -> Result<(), Box<dyn std::error::Error>> {
    let xs = range(p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0)), p.log_x);
    let ys = range(p.curves.iter().flat_map(|c| c.points.iter().enumerate().flat_map(|(i, q)| { let e = c.y_err.get(i).copied().unwrap_or(0.0); [q.1 - e, q.1 + e] })), p.log_y);
    let mut builder = ChartBuilder::on(area);
    builder.caption(&p.title, ("sans-serif", 18)).margin(12).x_label_area_size(40).y_label_area_size(64);
    // One generic body over the four axis kinds.
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(&p.x_label)
                .y_desc(&p.y_label)
                .x_labels(8)
                .y_labels(8)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 13))
                .draw()?;
            for c in &p.curves {
                let colour = PALETTE[c.colour % PALETTE.len()];
                let pts: Vec<(f64, f64)> = c.points.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
                let legend = |s: ShapeStyle| move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 18, y)], s);
                match c.mark {
                    Mark::Line | Mark::LinePoints => {
                        let s = colour.stroke_width(2);
                        chart.draw_series(LineSeries::new(pts.clone(), s))?.label(&c.label).legend(legend(s));
                    }
                    Mark::Dashed => {
                        let s = colour.stroke_width(2);
                        // The legend's sample dashed too (two dashes), so that it tells itself from a line.
                        chart.draw_series(DashedLineSeries::new(pts.clone(), 6, 4, s))?.label(&c.label).legend(move |(x, y)| {
                            EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (7, 0)], s) + PathElement::new(vec![(11, 0), (18, 0)], s)
                        });
                    }
                    Mark::Points => {
                        let s = colour.filled();
                        chart
                            .draw_series(pts.iter().map(|&q| Circle::new(q, 4, s)))?
                            .label(&c.label)
                            .legend(move |(x, y)| Circle::new((x + 9, y), 4, s));
                    }
                    Mark::ErrorBars => {
                        let s = colour.filled();
                        let bars = c.points.iter().zip(&c.y_err).filter(|(q, e)| q.0.is_finite() && q.1.is_finite() && e.is_finite());
                        chart.draw_series(bars.map(|(&(x, y), &e)| ErrorBar::new_vertical(x, y - e, y, y + e, colour.stroke_width(2), 8)))?;
                        chart
                            .draw_series(pts.iter().map(|&q| Circle::new(q, 4, s)))?
                            .label(&c.label)
                            .legend(move |(x, y)| Circle::new((x + 9, y), 4, s));
                    }
                }
                if c.mark == Mark::LinePoints {
                    chart.draw_series(pts.iter().map(|&q| Circle::new(q, 3, colour.filled())))?;
                }
            }
            if p.curves.iter().any(|c| !c.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .label_font(("sans-serif", 12))
                    .position(SeriesLabelPosition::UpperLeft)
                    .draw()?;
            }
        }};
    }
    match (p.log_x, p.log_y) {
        (false, false) => body!(builder.build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)?),
        (true, false) => body!(builder.build_cartesian_2d((xs.0..xs.1).log_scale(), ys.0..ys.1)?),
        (false, true) => body!(builder.build_cartesian_2d(xs.0..xs.1, (ys.0..ys.1).log_scale())?),
        (true, true) => body!(builder.build_cartesian_2d((xs.0..xs.1).log_scale(), (ys.0..ys.1).log_scale())?),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(2.0), "2");
        assert_eq!(tick(0.0032), "3.2e-3");
        assert_eq!(tick(60.5), "60.5");
    }

    #[test]
    fn writes_a_png_with_text() {
        let dir = std::env::temp_dir().join(format!("ringsph-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = Panel::new("linear", "t [us]", "y").curve("sin", (0..50).map(|k| (k as f64, (k as f64 / 5.0).sin())).collect(), Mark::Line, 0);
        let mut b = Panel::new("log-log", "wall [s]", "error").curve("pts", vec![(1.0, 0.1), (10.0, 0.01), (100.0, 0.003)], Mark::LinePoints, 1);
        b.log_x = true;
        b.log_y = true;
        write_png(&dir, "t.png", &[a, b], 2, (400, 300)).unwrap();
        let bytes = std::fs::read(dir.join("t.png")).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(!dir.join(".t.png.partial.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
