//! Rotation utilities shared by every module (f64).
//!
//! `C_AB` maps B-coordinates to A-coordinates. Rodrigues: `R(k, b) = I + sin b [k]x +
//! (1 - cos b) [k]x^2`. The logarithm returns the rotation vector `psi * axis` computed with
//! `atan2(|vee(R - R^T)|/2, (tr R - 1)/2)`, which is the thesis' eq. 3 angle written in a form that
//! stays accurate for small angles.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rodrigues rotation about unit axis `k` by angle `b` (rad).
pub fn rodrigues(k: &Vector3<f64>, b: f64) -> Matrix3<f64> {
    let kx = skew(k);
    Matrix3::identity() + kx * b.sin() + kx * kx * (1.0 - b.cos())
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
pub const ALIGN_ANTIPARALLEL: f64 = 1e-9;

/// Smallest rotation `A` with `A a = b` for unit vectors `a`, `b`.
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
    let w = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
    let s = w.norm();
    let c = 0.5 * (r.trace() - 1.0);
    let psi = s.atan2(c);
    if s < 1e-12 {
        if c > 0.0 {
            // psi ~ s, psi / sin(psi) -> 1
            return w;
        }
        // Rotation by ~pi: axis from the symmetric part.
        let b = (r + Matrix3::identity()) * 0.5;
        let mut best = 0;
        for i in 1..3 {
            if b[(i, i)] > b[(best, best)] {
                best = i;
            }
        }
        let col = b.column(best).into_owned();
        let axis = col / col.norm();
        return axis * psi;
    }
    w * (psi / s)
}

/// Rotation matrix of a unit quaternion (Hamilton, scalar-first).
pub fn quat_to_matrix(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    q.to_rotation_matrix().into_inner()
}

/// Unit quaternion of a rotation matrix, with non-negative scalar part (deterministic sign).
pub fn matrix_to_quat(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m));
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
    log(&(a.transpose() * b)).norm()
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

    #[test]
    fn log_inverts_rodrigues() {
        let k = Vector3::new(0.2, -0.5, 0.8).normalize();
        for &b in &[1e-9, 1e-4, 0.3, 2.0, 3.1, std::f64::consts::PI - 1e-7] {
            let w = log(&rodrigues(&k, b));
            assert!((w - k * b).norm() < 1e-9 * (1.0 + b), "angle {b}: {w:?}");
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
    rodrigues(&Vector3::z(), yaw) * rodrigues(&Vector3::y(), pitch) * rodrigues(&Vector3::x(), roll)
}
