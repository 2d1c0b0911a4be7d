//! Frames taken where their labels say: the camera-to-mockup relative pose of a commanded (or
//! replayed) state of both robots and the rail, against a frame's label.
//!
//! Frames: facility F; the camera C (robot 1's flange through the camera mount, robot 1's base
//! where the commanded rail puts it, [`crate::robot::motion::payload_on_rail`]) and the mockup's
//! frame T (robot 2's flange through the plug). The relative pose is the mockup in the camera
//! frame, `P_CT = P_FC^-1 P_FT`: what a frame's label holds (SPEED+: the target origin in the
//! camera frame [m, facility scale] and the relative attitude) and a navigation algorithm learns,
//! independent of where the pair sits in the cell. A label is the same quantity at the mapped
//! joints of the frame's sample (FK of the mapped joints, what the dataset writes).
//!
//! Error of a state against a label: the distance between the two target origins in C [m] and
//! the angle of the rotation between the two attitudes [rad] (`angle_between`). The tolerance a
//! frame must keep is `[motion] frame_tolerance_m`, `frame_tolerance_deg` (defaults 1 mm and
//! 0.1 deg, [`crate::facility::motion::FRAME_TOLERANCE_M`]): the rehearsal judges every trigger
//! of the ROS-side path with it, and the INFORM pulses are judged by the same function
//! ([`crate::robot::inform`]).
//!
//! Also here: [`PoseError`], the worst camera and mockup deviation (each in F) of a set of
//! states from reference poses, as the knot reduction and the rehearsal report it.

use crate::constraints::Evaluator;
use crate::kinematics::Joints;
use crate::products::MappedPiece;
use crate::robot::verdict::payload_on_rail;
use crate::rotation::{angle_between, Pose};

/// The camera-to-mockup relative pose of both robots' joints `q` [rad] with robot 1's rail at
/// `rail` [m]: the mockup's frame T in the camera frame C, `P_FC^-1 P_FT` (the origin
/// `C_CF (p_T - p_C)` and the attitude `C_CT`: what a frame's label holds, facility scale). The
/// one relative pose of the program: the ROS-side triggers and the INFORM pulses are judged by it.
pub fn relative_pose(ev: &Evaluator, rail: f64, q: &[Joints; 2]) -> Pose {
    let (camera, target) = payload_on_rail(ev, rail, q);
    camera.inverse().compose(&target)
}

/// The label of mapped sample `k` of a piece: [`relative_pose`] at the mapped joints and the
/// rail where the piece has it at that sample ([`MappedPiece::rail_state`]).
pub fn label_of(ev: &Evaluator, p: &MappedPiece, k: usize) -> Pose {
    relative_pose(ev, p.rail_state(k)[0], &[p.q[0][k], p.q[1][k]])
}

/// Error of a relative pose against a label: position [m] and attitude [rad].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct FrameError {
    pub position_m: f64,
    pub angle_rad: f64,
}

impl FrameError {
    /// Whether it is within `[tol_m, tol_deg]` [m, deg].
    pub fn within(&self, tol_m: f64, tol_deg: f64) -> bool {
        self.position_m <= tol_m && self.angle_rad.to_degrees() <= tol_deg
    }

    /// The larger of two errors, component by component.
    pub fn max(self, o: FrameError) -> FrameError {
        FrameError {
            position_m: self.position_m.max(o.position_m),
            angle_rad: self.angle_rad.max(o.angle_rad),
        }
    }
}

/// The difference of two relative poses (or any two poses): position distance [m], angle [rad].
pub fn pose_error(a: &Pose, b: &Pose) -> FrameError {
    FrameError {
        position_m: (a.p - b.p).norm(),
        angle_rad: angle_between(&a.r, &b.r),
    }
}

/// The camera-to-mockup relative pose error of both robots' joints `q` [rad] with the rail at
/// `rail` [m] against `label` (a [`relative_pose`], e.g. [`label_of`] a mapped sample): the
/// function a trigger path (ROS-side or INFORM pulse) is judged by.
pub fn relative_pose_error(ev: &Evaluator, rail: f64, q: &[Joints; 2], label: &Pose) -> FrameError {
    pose_error(&relative_pose(ev, rail, q), label)
}

/// Worst difference of camera and mockup poses (each in F) from references: distances [m] and
/// angles [rad].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Default)]
pub struct PoseError {
    pub camera_m: f64,
    pub camera_rad: f64,
    pub mockup_m: f64,
    pub mockup_rad: f64,
}

impl PoseError {
    /// Take the camera's and the mockup's (distance, angle) of one state.
    pub fn take(&mut self, c: (f64, f64), m: (f64, f64)) {
        self.camera_m = self.camera_m.max(c.0);
        self.camera_rad = self.camera_rad.max(c.1);
        self.mockup_m = self.mockup_m.max(m.0);
        self.mockup_rad = self.mockup_rad.max(m.1);
    }

    /// The camera's and the mockup's deviation of poses `(c, t)` from `(rc, rt)`.
    pub fn of(c: &Pose, t: &Pose, rc: &Pose, rt: &Pose) -> PoseError {
        let mut e = PoseError::default();
        let (a, b) = (pose_error(c, rc), pose_error(t, rt));
        e.take((a.position_m, a.angle_rad), (b.position_m, b.angle_rad));
        e
    }

    /// Component-wise maximum.
    pub fn max(self, o: PoseError) -> PoseError {
        PoseError {
            camera_m: self.camera_m.max(o.camera_m),
            camera_rad: self.camera_rad.max(o.camera_rad),
            mockup_m: self.mockup_m.max(o.mockup_m),
            mockup_rad: self.mockup_rad.max(o.mockup_rad),
        }
    }

    /// Whether every distance is within `tol_m` [m] and every angle within `tol_deg` [deg].
    pub fn within(&self, tol_m: f64, tol_deg: f64) -> bool {
        self.camera_m <= tol_m
            && self.mockup_m <= tol_m
            && self.camera_rad.to_degrees() <= tol_deg
            && self.mockup_rad.to_degrees() <= tol_deg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::facility::Facility;
    use crate::roles::Hemisphere;

    #[test]
    fn the_relative_pose_ignores_a_common_motion_and_sees_a_relative_one() {
        let f = Facility::default();
        let ev = Evaluator::new(&f, 0.0005, Hemisphere::North);
        let q = [[0.1, -0.3, 0.2, 0.5, -1.0, 0.4], [-0.2, 0.1, -0.4, 1.0, 0.8, -0.3]];
        let label = relative_pose(&ev, f.rail.position, &q);
        let e = relative_pose_error(&ev, f.rail.position, &q, &label);
        assert!(e.position_m < 1e-15 && e.angle_rad < 1e-7, "{e:?}");
        // Robot 2's wrist turned by 0.01 rad: the mockup turns in F, the relative attitude by
        // the same angle (the plug's axis is not the camera's line of sight).
        let mut q2 = q;
        q2[1][5] += 0.01;
        let e = relative_pose_error(&ev, f.rail.position, &q2, &label);
        assert!((e.angle_rad - 0.01).abs() < 1e-9, "{e:?}");
        // The rail moved by 1 mm: the camera moves by 1 mm in F, so by 1 mm in T too.
        let e = relative_pose_error(&ev, f.rail.position + 1e-3, &q, &label);
        assert!((e.position_m - 1e-3).abs() < 1e-12 && e.angle_rad < 1e-7, "{e:?}");
        assert!(e.within(1e-3 + 1e-12, 0.1) && !e.within(0.9e-3, 0.1));
    }
}
