//! 3-vectors and 3x3 matrices (by columns) over a [`Real`], with exactly the floating-point
//! operations, in the same order, that `nalgebra` performs for `f64` (dot products `a + b + c`,
//! matrix-vector products column by column, `norm = sqrt(0 + |v|^2)`), so that the `f64`
//! instantiation of the kernel is bit for bit the former `nalgebra` code. Conversions to and
//! from `nalgebra` live at the boundary ([`Vec3::from_na`], [`Mat3::to_na`], ...).

use super::real::Real;
use crate::rotation::Pose;
use nalgebra::{Matrix3, Vector3};

/// A 3-vector. Its arithmetic methods (`add`, `sub`, `neg`, ...) are plain methods rather than
/// operator traits, so that every operation in the kernel reads in the order it is evaluated.
#[derive(Clone, Copy, Debug)]
pub struct Vec3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

#[allow(clippy::should_implement_trait)]
impl<T: Real> Vec3<T> {
    #[inline(always)]
    pub fn new(x: T, y: T, z: T) -> Self {
        Vec3 { x, y, z }
    }
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(T::zero(), T::zero(), T::zero())
    }
    /// Every lane the same `f64` vector.
    #[inline(always)]
    pub fn splat(v: &Vector3<f64>) -> Self {
        Self::new(T::splat(v.x), T::splat(v.y), T::splat(v.z))
    }
    /// Every lane the same `[x, y, z]`.
    #[inline(always)]
    pub fn splat_a(v: [f64; 3]) -> Self {
        Self::new(T::splat(v[0]), T::splat(v[1]), T::splat(v[2]))
    }
    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
    #[inline(always)]
    pub fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
    #[inline(always)]
    pub fn scale(self, s: T) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
    #[inline(always)]
    pub fn scale_f(self, s: f64) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
    #[inline(always)]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// `0 + |v|^2` (nalgebra's `norm_squared`).
    #[inline(always)]
    pub fn norm_squared(self) -> T {
        T::zero() + self.dot(self)
    }
    #[inline(always)]
    pub fn norm(self) -> T {
        self.norm_squared().sqrt()
    }
    #[inline(always)]
    pub fn get(&self, i: usize) -> T {
        match i {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }
}

impl Vec3<f64> {
    #[inline(always)]
    pub fn from_na(v: &Vector3<f64>) -> Self {
        Vec3::new(v.x, v.y, v.z)
    }
    #[inline(always)]
    pub fn to_na(self) -> Vector3<f64> {
        Vector3::new(self.x, self.y, self.z)
    }
}

/// A 3x3 matrix by columns.
#[derive(Clone, Copy, Debug)]
pub struct Mat3<T> {
    pub c: [Vec3<T>; 3],
}

impl<T: Real> Mat3<T> {
    #[inline(always)]
    pub fn identity() -> Self {
        let (o, z) = (T::splat(1.0), T::zero());
        Mat3 {
            c: [Vec3::new(o, z, z), Vec3::new(z, o, z), Vec3::new(z, z, o)],
        }
    }
    /// Every lane the same `f64` matrix.
    #[inline(always)]
    pub fn splat(m: &Matrix3<f64>) -> Self {
        let col = |j: usize| Vec3::new(T::splat(m[(0, j)]), T::splat(m[(1, j)]), T::splat(m[(2, j)]));
        Mat3 {
            c: [col(0), col(1), col(2)],
        }
    }
    /// Entry (row, column).
    #[inline(always)]
    pub fn at(&self, r: usize, c: usize) -> T {
        self.c[c].get(r)
    }
    /// `self * v`, column by column: `(c0 v.x + c1 v.y) + c2 v.z`.
    #[inline(always)]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        self.c[0].scale(v.x).add(self.c[1].scale(v.y)).add(self.c[2].scale(v.z))
    }
    /// `self * m`.
    #[inline(always)]
    pub fn mul(&self, m: &Mat3<T>) -> Mat3<T> {
        Mat3 {
            c: [self.mul_vec(m.c[0]), self.mul_vec(m.c[1]), self.mul_vec(m.c[2])],
        }
    }
    #[inline(always)]
    pub fn transpose(&self) -> Mat3<T> {
        let c = &self.c;
        Mat3 {
            c: [
                Vec3::new(c[0].x, c[1].x, c[2].x),
                Vec3::new(c[0].y, c[1].y, c[2].y),
                Vec3::new(c[0].z, c[1].z, c[2].z),
            ],
        }
    }
    /// `self^T * m`: entry (i, j) = column i of self . column j of m.
    #[inline(always)]
    pub fn tr_mul(&self, m: &Mat3<T>) -> Mat3<T> {
        Mat3 {
            c: std::array::from_fn(|j| Vec3::new(self.c[0].dot(m.c[j]), self.c[1].dot(m.c[j]), self.c[2].dot(m.c[j]))),
        }
    }
    /// `self *= Rot(sign e_k, q)` given `(sin q, cos q)`, with the arithmetic of the Rodrigues
    /// product on every entry it can make nonzero: column `k` stays, the two others (`a`, `b`
    /// cyclic after `k`) mix through `c' = 1 - (1 - cos q)` and `sign sin q`.
    #[inline(always)]
    pub fn rotate_principal(&mut self, k: usize, sign: f64, s: T, c: T) {
        let cc = T::splat(1.0) - (T::splat(1.0) - c);
        let ss = s * sign;
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let (ca, cb) = (self.c[a], self.c[b]);
        self.c[a] = ca.scale(cc).add(cb.scale(ss));
        self.c[b] = ca.scale(-ss).add(cb.scale(cc));
    }
}

impl Mat3<f64> {
    #[inline(always)]
    pub fn from_na(m: &Matrix3<f64>) -> Self {
        Mat3 {
            c: std::array::from_fn(|j| Vec3::new(m[(0, j)], m[(1, j)], m[(2, j)])),
        }
    }
    #[inline(always)]
    pub fn to_na(&self) -> Matrix3<f64> {
        let c = &self.c;
        Matrix3::new(c[0].x, c[1].x, c[2].x, c[0].y, c[1].y, c[2].y, c[0].z, c[1].z, c[2].z)
    }
}

/// A rigid transform `x_A = r x_B + p`.
#[derive(Clone, Copy, Debug)]
pub struct Pose3<T> {
    pub r: Mat3<T>,
    pub p: Vec3<T>,
}

impl<T: Real> Pose3<T> {
    /// Every lane the same pose.
    #[inline(always)]
    pub fn splat(p: &Pose) -> Self {
        Pose3 {
            r: Mat3::splat(&p.r),
            p: Vec3::splat(&p.p),
        }
    }
    /// `self * o`: `r = r1 r2`, `p = r1 p2 + p1`.
    #[inline(always)]
    pub fn compose(&self, o: &Pose3<T>) -> Pose3<T> {
        Pose3 {
            r: self.r.mul(&o.r),
            p: self.r.mul_vec(o.p).add(self.p),
        }
    }
    /// `r x + p`.
    #[inline(always)]
    pub fn apply(&self, x: Vec3<T>) -> Vec3<T> {
        self.r.mul_vec(x).add(self.p)
    }
}

impl Pose3<f64> {
    #[inline(always)]
    pub fn from_na(p: &Pose) -> Self {
        Pose3 {
            r: Mat3::from_na(&p.r),
            p: Vec3::from_na(&p.p),
        }
    }
    #[inline(always)]
    pub fn to_na(&self) -> Pose {
        Pose::new(self.r.to_na(), self.p.to_na())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(seed: f64) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| ((i * 3 + j) as f64 * 0.731 + seed).sin() * 1.7)
    }

    /// The products are nalgebra's to the bit (the premise of the f64 kernel's bit identity).
    #[test]
    fn products_are_nalgebras_bit_for_bit() {
        for s in 0..200 {
            let (a, b) = (m(s as f64), m(s as f64 * 1.3 + 0.2));
            let v = Vector3::new((s as f64).cos(), -(s as f64 * 0.7).sin(), 0.3 - s as f64 * 1e-3);
            let (ka, kb, kv) = (Mat3::from_na(&a), Mat3::from_na(&b), Vec3::from_na(&v));
            assert_eq!(ka.mul(&kb).to_na(), a * b);
            assert_eq!(ka.mul_vec(kv).to_na(), a * v);
            assert_eq!(ka.tr_mul(&kb).to_na(), a.transpose() * b);
            assert_eq!(ka.transpose().to_na(), a.transpose());
            assert_eq!(kv.dot(kv).to_bits(), v.dot(&v).to_bits());
            assert_eq!(kv.cross(Vec3::from_na(&(b * v))).to_na(), v.cross(&(b * v)));
            assert_eq!(kv.norm().to_bits(), v.norm().to_bits());
            let (pa, pb) = (Pose::new(a, v), Pose::new(b, -v));
            let c = Pose3::from_na(&pa).compose(&Pose3::from_na(&pb)).to_na();
            assert_eq!(c, pa.compose(&pb));
            assert_eq!(Pose3::from_na(&pa).apply(kv).to_na(), pa.apply(&v));
        }
    }
}
