//! The figures of a mapped leg: `validation.png` (inverse-map errors against the input, log
//! scale), `joints_robot1.png` / `joints_robot2.png` (joint angles [deg] and speeds [rad per
//! facility second] against facility time, with the limits and the limits less their margins)
//! and `constraints.png` (the worst row of each constraint group against facility time; rows in
//! their own units, angles shown in degrees).

use super::LegProducts;
use crate::kinematics::GP12;
use crate::plot::{render_lines, LinePanel, PlotError, Series};
use crate::validate::ValidationSeries;
use std::path::Path;

/// What a joint panel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    /// Joint angle [deg].
    Angle,
    /// Joint speed [rad per facility second].
    Speed,
}

impl Quantity {
    /// The word in the panel titles and its unit.
    fn label_unit(self) -> (&'static str, &'static str) {
        match self {
            Quantity::Angle => ("angle", "deg"),
            Quantity::Speed => ("speed", "rad/s"),
        }
    }
}

// ---- issue 16: constraint groups against time (constraints.png of every mapped leg) ----

/// Worst row of each constraint group at every sample of the written joint solution, in the
/// rows' own units, drawn by [`crate::plot::render_constraint_margins`] (angles shown in deg).
pub fn plot_constraint_margins(path: &Path, p: &LegProducts) -> Result<(), PlotError> {
    use crate::constraints::{GROUPS, GROUP_RANGES, LAYOUT};
    // The verdict's own rows (NaN counted as violated), worst per group per sample.
    let mut worst: Vec<Vec<f64>> = (0..GROUPS).map(|_| Vec::with_capacity(p.setup.data().len())).collect();
    for g in &p.solution.rows {
        for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
            worst[gi].push(
                g[*a..*b]
                    .iter()
                    .map(|v| crate::verdict::sanitize(*v))
                    .fold(f64::NEG_INFINITY, f64::max),
            );
        }
    }
    let groups: Vec<crate::plot::GroupSeries> = worst
        .into_iter()
        .enumerate()
        .map(|(gi, w)| {
            // Angles (rad in the rows) are shown in degrees.
            let angle = LAYOUT[gi].unit == "rad";
            crate::plot::GroupSeries {
                name: LAYOUT[gi].name.into(),
                unit: if angle { "deg".into() } else { LAYOUT[gi].unit.into() },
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
    let idx = |s: &[f64]| {
        s.iter()
            .enumerate()
            .map(|(i, &e)| (i as f64, e.max(1e-300)))
            .collect::<Vec<_>>()
    };
    let one = |title: &str, y: &str, s: &[f64], c: usize| LinePanel {
        title: title.into(),
        x_label: "sample [-]".into(),
        y_label: format!("error [{y}]"),
        series: vec![Series {
            label: title.into(),
            points: idx(s),
            color: c,
            dashed: false,
        }],
        log_y: true,
    };
    render_lines(
        path,
        &[
            one("camera position error |r - r_in| (N)", "m", &v.position, 0),
            one("camera velocity error |v - v_in| (N)", "m/s", &v.velocity, 3),
            one("camera attitude error", "rad", &v.camera_attitude, 2),
            one("target attitude error", "rad", &v.target_attitude, 4),
        ],
        2,
        2,
        &format!("Leg {id}: inverse-map validation against the input"),
    )
}

pub fn plot_joints(path: &Path, p: &LegProducts, r: usize) -> Result<(), PlotError> {
    let tau = &p.setup.data().tau;
    let mut panels = Vec::new();
    let m_q = p.setup.facility().margins.joint_angle_deg;
    let m_v = p.setup.facility().margins.joint_speed;
    for quantity in [Quantity::Angle, Quantity::Speed] {
        let (kind, unit) = quantity.label_unit();
        for j in 0..6 {
            let spec = &GP12.joints[j];
            let series_pts: Vec<(f64, f64)> = (0..tau.len())
                .map(|k| {
                    let st = &p.solution.robots[k][r];
                    (
                        tau[k],
                        match quantity {
                            Quantity::Angle => st.q[j].to_degrees(),
                            Quantity::Speed => st.qd[j],
                        },
                    )
                })
                .collect();
            let (lo, hi, mlo, mhi) = match quantity {
                Quantity::Angle => {
                    let (l, u) = (spec.lower.to_degrees(), spec.upper.to_degrees());
                    (l, u, l + m_q, u - m_q)
                }
                Quantity::Speed => (
                    -spec.max_speed,
                    spec.max_speed,
                    -spec.max_speed + m_v,
                    spec.max_speed - m_v,
                ),
            };
            let t0 = tau.first().copied().unwrap_or(0.0);
            let t1 = tau.last().copied().unwrap_or(1.0);
            let line = |v: f64, c: usize| Series {
                label: String::new(),
                points: vec![(t0, v), (t1, v)],
                color: c,
                dashed: true,
            };
            panels.push(LinePanel {
                title: format!("joint {} {kind}", j + 1),
                x_label: "facility time [s]".into(),
                y_label: format!("{kind} [{unit}]"),
                series: vec![
                    Series {
                        label: format!("q{}", j + 1),
                        points: series_pts,
                        color: 0,
                        dashed: false,
                    },
                    line(lo, 3),
                    line(hi, 3),
                    line(mlo, 1),
                    line(mhi, 1),
                ],
                log_y: false,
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
            "Leg {}: robot {} ({}) joint angles and speeds, axes scaled to the data; limits (red dashed) and limits with margins (orange dashed) where in range",
            p.leg.id,
            r + 1,
            if r == 0 { "camera" } else { "mockup" }
        ),
    )
}
