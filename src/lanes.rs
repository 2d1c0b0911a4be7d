//! Portable 4-lane `f64` SIMD: [`V`] (four `f64` lanes) and [`M`] (a lane mask).
//!
//! Everything is written as plain arrays (`[f64; 4]`, `[bool; 4]`) with per-lane arithmetic,
//! comparisons and selects, every function `#[inline(always)]` and branch-free per lane, so that
//! LLVM's vectorisers turn it into packed code: compiled normally (x86-64 baseline) it becomes
//! SSE2 (2 lanes per instruction); inlined into a caller marked
//! `#[target_feature(enable = "avx2,fma")]` it becomes 256-bit AVX2 (4 lanes per instruction).
//! No intrinsics, no `unsafe`, no dependency.
//!
//! **Identical results however it is compiled.** Only IEEE-754 `+ - * /`, `sqrt`, comparisons,
//! selects and bit manipulation (`to_bits`/`from_bits`) are used. There is no `f64::mul_add`
//! (without FMA it is a slow libm call, with FMA it would round differently) and no libm call
//! (`f64::round`/`floor` are libm calls without SSE4.1); `a * b + c` is never contracted into an
//! FMA because Rust does not allow floating-point contraction. A test checks bit identity between
//! a plain function and an `avx2,fma` function (NaN payloads aside: only NaN-ness is compared).
//! The vectorisation is done by LLVM's SLP vectoriser, which under the project's fat LTO runs at
//! link time (a pre-link `--emit asm` of a library shows scalar code; the linked binary is packed).
//!
//! **Transcendentals** ([`V::sin_cos`], [`V::atan2`], [`V::asin`], [`V::acos`]) are ports of the
//! `wide` crate v1.7.1 (`f64x4`, licence Zlib OR MIT OR Apache-2.0), itself based on Agner Fog's
//! vector class library (VCL, `vectormath_trig.h`) with Cephes coefficients: the same range
//! reductions and polynomial / rational evaluations, with `mul_add(a, b, c)` replaced by
//! `a * b + c` and the `any()`/`all()` branches replaced by computing both paths and selecting.
//!
//! **Accuracy**, measured by the tests below against `std` (glibc libm) as the worst
//! `|ours - std| / max(1, |std|)` (the tests assert 2.5e-16), and in ulps of the `std` result
//! over 1e6 random inputs (a throwaway check; at most 2 ulp, mostly 0 or 1):
//!
//! | function | inputs | worst scaled | worst ulp |
//! |---|---|---|---|
//! | `sin`, `cos`, `sin_cos` | [-50, 50] dense and random, near kπ/4, random to ±1e4 | 2.2e-16 | 2 |
//! | `sin`, `cos` | random magnitudes 1e4 to 4.2e8 | 2.2e-16 | — |
//! | `atan2` | all directions, magnitudes 1e-300 to 1e300, axes, zeros, infinities | 2.2e-16 | 2 |
//! | `asin`, `acos` | [-1, 1] dense and random, ±1, ±(1 - k·1e-12), ±(1 - k·2^-53), tiny | 2.2e-16 | 2 |
//! | `round`, `floor`, `ceil`, `sqrt`, `min`, `max`, `clamp` | everything | exact | 0 |
//!
//! **Domains and special values.** `sin_cos`: the 3-part Cody–Waite reduction (π/2 split in
//! 25 + 24 + 53 bits) is exact up to `|x| = 2^28 · π/2 ≈ 4.2e8`; beyond that the error grows with
//! `|x|` as `1.1e-16 · |x|` (the rounding of `y · DP1`: 6e-8 at 1e9, 0.06 at 1e15: no better
//! than the argument's own rounding), and for `|x| ≥ 2^52 · π/2 ≈ 7.1e15` it returns
//! `sin = ±0, cos = ±1` (as `wide` does on its overflow). `±inf` and NaN give NaN; `sin(-0) = -0`.
//! `atan2(y, x)` follows `f64::atan2` (C99 Annex F): `atan2(±0, +0) = ±0`, `atan2(±0, -0) = ±π`,
//! `atan2(±0, x<0) = ±π`, `atan2(±y, ±inf)` = `±0` / `±π`, `atan2(±inf, x)` = `±π/2`,
//! `atan2(±inf, ±inf)` = `±π/4` / `±3π/4`; NaN in either argument gives NaN. `asin`/`acos`:
//! NaN outside `[-1, 1]` and for NaN; `asin(±0) = ±0`, `acos(1) = 0`, `acos(-1) = π`.
//! `round` rounds ties to even (like `f64::round_ties_even`, **not** like `f64::round`, which
//! rounds ties away from zero: `V::round(2.5) = 2`, `f64::round(2.5) = 3`); `round`, `floor` and
//! `ceil` are exact for every `f64` (sign of zero included, `inf`/NaN pass through).

use std::ops::{Add, AddAssign, BitAnd, BitOr, BitXor, Div, DivAssign, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// The number of lanes of [`V`] and [`M`].
pub const LANES: usize = 4;

/// Four `f64` lanes (aligned to 32 bytes, the AVX register width).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C, align(32))]
pub struct V(pub [f64; LANES]);

/// A lane mask: one `bool` per lane of [`V`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct M(pub [bool; LANES]);

const SIGN: u64 = 1 << 63;
/// 2^52: adding it to `0 ≤ a < 2^52` rounds `a` to an integer (ties to even) held in the low
/// mantissa bits.
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// `a` where `m`, else `b`, lane by lane.
#[inline(always)]
pub fn select(m: M, a: V, b: V) -> V {
    V(std::array::from_fn(|i| if m.0[i] { a.0[i] } else { b.0[i] }))
}

/// Lane-wise bits of `v`.
#[inline(always)]
fn bits(v: V) -> [u64; LANES] {
    std::array::from_fn(|i| v.0[i].to_bits())
}

/// `V` from lane-wise bits.
#[inline(always)]
fn from_bits(b: [u64; LANES]) -> V {
    V(std::array::from_fn(|i| f64::from_bits(b[i])))
}

/// `a` with its sign flipped where `b` is negative (sign bit set).
#[inline(always)]
fn flip_signs(a: V, b: V) -> V {
    let (ab, bb) = (bits(a), bits(b));
    from_bits(std::array::from_fn(|i| ab[i] ^ (bb[i] & SIGN)))
}

/// `((c3 x + c2) x² + ((c5 x + c4) x⁴ + (c1 x + c0)))` — `wide`'s `polynomial_5!`.
#[inline(always)]
fn polynomial_5(x: V, c: [f64; 6]) -> V {
    let x2 = x * x;
    let x4 = x2 * x2;
    (x * c[3] + c[2]) * x2 + ((x * c[5] + c[4]) * x4 + (x * c[1] + c[0]))
}

/// `((c3 x + c2) x² + (c1 x + c0)) + c4 x⁴` — `wide`'s `polynomial_4!`.
#[inline(always)]
fn polynomial_4(x: V, c: [f64; 5]) -> V {
    let x2 = x * x;
    let x4 = x2 * x2;
    ((x * c[3] + c[2]) * x2 + (x * c[1] + c[0])) + x4 * c[4]
}

/// Monic degree 5: `x² (c3 x + c2) + (x⁴ (c4 + x) + (c1 x + c0))` — `wide`'s `polynomial_5n!`.
#[inline(always)]
fn polynomial_5n(x: V, c: [f64; 5]) -> V {
    let x2 = x * x;
    let x4 = x2 * x2;
    x2 * (x * c[3] + c[2]) + (x4 * (x + c[4]) + (x * c[1] + c[0]))
}

impl V {
    /// All lanes `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> V {
        V([x; LANES])
    }

    /// All lanes `0.0`.
    #[inline(always)]
    pub fn zero() -> V {
        V([0.0; LANES])
    }

    /// Lane `i` (panics if `i >= LANES`).
    #[inline(always)]
    pub fn lane(self, i: usize) -> f64 {
        self.0[i]
    }

    /// Lane-wise `f64::sqrt` (NaN for negative lanes).
    #[inline(always)]
    pub fn sqrt(self) -> V {
        V(std::array::from_fn(|i| self.0[i].sqrt()))
    }

    /// Lane-wise `f64::abs`.
    #[inline(always)]
    pub fn abs(self) -> V {
        V(std::array::from_fn(|i| self.0[i].abs()))
    }

    /// Lane-wise minimum with `f64::min` semantics: a NaN lane gives the other operand. Of two
    /// zeros of either sign it returns `self`'s.
    #[inline(always)]
    pub fn min(self, o: V) -> V {
        V(std::array::from_fn(|i| {
            let (a, b) = (self.0[i], o.0[i]);
            if b < a || a.is_nan() {
                b
            } else {
                a
            }
        }))
    }

    /// Lane-wise maximum with `f64::max` semantics: a NaN lane gives the other operand. Of two
    /// zeros of either sign it returns `self`'s.
    #[inline(always)]
    pub fn max(self, o: V) -> V {
        V(std::array::from_fn(|i| {
            let (a, b) = (self.0[i], o.0[i]);
            if b > a || a.is_nan() {
                b
            } else {
                a
            }
        }))
    }

    /// Lane-wise clamp to `[lo, hi]`, as `f64::clamp` for non-NaN lanes; a NaN lane stays NaN.
    /// `lo <= hi` is the caller's contract (checked in debug builds only).
    #[inline(always)]
    pub fn clamp(self, lo: f64, hi: f64) -> V {
        debug_assert!(lo <= hi, "V::clamp: lo > hi or NaN bound");
        V(std::array::from_fn(|i| {
            let x = self.0[i];
            let x = if x < lo { lo } else { x };
            if x > hi {
                hi
            } else {
                x
            }
        }))
    }

    /// Lane-wise nearest integer, **ties to even** (as `f64::round_ties_even`; `f64::round`
    /// rounds ties away from zero instead). Exact for every `f64`: `|x| ≥ 2^52` is already an
    /// integer and passes through, as do `±inf` and NaN; the sign of zero is kept (`-0.3 → -0`).
    /// Magic-number trick: `(|x| + 2^52) - 2^52`, then `x`'s sign bit.
    #[inline(always)]
    pub fn round(self) -> V {
        let xa = self.abs();
        let r = (xa + TWO_52) - TWO_52;
        let r = select(xa.lt(V::splat(TWO_52)), r, xa);
        let (rb, xb) = (bits(r), bits(self));
        from_bits(std::array::from_fn(|i| rb[i] | (xb[i] & SIGN)))
    }

    /// Lane-wise `f64::floor`, exact for every `f64` (sign of zero included), built from
    /// [`V::round`].
    #[inline(always)]
    pub fn floor(self) -> V {
        let r = self.round();
        let f = select(r.gt(self), r - 1.0, r);
        // floor(-0.5) etc.: -1; floor(x > 0) ≥ +0; the result has x's sign.
        let (fb, xb) = (bits(f), bits(self));
        from_bits(std::array::from_fn(|i| (fb[i] & !SIGN) | (xb[i] & SIGN)))
    }

    /// Lane-wise `f64::ceil`, exact for every `f64` (sign of zero included: `ceil(-0.5) = -0`),
    /// built from [`V::round`].
    #[inline(always)]
    pub fn ceil(self) -> V {
        let r = self.round();
        let c = select(r.lt(self), r + 1.0, r);
        let (cb, xb) = (bits(c), bits(self));
        from_bits(std::array::from_fn(|i| (cb[i] & !SIGN) | (xb[i] & SIGN)))
    }

    /// Lane-wise `self < o` (false where either is NaN).
    #[inline(always)]
    pub fn lt(self, o: V) -> M {
        M(std::array::from_fn(|i| self.0[i] < o.0[i]))
    }

    /// Lane-wise `self <= o` (false where either is NaN).
    #[inline(always)]
    pub fn le(self, o: V) -> M {
        M(std::array::from_fn(|i| self.0[i] <= o.0[i]))
    }

    /// Lane-wise `self > o` (false where either is NaN).
    #[inline(always)]
    pub fn gt(self, o: V) -> M {
        M(std::array::from_fn(|i| self.0[i] > o.0[i]))
    }

    /// Lane-wise `self >= o` (false where either is NaN).
    #[inline(always)]
    pub fn ge(self, o: V) -> M {
        M(std::array::from_fn(|i| self.0[i] >= o.0[i]))
    }

    /// Lane-wise `self == o` (false where either is NaN; `0 == -0`). Named `eq_lanes` so as not
    /// to shadow `PartialEq::eq`.
    #[inline(always)]
    pub fn eq_lanes(self, o: V) -> M {
        M(std::array::from_fn(|i| self.0[i] == o.0[i]))
    }

    /// Lane-wise `f64::is_nan`.
    #[inline(always)]
    pub fn is_nan(self) -> M {
        M(std::array::from_fn(|i| self.0[i].is_nan()))
    }

    /// Lane-wise `f64::is_finite` (neither infinite nor NaN).
    #[inline(always)]
    pub fn is_finite(self) -> M {
        M(std::array::from_fn(|i| self.0[i].is_finite()))
    }

    /// Lane-wise `f64::is_infinite`.
    #[inline(always)]
    pub fn is_inf(self) -> M {
        M(std::array::from_fn(|i| self.0[i].is_infinite()))
    }

    /// Lane-wise `f64::is_sign_negative` (sign bit set: `-0.0` and negative NaNs included).
    #[inline(always)]
    pub fn is_sign_negative(self) -> M {
        let b = bits(self);
        M(std::array::from_fn(|i| b[i] & SIGN != 0))
    }

    /// Lane-wise `(sin x, cos x)`. Port of `wide` 1.7.1 `f64x4::sin_cos` (VCL, Cephes
    /// coefficients; Zlib/MIT/Apache-2.0): reduction by the nearest multiple `q` of π/2 in three
    /// Cody–Waite parts, sine and cosine polynomials on `[-π/4, π/4]`, swap and signs from `q`.
    /// See the module doc for the domain (exact reduction to `|x| ≈ 4.2e8`) and accuracy.
    #[inline(always)]
    #[allow(clippy::excessive_precision)] // the coefficients as VCL / Cephes print them
    pub fn sin_cos(self) -> (V, V) {
        const P_SIN: [f64; 6] = [
            -1.66666666666666307295E-1,
            8.33333333332211858878E-3,
            -1.98412698295895385996E-4,
            2.75573136213857245213E-6,
            -2.50507477628578072866E-8,
            1.58962301576546568060E-10,
        ];
        const P_COS: [f64; 6] = [
            4.16666666666665929218E-2,
            -1.38888888888730564116E-3,
            2.48015872888517045348E-5,
            -2.75573141792967388112E-7,
            2.08757008419747316778E-9,
            -1.13585365213876817300E-11,
        ];
        // π/2 = DP1 + DP2 + DP3, DP1 with 25 significant bits, DP2 with 24: y · DP1 and
        // y · DP2 are exact for y < 2^28.
        const DP1: f64 = 7.853981554508209228515625E-1 * 2.;
        const DP2: f64 = 7.94662735614792836714E-9 * 2.;
        const DP3: f64 = 3.06161699786838294307E-17 * 2.;
        const TWO_OVER_PI: f64 = 2.0 / std::f64::consts::PI;

        let xa = self.abs();
        let t = xa * TWO_OVER_PI;
        // y = round(t) (ties to even) and q = y as an integer in the low mantissa bits of yb.
        let yb = t + TWO_52;
        let y = yb - TWO_52;
        let q = bits(yb);

        let x = ((xa - y * DP1) - y * DP2) - y * DP3;

        let x2 = x * x;
        let s = polynomial_5(x2, P_SIN);
        let c = polynomial_5(x2, P_COS);
        let s = x * x2 * s + x;
        let c = x2 * x2 * c + (1.0 - x2 * 0.5);

        // t ≥ 2^52: q is not held in yb any more (wide: q > 2^55): sin = ±0, cos = ±1.
        let overflow = t.ge(V::splat(TWO_52)) & self.is_finite();
        let s = select(overflow, V::zero(), s);
        let c = select(overflow, V::splat(1.0), c);

        let swap = M(std::array::from_fn(|i| q[i] & 1 != 0));
        let xbits = bits(self);
        let sin1 = select(swap, c, s);
        let sin_sign: [u64; LANES] = std::array::from_fn(|i| ((q[i] << 62) ^ xbits[i]) & SIGN);
        let sin1b = bits(sin1);
        let sin1 = from_bits(std::array::from_fn(|i| sin1b[i] ^ sin_sign[i]));

        let cos1 = select(swap, s, c);
        let cos1b = bits(cos1);
        let cos1 = from_bits(std::array::from_fn(|i| cos1b[i] ^ ((q[i].wrapping_add(1) & 2) << 62)));

        // sin/cos(±inf) = NaN, sin/cos(NaN) = NaN.
        let finite = self.is_finite();
        let nan = V::splat(f64::NAN);
        (select(finite, sin1, nan), select(finite, cos1, nan))
    }

    /// Lane-wise sine (see [`V::sin_cos`]).
    #[inline(always)]
    pub fn sin(self) -> V {
        self.sin_cos().0
    }

    /// Lane-wise cosine (see [`V::sin_cos`]).
    #[inline(always)]
    pub fn cos(self) -> V {
        self.sin_cos().1
    }

    /// Lane-wise `atan2(self, x)`: `self` is `y`, the result is in `[-π, π]` with the quadrant,
    /// signed-zero and infinity conventions of `f64::atan2` (module doc). Port of `wide` 1.7.1
    /// `f64x4::atan2` (VCL, Cephes coefficients; Zlib/MIT/Apache-2.0): fold into the first octant
    /// (`t = min/max ≤ 1`), reduce `t ≥ 0.66` by `(t - 1)/(t + 1)` and π/4, rational
    /// approximation, unfold.
    #[inline(always)]
    #[allow(clippy::excessive_precision)] // the coefficients as VCL / Cephes print them
    pub fn atan2(self, x: V) -> V {
        // Low part of π/2 (π/2 - (double)π/2), halved for the π/4 offset.
        const MORE_BITS_O2: f64 = 6.123233995736765886130E-17 * 0.5;
        const P_ATAN: [f64; 5] = [
            -6.485021904942025371773E1,
            -1.228866684490136173410E2,
            -7.500855792314704667340E1,
            -1.615753718733365076637E1,
            -8.750608600031904122785E-1,
        ];
        const Q_ATAN: [f64; 5] = [
            1.945506571482613964425E2,
            4.853903996359136964868E2,
            4.328810604912902668951E2,
            1.650270098316988542046E2,
            2.485846490142306297962E1,
        ];
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

        let y = self;
        // Move into the first octant.
        let x1 = x.abs();
        let y1 = y.abs();
        let swapxy = y1.gt(x1);
        let x2 = select(swapxy, y1, x1);
        let y2 = select(swapxy, x1, y1);
        // Both infinite: treat as 1/1 (→ π/4 before unfolding).
        let both_infinite = x.is_inf() & y.is_inf();
        let one = V::splat(1.0);
        let x2 = select(both_infinite, one, x2);
        let y2 = select(both_infinite, one, y2);

        // t ∈ [0, 1] (NaN for 0/0 and NaN inputs). wide also has a "big" range t > 1 + √2,
        // which cannot occur after the fold; dropping it leaves every non-NaN result unchanged.
        let t = y2 / x2;
        let notsmall = t.ge(V::splat(0.66));
        let s = select(notsmall, V::splat(FRAC_PI_4), V::zero());
        let fac = select(notsmall, V::splat(MORE_BITS_O2), V::zero());
        // small: z = t; medium: z = (t - 1) / (t + 1).
        let a = select(notsmall, t - 1.0, t);
        let b = select(notsmall, t + 1.0, one);
        let z = a / b;

        let zz = z * z;
        let px = polynomial_4(zz, P_ATAN);
        let qx = polynomial_5n(zz, Q_ATAN);

        let re = (px / qx) * (z * zz) + z;
        let re = re + (s + fac);

        // Move back into place.
        let re = select(swapxy, FRAC_PI_2 - re, re);
        let (xb, yb) = (bits(x), bits(y));
        let both_zero = M(std::array::from_fn(|i| (xb[i] | yb[i]) & !SIGN == 0));
        let re = select(both_zero, V::zero(), re);
        let re = select(x.is_sign_negative(), PI - re, re);
        select(y.is_sign_negative(), -re, re)
    }

    /// `(big, z1, z2)` shared by asin and acos (wide 1.7.1 `f64x4::asin_acos`, VCL): `big` is
    /// `|x| ≥ 0.625`, where `z1 ≈ π/2 - asin|x|` from `√(2(1 - |x|))`; else `z2 ≈ asin|x|`.
    #[inline(always)]
    #[allow(clippy::excessive_precision)] // the coefficients as VCL / Cephes print them
    fn asin_acos_parts(self) -> (M, V, V) {
        const R: [f64; 5] = [
            2.853665548261061424989E1,
            -2.556901049652824852289E1,
            6.968710824104713396794E0,
            -5.634242780008963776856E-1,
            2.967721961301243206100E-3,
        ];
        const S: [f64; 4] = [
            3.424398657913078477438E2,
            -3.838770957603691357202E2,
            1.470656354026814941758E2,
            -2.194779531642920639778E1,
        ];
        const P: [f64; 6] = [
            -8.198089802484824371615E0,
            1.956261983317594739197E1,
            -1.626247967210700244449E1,
            5.444622390564711410273E0,
            -6.019598008014123785661E-1,
            4.253011369004428248960E-3,
        ];
        const Q: [f64; 5] = [
            -4.918853881490881290097E1,
            1.395105614657485689735E2,
            -1.471791292232726029859E2,
            7.049610280856842141659E1,
            -1.474091372988853791896E1,
        ];

        let xa = self.abs();
        let big = xa.ge(V::splat(0.625));
        let x1 = select(big, 1.0 - xa, xa * xa);
        let x2 = x1 * x1;
        let x3 = x2 * x1;
        let x4 = x2 * x2;
        let x5 = x4 * x1;

        let rx = (x3 * R[3] + x2 * R[2]) + (x4 * R[4] + (x1 * R[1] + R[0]));
        let sx = (x3 * S[3] + x4) + (x2 * S[2] + (x1 * S[1] + S[0]));
        let px = (x3 * P[3] + P[0]) + (x4 * P[4] + x1 * P[1]) + (x5 * P[5] + x2 * P[2]);
        let qx = (x4 * Q[4] + x5) + (x3 * Q[3] + x1 * Q[1]) + (x2 * Q[2] + Q[0]);

        let vx = select(big, rx, px);
        let wx = select(big, sx, qx);
        let y1 = vx / wx * x1;

        // |x| > 1: x1 < 0 and the square root is NaN, so both asin and acos are NaN.
        let xb = (x1 + x1).sqrt();
        let z1 = xb * y1 + xb;
        let z2 = xa * y1 + xa;
        (big, z1, z2)
    }

    /// Lane-wise arcsine in `[-π/2, π/2]`; NaN outside `[-1, 1]`. Port of `wide` 1.7.1
    /// `f64x4::asin` (VCL, Cephes coefficients; Zlib/MIT/Apache-2.0).
    #[inline(always)]
    pub fn asin(self) -> V {
        let (big, z1, z2) = self.asin_acos_parts();
        let asin = select(big, std::f64::consts::FRAC_PI_2 - z1, z2);
        flip_signs(asin, self)
    }

    /// Lane-wise arccosine in `[0, π]`; NaN outside `[-1, 1]`. Port of `wide` 1.7.1
    /// `f64x4::acos` (VCL, Cephes coefficients; Zlib/MIT/Apache-2.0).
    #[inline(always)]
    pub fn acos(self) -> V {
        let (big, z1, z2) = self.asin_acos_parts();
        let z3 = select(self.lt(V::zero()), std::f64::consts::PI - z1, z1);
        let z4 = std::f64::consts::FRAC_PI_2 - flip_signs(z2, self);
        select(big, z3, z4)
    }

    /// `(asin, acos)` together (shares the rational evaluation).
    #[inline(always)]
    pub fn asin_acos(self) -> (V, V) {
        let (big, z1, z2) = self.asin_acos_parts();
        let asin = flip_signs(select(big, std::f64::consts::FRAC_PI_2 - z1, z2), self);
        let z3 = select(self.lt(V::zero()), std::f64::consts::PI - z1, z1);
        let z4 = std::f64::consts::FRAC_PI_2 - flip_signs(z2, self);
        (asin, select(big, z3, z4))
    }
}

impl M {
    /// All lanes `b`.
    #[inline(always)]
    pub fn splat(b: bool) -> M {
        M([b; LANES])
    }

    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        (self.0[0] | self.0[1]) | (self.0[2] | self.0[3])
    }

    /// Whether every lane is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        (self.0[0] & self.0[1]) & (self.0[2] & self.0[3])
    }

    /// Whether no lane is set.
    #[inline(always)]
    pub fn none(self) -> bool {
        !self.any()
    }
}

macro_rules! v_binop {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl $tr for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: V) -> V {
                V(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
        impl $tr<f64> for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: f64) -> V {
                V(std::array::from_fn(|i| self.0[i] $op o))
            }
        }
        impl $tr<V> for f64 {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: V) -> V {
                V(std::array::from_fn(|i| self $op o.0[i]))
            }
        }
        impl $tra for V {
            #[inline(always)]
            fn $fa(&mut self, o: V) {
                *self = *self $op o;
            }
        }
        impl $tra<f64> for V {
            #[inline(always)]
            fn $fa(&mut self, o: f64) {
                *self = *self $op o;
            }
        }
    };
}

v_binop!(Add, add, +, AddAssign, add_assign);
v_binop!(Sub, sub, -, SubAssign, sub_assign);
v_binop!(Mul, mul, *, MulAssign, mul_assign);
v_binop!(Div, div, /, DivAssign, div_assign);

impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        V(std::array::from_fn(|i| -self.0[i]))
    }
}

impl BitAnd for M {
    type Output = M;
    #[inline(always)]
    fn bitand(self, o: M) -> M {
        M(std::array::from_fn(|i| self.0[i] & o.0[i]))
    }
}

impl BitOr for M {
    type Output = M;
    #[inline(always)]
    fn bitor(self, o: M) -> M {
        M(std::array::from_fn(|i| self.0[i] | o.0[i]))
    }
}

impl BitXor for M {
    type Output = M;
    #[inline(always)]
    fn bitxor(self, o: M) -> M {
        M(std::array::from_fn(|i| self.0[i] ^ o.0[i]))
    }
}

impl Not for M {
    type Output = M;
    #[inline(always)]
    fn not(self) -> M {
        M(std::array::from_fn(|i| !self.0[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// xorshift64* — a seeded pseudo-random source for the sweeps.
    struct Rng(u64);

    impl Rng {
        fn new(seed: u64) -> Rng {
            Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
        }
        fn next_u64(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            x.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        /// Uniform in `[0, 1)`.
        fn unit(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }
        /// Uniform in `[lo, hi)`.
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
        /// Random sign times 10^e with e uniform in `[lo, hi)` (log-uniform magnitude).
        fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
            let m = 10f64.powf(self.range(lo, hi));
            if self.next_u64() & 1 == 0 {
                m
            } else {
                -m
            }
        }
    }

    /// Worst scaled error `|got - want| / max(1, |want|)` and where, over a list of inputs.
    #[derive(Default)]
    struct Worst {
        err: f64,
        at: (f64, f64),
        got: f64,
        want: f64,
    }

    impl Worst {
        fn add(&mut self, at: (f64, f64), got: f64, want: f64) {
            let err = if (got.is_nan() && want.is_nan()) || got == want {
                0.0
            } else {
                (got - want).abs() / want.abs().max(1.0)
            };
            // A NaN error (one NaN, one not) is the worst possible.
            let err = if err.is_nan() { f64::INFINITY } else { err };
            if err > self.err {
                *self = Worst { err, at, got, want };
            }
        }
        fn report(&self, name: &str) {
            let w = self.want.abs();
            let ulp = f64::from_bits(w.to_bits() + 1) - w;
            println!(
                "{name}: worst error {:.3e} ({:.1} ulp) at {:?} (got {:e}, want {:e})",
                self.err,
                (self.got - self.want).abs() / ulp,
                self.at,
                self.got,
                self.want
            );
        }
        fn check(&self, name: &str, bound: f64) {
            self.report(name);
            assert!(
                self.err <= bound,
                "{name}: worst error {:e} > {bound:e} at {:?}",
                self.err,
                self.at
            );
        }
    }

    /// Runs `f` on `xs` four at a time (the tail padded with the last value).
    fn chunks(xs: &[f64], mut f: impl FnMut([f64; LANES], V)) {
        for c in xs.chunks(LANES) {
            let a: [f64; LANES] = std::array::from_fn(|i| c[i.min(c.len() - 1)]);
            f(a, V(a));
        }
    }

    fn sin_cos_inputs() -> Vec<f64> {
        let mut xs: Vec<f64> = (-500_000..=500_000).map(|k| k as f64 * 1e-4).collect();
        let mut rng = Rng::new(1);
        xs.extend((0..200_000).map(|_| rng.range(-50.0, 50.0)));
        // Near multiples of π/2 (cancellation in the reduction) and near the polynomial edges.
        for k in -40..=40 {
            let c = k as f64 * FRAC_PI_2;
            for d in [0.0, 1e-300, 1e-15, -1e-15, 1e-9, -1e-9, 1e-4, -1e-4] {
                xs.push(c + d);
                xs.push(c + FRAC_PI_4 + d);
            }
        }
        xs.extend((0..200_000).map(|_| rng.range(-1e4, 1e4)));
        xs.extend([
            1e4,
            -1e4,
            9999.999,
            6283.185307179586,
            3.141592653589793e3,
            1e-300,
            -1e-300,
            5e-324,
            0.0,
            -0.0,
        ]);
        xs
    }

    #[test]
    fn sin_cos_match_std() {
        let xs = sin_cos_inputs();
        let (mut ws, mut wc) = (Worst::default(), Worst::default());
        chunks(&xs, |a, v| {
            let (s, c) = v.sin_cos();
            assert_eq!(bits(s), bits(v.sin()));
            assert_eq!(bits(c), bits(v.cos()));
            for (i, &x) in a.iter().enumerate() {
                ws.add((x, 0.0), s.0[i], x.sin());
                wc.add((x, 0.0), c.0[i], x.cos());
            }
        });
        ws.check("sin [-50,50], ±1e4", 2.5e-16);
        wc.check("cos [-50,50], ±1e4", 2.5e-16);
    }

    #[test]
    fn sin_cos_large_arguments() {
        // Accurate through the exact-reduction domain |x| < 2^28 π/2 ≈ 4.2e8.
        let mut rng = Rng::new(2);
        let xs: Vec<f64> = (0..100_000).map(|_| rng.log_uniform(4.0, 8.62)).collect();
        let (mut ws, mut wc) = (Worst::default(), Worst::default());
        chunks(&xs, |a, v| {
            let (s, c) = v.sin_cos();
            for (i, &x) in a.iter().enumerate() {
                ws.add((x, 0.0), s.0[i], x.sin());
                wc.add((x, 0.0), c.0[i], x.cos());
            }
        });
        ws.check("sin 1e4..4.2e8", 2.5e-16);
        wc.check("cos 1e4..4.2e8", 2.5e-16);
        // Beyond: bounded and slowly degrading (reported, loosely bounded).
        let xs: Vec<f64> = (0..100_000).map(|_| rng.log_uniform(8.62, 15.0)).collect();
        let mut w = Worst::default();
        chunks(&xs, |a, v| {
            let (s, c) = v.sin_cos();
            for (i, &x) in a.iter().enumerate() {
                w.add((x, 0.0), s.0[i], x.sin());
                w.add((x, 1.0), c.0[i], x.cos());
            }
        });
        w.report("sin/cos 4.2e8..1e15");
        // Measured: at most 1.11e-16 |x| (the rounding of y · DP1), e.g. 0.06 at 8.5e14.
        for (k, &x) in xs.iter().enumerate() {
            let (s, c) = V::splat(x).sin_cos();
            let e = (s.0[0] - x.sin()).abs().max((c.0[0] - x.cos()).abs());
            assert!(
                e <= 1.2e-16 * x.abs() + 2.5e-16,
                "sin_cos({x:e}) error {e:e} (input {k})"
            );
        }
        // Past 2^52 π/2: finite, ±0 / ±1.
        let (s, c) = V([1e16, -1e300, f64::MAX, 2e16]).sin_cos();
        for i in 0..LANES {
            assert!(s.0[i] == 0.0 || s.0[i].abs() == 1.0, "{s:?}");
            assert!(c.0[i] == 0.0 || c.0[i].abs() == 1.0, "{c:?}");
            assert_eq!(s.0[i].abs() + c.0[i].abs(), 1.0);
        }
    }

    #[test]
    fn sin_cos_special_values() {
        let (s, c) = V([0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY]).sin_cos();
        assert_eq!(s.0[0].to_bits(), 0.0f64.to_bits());
        assert_eq!(s.0[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(c.0[0], 1.0);
        assert_eq!(c.0[1], 1.0);
        assert!(s.0[2].is_nan() && s.0[3].is_nan() && c.0[2].is_nan() && c.0[3].is_nan());
        let (s, c) = V([f64::NAN, 1.0, -f64::NAN, 2.0]).sin_cos();
        assert!(s.0[0].is_nan() && c.0[0].is_nan() && s.0[2].is_nan() && c.0[2].is_nan());
        assert!(!s.0[1].is_nan() && !c.0[3].is_nan());
        // Tiny arguments: sin x = x exactly.
        let x = V([1e-300, -1e-200, 5e-324, 1e-10]);
        assert_eq!(x.sin(), x);
    }

    fn atan2_inputs() -> Vec<(f64, f64)> {
        let mut rng = Rng::new(3);
        let mut p = Vec::new();
        // Every direction, several magnitudes.
        for k in 0..100_000 {
            let th = rng.range(-PI, PI);
            let r = 10f64.powi((k % 13) - 6);
            p.push((r * th.sin(), r * th.cos()));
        }
        // Independent log-uniform magnitudes: tiny and huge ratios in every quadrant.
        for _ in 0..100_000 {
            p.push((rng.log_uniform(-300.0, 300.0), rng.log_uniform(-300.0, 300.0)));
        }
        for _ in 0..100_000 {
            p.push((rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)));
        }
        // Around the octant and range boundaries: |y/x| near 1, near 0.66.
        for _ in 0..50_000 {
            let x = rng.log_uniform(-3.0, 3.0);
            let s = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
            let f = [1.0, 0.66, 1.0 / 0.66][(rng.next_u64() % 3) as usize];
            p.push((s * x.abs() * f * (1.0 + rng.range(-1e-6, 1e-6)), x));
            p.push((x, s * x.abs() * f * (1.0 + rng.range(-1e-6, 1e-6))));
        }
        // Axes, zeros, infinities, subnormals, extremes.
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            5e-324,
            -5e-324,
            1e-300,
            -1e-300,
            1e300,
            -1e300,
            f64::MAX,
            -f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.5,
            -3.0,
        ];
        for &y in &specials {
            for &x in &specials {
                p.push((y, x));
            }
        }
        p
    }

    #[test]
    fn atan2_matches_std() {
        let p = atan2_inputs();
        let mut w = Worst::default();
        for c in p.chunks(LANES) {
            let g = |i: usize| c[i.min(c.len() - 1)];
            let y = V(std::array::from_fn(|i| g(i).0));
            let x = V(std::array::from_fn(|i| g(i).1));
            let r = y.atan2(x);
            for i in 0..LANES {
                let (yi, xi) = g(i);
                let want = yi.atan2(xi);
                w.add((yi, xi), r.0[i], want);
                // Signs (of zeros too) always agree with std.
                assert_eq!(
                    r.0[i].is_sign_negative(),
                    want.is_sign_negative(),
                    "atan2({yi:e}, {xi:e})"
                );
            }
        }
        w.check("atan2", 2.5e-16);
    }

    #[test]
    fn atan2_special_values() {
        let inf = f64::INFINITY;
        let cases = [
            (0.0, 0.0, 0.0),
            (-0.0, 0.0, -0.0),
            (0.0, -0.0, PI),
            (-0.0, -0.0, -PI),
            (0.0, -1.0, PI),
            (-0.0, -1.0, -PI),
            (0.0, 1.0, 0.0),
            (-0.0, 1.0, -0.0),
            (1.0, 0.0, FRAC_PI_2),
            (-1.0, -0.0, -FRAC_PI_2),
            (1.0, inf, 0.0),
            (-1.0, inf, -0.0),
            (1.0, -inf, PI),
            (-1.0, -inf, -PI),
            (inf, 1.0, FRAC_PI_2),
            (-inf, -1.0, -FRAC_PI_2),
            (inf, inf, FRAC_PI_4),
            (-inf, inf, -FRAC_PI_4),
            (inf, -inf, 3.0 * FRAC_PI_4),
            (-inf, -inf, -3.0 * FRAC_PI_4),
        ];
        for (y, x, want) in cases {
            let got = V::splat(y).atan2(V::splat(x)).0[0];
            assert!((got - want).abs() <= 4.5e-16, "atan2({y}, {x}) = {got}, want {want}");
            assert_eq!(
                got.is_sign_negative(),
                want.is_sign_negative(),
                "atan2({y}, {x}) = {got}"
            );
            assert!((got - y.atan2(x)).abs() <= 4.5e-16);
        }
        let nan = f64::NAN;
        let r = V([nan, 1.0, nan, 0.0]).atan2(V([1.0, nan, nan, nan]));
        assert!(r.is_nan().all(), "{r:?}");
        let r = V([nan, inf, 0.0, -0.0]).atan2(V([0.0, nan, -nan, nan]));
        assert!(r.is_nan().all(), "{r:?}");
    }

    fn asin_inputs() -> Vec<f64> {
        let mut xs: Vec<f64> = (-1_000_000..=1_000_000).map(|k| k as f64 * 1e-6).collect();
        let mut rng = Rng::new(4);
        xs.extend((0..200_000).map(|_| rng.range(-1.0, 1.0)));
        for k in 0..2_000 {
            let e = f64::EPSILON * 0.5 * k as f64; // 1 - k 2^-53
            for d in [
                e,
                k as f64 * 1e-12,
                k as f64 * 1e-9,
                10f64.powf(-16.0 + 14.0 * k as f64 / 2000.0),
            ] {
                xs.extend([1.0 - d, -(1.0 - d)]);
            }
        }
        for k in -1000..=1000 {
            let d = k as f64 * 1e-9;
            xs.extend([0.625 + d, -0.625 - d]);
        }
        xs.extend((0..50_000).map(|_| rng.log_uniform(-300.0, 0.0)));
        xs.extend([
            1.0,
            -1.0,
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            1e-300,
            0.5,
            -0.5,
            0.625,
            -0.625,
            1.0 - 1e-12,
            -1.0 + 1e-12,
        ]);
        xs
    }

    #[test]
    fn asin_acos_match_std() {
        let xs = asin_inputs();
        let (mut ws, mut wc) = (Worst::default(), Worst::default());
        chunks(&xs, |a, v| {
            let (s, c) = (v.asin(), v.acos());
            assert_eq!(bits(s), bits(v.asin_acos().0));
            assert_eq!(bits(c), bits(v.asin_acos().1));
            for (i, &x) in a.iter().enumerate() {
                ws.add((x, 0.0), s.0[i], x.asin());
                wc.add((x, 0.0), c.0[i], x.acos());
                assert_eq!(s.0[i].is_sign_negative(), x.is_sign_negative(), "asin({x:e})");
            }
        });
        ws.check("asin [-1,1]", 2.5e-16);
        wc.check("acos [-1,1]", 2.5e-16);
    }

    #[test]
    fn asin_acos_special_values() {
        let v = V([1.0, -1.0, 0.0, -0.0]);
        let (s, c) = (v.asin(), v.acos());
        assert_eq!(s.0, [FRAC_PI_2, -FRAC_PI_2, 0.0, -0.0]);
        assert_eq!(s.0[3].to_bits(), (-0.0f64).to_bits());
        assert_eq!(c.0, [0.0, PI, FRAC_PI_2, FRAC_PI_2]);
        // Tiny arguments: asin x = x exactly.
        let t = V([1e-300, -5e-324, 1e-20, -1e-10]);
        assert_eq!(t.asin(), t);
        // Outside [-1, 1] and NaN: NaN.
        let out = V([1.0 + f64::EPSILON, -1.0 - f64::EPSILON, 2.0, -1e300]);
        assert!(out.asin().is_nan().all() && out.acos().is_nan().all());
        let out = V([f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN]);
        assert!(out.asin().is_nan().all() && out.acos().is_nan().all());
    }

    /// The next `f64` towards +inf / -inf (finite `x`; `f64::next_up` needs Rust 1.86).
    fn next_up(x: f64) -> f64 {
        if x == 0.0 {
            f64::from_bits(1)
        } else if x > 0.0 {
            f64::from_bits(x.to_bits() + 1)
        } else {
            f64::from_bits(x.to_bits() - 1)
        }
    }
    fn next_down(x: f64) -> f64 {
        -next_up(-x)
    }

    fn rounding_inputs() -> Vec<f64> {
        let mut rng = Rng::new(5);
        let mut xs: Vec<f64> = (0..200_000).map(|_| rng.log_uniform(-20.0, 20.0)).collect();
        xs.extend((0..100_000).map(|_| rng.range(-100.0, 100.0)));
        // Exact halves and integers, and their neighbours.
        for k in -2000..=2000 {
            let h = k as f64 + 0.5;
            let i = k as f64;
            xs.extend([h, i, next_up(h), next_down(h), next_up(i), next_down(i)]);
        }
        let p52 = TWO_52;
        xs.extend([
            0.0,
            -0.0,
            0.3,
            -0.3,
            0.5,
            -0.5,
            next_down(0.5),
            -next_down(0.5),
            p52,
            -p52,
            p52 - 0.5,
            -(p52 - 0.5),
            p52 / 2.0 + 0.5,
            -(p52 / 2.0 + 0.5),
            p52 + 1.0,
            2.0 * p52,
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ]);
        xs
    }

    #[test]
    fn round_floor_ceil_match_std() {
        let xs = rounding_inputs();
        chunks(&xs, |a, v| {
            let (r, f, c) = (v.round(), v.floor(), v.ceil());
            for (i, &x) in a.iter().enumerate() {
                assert_eq!(
                    r.0[i].to_bits(),
                    x.round_ties_even().to_bits(),
                    "round({x:e}) = {:e}",
                    r.0[i]
                );
                assert_eq!(f.0[i].to_bits(), x.floor().to_bits(), "floor({x:e}) = {:e}", f.0[i]);
                assert_eq!(c.0[i].to_bits(), x.ceil().to_bits(), "ceil({x:e}) = {:e}", c.0[i]);
                if (x - x.trunc()).abs() != 0.5 {
                    assert_eq!(r.0[i].to_bits(), x.round().to_bits(), "round({x:e}) off a tie");
                }
            }
        });
        // Ties go to even, unlike f64::round.
        let h = V([0.5, 1.5, 2.5, -2.5]);
        assert_eq!(h.round().0, [0.0, 2.0, 2.0, -2.0]);
        assert_eq!(
            [0.5f64.round(), 1.5f64.round(), 2.5f64.round(), (-2.5f64).round()],
            [1.0, 2.0, 3.0, -3.0]
        );
        let n = V::splat(f64::NAN);
        assert!(n.round().is_nan().all() && n.floor().is_nan().all() && n.ceil().is_nan().all());
    }

    #[test]
    fn min_max_clamp_select_compare() {
        let nan = f64::NAN;
        let a = V([1.0, -2.0, nan, 3.0]);
        let b = V([2.0, -3.0, 5.0, nan]);
        assert_eq!(a.min(b).0, [1.0, -3.0, 5.0, 3.0]);
        assert_eq!(a.max(b).0, [2.0, -2.0, 5.0, 3.0]);
        for i in 0..LANES {
            assert_eq!(a.min(b).0[i], a.0[i].min(b.0[i]));
            assert_eq!(a.max(b).0[i], a.0[i].max(b.0[i]));
        }
        assert!(V::splat(nan).min(V::splat(nan)).is_nan().all());
        assert!(V::splat(nan).max(V::splat(nan)).is_nan().all());
        let mut rng = Rng::new(6);
        for _ in 0..10_000 {
            let x = V(std::array::from_fn(|_| rng.range(-10.0, 10.0)));
            let y = V(std::array::from_fn(|_| rng.range(-10.0, 10.0)));
            let (lo, hi) = (rng.range(-5.0, 0.0), rng.range(0.0, 5.0));
            let (mn, mx, cl) = (x.min(y), x.max(y), x.clamp(lo, hi));
            let sel = select(x.lt(y), x, y);
            assert_eq!(sel, mn);
            for i in 0..LANES {
                assert_eq!(mn.0[i], x.0[i].min(y.0[i]));
                assert_eq!(mx.0[i], x.0[i].max(y.0[i]));
                assert_eq!(cl.0[i], x.0[i].clamp(lo, hi));
                assert_eq!(x.lt(y).0[i], x.0[i] < y.0[i]);
                assert_eq!(x.le(y).0[i], x.0[i] <= y.0[i]);
                assert_eq!(x.gt(y).0[i], x.0[i] > y.0[i]);
                assert_eq!(x.ge(y).0[i], x.0[i] >= y.0[i]);
            }
        }
        let c = V([nan, -10.0, 10.0, 0.5]).clamp(-1.0, 1.0);
        assert!(c.0[0].is_nan());
        assert_eq!(&c.0[1..], &[-1.0, 1.0, 0.5]);
        // Comparisons with NaN are false; equal values.
        let e = V([1.0, nan, 0.0, -0.0]);
        let f = V([1.0, 1.0, -0.0, 2.0]);
        assert_eq!(e.lt(f).0, [false, false, false, true]);
        assert_eq!(e.le(f).0, [true, false, true, true]);
        assert_eq!(e.gt(f).0, [false, false, false, false]);
        assert_eq!(e.ge(f).0, [true, false, true, false]);
        assert_eq!(e.eq_lanes(f).0, [true, false, true, false]);
        assert_eq!(e.is_nan().0, [false, true, false, false]);
        assert_eq!(
            V([1.0, nan, f64::INFINITY, -f64::INFINITY]).is_finite().0,
            [true, false, false, false]
        );
        assert_eq!(
            V([1.0, nan, f64::INFINITY, -f64::INFINITY]).is_inf().0,
            [false, false, true, true]
        );
        assert_eq!(
            V([1.0, -0.0, 0.0, -1.0]).is_sign_negative().0,
            [false, true, false, true]
        );
        // select
        let m = M([true, false, false, true]);
        assert_eq!(select(m, V::splat(1.0), V::splat(2.0)).0, [1.0, 2.0, 2.0, 1.0]);
        assert_eq!(select(!m, V::splat(1.0), V::splat(2.0)).0, [2.0, 1.0, 1.0, 2.0]);
    }

    #[test]
    fn masks() {
        let m = M([true, false, true, false]);
        let n = M([true, true, false, false]);
        assert_eq!((m & n).0, [true, false, false, false]);
        assert_eq!((m | n).0, [true, true, true, false]);
        assert_eq!((m ^ n).0, [false, true, true, false]);
        assert_eq!((!m).0, [false, true, false, true]);
        assert!(m.any() && !m.all() && !m.none());
        assert!(M::splat(true).all() && M::splat(true).any() && !M::splat(true).none());
        assert!(!M::splat(false).any() && M::splat(false).none() && !M::splat(false).all());
        for k in 0..16u32 {
            let m = M(std::array::from_fn(|i| k >> i & 1 == 1));
            assert_eq!(m.any(), k != 0);
            assert_eq!(m.all(), k == 15);
            assert_eq!(m.none(), k == 0);
        }
    }

    #[test]
    fn arithmetic_and_nan() {
        let a = V([1.0, 2.0, -3.0, 4.0]);
        let b = V([0.5, -1.0, 2.0, 8.0]);
        assert_eq!((a + b).0, [1.5, 1.0, -1.0, 12.0]);
        assert_eq!((a - b).0, [0.5, 3.0, -5.0, -4.0]);
        assert_eq!((a * b).0, [0.5, -2.0, -6.0, 32.0]);
        assert_eq!((a / b).0, [2.0, -2.0, -1.5, 0.5]);
        assert_eq!((-a).0, [-1.0, -2.0, 3.0, -4.0]);
        assert_eq!((a + 1.0).0, [2.0, 3.0, -2.0, 5.0]);
        assert_eq!((a - 1.0).0, [0.0, 1.0, -4.0, 3.0]);
        assert_eq!((a * 2.0).0, [2.0, 4.0, -6.0, 8.0]);
        assert_eq!((a / 2.0).0, [0.5, 1.0, -1.5, 2.0]);
        assert_eq!((2.0 * a).0, [2.0, 4.0, -6.0, 8.0]);
        assert_eq!((1.0 - a).0, [0.0, -1.0, 4.0, -3.0]);
        assert_eq!((1.0 + a).0, [2.0, 3.0, -2.0, 5.0]);
        assert_eq!((4.0 / a).0, [4.0, 2.0, -4.0 / 3.0, 1.0]);
        let mut c = a;
        c += b;
        c -= V::splat(1.0);
        c *= b;
        c += 1.0;
        c -= 0.5;
        c *= 2.0;
        c /= V::splat(2.0);
        c /= 1.0;
        let want: [f64; LANES] = std::array::from_fn(|i| ((a.0[i] + b.0[i] - 1.0) * b.0[i] + 1.0 - 0.5) * 2.0 / 2.0);
        assert_eq!(c.0, want);
        assert_eq!(V::zero().0, [0.0; LANES]);
        assert_eq!(V::default(), V::zero());
        assert_eq!(a.lane(2), -3.0);
        assert_eq!(V([4.0, 2.25, 0.0, 1e-300]).sqrt().0, [2.0, 1.5, 0.0, 1e-150]);
        assert_eq!(V([-4.0, 2.25, -0.0, 0.0]).abs().0, [4.0, 2.25, 0.0, 0.0]);
        assert_eq!(V::splat(-0.0).abs().0[0].to_bits(), 0);
        // NaN in -> NaN out.
        let n = V([f64::NAN, 1.0, 2.0, 3.0]);
        for r in [n + 1.0, n - b, n * b, n / b, -n, 2.0 * n, 1.0 - n, n.sqrt(), n.abs()] {
            assert!(r.0[0].is_nan(), "{r:?}");
            assert!(!r.0[1].is_nan(), "{r:?}");
        }
        assert_eq!(
            V([-1.0, -1e-300, -0.0, 1.0]).sqrt().is_nan().0,
            [true, true, false, false]
        );
        assert!((V::zero() / V::zero()).is_nan().all());
        assert_eq!(std::mem::align_of::<V>(), 32);
        assert_eq!(std::mem::size_of::<V>(), 32);
    }

    /// Every function under test, on one block of lanes, returned as bits.
    #[inline(always)]
    fn everything(y: V, x: V) -> [[u64; LANES]; 10] {
        let (s, c) = x.sin_cos();
        [
            bits(s),
            bits(c),
            bits(y.atan2(x)),
            bits(y.clamp(-1.0, 1.0).asin()),
            bits(y.clamp(-1.0, 1.0).acos()),
            bits((x * 100.0).round()),
            bits((x * 100.0).floor()),
            bits((x * 100.0).ceil()),
            bits(y.min(x) + y.max(x).sqrt()),
            bits((x * y + 1.0) / (y - x)),
        ]
    }

    #[inline(never)]
    fn everything_plain(ys: &[V], xs: &[V]) -> Vec<[[u64; LANES]; 10]> {
        ys.iter().zip(xs).map(|(&y, &x)| everything(y, x)).collect()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn everything_avx2(ys: &[V], xs: &[V]) -> Vec<[[u64; LANES]; 10]> {
        ys.iter().zip(xs).map(|(&y, &x)| everything(y, x)).collect()
    }

    #[test]
    fn identical_with_avx2_fma() {
        let mut rng = Rng::new(7);
        let mut ys = Vec::new();
        let mut xs = Vec::new();
        for k in 0..2_000 {
            let scale = [1.0, 1e-3, 50.0, 1e4][k % 4];
            ys.push(V(std::array::from_fn(|_| {
                rng.range(-1.2, 1.2) * if k % 3 == 0 { scale } else { 1.0 }
            })));
            xs.push(V(std::array::from_fn(|_| rng.range(-1.0, 1.0) * scale)));
        }
        ys.push(V([0.0, -0.0, f64::INFINITY, f64::NAN]));
        xs.push(V([-0.0, 0.0, f64::NEG_INFINITY, 1.0]));
        let plain = everything_plain(&ys, &xs);
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                let fast = unsafe { everything_avx2(&ys, &xs) };
                assert_eq!(plain.len(), fast.len());
                // Bit for bit; of NaNs only NaN-ness is compared (x86 may propagate either
                // operand's payload when both are NaN, and SSE and AVX order operands differently).
                let nan = |b: u64| f64::from_bits(b).is_nan();
                for (k, (p, f)) in plain.iter().zip(&fast).enumerate() {
                    for (pf, ff) in p.iter().zip(f) {
                        for (&pb, &fb) in pf.iter().zip(ff) {
                            assert!(
                                pb == fb || (nan(pb) && nan(fb)),
                                "block {k}: y {:?} x {:?}",
                                ys[k],
                                xs[k]
                            );
                        }
                    }
                }
                println!("avx2,fma and plain builds agree bit for bit on {} blocks", plain.len());
            } else {
                println!("no avx2+fma on this CPU: bit-identity check skipped");
            }
        }
        // Lane results equal the same function applied to each lane alone (no cross-lane mixing).
        for (k, block) in plain.iter().enumerate().take(64) {
            for (i, (&y, &x)) in ys[k].0.iter().zip(&xs[k].0).enumerate() {
                let one = everything(V::splat(y), V::splat(x));
                for (f, (row, lanes)) in one.iter().zip(block).enumerate() {
                    assert_eq!(row[0], lanes[i], "block {k} lane {i} function {f}");
                }
            }
        }
    }
}
