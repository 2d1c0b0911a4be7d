//! Figure of the segmented trajectory (thesis fig. 2): the camera path in N [km] in 3-D,
//! northern legs red, southern legs blue, diamond markers at the cuts (first sample of every
//! leg after the first), the target centre as a black dot and its north pole `+z_T` (at the
//! first sample, `C_NT z`: the hemisphere rule's axis, so northern legs lie on its side) as a
//! green segment from the centre ending in an arrowhead marked `N`, its direction in N given in
//! the legend. plotters draws its second coordinate vertically, so the N axes are passed as
//! (x_N, z_N, y_N): z_N is up in the figure. A pole with a negative `z_N` (Itokawa's, declination
//! -66 deg: a retrograde rotator, whose positive pole lies south of the equator of N) points down.
//! Each leg's id (`1.1`, `1.2`, ...) is written beside its middle sample, and the Sun direction
//! `s` of the first sample (unit, from the target towards the Sun) is an orange segment from
//! the centre ending in a dot marked `Sun`, its direction in N given in the legend.
//!
//! Drawn here, not in [`crate::mission`], which gives the data (the samples and the legs) and
//! draws nothing.

use std::path::Path;

use plotters::prelude::*;

use super::{render_png, PlotError, FONT};
use crate::mission::legs::{Hemisphere, Leg};
use crate::mission::Mission;

/// The pole segment in plotting coordinates `(x_N, z_N, y_N)` [km]: from the target centre to
/// `length` km along the north pole `+z_T = C_NT z` of the first sample.
fn pole_segment(m: &Mission, length: f64) -> [(f64, f64, f64); 2] {
    let n = m.samples[0].q_nt * nalgebra::Vector3::z() * length;
    [(0.0, 0.0, 0.0), (n.x, n.z, n.y)]
}

/// Draw the 3-D leg plot to `path` (PNG, 1200 x 1000 px), atomically.
pub fn legs_png(m: &Mission, legs: &[Leg], path: &Path) -> Result<(), PlotError> {
    let km: Vec<(f64, f64, f64)> = m
        .samples
        .iter()
        .map(|s| (s.r.x / 1e3, s.r.z / 1e3, s.r.y / 1e3))
        .collect();
    if km.is_empty() {
        return Err(PlotError::new(path, "mission has no samples"));
    }
    // Equal-aspect cube around the trajectory and the origin.
    let mut lo = [0.0f64; 3];
    let mut hi = [0.0f64; 3];
    for p in &km {
        for (j, c) in [p.0, p.1, p.2].into_iter().enumerate() {
            lo[j] = lo[j].min(c);
            hi[j] = hi[j].max(c);
        }
    }
    let half = (0..3).map(|j| hi[j] - lo[j]).fold(0.0f64, f64::max).max(1e-3) * 0.55;
    let mid: Vec<f64> = (0..3).map(|j| 0.5 * (lo[j] + hi[j])).collect();
    let range = |j: usize| (mid[j] - half)..(mid[j] + half);
    let title = format!(
        "{}: {} legs ({} samples), camera path in N; labels: leg ids",
        m.name,
        legs.len(),
        km.len()
    );

    render_png(path, (1200, 1000), |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 28))
            .margin(20)
            .build_cartesian_3d(range(0), range(1), range(2))?;
        chart.with_projection(|mut p| {
            p.pitch = 0.45;
            p.yaw = 0.7;
            p.scale = 0.85;
            p.into_matrix()
        });
        chart
            .configure_axes()
            .label_style((FONT, 14))
            .max_light_lines(4)
            .draw()?;
        // Axis titles at the far end of each axis.
        let (x0, y0, z0) = (range(0).start, range(1).start, range(2).start);
        let (x1, y1, z1) = (range(0).end, range(1).end, range(2).end);
        let ts = TextStyle::from((FONT, 18).into_font()).color(&BLACK);
        chart.draw_series([
            Text::new("x_N [km]", (x1, y0, z0), ts.clone()),
            Text::new("z_N [km]", (x0, y1, z0), ts.clone()),
            Text::new("y_N [km]", (x0, y0, z1), ts.clone()),
        ])?;
        let mut labelled = [false, false];
        for leg in legs {
            let end = (leg.end + 1).min(km.len());
            let pts = km.get(leg.start..end).unwrap_or(&[]).to_vec();
            let (color, name, slot) = match leg.hemisphere {
                Hemisphere::North => (RED, "northern legs", 0),
                Hemisphere::South => (BLUE, "southern legs", 1),
            };
            let series = chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
            if !labelled[slot] {
                labelled[slot] = true;
                series
                    .label(name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
            }
        }
        // Leg ids beside each leg's middle sample.
        let id_style = TextStyle::from((FONT, 17).into_font()).color(&BLACK);
        chart.draw_series(legs.iter().filter_map(|leg| {
            let mid = (leg.start + leg.end.saturating_sub(1)) / 2;
            km.get(mid)
                .map(|p| EmptyElement::at(*p) + Text::new(leg.id.clone(), (6, -18), id_style.clone()))
        }))?;
        // The Sun direction at the first sample.
        let sun = m.samples[0].sun.map(|v| if v.abs() < 0.005 { 0.0 } else { v });
        let orange = RGBColor(230, 120, 0);
        let sun_tip = (sun.x * 0.3 * half, sun.z * 0.3 * half, sun.y * 0.3 * half);
        chart
            .draw_series(LineSeries::new([(0.0, 0.0, 0.0), sun_tip], orange.stroke_width(3)))?
            .label(format!(
                "Sun direction s at t0 = ({:.2}, {:.2}, {:.2}) in N",
                sun.x, sun.y, sun.z
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], orange.stroke_width(3)));
        chart.draw_series(std::iter::once(
            EmptyElement::at(sun_tip)
                + Circle::new((0, 0), 6, orange.filled())
                + Text::new("Sun", (8, -8), TextStyle::from((FONT, 20).into_font()).color(&orange)),
        ))?;
        let cuts: Vec<(f64, f64, f64)> = legs.iter().skip(1).filter_map(|l| km.get(l.start).copied()).collect();
        chart
            .draw_series(
                cuts.into_iter().map(|p| {
                    EmptyElement::at(p) + Polygon::new(vec![(0, -7), (6, 0), (0, 7), (-6, 0)], BLACK.filled())
                }),
            )?
            .label("cuts (manoeuvre / hemisphere change)")
            .legend(|(x, y)| {
                Polygon::new(
                    vec![(x + 12, y - 6), (x + 17, y), (x + 12, y + 6), (x + 7, y)],
                    BLACK.filled(),
                )
            });
        let [(_, _, _), tip] = pole_segment(m, 0.4 * half);
        let green = RGBColor(0, 150, 0);
        // Components rounded to 2 decimals without a "-0.00".
        let n = (m.samples[0].q_nt * nalgebra::Vector3::z()).map(|v| if v.abs() < 0.005 { 0.0 } else { v });
        chart
            .draw_series(LineSeries::new([(0.0, 0.0, 0.0), tip], green.stroke_width(3)))?
            .label(format!(
                "target north pole +z_T at t0 = ({:.2}, {:.2}, {:.2}) in N",
                n.x, n.y, n.z
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], green.stroke_width(3)));
        chart.draw_series(std::iter::once(
            EmptyElement::at(tip)
                + Circle::new((0, 0), 6, green.filled())
                + Text::new("N", (8, -8), TextStyle::from((FONT, 20).into_font()).color(&green)),
        ))?;
        chart
            .draw_series(std::iter::once(Circle::new((0.0, 0.0, 0.0), 5, BLACK.filled())))?
            .label("target centre")
            .legend(|(x, y)| Circle::new((x + 12, y), 4, BLACK.filled()));
        chart
            .configure_series_labels()
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pole_segment_is_the_north_pole_in_plotting_axes() {
        let m = crate::mission::demo::demo(crate::mission::body::Body::Itokawa).mission;
        let [o, tip] = pole_segment(&m, 1.0);
        assert_eq!(o, (0.0, 0.0, 0.0));
        // Back from (x, z, y) to N: the body's pole (RA 90.53 deg, Dec -66.30 deg): the figure's
        // vertical (z_N) component is sin(dec) < 0, so the segment points down.
        let pole = crate::mission::body::Body::Itokawa.pole();
        let n = nalgebra::Vector3::new(tip.0, tip.2, tip.1);
        assert!((n - pole).norm() < 1e-12, "{n:?} vs {pole:?}");
        assert!(tip.1 < -0.9);
        // Northern legs lie on its side: the first northern sample has r . pole >= 0.
        let legs = crate::mission::legs::segment(&m, &crate::mission::legs::SegmentConfig::default());
        let north = legs.iter().find(|l| l.hemisphere == super::Hemisphere::North).unwrap();
        let s = &m.samples[north.start + 1];
        assert!((s.q_nt.inverse() * s.r).z >= 0.0);
    }
}
