//! Rotation utilities shared by every module (f64), on top of nalgebra.
//!
//! `C_AB` maps B-coordinates to A-coordinates; angles in rad; quaternions Hamilton,
//! scalar-first. Rodrigues `R(k, b) = I + sin b [k]x + (1 - cos b) [k]x^2` is nalgebra's
//! `Rotation3::from_axis_angle`; the logarithm (rotation vector `psi * axis`, `psi` in
//! `[0, pi]`) and the geodesic angle go through `UnitQuaternion` (`scaled_axis`, `angle_to`),
//! whose angle is `2 atan2(|q_v|, |q_w|)`: the thesis' eq. 3 angle in a form that stays
//! accurate for small angles. Not used on purpose: `Rotation3::angle`/`scaled_axis` and
//! `rotation_between` take the angle from `acos`, which loses about 1e-8 rad near 0.

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

/// Skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Rodrigues rotation about unit axis `k` by angle `b` (rad).
pub fn rodrigues(k: &Vector3<f64>, b: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Unit::new_unchecked(*k), b).into_inner()
}

/// How [`align`] built its rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum AlignCase {
    /// Full Rodrigues formula.
    Rodrigues,
    /// Second-order Taylor form `I + [u]x + 0.5 [u]x^2`, `u = a x b` (angle below threshold).
    SmallAngle,
    /// `a` and `b` (nearly) anti-parallel: rotation by pi about a fixed perpendicular axis.
    AntiParallel,
}

/// Angle (rad) below which [`align`] uses the small-angle Taylor form.
pub const ALIGN_SMALL_ANGLE: f64 = 1e-6;
/// Distance from pi (rad) within which [`align`] treats the vectors as anti-parallel.
pub const ALIGN_ANTIPARALLEL: f64 = crate::tolerance::ANGLE_RAD;

/// Smallest rotation `A` with `A a = b` for unit vectors `a`, `b`: nalgebra's axis-angle
/// rotation about `a x b` by `atan2(|a x b|, a . b)` (not `rotation_between`, whose `acos`
/// angle is inaccurate near 0 and which has no answer for anti-parallel vectors).
pub fn align(a: &Vector3<f64>, b: &Vector3<f64>) -> (Matrix3<f64>, AlignCase) {
    let u = a.cross(b);
    let s = u.norm();
    let c = a.dot(b);
    let angle = s.atan2(c);
    if angle < ALIGN_SMALL_ANGLE {
        let ux = skew(&u);
        (Matrix3::identity() + ux + 0.5 * ux * ux, AlignCase::SmallAngle)
    } else if std::f64::consts::PI - angle < ALIGN_ANTIPARALLEL {
        // Fixed perpendicular axis: the cross product with the coordinate axis least aligned
        // with `a`.
        let e = if a.x.abs() <= a.y.abs() && a.x.abs() <= a.z.abs() {
            Vector3::x()
        } else if a.y.abs() <= a.z.abs() {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let k = a.cross(&e).normalize();
        (rodrigues(&k, std::f64::consts::PI), AlignCase::AntiParallel)
    } else {
        (rodrigues(&(u / s), angle), AlignCase::Rodrigues)
    }
}

/// Rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    matrix_quat(r).scaled_axis()
}

/// Unit quaternion of a rotation matrix (nalgebra's robust conversion).
fn matrix_quat(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m))
}

/// Rotation matrix of a unit quaternion (Hamilton, scalar-first).
pub fn quat_to_matrix(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    q.to_rotation_matrix().into_inner()
}

/// Unit quaternion of a rotation matrix, with non-negative scalar part (deterministic sign).
pub fn matrix_to_quat(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let q = matrix_quat(m);
    if q.w < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    }
}

/// Quaternion as `[w, x, y, z]`.
pub fn quat_wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// Angle (rad) of the rotation `a^T b` (geodesic distance between two attitudes).
pub fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    matrix_quat(a).angle_to(&matrix_quat(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn align_maps_a_to_b_in_every_case() {
        let cases = [
            (Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0)),
            (Vector3::new(1.0, 0.0, 0.0), Vector3::new(1.0, 1e-8, 0.0).normalize()),
            (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, -1.0)),
            (Vector3::new(0.3, -0.2, 0.9).normalize(), Vector3::x()),
        ];
        for (a, b) in cases {
            let (m, _) = align(&a, &b);
            assert!((m * a - b).norm() < 1e-12, "{a:?} -> {b:?}");
            // orthonormal to second order at least
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-12);
        }
        assert_eq!(align(&Vector3::z(), &-Vector3::z()).1, AlignCase::AntiParallel);
    }

    /// The hand-written formulas this module used before it called nalgebra (references).
    mod reference {
        use super::*;
        pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
            Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
        }
        pub fn rodrigues(k: &Vector3<f64>, b: f64) -> Matrix3<f64> {
            let kx = skew(k);
            Matrix3::identity() + kx * b.sin() + kx * kx * (1.0 - b.cos())
        }
        pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
            let w = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
            let s = w.norm();
            let c = 0.5 * (r.trace() - 1.0);
            let psi = s.atan2(c);
            if s < 1e-12 {
                if c > 0.0 {
                    return w;
                }
                let b = (r + Matrix3::identity()) * 0.5;
                let mut best = 0;
                for i in 1..3 {
                    if b[(i, i)] > b[(best, best)] {
                        best = i;
                    }
                }
                let col = b.column(best).into_owned();
                return col / col.norm() * psi;
            }
            w * (psi / s)
        }
        pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
            rodrigues(&Vector3::z(), yaw) * rodrigues(&Vector3::y(), pitch) * rodrigues(&Vector3::x(), roll)
        }
    }

    fn unit_axis(a: f64, z: f64) -> Vector3<f64> {
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(r * a.cos(), r * a.sin(), z)
    }

    proptest::proptest! {
        /// nalgebra's calls agree with the hand-written formulas to 1e-12 (angles up to
        /// pi - 1e-6, where the axis of the logarithm is defined; from 1e-300 rad), the
        /// logarithm to the reference formula's own rounding near pi.
        #[test]
        fn nalgebra_matches_the_formulas(
            az in -3.2f64..3.2, z in -1.0f64..1.0, e in -300i32..0, b in 0.0f64..(std::f64::consts::PI - 1e-6),
            v in proptest::array::uniform3(-10.0f64..10.0), r in proptest::array::uniform3(-7.0f64..7.0),
            az2 in -3.2f64..3.2, z2 in -1.0f64..1.0,
        ) {
            let k = unit_axis(az, z);
            let tiny = 10f64.powi(e);
            let vv = Vector3::from(v);
            proptest::prop_assert!((skew(&vv) - reference::skew(&vv)).norm() <= 1e-12 * (1.0 + vv.norm()));
            for ang in [b, tiny, -b] {
                let m = rodrigues(&k, ang);
                proptest::prop_assert!((m - reference::rodrigues(&k, ang)).norm() <= 1e-12, "rodrigues {ang}");
                let (w, w_ref) = (log(&m), reference::log(&m));
                // The reference divides the skew part by sin(angle): near pi its rounding grows as
                // eps / sin (1e-12 at pi - 1e-4, 1e-9 at pi - 1e-6); nalgebra's quaternion path
                // does not (it is held to 1e-12 against the exact `k angle` below).
                let tol_ref = 1e-12 + 1e-15 / ang.sin().abs().max(f64::MIN_POSITIVE);
                proptest::prop_assert!((w - w_ref).norm() <= tol_ref, "log {ang}: {w:?} vs {w_ref:?}");
                proptest::prop_assert!((w - k * ang).norm() <= 1e-12, "log inverts {ang}");
            }
            proptest::prop_assert!((rpy(r[0], r[1], r[2]) - reference::rpy(r[0], r[1], r[2])).norm() <= 1e-12);
            let (m1, m2) = (rodrigues(&k, b), rodrigues(&unit_axis(az2, z2), 0.5 * b + tiny));
            let d = reference::log(&(m1.transpose() * m2)).norm();
            proptest::prop_assert!((angle_between(&m1, &m2) - d).abs() <= 1e-12);
            let (ma, _) = align(&k, &unit_axis(az2, z2));
            proptest::prop_assert!((ma * k - unit_axis(az2, z2)).norm() <= 1e-12);
        }
    }

    #[test]
    fn log_inverts_rodrigues() {
        let k = Vector3::new(0.2, -0.5, 0.8).normalize();
        for &b in &[1e-9, 1e-4, 0.3, 2.0, 3.1, std::f64::consts::PI - 1e-7] {
            let w = log(&rodrigues(&k, b));
            assert!(
                (w - k * b).norm() < crate::tolerance::ANGLE_RAD * (1.0 + b),
                "angle {b}: {w:?}"
            );
        }
    }
}

/// A rigid transform `x_A = r x_B + p` (rotation `C_AB` and origin of B in A).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    pub fn identity() -> Self {
        Self {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }
    pub fn new(r: Matrix3<f64>, p: Vector3<f64>) -> Self {
        Self { r, p }
    }
    /// `self * other` (apply `other` first).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            r: self.r * other.r,
            p: self.r * other.p + self.p,
        }
    }
    pub fn inverse(&self) -> Pose {
        let rt = self.r.transpose();
        Pose {
            r: rt,
            p: -(rt * self.p),
        }
    }
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }
}

/// Rotation from roll-pitch-yaw (URDF convention: `Rz(yaw) Ry(pitch) Rx(roll)`).
pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    Rotation3::from_euler_angles(roll, pitch, yaw).into_inner()
}
