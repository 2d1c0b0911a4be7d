//! Timed joint trajectories of a mapped piece in the forms robot software takes, the export of
//! every piece of a map, and its one verdict line.
//!
//! Input: a mapped piece's folder `MAPDIR/legs/ID/` with `trajectory.csv` (columns `t_facility`,
//! `q{r}_{j}` [rad], `dq{r}_{j}` [rad per facility second], written by the mapping stage),
//! `facility.toml` (resolved: `rail.position` is the piece's rail position) and `solution.json`.
//!
//! Output per piece (`<stem>` = the leg id as a file name), in `OUT/` when the run is runnable
//! and in `OUT/not_runnable/` when it is not (same names; `--export-violating` writes a refused
//! run in `OUT/` all the same, marked `forced`):
//! - `<stem>.yaml` (coordinated: `r1_rail`, robot 1's joints, robot 2's, one MotoROS2
//!   multi-group message), `<stem>_r1.yaml` (the rail and robot 1), `<stem>_r2.yaml` (robot 2):
//!   each a YAML stream of **three documents, one `trajectory_msgs/JointTrajectory` per goal**,
//!   in the order they are sent (`---` starts each; a `# goal N of 3: NAME ...` comment line
//!   before each document; comments at the head of the file describe the run): `approach`
//!   (park, each via-point, the lead-in start: 2 points for the straight move), `run` (the
//!   lead-in start at rest, the mapped span's knots, the lead-out end at rest) and `return`
//!   (the lead-out end, each via-point, park). Every goal starts at rest where the one before
//!   ends, its first point at `time_from_start = 0`, and ends at rest; send goal `N + 1` when
//!   goal `N` has finished. Each point has `positions` [rad, m], `velocities` [rad/s, m/s],
//!   `accelerations` [rad/s^2, m/s^2], `effort: []` and `time_from_start` (ROS 2:
//!   `{sec, nanosec}`; ROS 1 with `--ros1`: `{secs, nsecs}`), joint names from
//!   [`crate::robot::urdf`] (`r1_rail`, `r1_joint_1_s` … `r1_joint_6_t`; `r2_joint_1_s` …). A
//!   goal has at most `[motion] max_goal_points` points (MotoROS2: 200); a run whose goal would
//!   need more is refused (this program does not write MotoROS2's point-queue form). Read the
//!   documents with `yaml.safe_load_all` (Python) or [`msg::parse_goals`]. The rail stays at
//!   the piece's rail position, velocity 0, unless the piece's rail follows a curve
//!   ([`MappedPiece::rail_moves`](crate::products::MappedPiece::rail_moves)); then its
//!   positions, velocities and accelerations are the curve's in the mapped span and the blends'
//!   around it (at park it is at the piece's rail position either way).
//! - `<stem>_joints.csv`: the same points, one line each: `time_from_start` (from the run's
//!   start), `goal`, `goal_time_from_start` (the YAML's), `t_facility`, `part`, `sample`, the
//!   positions under the URDF joint names, the velocities as `<name>.velocity`, the
//!   accelerations as `<name>.acceleration`. A goal's first point repeats the one before's last.
//! - `<stem>_run.json` (`runnable`, every violation, the goals, the knots, the paths, the
//!   triggers with their goal and time, the `job` slot), `<stem>_rehearsal.{json,md,png}`.
//!
//! Time is facility time [s]: mapped sample k is at `t_map0 + (t_facility_k - t_facility_0)`
//! from the run's start (`t_map0`, the mapped span's start, is in the header comment).
//!
//! The export's verdict ([`RobotExportSummary::verdict`], the last line `robot` and `dataset`
//! print): `RUNNABLE: k of n runs ...` when every run is runnable, else `NOT RUNNABLE: k of n
//! runs ...; first refused <piece>: <worst row> = <value> <unit> at t = ... s (<part>)`.

use crate::io::{fmt_f64, write_atomic, write_csv, IoError};
pub use crate::products::{read_piece, MappedPiece};
use crate::robot::motion::{self, GoalKind, PartKind, Run, Violation};
use crate::robot::urdf::{JOINT_NAMES, RAIL_JOINT};
use crate::roles::Robot;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The folder (inside the export's output) of the runs that are not runnable.
pub const NOT_RUNNABLE_DIR: &str = "not_runnable";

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

/// Joint names of robot `robot`'s per-robot message: robot 1 has the rail first.
pub fn message_joint_names(robot: Robot) -> Vec<&'static str> {
    let mut v = Vec::new();
    if robot == Robot::Camera {
        v.push(RAIL_JOINT);
    }
    v.extend(JOINT_NAMES[robot.index()]);
    v
}

/// The axes of a run ([`motion::AXES`] order) in robot `robot`'s per-robot message.
pub fn robot_axes(robot: Robot) -> Vec<usize> {
    match robot {
        Robot::Camera => (0..7).collect(),
        Robot::Mockup => (7..13).collect(),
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
    let names = motion::axis_names();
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
            motion::secs(goal.t1_ns() - t0),
            motion::secs(t0)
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
                    let (secs, nsecs) = secs_nsecs(motion::secs(t_ns));
                    let _ = writeln!(s, "    time_from_start: {{secs: {secs}, nsecs: {nsecs}}}");
                }
            }
        }
    }
    Ok(s)
}

/// The typed form of the ROS 2 message, field for field as in `trajectory_msgs/msg/JointTrajectory`
/// (`std_msgs/Header`, `builtin_interfaces/Time` and `Duration`: `int32 sec`, `uint32 nanosec`),
/// unknown fields refused: what the rehearsal reads back and the schema test holds the files to.
pub mod msg {
    /// `builtin_interfaces/Time` and `builtin_interfaces/Duration`.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Stamp {
        pub sec: i32,
        pub nanosec: u32,
    }
    /// `std_msgs/msg/Header`.
    #[derive(Debug, Clone, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Header {
        pub stamp: Stamp,
        pub frame_id: String,
    }
    /// `trajectory_msgs/msg/JointTrajectoryPoint`.
    #[derive(Debug, Clone, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct JointTrajectoryPoint {
        pub positions: Vec<f64>,
        pub velocities: Vec<f64>,
        pub accelerations: Vec<f64>,
        pub effort: Vec<f64>,
        pub time_from_start: Stamp,
    }
    /// `trajectory_msgs/msg/JointTrajectory`.
    #[derive(Debug, Clone, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct JointTrajectory {
        pub header: Header,
        pub joint_names: Vec<String>,
        pub points: Vec<JointTrajectoryPoint>,
    }

    impl Stamp {
        /// Nanoseconds.
        pub fn ns(&self) -> i64 {
            self.sec as i64 * 1_000_000_000 + self.nanosec as i64
        }
    }

    /// The goals of an exported file: every YAML document of the stream, in order, as a
    /// JointTrajectory.
    pub fn parse_goals(text: &str) -> Result<Vec<JointTrajectory>, serde_yaml::Error> {
        use serde::Deserialize as _;
        serde_yaml::Deserializer::from_str(text)
            .map(JointTrajectory::deserialize)
            .collect()
    }

    /// What a JointTrajectory must satisfy beyond its types: `nanosec < 1e9`, every point's
    /// arrays of the joint count (accelerations and effort may be empty; accelerations given on
    /// all points or none), finite numbers, unique joint names, `time_from_start` strictly
    /// increasing. The first breach, with the point's index.
    pub fn check(m: &JointTrajectory) -> Result<(), String> {
        let n = m.joint_names.len();
        if n == 0 {
            return Err("no joint names".into());
        }
        let mut names = m.joint_names.clone();
        names.sort();
        names.dedup();
        if names.len() != n {
            return Err("joint names repeat".into());
        }
        if m.header.stamp.nanosec >= 1_000_000_000 {
            return Err("header.stamp.nanosec >= 1e9".into());
        }
        let with_acc = m.points.first().is_some_and(|p| !p.accelerations.is_empty());
        let mut prev: Option<i64> = None;
        for (i, p) in m.points.iter().enumerate() {
            if p.time_from_start.nanosec >= 1_000_000_000 {
                return Err(format!("point {i}: time_from_start.nanosec >= 1e9"));
            }
            for (field, v, may_be_empty) in [
                ("positions", &p.positions, false),
                ("velocities", &p.velocities, false),
                ("accelerations", &p.accelerations, !with_acc),
                ("effort", &p.effort, true),
            ] {
                if !(v.len() == n || (may_be_empty && v.is_empty())) {
                    return Err(format!("point {i}: {field} has {} entries for {n} joints", v.len()));
                }
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(format!("point {i}: {field} has a value that is not finite"));
                }
            }
            let t = p.time_from_start.ns();
            if prev.is_some_and(|q| t <= q) {
                return Err(format!("point {i}: time_from_start does not increase"));
            }
            prev = Some(t);
        }
        Ok(())
    }
}

/// Header of `<stem>_joints.csv`: time from the run's start, goal, time from the goal's start,
/// facility time, part, sample, then positions, velocities and accelerations under the URDF
/// joint names.
pub fn joints_csv_header() -> Vec<String> {
    let names = motion::axis_names();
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
            motion::secs(part.t0_ns),
            motion::secs(part.t1_ns)
        ));
    }
    c.push(format!(
        "Mapped sample k at {:.9} + (t_facility_k - {}) s of the run; {} of {} samples are knots (every frame's among them); frames only in the mapped span.",
        motion::secs(m.t0_ns),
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
            "{RAIL_JOINT} follows the leg's rail curve: {lo:.4} m .. {hi:.4} m, peak {v:.4} m/s (at {:.4} m at park).",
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
    let all: Vec<usize> = (0..motion::AXES).collect();
    let name = format!("{stem}.yaml");
    let text = run_yaml(
        run,
        &all,
        flavour,
        &run_comments(
            p,
            run,
            "coordinated R1 + rail + R2 (MotoROS2 multi-group)",
            flavour,
            refused,
        ),
    )?;
    write_atomic(&out.join(&name), text.as_bytes())?;
    written.push(name);
    for robot in Robot::BOTH {
        let name = format!("{stem}_r{}.yaml", robot.number());
        let what = format!("robot {} only (the coordinated message's points)", robot.number());
        let text = run_yaml(
            run,
            &robot_axes(robot),
            flavour,
            &run_comments(p, run, &what, flavour, refused),
        )?;
        write_atomic(&out.join(&name), text.as_bytes())?;
        written.push(name);
    }
    let header = joints_csv_header();
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    let t_map0 = run.part(PartKind::Mapped).t0_ns;
    let rows = run.goals.iter().flat_map(|g| {
        let g0 = g.t0_ns();
        g.points.iter().map(move |pt| {
            let tf = match pt.sample {
                Some(k) => p.t_facility[k],
                None => p.t_facility[0] + motion::secs(pt.t_ns - t_map0),
            };
            let mut r = vec![
                fmt_f64(motion::secs(pt.t_ns)),
                g.kind.name().to_string(),
                fmt_f64(motion::secs(pt.t_ns - g0)),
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
        let h = joints_csv_header();
        assert_eq!(h.len(), 6 + 3 * 13);
        assert_eq!(h[6], RAIL_JOINT);
        assert_eq!(h[7], "r1_joint_1_s");
        assert_eq!(h[18], "r2_joint_6_t");
        assert_eq!(h[19], "r1_rail.velocity");
        assert_eq!(h[32], "r1_rail.acceleration");
    }
}

/// Points of one exported goal.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GoalPoints {
    pub goal: GoalKind,
    pub points: usize,
    /// `[motion] max_goal_points`.
    pub limit: usize,
    /// Start and end [s from the run's start].
    pub t0: f64,
    pub t1: f64,
}

/// The plan of a run, its verdict and its goals, per piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// Parts of the run: name, start and end [s from the run's start], exported points.
    pub parts: Vec<RunPart>,
    /// The exported goals, in the order they are sent.
    pub goals: Vec<GoalPoints>,
    pub duration_s: f64,
    /// Camera triggers (frames) in the mapped span.
    pub triggers: usize,
    /// The plan's verdict of every part: approach, lead-in, lead-out and return at
    /// `[motion] check_step_s`; the mapped span at the controller's rate where its knots were
    /// reduced.
    pub checks: Vec<motion::SpanCheck>,
    /// How the approach and the return were planned (straight, or around a violation).
    pub paths: Vec<crate::robot::paths::PathReport>,
    /// The mapped span's knots and the tolerance they reach.
    pub knots: crate::robot::knots::KnotReport,
    /// Largest |exported time - mapped time| of a mapped sample [s] (nanosecond rounding).
    pub time_rounding_s: f64,
}

/// One part of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunPart {
    pub part: PartKind,
    pub t0: f64,
    pub t1: f64,
    /// Exported points in the part (a goal's first point counted in the part it starts).
    pub points: usize,
    /// Polynomial segments the controller follows in it (moves of a path, Hermite segments
    /// between knots).
    pub segments: usize,
}

/// What [`export_all`] wrote for one piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PieceExport {
    pub leg: String,
    pub folder: String,
    pub samples: usize,
    /// Duration of the mapped span [s].
    pub duration_s: f64,
    /// The mapping's own worst row over the piece's samples (`g_max` of `trajectory.csv`; > 0:
    /// the mapped piece itself violates a row).
    pub mapped_g_max: Option<f64>,
    /// Files relative to the output folder (`not_runnable/...` for a refused run).
    pub files: Vec<String>,
    /// Whether the run passes: the plan's verdict, the goals' sizes and the rehearsal hold.
    pub runnable: bool,
    /// Why it is not runnable (empty: it is), one line per violation.
    pub refused: Vec<String>,
    /// Every violation: each violated row of each part (value, unit, time), each axis over its
    /// acceleration or jerk limit, the rail, the frames, the goals, the plan.
    pub violations: Vec<Violation>,
    /// Written as runnable (in the output folder itself, with the JBI) although refused
    /// (`--export-violating`).
    pub forced: bool,
    pub run: Option<RunReport>,
    pub rehearsal: Option<crate::robot::rehearse::Rehearsal>,
    /// The coordinated INFORM job, when written.
    pub job: Option<crate::robot::inform::JobReport>,
}

impl PieceExport {
    /// Whether a part around the mapped span (approach, lead-in, lead-out, return) fails the
    /// run's verdict or its rehearsal.
    pub fn refused_around_the_span(&self) -> bool {
        self.violations
            .iter()
            .any(|v| ["approach", "lead_in", "lead_out", "return"].contains(&v.part.as_str()))
    }
}

/// What [`export_all`] wrote (also `summary.json` in the output folder).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotExportSummary {
    pub flavour: RosFlavour,
    pub pieces: Vec<PieceExport>,
    /// Runs and of them runnable.
    pub runs: usize,
    pub runnable: usize,
    /// The one verdict line (the last line `robot` and `dataset` print).
    pub verdict: String,
    /// Points of the longest exported goal of a runnable run, and `[motion] max_goal_points`.
    pub longest_goal_points: usize,
    pub max_goal_points: usize,
    /// Worst camera-to-mockup relative pose error at a frame of a runnable run [mm, deg].
    pub worst_frame_mm: f64,
    pub worst_frame_deg: f64,
    /// Worst camera and mockup deviation from the mapped poses at a dropped sample of a
    /// runnable run (the knot reduction, as rehearsed) [m, rad].
    pub worst_knot_deviation: crate::robot::frames::PoseError,
    /// The target body the pieces were mapped with (the map's record, when it has one).
    pub body: Option<crate::products::BodyRecord>,
    /// Whether that body is an assumption (the mission named none and no `--body` confirmed
    /// it): said on the first line of `setup_steps.md` too.
    pub body_assumed: bool,
    /// Why the INFORM jobs were not written (placeholder calibration without permission), if so.
    pub jobs_skipped: Option<String>,
    /// The placeholder reason when jobs were written with placeholder pulses.
    pub placeholder_pulses: Option<String>,
    /// The manual steps between pieces (`setup_steps.md`).
    pub setup_steps: String,
    /// Advice where pieces are refused in the motion around the mapped span and the mapping
    /// kept no reserve there (`[motion] end_reserve = 0`).
    pub hint: Option<String>,
    /// The park pose every run starts and ends at ([`motion::choose_park`]), its verdict, and
    /// whether it replaced the default park or suggests one for the facility file's.
    pub park: Option<motion::ParkChoice>,
}

impl RobotExportSummary {
    /// The verdict line (module doc): `RUNNABLE: n of n runs ...` or `NOT RUNNABLE: k of n runs
    /// ...; first refused <piece>: <worst row> ...`.
    pub fn verdict_line(&self) -> String {
        let n = self.pieces.len();
        let k = self.pieces.iter().filter(|p| p.runnable).count();
        if n == 0 {
            return "NOT RUNNABLE: 0 of 0 runs (no piece to export)".into();
        }
        let e = &self.worst_knot_deviation;
        if k == n {
            return format!(
                "RUNNABLE: {k} of {n} runs; longest goal {} points (limit {}); worst frame label error {:.3e} mm, {:.3e} deg; worst knot deviation camera {:.3e} mm, {:.3e} deg, mockup {:.3e} mm, {:.3e} deg",
                self.longest_goal_points,
                self.max_goal_points,
                self.worst_frame_mm,
                self.worst_frame_deg,
                1e3 * e.camera_m,
                e.camera_rad.to_degrees(),
                1e3 * e.mockup_m,
                e.mockup_rad.to_degrees()
            );
        }
        let refused: Vec<&PieceExport> = self.pieces.iter().filter(|p| !p.runnable).collect();
        let first = refused[0];
        let why = motion::worst(&first.violations)
            .map(|v| v.short())
            .unwrap_or_else(|| "see summary.json".into());
        let forced = refused.iter().filter(|p| p.forced).count();
        format!(
            "NOT RUNNABLE: {k} of {n} runs runnable; first refused {}: {why}; refused: {}{}",
            first.leg,
            refused.iter().map(|p| p.leg.as_str()).collect::<Vec<_>>().join(", "),
            if forced > 0 {
                format!(" ({forced} written as runnable anyway: --export-violating)")
            } else {
                format!(" (their files are in {NOT_RUNNABLE_DIR}/)")
            }
        )
    }
}

/// How [`export_all`] treats the INFORM jobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobPolicy {
    /// Refuse (error) when the calibration is a placeholder.
    Require,
    /// Skip the jobs (recorded in the summary) when the calibration is a placeholder.
    SkipPlaceholder,
    /// Write them, marked DO NOT RUN, even with placeholder pulses.
    AllowPlaceholder,
}

/// Options of [`export_all_with`].
#[derive(Debug, Clone)]
pub struct RobotOptions {
    /// Camera trigger every `every` samples.
    pub every: usize,
    pub policy: JobPolicy,
    pub flavour: RosFlavour,
    /// Write pieces whose motion check or rehearsal violates a row as runnable all the same.
    pub export_violating: bool,
    /// Only these pieces (folder names under `legs/`); `None`: every piece. The dataset passes
    /// the pieces it exported, so that a piece it skipped gets no trajectory or job either.
    pub pieces: Option<Vec<String>>,
    /// Whether the body is an assumption, and the notice that says so (`None`: from the map:
    /// assumed where its record names no body, [`crate::products::map_body`]).
    pub body_assumed: Option<bool>,
    pub body_notice: Option<String>,
}

impl RobotOptions {
    /// A trigger every `every` samples, the ROS 2 layout, refusing violating pieces, every
    /// piece, the body as the map records it.
    pub fn new(every: usize, policy: JobPolicy) -> Self {
        RobotOptions {
            every,
            policy,
            flavour: RosFlavour::Ros2,
            export_violating: false,
            pieces: None,
            body_assumed: None,
            body_notice: None,
        }
    }
}

/// [`export_all_with`] with the ROS 2 layout, refusing violating pieces, for the pieces named
/// (folder names under `legs/`; `None`: all).
pub fn export_all(
    map_dir: &Path,
    out: &Path,
    every: usize,
    policy: JobPolicy,
    pieces: Option<&[String]>,
) -> Result<RobotExportSummary, ExportAllError> {
    let mut o = RobotOptions::new(every, policy);
    o.pieces = pieces.map(<[String]>::to_vec);
    export_all_with(map_dir, out, &o)
}

fn folder_name(d: &Path) -> String {
    d.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Export every piece of `map_dir/legs/*` (sorted) to `out`: per piece the planned run
/// (approach and return planned around what the straight move violates, lead-in, the mapped
/// span at its knots, lead-out; [`crate::robot::motion`]), its verdict, the controller
/// rehearsal of the written goals ([`crate::robot::rehearse`]), the coordinated goals
/// (`<stem>.yaml`), the per-robot goals, the joint CSV, `<stem>_run.json`,
/// `<stem>_rehearsal.{json,md,png}` and, per `policy`, the coordinated INFORM job (`<stem>.JBI`,
/// runnable pieces only); a run that is not runnable in `out/not_runnable/`; then
/// `setup_steps.md` and `summary.json` with the verdict line.
pub fn export_all_with(map_dir: &Path, out: &Path, o: &RobotOptions) -> Result<RobotExportSummary, ExportAllError> {
    let legs_dir = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs_dir).map_err(|e| RobotExportError::Read {
        path: legs_dir.clone(),
        source: e,
    })?;
    let mut all: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("trajectory.csv").is_file())
        .collect();
    all.sort();
    let exported = |p: &Path| {
        o.pieces
            .as_ref()
            .is_none_or(|only| only.iter().any(|n| *n == folder_name(p)))
    };
    if !all.iter().any(|d| exported(d)) {
        return Err(RobotExportError::Bad {
            path: legs_dir,
            line: 0,
            message: "no legs found (expected legs/<ID>/trajectory.csv)".into(),
        }
        .into());
    }
    let mut every_piece: Vec<MappedPiece> = all
        .iter()
        .map(|d| read_piece(d).map_err(RobotExportError::from))
        .collect::<Result<_, _>>()?;
    // One park pose for the map: the facility's where it holds for every piece's setup, else
    // the nearest scanned one that does (said in the summary and the setup steps). Chosen over
    // every piece of the map, exported or not, so that `robot`, `dataset` and `view` park alike.
    let park = motion::apply_park(&mut every_piece);
    let pieces: Vec<MappedPiece> = every_piece.into_iter().filter(|p| exported(&p.dir)).collect();
    // The calibration: one per export (from the first piece's facility; all must agree).
    let table = pieces[0].facility.controller.clone();
    for p in &pieces[1..] {
        if p.facility.controller != table {
            return Err(ExportAllError::Mismatch(p.dir.join("facility.toml")));
        }
    }
    let policy = o.policy;
    let cal = match crate::robot::pulses::check(table.as_ref(), policy == JobPolicy::AllowPlaceholder) {
        Ok((c, why)) => Ok((c, why)),
        Err(crate::robot::pulses::CalibrationError::Placeholder(why)) if policy == JobPolicy::SkipPlaceholder => {
            Err(why)
        }
        Err(e) => {
            return Err(ExportAllError::Calibration {
                path: pieces[0].dir.join("facility.toml"),
                cause: e,
            })
        }
    };
    let body = crate::products::map_body(map_dir)
        .map_err(|e| RobotExportError::from(crate::products::PieceError::Product(e)))?;
    let body_assumed = o.body_assumed.unwrap_or_else(|| {
        body.as_ref()
            .is_none_or(|b| b.mission == crate::products::UNSPECIFIED_BODY)
    });
    let body_notice = body_assumed.then(|| {
        o.body_notice.clone().unwrap_or_else(|| {
            let m = &pieces[0].facility.mockup;
            format!(
                "the mission names no target body: the pieces were mapped with the facility's mockup {} (semi-axes {:?} m); mount that mockup, or map again with --body if the mission's body is another",
                m.body, m.semi_axes
            )
        })
    });
    crate::io::create_dir_all(out)?;
    let mut summary = RobotExportSummary {
        flavour: o.flavour,
        pieces: vec![],
        runs: 0,
        runnable: 0,
        verdict: String::new(),
        longest_goal_points: 0,
        max_goal_points: pieces[0].facility.motion.max_goal_points,
        worst_frame_mm: 0.0,
        worst_frame_deg: 0.0,
        worst_knot_deviation: Default::default(),
        body,
        body_assumed,
        jobs_skipped: cal.as_ref().err().cloned(),
        placeholder_pulses: cal.as_ref().ok().and_then(|(_, w)| w.clone()),
        setup_steps: "setup_steps.md".into(),
        hint: None,
        park,
    };
    for p in &pieces {
        let stem = crate::dataset::file_stem(&p.leg);
        summary.pieces.push(export_piece(p, out, &stem, o, &cal)?);
    }
    // Refusals in the blends and moves around the mapped span, of pieces mapped without a
    // reserve at their ends: the mapping left those parts no room.
    let blends = summary
        .pieces
        .iter()
        .zip(&pieces)
        .filter(|(e, p)| p.facility.motion.end_reserve == 0.0 && e.refused_around_the_span())
        .count();
    if blends > 0 {
        summary.hint = Some(format!(
            "{blends} of {} pieces are refused in the motion around the mapped span, and they were mapped with \
             `[motion] end_reserve = 0`: mapping with the default `end_reserve = {}` keeps that much on every \
             row at each piece's first and last sample, room for the lead-in and lead-out",
            pieces.len(),
            crate::facility::motion::END_RESERVE
        ));
    }
    summary.runs = summary.pieces.len();
    summary.runnable = summary.pieces.iter().filter(|p| p.runnable).count();
    for e in summary.pieces.iter().filter(|p| p.runnable) {
        if let Some(r) = &e.run {
            summary.longest_goal_points = summary
                .longest_goal_points
                .max(r.goals.iter().map(|g| g.points).max().unwrap_or(0));
        }
        if let Some(r) = &e.rehearsal {
            summary.worst_frame_mm = summary.worst_frame_mm.max(r.worst_frame_mm);
            summary.worst_frame_deg = summary.worst_frame_deg.max(r.worst_frame_deg);
            summary.worst_knot_deviation = summary.worst_knot_deviation.max(r.knots.at_dropped);
        }
    }
    summary.verdict = summary.verdict_line();
    let steps = setup_steps(&pieces, &summary.pieces, summary.park.as_ref(), body_notice.as_deref());
    write_atomic(&out.join("setup_steps.md"), steps.as_bytes())?;
    crate::io::write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

type Calibration = Result<(crate::robot::pulses::ControllerCalibration, Option<String>), String>;

fn export_piece(
    p: &MappedPiece,
    out: &Path,
    stem: &str,
    o: &RobotOptions,
    cal: &Calibration,
) -> Result<PieceExport, ExportAllError> {
    let mut ex = PieceExport {
        leg: p.leg.clone(),
        folder: folder_name(&p.dir),
        samples: p.len(),
        duration_s: p.time_from_start(p.len() - 1),
        mapped_g_max: p
            .g_max
            .as_ref()
            .map(|g| g.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        files: vec![],
        runnable: false,
        refused: vec![],
        violations: vec![],
        forced: false,
        run: None,
        rehearsal: None,
        job: None,
    };
    let run = match motion::plan_run(p, o.every) {
        Ok(r) => r,
        Err(e) => {
            let v = Violation::plan(&e);
            ex.refused.push(v.text.clone());
            ex.violations.push(v);
            return Ok(ex);
        }
    };
    let m = &p.facility.motion;
    let mut vs: Vec<Violation> = Vec::new();
    // The plan's verdict of every part, every violated row.
    for c in &run.checks {
        vs.extend(c.violated.iter().map(|v| Violation::of_row(c.part, v, "verdict")));
    }
    for pr in run.paths.iter().filter(|r| !r.passed && r.tried > 0) {
        vs.push(Violation::other(
            pr.part.name(),
            "path",
            "plan",
            None,
            "",
            None,
            "verdict",
            format!(
                "no path around the straight move's violation found ({} candidates tried: other joint orders, retracts of joints L and U)",
                pr.tried
            ),
        ));
    }
    // Goals MotoROS2 accepts.
    for g in &run.goals {
        if g.points.len() > m.max_goal_points {
            let mut v = Violation::other(
                &format!("goal.{}", g.kind.name()),
                "goal.points",
                "goal",
                Some(g.points.len() as f64),
                "points",
                None,
                "export",
                format!(
                    "goal {} needs {} points ({} knots within the knot tolerance), more than [motion] max_goal_points = {}; this program does not write MotoROS2's point-queue (streaming) form: loosen [motion] knot_tolerance_m / knot_tolerance_deg, map the leg in shorter pieces, or raise max_goal_points for a driver that takes more",
                    g.kind.name(),
                    g.points.len(),
                    run.knots.knots,
                    m.max_goal_points,
                ),
            );
            v.limit = Some(m.max_goal_points as f64);
            vs.push(v);
        }
    }
    // The rehearsal replays the goals as written (parsed back from their text).
    let all: Vec<usize> = (0..motion::AXES).collect();
    let text = run_yaml(&run, &all, RosFlavour::Ros2, &[])?;
    let parsed = msg::parse_goals(&text).map_err(|e| RobotExportError::Bad {
        path: out.join(format!("{stem}.yaml")),
        line: e.location().map(|l| l.line()).unwrap_or(0),
        message: format!("the written goals do not parse: {e}"),
    })?;
    let rows = crate::products::TrajectoryRow::read_all(&p.dir.join("trajectory.csv"))
        .map_err(|e| RobotExportError::from(crate::products::PieceError::Product(e)))?;
    let rehearsal = crate::robot::rehearse::rehearse(p, &rows, &run, &parsed);
    match &rehearsal {
        Ok((r, _)) => vs.extend(r.violations.iter().cloned()),
        Err(e) => vs.push(Violation::other(
            "plan",
            "rehearsal",
            "plan",
            None,
            "",
            None,
            "rehearsal",
            e.to_string(),
        )),
    }
    ex.violations = motion::merge(vs);
    ex.refused = ex.violations.iter().map(|v| v.text.clone()).collect();
    ex.runnable = ex.violations.is_empty();
    ex.forced = !ex.runnable && o.export_violating;
    let as_runnable = ex.runnable || ex.forced;
    let (dir, prefix) = if as_runnable {
        (out.to_path_buf(), String::new())
    } else {
        (out.join(NOT_RUNNABLE_DIR), format!("{NOT_RUNNABLE_DIR}/"))
    };
    let why = ex.refused.join("; ");
    let mut files = write_run(p, &run, &dir, stem, o.flavour, (!ex.runnable).then_some(why.as_str()))?;
    if let Ok((r, trace)) = &rehearsal {
        let name = format!("{stem}_rehearsal.json");
        crate::io::write_json(&dir.join(&name), r)?;
        files.push(name);
        let name = format!("{stem}_rehearsal.md");
        write_atomic(&dir.join(&name), crate::robot::rehearse::markdown(r).as_bytes())?;
        files.push(name);
        let name = format!("{stem}_rehearsal.png");
        crate::robot::rehearse::figure(&dir.join(&name), r, trace, &run).map_err(ExportAllError::Plot)?;
        files.push(name);
    }
    ex.rehearsal = rehearsal.ok().map(|(r, _)| r);
    let count = |k: PartKind| {
        run.goals
            .iter()
            .enumerate()
            .flat_map(|(gi, g)| g.points.iter().enumerate().filter(move |(i, _)| gi == 0 || *i > 0))
            .filter(|(_, x)| x.part == k)
            .count()
    };
    ex.run = Some(RunReport {
        parts: run
            .parts
            .iter()
            .map(|pt| RunPart {
                part: pt.kind,
                t0: motion::secs(pt.t0_ns),
                t1: motion::secs(pt.t1_ns),
                points: count(pt.kind),
                segments: pt.segments.len(),
            })
            .collect(),
        goals: run
            .goals
            .iter()
            .map(|g| GoalPoints {
                goal: g.kind,
                points: g.points.len(),
                limit: m.max_goal_points,
                t0: motion::secs(g.t0_ns()),
                t1: motion::secs(g.t1_ns()),
            })
            .collect(),
        duration_s: run.duration_s(),
        triggers: run.triggers.len(),
        checks: run.checks.clone(),
        paths: run.paths.clone(),
        knots: run.knots.clone(),
        time_rounding_s: run.time_rounding_s,
    });
    // The coordinated INFORM job (runnable pieces): written unless its pulses miss the frame
    // tolerance (then only its report, which says why).
    if let (Ok((c, placeholder)), true) = (cal, as_runnable) {
        let (text, rep) = crate::robot::inform::coordinated_job(p, c, o.every, placeholder.as_deref())?;
        if let Some(text) = text {
            let name = format!("{stem}.JBI");
            write_atomic(&dir.join(&name), text.as_bytes())?;
            files.push(name);
        }
        ex.job = Some(rep);
    }
    let run_goal0 = run.goal(GoalKind::Run).t0_ns();
    let name = format!("{stem}_run.json");
    crate::io::write_json(
        &dir.join(&name),
        &serde_json::json!({
            "leg": p.leg,
            "runnable": ex.runnable,
            "forced": ex.forced,
            "violations": ex.violations,
            "run": ex.run,
            "job": ex.job,
            "triggers": run.triggers.iter().map(|t| {
                let mut v = serde_json::json!({
                    "frame": t.frame, "sample": t.sample, "time_from_start": motion::secs(t.t_ns),
                    "goal": GoalKind::Run.name(), "goal_time_from_start": motion::secs(t.t_ns - run_goal0),
                    "t_facility": p.t_facility[t.sample],
                });
                // The frame's exposure factor only when the lamp distance follows a curve.
                if let Some(e) = t.exposure {
                    v["exposure"] = e.into();
                }
                v
            }).collect::<Vec<_>>(),
            // The coordinated INFORM job's report (`null`: no job written).
            "job": ex.job,
        }),
    )?;
    files.push(name);
    ex.files = files.into_iter().map(|f| format!("{prefix}{f}")).collect();
    Ok(ex)
}

/// The manual steps before and between the pieces, in order (`setup_steps.md`): lamp stand,
/// mockup mount (hemisphere, scale), the rail move at park (checked by the verdict along the
/// travel), then the run.
pub fn setup_steps(
    pieces: &[MappedPiece],
    exports: &[PieceExport],
    park: Option<&motion::ParkChoice>,
    body_assumed: Option<&str>,
) -> String {
    let mut s = String::new();
    if let Some(why) = body_assumed {
        let _ = writeln!(s, "**BODY ASSUMED:** {why}.\n");
    }
    s.push_str("# Setup steps, in order\n\n");
    let deg = |q: &[f64; 6]| {
        q.iter()
            .map(|v| format!("{:.1}", v.to_degrees()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(c) = park {
        let rad = |q: &[f64; 6]| q.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", ");
        let held = match c.approaches_hold {
            Some([n, h]) => format!(
                " and, of the nearest such poses, lets the most pieces' approach and return pass the verdict ({h} of {n})"
            ),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "Park: robot 1 ({}) deg, robot 2 ({}) deg, joints S, L, U, R, B, T; worst row at park over every piece's setup and the whole rail travel: {} = {}{}.\n",
            deg(&c.park_r1),
            deg(&c.park_r2),
            c.worst_row,
            crate::constraints::value_text(c.worst_value),
            if c.worst_value > 0.0 { " (VIOLATED: the runs from it are refused)" } else { "" }
        );
        if let Some(why) = &c.replaced {
            let _ = writeln!(
                s,
                "**This is not the default park:** {why}. The export parks at a pose of a scan of joints L, U and B near it that keeps {} inside every row{held}. Teach it as the park on the controller, or set `[motion] park_r1 = [{}]` and `park_r2 = [{}]` (rad) in the facility file.\n",
                motion::PARK_MARGIN,
                rad(&c.park_r1),
                rad(&c.park_r2)
            );
        }
        if let Some(q) = &c.suggested {
            let _ = writeln!(
                s,
                "**The facility file's park violates a row for these setups** and is kept (the lab's park is not replaced). A park near it that keeps {} inside every row{held}: `[motion] park_r1 = [{}]`, `park_r2 = [{}]` (rad).\n",
                motion::PARK_MARGIN,
                rad(&q[0]),
                rad(&q[1])
            );
        }
    }
    if pieces.iter().any(|p| p.rail_moves()) {
        s.push_str(
            "Every piece starts and ends with both robots at rest at the park pose ([motion] park_r1, park_r2). \
             Between pieces only what changes is listed. Between pieces the rail moves only at park; the park \
             pose is checked by the verdict at every 1 cm of the rail's move. A piece whose rail follows a curve \
             also moves the rail during its run, coordinated with robot 1 (from and back to the piece's rail \
             position; checked by the run's verdict and rehearsal).\n\n",
        );
    } else {
        s.push_str(
            "Every piece starts and ends with both robots at rest at the park pose ([motion] park_r1, park_r2). \
             Between pieces only what changes is listed. The rail moves only at park; the park pose is checked \
             by the verdict at every 1 cm of the rail's move.\n\n",
        );
    }
    let mut prev: Option<&MappedPiece> = None;
    for (i, p) in pieces.iter().enumerate() {
        let _ = writeln!(s, "## {}. Piece {} ({})\n", i + 1, p.leg, folder_name(&p.dir));
        let mut n = 0;
        let mut step = |s: &mut String, text: String| {
            n += 1;
            let _ = writeln!(s, "{n}. {text}");
        };
        let f = &p.facility;
        let lamp_changed =
            prev.is_none_or(|q| q.facility.lamp.position != f.lamp.position || q.facility.lamp.axis != f.lamp.axis);
        let mount_changed = prev.is_none_or(|q| q.hemisphere != p.hemisphere || q.scale != p.scale);
        if prev.is_none() {
            step(
                &mut s,
                "Both robots at park; servo power on; the camera and lamp connected.".into(),
            );
        }
        if lamp_changed {
            let a = f.lamp_axis();
            step(
                &mut s,
                format!(
                    "Robots at park. Place the lamp stand: emitting face at ({:.3}, {:.3}, {:.3}) m, aimed along ({:.4}, {:.4}, {:.4}) (towards the lamp from the scene).",
                    f.lamp.position[0], f.lamp.position[1], f.lamp.position[2], a.x, a.y, a.z
                ),
            );
        }
        if mount_changed {
            step(
                &mut s,
                format!(
                    "Robots at park. Mount the {} mockup at scale {} on robot 2 with the plug on its {} pole (camera over the {} hemisphere).",
                    f.mockup.body,
                    scale_label(p.scale),
                    match p.hemisphere {
                        crate::roles::Hemisphere::North => "south",
                        crate::roles::Hemisphere::South => "north",
                    },
                    match p.hemisphere {
                        crate::roles::Hemisphere::North => "northern",
                        crate::roles::Hemisphere::South => "southern",
                    }
                ),
            );
        }
        if prev.is_none() {
            let c = motion::check_rail_move(f, p.scale, p.hemisphere, p.rail, p.rail, 0.01);
            step(
                &mut s,
                format!(
                    "Robots at park. Set the rail to {:.3} m{}.",
                    p.rail,
                    match &c.first_violation {
                        None => String::new(),
                        Some(v) => format!(
                            " (REFUSED: the park pose violates {} = {} there)",
                            v.row,
                            crate::constraints::value_text(v.value)
                        ),
                    }
                ),
            );
        }
        let from = prev.map(|q| q.rail).unwrap_or(p.rail);
        if from != p.rail {
            let c = motion::check_rail_move(f, p.scale, p.hemisphere, from, p.rail, 0.01);
            let verdict = match &c.first_violation {
                None => format!(
                    "park holds along the move (worst row {:.3})",
                    c.groups.iter().map(|g| g.value).fold(f64::NEG_INFINITY, f64::max)
                ),
                Some(v) => format!(
                    "REFUSED: at rail {:.3} m the park pose violates {} = {}",
                    v.t,
                    v.row,
                    crate::constraints::value_text(v.value)
                ),
            };
            step(
                &mut s,
                format!(
                    "Robots at park. Move the rail from {from:.3} m to {:.3} m (rest to rest, {:.1} s within [motion] rail limits); {verdict}.",
                    p.rail,
                    motion::rail_move_duration(&f.motion, p.rail - from)
                ),
            );
        }
        let stem = crate::dataset::file_stem(&p.leg);
        let rail_note = if p.rail_moves() {
            " The rail follows the leg's curve during the run (it leaves park at the piece's rail position and comes back to it)."
        } else {
            ""
        };
        // Only the files that exist: the export's list of this piece.
        let has = |e: &PieceExport, f: &str| e.files.iter().any(|x| x == f);
        match exports.get(i) {
            Some(e) if !e.runnable && !e.forced => step(
                &mut s,
                format!(
                    "Do not run: the piece is NOT runnable ({}); {}",
                    motion::worst(&e.violations)
                        .map(|v| v.short())
                        .unwrap_or_else(|| "see summary.json".into()),
                    if e.files.is_empty() {
                        "no run could be planned, so no file was written.".to_string()
                    } else {
                        format!("its files are in `{NOT_RUNNABLE_DIR}/` for inspection only.")
                    }
                ),
            ),
            Some(e) => {
                let goals = e
                    .run
                    .as_ref()
                    .map(|r| {
                        r.goals
                            .iter()
                            .map(|g| format!("{} ({} points)", g.goal.name(), g.points))
                            .collect::<Vec<_>>()
                            .join(", ")
                    })
                    .unwrap_or_default();
                let job = if has(e, &format!("{stem}.JBI")) {
                    format!(" Or run the INFORM job `{stem}.JBI`.")
                } else {
                    String::new()
                };
                let forced = if e.forced {
                    format!(
                        " FORCED by --export-violating: the run is NOT runnable ({}).",
                        motion::worst(&e.violations).map(|v| v.short()).unwrap_or_default()
                    )
                } else {
                    String::new()
                };
                step(
                    &mut s,
                    format!(
                        "Check `{stem}_rehearsal.md`, then send the goals of `{stem}.yaml` in order, each when the one before has finished: {goals}.{job}{rail_note}{forced}"
                    ),
                )
            }
            None => step(&mut s, format!("No export of piece {} was made.", p.leg)),
        }
        s.push('\n');
        prev = Some(p);
    }
    s
}

/// `1/N` for a length scale that is the inverse of a whole number, else the number.
fn scale_label(scale: f64) -> String {
    let inv = 1.0 / scale;
    if (inv - inv.round()).abs() < 1e-9 * inv {
        format!("1/{}", inv.round())
    } else {
        format!("{scale}")
    }
}

/// Errors of [`export_all`].
#[derive(Debug, thiserror::Error)]
pub enum ExportAllError {
    #[error(transparent)]
    Piece(#[from] RobotExportError),
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{}: {cause}", path.display())]
    Calibration {
        path: PathBuf,
        cause: crate::robot::pulses::CalibrationError,
    },
    #[error(transparent)]
    Job(#[from] crate::robot::inform::InformError),
    #[error("{}: [controller] differs from the first leg's: one export needs one calibration", .0.display())]
    Mismatch(PathBuf),
    #[error(transparent)]
    Plot(crate::plot::PlotError),
}
