//! The scalar type the kernel is written over: [`Real`], implemented by `f64` (the reference:
//! `std`'s libm and IEEE arithmetic, a [`Real::Mask`] of `bool`) and by [`crate::lanes::V`]
//! (four `f64` lanes, a lane mask [`crate::lanes::M`], the lanes' own transcendentals within
//! 2 ulp of libm).
//!
//! The kernel branches only through masks: [`Real::select`] picks per lane, [`Real::any`] asks
//! whether any lane needs a rare path (for `f64` that is the plain `if`, so the reference
//! computes exactly what it always did). Three functions differ by design between the two
//! types, each documented on its method: [`Real::round`] (ties away from zero for `f64`, to
//! even for lanes), [`Real::wrap_pi`] (`rem_euclid` for `f64`, a floor for lanes) and the
//! transcendentals; the lanes' callers treat every decision within a band of such a difference
//! as a near-tie and hand the cell to the `f64` walk.

use crate::lanes::{select, M, V};
use std::f64::consts::PI;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// A real number, or [`crate::lanes::LANES`] of them evaluated in lock step.
pub trait Real:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
{
    /// A per-lane condition.
    type Mask: Copy + Debug + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + Not<Output = Self::Mask>;

    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `f64::min` semantics (a NaN operand gives the other).
    fn min(self, o: Self) -> Self;
    /// `f64::max` semantics (a NaN operand gives the other).
    fn max(self, o: Self) -> Self;
    /// `f64::clamp` for non-NaN values; NaN stays NaN.
    fn clamp(self, lo: f64, hi: f64) -> Self;
    /// Nearest integer: `f64::round` (ties away from zero) for `f64`, ties to even for lanes.
    fn round(self) -> Self;
    fn floor(self) -> Self;
    fn sin_cos(self) -> (Self, Self);
    fn cos(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn asin(self) -> Self;
    fn acos(self) -> Self;
    /// The angle wrapped into (-pi, pi]: through `rem_euclid` for `f64`
    /// ([`crate::kinematics::wrap_pi`]), through a floor for lanes (equal to rounding).
    fn wrap_pi(self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    fn is_nan(self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether `m` holds in any lane.
    fn any(m: Self::Mask) -> bool;
    /// Whether `m` holds in every lane.
    fn all(m: Self::Mask) -> bool;
    /// `b` in every lane.
    fn mask(b: bool) -> Self::Mask;
    /// Whether a short rare path behind [`Real::any`] is better taken always, its selects
    /// leaving the other lanes as they are: `false` for `f64` (the reference branches), `true`
    /// for lanes (one branch-free block, which LLVM vectorises 4 wide instead of in pairs).
    const BRANCH_FREE: bool;
    /// The identity. For lanes the value is handed over in memory (`black_box`): LLVM's SLP
    /// vectoriser then starts from four adjacent stores and builds the expression 4 wide (from
    /// a register value it starts from pairs of operands, 2 wide). Nothing for `f64`.
    fn pin(self) -> Self;

    /// Zero in every lane.
    #[inline(always)]
    fn zero() -> Self {
        Self::splat(0.0)
    }
    /// `a` where `m`, else `b`, for masks.
    #[inline(always)]
    fn select_mask(m: Self::Mask, a: Self::Mask, b: Self::Mask) -> Self::Mask {
        (m & a) | (!m & b)
    }
    /// `select` of three lanes at once.
    #[inline(always)]
    fn select3(m: Self::Mask, a: [Self; 3], b: [Self; 3]) -> [Self; 3] {
        [
            Self::select(m, a[0], b[0]),
            Self::select(m, a[1], b[1]),
            Self::select(m, a[2], b[2]),
        ]
    }
}

/// [`Real::wrap_pi`] of `f64`: `(a + pi) rem_euclid 2 pi - pi`, `-pi` moved to `pi`.
#[inline]
pub fn wrap_pi_f64(a: f64) -> f64 {
    let mut x = (a + PI).rem_euclid(2.0 * PI) - PI;
    if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        f64::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn round(self) -> Self {
        f64::round(self)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        f64::floor(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn asin(self) -> Self {
        f64::asin(self)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        f64::acos(self)
    }
    #[inline(always)]
    fn wrap_pi(self) -> Self {
        wrap_pi_f64(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn mask(b: bool) -> bool {
        b
    }
    const BRANCH_FREE: bool = false;
    #[inline(always)]
    fn pin(self) -> Self {
        self
    }
}

impl Real for V {
    type Mask = M;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        V::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        V::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        V::abs(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        V::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        V::max(self, o)
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        V::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn round(self) -> Self {
        V::round(self)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        V::floor(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        V::sin_cos(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        V::cos(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        V::atan2(self, x)
    }
    #[inline(always)]
    fn asin(self) -> Self {
        V::asin(self)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        V::acos(self)
    }
    #[inline(always)]
    fn wrap_pi(self) -> Self {
        let y = self + PI;
        let r = y - (y / (2.0 * PI)).floor() * (2.0 * PI);
        let x = r - PI;
        let x = select(x.le(V::splat(-PI)), x + 2.0 * PI, x);
        select(x.gt(V::splat(PI)), x - 2.0 * PI, x)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M {
        V::lt(self, o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> M {
        V::le(self, o)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M {
        V::gt(self, o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M {
        V::ge(self, o)
    }
    #[inline(always)]
    fn is_nan(self) -> M {
        V::is_nan(self)
    }
    #[inline(always)]
    fn is_finite(self) -> M {
        V::is_finite(self)
    }
    #[inline(always)]
    fn select(m: M, a: Self, b: Self) -> Self {
        select(m, a, b)
    }
    #[inline(always)]
    fn any(m: M) -> bool {
        m.any()
    }
    #[inline(always)]
    fn all(m: M) -> bool {
        m.all()
    }
    #[inline(always)]
    fn mask(b: bool) -> M {
        M::splat(b)
    }
    const BRANCH_FREE: bool = true;
    #[inline(always)]
    fn pin(self) -> Self {
        std::hint::black_box(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes' wrap agrees with the reference's to rounding and stays in (-pi, pi].
    #[test]
    fn wraps_agree() {
        let mut worst: f64 = 0.0;
        for i in -4000..4000 {
            let a = i as f64 * 0.0123;
            let w = V::splat(a).wrap_pi().lane(0);
            let r = wrap_pi_f64(a);
            assert!(w > -PI && w <= PI, "{a}: {w}");
            let d = (w - r).abs();
            // Across the cut at pi the two may pick opposite ends within rounding.
            worst = worst.max(d.min((d - 2.0 * PI).abs()));
        }
        assert!(worst < 1e-13, "worst {worst}");
    }

    #[test]
    fn f64_masks_are_plain_ifs() {
        assert_eq!(<f64 as Real>::select(true, 1.0, 2.0), 1.0);
        assert!(!<f64 as Real>::select_mask(false, true, false));
        assert!(<f64 as Real>::any(1.0.lt(2.0)));
        assert!(<f64 as Real>::is_nan(f64::NAN));
    }
}
