//! A run's goals in the files robot software takes: the `trajectory_msgs/JointTrajectory` YAML
//! stream (one document per goal, in the order sent; ROS 2 `{sec, nanosec}` or ROS 1
//! `{secs, nsecs}` times from each goal's start) of the coordinated message and of each robot's,
//! and the joint CSV (times [s] from the run's start, positions [rad, m], velocities [rad/s,
//! m/s], accelerations [rad/s^2, m/s^2] under the URDF joint names). Floats are written in
//! Rust's shortest round-trip form ([`yaml_f64`]). The layout: [`crate::robot::ros`].

use crate::io::{fmt_f64, write_atomic, write_csv, IoError};
use crate::products::MappedPiece;
use crate::robot::poly::{rail_joint, robot_joint_names, secs, PartKind, AXES};
use crate::robot::run::Run;
use crate::roles::Robot;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Errors name the file and, for one value, the 1-based line and the column.
#[derive(Debug, thiserror::Error)]
pub enum RobotExportError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    Bad {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// A mapped piece's folder that cannot be read (file, line and column named).
    #[error(transparent)]
    Piece(#[from] crate::products::PieceError),
}

/// Joint names of robot `robot`'s per-robot message: the robot on the rail (`rail`) has the
/// rail first; the names are by the lab's numbers (`roles`).
pub fn message_joint_names(
    roles: crate::roles::Roles,
    robot: Robot,
    rail: Robot,
    arm: &crate::kinematics::ArmSpec,
) -> Vec<&'static str> {
    let mut v = Vec::new();
    if robot == rail {
        v.push(rail_joint(roles, rail));
    }
    v.extend(robot_joint_names(arm, roles, robot));
    v
}

/// The axes of a run ([`AXES`] order) in robot `robot`'s per-robot message: its six joints,
/// after the rail (axis 0) when the rail carries it.
pub fn robot_axes(robot: Robot, rail: Robot) -> Vec<usize> {
    let joints = 1 + 6 * robot.index()..7 + 6 * robot.index();
    if robot == rail {
        std::iter::once(0).chain(joints).collect()
    } else {
        joints.collect()
    }
}

/// `{secs, nsecs}` of a non-negative time (nanoseconds rounded; a carry moves into secs).
pub fn secs_nsecs(t: f64) -> (u64, u32) {
    let total = (t.max(0.0) * 1e9).round() as u128;
    ((total / 1_000_000_000) as u64, (total % 1_000_000_000) as u32)
}

/// `builtin_interfaces/Duration` `{sec: int32, nanosec: uint32}` of a time in nanoseconds
/// (`nanosec` in `[0, 1e9)`); `None` when `sec` does not fit an int32.
pub fn sec_nanosec(t_ns: i64) -> Option<(i32, u32)> {
    let sec = t_ns.div_euclid(1_000_000_000);
    let nanosec = t_ns.rem_euclid(1_000_000_000) as u32;
    i32::try_from(sec).ok().map(|s| (s, nanosec))
}

/// Which ROS message layout to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RosFlavour {
    /// ROS 2 `trajectory_msgs/msg/JointTrajectory` (`builtin_interfaces` `sec`/`nanosec`, no
    /// `seq`): MotoROS2, ros2_controllers. The default.
    Ros2,
    /// ROS 1 `trajectory_msgs/JointTrajectory` (`header.seq`, `{secs, nsecs}`).
    Ros1,
}

/// A float as YAML 1.1 and 1.2 read it as a float: Rust's shortest round-trip form with a `.`
/// in the mantissa (`1.0`, `1.5e-7`; `1e-7` would be a string to a YAML 1.1 reader).
pub fn yaml_f64(v: f64) -> String {
    let s = format!("{v:?}");
    match s.find('e') {
        Some(i) if !s[..i].contains('.') => format!("{}.0{}", &s[..i], &s[i..]),
        _ => s,
    }
}

fn list(v: impl Iterator<Item = f64>) -> String {
    let s: Vec<String> = v.map(yaml_f64).collect();
    format!("[{}]", s.join(", "))
}

/// The JointTrajectory YAML stream of the axes `axes` of `run`: one document per goal (module
/// doc), every point with positions, velocities and accelerations of those axes, `effort: []`,
/// `time_from_start` from the goal's start. `comments` head the file.
pub fn run_yaml(
    run: &Run,
    axes: &[usize],
    flavour: RosFlavour,
    comments: &[String],
) -> Result<String, RobotExportError> {
    let mut s = String::new();
    for c in comments {
        let _ = writeln!(s, "# {c}");
    }
    let names = run.names;
    let jn: Vec<&str> = axes.iter().map(|&i| names[i]).collect();
    for (gi, goal) in run.goals.iter().enumerate() {
        let t0 = goal.t0_ns();
        let _ = writeln!(
            s,
            "---\n# goal {} of {}: {}, {} points, {:.3} s (from {:.3} s of the run)",
            gi + 1,
            run.goals.len(),
            goal.kind.name(),
            goal.points.len(),
            secs(goal.t1_ns() - t0),
            secs(t0)
        );
        match flavour {
            RosFlavour::Ros2 => {
                let _ = writeln!(s, "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: world");
            }
            RosFlavour::Ros1 => {
                let _ = writeln!(
                    s,
                    "header:\n  seq: 0\n  stamp: {{secs: 0, nsecs: 0}}\n  frame_id: world"
                );
            }
        }
        let _ = writeln!(s, "joint_names: [{}]", jn.join(", "));
        let _ = writeln!(s, "points:");
        for p in &goal.points {
            let t_ns = p.t_ns - t0;
            let _ = writeln!(s, "  - positions: {}", list(axes.iter().map(|&i| p.pos[i])));
            let _ = writeln!(s, "    velocities: {}", list(axes.iter().map(|&i| p.vel[i])));
            let _ = writeln!(s, "    accelerations: {}", list(axes.iter().map(|&i| p.acc[i])));
            let _ = writeln!(s, "    effort: []");
            match flavour {
                RosFlavour::Ros2 => {
                    let (sec, nanosec) = sec_nanosec(t_ns).ok_or_else(|| RobotExportError::Bad {
                        path: PathBuf::from(&run.leg),
                        line: 0,
                        message: format!("time_from_start {t_ns} ns does not fit int32 seconds"),
                    })?;
                    let _ = writeln!(s, "    time_from_start:\n      sec: {sec}\n      nanosec: {nanosec}");
                }
                RosFlavour::Ros1 => {
                    let (secs, nsecs) = secs_nsecs(secs(t_ns));
                    let _ = writeln!(s, "    time_from_start: {{secs: {secs}, nsecs: {nsecs}}}");
                }
            }
        }
    }
    Ok(s)
}

/// Header of `<stem>_joints.csv`: time from the run's start, goal, time from the goal's start,
/// facility time, part, sample, then positions, velocities and accelerations under the URDF
/// joint names.
pub fn joints_csv_header(names: &[&str; AXES]) -> Vec<String> {
    let mut h = vec![
        "time_from_start".to_string(),
        "goal".to_string(),
        "goal_time_from_start".to_string(),
        "t_facility".to_string(),
        "part".to_string(),
        "sample".to_string(),
    ];
    h.extend(names.iter().map(|n| n.to_string()));
    h.extend(names.iter().map(|n| format!("{n}.velocity")));
    h.extend(names.iter().map(|n| format!("{n}.acceleration")));
    h
}

/// The comment lines of a run's YAML.
fn run_comments(p: &MappedPiece, run: &Run, what: &str, flavour: RosFlavour, refused: Option<&str>) -> Vec<String> {
    let m = run.part(PartKind::Mapped);
    let goals: Vec<String> = run
        .goals
        .iter()
        .map(|g| format!("{} ({} points)", g.kind.name(), g.points.len()))
        .collect();
    let mut c = vec![
        format!(
            "{} written by raffaello {}: leg {}, {what}, {:.3} s.",
            match flavour {
                RosFlavour::Ros2 => "trajectory_msgs/msg/JointTrajectory (ROS 2)",
                RosFlavour::Ros1 => "trajectory_msgs/JointTrajectory (ROS 1)",
            },
            env!("CARGO_PKG_VERSION"),
            p.leg,
            run.duration_s()
        ),
        format!(
            "{} goals, one YAML document each, sent in order, each when the one before has finished: {}; at most {} points per goal ([motion] max_goal_points).",
            run.goals.len(),
            goals.join(", "),
            p.facility.motion.max_goal_points
        ),
        "Each goal starts and ends at rest; its first point is at time_from_start 0. The run starts and ends at the park pose ([motion] park_r1, park_r2; rail at the piece's position).".into(),
    ];
    for part in &run.parts {
        c.push(format!(
            "{:>8}: {:.3} s .. {:.3} s of the run",
            part.kind.name(),
            secs(part.t0_ns),
            secs(part.t1_ns)
        ));
    }
    c.push(format!(
        "Mapped sample k at {:.9} + (t_facility_k - {}) s of the run; {} of {} samples are knots (every frame's among them); frames only in the mapped span.",
        secs(m.t0_ns),
        fmt_f64(p.t_facility[0]),
        run.knots.knots,
        run.knots.samples
    ));
    c.push("Positions rad (rail m), velocities rad/s (m/s), accelerations rad/s^2 (m/s^2).".into());
    if p.rail_moves() {
        let rail: Vec<f64> = run.points.iter().map(|pt| pt.pos[0]).collect();
        let (lo, hi) = rail
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        let v = run.points.iter().map(|pt| pt.vel[0].abs()).fold(0.0, f64::max);
        c.push(format!(
            "{} follows the leg's rail curve: {lo:.4} m .. {hi:.4} m, peak {v:.4} m/s (at {:.4} m at park).",
            rail_joint(p.facility.roles, p.facility.rail_robot()),
            p.rail
        ));
    }
    if p.distance_moves() {
        c.push("The lamp distance follows a curve: each frame's exposure factor (d/d_ref)^2 is in the run's triggers (_run.json).".into());
    }
    c.push("Joint names as in raffaello_cell.urdf (`raffaello urdf`).".into());
    if let Some(why) = refused {
        c.push(format!("NOT RUNNABLE: {why}"));
    }
    c
}

/// What the coordinated message moves: both lab robots' groups in lab order, the rail after the
/// robot it carries (`coordinated R1 + rail + R2 (MotoROS2 multi-group)` in the built-in cell).
fn coordinated_what(fac: &crate::facility::Facility) -> String {
    let parts: Vec<String> = fac
        .roles
        .lab_order()
        .iter()
        .map(|&r| {
            let on = if r == fac.rail_robot() { " + rail" } else { "" };
            format!("R{}{on}", fac.roles.number(r))
        })
        .collect();
    format!("coordinated {} (MotoROS2 multi-group)", parts.join(" + "))
}

/// Write the coordinated message (`<stem>.yaml`), the two per-robot messages (`<stem>_r1.yaml`,
/// `<stem>_r2.yaml`, the same points) and the CSV of the run into `out` (the caller picks `OUT`
/// or `OUT/not_runnable`; `refused` names why, in a comment); returns the file names.
pub fn write_run(
    p: &MappedPiece,
    run: &Run,
    out: &Path,
    stem: &str,
    flavour: RosFlavour,
    refused: Option<&str>,
) -> Result<Vec<String>, RobotExportError> {
    crate::io::create_dir_all(out)?;
    let mut written = Vec::new();
    let all: Vec<usize> = (0..AXES).collect();
    let name = format!("{stem}.yaml");
    let text = run_yaml(
        run,
        &all,
        flavour,
        &run_comments(p, run, &coordinated_what(&p.facility), flavour, refused),
    )?;
    write_atomic(&out.join(&name), text.as_bytes())?;
    written.push(name);
    for robot in p.facility.roles.lab_order() {
        let n = p.facility.roles.number(robot);
        let name = format!("{stem}_r{n}.yaml");
        let what = format!("robot {n} only (the coordinated message's points)");
        let text = run_yaml(
            run,
            &robot_axes(robot, p.facility.rail_robot()),
            flavour,
            &run_comments(p, run, &what, flavour, refused),
        )?;
        write_atomic(&out.join(&name), text.as_bytes())?;
        written.push(name);
    }
    let header = joints_csv_header(&run.names);
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    let t_map0 = run.part(PartKind::Mapped).t0_ns;
    let rows = run.goals.iter().flat_map(|g| {
        let g0 = g.t0_ns();
        g.points.iter().map(move |pt| {
            let tf = match pt.sample {
                Some(k) => p.t_facility[k],
                None => p.t_facility[0] + secs(pt.t_ns - t_map0),
            };
            let mut r = vec![
                fmt_f64(secs(pt.t_ns)),
                g.kind.name().to_string(),
                fmt_f64(secs(pt.t_ns - g0)),
                fmt_f64(tf),
                pt.part.name().to_string(),
                pt.sample.map(|k| k.to_string()).unwrap_or_default(),
            ];
            r.extend(pt.pos.iter().chain(&pt.vel).chain(&pt.acc).map(|v| fmt_f64(*v)));
            r
        })
    });
    let name = format!("{stem}_joints.csv");
    write_csv(&out.join(&name), &hdr, rows)?;
    written.push(name);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secs_nsecs_carry() {
        assert_eq!(secs_nsecs(0.0), (0, 0));
        assert_eq!(secs_nsecs(1.25), (1, 250_000_000));
        assert_eq!(secs_nsecs(2.9999999999), (3, 0));
        assert_eq!(sec_nanosec(2_999_999_999), Some((2, 999_999_999)));
        assert_eq!(sec_nanosec(3_000_000_000), Some((3, 0)));
        assert_eq!(sec_nanosec(i64::from(i32::MAX) * 1_000_000_000 + 1_000_000_000), None);
    }

    #[test]
    fn yaml_floats_have_a_mantissa_point() {
        assert_eq!(yaml_f64(0.0), "0.0");
        assert_eq!(yaml_f64(1e-7), "1.0e-7");
        assert_eq!(yaml_f64(-2.5e-12), "-2.5e-12");
        assert_eq!(yaml_f64(0.042), "0.042");
        for v in [1e-7, -3.3e21, 0.1 + 0.2, std::f64::consts::PI] {
            assert_eq!(yaml_f64(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn csv_header_uses_the_urdf_names() {
        let h = joints_csv_header(&crate::robot::poly::axis_names(
            &crate::kinematics::GP12,
            crate::roles::Roles::BUILT_IN,
            Robot::Camera,
        ));
        assert_eq!(h.len(), 6 + 3 * 13);
        assert_eq!(h[6], crate::robot::poly::RAIL_JOINT);
        assert_eq!(h[7], "r1_joint_1_s");
        assert_eq!(h[18], "r2_joint_6_t");
        assert_eq!(h[19], "r1_rail.velocity");
        assert_eq!(h[32], "r1_rail.acceleration");
    }
}
