//! The length-scale frontier's figure (`frontier.png`): legs (rows) against dL on a log axis,
//! the scanned verdicts as dots (green maps whole, red not), the intervals on which a leg maps
//! whole as bars, 1/2000 and 1/669 marked, and the recommended mockup scale
//! ([`crate::frontier::choose_scale`]) as a dashed blue line, with the planner's verdict on every
//! leg there ([`crate::frontier::check_choice`]) as triangles beside it. The data are
//! [`crate::frontier::frontier`]'s.

use super::{render_png, PlotError, FONT};
use crate::frontier::{Frontier, MARKS};
use plotters::prelude::*;
use std::path::Path;

/// The figure: legs (rows) x dL (log axis); scanned and bisected verdicts coloured, the
/// intervals drawn as bars, 1/2000 and 1/669 marked.
pub fn figure(path: &Path, f: &Frontier) -> Result<(), PlotError> {
    let n = f.legs.len();
    let (lo, hi) = (f.settings.from / 1.15, f.settings.to * 1.15);
    let green = RGBColor(40, 160, 70);
    let red = RGBColor(210, 60, 50);
    render_png(path, (1400, 160 + 48 * n as u32), |root| {
        let mut chart =
            ChartBuilder::on(&root)
                .caption(
                    format!(
                    "dL frontier per leg, {}: dots scanned (green whole, red not), bars intervals (ends to {:.0} %){}",
                    f.mission,
                    100.0 * f.settings.rel,
                    match &f.recommended {
                        Some(c) => format!(
                            "; dashes: mockup scale 1/{:.0}, {} of {n} whole{}",
                            1.0 / c.scale,
                            c.whole.len(),
                            if c.checked { " (triangles: the planner's check)" } else { "" }
                        ),
                        None => String::new(),
                    }
                ),
                    (FONT, 16),
                )
                .margin(20)
                .x_label_area_size(55)
                .y_label_area_size(70)
                .build_cartesian_2d((lo..hi).log_scale(), -0.5..(n as f64 - 0.5))?;
        chart
            .configure_mesh()
            .x_desc("length scale dL [facility m per mission m], log axis")
            .y_desc("leg")
            .y_labels(n)
            .y_label_formatter(&|y| {
                let i = y.round() as isize;
                if (y - i as f64).abs() < 1e-6 && i >= 0 && (i as usize) < n {
                    f.legs[n - 1 - i as usize].leg.clone()
                } else {
                    String::new()
                }
            })
            .x_labels(8)
            .x_label_formatter(&|x| format!("1/{:.0}", 1.0 / x))
            .light_line_style(WHITE)
            .disable_y_mesh()
            .label_style((FONT, 16))
            .draw()?;
        for (i, l) in f.legs.iter().enumerate() {
            let y = (n - 1 - i) as f64;
            for [a, b] in &l.intervals {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(*a, y - 0.3), (*b, y + 0.3)],
                    green.mix(0.35).filled(),
                )))?;
            }
            chart.draw_series(l.scan.iter().map(|p| {
                let c = if p.feasible { green } else { red };
                Circle::new((p.scale, y), 6, c.filled())
            }))?;
        }
        if let Some(c) = &f.recommended {
            let blue = RGBColor(30, 90, 200);
            let (top, bottom) = (n as f64 - 0.5, -0.5);
            // Dashes along the line, 1/20 of the chart's height each.
            let dash = (top - bottom) / 20.0;
            chart.draw_series((0..10).map(|i| {
                let y0 = bottom + 2.0 * i as f64 * dash;
                PathElement::new(vec![(c.scale, y0), (c.scale, y0 + dash)], blue.stroke_width(3))
            }))?;
            if c.checked {
                // The planner's check at the pick: green maps whole, red not.
                chart.draw_series(f.legs.iter().enumerate().map(|(i, l)| {
                    let y = (n - 1 - i) as f64;
                    let col = if c.whole.contains(&l.leg) { green } else { red };
                    TriangleMarker::new((c.scale * 1.12, y), 9, col.filled())
                }))?;
            }
        }
        for (m, name) in [(MARKS[0], "1/2000"), (MARKS[1], "1/669")] {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(m, -0.5), (m, n as f64 - 0.5)],
                BLACK.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                name.to_string(),
                (m * 1.02, n as f64 - 0.55),
                (FONT, 16).into_font(),
            )))?;
        }
        Ok(())
    })
}
