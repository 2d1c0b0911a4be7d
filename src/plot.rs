//! Shared plotting plumbing (plotters, bitmap backend): the embedded font and atomic PNG output.
//!
//! The font is DejaVu Sans (`assets/DejaVuSans.ttf`, Bitstream Vera / DejaVu licence, free to
//! redistribute), embedded in the binary so plots need no system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

/// Font family name to use in every plot.
pub const FONT: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

/// Register the embedded font with plotters (idempotent, thread-safe).
pub fn ensure_font() {
    FONT_ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        for style in [plotters::style::FontStyle::Normal, plotters::style::FontStyle::Bold] {
            let _ = plotters::style::register_font(FONT, style, bytes);
        }
    });
}

/// Plot failure naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{path}: plotting failed: {message}")]
pub struct PlotError {
    pub path: PathBuf,
    pub message: String,
}

impl PlotError {
    pub fn new(path: &Path, e: impl std::fmt::Display) -> Self {
        Self {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// Draw into a temporary PNG beside `path` with `draw`, then rename it to `path`.
pub fn render_png<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
where
    F: FnOnce(
        plotters::drawing::DrawingArea<plotters::prelude::BitMapBackend<'_>, plotters::coord::Shift>,
    ) -> Result<(), Box<dyn std::error::Error>>,
{
    use plotters::prelude::*;
    ensure_font();
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() {
            std::fs::create_dir_all(parent).map_err(|e| PlotError::new(path, e))?;
        }
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp.png", std::process::id()));
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(root.clone())?;
        root.present()?;
        Ok(())
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| PlotError::new(path, e)),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(PlotError::new(path, e))
        }
    }
}

/// Colour maps for heatmaps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colors {
    /// Perceptually uniform (viridis-like), for costs.
    Viridis,
    /// Diverging blue–white–red centred on zero, for constraint values (blue = feasible).
    Diverging,
}

fn lerp(a: (f64, f64, f64), b: (f64, f64, f64), t: f64) -> plotters::style::RGBColor {
    let c = |x: f64, y: f64| (x + (y - x) * t).round().clamp(0.0, 255.0) as u8;
    plotters::style::RGBColor(c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

impl Colors {
    /// Colour of a value normalised to [0, 1] (diverging: 0.5 is zero).
    pub fn color(self, t: f64) -> plotters::style::RGBColor {
        let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 1.0 };
        match self {
            Colors::Viridis => {
                const STOPS: [(f64, f64, f64); 5] = [
                    (68.0, 1.0, 84.0),
                    (59.0, 82.0, 139.0),
                    (33.0, 145.0, 140.0),
                    (94.0, 201.0, 98.0),
                    (253.0, 231.0, 37.0),
                ];
                let x = t * 4.0;
                let i = (x.floor() as usize).min(3);
                lerp(STOPS[i], STOPS[i + 1], x - i as f64)
            }
            Colors::Diverging => {
                let blue = (33.0, 102.0, 172.0);
                let white = (247.0, 247.0, 247.0);
                let red = (178.0, 24.0, 43.0);
                if t < 0.5 {
                    lerp(blue, white, t / 0.5)
                } else {
                    lerp(white, red, (t - 0.5) / 0.5)
                }
            }
        }
    }
}

/// One heatmap panel: `values[ix + nx * iy]` over `x_range` (columns) and `y_range` (rows).
#[derive(Debug, Clone)]
pub struct HeatmapPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub colorbar_label: String,
    pub nx: usize,
    pub ny: usize,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub values: Vec<f64>,
    /// Colour scale limits; for `Diverging` the scale is symmetric about zero.
    pub vmin: f64,
    pub vmax: f64,
    pub palette: Colors,
    /// Cells drawn in grey instead (e.g. infeasible cells of a cost map).
    pub masked: Option<Vec<bool>>,
    /// Cells outlined in black (e.g. seeds).
    pub marks: Vec<(usize, usize)>,
}

impl HeatmapPanel {
    /// Position of `v` on the colour map: linear for viridis; for the diverging map, negative
    /// values are scaled by `|vmin|` and positive ones by `vmax` so that zero is always white.
    pub fn normalise(&self, v: f64) -> f64 {
        match self.palette {
            Colors::Viridis => (v - self.vmin) / (self.vmax - self.vmin).max(1e-300),
            Colors::Diverging => {
                if v < 0.0 {
                    0.5 - 0.5 * v / self.vmin.min(-1e-300)
                } else {
                    0.5 + 0.5 * v / self.vmax.max(1e-300)
                }
            }
        }
    }
}

/// Render panels side by side (one row) with a colour bar each.
pub fn render_heatmaps(path: &Path, panels: &[HeatmapPanel], title: &str) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let w = 640 * panels.len() as u32;
    render_png(path, (w.max(640), 560), |root| {
        let root = root.titled(title, (FONT, 22))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let (main, bar) = area.split_horizontally(area.dim_in_pixel().0 as i32 - 110);
            let mut chart = ChartBuilder::on(&main)
                .caption(&panel.title, (FONT, 17))
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(panel.x_range.0..panel.x_range.1, panel.y_range.0..panel.y_range.1)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 15))
                .draw()?;
            let dx = (panel.x_range.1 - panel.x_range.0) / panel.nx as f64;
            let dy = (panel.y_range.1 - panel.y_range.0) / panel.ny as f64;
            let norm = |v: f64| panel.normalise(v);
            chart.draw_series(
                (0..panel.ny)
                    .flat_map(|iy| (0..panel.nx).map(move |ix| (ix, iy)))
                    .map(|(ix, iy)| {
                        let i = ix + panel.nx * iy;
                        let masked = panel.masked.as_ref().is_some_and(|m| m[i]);
                        let color = if masked {
                            RGBColor(190, 190, 190)
                        } else {
                            panel.palette.color(norm(panel.values[i]))
                        };
                        let x0 = panel.x_range.0 + dx * ix as f64;
                        let y0 = panel.y_range.0 + dy * iy as f64;
                        Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], color.filled())
                    }),
            )?;
            chart.draw_series(panel.marks.iter().map(|&(ix, iy)| {
                let x0 = panel.x_range.0 + dx * ix as f64;
                let y0 = panel.y_range.0 + dy * iy as f64;
                Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], BLACK.stroke_width(2))
            }))?;
            // colour bar
            let (lo, hi) = (
                panel.vmin,
                if panel.vmax > panel.vmin {
                    panel.vmax
                } else {
                    panel.vmin + 1.0
                },
            );
            let mut cb = ChartBuilder::on(&bar)
                .margin_top(40)
                .margin_bottom(55)
                .margin_right(5)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..1.0, lo..hi)?;
            cb.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_desc(panel.colorbar_label.as_str())
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()?;
            let steps = 100;
            cb.draw_series((0..steps).map(|i| {
                let a = lo + (hi - lo) * i as f64 / steps as f64;
                let b = lo + (hi - lo) * (i + 1) as f64 / steps as f64;
                Rectangle::new(
                    [(0.0, a), (1.0, b)],
                    panel.palette.color(panel.normalise(0.5 * (a + b))).filled(),
                )
            }))?;
        }
        Ok(())
    })
}

/// One line series.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Index into a fixed qualitative palette.
    pub color: usize,
    /// Dashed reference line (e.g. a limit).
    pub dashed: bool,
}

/// Qualitative colours for line plots.
pub fn series_color(i: usize) -> plotters::style::RGBColor {
    const C: [(u8, u8, u8); 8] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
    ];
    let (r, g, b) = C[i % C.len()];
    plotters::style::RGBColor(r, g, b)
}

/// A panel of a line-plot figure.
#[derive(Debug, Clone)]
pub struct LinePanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic y axis (values <= 0 are dropped).
    pub log_y: bool,
}

/// Render line panels in a grid of `rows x cols`.
pub fn render_lines(path: &Path, panels: &[LinePanel], rows: usize, cols: usize, title: &str) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let size = (440 * cols as u32, 300 * rows as u32 + 40);
    render_png(path, size, |root| {
        let root = root.titled(title, (FONT, 22))?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let pts: Vec<(f64, f64)> = panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().copied())
                .filter(|p| p.0.is_finite() && p.1.is_finite() && (!panel.log_y || p.1 > 0.0))
                .collect();
            let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for (x, y) in &pts {
                x0 = x0.min(*x);
                x1 = x1.max(*x);
                y0 = y0.min(*y);
                y1 = y1.max(*y);
            }
            if pts.is_empty() {
                (x0, x1, y0, y1) = (0.0, 1.0, 1e-16, 1.0);
            }
            if x1 <= x0 {
                x1 = x0 + 1.0;
            }
            if panel.log_y {
                let (a, b) = (y0.log10().floor(), y1.log10().ceil().max(y0.log10().floor() + 1.0));
                let mut chart = ChartBuilder::on(area)
                    .caption(&panel.title, (FONT, 16))
                    .margin(8)
                    .x_label_area_size(40)
                    .y_label_area_size(70)
                    .build_cartesian_2d(x0..x1, (10f64.powf(a)..10f64.powf(b)).log_scale())?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .label_style((FONT, 12))
                    .axis_desc_style((FONT, 14))
                    .y_label_formatter(&|v| format!("{v:.0e}"))
                    .draw()?;
                for s in &panel.series {
                    let c = series_color(s.color);
                    let data: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .copied()
                        .filter(|p| p.1 > 0.0 && p.1.is_finite())
                        .collect();
                    chart
                        .draw_series(LineSeries::new(data, c.stroke_width(2)))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
                }
                chart
                    .configure_series_labels()
                    .label_font((FONT, 12))
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()?;
            } else {
                let pad = ((y1 - y0) * 0.05).max(1e-12);
                let mut chart = ChartBuilder::on(area)
                    .caption(&panel.title, (FONT, 16))
                    .margin(8)
                    .x_label_area_size(40)
                    .y_label_area_size(70)
                    .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .label_style((FONT, 12))
                    .axis_desc_style((FONT, 14))
                    .draw()?;
                for s in &panel.series {
                    let c = series_color(s.color);
                    let style = c.stroke_width(if s.dashed { 1 } else { 2 });
                    if s.dashed {
                        chart.draw_series(DashedLineSeries::new(s.points.clone(), 6, 4, style))?;
                    } else {
                        chart
                            .draw_series(LineSeries::new(s.points.clone(), style))?
                            .label(s.label.as_str())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
                    }
                }
                chart
                    .configure_series_labels()
                    .label_font((FONT, 12))
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()?;
            }
        }
        Ok(())
    })
}
