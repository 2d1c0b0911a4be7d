//! The typed form of the ROS 2 message, field for field as in
//! `trajectory_msgs/msg/JointTrajectory` (`std_msgs/Header`, `builtin_interfaces/Time` and
//! `Duration`: `int32 sec`, `uint32 nanosec`), unknown fields refused: what the rehearsal reads
//! back and the schema test holds the files to.
//!
//! Contract ([`check`]): `nanosec < 1e9`; every point's `positions` and `velocities` have one
//! entry per joint name [rad, m; rad/s, m/s], `accelerations` one per joint on all points or
//! none, `effort` one per joint or none; every number finite; joint names unique;
//! `time_from_start` strictly increasing.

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
pub fn check(m: &JointTrajectory) -> Result<(), MessageError> {
    let n = m.joint_names.len();
    if n == 0 {
        return Err(MessageError::NoJointNames);
    }
    let mut names = m.joint_names.clone();
    names.sort();
    names.dedup();
    if names.len() != n {
        return Err(MessageError::JointNamesRepeat);
    }
    if m.header.stamp.nanosec >= 1_000_000_000 {
        return Err(MessageError::StampNanosec);
    }
    let with_acc = m.points.first().is_some_and(|p| !p.accelerations.is_empty());
    let mut prev: Option<i64> = None;
    for (i, p) in m.points.iter().enumerate() {
        if p.time_from_start.nanosec >= 1_000_000_000 {
            return Err(MessageError::TimeNanosec { point: i });
        }
        for (field, v, may_be_empty) in [
            ("positions", &p.positions, false),
            ("velocities", &p.velocities, false),
            ("accelerations", &p.accelerations, !with_acc),
            ("effort", &p.effort, true),
        ] {
            if !(v.len() == n || (may_be_empty && v.is_empty())) {
                return Err(MessageError::Entries {
                    point: i,
                    field,
                    entries: v.len(),
                    joints: n,
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(MessageError::NotFinite { point: i, field });
            }
        }
        let t = p.time_from_start.ns();
        if prev.is_some_and(|q| t <= q) {
            return Err(MessageError::NotIncreasing { point: i });
        }
        prev = Some(t);
    }
    Ok(())
}

/// The first breach of a JointTrajectory's contract ([`check`]), with the point's index.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MessageError {
    #[error("no joint names")]
    NoJointNames,
    #[error("joint names repeat")]
    JointNamesRepeat,
    #[error("header.stamp.nanosec >= 1e9")]
    StampNanosec,
    #[error("point {point}: time_from_start.nanosec >= 1e9")]
    TimeNanosec { point: usize },
    #[error("point {point}: {field} has {entries} entries for {joints} joints")]
    Entries {
        point: usize,
        field: &'static str,
        entries: usize,
        joints: usize,
    },
    #[error("point {point}: {field} has a value that is not finite")]
    NotFinite { point: usize, field: &'static str },
    #[error("point {point}: time_from_start does not increase")]
    NotIncreasing { point: usize },
}
