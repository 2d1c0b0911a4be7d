//! The explorer's maps (thesis figs. 8–9) as heatmap panels: one kept x2 slice of an
//! [`Exploration`] becomes a feasible-domain panel and a cost panel.
//!
//! Contract: [`slice_panels`] only reads the exploration's data (the slice's cell briefs, its
//! grid, the seeds and optima given) and returns [`HeatmapPanel`]s; [`super::render_heatmaps`]
//! draws them. The explorer itself draws nothing.

use super::{Colors, HeatmapPanel};
use crate::explore::stream::Slice;
use crate::explore::{Exploration, Grid, Seed};

/// One slice's cell values in cell order (`i1 + n1 i3`): worst row, cost, infeasible, settled.
struct SliceValues {
    g_max: Vec<f64>,
    cost: Vec<f64>,
    /// Infeasible cells (settled cells with their box's verdict).
    mask: Vec<bool>,
    /// Cells settled by an adaptive exploration, not evaluated.
    settled: Vec<bool>,
}

impl SliceValues {
    fn of(slice: &Slice, g: &Grid) -> Self {
        let mut v = SliceValues {
            g_max: Vec::with_capacity(g.n1 * g.n3),
            cost: Vec::with_capacity(g.n1 * g.n3),
            mask: Vec::with_capacity(g.n1 * g.n3),
            settled: Vec::with_capacity(g.n1 * g.n3),
        };
        for c in &slice.cells {
            v.g_max.push(c.brief.g_max);
            v.cost.push(c.brief.cost);
            v.mask.push(!c.feasible);
            v.settled.push(!c.evaluated);
        }
        v
    }

    /// Diverging scale centred on g = 0, symmetric, over the whole range of the slice (the
    /// plot's symmetric-log scale keeps the structure near zero visible on both sides).
    fn g_range(&self) -> (f64, f64) {
        let gmin = self
            .g_max
            .iter()
            .cloned()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::min)
            .min(-1e-6);
        let gmax = self
            .g_max
            .iter()
            .cloned()
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-6);
        (gmin, gmax)
    }

    /// The cost's range over the feasible cells (over every cell when none is feasible).
    fn cost_range(&self) -> (f64, f64) {
        let cv = &self.cost;
        let feasible_costs: Vec<f64> = cv
            .iter()
            .zip(&self.mask)
            .filter(|(_, m)| !**m)
            .map(|(c, _)| *c)
            .collect();
        if feasible_costs.is_empty() {
            (
                cv.iter().cloned().fold(f64::INFINITY, f64::min),
                cv.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        } else {
            (
                feasible_costs.iter().cloned().fold(f64::INFINITY, f64::min),
                feasible_costs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        }
    }
}

/// What both panels of a slice share: axes, marks, points and the contour.
struct Common {
    x_range: (f64, f64),
    y_range: (f64, f64),
    marks: Vec<(usize, usize)>,
    marks_label: String,
    points: Vec<(f64, f64)>,
    points_label: String,
    feasible_cells: Vec<bool>,
}

/// The seeds lying in slice `i2` as cells `(i1, i3)`, and the legend's words for them.
fn seed_marks(g: &Grid, i2: usize, seeds: &[Seed]) -> (Vec<(usize, usize)>, String) {
    let marks: Vec<(usize, usize)> = seeds
        .iter()
        .filter_map(|s| {
            let (i1, j2, i3) = g.unindex(s.cell);
            (j2 == i2).then_some((i1, i3))
        })
        .collect();
    let marks_label = if seeds.first().is_none_or(|s| s.feasible) {
        "seed: best cell of a basin"
    } else {
        "seed: local minimum of the violation"
    }
    .to_string();
    (marks, marks_label)
}

/// The panels' data ranges: x1 [deg] with cell i1 centred on its x1 = -180 + 360 i1 / n1
/// (periodic), and x3 [-] with half a cell on either side.
fn axis_ranges(g: &Grid) -> ((f64, f64), (f64, f64)) {
    let x3_span = crate::mapping::X3_RANGE.1 - crate::mapping::X3_RANGE.0;
    let dx3 = if g.n3 > 1 { x3_span / (g.n3 - 1) as f64 } else { x3_span };
    let half1 = 180.0 / g.n1 as f64;
    let x_range = (-180.0 - half1, 180.0 - half1);
    let y_range = (g.x3(0) - dx3 / 2.0, g.x3(g.n3 - 1) + dx3 / 2.0);
    (x_range, y_range)
}

/// Optima on the slice at `x2` (x2 within half a step; any x2 on a single slice) as points
/// (x1 [deg] wrapped into `x_range`, x3), and the legend's words for them.
fn optima_on_slice(g: &Grid, x2: f64, x_range: (f64, f64), optima: &[[f64; 3]]) -> (Vec<(f64, f64)>, String) {
    let half_step = if g.n2 > 1 {
        0.5 * (g.x2(1) - g.x2(0)).abs()
    } else {
        f64::INFINITY
    };
    let on_slice: Vec<&[f64; 3]> = optima
        .iter()
        .filter(|o| (o[1] - x2).abs() <= half_step + 1e-15)
        .collect();
    let points: Vec<(f64, f64)> = on_slice
        .iter()
        .map(|o| {
            let deg = o[0].to_degrees();
            (deg - 360.0 * ((deg - x_range.0) / 360.0).floor(), o[2])
        })
        .collect();
    let points_label = match on_slice.as_slice() {
        [] => String::new(),
        [o] if (o[1] - x2).abs() > 1e-12 => format!("mapped optimum (its x2 = {:.4} rad/s)", o[1]),
        [_] => "mapped optimum".into(),
        _ => "mapped optima".into(),
    };
    (points, points_label)
}

/// Heatmap panels of one kept x2 slice ([`Exploration::slices`]): (the feasible domain as the
/// verdict alone, two classes, [`Colors::Verdict`]; the cost, mean mu1 over the leg, on the
/// feasible cells), both with the feasibility boundary contoured, `seeds` marked where they lie
/// in the slice and `optima` (x = (x1 [rad], x2, x3), e.g. the mapped optimum) drawn at their
/// own (x1, x3) when their x2 lies within half an x2 step of the slice's (always, for a
/// single-slice grid; the legend then gives their x2).
pub fn slice_panels(
    ex: &Exploration,
    slice: &Slice,
    label: &str,
    seeds: &[Seed],
    optima: &[[f64; 3]],
) -> (HeatmapPanel, HeatmapPanel) {
    let g = &ex.grid;
    let i2 = slice.i2;
    let v = SliceValues::of(slice, g);
    let (marks, marks_label) = seed_marks(g, i2, seeds);
    let (x_range, y_range) = axis_ranges(g);
    let x2 = g.x2(i2);
    let (points, points_label) = optima_on_slice(g, x2, x_range, optima);
    let common = Common {
        x_range,
        y_range,
        marks,
        marks_label,
        points,
        points_label,
        feasible_cells: v.mask.iter().map(|m| !m).collect(),
    };
    let dom = domain_panel(&v, &common, label, x2, g);
    let cost = cost_panel(v, common, label, x2, g);
    (dom, cost)
}

/// The feasible-domain panel: the verdict alone, settled cells masked.
fn domain_panel(v: &SliceValues, common: &Common, label: &str, x2: f64, g: &Grid) -> HeatmapPanel {
    let (gmin, gmax) = v.g_range();
    let mask = &v.mask;
    let settled = &v.settled;
    let feasible = mask.iter().filter(|m| !**m).count() as f64 / mask.len() as f64;
    let any_settled = settled.iter().any(|s| *s);
    let evaluated_note = if any_settled {
        format!(
            ", adaptive: {} of {} cells evaluated",
            settled.iter().filter(|s| !**s).count(),
            settled.len()
        )
    } else {
        String::new()
    };
    HeatmapPanel {
        title: format!(
            "{label}: feasible domain at x2 = {x2:.4} rad/s (feasible fraction of this x2 slice {:.1} %{evaluated_note})",
            100.0 * feasible
        ),
        x_label: "x1 [deg]".into(),
        y_label: "x3 [-]".into(),
        colorbar_label: "verdict on every\nsample and row\n(margins per row\nin grid.csv)".into(),
        nx: g.n1,
        ny: g.n3,
        x_range: common.x_range,
        y_range: common.y_range,
        values: v.g_max.clone(),
        vmin: gmin,
        vmax: gmax,
        palette: Colors::Verdict,
        masked: any_settled.then(|| settled.clone()),
        masked_label: "settled, not evaluated (adaptive)".into(),
        marks: common.marks.clone(),
        marks_label: common.marks_label.clone(),
        contour: Some(common.feasible_cells.clone()),
        wrap_x: true,
        points: common.points.clone(),
        points_label: common.points_label.clone(),
    }
}

/// The cost panel: mean mu1 on the feasible evaluated cells, the others masked.
fn cost_panel(v: SliceValues, common: Common, label: &str, x2: f64, g: &Grid) -> HeatmapPanel {
    let (cmin, cmax) = v.cost_range();
    let any_settled = v.settled.iter().any(|s| *s);
    let cost_mask: Vec<bool> = v.mask.iter().zip(&v.settled).map(|(m, s)| *m || *s).collect();
    HeatmapPanel {
        title: format!("{label}: cost at x2 = {x2:.4} rad/s"),
        x_label: "x1 [deg]".into(),
        y_label: "x3 [-]".into(),
        colorbar_label: "cost: mean mu1 of both arms [-], lower is better".into(),
        nx: g.n1,
        ny: g.n3,
        x_range: common.x_range,
        y_range: common.y_range,
        values: v.cost,
        vmin: cmin,
        vmax: if cmax > cmin { cmax } else { cmin + 1.0 },
        palette: Colors::Viridis,
        masked: Some(cost_mask),
        masked_label: if any_settled {
            "infeasible or not evaluated".into()
        } else {
            "infeasible cell".into()
        },
        marks: common.marks,
        marks_label: common.marks_label,
        contour: Some(common.feasible_cells),
        wrap_x: true,
        points: common.points,
        points_label: common.points_label,
    }
}
