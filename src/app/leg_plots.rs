//! The figures of a mapped leg: `validation.png` (inverse-map errors against the input on a
//! symmetric-logarithmic axis, so exact zeros stay on it), `joints_robot1.png` /
//! `joints_robot2.png` (joint angles [deg] and speeds [deg per facility second] against
//! facility time, each panel spanning the joint's whole range between its hard limits, drawn red,
//! with the limits less their margins drawn orange and the least margin in the title: the thesis'
//! figs. 4–5) and `constraints.png` (the worst row of each constraint group against facility
//! time; rows in their own units, angles shown in degrees); for a piece on curves,
//! `curves.png` (the rotation beta(t) [deg], the lamp distance d(t) [m], robot 1's rail(t) [m]
//! and the exposure factor (d / d_ref)^2, each against its line and its limits).

use super::LegProducts;
use crate::plot::{render_lines, LinePanel, PlotError, Series, YAxis};
use crate::roles::Robot;
use crate::validate::ValidationSeries;
use std::path::Path;

/// What a joint panel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    /// Joint angle [deg].
    Angle,
    /// Joint speed [deg per facility second].
    Speed,
}

impl Quantity {
    /// The word in the panel titles and its unit.
    fn label_unit(self) -> (&'static str, &'static str) {
        match self {
            Quantity::Angle => ("angle", "deg"),
            Quantity::Speed => ("speed", "deg/s"),
        }
    }
}

// ---- issue 16: constraint groups against time (constraints.png of every mapped leg) ----

/// Worst row of each constraint group at every sample of the written joint solution, in the
/// rows' own units, drawn by [`crate::plot::render_constraint_margins`] (angles shown in deg).
pub fn plot_constraint_margins(path: &Path, p: &LegProducts) -> Result<(), PlotError> {
    use crate::constraints::{ALL_GROUPS, ALL_GROUP_RANGES, ALL_LAYOUT, GROUPS, GROUP_RANGES, ROWS};
    // The verdict's own rows (NaN counted as violated), worst per group per sample; the path
    // groups (when judged) at a sample: the worst of the segments on either side of it.
    let sol = &p.solution;
    let with_path = sol.path.iter().flatten().any(|v| *v != f64::NEG_INFINITY);
    let n_groups = if with_path { ALL_GROUPS } else { GROUPS };
    let mut worst: Vec<Vec<f64>> = (0..n_groups)
        .map(|_| Vec::with_capacity(p.setup.data().len()))
        .collect();
    let worst_of = |v: &[f64]| {
        v.iter()
            .map(|v| crate::verdict::sanitize(*v))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    for (i, g) in sol.rows.iter().enumerate() {
        for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
            worst[gi].push(worst_of(&g[*a..*b]));
        }
        if with_path {
            // The path rows as the peak's fraction of its joint's `[motion]` limit (row value
            // plus limit, over the limit): the rows are far from 0 on most pieces, and the
            // fraction shows the trace (the rehearsal figure shows the same ratio).
            let m = &p.setup.facility().motion;
            let ratio = |r: &[f64; crate::constraints::PATH_ROWS], k: usize| {
                let lim = if k < 12 {
                    m.max_acceleration[k % 6]
                } else {
                    m.max_jerk[k % 6]
                };
                crate::verdict::sanitize(r[k] + lim) / lim
            };
            for (gi, (a, b)) in ALL_GROUP_RANGES.iter().enumerate().skip(GROUPS) {
                let seg = |i: usize| {
                    sol.path.get(i).map_or(f64::NEG_INFINITY, |r| {
                        (a - ROWS..b - ROWS)
                            .map(|k| ratio(r, k))
                            .fold(f64::NEG_INFINITY, f64::max)
                    })
                };
                worst[gi].push(seg(i).max(seg(i + 1)));
            }
        }
    }
    let groups: Vec<crate::plot::GroupSeries> = worst
        .into_iter()
        .enumerate()
        .map(|(gi, w)| {
            // Angles (rad in the rows) are shown in degrees, the path rows as fractions.
            let angle = ALL_LAYOUT[gi].unit == "rad";
            crate::plot::GroupSeries {
                name: ALL_LAYOUT[gi].name.into(),
                unit: if gi >= GROUPS {
                    crate::plot::FRACTION_OF_LIMIT.into()
                } else if angle {
                    "deg".into()
                } else {
                    ALL_LAYOUT[gi].unit.into()
                },
                worst: if angle {
                    w.iter().map(|v| v.to_degrees()).collect()
                } else {
                    w
                },
            }
        })
        .collect();
    crate::plot::render_constraint_margins(
        path,
        &format!(
            "Leg {}: worst constraint of each group against time (g <= 0 feasible; margins included)",
            p.leg.id
        ),
        &p.setup.data().tau,
        "facility time [s]",
        &groups,
    )
}

pub fn plot_validation(path: &Path, id: &str, v: &ValidationSeries) -> Result<(), PlotError> {
    let idx = |s: &[f64]| s.iter().enumerate().map(|(i, &e)| (i as f64, e)).collect::<Vec<_>>();
    let one = |title: &str, y: &str, s: &[f64], c: usize| {
        let max = s.iter().copied().fold(0.0, f64::max);
        let zeros = s.iter().filter(|e| **e == 0.0).count();
        LinePanel {
            title: format!("{title}: max {max:.2e} {y}, {zeros} of {} exactly 0", s.len()),
            x_label: "sample [-]".into(),
            y_label: format!("error [{y}] (symlog)"),
            series: vec![Series {
                label: title.into(),
                points: idx(s),
                color: c,
                dashed: false,
            }],
            y_axis: YAxis::SymLog,
            y_range: None,
        }
    };
    render_lines(
        path,
        &[
            one("camera position |r - r_in| (N)", "m", &v.position, 0),
            one("camera velocity |v - v_in| (N)", "m/s", &v.velocity, 3),
            one("camera attitude", "rad", &v.camera_attitude, 2),
            one("target attitude", "rad", &v.target_attitude, 4),
        ],
        2,
        2,
        &format!("Leg {id}: inverse-map validation errors against the input (linear below the first labelled decade)"),
    )
}

/// A value for a title: three significant digits (at least one decimal), never "-0".
fn short(v: f64) -> String {
    let decimals = if v == 0.0 {
        1
    } else {
        (2 - v.abs().log10().floor() as i64).clamp(1, 6) as usize
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// `joints_robotN.png` of role `r` (0 camera, 1 mockup), titled with its lab number.
pub fn plot_joints(path: &Path, p: &LegProducts, r: usize) -> Result<(), PlotError> {
    let robot = Robot::BOTH[r];
    let tau = &p.setup.data().tau;
    let mut panels = Vec::new();
    let m_q = p.setup.facility().margins.joint_angle_deg;
    let m_v = p.setup.facility().margins.joint_speed.to_degrees();
    for quantity in [Quantity::Angle, Quantity::Speed] {
        let (kind, unit) = quantity.label_unit();
        for j in 0..6 {
            let spec = &p.setup.evaluator().arm().spec.joints[j];
            let values: Vec<f64> = (0..tau.len())
                .map(|k| {
                    let st = &p.solution.robots[k][r];
                    match quantity {
                        Quantity::Angle => st.q[j].to_degrees(),
                        Quantity::Speed => st.qd[j].to_degrees(),
                    }
                })
                .collect();
            let (lo, hi, mlo, mhi) = match quantity {
                Quantity::Angle => {
                    let (l, u) = (spec.lower.to_degrees(), spec.upper.to_degrees());
                    (l, u, l + m_q, u - m_q)
                }
                Quantity::Speed => {
                    let v = spec.max_speed.to_degrees();
                    (-v, v, -v + m_v, v - m_v)
                }
            };
            let (vmin, vmax) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
            // The least distance to a hard limit over the leg.
            let margin = (vmin - lo).min(hi - vmax);
            let t0 = tau.first().copied().unwrap_or(0.0);
            let t1 = tau.last().copied().unwrap_or(1.0);
            let line = |v: f64, c: usize| Series {
                label: String::new(),
                points: vec![(t0, v), (t1, v)],
                color: c,
                dashed: true,
            };
            let trace = Series {
                label: format!("q{}", j + 1),
                points: tau.iter().copied().zip(values).collect(),
                color: 0,
                dashed: false,
            };
            panels.push(match quantity {
                // Angles over the joint's whole range, the limits drawn.
                Quantity::Angle => {
                    let pad = 0.04 * (hi - lo);
                    LinePanel {
                        title: format!(
                            "joint {} {kind}: {} to {} {unit}, {:.1} {unit} from a limit",
                            j + 1,
                            short(vmin),
                            short(vmax),
                            margin
                        ),
                        x_label: "facility time [s]".into(),
                        y_label: format!("{kind} [{unit}]"),
                        series: vec![trace, line(lo, 3), line(hi, 3), line(mlo, 1), line(mhi, 1)],
                        y_axis: YAxis::Linear,
                        y_range: Some((lo.min(vmin) - pad, hi.max(vmax) + pad)),
                    }
                }
                // Speeds are a small fraction of their limits on most legs: the axis follows
                // the trace (it would be a flat line against +-260 deg/s), the limit and the
                // fraction of it used are in the title.
                Quantity::Speed => {
                    let peak = vmin.abs().max(vmax.abs());
                    let span = (vmax - vmin).max(1e-3 * peak.max(crate::tolerance::RELATIVE));
                    let pad = 0.1 * span;
                    LinePanel {
                        title: format!(
                            "joint {} {kind}: {}..{} {unit}, peak {} % of {} {unit}",
                            j + 1,
                            short(vmin),
                            short(vmax),
                            short(100.0 * peak / hi),
                            short(hi)
                        ),
                        x_label: "facility time [s]".into(),
                        y_label: format!("{kind} [{unit}], fitted axis"),
                        series: vec![trace],
                        y_axis: YAxis::Linear,
                        y_range: Some((vmin - pad, vmax + pad)),
                    }
                }
            });
        }
    }
    // Rows: angles of joints 1-3, 4-6, then speeds of joints 1-3, 4-6.
    render_lines(
        path,
        &panels,
        4,
        3,
        &format!(
            "Leg {}: robot {} ({}): angles over the whole range (limits red, less {m_q} deg margin orange); speeds on fitted axes (peak as % of the limit; margin {m_v:.1} deg/s)",
            p.leg.id,
            p.setup.facility().roles.number(robot),
            if robot == Robot::Camera { "camera" } else { "mockup" }
        ),
    )
}

/// `curves.png` of a piece on curves ([`crate::curves`]): beta(t) against its line x1 + x2 t,
/// d(t) within [d_min, d_max], rail(t) within [0, travel], and the exposure factor
/// (d / d_ref)^2 against the lamp's bound, over facility time.
pub fn plot_curves(path: &Path, p: &LegProducts, c: &crate::curves::Curves) -> Result<(), PlotError> {
    use crate::curves::Dof;
    let d = p.setup.data();
    let fac = p.setup.facility();
    let ce = c.eval_form();
    let tau = &d.tau;
    let d_ref = fac.distance_of(p.x[2]);
    let line = |f: &dyn Fn(f64) -> f64| tau.iter().map(|&t| (t, f(t))).collect::<Vec<_>>();
    let flat = |v: f64| vec![(tau[0], v), (tau[tau.len() - 1], v)];
    let solid = |label: &str, points: Vec<(f64, f64)>, color: usize| Series {
        label: label.into(),
        points,
        color,
        dashed: false,
    };
    let dashed = |label: &str, points: Vec<(f64, f64)>, color: usize| Series {
        label: label.into(),
        points,
        color,
        dashed: true,
    };
    let beta = |t: f64| (p.x[0] + p.x[1] * t + ce.at(Dof::Rotation, t)[0]).to_degrees();
    let dist = |t: f64| d_ref + ce.at(Dof::Distance, t)[0];
    let rail = |t: f64| fac.rail.position + ce.at(Dof::Rail, t)[0];
    let [dmin, dmax] = fac.target_distance;
    let exposure: Vec<(f64, f64)> = tau
        .iter()
        .map(|&t| (t, crate::curves::exposure_factor(dist(t), d_ref)))
        .collect();
    let e_max = exposure.iter().map(|e| e.1).fold(f64::NEG_INFINITY, f64::max);
    let e_min = exposure.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    // The rotation curve is drawn as its departure from the line (a few degrees at most on a
    // rotation of tens): beta(t) - (x1 + x2 t).
    let bend = |t: f64| beta(t) - (p.x[0] + p.x[1] * t).to_degrees();
    let bend_max = tau.iter().map(|&t| bend(t).abs()).fold(0.0, f64::max);
    let panels = [
        LinePanel {
            title: format!(
                "rotation curve ({} coefficients): beta(0) = {} deg, max |curve| = {} deg",
                c.rotation.len(),
                short(beta(tau[0])),
                short(bend_max)
            ),
            x_label: "facility time [s]".into(),
            y_label: "beta - (x1 + x2 t) [deg]".into(),
            series: vec![
                solid("curve term of beta", line(&bend), 0),
                dashed("line (0)", flat(0.0), 7),
            ],
            y_axis: YAxis::Linear,
            y_range: None,
        },
        LinePanel {
            title: format!(
                "lamp distance: {} coefficients, d_ref = d(x3) = {}",
                c.distance.len(),
                short(d_ref)
            ),
            x_label: "facility time [s]".into(),
            y_label: "d [m]".into(),
            series: vec![
                solid("d(t)", line(&dist), 1),
                dashed("d_min", flat(dmin), 3),
                dashed("d_max", flat(dmax), 3),
            ],
            y_axis: YAxis::Linear,
            y_range: Some((dmin - 0.05 * (dmax - dmin), dmax + 0.05 * (dmax - dmin))),
        },
        LinePanel {
            title: format!(
                "robot {}'s rail: {} coefficients, planned {} m",
                fac.roles.number(fac.rail_robot()),
                c.rail.len(),
                short(fac.rail.position)
            ),
            x_label: "facility time [s]".into(),
            y_label: "rail [m]".into(),
            series: vec![
                solid("rail(t)", line(&rail), 2),
                dashed("rail limit 0", flat(0.0), 3),
                dashed("rail limit travel", flat(fac.rail.travel), 3),
            ],
            y_axis: YAxis::Linear,
            y_range: Some((-0.05 * fac.rail.travel, 1.05 * fac.rail.travel)),
        },
        LinePanel {
            title: format!(
                "exposure factor (d/d_ref)^2: {}..{}, ratio {} (bound {})",
                short(e_min),
                short(e_max),
                short(e_max / e_min.max(1e-300)),
                short(fac.lamp.max_exposure_ratio)
            ),
            x_label: "facility time [s]".into(),
            y_label: "exposure [-]".into(),
            series: vec![solid("(d/d_ref)^2", exposure, 4), dashed("1 (at d_ref)", flat(1.0), 7)],
            y_axis: YAxis::Linear,
            y_range: None,
        },
    ];
    render_lines(
        path,
        &panels,
        2,
        2,
        &format!(
            "Leg {}: the free DOFs as curves (solid) against the lines and limits (dashed)",
            p.leg.id
        ),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn short_values_keep_three_digits_and_no_minus_zero() {
        assert_eq!(super::short(-0.00004), "-0.000040");
        assert_eq!(super::short(-0.0000004), "0.000000");
        assert_eq!(super::short(-0.0123), "-0.0123");
        assert_eq!(super::short(44.61), "44.6");
        assert_eq!(super::short(-105.14), "-105.1");
        assert_eq!(super::short(0.0), "0.0");
    }
}
