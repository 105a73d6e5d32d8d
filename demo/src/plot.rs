//! The demo's SVG plot, drawn with `plotters`' SVG backend: one panel per quantity, time on the x axis.

use std::path::Path;

use plotters::prelude::*;

use crate::Error;

/// A named line: (t s, value) points.
pub type Series = (String, Vec<(f64, f64)>);

/// Panel width and height, px.
const WIDTH: u32 = 900;
const PANEL_HEIGHT: u32 = 260;
/// At most this many points per line keeps the file small.
const MAX_POINTS: usize = 2000;

/// Writes `panels` (title, lines) one above the other to an SVG file at `path`.
pub fn write_svg(path: &Path, panels: &[(String, Vec<Series>)]) -> Result<(), Error> {
    let plot_error = |e: &dyn std::fmt::Display| Error::Plot { path: path.to_path_buf(), message: e.to_string() };
    // The font is embedded (the one `teleglove plan`'s plots use), so text is laid out the same with or without
    // system fonts.
    plotters::style::register_font("sans-serif", FontStyle::Normal, include_bytes!("../../cli/assets/DejaVuSans.ttf"))
        .map_err(|_| plot_error(&"the embedded font cannot be loaded"))?;
    let height = PANEL_HEIGHT * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(&e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for ((title, series), area) in panels.iter().zip(areas) {
        let (t_range, v_range) = ranges(series);
        let mut chart = ChartBuilder::on(&area)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(t_range, v_range)
            .map_err(|e| plot_error(&e))?;
        chart.configure_mesh().x_desc("t (s)").draw().map_err(|e| plot_error(&e))?;
        for (i, (name, points)) in series.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let stride = (points.len() / MAX_POINTS).max(1);
            chart
                .draw_series(LineSeries::new(points.iter().step_by(stride).copied(), color.stroke_width(1)))
                .map_err(|e| plot_error(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_error(&e))?;
    }
    root.present().map_err(|e| plot_error(&e))
}

/// The time and value ranges of all lines, widened where they would be empty.
fn ranges(series: &[Series]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut t0, mut t1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(t, v) in series.iter().flat_map(|(_, p)| p.iter()).filter(|(t, v)| t.is_finite() && v.is_finite()) {
        (t0, t1, v0, v1) = (t0.min(t), t1.max(t), v0.min(v), v1.max(v));
    }
    if t0 >= t1 {
        (t0, t1) = (if t0 == f64::MAX { 0.0 } else { t0 }, if t0 == f64::MAX { 1.0 } else { t0 + 1.0 });
    }
    if v0 >= v1 {
        (v0, v1) = (if v0 == f64::MAX { -0.5 } else { v0 - 0.5 }, if v0 == f64::MAX { 0.5 } else { v0 + 0.5 });
    }
    (t0..t1, v0..v1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_an_svg_with_every_panel_and_line() {
        let dir = std::env::temp_dir().join(format!("teleglove-demo-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("plot.svg");
        let line = |name: &str, k: f64| (name.to_string(), (0..100).map(|i| (i as f64 * 0.01, k * i as f64)).collect());
        let panels = vec![
            ("arm joint commands (rad)".to_string(), vec![line("a1", 0.01), line("a2", -0.02)]),
            ("empty panel".to_string(), Vec::new()),
        ];
        write_svg(&path, &panels).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
        for text in ["arm joint commands (rad)", "empty panel", "a1", "a2"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // The two data lines are the polylines of 100 points (the mesh and the legend marks have a few).
        let long = svg
            .split("<polyline")
            .skip(1)
            .filter(|p| {
                p.split("points=\"").nth(1).is_some_and(|pts| pts.split('"').next().unwrap().split(' ').count() >= 100)
            })
            .count();
        assert_eq!(long, 2, "two data lines");
    }
}
