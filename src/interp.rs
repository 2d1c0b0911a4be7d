//! The controller's interpolation, written once for the verdict, the run planner and the
//! rehearsal (docs/method.md §14): per-axis polynomials `q(s) = sum c_i s^i` in a segment's local
//! time `s` [s], the quintic (and cubic) Hermite segment that ros2_controllers'
//! joint_trajectory_controller builds between two waypoints, the waypoint accelerations the
//! export writes (finite differences of the IVK velocities), and the exact peaks of a segment's
//! acceleration and jerk.
//!
//! Units: rad (or m for the rail), s; velocities per second, accelerations per second squared.

use crate::kinematics::Joints;

/// `q(s) = sum c_i s^i` on `[0, dur]` [rad or m, s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly {
    pub c: [f64; 6],
    pub dur: f64,
}

impl Poly {
    /// Position, velocity, acceleration and jerk at `s`.
    pub fn eval(&self, s: f64) -> [f64; 4] {
        let c = &self.c;
        let q = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
        let v = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
        let a = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
        let j = 6.0 * c[3] + s * (24.0 * c[4] + s * 60.0 * c[5]);
        [q, v, a, j]
    }

    /// Minimum-jerk rest-to-rest quintic from `q0` to `q1` in `t` seconds.
    pub fn rest_to_rest(q0: f64, q1: f64, t: f64) -> Poly {
        let d = q1 - q0;
        Poly {
            c: [
                q0,
                0.0,
                0.0,
                10.0 * d / t.powi(3),
                -15.0 * d / t.powi(4),
                6.0 * d / t.powi(5),
            ],
            dur: t,
        }
    }

    /// Lead-in: rest at `s = 0` (position free) to `(qm, vm, am)` at `s = t` (module doc).
    pub fn lead_in(qm: f64, vm: f64, am: f64, t: f64) -> Poly {
        let c2 = (3.0 * vm - am * t) / (t * t);
        let c3 = (am * t - 2.0 * vm) / (t * t * t);
        let q0 = qm - (c2 * t.powi(3) / 3.0 + c3 * t.powi(4) / 4.0);
        Poly {
            c: [q0, 0.0, 0.0, c2 / 3.0, c3 / 4.0, 0.0],
            dur: t,
        }
    }

    /// Lead-out: `(qe, ve, ae)` at `s = 0` to rest at `s = t` (the mirror of [`Poly::lead_in`]).
    pub fn lead_out(qe: f64, ve: f64, ae: f64, t: f64) -> Poly {
        let c3 = -(ve + 2.0 * ae * t / 3.0) / (t * t);
        let c4 = (2.0 * ve + ae * t) / (4.0 * t.powi(3));
        Poly {
            c: [qe, ve, 0.5 * ae, c3, c4, 0.0],
            dur: t,
        }
    }

    /// Peak |velocity|, |acceleration| and |jerk| over `[0, dur]`: exact for the quartics
    /// (acceleration quadratic, jerk linear) and, for a quintic, from the ends, the critical
    /// points of the acceleration and 64 interior samples of the velocity.
    pub fn peaks(&self) -> [f64; 3] {
        let mut pk = [0.0f64; 3];
        let mut take = |s: f64| {
            if (0.0..=self.dur).contains(&s) {
                let e = self.eval(s);
                for i in 0..3 {
                    pk[i] = pk[i].max(e[i + 1].abs());
                }
            }
        };
        take(0.0);
        take(self.dur);
        // Acceleration extrema: roots of the jerk 6 c3 + 24 c4 s + 60 c5 s^2.
        let (a, b, c) = (60.0 * self.c[5], 24.0 * self.c[4], 6.0 * self.c[3]);
        if a.abs() > 0.0 {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                take((-b + disc.sqrt()) / (2.0 * a));
                take((-b - disc.sqrt()) / (2.0 * a));
            }
        } else if b != 0.0 {
            take(-c / b);
        }
        // Jerk extremum of a quintic: the root of the snap 24 c4 + 120 c5 s.
        if self.c[5] != 0.0 {
            take(-self.c[4] / (5.0 * self.c[5]));
        }
        // Velocity extrema: roots of the acceleration (a quartic's is quadratic).
        let (a, b, c) = (12.0 * self.c[4], 6.0 * self.c[3], 2.0 * self.c[2]);
        if self.c[5] == 0.0 && a != 0.0 {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                take((-b + disc.sqrt()) / (2.0 * a));
                take((-b - disc.sqrt()) / (2.0 * a));
            }
        } else if self.c[5] == 0.0 && b != 0.0 {
            take(-c / b);
        }
        for i in 1..64 {
            take(self.dur * i as f64 / 64.0);
        }
        pk
    }
}

/// Hermite coefficients of one axis on one segment (quintic with accelerations, else cubic).
pub fn hermite(p0: [f64; 3], p1: [f64; 3], h: f64, quintic: bool) -> Poly {
    let ([x0, v0, a0], [x1, v1, a1]) = (p0, p1);
    let dp = x1 - x0;
    let c = if quintic {
        [
            x0,
            v0,
            0.5 * a0,
            (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h * h) / (2.0 * h.powi(3)),
            (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h * h) / (2.0 * h.powi(4)),
            (12.0 * dp - 6.0 * (v1 + v0) * h - (a0 - a1) * h * h) / (2.0 * h.powi(5)),
        ]
    } else {
        [
            x0,
            v0,
            (3.0 * dp - (2.0 * v0 + v1) * h) / (h * h),
            (-2.0 * dp + (v0 + v1) * h) / h.powi(3),
            0.0,
            0.0,
        ]
    };
    Poly { c, dur: h }
}

/// Accelerations of the mapped samples [rad/s^2]: finite differences of the IVK velocities,
/// central (non-uniform steps) inside, second-order one-sided at both ends.
pub fn mapped_accelerations(t: &[f64], v: &[Joints]) -> Vec<Joints> {
    let n = t.len();
    let mut a = vec![[0.0; 6]; n];
    if n < 3 {
        if n == 2 {
            let d = std::array::from_fn(|j| (v[1][j] - v[0][j]) / (t[1] - t[0]));
            a = vec![d, d];
        }
        return a;
    }
    for (k, ak) in a.iter_mut().enumerate() {
        let (m, [w0, w1, w2]) = derivative_stencil(t, k);
        for j in 0..6 {
            ak[j] = w0 * v[m - 1][j] + w1 * v[m][j] + w2 * v[m + 1][j];
        }
    }
    a
}

/// The three-point stencil of the derivative at sample `k` of values at times `t` (at least 3,
/// non-uniform steps): the centre `m` (`k`, shifted inwards at the ends) and the weights of
/// samples `m - 1`, `m`, `m + 1` (the derivative of the Lagrange interpolant through them at
/// `t[k]`; central inside, second-order one-sided at both ends).
pub fn derivative_stencil(t: &[f64], k: usize) -> (usize, [f64; 3]) {
    let m = k.clamp(1, t.len() - 2);
    let (t0, t1, t2) = (t[m - 1], t[m], t[m + 1]);
    let x = t[k];
    let w0 = (2.0 * x - t1 - t2) / ((t0 - t1) * (t0 - t2));
    let w1 = (2.0 * x - t0 - t2) / ((t1 - t0) * (t1 - t2));
    let w2 = (2.0 * x - t0 - t1) / ((t2 - t0) * (t2 - t1));
    (m, [w0, w1, w2])
}

impl Poly {
    /// Peak |acceleration| and |jerk| over `[0, dur]`, exact for degree <= 5: the acceleration's
    /// extrema lie at the ends or at the roots of the jerk (a quadratic), the jerk's at the ends
    /// or at the root of the snap (linear). No sampling, so the verdict and the rehearsal get the
    /// same bits from the same segment.
    pub fn acc_jerk_peaks(&self) -> [f64; 2] {
        let c = &self.c;
        let acc = |s: f64| 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
        let jerk = |s: f64| 6.0 * c[3] + s * (24.0 * c[4] + s * 60.0 * c[5]);
        let inside = |s: f64| s > 0.0 && s < self.dur;
        let mut pa = acc(0.0).abs().max(acc(self.dur).abs());
        let mut pj = jerk(0.0).abs().max(jerk(self.dur).abs());
        let (a, b, k) = (60.0 * c[5], 24.0 * c[4], 6.0 * c[3]);
        if a != 0.0 {
            let disc = b * b - 4.0 * a * k;
            if disc >= 0.0 {
                let r = disc.sqrt();
                for s in [(-b + r) / (2.0 * a), (-b - r) / (2.0 * a)] {
                    if inside(s) {
                        pa = pa.max(acc(s).abs());
                    }
                }
            }
            let s = -b / (2.0 * a);
            if inside(s) {
                pj = pj.max(jerk(s).abs());
            }
        } else if b != 0.0 {
            let s = -k / b;
            if inside(s) {
                pa = pa.max(acc(s).abs());
            }
        }
        [pa, pj]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acc_jerk_peaks_match_a_dense_scan() {
        // A quintic Hermite segment with an interior acceleration extremum and a jerk vertex.
        let p = hermite([0.1, 0.3, -0.2], [0.4, -0.1, 0.5], 1.3, true);
        let [pa, pj] = p.acc_jerk_peaks();
        let (mut sa, mut sj) = (0.0f64, 0.0f64);
        for i in 0..=100_000 {
            let e = p.eval(p.dur * i as f64 / 100_000.0);
            sa = sa.max(e[2].abs());
            sj = sj.max(e[3].abs());
        }
        assert!(
            pa >= sa && pa - sa < crate::tolerance::RELATIVE * pa.max(1.0),
            "acc {pa} vs scan {sa}"
        );
        assert!(
            pj >= sj && pj - sj < crate::tolerance::RELATIVE * pj.max(1.0),
            "jerk {pj} vs scan {sj}"
        );
        // And what Poly::peaks finds (acceleration and jerk exact there too).
        let [_, a2, j2] = p.peaks();
        assert!((a2 - pa).abs() < 1e-12 && (j2 - pj).abs() < 1e-12);
    }
}
