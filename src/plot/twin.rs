//! The digital-twin figure (thesis fig. 7) of one sample of a mapped leg: the facility's cage,
//! both arms as their collision capsules, the lamp and its beam, the mockup and the camera
//! frustum, from above (x–y) and from the side (x–z), with a legend strip below the views.
//!
//! Contract: [`render_twin`] draws a [`TwinScene`] (data computed by [`crate::snapshot`]) into
//! one PNG and computes nothing of the mapping; the beam's length (`exit_length`), its clip to
//! the cage (`clip_to_rect`) and the mockup's outline (`convex_hull`) are pure geometry of the
//! drawing.

use super::{render_png, series_color, PlotError, FONT};
use crate::constraints::Capsule;
use crate::facility::Facility;
use crate::roles::{Robot, Roles};
use crate::rotation::Pose;
use nalgebra::Vector3;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// What the twin figure shows: the facility, both arms' capsules (robot 1 first), the lamp's
/// capsule, the camera and target poses in F, the mockup's scaled semi-axes [m] and the title.
pub struct TwinScene<'a> {
    pub facility: &'a Facility,
    pub caps: &'a [[Capsule; 6]; 2],
    pub lamp: &'a Capsule,
    pub camera: &'a Pose,
    pub target: &'a Pose,
    pub semi_axes: [f64; 3],
    pub title: &'a str,
}

const GOLD: RGBColor = RGBColor(218, 165, 32);
const BEAM: RGBColor = RGBColor(255, 236, 140);
const CAGE: RGBColor = RGBColor(60, 60, 60);
const MOCKUP: RGBColor = RGBColor(140, 90, 40);

type DrawResult = Result<(), Box<dyn std::error::Error>>;
type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One view: the axes of F it shows (`i` across, `j` up), its caption and its data ranges.
struct View<'s> {
    i: usize,
    j: usize,
    caption: &'s str,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

/// What every view draws, computed once: the scene, the lamp beam's origin, axis, radius and
/// length, the camera's half field of view and the mockup's surface points in F.
struct Prepared<'s> {
    scene: &'s TwinScene<'s>,
    lamp_p: Vector3<f64>,
    lamp_s: Vector3<f64>,
    lamp_r: f64,
    beam_len: f64,
    half_fov: f64,
    surface: Vec<Vector3<f64>>,
}

/// Render `scene` into `path` (1600 x 820 px): the top and side views, then the legend.
pub fn render_twin(path: &Path, scene: &TwinScene) -> Result<(), PlotError> {
    let fac = scene.facility;
    let c = &fac.cage;
    let half_fov = (fac.camera.width as f64 / 2.0 / fac.camera.fx).atan();
    let lamp_p = Vector3::from(fac.lamp.position);
    let lamp_s = fac.lamp_axis();
    let lamp_r = fac.lamp.radius;
    let beam_len = exit_length(&lamp_p, &lamp_s, [c.x[0], c.y[0], c.z[0]], [c.x[1], c.y[1], c.z[1]]);
    let prepared = Prepared {
        scene,
        lamp_p,
        lamp_s,
        lamp_r,
        beam_len,
        half_fov,
        surface: mockup_surface(scene.target, scene.semi_axes),
    };
    render_png(path, (1600, 820), |root| {
        let root = root.titled(scene.title, (FONT, 24))?;
        let (views_area, legend) = root.split_vertically(720);
        let (a, b) = views_area.split_horizontally(880);
        let views = [
            View {
                i: 0,
                j: 1,
                caption: "top view (x-y)",
                x_range: (c.x[0] - 0.3, c.x[1] + 0.3),
                y_range: (c.y[0] - 0.3, c.y[1] + 0.3),
            },
            View {
                i: 0,
                j: 2,
                caption: "side view (x-z)",
                x_range: (c.x[0] - 0.3, c.x[1] + 0.3),
                y_range: (c.z[0] - 0.3, c.z[1] + 0.3),
            },
        ];
        for (area, view) in [&a, &b].into_iter().zip(&views) {
            draw_view(area, view, &prepared)?;
        }
        draw_legend(&legend, scene.facility.roles)
    })
}

/// The mockup's surface in F: a 48 x 24 grid of its ellipsoid (semi-axes `semi_axes`) at the
/// target pose.
fn mockup_surface(target: &Pose, semi_axes: [f64; 3]) -> Vec<Vector3<f64>> {
    (0..48)
        .flat_map(|i| (0..=24).map(move |j| (i, j)))
        .map(|(i, j)| {
            let (lon, lat) = (
                i as f64 * std::f64::consts::TAU / 48.0,
                -std::f64::consts::FRAC_PI_2 + j as f64 * std::f64::consts::PI / 24.0,
            );
            let u = Vector3::new(
                semi_axes[0] * lat.cos() * lon.cos(),
                semi_axes[1] * lat.cos() * lon.sin(),
                semi_axes[2] * lat.sin(),
            );
            target.apply(&u)
        })
        .collect()
}

/// One view in drawing order: axes, cage, lamp beam, both arms, mockup, lamp, camera.
fn draw_view(area: &Area<'_>, v: &View<'_>, p: &Prepared<'_>) -> DrawResult {
    let (i, j) = (v.i, v.j);
    let c = &p.scene.facility.cage;
    let mut chart = ChartBuilder::on(area)
        .caption(v.caption, (FONT, 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(v.x_range.0..v.x_range.1, v.y_range.0..v.y_range.1)?;
    chart
        .configure_mesh()
        .x_desc(if i == 0 { "x [m]" } else { "" })
        .y_desc(if j == 1 { "y [m]" } else { "z [m]" })
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()?;
    // Cage outline.
    let (lo_i, hi_i) = ([c.x, c.y, c.z][i][0], [c.x, c.y, c.z][i][1]);
    let (lo_j, hi_j) = ([c.x, c.y, c.z][j][0], [c.x, c.y, c.z][j][1]);
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(lo_i, lo_j), (hi_i, lo_j), (hi_i, hi_j), (lo_i, hi_j), (lo_i, lo_j)],
        CAGE.stroke_width(3),
    )))?;
    draw_beam(&mut chart, i, j, p, (lo_i, hi_i, lo_j, hi_j))?;
    let px_per_m = (chart.plotting_area().dim_in_pixel().0 as f64) / (v.x_range.1 - v.x_range.0);
    draw_arms(&mut chart, i, j, p.scene.caps, px_per_m)?;
    draw_mockup(&mut chart, i, j, p)?;
    draw_lamp(&mut chart, i, j, p.scene.lamp, px_per_m)?;
    draw_camera(&mut chart, i, j, p.scene.camera, p.half_fov)
}

/// The lamp beam: a band of the lamp's width from the lamp face along `-s_F` up to where the
/// axis leaves the cage, projected on the view plane and clipped to the cage's outline
/// `(lo_i, hi_i, lo_j, hi_j)`, and its axis.
fn draw_beam(
    chart: &mut Chart<'_, '_>,
    i: usize,
    j: usize,
    p: &Prepared<'_>,
    cage: (f64, f64, f64, f64),
) -> DrawResult {
    let (lo_i, hi_i, lo_j, hi_j) = cage;
    let (lamp_p, lamp_s) = (p.lamp_p, p.lamp_s);
    let mut perp = Vector3::zeros();
    perp[i] = -lamp_s[j];
    perp[j] = lamp_s[i];
    let far = lamp_p - lamp_s * p.beam_len;
    if perp.norm() > crate::tolerance::LENGTH_M {
        let perp = perp.normalize() * p.lamp_r;
        let poly: Vec<(f64, f64)> = [lamp_p + perp, far + perp, far - perp, lamp_p - perp]
            .iter()
            .map(|p| (p[i], p[j]))
            .collect();
        let clipped = clip_to_rect(&poly, lo_i, hi_i, lo_j, hi_j);
        if clipped.len() >= 3 {
            chart.draw_series(std::iter::once(Polygon::new(clipped, BEAM.mix(0.45).filled())))?;
        }
    }
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(lamp_p[i], lamp_p[j]), (far[i], far[j])],
        GOLD.stroke_width(1),
    )))?;
    Ok(())
}

/// Both arms' capsules: segments as wide as the capsules at `px_per_m`, round ends.
fn draw_arms(chart: &mut Chart<'_, '_>, i: usize, j: usize, caps: &[[Capsule; 6]; 2], px_per_m: f64) -> DrawResult {
    let seg = |cap: &Capsule, color: RGBColor| {
        let w = ((2.0 * cap.r * px_per_m).round() as u32).max(1);
        PathElement::new(
            vec![(cap.a[i], cap.a[j]), (cap.b[i], cap.b[j])],
            color.mix(0.55).stroke_width(w),
        )
    };
    for (r, robot) in caps.iter().enumerate() {
        let color = series_color(r);
        chart.draw_series(robot.iter().map(|cap| seg(cap, color)))?;
        chart.draw_series(robot.iter().flat_map(|cap| {
            let w = ((2.0 * cap.r * px_per_m).round() as i32).max(2) / 2;
            [
                Circle::new((cap.a[i], cap.a[j]), w, color.mix(0.55).filled()),
                Circle::new((cap.b[i], cap.b[j]), w, color.mix(0.55).filled()),
            ]
        }))?;
    }
    Ok(())
}

/// The mockup: the outline of its ellipsoid (the convex hull of its projected surface), and
/// its centre.
fn draw_mockup(chart: &mut Chart<'_, '_>, i: usize, j: usize, p: &Prepared<'_>) -> DrawResult {
    let hull = convex_hull(p.surface.iter().map(|p| (p[i], p[j])).collect());
    if hull.len() >= 3 {
        chart.draw_series(std::iter::once(Polygon::new(hull.clone(), MOCKUP.mix(0.6).filled())))?;
        let mut ring = hull;
        ring.push(ring[0]);
        chart.draw_series(std::iter::once(PathElement::new(ring, MOCKUP.stroke_width(2))))?;
    }
    let target = p.scene.target;
    chart.draw_series(std::iter::once(Circle::new(
        (target.p[i], target.p[j]),
        2,
        MOCKUP.filled(),
    )))?;
    Ok(())
}

/// The lamp, drawn after the arms and edged in black, so that no arm hides it.
fn draw_lamp(chart: &mut Chart<'_, '_>, i: usize, j: usize, lamp: &Capsule, px_per_m: f64) -> DrawResult {
    let lw = ((2.0 * lamp.r * px_per_m).round() as u32).max(1);
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(lamp.a[i], lamp.a[j]), (lamp.b[i], lamp.b[j])],
        BLACK.stroke_width(lw + 4),
    )))?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(lamp.a[i], lamp.a[j]), (lamp.b[i], lamp.b[j])],
        GOLD.stroke_width(lw),
    )))?;
    Ok(())
}

/// The camera frustum (boresight +z of C), 0.6 m long, and its boresight in red.
fn draw_camera(chart: &mut Chart<'_, '_>, i: usize, j: usize, camera: &Pose, half_fov: f64) -> DrawResult {
    let o = camera.p;
    let mut lines = Vec::new();
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let d = Vector3::new(sx * half_fov.tan(), sy * half_fov.tan(), 1.0) * 0.6;
        let p = camera.apply(&d);
        lines.push(PathElement::new(
            vec![(o[i], o[j]), (p[i], p[j])],
            BLACK.stroke_width(1),
        ));
    }
    chart.draw_series(lines)?;
    let bore = camera.apply(&Vector3::new(0.0, 0.0, 0.6));
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(o[i], o[j]), (bore[i], bore[j])],
        RED.stroke_width(2),
    )))?;
    Ok(())
}

/// The legend strip under the views: one entry per element, three to a row.
fn draw_legend(legend: &Area<'_>, roles: Roles) -> DrawResult {
    let (cam, mock) = (
        format!("robot {} (camera) capsules", roles.number(Robot::Camera)),
        format!("robot {} (mockup) capsules", roles.number(Robot::Mockup)),
    );
    let items: [(&str, RGBColor, u32); 8] = [
        (cam.as_str(), series_color(0), 10),
        (mock.as_str(), series_color(1), 10),
        ("lamp body (black edge)", GOLD, 10),
        ("lamp beam, to the cage wall", BEAM, 10),
        ("mockup (scaled ellipsoid)", MOCKUP, 10),
        ("camera frustum (0.6 m)", BLACK, 1),
        ("boresight", RED, 2),
        ("cage", CAGE, 3),
    ];
    let mut x = 30;
    let mut y = 25;
    for (label, color, w) in items {
        legend.draw(&PathElement::new(vec![(x, y), (x + 34, y)], color.stroke_width(w)))?;
        legend.draw(&Text::new(label, (x + 42, y - 9), (FONT, 17)))?;
        x += 390;
        if x > 1200 {
            x = 30;
            y += 38;
        }
    }
    Ok(())
}

/// Length along `-s` from `p` to where the ray leaves the box `lo..hi` (0 when `p` is outside).
fn exit_length(p: &Vector3<f64>, s: &Vector3<f64>, lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let d = -s;
    let mut t = f64::INFINITY;
    for k in 0..3 {
        if p[k] < lo[k] || p[k] > hi[k] {
            return 0.0;
        }
        if d[k] > 0.0 {
            t = t.min((hi[k] - p[k]) / d[k]);
        } else if d[k] < 0.0 {
            t = t.min((lo[k] - p[k]) / d[k]);
        }
    }
    if t.is_finite() {
        t
    } else {
        0.0
    }
}

/// `poly` clipped to the rectangle `[x0, x1] x [y0, y1]` (Sutherland–Hodgman).
fn clip_to_rect(poly: &[(f64, f64)], x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<(f64, f64)> {
    let mut out = poly.to_vec();
    // Each edge: inside test and intersection with the boundary line.
    let edges: [(usize, f64, bool); 4] = [(0, x0, true), (0, x1, false), (1, y0, true), (1, y1, false)];
    for (axis, v, keep_above) in edges {
        let inside = |p: &(f64, f64)| {
            let c = if axis == 0 { p.0 } else { p.1 };
            if keep_above {
                c >= v
            } else {
                c <= v
            }
        };
        let cut = |a: &(f64, f64), b: &(f64, f64)| {
            let (ca, cb) = if axis == 0 { (a.0, b.0) } else { (a.1, b.1) };
            let t = (v - ca) / (cb - ca);
            (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
        };
        let input = std::mem::take(&mut out);
        for i in 0..input.len() {
            let (a, b) = (&input[i], &input[(i + 1) % input.len()]);
            match (inside(a), inside(b)) {
                (true, true) => out.push(*b),
                (true, false) => out.push(cut(a, b)),
                (false, true) => {
                    out.push(cut(a, b));
                    out.push(*b);
                }
                (false, false) => {}
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

/// Convex hull (counter-clockwise, Andrew's monotone chain) of 2-D points.
fn convex_hull(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let it: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in it {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_stops_at_the_cage_wall() {
        let p = Vector3::new(1.0, 0.5, 1.0);
        // Axis s points from the scene to the lamp: the beam runs along -s, here -x.
        let len = exit_length(&p, &Vector3::x(), [-3.5, -2.0, 0.0], [2.5, 2.0, 3.0]);
        assert!((len - 4.5).abs() < 1e-12, "{len}");
        let s = Vector3::new(1.0, 1.0, 0.0).normalize();
        let len = exit_length(&p, &s, [-3.5, -2.0, 0.0], [2.5, 2.0, 3.0]);
        assert!((len - 2.5 * 2f64.sqrt()).abs() < 1e-12, "{len}");
        assert_eq!(
            exit_length(&Vector3::new(9.0, 0.0, 1.0), &s, [-3.5, -2.0, 0.0], [2.5, 2.0, 3.0]),
            0.0
        );
    }

    #[test]
    fn polygons_are_clipped_to_the_cage_outline() {
        let band = [(0.0, -0.1), (5.0, -0.1), (5.0, 0.1), (0.0, 0.1)];
        let c = clip_to_rect(&band, -1.0, 2.0, -1.0, 1.0);
        assert!(c
            .iter()
            .all(|p| p.0 <= 2.0 + 1e-12 && p.0 >= -1.0 && p.1.abs() <= 0.1 + 1e-12));
        assert!(c.iter().any(|p| (p.0 - 2.0).abs() < 1e-12), "{c:?}");
        assert!(clip_to_rect(&band, 6.0, 7.0, -1.0, 1.0).len() < 3);
    }

    #[test]
    fn hull_of_an_ellipse_outline_is_its_extreme_points() {
        let pts: Vec<(f64, f64)> = (0..36)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 36.0;
                (2.0 * a.cos(), a.sin())
            })
            .chain([(0.0, 0.0), (0.5, 0.2)])
            .collect();
        let h = convex_hull(pts);
        assert_eq!(h.len(), 36);
        let xmax = h.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        assert!((xmax - 2.0).abs() < 1e-12);
    }
}
