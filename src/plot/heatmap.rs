//! Heatmaps: panels of cells over two decision coordinates, coloured by one quantity each (the
//! verdict, viridis for the cost, a diverging map for signed single-unit values), with the
//! feasibility contour, seed and optimum markers and their legend (rules in the parent module).

use super::*;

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
    /// Colour scale limits; for `Diverging` the scale is symmetric about zero
    /// (`max(|vmin|, vmax)` on both sides).
    pub vmin: f64,
    pub vmax: f64,
    pub palette: Colors,
    /// Cells drawn in grey instead (e.g. infeasible cells of a cost map), named in the legend
    /// by `masked_label`.
    pub masked: Option<Vec<bool>>,
    pub masked_label: String,
    /// Seed cells `(ix, iy)`, drawn as white-edged black crosses and named in the legend by
    /// `marks_label`.
    pub marks: Vec<(usize, usize)>,
    pub marks_label: String,
    /// Cells whose boundary with the other cells is drawn as a black line (e.g. the feasible
    /// region); `None`: no contour. Columns wrap (x periodic) when `wrap_x`.
    pub contour: Option<Vec<bool>>,
    pub wrap_x: bool,
    /// Points in data coordinates (e.g. the mapped optimum), drawn as white-edged red stars and
    /// named in the legend by `points_label`.
    pub points: Vec<(f64, f64)>,
    pub points_label: String,
}

impl HeatmapPanel {
    /// Position of `v` on the colour map: linear for viridis; for the diverging map symmetric
    /// logarithmic about zero, `0.5 + 0.5 sign(v) ln(1 + |v|/c) / ln(1 + V/c)` with
    /// `V = max(|vmin|, vmax)` and `c = V / 1000`, so that zero is always white and the two
    /// sides use the same scale.
    pub fn normalise(&self, v: f64) -> f64 {
        match self.palette {
            Colors::Viridis => (v - self.vmin) / (self.vmax - self.vmin).max(1e-300),
            Colors::Verdict => {
                if v <= 0.0 {
                    0.0
                } else {
                    1.0
                }
            }
            Colors::Diverging => {
                let big = self.vmin.abs().max(self.vmax.abs()).max(1e-300);
                let c = big / 1000.0;
                0.5 + 0.5 * v.signum() * (v.abs() / c).ln_1p() / (big / c).ln_1p()
            }
        }
    }

    /// Inverse of [`HeatmapPanel::normalise`] (the tests hold the scale to it).
    #[cfg(test)]
    pub(super) fn denormalise(&self, t: f64) -> f64 {
        match self.palette {
            Colors::Viridis | Colors::Verdict => self.vmin + t * (self.vmax - self.vmin),
            Colors::Diverging => {
                let big = self.vmin.abs().max(self.vmax.abs()).max(1e-300);
                let c = big / 1000.0;
                let u = (2.0 * t - 1.0).clamp(-1.0, 1.0);
                u.signum() * c * ((u.abs() * (big / c).ln_1p()).exp() - 1.0)
            }
        }
    }

    /// Colour-bar ticks: (position in [0, 1], label).
    fn ticks(&self) -> Vec<(f64, String)> {
        let fmt = |v: f64| {
            if v == 0.0 {
                "0".to_string()
            } else if v.abs() >= 0.01 && v.abs() < 1000.0 {
                format!("{v:.3}")
                    .trim_end_matches('0')
                    .trim_end_matches('.')
                    .to_string()
            } else {
                format!("{v:.1e}")
            }
        };
        match self.palette {
            Colors::Verdict => vec![],
            Colors::Viridis => labelled_ticks(self.vmin, self.vmax, 7)
                .into_iter()
                .map(|(v, label)| (self.normalise(v), label))
                .collect(),
            Colors::Diverging => {
                let big = self.vmin.abs().max(self.vmax.abs());
                let mut v = vec![(0.5, "0".to_string())];
                for k in [1.0, 0.1, 0.01] {
                    let x = big * k;
                    v.push((self.normalise(x), fmt(x)));
                    v.push((self.normalise(-x), fmt(-x)));
                }
                v
            }
        }
    }
}

/// Give panels that show the same quantity (same palette and colour-bar label) one colour range.
pub fn share_ranges(panels: &mut [HeatmapPanel]) {
    for i in 0..panels.len() {
        let key = (panels[i].palette, panels[i].colorbar_label.clone());
        let same: Vec<usize> = (0..panels.len())
            .filter(|&j| (panels[j].palette, panels[j].colorbar_label.clone()) == key)
            .collect();
        let lo = same.iter().map(|&j| panels[j].vmin).fold(f64::INFINITY, f64::min);
        let hi = same.iter().map(|&j| panels[j].vmax).fold(f64::NEG_INFINITY, f64::max);
        for j in same {
            panels[j].vmin = lo;
            panels[j].vmax = hi;
        }
    }
}

/// Render panels side by side (one row), each with its colour bar (or, for
/// [`Colors::Verdict`], a two-entry key) and a legend strip below (seed marker, points, masked
/// cells). Panels showing the same quantity share one colour range ([`share_ranges`]). Markers
/// are drawn on the whole figure, not the plot area, so those of edge cells are not clipped;
/// the contour follows cell edges.
pub fn render_heatmaps(path: &Path, panels: &[HeatmapPanel], title: &str) -> Result<(), PlotError> {
    let mut panels = panels.to_vec();
    share_ranges(&mut panels);
    let w = (900 * panels.len() as u32).max(MIN_WIDTH);
    let h = 800;
    render_png(path, (w, h), |root| {
        let whole = root.clone();
        let root = root.titled(title, (FONT, fit_font(title, w, 26)))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(&whole, area, panel)?;
        }
        Ok(())
    })
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;
type Area<'b> = plotters::drawing::DrawingArea<plotters::prelude::BitMapBackend<'b>, plotters::coord::Shift>;
type Chart<'a, 'b> = plotters::chart::ChartContext<
    'a,
    plotters::prelude::BitMapBackend<'b>,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// Masked cells' grey.
const MASKED_GREY: plotters::style::RGBColor = plotters::style::RGBColor(190, 190, 190);
/// The points' red.
const POINT_RED: plotters::style::RGBColor = plotters::style::RGBColor(215, 25, 28);

/// One panel in `area` in drawing order: caption, axes, cells, contour, markers (on `whole`),
/// legend strip, then the verdict key or the colour bar.
fn draw_panel(whole: &Area<'_>, area: &Area<'_>, panel: &HeatmapPanel) -> DrawResult {
    use plotters::prelude::*;
    let (aw, ah) = area.dim_in_pixel();
    let (upper, legend) = area.split_vertically(ah as i32 - 50);
    let (main, bar) = upper.split_horizontally(aw as i32 - 150);
    let main = draw_caption(&main, panel, aw)?;
    let mut chart = ChartBuilder::on(&main)
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(panel.x_range.0..panel.x_range.1, panel.y_range.0..panel.y_range.1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&|v| tidy_number(*v))
        .y_label_formatter(&|v| tidy_number(*v))
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()?;
    let dx = (panel.x_range.1 - panel.x_range.0) / panel.nx as f64;
    let dy = (panel.y_range.1 - panel.y_range.0) / panel.ny as f64;
    draw_cells(&mut chart, panel, dx, dy)?;
    if let Some(c) = &panel.contour {
        draw_contour(&mut chart, panel, c, dx, dy)?;
    }
    draw_markers(whole, &chart, panel, dx, dy)?;
    draw_legend_strip(&legend, panel)?;
    if panel.palette == Colors::Verdict {
        draw_verdict_key(&bar, panel)
    } else {
        draw_colour_bar(&bar, panel)
    }
}

/// The panel's title on one line, or on two where one would be too small to read, above the
/// chart (`aw`: the panel's width [px]); returns the area left for the chart.
fn draw_caption<'b>(main: &Area<'b>, panel: &HeatmapPanel, aw: u32) -> Result<Area<'b>, Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let (lines, size) = title_lines(&panel.title, aw - 150, 18, 15);
    let cap_h = (size + 6) * lines.len() as u32 + 6;
    let (cap, main) = main.split_vertically(cap_h);
    let (cw, _) = cap.dim_in_pixel();
    let style = TextStyle::from((FONT, size).into_font())
        .color(&BLACK)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        ));
    for (k, l) in lines.iter().enumerate() {
        cap.draw(&Text::new(
            l.as_str(),
            ((cw / 2) as i32, 6 + k as i32 * (size as i32 + 6)),
            style.clone(),
        ))?;
    }
    Ok(main)
}

/// Every cell as a rectangle `dx` x `dy` in its colour (masked cells grey).
fn draw_cells(chart: &mut Chart<'_, '_>, panel: &HeatmapPanel, dx: f64, dy: f64) -> DrawResult {
    use plotters::prelude::*;
    chart.draw_series(
        (0..panel.ny)
            .flat_map(|iy| (0..panel.nx).map(move |ix| (ix, iy)))
            .map(|(ix, iy)| {
                let i = ix + panel.nx * iy;
                let masked = panel.masked.as_ref().is_some_and(|m| m[i]);
                let color = if masked {
                    MASKED_GREY
                } else {
                    panel.palette.color(panel.normalise(panel.values[i]))
                };
                let x0 = panel.x_range.0 + dx * ix as f64;
                let y0 = panel.y_range.0 + dy * iy as f64;
                Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], color.filled())
            }),
    )?;
    Ok(())
}

/// Contour: the cell edges between a flagged cell of `c` and an unflagged neighbour.
fn draw_contour(chart: &mut Chart<'_, '_>, panel: &HeatmapPanel, c: &[bool], dx: f64, dy: f64) -> DrawResult {
    use plotters::prelude::*;
    let (nx, ny) = (panel.nx, panel.ny);
    let at = |ix: usize, iy: usize| c[ix + nx * iy];
    let mut edges: Vec<[(f64, f64); 2]> = Vec::new();
    for iy in 0..ny {
        for ix in 0..nx {
            let x0 = panel.x_range.0 + dx * ix as f64;
            let y0 = panel.y_range.0 + dy * iy as f64;
            // Right neighbour (wrapping in x when periodic).
            let right = if ix + 1 < nx {
                Some(at(ix + 1, iy))
            } else if panel.wrap_x {
                Some(at(0, iy))
            } else {
                None
            };
            if right.is_some_and(|r| r != at(ix, iy)) {
                edges.push([(x0 + dx, y0), (x0 + dx, y0 + dy)]);
            }
            if iy + 1 < ny && at(ix, iy + 1) != at(ix, iy) {
                edges.push([(x0, y0 + dy), (x0 + dx, y0 + dy)]);
            }
        }
    }
    chart.draw_series(
        edges
            .into_iter()
            .map(|e| PathElement::new(e.to_vec(), BLACK.stroke_width(2))),
    )?;
    Ok(())
}

/// Seed crosses and points, on the whole figure in pixels: not clipped at the plot area's edges.
fn draw_markers(whole: &Area<'_>, chart: &Chart<'_, '_>, panel: &HeatmapPanel, dx: f64, dy: f64) -> DrawResult {
    use plotters::prelude::*;
    let centre = |ix: usize, iy: usize| {
        (
            panel.x_range.0 + dx * (ix as f64 + 0.5),
            panel.y_range.0 + dy * (iy as f64 + 0.5),
        )
    };
    for &(ix, iy) in &panel.marks {
        let p = chart.backend_coord(&centre(ix, iy));
        whole.draw(&Cross::new(p, 9, WHITE.stroke_width(6)))?;
        whole.draw(&Cross::new(p, 8, BLACK.stroke_width(3)))?;
    }
    for &(x, y) in &panel.points {
        let p = chart.backend_coord(&(x, y));
        whole.draw(&Circle::new(p, 10, WHITE.filled()))?;
        whole.draw(&Circle::new(p, 7, POINT_RED.filled()))?;
        whole.draw(&Circle::new(p, 10, BLACK.stroke_width(1)))?;
    }
    Ok(())
}

/// The legend strip below the chart: seed marker, points, boundary, masked cells.
fn draw_legend_strip(legend: &Area<'_>, panel: &HeatmapPanel) -> DrawResult {
    use plotters::prelude::*;
    let mut x = 80;
    let y = 22;
    let advance = |label: &str| 40 + 9 * label.chars().count() as i32;
    if !panel.marks.is_empty() {
        legend.draw(&Cross::new((x, y), 8, BLACK.stroke_width(3)))?;
        legend.draw(&Text::new(panel.marks_label.as_str(), (x + 16, y - 9), (FONT, 16)))?;
        x += advance(&panel.marks_label);
    }
    if !panel.points.is_empty() {
        legend.draw(&Circle::new((x, y), 7, POINT_RED.filled()))?;
        legend.draw(&Text::new(panel.points_label.as_str(), (x + 16, y - 9), (FONT, 16)))?;
        x += advance(&panel.points_label);
    }
    if panel.contour.is_some() {
        legend.draw(&PathElement::new(vec![(x - 10, y), (x + 10, y)], BLACK.stroke_width(2)))?;
        legend.draw(&Text::new("feasibility boundary", (x + 16, y - 9), (FONT, 16)))?;
        x += advance("feasibility boundary");
    }
    if panel.masked.as_ref().is_some_and(|m| m.iter().any(|b| *b)) {
        legend.draw(&Rectangle::new([(x - 8, y - 8), (x + 8, y + 8)], MASKED_GREY.filled()))?;
        legend.draw(&Text::new(panel.masked_label.as_str(), (x + 16, y - 9), (FONT, 16)))?;
    }
    Ok(())
}

/// A two-entry key (feasible, infeasible) instead of a colour bar, for [`Colors::Verdict`].
fn draw_verdict_key(bar: &Area<'_>, panel: &HeatmapPanel) -> DrawResult {
    use plotters::prelude::*;
    let key = bar.margin(60, 0, 4, 4);
    for (k, (c, label)) in [(VERDICT_FEASIBLE, "feasible"), (VERDICT_INFEASIBLE, "infeasible")]
        .into_iter()
        .enumerate()
    {
        let y0 = 40 * k as i32;
        key.draw(&Rectangle::new([(0, y0), (26, y0 + 26)], c.filled()))?;
        key.draw(&Rectangle::new([(0, y0), (26, y0 + 26)], BLACK.stroke_width(1)))?;
        key.draw(&Text::new(label, (32, y0 + 5), (FONT, 16)))?;
    }
    for (k, line) in panel.colorbar_label.split('\n').enumerate() {
        key.draw(&Text::new(line, (0, 100 + 20 * k as i32), (FONT, 14)))?;
    }
    Ok(())
}

/// Colour bar in normalised coordinates, labelled at chosen values.
fn draw_colour_bar(bar: &Area<'_>, panel: &HeatmapPanel) -> DrawResult {
    use plotters::prelude::*;
    let mut cb = ChartBuilder::on(bar)
        .margin_top(50)
        .margin_bottom(62)
        .margin_right(8)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    let ticks = panel.ticks();
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(0)
        .y_desc(panel.colorbar_label.as_str())
        .axis_desc_style((FONT, 15))
        .draw()?;
    let steps = 200;
    cb.draw_series((0..steps).map(|i| {
        let a = i as f64 / steps as f64;
        let b = (i + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], panel.palette.color(0.5 * (a + b)).filled())
    }))?;
    let anchor = TextStyle::from((FONT, 15).into_font()).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Right,
        plotters::style::text_anchor::VPos::Center,
    ));
    cb.draw_series(
        ticks
            .into_iter()
            .filter(|(t, _)| (-crate::tolerance::GRID..=1.0 + crate::tolerance::GRID).contains(t))
            .map(|(t, label)| {
                EmptyElement::at((0.0, t))
                    + PathElement::new(vec![(-6, 0), (0, 0)], BLACK)
                    + Text::new(label, (-9, 0), anchor.clone())
            }),
    )?;
    Ok(())
}
