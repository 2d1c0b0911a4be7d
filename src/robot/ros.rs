//! Timed joint trajectories of a mapped piece in the forms robot software takes.
//!
//! Input: a mapped piece's folder `MAPDIR/legs/ID/` with `trajectory.csv` (columns `t_facility`,
//! `q{r}_{j}` [rad], `dq{r}_{j}` [rad per facility second], written by the mapping stage),
//! `facility.toml` (resolved: `rail.position` is the piece's rail position) and `solution.json`.
//!
//! Output per piece (`<stem>` = the leg id as a file name):
//! - `<stem>_r1.yaml`, `<stem>_r2.yaml`: ROS `trajectory_msgs/JointTrajectory` messages (YAML, as
//!   `rostopic pub -f` / a FollowJointTrajectory goal's `trajectory` takes them), joint names from
//!   [`crate::robot::urdf`] (`r1_rail`, `r1_joint_1_s` … `r1_joint_6_t`; `r2_joint_1_s` …), one point per
//!   sample with `positions` [rad, m], `velocities` [rad/s, m/s] and `time_from_start` as
//!   `{secs, nsecs}`. Robot 1's message includes the rail as its own (prismatic) joint: a
//!   coordinated axis of the planned run ([`crate::robot::motion`]). It stays at the piece's
//!   rail position, velocity 0, unless the piece's rail follows a curve
//!   ([`MappedPiece::rail_moves`](crate::products::MappedPiece::rail_moves)); then its positions, velocities and accelerations are the
//!   curve's in the mapped span and the blends' around it (at park it is at the piece's rail
//!   position either way).
//! - `<stem>_joints.csv`: the same samples, one line each: `time_from_start`, `t_facility`, the
//!   positions under the URDF joint names, then the velocities as `<name>.velocity`.
//!
//! Time is facility time [s]: `time_from_start = t_facility - t_facility[0]` (the piece's first
//! sample; its absolute facility time is in the header comment / the `t_facility` column).

use crate::io::{fmt_f64, write_atomic, write_csv, IoError};
pub use crate::products::{read_piece, MappedPiece};
use crate::robot::motion::{self, PartKind, Run};
use crate::robot::urdf::{JOINT_NAMES, RAIL_JOINT};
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

/// The JointTrajectory YAML of the axes `axes` of `run` (`rostopic pub -f` / `ros2 topic pub` /
/// a FollowJointTrajectory goal's `trajectory`): every point with positions, velocities and
/// accelerations of those axes, `effort: []`. `comments` head the file.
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
    let jn: Vec<&str> = axes.iter().map(|&i| names[i]).collect();
    let _ = writeln!(s, "joint_names: [{}]", jn.join(", "));
    let _ = writeln!(s, "points:");
    for p in &run.points {
        let _ = writeln!(s, "  - positions: {}", list(axes.iter().map(|&i| p.pos[i])));
        let _ = writeln!(s, "    velocities: {}", list(axes.iter().map(|&i| p.vel[i])));
        let _ = writeln!(s, "    accelerations: {}", list(axes.iter().map(|&i| p.acc[i])));
        let _ = writeln!(s, "    effort: []");
        match flavour {
            RosFlavour::Ros2 => {
                let (sec, nanosec) = sec_nanosec(p.t_ns).ok_or_else(|| RobotExportError::Bad {
                    path: PathBuf::from(&run.leg),
                    line: 0,
                    message: format!("time_from_start {} ns does not fit int32 seconds", p.t_ns),
                })?;
                let _ = writeln!(s, "    time_from_start:\n      sec: {sec}\n      nanosec: {nanosec}");
            }
            RosFlavour::Ros1 => {
                let (secs, nsecs) = secs_nsecs(motion::secs(p.t_ns));
                let _ = writeln!(s, "    time_from_start: {{secs: {secs}, nsecs: {nsecs}}}");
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

/// Header of `<stem>_joints.csv`: time, facility time, part, sample, then positions,
/// velocities and accelerations under the URDF joint names.
pub fn joints_csv_header() -> Vec<String> {
    let names = motion::axis_names();
    let mut h = vec![
        "time_from_start".to_string(),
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
fn run_comments(p: &MappedPiece, run: &Run, what: &str, flavour: RosFlavour, runnable: Option<&str>) -> Vec<String> {
    let m = run.part(PartKind::Mapped);
    let mut c = vec![
        format!(
            "{} written by raffaello {}: leg {}, {what}, {} points, {:.3} s.",
            match flavour {
                RosFlavour::Ros2 => "trajectory_msgs/msg/JointTrajectory (ROS 2)",
                RosFlavour::Ros1 => "trajectory_msgs/JointTrajectory (ROS 1)",
            },
            env!("CARGO_PKG_VERSION"),
            p.leg,
            run.points.len(),
            run.duration_s()
        ),
        "Starts and ends at rest at the park pose ([motion] park_r1, park_r2; rail at the piece's position).".into(),
    ];
    for part in &run.parts {
        c.push(format!(
            "{:>8}: {:.3} s .. {:.3} s",
            part.kind.name(),
            motion::secs(part.t0_ns),
            motion::secs(part.t1_ns)
        ));
    }
    c.push(format!(
        "Mapped sample k at time_from_start = {:.9} + (t_facility_k - {}) s; frames only in the mapped span.",
        motion::secs(m.t0_ns),
        fmt_f64(p.t_facility[0])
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
    if let Some(why) = runnable {
        c.push(format!("NOT RUNNABLE: {why}"));
    }
    c
}

/// Write the coordinated message (`<stem>.yaml`, or `<stem>.NOT_RUNNABLE.yaml` when `refused`
/// names why), the two per-robot messages (`<stem>_r1.yaml`, `<stem>_r2.yaml`, the same points)
/// and the CSV of the run into `out`; returns the file names.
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
    let name = match refused {
        None => format!("{stem}.yaml"),
        Some(_) => format!("{stem}.NOT_RUNNABLE.yaml"),
    };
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
    let rows = run.points.iter().map(|pt| {
        let t = motion::secs(pt.t_ns);
        let tf = match pt.sample {
            Some(k) => p.t_facility[k],
            None => p.t_facility[0] + motion::secs(pt.t_ns - t_map0),
        };
        let mut r = vec![
            fmt_f64(t),
            fmt_f64(tf),
            pt.part.name().to_string(),
            pt.sample.map(|k| k.to_string()).unwrap_or_default(),
        ];
        r.extend(pt.pos.iter().chain(&pt.vel).chain(&pt.acc).map(|v| fmt_f64(*v)));
        r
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
        assert_eq!(h.len(), 4 + 3 * 13);
        assert_eq!(h[4], RAIL_JOINT);
        assert_eq!(h[5], "r1_joint_1_s");
        assert_eq!(h[16], "r2_joint_6_t");
        assert_eq!(h[17], "r1_rail.velocity");
        assert_eq!(h[30], "r1_rail.acceleration");
    }
}

/// The verdict of the motion a run adds and its rehearsal, per piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// Parts of the run: name, start and end [s from the run's start], exported points.
    pub parts: Vec<RunPart>,
    pub duration_s: f64,
    /// Camera triggers (frames) in the mapped span.
    pub triggers: usize,
    /// The verdict of approach, lead-in, lead-out and return at `[motion] check_step_s`.
    pub checks: Vec<motion::SpanCheck>,
    /// Largest |exported time - mapped time| of a mapped sample [s] (nanosecond rounding).
    pub time_rounding_s: f64,
}

/// One part of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunPart {
    pub part: PartKind,
    pub t0: f64,
    pub t1: f64,
    pub points: usize,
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
    /// Files relative to the output folder.
    pub files: Vec<String>,
    /// Whether `<stem>.yaml` (and the JBI) were written as runnable: the motion checks and the
    /// rehearsal passed (or `--export-violating` forced it).
    pub runnable: bool,
    /// Why it is not runnable (empty: it is).
    pub refused: Vec<String>,
    /// Written as runnable although refused (`--export-violating`).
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
        let around = |k: motion::PartKind| k != motion::PartKind::Mapped;
        self.run
            .as_ref()
            .is_some_and(|r| r.checks.iter().any(|c| around(c.part) && !c.passed()))
            || self
                .rehearsal
                .as_ref()
                .is_some_and(|r| r.parts.iter().any(|p| around(p.part) && p.first_violation.is_some()))
    }
}

/// What [`export_all`] wrote (also `summary.json` in the output folder).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotExportSummary {
    pub flavour: RosFlavour,
    pub pieces: Vec<PieceExport>,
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
    export_all_with(
        map_dir,
        out,
        &RobotOptions {
            every,
            policy,
            flavour: RosFlavour::Ros2,
            export_violating: false,
            pieces: pieces.map(<[String]>::to_vec),
        },
    )
}

fn folder_name(d: &Path) -> String {
    d.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Export every piece of `map_dir/legs/*` (sorted) to `out`: per piece the planned run
/// (approach, lead-in, mapped span, lead-out, return; [`crate::robot::motion`]), its verdict,
/// the controller rehearsal of the written message ([`crate::robot::rehearse`]), the
/// coordinated JointTrajectory (`<stem>.yaml`, or `<stem>.NOT_RUNNABLE.yaml`), the per-robot
/// messages, the joint CSV, `<stem>_run.json`, `<stem>_rehearsal.{json,md,png}` and, per
/// `policy`, the coordinated INFORM job (`<stem>.JBI`, runnable pieces only); then
/// `setup_steps.md` and `summary.json`.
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
    crate::io::create_dir_all(out)?;
    let mut summary = RobotExportSummary {
        flavour: o.flavour,
        pieces: vec![],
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
    let steps = setup_steps(&pieces, &summary.pieces, summary.park.as_ref());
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
        forced: false,
        run: None,
        rehearsal: None,
        job: None,
    };
    let run = match motion::plan_run(p, o.every) {
        Ok(r) => r,
        Err(e) => {
            ex.refused.push(e.to_string());
            return Ok(ex);
        }
    };
    let ev = crate::constraints::Evaluator::new(&p.facility, p.scale, p.hemisphere);
    let step = p.facility.motion.check_step_s;
    let checks: Vec<motion::SpanCheck> = run
        .parts
        .iter()
        .filter(|pt| pt.polys.is_some())
        .map(|pt| motion::check_part(&ev, pt, step))
        .collect();
    for c in &checks {
        if let Some(v) = &c.first_violation {
            ex.refused.push(format!(
                "{}: row {} = {} at t = {:.3} s (verdict every {step} s)",
                c.part.name(),
                v.row,
                crate::constraints::value_text(v.value),
                v.t
            ));
        }
    }
    ex.run = Some(RunReport {
        parts: run
            .parts
            .iter()
            .map(|pt| RunPart {
                part: pt.kind,
                t0: motion::secs(pt.t0_ns),
                t1: motion::secs(pt.t1_ns),
                points: run.points.iter().filter(|x| x.part == pt.kind).count(),
            })
            .collect(),
        duration_s: run.duration_s(),
        triggers: run.triggers.len(),
        checks,
        time_rounding_s: run.time_rounding_s,
    });
    // The rehearsal replays the coordinated message as written (parsed back from its text).
    let all: Vec<usize> = (0..motion::AXES).collect();
    let text = run_yaml(&run, &all, RosFlavour::Ros2, &[])?;
    let parsed: msg::JointTrajectory = serde_yaml::from_str(&text).map_err(|e| RobotExportError::Bad {
        path: out.join(format!("{stem}.yaml")),
        line: e.location().map(|l| l.line()).unwrap_or(0),
        message: format!("the written message does not parse: {e}"),
    })?;
    let rows = crate::products::TrajectoryRow::read_all(&p.dir.join("trajectory.csv"))
        .map_err(|e| RobotExportError::from(crate::products::PieceError::Product(e)))?;
    match crate::robot::rehearse::rehearse(p, &rows, &run, &parsed) {
        Ok((r, trace)) => {
            ex.refused
                .extend(r.violations.iter().map(|v| format!("rehearsal: {v}")));
            let name = format!("{stem}_rehearsal.json");
            crate::io::write_json(&out.join(&name), &r)?;
            ex.files.push(name);
            let name = format!("{stem}_rehearsal.md");
            write_atomic(&out.join(&name), crate::robot::rehearse::markdown(&r).as_bytes())?;
            ex.files.push(name);
            let name = format!("{stem}_rehearsal.png");
            crate::robot::rehearse::figure(&out.join(&name), &r, &trace, &run).map_err(ExportAllError::Plot)?;
            ex.files.push(name);
            ex.rehearsal = Some(r);
        }
        Err(e) => ex.refused.push(format!("rehearsal: {e}")),
    }
    ex.forced = !ex.refused.is_empty() && o.export_violating;
    ex.runnable = ex.refused.is_empty() || ex.forced;
    let why = ex.refused.join("; ");
    let refused = (!ex.runnable).then_some(why.as_str());
    let mut files = write_run(p, &run, out, stem, o.flavour, refused)?;
    files.append(&mut ex.files);
    ex.files = files;
    // The coordinated INFORM job (runnable pieces): written unless its pulses miss the frame
    // tolerance (then only its report, which says why).
    if let (Ok((c, placeholder)), true) = (cal, ex.runnable) {
        let (text, rep) = crate::robot::inform::coordinated_job(p, c, o.every, placeholder.as_deref())?;
        if let Some(text) = text {
            let name = format!("{stem}.JBI");
            write_atomic(&out.join(&name), text.as_bytes())?;
            ex.files.push(name);
        }
        ex.job = Some(rep);
    }
    let name = format!("{stem}_run.json");
    crate::io::write_json(
        &out.join(&name),
        &serde_json::json!({
            "leg": p.leg,
            "run": ex.run,
            "job": ex.job,
            "triggers": run.triggers.iter().map(|t| {
                let mut v = serde_json::json!({
                    "frame": t.frame, "sample": t.sample, "time_from_start": motion::secs(t.t_ns),
                    "t_facility": p.t_facility[t.sample],
                });
                // The frame's exposure factor only when the lamp distance follows a curve.
                if let Some(e) = t.exposure {
                    v["exposure"] = e.into();
                }
                v
            }).collect::<Vec<_>>(),
        }),
    )?;
    ex.files.push(name);
    Ok(ex)
}

/// The manual steps before and between the pieces, in order (`setup_steps.md`): lamp stand,
/// mockup mount (hemisphere, scale), the rail move at park (checked by the verdict along the
/// travel), then the run.
pub fn setup_steps(pieces: &[MappedPiece], exports: &[PieceExport], park: Option<&motion::ParkChoice>) -> String {
    let mut s = String::from("# Setup steps, in order\n\n");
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
        match exports.get(i) {
            Some(e) if !e.runnable => step(
                &mut s,
                format!(
                    "Do not run: the piece is NOT runnable ({}); `{stem}.NOT_RUNNABLE.yaml` is for inspection only.",
                    e.refused.first().map(String::as_str).unwrap_or("see summary.json")
                ),
            ),
            _ => step(
                &mut s,
                format!(
                    "Run `{stem}.yaml` (or `{stem}.JBI`): approach, lead-in, mapped span with the frames, lead-out, return to park.{} Check `{stem}_rehearsal.md` first.",
                    if p.rail_moves() {
                        " The rail follows the leg's curve during the run (it leaves park at the piece's rail position and comes back to it)."
                    } else {
                        ""
                    }
                ),
            ),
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
