//! Digital-twin snapshot (thesis fig. 7): the facility at one sample of a mapped leg — cage, both
//! arms as their collision capsules, lamp, mockup, camera frustum — drawn from above (x–y) and
//! from the side (x–z), with the five most critical constraints of that sample. The cage is the
//! dark outline (drawn with 0.3 m of floor space around it), the lamp beam the pale band along
//! the lamp axis (collimated, as wide as the lamp, towards the scene) up to where the axis leaves
//! the cage and clipped to the cage's outline, the mockup the brown outline of its scaled
//! ellipsoid at the target pose (the convex hull of its projected surface), the lamp drawn last
//! with a black edge so no arm hides it, and a legend under the views names every element. The
//! title gives the sample's mission and facility times [s].
//!
//! Input: a folder written by `map` or `map-at` (`legs/ID/trajectory.csv`, `facility.toml`,
//! `solution.json`). The poses are recomputed by FK of the mapped joints.

use crate::constraints::Capsule;
use crate::facility::Facility;
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::mapping::{RobotState, ScenePose};
use crate::plot::{render_png, series_color, FONT};
use crate::roles::Robot;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// Snapshot errors name the file.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    #[error(transparent)]
    Product(#[from] crate::products::ProductError),
    #[error(transparent)]
    Facility(#[from] crate::facility::FacilityError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[error(transparent)]
    Piece(#[from] crate::products::PieceError),
}

fn input(path: &Path, message: impl Into<String>) -> SnapshotError {
    SnapshotError::Input {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// One row of `trajectory.csv` as needed here.
struct Row {
    q: [Joints; 2],
    qd: [Joints; 2],
    t: f64,
    t_facility: f64,
    /// Robot 1's rail position [m].
    rail: f64,
}

fn read_row(path: &Path, k: usize) -> Result<Row, SnapshotError> {
    let rows = crate::products::TrajectoryRow::read_all(path)?;
    let Some(r) = rows.get(k) else {
        let n = rows.len();
        return Err(input(
            path,
            format!(
                "sample {k} does not exist: the leg has {n} samples (0..{})",
                n.saturating_sub(1)
            ),
        ));
    };
    Ok(Row {
        q: [r.q1(), r.q2()],
        qd: [r.dq1(), r.dq2()],
        t: r.t_mission,
        t_facility: r.t_facility,
        rail: r.rail,
    })
}

/// Render the snapshot of `dir/legs/ID` at sample `k` into `out/snapshot_ID_K.png` (the mapped
/// folder is only read); returns a text report with the five most critical rows and, last, the
/// verdict line of that sample (`FEASIBLE` when every row is `<= 0`).
pub fn render(dir: &Path, leg: &str, k: usize, out: &Path) -> Result<String, SnapshotError> {
    let ld = dir.join("legs").join(leg);
    let sol_path = ld.join("solution.json");
    let sol = crate::products::SolutionHead::read(&sol_path)?;
    let (scale, hem) = (sol.scale, sol.hemisphere);
    let fac = Facility::load(&ld.join("facility.toml"))?;
    let row = read_row(&ld.join("trajectory.csv"), k)?;
    let model = LegModel::new(&fac, scale, hem);
    let (arm, ev) = (model.arm(), model.evaluator());
    // Robot 1's base where the rail is at this sample (its planned position unless the rail
    // follows a curve: `trajectory.csv`'s rail column).
    let rail_offset = row.rail - fac.rail.position;
    let (camera, target) = crate::mapping::payload_poses_on_rail(&fac, scale, hem, &row.q[0], &row.q[1], row.rail);
    let state = |i: usize| {
        let frames = arm.fk_frames(&row.q[i]);
        let wc = frames.wrist_centre();
        RobotState::new(frames, row.q[i], row.qd[i], &wc, None)
    };
    let robots = [state(0), state(1)];
    let scene = ScenePose {
        r: nalgebra::Matrix3::identity(),
        camera,
        target,
        v_camera: Vector3::zeros(),
        w_camera: Vector3::zeros(),
        w_target: Vector3::zeros(),
        w_scene: Vector3::zeros(),
        v_target: Vector3::zeros(),
        rail: rail_offset,
        rail_rate: 0.0,
    };
    // The verdict's rows at this sample as the map judged them (crate::view::piece_rows): the
    // mapped path's joints, IVK and chord speeds, the between-samples reserve, the path rows of
    // the segment ending here.
    let piece = crate::products::read_piece(&ld)?;
    let phase: Vec<f64> = crate::products::TrajectoryRow::read_all(&ld.join("trajectory.csv"))?
        .iter()
        .map(|r| r.phase_deg)
        .collect();
    let g = crate::view::piece_rows(&piece, &phase).swap_remove(k);
    let mut order: Vec<usize> = (0..g.len()).collect();
    order.sort_by(|a, b| g[*b].total_cmp(&g[*a]));
    let nm = crate::constraints::all_names();
    let mut text = format!(
        "leg {leg}, sample {k} (t = {} s): five most critical constraints (g <= 0 is satisfied)\n",
        row.t
    );
    for &i in order.iter().take(5) {
        let unit = crate::constraints::LAYOUT[crate::constraints::group_of(i)].unit;
        text.push_str(&format!("  {:<40} {:>+10.4} {unit}\n", nm[i], g[i]));
    }
    let caps = Robot::BOTH.map(|r| ev.capsules(r, &robots[r.index()], &scene));
    let path = out.join(format!("snapshot_{leg}_{k}.png"));
    let a = fac.mockup.semi_axes.map(|x| x * scale);
    let title = format!(
        "Digital twin, leg {leg} sample {k}: t = {:.1} s (mission), {:.2} s (facility)",
        row.t, row.t_facility
    );
    draw(&path, &fac, &caps, &ev.lamp, &camera, &target, a, &title)?;
    text.push_str(&format!("wrote {}\n", path.display()));
    // The closing verdict line (issue 30): this sample's worst row, and the piece's verdict.
    let w = order[0];
    let piece = match (sol.verdict_written, sol.feasible) {
        (false, _) => "the piece's solution.json carries no verdict (counted infeasible)",
        (true, true) => "the piece is feasible on every sample",
        (true, false) => "the piece fails the verdict on some sample",
    };
    text.push_str(&format!(
        "{}: sample {k} of leg {leg}: worst row {} = {:+.4} {}; {piece}\n",
        if g[w] <= 0.0 { "FEASIBLE" } else { "INFEASIBLE" },
        nm[w],
        g[w],
        crate::constraints::ALL_LAYOUT[crate::constraints::group_of(w)].unit
    ));
    Ok(text)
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

#[allow(clippy::too_many_arguments)]
fn draw(
    path: &Path,
    fac: &Facility,
    caps: &[[Capsule; 6]; 2],
    lamp: &Capsule,
    camera: &crate::rotation::Pose,
    target: &crate::rotation::Pose,
    semi_axes: [f64; 3],
    title: &str,
) -> Result<(), SnapshotError> {
    use plotters::prelude::*;
    let c = &fac.cage;
    let half_fov = (fac.camera.width as f64 / 2.0 / fac.camera.fx).atan();
    let lamp_p = Vector3::from(fac.lamp.position);
    let lamp_s = fac.lamp_axis();
    let lamp_r = fac.lamp.radius;
    let gold = RGBColor(218, 165, 32);
    let beam_c = RGBColor(255, 236, 140);
    let cage_c = RGBColor(60, 60, 60);
    let mockup_c = RGBColor(140, 90, 40);
    let beam_len = exit_length(&lamp_p, &lamp_s, [c.x[0], c.y[0], c.z[0]], [c.x[1], c.y[1], c.z[1]]);
    // The mockup's surface in F (a 48 x 24 grid of its ellipsoid at the target pose).
    let surface: Vec<Vector3<f64>> = (0..48)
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
        .collect();
    render_png(path, (1600, 820), |root| {
        let root = root.titled(title, (FONT, 24))?;
        let (views_area, legend) = root.split_vertically(720);
        let (a, b) = views_area.split_horizontally(880);
        type View<'a, 'b> = (
            &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
            usize,
            usize,
            &'a str,
            (f64, f64),
            (f64, f64),
        );
        let views: [View; 2] = [
            (
                &a,
                0,
                1,
                "top view (x-y)",
                (c.x[0] - 0.3, c.x[1] + 0.3),
                (c.y[0] - 0.3, c.y[1] + 0.3),
            ),
            (
                &b,
                0,
                2,
                "side view (x-z)",
                (c.x[0] - 0.3, c.x[1] + 0.3),
                (c.z[0] - 0.3, c.z[1] + 0.3),
            ),
        ];
        for (area, i, j, title, xr, yr) in views {
            let mut chart = ChartBuilder::on(area)
                .caption(title, (FONT, 16))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(45)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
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
                cage_c.stroke_width(3),
            )))?;
            // Lamp beam: a band of the lamp's width from the lamp face along -s_F, 4 m long,
            // projected on the view plane.
            let mut perp = Vector3::zeros();
            perp[i] = -lamp_s[j];
            perp[j] = lamp_s[i];
            let far = lamp_p - lamp_s * beam_len;
            if perp.norm() > 1e-9 {
                let perp = perp.normalize() * lamp_r;
                let poly: Vec<(f64, f64)> = [lamp_p + perp, far + perp, far - perp, lamp_p - perp]
                    .iter()
                    .map(|p| (p[i], p[j]))
                    .collect();
                let clipped = clip_to_rect(&poly, lo_i, hi_i, lo_j, hi_j);
                if clipped.len() >= 3 {
                    chart.draw_series(std::iter::once(Polygon::new(clipped, beam_c.mix(0.45).filled())))?;
                }
            }
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(lamp_p[i], lamp_p[j]), (far[i], far[j])],
                gold.stroke_width(1),
            )))?;
            let px_per_m = (chart.plotting_area().dim_in_pixel().0 as f64) / (xr.1 - xr.0);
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
            // The mockup: outline of its ellipsoid, and its centre.
            let hull = convex_hull(surface.iter().map(|p| (p[i], p[j])).collect());
            if hull.len() >= 3 {
                chart.draw_series(std::iter::once(Polygon::new(hull.clone(), mockup_c.mix(0.6).filled())))?;
                let mut ring = hull;
                ring.push(ring[0]);
                chart.draw_series(std::iter::once(PathElement::new(ring, mockup_c.stroke_width(2))))?;
            }
            chart.draw_series(std::iter::once(Circle::new(
                (target.p[i], target.p[j]),
                2,
                mockup_c.filled(),
            )))?;
            // The lamp last, edged, so that no arm hides it.
            let lw = ((2.0 * lamp.r * px_per_m).round() as u32).max(1);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(lamp.a[i], lamp.a[j]), (lamp.b[i], lamp.b[j])],
                BLACK.stroke_width(lw + 4),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(lamp.a[i], lamp.a[j]), (lamp.b[i], lamp.b[j])],
                gold.stroke_width(lw),
            )))?;
            // camera frustum (boresight +z of C), 0.6 m long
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
        }
        // Legend.
        let items: [(&str, RGBColor, u32); 8] = [
            ("robot 1 (camera) capsules", series_color(0), 10),
            ("robot 2 (mockup) capsules", series_color(1), 10),
            ("lamp body (black edge)", gold, 10),
            ("lamp beam, to the cage wall", beam_c, 10),
            ("mockup (scaled ellipsoid)", mockup_c, 10),
            ("camera frustum (0.6 m)", BLACK, 1),
            ("boresight", RED, 2),
            ("cage", cage_c, 3),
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
    })?;
    Ok(())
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
