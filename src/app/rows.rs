//! `constraints list --facility`: every row with what bounds it in the cell given, read from the
//! evaluator the mapping uses ([`crate::constraints::Evaluator`]) so that the numbers printed
//! are the ones judged. Rows are `g <= 0` in their unit (m, rad, rad/s, rad/s^2, rad/s^3); the
//! bound column states the inequality with the margins applied. The payload capsules depend on
//! the camera mount and, for the mockup, on the length scale dL (`--scale`).

use crate::constraints::{all_names, Evaluator};
use crate::facility::Facility;
use crate::roles::{Hemisphere, Robot};

/// One row of the cell: its name, unit and what bounds it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RowBound {
    pub name: String,
    pub unit: &'static str,
    /// The bound in the row's unit (the limit the quantity is held to, margins applied).
    pub bound: f64,
    /// The inequality in words.
    pub what: String,
}

/// The radius of capsule `capsule` of the robot named `robot` (`robot1` / `robot2`, a lab name).
fn radius(ev: &Evaluator, robot: &str, capsule: &str) -> f64 {
    let links = ev.facility().links.fields();
    let role = robot
        .strip_prefix("robot")
        .and_then(|n| n.parse().ok())
        .and_then(|n| ev.facility().roles.robot(n));
    match links.iter().find(|(n, _)| *n == capsule) {
        Some((_, r)) => *r,
        None if role == Some(Robot::Camera) => ev.facility().camera_mount.body_radius,
        None => ev.mockup_radius,
    }
}

/// Every row (the 161, then the path rows) of `fac` at `scale` with its bound.
pub fn row_bounds(fac: &Facility, scale: f64) -> Vec<RowBound> {
    let model = crate::leg::LegModel::new(fac, scale, Hemisphere::North);
    let ev = model.evaluator();
    let (m, mo) = (&fac.margins, &fac.motion);
    let arm = fac.arm_preset();
    all_names(fac.roles)
        .into_iter()
        .map(|name| {
            let unit = super::row_unit(&name);
            let p: Vec<&str> = name.split('.').collect();
            let (bound, what) = match p.as_slice() {
                [r, j, side] if j.starts_with("joint") => {
                    let k: usize = j[5..].parse::<usize>().expect("joint1..6") - 1;
                    let js = &arm.spec.joints[k];
                    match *side {
                        "upper" => (
                            ev.q_lim[k].1,
                            format!("{r} {} <= upper {} - {} deg", js.name, js.upper, m.joint_angle_deg),
                        ),
                        "lower" => (
                            ev.q_lim[k].0,
                            format!("{r} {} >= lower {} + {} deg", js.name, js.lower, m.joint_angle_deg),
                        ),
                        "speed_pos" | "speed_neg" => (
                            ev.v_lim[k],
                            format!(
                                "|speed of {r} {}| <= {} - {} rad/s",
                                js.name, js.max_speed, m.joint_speed
                            ),
                        ),
                        "acceleration" => (
                            mo.max_acceleration[k],
                            format!("|acceleration of {r} {}| on the path between samples", js.name),
                        ),
                        _ => (
                            mo.max_jerk[k],
                            format!("|jerk of {r} {}| on the path between samples", js.name),
                        ),
                    }
                }
                [r, "reach", "max"] => (
                    ev.reach_lim.1,
                    format!("{r} wrist-centre reach <= the arm's largest - {} m", m.distance),
                ),
                [r, "reach", _] => (
                    ev.reach_lim.0,
                    format!("{r} wrist-centre reach >= the arm's least + {} m", m.distance),
                ),
                ["robots", ra, a, rb, b] => (
                    m.robot,
                    format!(
                        "gap between {ra} {a} (radius {:.3} m) and {rb} {b} (radius {:.3} m) >= {} m",
                        radius(ev, ra, a),
                        radius(ev, rb, b),
                        m.robot
                    ),
                ),
                ["cage", plane, r, c] => (
                    m.distance,
                    format!(
                        "{r} {c} (radius {:.3} m) stays {} m inside the cage's {plane}",
                        radius(ev, r, c),
                        m.distance
                    ),
                ),
                ["lamp", r, c] => (
                    m.distance,
                    format!(
                        "gap between {r} {c} (radius {:.3} m) and the lamp (radius {} m) >= {} m",
                        radius(ev, r, c),
                        ev.lamp.r,
                        m.distance
                    ),
                ),
                _ => (
                    ev.phase_min,
                    format!(
                        "phase angle >= {} deg (no shadow of the camera on the target)",
                        m.phase_deg
                    ),
                ),
            };
            RowBound {
                name,
                unit,
                bound,
                what,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bounds follow the cell: the KUKA cell's joint limits and capsules, the GP12's in the
    /// default; the mockup's radius with dL.
    #[test]
    fn the_bounds_are_the_cells() {
        let gp12 = row_bounds(&Facility::default(), 1.0 / 2000.0);
        let kuka = row_bounds(&crate::facility::cells::kuka_kr16_pair(), 1.0 / 2000.0);
        assert_eq!(gp12.len(), all_names(crate::roles::Roles::BUILT_IN).len());
        let find = |v: &[RowBound], n: &str| v.iter().find(|r| r.name == n).unwrap().clone();
        let (g, k) = (find(&gp12, "robot1.joint2.upper"), find(&kuka, "robot1.joint2.upper"));
        let mq = Facility::default().margins.joint_angle_deg.to_radians();
        assert_eq!(g.bound, 2.7052 - mq);
        assert!(
            k.what.contains("joint_a2") && (k.bound - (0.6108652381980153 - mq)).abs() < 1e-15,
            "{k:?}"
        );
        let f = find(&kuka, "robots.robot1.forearm.robot2.upper_arm");
        assert!(
            f.what.contains("radius 0.370 m") && f.what.contains("radius 0.290 m"),
            "{f:?}"
        );
        let near = row_bounds(&Facility::default(), 1.0 / 669.0);
        let m = |v: &[RowBound]| find(v, "lamp.robot2.payload").what;
        assert_ne!(m(&gp12), m(&near), "the mockup's radius scales with dL");
        assert_eq!(find(&gp12, "no_shadow.phase").unit, "rad");
    }
}
