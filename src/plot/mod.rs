//! Shared plotting (plotters, bitmap backend): the embedded font, atomic PNG output, heatmaps,
//! line panels and the constraint-margin figure.
//!
//! The font is DejaVu Sans (`assets/DejaVuSans.ttf`, Bitstream Vera / DejaVu licence, free to
//! redistribute), embedded in the binary so plots need no system fonts.
//!
//! Figure rules (issue 16): at least [`MIN_WIDTH`] px wide; titles shrink to fit their width;
//! every legend sits in its own strip beside or below the data, never over it; axis labels carry
//! units. Heatmaps (issue 30): one quantity per colour bar. The feasible domain is the verdict
//! alone ([`Colors::Verdict`]: feasible solid blue, infeasible pale grey, a two-entry key, no
//! colour bar), because the worst row's value mixes m, rad and rad/s; the cost is viridis with
//! round ticks ([`labelled_ticks`]); the feasibility boundary is contoured along cell edges; seed
//! and optimum markers are drawn on the whole figure (not clipped at the plot area's edges) and
//! explained in a legend. The diverging map (centred on zero, symmetric-logarithmic within
//! `±V/1000`) stays for single-unit signed quantities. Panels of one figure that show the same
//! quantity (same colour-bar label and palette) share one colour range. Line panels: a logarithmic axis spans at most
//! [`LOG_DECADES`] decades below the largest value (values below are round-off noise), with one
//! label per decade; reference lines (dashed) do not widen the axis, so data are scaled to
//! themselves, not to far-away limits.

use std::path::{Path, PathBuf};
use std::sync::Once;

pub mod frontier;
mod heatmap;
pub mod rehearsal;
pub mod top_view;
pub use heatmap::*;
pub mod trajectory;

pub mod slices;
pub mod twin;

/// Font family name to use in every plot.
pub const FONT: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

/// Register the embedded font with plotters (idempotent, thread-safe).
pub fn ensure_font() {
    FONT_ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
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
    /// The verdict alone, two classes: a value `<= 0` is feasible (solid blue), anything else
    /// (NaN included) infeasible (pale grey). No colour bar: a two-entry key. The depth of a
    /// violation is in each row's own unit and lives in `grid.csv`, not in one colour scale.
    Verdict,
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
            Colors::Verdict => {
                if t <= 0.5 {
                    VERDICT_FEASIBLE
                } else {
                    VERDICT_INFEASIBLE
                }
            }
        }
    }
}

/// [`Colors::Verdict`]: feasible cells (a saturated blue) and infeasible ones (pale grey).
pub const VERDICT_FEASIBLE: plotters::style::RGBColor = plotters::style::RGBColor(24, 86, 170);
pub const VERDICT_INFEASIBLE: plotters::style::RGBColor = plotters::style::RGBColor(232, 229, 222);

/// An axis label without trailing zeros: `-150`, `0.2`, `0.125` (at most three decimals, never
/// `-0`).
pub fn tidy_number(v: f64) -> String {
    let t = format!("{v:.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

/// Round tick values inside `[lo, hi]` with their labels ([`nice_ticks`], [`tick_label`]):
/// about `n` of them, none for an empty or non-finite range.
pub fn labelled_ticks(lo: f64, hi: f64, n: usize) -> Vec<(f64, String)> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![];
    }
    let (t, step) = nice_ticks(lo, hi, n);
    t.into_iter()
        .filter(|v| (lo..=hi).contains(v))
        .map(|v| (v, tick_label(v, step)))
        .collect()
}

/// Smallest figure width [px] (a paper's full column at 150 dpi is about 1100 px).
pub const MIN_WIDTH: u32 = 1200;
/// Decades a logarithmic axis may span below its largest value.
pub const LOG_DECADES: f64 = 6.0;

/// Font size that fits `text` into `width` px (DejaVu Sans averages about 0.55 em per char).
fn fit_font(text: &str, width: u32, max: u32) -> u32 {
    let n = text.chars().count().max(1) as f64;
    ((width as f64 * 0.92 / (0.56 * n)).floor() as u32).clamp(10, max)
}

/// A title broken into at most two lines so that it reads at `min` px or more in `width` px:
/// one line when [`fit_font`] gives at least `min`, else two, split at the `": "` or `", "`
/// nearest the middle (or the space nearest it). Returns the lines and their font size.
fn title_lines(text: &str, width: u32, max: u32, min: u32) -> (Vec<String>, u32) {
    let one = fit_font(text, width, max);
    if one >= min {
        return (vec![text.to_string()], one);
    }
    let mid = text.chars().count() / 2;
    let cut = [": ", ", ", " "].iter().find_map(|sep| {
        text.match_indices(sep)
            .map(|(i, _)| (i, sep.len()))
            .min_by_key(|(i, _)| text[..*i].chars().count().abs_diff(mid))
    });
    let Some((i, n)) = cut else {
        return (vec![text.to_string()], one);
    };
    let sep = &text[i..i + n];
    let first = format!("{}{}", &text[..i], sep.trim_end());
    let second = text[i + n..].to_string();
    let longest = if first.chars().count() > second.chars().count() {
        first.clone()
    } else {
        second.clone()
    };
    (vec![first, second], fit_font(&longest, width, max))
}

/// One line series.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Index into a fixed qualitative palette.
    pub color: usize,
    /// Dashed reference line (e.g. a limit): drawn, but it does not set the axis range.
    pub dashed: bool,
}

/// Qualitative colours for line plots.
pub fn series_color(i: usize) -> plotters::style::RGBColor {
    const C: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = C[i % C.len()];
    plotters::style::RGBColor(r, g, b)
}

/// How a line panel's y axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YAxis {
    /// Linear, ticks at round multiples of 1, 2, 2.5 or 5 times a power of ten.
    Linear,
    /// Logarithmic (values <= 0 are dropped), one label per decade.
    Log,
    /// Symmetric logarithmic ([`SymLog`]): linear within `±c` of zero, logarithmic beyond, so
    /// exact zeros stay on the axis beside values decades apart; ticks at 0 and the decades.
    SymLog,
}

/// A panel of a line-plot figure.
#[derive(Debug, Clone)]
pub struct LinePanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub y_axis: YAxis,
    /// A fixed y range (linear axes), e.g. a joint's whole range between its limits; `None`: the
    /// solid series' range.
    pub y_range: Option<(f64, f64)>,
}

/// Round tick positions covering `[lo, hi]`: multiples `k step` (integer `k`, so zero is an
/// exact `0.0`) of a step of 1, 2, 2.5 or 5 times a power of ten giving about `target` ticks.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let span = (hi - lo).abs();
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return (vec![lo], 1.0);
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * 0.999)
        .unwrap_or(10.0 * mag);
    let (k0, k1) = (
        (lo / step - crate::tolerance::GRID).ceil() as i64,
        (hi / step + crate::tolerance::GRID).floor() as i64,
    );
    ((k0..=k1).map(|k| k as f64 * step).collect(), step)
}

/// Tick label of `v` on an axis with tick spacing `step`: as many decimals as the step needs,
/// scientific notation below 1e-3 or from 1e5 on; zero (of either sign, or within `GRID` steps of
/// it) is always `0`, never `-0.0`.
pub fn tick_label(v: f64, step: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let step = step.abs().max(f64::MIN_POSITIVE);
    if v.abs() < crate::tolerance::GRID * step || v == 0.0 {
        return "0".into();
    }
    // Significant decimals of the step (2.5 needs one more than its power of ten).
    let frac = |x: f64| {
        let e = x.log10().floor();
        let m = x / 10f64.powf(e);
        (e, if (m - m.round()).abs() > 1e-6 { 1 } else { 0 })
    };
    let (es, extra) = frac(step);
    let big = v.abs().max(step);
    let s = if !(1e-3..1e5).contains(&big) {
        let ev = v.abs().log10().floor();
        let digits = (ev - es + extra as f64).max(0.0) as usize;
        format!("{v:.digits$e}")
    } else {
        let decimals = (-es + extra as f64).max(0.0) as usize;
        format!("{v:.decimals$}")
    };
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// A linear f64 axis with the tick positions given (plotters' own f64 axis picks its ticks and
/// formats them itself, which printed "-0.0").
#[derive(Debug, Clone)]
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }

    /// The map of plotters' f64 axis.
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        if self.hi == self.lo {
            return (limit.1 - limit.0) / 2;
        }
        let t = (v - self.lo) / (self.hi - self.lo);
        let len = limit.1 - limit.0;
        if len == 0 {
            return limit.1;
        }
        if t.is_infinite() {
            return if t > 0.0 { limit.1 } else { limit.0 };
        }
        if len > 0 {
            limit.0 + (len as f64 * t + 1e-3).floor() as i32
        } else {
            limit.0 + (len as f64 * t - 1e-3).ceil() as i32
        }
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }
}

/// The symmetric-logarithmic map of [`YAxis::SymLog`]: `t = sign(y) log10(1 + |y| / c)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymLog {
    /// Linear threshold: a power of ten, the smallest nonzero |value| or [`LOG_DECADES`] decades
    /// below the largest, whichever is larger.
    pub c: f64,
}

impl SymLog {
    /// The map for data `ys` (zeros and negative values allowed).
    pub fn for_data(ys: &[f64]) -> SymLog {
        let big = ys.iter().map(|y| y.abs()).filter(|y| y.is_finite()).fold(0.0, f64::max);
        let small = ys
            .iter()
            .map(|y| y.abs())
            .filter(|y| *y > 0.0 && y.is_finite())
            .fold(f64::INFINITY, f64::min);
        let c = if big > 0.0 {
            small.max(big * 10f64.powf(-LOG_DECADES))
        } else {
            1.0
        };
        SymLog {
            c: 10f64.powf(c.log10().floor()),
        }
    }
    pub fn forward(&self, y: f64) -> f64 {
        y.signum() * (y.abs() / self.c).ln_1p() / std::f64::consts::LN_10
    }
    pub fn inverse(&self, t: f64) -> f64 {
        t.signum() * self.c * (10f64.powf(t.abs()) - 1.0)
    }
    /// Tick positions (in `t`) and labels: 0 and the decades from `c` to the first decade at or
    /// above the largest |value| (every `step`-th decade labelled, at most 8).
    pub fn ticks(&self, lo: f64, hi: f64) -> Vec<(f64, String)> {
        let top = lo.abs().max(hi.abs()).max(self.c);
        let (e0, e1) = (self.c.log10().round() as i64, top.log10().ceil() as i64);
        let step = ((e1 - e0 + 1) as usize).div_ceil(8).max(1) as i64;
        let mut out = vec![(0.0, "0".to_string())];
        for e in (e0..=e1).filter(|e| (e - e0) % step == 0) {
            let y = 10f64.powi(e as i32);
            if hi > 0.0 {
                out.push((self.forward(y), format!("1e{e}")));
            }
            if lo < 0.0 {
                out.push((self.forward(-y), format!("-1e{e}")));
            }
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }
}

/// Axis range of a panel: from the solid series only (dashed reference lines are drawn but do
/// not widen it) unless the panel fixes it; a log axis spans at most [`LOG_DECADES`] decades
/// below its top; a symlog axis is returned in its own coordinate `t`.
fn panel_range(panel: &LinePanel) -> (f64, f64, f64, f64) {
    let log = panel.y_axis == YAxis::Log;
    let solid: Vec<(f64, f64)> = panel
        .series
        .iter()
        .filter(|s| !s.dashed)
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log || p.1 > 0.0))
        .collect();
    let all: Vec<(f64, f64)> = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log || p.1 > 0.0))
        .collect();
    let pts = if solid.is_empty() { &all } else { &solid };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, _) in &all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
    }
    for (_, y) in pts {
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if all.is_empty() {
        (x0, x1) = (0.0, 1.0);
    }
    if pts.is_empty() {
        (y0, y1) = if log { (1e-16, 1.0) } else { (0.0, 1.0) };
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    match panel.y_axis {
        YAxis::Log => {
            let top = y1.log10().ceil();
            let bottom = y0.log10().floor().max(top - LOG_DECADES).min(top - 1.0);
            (x0, x1, 10f64.powf(bottom), 10f64.powf(top))
        }
        YAxis::SymLog => {
            let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
            let m = SymLog::for_data(&ys);
            let top = |v: f64| m.forward(v.signum() * 10f64.powf(v.abs().max(m.c).log10().ceil()));
            let (t0, t1) = (
                if y0 < 0.0 { top(y0) } else { 0.0 },
                if y1 > 0.0 { top(y1) } else { 0.0 },
            );
            let pad = 0.04 * (t1 - t0).max(1e-12);
            (x0, x1, t0 - pad, t1 + pad)
        }
        YAxis::Linear => {
            if let Some((lo, hi)) = panel.y_range {
                return (x0, x1, lo, hi);
            }
            let pad = ((y1 - y0) * 0.06).max(crate::tolerance::RELATIVE * y1.abs().max(1.0));
            (x0, x1, y0 - pad, y1 + pad)
        }
    }
}

/// Render line panels in a grid of `rows x cols`; each panel has its legend in a strip to its
/// right (outside the data).
pub fn render_lines(path: &Path, panels: &[LinePanel], rows: usize, cols: usize, title: &str) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let legend_w = 250u32;
    let w = (560 * cols as u32).max(MIN_WIDTH);
    let size = (w, (380 * rows as u32 + 60).max(640));
    render_png(path, size, |root| {
        let root = root.titled(title, (FONT, fit_font(title, w, 26)))?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let (aw, _) = area.dim_in_pixel();
            let labelled: Vec<&Series> = panel.series.iter().filter(|s| !s.label.is_empty()).collect();
            // A legend only where it tells lines apart (one line: the title names it).
            let lw = if labelled.len() < 2 { 0 } else { legend_w.min(aw / 3) };
            let (main, legend) = area.split_horizontally(aw as i32 - lw as i32);
            let (x0, x1, y0, y1) = panel_range(panel);
            let cap = (FONT, fit_font(&panel.title, aw - lw, 18));
            let (xt, xstep) = nice_ticks(x0, x1, 6);
            let x_fmt = move |v: &f64| tick_label(*v, xstep);
            if panel.y_axis == YAxis::Log {
                let decades = (y1.log10() - y0.log10()).round() as usize;
                let step = decades.div_ceil(8).max(1);
                let mut chart = ChartBuilder::on(&main)
                    .caption(&panel.title, cap)
                    .margin(10)
                    .x_label_area_size(48)
                    .y_label_area_size(78)
                    .build_cartesian_2d(
                        Ticked {
                            lo: x0,
                            hi: x1,
                            ticks: xt.clone(),
                        },
                        (y0..y1).log_scale(),
                    )?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .label_style((FONT, 14))
                    .axis_desc_style((FONT, 16))
                    .x_label_formatter(&x_fmt)
                    .y_labels(decades + 1)
                    .y_label_formatter(&move |v: &f64| {
                        let e = v.log10();
                        if (e - e.round()).abs() < 1e-6 && (e.round() as i64).rem_euclid(step as i64) == 0 {
                            format!("1e{}", e.round() as i64)
                        } else {
                            String::new()
                        }
                    })
                    .draw()?;
                for s in &panel.series {
                    let c = series_color(s.color);
                    let data: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .map(|p| (p.0, p.1.max(y0)))
                        .filter(|p| p.1.is_finite())
                        .collect();
                    if s.dashed {
                        chart.draw_series(DashedLineSeries::new(data, 8, 5, c.stroke_width(2)))?;
                    } else {
                        chart.draw_series(LineSeries::new(data, c.stroke_width(2)))?;
                    }
                }
            } else {
                // Linear, or symlog drawn in its coordinate t with ticks at 0 and the decades.
                let symlog = (panel.y_axis == YAxis::SymLog).then(|| {
                    let ys: Vec<f64> = panel
                        .series
                        .iter()
                        .filter(|s| !s.dashed)
                        .flat_map(|s| s.points.iter().map(|p| p.1))
                        .collect();
                    SymLog::for_data(&ys)
                });
                let (yt, ystep, labels): (Vec<f64>, f64, Vec<(f64, String)>) = match &symlog {
                    Some(m) => {
                        let t = m.ticks(m.inverse(y0), m.inverse(y1));
                        (t.iter().map(|p| p.0).collect(), 1.0, t)
                    }
                    None => {
                        let (t, st) = nice_ticks(y0, y1, 7);
                        (t, st, Vec::new())
                    }
                };
                let y_fmt = move |v: &f64| match labels.iter().find(|p| (p.0 - *v).abs() < crate::tolerance::GRID) {
                    Some(p) => p.1.clone(),
                    None => tick_label(*v, ystep),
                };
                let mut chart = ChartBuilder::on(&main)
                    .caption(&panel.title, cap)
                    .margin(10)
                    .x_label_area_size(48)
                    .y_label_area_size(78)
                    .build_cartesian_2d(
                        Ticked {
                            lo: x0,
                            hi: x1,
                            ticks: xt.clone(),
                        },
                        Ticked {
                            lo: y0,
                            hi: y1,
                            ticks: yt,
                        },
                    )?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .label_style((FONT, 14))
                    .axis_desc_style((FONT, 16))
                    .x_label_formatter(&x_fmt)
                    .y_label_formatter(&y_fmt)
                    .draw()?;
                let map = |y: f64| symlog.map(|m| m.forward(y)).unwrap_or(y);
                for s in &panel.series {
                    let c = series_color(s.color);
                    let data: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, map(p.1).clamp(y0, y1))).collect();
                    if s.dashed {
                        // A reference line outside the axis range is not drawn (its value is in
                        // the legend when labelled).
                        if s.points.iter().all(|p| map(p.1) < y0 || map(p.1) > y1) {
                            continue;
                        }
                        chart.draw_series(DashedLineSeries::new(data, 8, 5, c.stroke_width(2)))?;
                    } else {
                        chart.draw_series(LineSeries::new(data, c.stroke_width(2)))?;
                    }
                }
            }
            // Legend strip to the right of the panel.
            let mut y = 50;
            for s in labelled.iter().filter(|_| lw > 0) {
                let c = series_color(s.color);
                if s.dashed {
                    legend.draw(&PathElement::new(vec![(4, y), (12, y)], c.stroke_width(2)))?;
                    legend.draw(&PathElement::new(vec![(17, y), (25, y)], c.stroke_width(2)))?;
                } else {
                    legend.draw(&PathElement::new(vec![(4, y), (25, y)], c.stroke_width(3)))?;
                }
                legend.draw(&Text::new(
                    s.label.clone(),
                    (30, y - 8),
                    (FONT, fit_font(&s.label, lw.saturating_sub(32), 14)),
                ))?;
                y += 24;
            }
        }
        Ok(())
    })
}

/// Worst value per sample of one constraint group, for [`render_constraint_margins`].
#[derive(Debug, Clone)]
pub struct GroupSeries {
    /// Group name (e.g. `joint_speed`).
    pub name: String,
    /// Unit of g in this group (`rad`, `rad/s`, `m`).
    pub unit: String,
    /// `max` over the group's rows at each sample (g <= 0 is feasible).
    pub worst: Vec<f64>,
}

/// Constraint values against time: one panel per unit (angles, speeds, distances), one line per
/// constraint group (its worst row at each sample) and the zero line (the limit with its margin;
/// above it the sample is infeasible). `time` and every `worst` have one value per sample.
/// The unit of a [`GroupSeries`] given as the peak's fraction of its limit (the path rows):
/// drawn against 1 (the limit) on an axis fitted to the trace, `> 1` violated.
pub const FRACTION_OF_LIMIT: &str = "fraction of the [motion] limit";

pub fn render_constraint_margins(
    path: &Path,
    title: &str,
    time: &[f64],
    time_label: &str,
    groups: &[GroupSeries],
) -> Result<(), PlotError> {
    let mut units: Vec<&str> = Vec::new();
    for g in groups {
        if !units.contains(&g.unit.as_str()) {
            units.push(&g.unit);
        }
    }
    let (t0, t1) = (
        time.first().copied().unwrap_or(0.0),
        time.last().copied().unwrap_or(1.0),
    );
    let panels: Vec<LinePanel> = units
        .iter()
        .map(|u| {
            let mut series: Vec<Series> = groups
                .iter()
                .enumerate()
                .filter(|(_, g)| g.unit == *u)
                .map(|(i, g)| {
                    let worst = g.worst.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    // g is signed (<= 0 holds); a fraction of the limit is not.
                    let max = if *u == FRACTION_OF_LIMIT {
                        if worst.abs() >= 0.01 {
                            format!("{worst:.3}")
                        } else {
                            format!("{worst:.2e}")
                        }
                    } else {
                        format!("{worst:+.3}")
                    };
                    Series {
                        label: format!("{} (max {max})", g.name),
                        points: time.iter().copied().zip(g.worst.iter().copied()).collect(),
                        color: i,
                        dashed: false,
                    }
                })
                .collect();
            if *u == FRACTION_OF_LIMIT {
                // Peaks against their limits: the axis fits the trace (the limit line is drawn
                // where the trace comes near it; its value is in the legend).
                series.push(Series {
                    label: "1: the limit".into(),
                    points: vec![(t0, 1.0), (t1, 1.0)],
                    color: 7,
                    dashed: true,
                });
                return LinePanel {
                    title: "path rows: acceleration and jerk peaks / [motion] limit (> 1 violated)".into(),
                    x_label: time_label.into(),
                    y_label: "peak / limit [-]".into(),
                    series,
                    y_axis: YAxis::Linear,
                    y_range: None,
                };
            }
            series.push(Series {
                label: "g = 0: limit with margin".into(),
                points: vec![(t0, 0.0), (t1, 0.0)],
                color: 7,
                dashed: true,
            });
            // The zero line must be inside the axis: add it as a solid-range anchor by giving the
            // range computation a point at zero through an unlabelled, zero-length solid series.
            series.push(Series {
                label: String::new(),
                points: vec![(t0, 0.0)],
                color: 7,
                dashed: false,
            });
            LinePanel {
                title: format!("constraints in {u} (g > 0 violated)"),
                x_label: time_label.into(),
                y_label: format!("g [{u}]"),
                series,
                y_axis: YAxis::Linear,
                y_range: None,
            }
        })
        .collect();
    let rows = panels.len().max(1);
    render_lines(path, &panels, rows, 1, title)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(vmin: f64, vmax: f64, palette: Colors, label: &str) -> HeatmapPanel {
        HeatmapPanel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            colorbar_label: label.into(),
            nx: 1,
            ny: 1,
            x_range: (0.0, 1.0),
            y_range: (0.0, 1.0),
            values: vec![0.0],
            vmin,
            vmax,
            palette,
            masked: None,
            masked_label: String::new(),
            marks: vec![],
            marks_label: String::new(),
            contour: None,
            wrap_x: false,
            points: vec![],
            points_label: String::new(),
        }
    }

    #[test]
    fn axis_numbers_are_tidy() {
        assert_eq!(tidy_number(-150.0), "-150");
        assert_eq!(tidy_number(0.2), "0.2");
        assert_eq!(tidy_number(-0.0001), "0");
        assert_eq!(tidy_number(0.125), "0.125");
    }

    #[test]
    fn labelled_ticks_are_round_and_inside() {
        let t = labelled_ticks(0.1137, 0.2391, 7);
        let labels: Vec<&str> = t.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["0.12", "0.14", "0.16", "0.18", "0.20", "0.22"]);
        assert!(t.iter().all(|(v, _)| (0.1137..=0.2391).contains(v)));
        let z = labelled_ticks(-0.05, 0.05, 4);
        assert!(z.iter().any(|(v, l)| *v == 0.0 && l == "0"), "{z:?}");
        let minus_zero = |l: &str| l.starts_with('-') && l[1..].parse::<f64>() == Ok(0.0);
        assert!(z.iter().all(|(_, l)| !minus_zero(l)), "{z:?}");
        assert!(labelled_ticks(1.0, 1.0, 5).is_empty());
    }

    #[test]
    fn diverging_scale_is_centred_symmetric_and_invertible() {
        let p = panel(-0.3, 2.0, Colors::Diverging, "g");
        assert_eq!(p.normalise(0.0), 0.5);
        assert!((p.normalise(2.0) - 1.0).abs() < 1e-12 && (p.normalise(-2.0)).abs() < 1e-12);
        for v in [-1.5, -0.01, 1e-4, 0.7] {
            assert!((p.normalise(v) + p.normalise(-v) - 1.0).abs() < 1e-12);
            assert!((p.denormalise(p.normalise(v)) - v).abs() < 1e-12 * v.abs().max(1.0));
        }
        // Small values stay visible: 1 % of the range is past a fifth of the half-scale.
        assert!(p.normalise(0.02) > 0.6);
    }

    #[test]
    fn panels_of_one_quantity_share_a_range() {
        let mut ps = vec![
            panel(-1.0, 0.5, Colors::Diverging, "g"),
            panel(-0.2, 3.0, Colors::Diverging, "g"),
            panel(1.0, 2.0, Colors::Viridis, "cost"),
        ];
        share_ranges(&mut ps);
        assert_eq!((ps[0].vmin, ps[0].vmax), (-1.0, 3.0));
        assert_eq!((ps[1].vmin, ps[1].vmax), (-1.0, 3.0));
        assert_eq!((ps[2].vmin, ps[2].vmax), (1.0, 2.0));
    }

    #[test]
    fn line_ranges_follow_the_data_not_the_limits() {
        let p = LinePanel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: vec![
                Series {
                    label: "q".into(),
                    points: vec![(0.0, -0.01), (1.0, 0.02)],
                    color: 0,
                    dashed: false,
                },
                Series {
                    label: String::new(),
                    points: vec![(0.0, 4.0), (1.0, 4.0)],
                    color: 3,
                    dashed: true,
                },
            ],
            y_axis: YAxis::Linear,
            y_range: None,
        };
        let (_, _, y0, y1) = panel_range(&p);
        assert!(y0 > -0.02 && y1 < 0.03, "{y0} {y1}");
        let log = LinePanel {
            series: vec![Series {
                label: "e".into(),
                points: vec![(0.0, 1e-300), (1.0, 1e-9)],
                color: 0,
                dashed: false,
            }],
            y_axis: YAxis::Log,
            ..p
        };
        let (_, _, y0, y1) = panel_range(&log);
        assert_eq!(y1, 1e-9);
        assert!((y0 / 1e-15 - 1.0).abs() < 1e-9, "{y0}");
    }

    #[test]
    fn tick_labels_never_read_minus_zero() {
        assert_eq!(tick_label(-0.0, 0.2), "0");
        assert_eq!(tick_label(-1e-17, 0.2), "0");
        assert_eq!(tick_label(0.0, 0.2), "0");
        // The constraints figure's metre panel: ticks from -1.0 to 0.0 by 0.2.
        let (t, step) = nice_ticks(-1.02, 0.01, 6);
        let labels: Vec<String> = t.iter().map(|v| tick_label(*v, step)).collect();
        assert_eq!(labels, ["-1.0", "-0.8", "-0.6", "-0.4", "-0.2", "0"]);
        assert!(labels.iter().all(|l| l != "-0.0" && l != "-0"));
        // Steps of 2.5 keep their decimal; small and large values go scientific.
        let (t, step) = nice_ticks(0.0, 0.1, 4);
        assert!((step - 0.025).abs() < 1e-15, "{step}");
        assert_eq!(tick_label(t[1], step), "0.025");
        assert_eq!(tick_label(2.0e-12, 1e-12), "2e-12");
        assert_eq!(tick_label(1.5e-5, 5e-6), "1.5e-5");
        assert_eq!(tick_label(-170.0, 50.0), "-170");
        assert_eq!(tick_label(2.0e6, 1e6), "2e6");
        assert_eq!(tick_label(750.0, 250.0), "750");
        assert_eq!(tick_label(0.75, 0.25), "0.75");
    }

    #[test]
    fn nice_ticks_cover_the_range_with_round_steps() {
        let (t, step) = nice_ticks(-3.3, 7.1, 6);
        assert_eq!(step, 2.0);
        assert_eq!(t, [-2.0, 0.0, 2.0, 4.0, 6.0]);
        assert!(t.iter().any(|v| *v == 0.0 && v.is_sign_positive()));
        let (t, _) = nice_ticks(5.0, 5.0, 6);
        assert_eq!(t, [5.0]);
    }

    #[test]
    fn symlog_keeps_zeros_and_labels_decades() {
        let ys = [0.0, 0.0, 3e-16, 2e-12, 8e-9];
        let m = SymLog::for_data(&ys);
        assert_eq!(m.c, 1e-15, "the smallest nonzero decade is above 8e-9 x 1e-6");
        assert_eq!(m.forward(0.0), 0.0);
        for y in [0.0, 3e-16, 2e-12, 8e-9, -4e-10] {
            assert!(
                (m.inverse(m.forward(y)) - y).abs() <= 1e-12 * y.abs().max(1e-300),
                "{y}"
            );
        }
        // Monotone, and a value ten times larger sits about a unit higher above c.
        assert!(m.forward(2e-12) < m.forward(8e-9));
        assert!((m.forward(1e-9) - m.forward(1e-10) - 1.0).abs() < 1e-4);
        let ticks = m.ticks(0.0, 8e-9);
        assert_eq!(ticks[0], (0.0, "0".to_string()));
        let labels: Vec<&str> = ticks.iter().map(|t| t.1.as_str()).collect();
        assert!(labels.len() >= 4 && labels.contains(&"1e-8"), "{labels:?}");
        // The panel range in t reaches the first decade above the data and shows zero.
        let p = LinePanel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: vec![Series {
                label: String::new(),
                points: ys.iter().enumerate().map(|(i, y)| (i as f64, *y)).collect(),
                color: 0,
                dashed: false,
            }],
            y_axis: YAxis::SymLog,
            y_range: None,
        };
        let (_, _, t0, t1) = panel_range(&p);
        assert!(
            t0 < 0.0 && t1 > m.forward(1e-8) && t1 < m.forward(1e-8) * 1.1,
            "{t0} {t1}"
        );
    }
}
