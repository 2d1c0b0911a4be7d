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
//!   `{secs, nsecs}`. Robot 1's message includes the rail as its own (prismatic) joint: it stays at
//!   the piece's rail position, velocity 0.
//! - `<stem>_joints.csv`: the same samples, one line each: `time_from_start`, `t_facility`, the
//!   positions under the URDF joint names, then the velocities as `<name>.velocity`.
//!
//! Time is facility time [s]: `time_from_start = t_facility - t_facility[0]` (the piece's first
//! sample; its absolute facility time is in the header comment / the `t_facility` column).

use crate::io::{fmt_f64, write_atomic, write_csv, IoError};
pub use crate::products::{read_piece, MappedPiece};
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

/// Joint names of robot `robot`'s message: robot 1 has the rail first.
pub fn message_joint_names(robot: Robot) -> Vec<&'static str> {
    let mut v = Vec::new();
    if robot == Robot::Camera {
        v.push(RAIL_JOINT);
    }
    v.extend(JOINT_NAMES[robot.index()]);
    v
}

/// `{secs, nsecs}` of a non-negative time (nanoseconds rounded; a carry moves into secs).
pub fn secs_nsecs(t: f64) -> (u64, u32) {
    let total = (t.max(0.0) * 1e9).round() as u128;
    ((total / 1_000_000_000) as u64, (total % 1_000_000_000) as u32)
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| fmt_f64(*x)).collect();
    format!("[{}]", s.join(", "))
}

fn point_values(p: &MappedPiece, robot: Robot, k: usize) -> (Vec<f64>, Vec<f64>) {
    let mut pos = Vec::with_capacity(7);
    let mut vel = Vec::with_capacity(7);
    if robot == Robot::Camera {
        pos.push(p.rail);
        vel.push(0.0);
    }
    pos.extend(p.q[robot.index()][k]);
    vel.extend(p.dq[robot.index()][k]);
    (pos, vel)
}

/// The `trajectory_msgs/JointTrajectory` YAML of `robot`.
pub fn joint_trajectory_yaml(p: &MappedPiece, robot: Robot) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# trajectory_msgs/JointTrajectory written by raffaello {}: leg {}, robot {} ({}), {} points.",
        env!("CARGO_PKG_VERSION"),
        p.leg,
        robot.number(),
        match robot {
            Robot::Camera => "camera, on the rail",
            Robot::Mockup => "mockup",
        },
        p.len()
    );
    let _ = writeln!(
        s,
        "# Facility time: time_from_start = t_facility - {} s. Positions rad (rail m), velocities rad/s (rail m/s).",
        fmt_f64(p.t_facility[0])
    );
    let _ = writeln!(s, "# Joint names as in raffaello_cell.urdf (`raffaello urdf`).");
    let _ = writeln!(
        s,
        "header:\n  seq: 0\n  stamp: {{secs: 0, nsecs: 0}}\n  frame_id: world"
    );
    let names: Vec<String> = message_joint_names(robot).iter().map(|n| n.to_string()).collect();
    let _ = writeln!(s, "joint_names: [{}]", names.join(", "));
    let _ = writeln!(s, "points:");
    for k in 0..p.len() {
        let (pos, vel) = point_values(p, robot, k);
        let (secs, nsecs) = secs_nsecs(p.time_from_start(k));
        let _ = writeln!(s, "  - positions: {}", list(&pos));
        let _ = writeln!(s, "    velocities: {}", list(&vel));
        let _ = writeln!(s, "    accelerations: []\n    effort: []");
        let _ = writeln!(s, "    time_from_start: {{secs: {secs}, nsecs: {nsecs}}}");
    }
    s
}

/// Header of `<stem>_joints.csv`.
pub fn joints_csv_header() -> Vec<String> {
    let names: Vec<String> = Robot::BOTH
        .iter()
        .flat_map(|&r| message_joint_names(r))
        .map(|n| n.to_string())
        .collect();
    let mut h = vec!["time_from_start".to_string(), "t_facility".to_string()];
    h.extend(names.iter().cloned());
    h.extend(names.iter().map(|n| format!("{n}.velocity")));
    h
}

/// Write the two YAML messages and the CSV of a piece into `out`; returns the file paths
/// relative to `out`'s parent-free names.
pub fn write_piece(p: &MappedPiece, out: &Path, stem: &str) -> Result<Vec<String>, RobotExportError> {
    crate::io::create_dir_all(out)?;
    let mut written = Vec::new();
    for robot in Robot::BOTH {
        let name = format!("{stem}_r{}.yaml", robot.number());
        write_atomic(&out.join(&name), joint_trajectory_yaml(p, robot).as_bytes())?;
        written.push(name);
    }
    let header = joints_csv_header();
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    let rows = (0..p.len()).map(|k| {
        let (p1, v1) = point_values(p, Robot::Camera, k);
        let (p2, v2) = point_values(p, Robot::Mockup, k);
        let mut r = vec![fmt_f64(p.time_from_start(k)), fmt_f64(p.t_facility[k])];
        r.extend(p1.iter().chain(&p2).chain(&v1).chain(&v2).map(|v| fmt_f64(*v)));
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
    }

    #[test]
    fn csv_header_uses_the_urdf_names() {
        let h = joints_csv_header();
        assert_eq!(h.len(), 2 + 2 * 13);
        assert_eq!(h[2], RAIL_JOINT);
        assert_eq!(h[3], "r1_joint_1_s");
        assert_eq!(h[14], "r2_joint_6_t");
        assert_eq!(h[15], "r1_rail.velocity");
    }
}

/// What [`export_all`] wrote for one piece.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PieceExport {
    pub leg: String,
    pub folder: String,
    pub samples: usize,
    pub duration_s: f64,
    /// Files relative to the output folder.
    pub files: Vec<String>,
    /// The coordinated INFORM job, when written.
    pub job: Option<crate::robot::inform::JobReport>,
}

/// What [`export_all`] wrote (also `summary.json` in the output folder).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotExportSummary {
    pub pieces: Vec<PieceExport>,
    /// Why the INFORM jobs were not written (placeholder calibration without permission), if so.
    pub jobs_skipped: Option<String>,
    /// The placeholder reason when jobs were written with placeholder pulses.
    pub placeholder_pulses: Option<String>,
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

/// Export every piece of `map_dir/legs/*` (sorted) to `out`: ROS trajectories, the joint CSV and,
/// per `policy`, the coordinated INFORM job (`<stem>.JBI`) with frame triggers every `every`
/// samples.
pub fn export_all(
    map_dir: &Path,
    out: &Path,
    every: usize,
    policy: JobPolicy,
) -> Result<RobotExportSummary, ExportAllError> {
    let legs_dir = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs_dir).map_err(|e| RobotExportError::Read {
        path: legs_dir.clone(),
        source: e,
    })?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("trajectory.csv").is_file())
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(RobotExportError::Bad {
            path: legs_dir,
            line: 0,
            message: "no legs found (expected legs/<ID>/trajectory.csv)".into(),
        }
        .into());
    }
    let pieces: Vec<MappedPiece> = dirs
        .iter()
        .map(|d| read_piece(d).map_err(RobotExportError::from))
        .collect::<Result<_, _>>()?;
    // The calibration: one per export (from the first piece's facility; all must agree).
    let table = pieces[0].facility.controller.clone();
    for p in &pieces[1..] {
        if p.facility.controller != table {
            return Err(ExportAllError::Mismatch(p.dir.join("facility.toml")));
        }
    }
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
        pieces: vec![],
        jobs_skipped: cal.as_ref().err().cloned(),
        placeholder_pulses: cal.as_ref().ok().and_then(|(_, w)| w.clone()),
    };
    for p in &pieces {
        let stem = crate::dataset::file_stem(&p.leg);
        let mut files = write_piece(p, out, &stem)?;
        let job = match &cal {
            Ok((c, why)) => {
                let (text, rep) = crate::robot::inform::coordinated_job(p, c, every, why.as_deref())?;
                let name = format!("{stem}.JBI");
                write_atomic(&out.join(&name), text.as_bytes())?;
                files.push(name);
                Some(rep)
            }
            Err(_) => None,
        };
        summary.pieces.push(PieceExport {
            leg: p.leg.clone(),
            folder: p
                .dir
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            samples: p.len(),
            duration_s: p.time_from_start(p.len() - 1),
            files,
            job,
        });
    }
    crate::io::write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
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
}
