//! What the lab's robots and their software take: the two Yaskawa GP12 arms (robot 1 with the
//! navigation camera on the linear rail, robot 2 with the mockup) as files.
//!
//! - [`urdf`] — the whole cell as one URDF (both chains, the rail, lamp, cage, camera and mockup
//!   mount; metres and radians, facility frame F as `world`)
//! - [`ros`] — a mapped piece's timed joint trajectories as ROS `trajectory_msgs/JointTrajectory`
//!   YAML and a joint CSV (facility time [s], positions [rad, m], velocities [rad/s, m/s])
//! - [`inform`] — the Yaskawa INFORM job writer: the one header, pulse-overflow check and comment
//!   sanitiser, used by the coordinated job of a piece and by the dataset's stop-and-dwell jobs
//! - [`inform_model`] — the controller's zone model of the coordinated job's camera pulses: when
//!   each PULSE fires, where both robots are then, the camera-to-mockup relative pose error of
//!   its frame against the label [mm, deg], and the placement that meets the facility tolerance
//! - [`pulses`] — the `[controller]` calibration: encoder pulses per degree and zero pulses per
//!   axis, `pulses = round(deg(q) k + z)`, and the rail's pulses per millimetre
//!
//! Math beyond those linear pulse conversions is in [`inform_model`] (stated there); the poses come from [`crate::facility`] and
//! the arm description [`crate::kinematics::GP12`].

pub mod inform;
pub mod inform_model;
pub mod motion;
pub mod pulses;
pub mod rehearse;
pub mod ros;
pub mod urdf;
