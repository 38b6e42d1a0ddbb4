//! The report's plots: drawn with `plotters` into an RGB buffer and written as PNG with `image`.
//!
//! Text goes through plotters' `ab_glyph` font path with egui's embedded Ubuntu-Light, registered
//! once as the `sans-serif` family: no system font or font library is looked up.

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// Errors of the drawing closures (plotters' error types are generic over the backend).
type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// The drawing area every plot function draws on.
type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Font family the report registers.
const FAMILY: &str = "sans-serif";

/// Register the embedded font (once per process).
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        let bytes: &'static [u8] = epaint_default_fonts::UBUNTU_LIGHT;
        [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic]
            .iter()
            .all(|s| plotters::style::register_font(FAMILY, *s, bytes).is_ok())
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("cannot register the embedded plot font"))
    }
}

/// Draw `w`×`h` pixels with `draw` and write them to `path` as PNG.
fn draw_png(path: &Path, w: u32, h: u32, draw: impl FnOnce(&Area<'_>) -> DrawResult) -> Result<()> {
    ensure_font()?;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        // The buffer is exactly w·h·3 bytes, the size `with_buffer` requires.
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        draw(&root).map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).context("plot buffer size")?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("cannot encode PNG")?;
    brdf_core::io::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Tick labels without trailing ".0" noise: integers as integers, else one or two decimals
/// (an exponent below 0.01).
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a >= 10.0 || (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else if a >= 0.01 {
        format!("{v:.2}")
    } else {
        format!("{v:.0e}")
    }
}

fn font(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

/// Linear interpolation through colour stops (t in [0, 1]).
fn ramp(stops: &[(f64, [u8; 3])], t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
            let m = |a: u8, b: u8| (a as f64 + u * (b as f64 - a as f64)).round() as u8;
            return RGBColor(m(c0[0], c1[0]), m(c0[1], c1[1]), m(c0[2], c1[2]));
        }
    }
    let c = stops.last().map(|s| s.1).unwrap_or([0, 0, 0]);
    RGBColor(c[0], c[1], c[2])
}

/// A perceptually ordered sequential map (viridis' stops).
pub fn sequential(t: f64) -> RGBColor {
    ramp(
        &[
            (0.0, [68, 1, 84]),
            (0.25, [59, 82, 139]),
            (0.5, [33, 145, 140]),
            (0.75, [94, 201, 98]),
            (1.0, [253, 231, 37]),
        ],
        t,
    )
}

/// A diverging blue–white–red map, t = 0.5 white.
pub fn diverging(t: f64) -> RGBColor {
    ramp(
        &[
            (0.0, [33, 102, 172]),
            (0.25, [146, 197, 222]),
            (0.5, [247, 247, 247]),
            (0.75, [244, 165, 130]),
            (1.0, [178, 24, 43]),
        ],
        t,
    )
}

/// Colour of the diffuse class.
pub const DIFFUSE: RGBColor = RGBColor(33, 102, 172);
/// Colour of the specular class.
pub const SPECULAR: RGBColor = RGBColor(214, 96, 77);

/// A vertical colour bar in `area` from `lo` to `hi`.
fn colorbar(
    area: &Area<'_>,
    lo: f64,
    hi: f64,
    map: fn(f64) -> RGBColor,
    label: &str,
) -> DrawResult {
    let mut chart = ChartBuilder::on(area)
        .margin_top(24)
        .margin_bottom(34)
        .margin_right(4)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .y_desc(label)
        .label_style(font(12))
        .axis_desc_style(font(12))
        .draw()?;
    let n = 64;
    chart.draw_series((0..n).map(|i| {
        let a = lo + (hi - lo) * i as f64 / n as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            map((i as f64 + 0.5) / n as f64).filled(),
        )
    }))?;
    Ok(())
}

/// One heat-map panel: `values[row][col]` (None: no stored cell, drawn grey).
pub struct HeatPanel {
    /// Panel title.
    pub title: String,
    /// Rows (y, bottom to top) of columns (x, left to right).
    pub values: Vec<Vec<Option<f64>>>,
}

/// Panels of signed fields (PCs) in a grid, each scaled symmetrically to its own largest |value|,
/// with axis ranges `x` and `y` (degrees).
pub fn heat_panels(
    path: &Path,
    panels: &[HeatPanel],
    cols: usize,
    x: (f64, f64, &str),
    y: (f64, f64, &str),
) -> Result<()> {
    let rows = panels.len().div_ceil(cols.max(1));
    let (w, h) = (cols as u32 * 230, rows as u32 * 230);
    draw_png(path, w, h, |root| {
        let areas = root.split_evenly((rows, cols));
        for (p, area) in panels.iter().zip(areas.iter()) {
            let ny = p.values.len();
            let nx = p.values.first().map_or(0, Vec::len);
            let m = p
                .values
                .iter()
                .flatten()
                .flatten()
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(1e-30);
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, font(14))
                .margin(6)
                .x_label_area_size(30)
                .y_label_area_size(36)
                .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
            chart
                .configure_mesh()
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .disable_mesh()
                .x_labels(4)
                .y_labels(4)
                .x_desc(x.2)
                .y_desc(y.2)
                .label_style(font(11))
                .axis_desc_style(font(12))
                .draw()?;
            let dx = (x.1 - x.0) / nx.max(1) as f64;
            let dy = (y.1 - y.0) / ny.max(1) as f64;
            chart.draw_series(p.values.iter().enumerate().flat_map(|(r, row)| {
                row.iter().enumerate().map(move |(c, v)| {
                    let color = match v {
                        Some(v) => diverging(0.5 + 0.5 * v / m),
                        None => RGBColor(190, 190, 190),
                    };
                    let (x0, y0) = (x.0 + c as f64 * dx, y.0 + r as f64 * dy);
                    Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], color.filled())
                })
            }))?;
        }
        Ok(())
    })
}

/// A named series of points.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Draw as a line (else as dots).
    pub line: bool,
}

/// Lines/dots over a linear x axis and a log y axis, with optional vertical and horizontal
/// marker lines (value, label).
#[allow(clippy::too_many_arguments)]
pub fn log_plot(
    path: &Path,
    size: (u32, u32),
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
    vlines: &[(f64, &str)],
    hlines: &[(f64, &str)],
    legend: SeriesLabelPosition,
) -> Result<()> {
    let pts = || series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1) = pts().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let ys = pts().map(|p| p.1).filter(|y| *y > 0.0 && y.is_finite());
    let (mut y0, mut y1) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    for (v, _) in hlines {
        y0 = y0.min(*v);
        y1 = y1.max(*v);
    }
    if x0 >= x1 {
        (x0, x1) = (x0.min(0.0), x0.max(0.0) + 1.0);
    }
    if !(y0 > 0.0 && y1 > y0) {
        (y0, y1) = (1e-3, 1.0);
    }
    let (y0, y1) = (y0 / 1.6, y1 * 1.6);
    draw_png(path, size.0, size.1, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, font(16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(font(12))
            .axis_desc_style(font(13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (v, label) in vlines {
            chart
                .draw_series(LineSeries::new(
                    [(*v, y0), (*v, y1)],
                    RGBColor(120, 120, 120).stroke_width(1),
                ))?
                .label(*label)
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RGBColor(120, 120, 120)));
        }
        for (v, label) in hlines {
            chart
                .draw_series(LineSeries::new([(x0, *v), (x1, *v)], BLACK.stroke_width(1)))?
                .label(*label)
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
        }
        for s in series {
            let c = s.color;
            let valid = s
                .points
                .iter()
                .copied()
                .filter(|p| p.1 > 0.0 && p.1.is_finite());
            if s.line {
                chart
                    .draw_series(LineSeries::new(valid, c.stroke_width(2)))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2))
                    });
            } else {
                chart
                    .draw_series(valid.map(|p| Circle::new(p, 3, c.filled())))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(font(12))
            .position(legend)
            .draw()?;
        Ok(())
    })
}

/// One scatter panel: points (x, y, colour value in [0, 1]).
pub struct ScatterPanel {
    /// Title.
    pub title: String,
    /// Axis labels.
    pub x_desc: String,
    /// Axis labels.
    pub y_desc: String,
    /// Points.
    pub points: Vec<(f64, f64, f64)>,
}

/// Scatter panels in a grid coloured by a value in [0, 1] through the sequential map, with one
/// colour bar labelled `bar` on the right.
pub fn scatter_panels(path: &Path, panels: &[ScatterPanel], cols: usize, bar: &str) -> Result<()> {
    let rows = panels.len().div_ceil(cols.max(1));
    let (w, h) = (cols as u32 * 340 + 80, rows as u32 * 300);
    draw_png(path, w, h, |root| {
        let (left, right) = root.split_horizontally(w - 80);
        let areas = left.split_evenly((rows, cols));
        for (p, area) in panels.iter().zip(areas.iter()) {
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for (x, y, _) in &p.points {
                x0 = x0.min(*x);
                x1 = x1.max(*x);
                y0 = y0.min(*y);
                y1 = y1.max(*y);
            }
            let pad = |a: f64, b: f64| {
                let d = (b - a).abs().max(1e-9) * 0.05;
                (a - d, b + d)
            };
            let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, font(14))
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(44)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .x_labels(6)
                .x_desc(p.x_desc.as_str())
                .y_desc(p.y_desc.as_str())
                .label_style(font(11))
                .axis_desc_style(font(12))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            // Low values first so the few specular points are drawn on top.
            let mut pts = p.points.clone();
            pts.sort_by(|a, b| a.2.total_cmp(&b.2));
            chart.draw_series(
                pts.iter()
                    .map(|(x, y, v)| Circle::new((*x, *y), 3, sequential(*v).filled())),
            )?;
        }
        colorbar(&right, 0.0, 1.0, sequential, bar)?;
        Ok(())
    })
}

/// A 2-D slice of an attribute over two PCs through a point.
pub struct SlicePlot {
    /// Title.
    pub title: String,
    /// Axis labels.
    pub x_desc: String,
    /// Axis labels.
    pub y_desc: String,
    /// Ranges.
    pub x_range: (f64, f64),
    /// Ranges.
    pub y_range: (f64, f64),
    /// Attribute value per pixel row (bottom to top) and column, with whether the pixel is inside
    /// the hull section.
    pub field: Vec<Vec<(f64, bool)>>,
    /// The edit path (in this plane).
    pub path: Vec<(f64, f64)>,
    /// The rated materials projected onto the plane (context: the hull's shadow).
    pub dots: Vec<(f64, f64)>,
    /// Marked points (x, y, label).
    pub marks: Vec<(f64, f64, String)>,
    /// Colour bar label.
    pub bar: String,
}

/// Draw a [`SlicePlot`]: the attribute through the sequential map (outside the hull section
/// washed out), the rated materials' projections as grey dots, the path as a blue line, marks
/// as labelled dots.
pub fn slice_plot(path: &Path, s: &SlicePlot) -> Result<()> {
    let (w, h) = (440u32, 360u32);
    draw_png(path, w, h, |root| {
        let (left, right) = root.split_horizontally(w - 76);
        let mut chart = ChartBuilder::on(&left)
            .caption(&s.title, font(14))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(44)
            .build_cartesian_2d(s.x_range.0..s.x_range.1, s.y_range.0..s.y_range.1)?;
        chart
            .configure_mesh()
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .disable_mesh()
            .x_desc(s.x_desc.as_str())
            .y_desc(s.y_desc.as_str())
            .label_style(font(11))
            .axis_desc_style(font(12))
            .draw()?;
        let ny = s.field.len().max(1);
        let nx = s.field.first().map_or(1, Vec::len).max(1);
        let dx = (s.x_range.1 - s.x_range.0) / nx as f64;
        let dy = (s.y_range.1 - s.y_range.0) / ny as f64;
        chart.draw_series(s.field.iter().enumerate().flat_map(|(r, row)| {
            row.iter().enumerate().map(move |(c, (v, inside))| {
                let base = sequential(*v);
                let color = if *inside {
                    base
                } else {
                    let m = |a: u8| ((a as f64) * 0.35 + 255.0 * 0.65) as u8;
                    RGBColor(m(base.0), m(base.1), m(base.2))
                };
                let (x0, y0) = (s.x_range.0 + c as f64 * dx, s.y_range.0 + r as f64 * dy);
                Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], color.filled())
            })
        }))?;
        let (xr, yr) = (s.x_range, s.y_range);
        let shown = |p: &&(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
        chart.draw_series(
            s.dots
                .iter()
                .filter(shown)
                .map(|p| Circle::new(*p, 2, RGBColor(90, 90, 90).filled())),
        )?;
        let blue = RGBColor(20, 60, 230);
        // Consecutive duplicates dropped (a zero-length wide segment has no direction).
        let min_step = 1e-6 * ((xr.1 - xr.0).abs() + (yr.1 - yr.0).abs());
        let mut path: Vec<(f64, f64)> = Vec::with_capacity(s.path.len());
        for p in &s.path {
            if path
                .last()
                .is_none_or(|q| (p.0 - q.0).abs() + (p.1 - q.1).abs() > min_step)
            {
                path.push(*p);
            }
        }
        // One element per segment, so no mitre joins (a turn back on itself would draw a
        // long mitre spike).
        chart.draw_series(
            path.windows(2)
                .map(|w| PathElement::new([w[0], w[1]], blue.stroke_width(3))),
        )?;
        for (x, y, label) in &s.marks {
            chart.draw_series([Circle::new((*x, *y), 5, WHITE.filled())])?;
            chart.draw_series([Circle::new((*x, *y), 5, BLACK.stroke_width(2))])?;
            chart.draw_series([
                EmptyElement::at((*x, *y)) + Text::new(label.clone(), (8, -6), font(13))
            ])?;
        }
        colorbar(&right, 0.0, 1.0, sequential, &s.bar)?;
        Ok(())
    })
}

/// Lines over linear axes (error vs number of components).
pub fn line_plot(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<()> {
    let pts = || series.iter().flat_map(|s| s.points.iter());
    let x1 = pts().map(|p| p.0).fold(1.0f64, f64::max);
    let y1 = pts()
        .map(|p| p.1)
        .filter(|y| y.is_finite())
        .fold(0.0f64, f64::max)
        * 1.08;
    draw_png(path, 560, 340, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, font(16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..x1 + 0.5, 0.0..y1.max(1e-9))?;
        chart
            .configure_mesh()
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(font(12))
            .axis_desc_style(font(13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for s in series {
            let c = s.color;
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
            chart.draw_series(s.points.iter().map(|p| Circle::new(*p, 3, c.filled())))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(font(12))
            .draw()?;
        Ok(())
    })
}

/// A histogram of values in [lo, hi] with `bins` bins.
pub fn histogram(
    path: &Path,
    title: &str,
    x_desc: &str,
    values: &[f64],
    (lo, hi): (f64, f64),
    bins: usize,
) -> Result<()> {
    let bins = bins.max(1);
    let mut counts = vec![0usize; bins];
    for v in values {
        let t = ((v - lo) / (hi - lo) * bins as f64).floor();
        let i = if t.is_finite() {
            t.clamp(0.0, (bins - 1) as f64) as usize
        } else {
            0
        };
        counts[i] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
    draw_png(path, 560, 300, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, font(16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(lo..hi, 0.0..top)?;
        chart
            .configure_mesh()
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .x_desc(x_desc)
            .y_desc("edits")
            .label_style(font(12))
            .axis_desc_style(font(13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let bw = (hi - lo) / bins as f64;
        chart.draw_series(counts.iter().enumerate().map(|(i, c)| {
            let x0 = lo + i as f64 * bw;
            Rectangle::new([(x0, 0.0), (x0 + bw * 0.92, *c as f64)], DIFFUSE.filled())
        }))?;
        Ok(())
    })
}
