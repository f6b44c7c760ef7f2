//! A heat map figure (plotters, the embedded font of [`super::plot`]): a grid of cells coloured by value on
//! the viridis scale with a colour bar, flagged cells in black, vertical marker lines over the map and a
//! legend strip under it. Written atomically like every other output.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot::{register_font, tick};

/// A vertical marker line (or several at once, one legend entry) over the map.
#[derive(Clone, Debug, PartialEq)]
pub struct VLine {
    pub label: String,
    /// Positions on the map's `x` axis.
    pub at: Vec<f64>,
    pub colour: (u8, u8, u8),
    pub dashed: bool,
}

/// A grid of `columns x rows` equal cells spanning `x` and `y` (cell edges), row 0 at `y.0`.
#[derive(Clone, Debug, Default)]
pub struct HeatMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// The colour bar's label.
    pub colour_label: String,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub columns: usize,
    pub rows: usize,
    /// Row-major (`row * columns + column`); NaN: a cell without data (light grey).
    pub values: Vec<f64>,
    /// Cells drawn black whatever their value (legend entry `flagged_label`).
    pub flagged: Vec<bool>,
    pub flagged_label: String,
    /// The values at the two ends of the colour scale (values outside are clamped).
    pub scale: (f64, f64),
    pub lines: Vec<VLine>,
}

/// The viridis colour scale (matplotlib's, 8 control points), `f` in [0, 1].
pub fn viridis(f: f64) -> RGBColor {
    const P: [(f64, f64, f64); 8] = [
        (68.0, 1.0, 84.0),
        (70.0, 50.0, 127.0),
        (54.0, 92.0, 141.0),
        (39.0, 127.0, 143.0),
        (31.0, 162.0, 136.0),
        (74.0, 194.0, 110.0),
        (160.0, 219.0, 57.0),
        (254.0, 232.0, 37.0),
    ];
    let s = if f.is_finite() { f.clamp(0.0, 1.0) * 7.0 } else { 0.0 };
    let k = (s.floor() as usize).min(6);
    let w = s - k as f64;
    let mix = |a: f64, b: f64| (a + w * (b - a)).round() as u8;
    RGBColor(mix(P[k].0, P[k + 1].0), mix(P[k].1, P[k + 1].1), mix(P[k].2, P[k + 1].2))
}

/// `v`, or 0 where it is zero but for rounding on an axis spanning `range`.
fn snap(v: f64, range: (f64, f64)) -> f64 {
    if v.abs() < 1e-9 * (range.1 - range.0).abs() { 0.0 } else { v }
}

const NO_DATA: RGBColor = RGBColor(220, 220, 220);

impl HeatMap {
    /// The colour of cell `k`.
    fn colour(&self, k: usize) -> RGBColor {
        if self.flagged[k] {
            return BLACK;
        }
        let v = self.values[k];
        if v.is_nan() {
            return NO_DATA;
        }
        let span = self.scale.1 - self.scale.0;
        viridis(if span > 0.0 { (v - self.scale.0) / span } else { 0.0 })
    }
}

/// Writes `map` to `dir/name` (PNG, `size` pixels).
pub fn write_heatmap(dir: &Path, name: &str, map: &HeatMap, size: (u32, u32)) -> Result<(), String> {
    let n = map.columns * map.rows;
    if map.values.len() != n || map.flagged.len() != n || n == 0 {
        return Err(format!("{name}: {} values and {} flags for a {} x {} grid", map.values.len(), map.flagged.len(), map.columns, map.rows));
    }
    register_font();
    let tmp = dir.join(format!(".{name}.partial.png"));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root, map, size).map_err(|e| format!("{name}: {e}"))?;
        root.present().map_err(|e| format!("{name}: {e}"))?;
    }
    std::fs::rename(&tmp, dir.join(name)).map_err(|e| format!("{name}: {e}"))
}

fn draw(root: &DrawingArea<BitMapBackend, Shift>, map: &HeatMap, size: (u32, u32)) -> Result<(), Box<dyn std::error::Error>> {
    let (upper, legend) = root.split_vertically(size.1.saturating_sub(44));
    let (main, bar) = upper.split_horizontally(size.0.saturating_sub(150));
    // The colour bar's chart has the same caption, margin and bottom label area as the map's, so that the two
    // line up vertically.
    let mut chart = ChartBuilder::on(&main)
        .caption(&map.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(map.x.0..map.x.1, map.y.0..map.y.1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&map.x_label)
        .y_desc(&map.y_label)
        .x_labels(16)
        .y_labels(5)
        .x_label_formatter(&|v| tick(snap(*v, map.x)))
        .y_label_formatter(&|v| tick(snap(*v, map.y)))
        .label_style(("sans-serif", 13))
        .draw()?;
    let (w, h) = ((map.x.1 - map.x.0) / map.columns as f64, (map.y.1 - map.y.0) / map.rows as f64);
    chart.draw_series((0..map.rows).flat_map(|r| {
        (0..map.columns).map(move |c| {
            let (x, y) = (map.x.0 + c as f64 * w, map.y.0 + r as f64 * h);
            Rectangle::new([(x, y), (x + w, y + h)], map.colour(r * map.columns + c).filled())
        })
    }))?;
    for line in &map.lines {
        let s = RGBColor(line.colour.0, line.colour.1, line.colour.2).stroke_width(2);
        for &x in &line.at {
            let pts = vec![(x, map.y.0), (x, map.y.1)];
            if line.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 5, 4, s))?;
            } else {
                chart.draw_series(LineSeries::new(pts, s))?;
            }
        }
    }

    let top = map.scale.1.max(map.scale.0 + f64::EPSILON);
    let mut scale = ChartBuilder::on(&bar)
        .caption(" ", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..1.0, map.scale.0..top)?;
    scale
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(&map.colour_label)
        .y_labels(6)
        .y_label_formatter(&|v| tick(snap(*v, map.scale)))
        .label_style(("sans-serif", 13))
        .draw()?;
    let steps = 64;
    let dv = (top - map.scale.0) / steps as f64;
    scale.draw_series((0..steps).map(|k| {
        let v = map.scale.0 + k as f64 * dv;
        Rectangle::new([(0.0, v), (1.0, v + dv)], viridis((k as f64 + 0.5) / steps as f64).filled())
    }))?;

    // Legend strip: the flagged cells, then each marker line.
    let font = TextStyle::from(("sans-serif", 14).into_font());
    let mut x = 76;
    let y = 20;
    let mut entry = |sample: &dyn Fn(i32) -> Result<(), Box<dyn std::error::Error>>, label: &str| -> Result<(), Box<dyn std::error::Error>> {
        sample(x)?;
        legend.draw(&Text::new(label.to_string(), (x + 30, y - 8), font.clone()))?;
        x += 30 + legend.estimate_text_size(label, &font)?.0 as i32 + 24;
        Ok(())
    };
    entry(&|x| Ok(legend.draw(&Rectangle::new([(x, y - 7), (x + 22, y + 7)], BLACK.filled()))?), &map.flagged_label)?;
    for line in &map.lines {
        let s = RGBColor(line.colour.0, line.colour.1, line.colour.2).stroke_width(2);
        let dashed = line.dashed;
        entry(
            &|x| {
                // On a swatch of the map's low colour, so that light marker colours show.
                legend.draw(&Rectangle::new([(x - 2, y - 9), (x + 24, y + 9)], viridis(0.0).filled()))?;
                if dashed {
                    legend.draw(&PathElement::new(vec![(x + 11, y - 7), (x + 11, y - 2)], s))?;
                    legend.draw(&PathElement::new(vec![(x + 11, y + 2), (x + 11, y + 7)], s))?;
                } else {
                    legend.draw(&PathElement::new(vec![(x + 11, y - 7), (x + 11, y + 7)], s))?;
                }
                Ok(())
            },
            &line.label,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(254, 232, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.5 / 7.0), RGBColor(69, 26, 106));
    }

    #[test]
    fn refuses_a_grid_of_the_wrong_size() {
        let map = HeatMap { columns: 3, rows: 2, values: vec![0.0; 5], flagged: vec![false; 6], ..HeatMap::default() };
        let e = write_heatmap(&std::env::temp_dir(), "never.png", &map, (400, 300)).unwrap_err();
        assert!(e.contains("5 values") && e.contains("3 x 2"), "{e}");
    }
}
