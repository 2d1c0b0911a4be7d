//! Curves for the free degrees of freedom (docs/method.md §13): the rotation about the lamp axis,
//! the distance from the lamp and robot 1's rail, each as its line (or constant) plus a smooth
//! curve on the leg's normalised facility time `s = tau / T` (`T` the leg's facility duration):
//!
//! * rotation `beta(tau) = x1 + x2 tau + sum_k b_k phi_k(s)` [rad];
//! * distance `d(tau) = d(x3) + sum_k e_k phi_k(s)` [m], so `p_T(tau) = p_L - d(tau) s_F`;
//! * rail `rail(tau) = r0 + sum_k c_k psi_k(s)` [m] (r0 the leg's planned rail position).
//!
//! Basis of the rotation and the distance: the K interior Bernstein polynomials of degree
//! `n = K + 1`,
//! `phi_k(s) = C(n, k) s^k (1 - s)^(n - k)`, `k = 1..K`. Why these:
//! * they vanish at both ends of the leg, so a curve never duplicates the line's offset and
//!   slope (`x1`, `x2`; `x3`): the decision has no redundant direction, and the leg starts
//!   and ends at its line's distance (the exposure reference `d_ref = d(x3)` is the distance
//!   at both ends);
//! * together with the line they span every polynomial of degree `K + 1`, which is smooth
//!   (C-infinity, so joint speeds and accelerations stay continuous);
//! * they are non-negative and sum with the two end polynomials to one, so a curve lies within
//!   the hull of `{0, c_1, ..., c_K, 0}`: a coefficient is a bound on its excursion;
//! * derivatives are Bernstein sums of lower degree, exact and cheap.
//!
//! Basis of the rail: all K Bernstein polynomials of degree `K - 1`, `psi_k = B_k^(K-1)`,
//! `k = 0..K-1`. The planned rail position r0 comes from a handful of candidates
//! ([`crate::plan`]), so a constant offset (K = 1) and a slope (K = 2) are freedoms of their own
//! here, unlike x1, x2 and x3, which the SQP already moves. The rail reaches its first position
//! from r0 at park during the approach (a rest-to-rest move of a coordinated axis).
//!
//! For small K (up to [`K_MAX`] = 8) the Bernstein form is well conditioned; a curve with K = 0
//! is the line, and every product is then what the lines alone give (held by a test).
//!
//! Leg rows: a curve adds rows of its own, over the leg's samples, all `g <= 0`:
//! `curves.distance.min`/`.max` (d within `[d_min, d_max]` at every sample),
//! `curves.exposure` (the exposure ratio `(max d / min d)^2` over the leg against
//! `[lamp] max_exposure_ratio`), `rail.position.min`/`.max` (within `[0, travel]`),
//! `rail.speed` and `rail.acceleration` (against `[motion] rail_max_speed`,
//! `rail_max_acceleration`; per facility second). Units: m, rad, s.

use crate::facility::Facility;
use serde::{Deserialize, Serialize};

/// Largest number of coefficients per curve.
pub const K_MAX: usize = 8;

/// A bad curve setting: a `--curve-dofs` list, a coefficient count, or the curves a file holds
/// (the caller names the flag or the file).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    /// A word of a DOF list that names no DOF.
    #[error("unknown DOF `{word}` (expected rotation, distance, rail or all)")]
    UnknownDof { word: String },
    /// A DOF list naming none.
    #[error("no DOF named (expected rotation, distance, rail or all)")]
    NoDof,
    /// Coefficients per curve outside `1..=K_MAX`.
    #[error("{k} coefficients per curve: expected 1 to {K_MAX}")]
    Coefficients { k: usize },
    /// A duration that is not a positive number of seconds.
    #[error("curves.duration = {duration}: expected a positive number of seconds")]
    Duration { duration: f64 },
    /// More than `K_MAX` coefficients for one DOF.
    #[error("curves.{dof}: {count} coefficients, at most {K_MAX}")]
    TooMany { dof: &'static str, count: usize },
    /// A coefficient that is not finite.
    #[error("curves.{dof}: coefficient {value} is not a finite number")]
    NotFinite { dof: &'static str, value: f64 },
}

/// Which free DOFs follow a curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CurveDofs {
    pub rotation: bool,
    pub distance: bool,
    pub rail: bool,
}

impl CurveDofs {
    pub const ALL: CurveDofs = CurveDofs {
        rotation: true,
        distance: true,
        rail: true,
    };

    /// Parse a comma-separated list of `rotation`, `distance`, `rail` (or `all`).
    pub fn parse(text: &str) -> Result<Self, CurveError> {
        let mut d = CurveDofs {
            rotation: false,
            distance: false,
            rail: false,
        };
        for w in text.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            match w {
                "all" => d = Self::ALL,
                "rotation" | "beta" => d.rotation = true,
                "distance" | "d" => d.distance = true,
                "rail" => d.rail = true,
                other => {
                    return Err(CurveError::UnknownDof {
                        word: other.to_string(),
                    })
                }
            }
        }
        if !(d.rotation || d.distance || d.rail) {
            return Err(CurveError::NoDof);
        }
        Ok(d)
    }

    /// The names of the DOFs on, comma-separated.
    pub fn label(&self) -> String {
        let mut v = Vec::new();
        if self.rotation {
            v.push("rotation");
        }
        if self.distance {
            v.push("distance");
        }
        if self.rail {
            v.push("rail");
        }
        v.join(",")
    }
}

/// What the curve refinement adds: K coefficients for each DOF that is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CurveSpec {
    /// Coefficients per curve, 1..=[`K_MAX`].
    pub k: usize,
    pub dofs: CurveDofs,
}

impl CurveSpec {
    pub fn new(k: usize, dofs: CurveDofs) -> Result<Self, CurveError> {
        if k == 0 || k > K_MAX {
            return Err(CurveError::Coefficients { k });
        }
        Ok(Self { k, dofs })
    }

    /// The number of curve coefficients in the decision.
    pub fn len(&self) -> usize {
        self.k * (self.dofs.rotation as usize + self.dofs.distance as usize + self.dofs.rail as usize)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Curves of this spec with the coefficients `c` (rotation, then distance, then rail, K
    /// each, for the DOFs on) on a leg of facility duration `duration` [s].
    pub fn curves(&self, duration: f64, c: &[f64]) -> Curves {
        let mut it = c.iter().copied();
        let mut take = |on: bool| -> Vec<f64> {
            if on {
                (0..self.k).map(|_| it.next().unwrap_or(0.0)).collect()
            } else {
                Vec::new()
            }
        };
        let rotation = take(self.dofs.rotation);
        let distance = take(self.dofs.distance);
        let rail = take(self.dofs.rail);
        Curves {
            duration,
            rotation,
            distance,
            rail,
        }
    }

    /// Bounds on the coefficients (a generous box; the leg rows carry the real limits):
    /// rotation `±pi` rad, distance `±(d_max - d_min)`, rail `±travel`.
    pub fn bounds(&self, fac: &Facility) -> (Vec<f64>, Vec<f64>) {
        let span = (fac.target_distance[1] - fac.target_distance[0]).abs().max(1e-3);
        let travel = fac.rail.travel.abs().max(1e-3);
        let mut lo = Vec::new();
        let mut hi = Vec::new();
        for (on, b) in [
            (self.dofs.rotation, std::f64::consts::PI),
            (self.dofs.distance, span),
            (self.dofs.rail, travel),
        ] {
            if on {
                lo.extend(std::iter::repeat_n(-b, self.k));
                hi.extend(std::iter::repeat_n(b, self.k));
            }
        }
        (lo, hi)
    }
}

/// The curve coefficients of one leg (an empty vector: that DOF follows its line).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curves {
    /// Facility duration `T` of the leg the curves are defined on [s] (`s = tau / T`).
    pub duration: f64,
    /// `b_k` [rad].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rotation: Vec<f64>,
    /// `e_k` [m].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub distance: Vec<f64>,
    /// `c_k` [m].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rail: Vec<f64>,
}

impl Curves {
    /// No curve at all (the lines).
    pub fn is_lines(&self) -> bool {
        self.rotation.is_empty() && self.distance.is_empty() && self.rail.is_empty()
    }

    /// Check what a file may hold: a positive duration, at most [`K_MAX`] finite coefficients.
    pub fn check(&self) -> Result<(), CurveError> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(CurveError::Duration {
                duration: self.duration,
            });
        }
        for (dof, c) in [
            ("rotation", &self.rotation),
            ("distance", &self.distance),
            ("rail", &self.rail),
        ] {
            if c.len() > K_MAX {
                return Err(CurveError::TooMany { dof, count: c.len() });
            }
            if let Some(&value) = c.iter().find(|v| !v.is_finite()) {
                return Err(CurveError::NotFinite { dof, value });
            }
        }
        Ok(())
    }

    /// The compact form the mapping evaluates.
    pub fn eval_form(&self) -> CurveEval {
        let mut e = CurveEval {
            duration: self.duration,
            ..CurveEval::default()
        };
        for (i, c) in [&self.rotation, &self.distance, &self.rail].into_iter().enumerate() {
            let n = c.len().min(K_MAX);
            e.k[i] = n;
            e.c[i][..n].copy_from_slice(&c[..n]);
        }
        e
    }
}

/// [`Curves`] in fixed arrays (`Copy`), for the mapping's inner loops.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurveEval {
    pub duration: f64,
    /// Coefficients in use per DOF (rotation, distance, rail).
    pub k: [usize; 3],
    pub c: [[f64; K_MAX]; 3],
}

/// Index of a DOF in [`CurveEval`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    Rotation = 0,
    Distance = 1,
    Rail = 2,
}

impl CurveEval {
    /// Whether DOF `dof` follows a curve.
    #[inline]
    pub fn on(&self, dof: Dof) -> bool {
        self.k[dof as usize] > 0
    }

    /// The curve term of `dof` at facility time `tau`: value, and its first and second
    /// derivatives per facility second.
    pub fn at(&self, dof: Dof, tau: f64) -> [f64; 3] {
        let i = dof as usize;
        let k = self.k[i];
        if k == 0 {
            return [0.0; 3];
        }
        let t = self.duration;
        let c = &self.c[i][..k];
        let [v, d1, d2] = match dof {
            Dof::Rail => bernstein_full(c, tau / t),
            _ => bernstein_interior(c, tau / t),
        };
        [v, d1 / t, d2 / (t * t)]
    }
}

/// Binomial coefficient C(n, i) as f64 (small n).
fn binom(n: usize, i: usize) -> f64 {
    if i > n {
        return 0.0;
    }
    let mut r = 1.0;
    for j in 0..i {
        r = r * (n - j) as f64 / (j + 1) as f64;
    }
    r
}

/// Bernstein polynomial `B_i^n(s)` (zero for `i` outside `0..=n`).
fn bern(n: isize, i: isize, s: f64) -> f64 {
    if n < 0 || i < 0 || i > n {
        return 0.0;
    }
    let (n, i) = (n as usize, i as usize);
    binom(n, i) * s.powi(i as i32) * (1.0 - s).powi((n - i) as i32)
}

/// `sum_k c_k phi_k(s)` with `phi_k = B_k^(K+1)`, `k = 1..K` (`K = c.len()`), and its first and
/// second derivatives in `s`: `d/ds B_i^n = n (B_(i-1)^(n-1) - B_i^(n-1))`, and again.
pub fn bernstein_interior(c: &[f64], s: f64) -> [f64; 3] {
    let n = c.len() as isize + 1;
    let nf = n as f64;
    let mut out = [0.0; 3];
    for (j, &ck) in c.iter().enumerate() {
        let i = j as isize + 1;
        out[0] += ck * bern(n, i, s);
        out[1] += ck * nf * (bern(n - 1, i - 1, s) - bern(n - 1, i, s));
        out[2] += ck * nf * (nf - 1.0) * (bern(n - 2, i - 2, s) - 2.0 * bern(n - 2, i - 1, s) + bern(n - 2, i, s));
    }
    out
}

/// `sum_k c_k B_k^(K-1)(s)`, `k = 0..K-1` (`K = c.len()`), and its first and second
/// derivatives in `s`.
pub fn bernstein_full(c: &[f64], s: f64) -> [f64; 3] {
    let n = c.len() as isize - 1;
    let nf = n as f64;
    let mut out = [0.0; 3];
    for (j, &ck) in c.iter().enumerate() {
        let i = j as isize;
        out[0] += ck * bern(n, i, s);
        if n >= 1 {
            out[1] += ck * nf * (bern(n - 1, i - 1, s) - bern(n - 1, i, s));
        }
        if n >= 2 {
            out[2] += ck * nf * (nf - 1.0) * (bern(n - 2, i - 2, s) - 2.0 * bern(n - 2, i - 1, s) + bern(n - 2, i, s));
        }
    }
    out
}

/// One leg-level row of the curves: its name and value (`g <= 0` holds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LegRow {
    pub name: &'static str,
    pub value: f64,
}

/// The exposure factor `(d / d_ref)^2` of a frame taken at lamp distance `d`: the exposure
/// that gives the image the brightness it has at the reference distance `d_ref`.
pub fn exposure_factor(d: f64, d_ref: f64) -> f64 {
    (d / d_ref).powi(2)
}

/// The leg rows of `curves` over the facility times `tau` of the samples in use, for the
/// distance `d(x3) = d_ref` of the line and robot 1's planned rail position `fac.rail.position`.
/// Only the rows of the DOFs on are returned (none for the lines).
pub fn leg_rows(ce: &CurveEval, fac: &Facility, d_ref: f64, tau: &[f64]) -> Vec<LegRow> {
    let mut rows = Vec::new();
    if ce.on(Dof::Distance) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &t in tau {
            let d = d_ref + ce.at(Dof::Distance, t)[0];
            lo = lo.min(d);
            hi = hi.max(d);
        }
        rows.push(LegRow {
            name: "curves.distance.min",
            value: fac.target_distance[0] - lo,
        });
        rows.push(LegRow {
            name: "curves.distance.max",
            value: hi - fac.target_distance[1],
        });
        // Include the reference (both ends of the leg are at d_ref).
        let (lo, hi) = (lo.min(d_ref), hi.max(d_ref));
        let ratio = if lo > 0.0 { (hi / lo).powi(2) } else { f64::INFINITY };
        rows.push(LegRow {
            name: "curves.exposure",
            value: ratio - fac.lamp.max_exposure_ratio,
        });
    }
    if ce.on(Dof::Rail) {
        let r0 = fac.rail.position;
        let (mut lo, mut hi, mut v, mut a) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
        for &t in tau {
            let [p, dp, ddp] = ce.at(Dof::Rail, t);
            lo = lo.min(r0 + p);
            hi = hi.max(r0 + p);
            v = v.max(dp.abs());
            a = a.max(ddp.abs());
        }
        rows.push(LegRow {
            name: "rail.position.min",
            value: -lo,
        });
        rows.push(LegRow {
            name: "rail.position.max",
            value: hi - fac.rail.travel,
        });
        rows.push(LegRow {
            name: "rail.speed",
            value: v - fac.motion.rail_max_speed,
        });
        rows.push(LegRow {
            name: "rail.acceleration",
            value: a - fac.motion.rail_max_acceleration,
        });
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interior_basis_vanishes_at_both_ends_and_with_the_end_polynomials_sums_to_one() {
        for k in 1..=K_MAX {
            let n = k as isize + 1;
            for &s in &[0.0, 1.0] {
                for i in 1..=k {
                    let mut c = vec![0.0; k];
                    c[i - 1] = 1.0;
                    assert!(bernstein_interior(&c, s)[0].abs() < 1e-15);
                }
            }
            for j in 0..=10 {
                let s = j as f64 / 10.0;
                let sum: f64 = (0..=n).map(|i| bern(n, i, s)).sum();
                assert!((sum - 1.0).abs() < 1e-13, "K={k} s={s}: {sum}");
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let c = [0.3, -0.7, 1.1, 0.2];
        let h = 1e-5;
        for j in 1..10 {
            let s = j as f64 / 10.0;
            let [_, d1, d2] = bernstein_interior(&c, s);
            let f = |s| bernstein_interior(&c, s)[0];
            let fd1 = (f(s + h) - f(s - h)) / (2.0 * h);
            let fd2 = (f(s + h) - 2.0 * f(s) + f(s - h)) / (h * h);
            assert!((d1 - fd1).abs() < 1e-8, "{d1} {fd1}");
            assert!((d2 - fd2).abs() < 1e-4, "{d2} {fd2}");
        }
    }

    #[test]
    fn time_derivatives_scale_with_the_duration() {
        let curves = Curves {
            duration: 20.0,
            rail: vec![0.4, -0.1],
            ..Curves::default()
        };
        let ce = curves.eval_form();
        let h = 1e-4;
        let tau = 7.0;
        let [_, v, a] = ce.at(Dof::Rail, tau);
        let p = |t| ce.at(Dof::Rail, t)[0];
        assert!((v - (p(tau + h) - p(tau - h)) / (2.0 * h)).abs() < 1e-9);
        assert!((a - (p(tau + h) - 2.0 * p(tau) + p(tau - h)) / (h * h)).abs() < 1e-5);
        assert_eq!(ce.at(Dof::Rotation, tau), [0.0; 3]);
    }

    #[test]
    fn the_rail_basis_spans_constants_and_slopes() {
        assert_eq!(bernstein_full(&[0.3], 0.7), [0.3, 0.0, 0.0]);
        // B_0^1 = 1 - s, B_1^1 = s: c0 (1 - s) + c1 s.
        let [v, d1, d2] = bernstein_full(&[0.2, 1.0], 0.25);
        assert!((v - 0.4).abs() < 1e-15 && (d1 - 0.8).abs() < 1e-15 && d2 == 0.0);
        let c = [0.1, -0.4, 0.9, 0.3];
        let h = 1e-5;
        let f = |s| bernstein_full(&c, s)[0];
        let [_, d1, d2] = bernstein_full(&c, 0.4);
        assert!((d1 - (f(0.4 + h) - f(0.4 - h)) / (2.0 * h)).abs() < 1e-8);
        assert!((d2 - (f(0.4 + h) - 2.0 * f(0.4) + f(0.4 - h)) / (h * h)).abs() < 1e-4);
        assert!((f(0.0) - 0.1).abs() < 1e-15 && (f(1.0) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn the_curve_stays_in_the_hull_of_its_coefficients() {
        let c = [0.5, -0.25, 0.75];
        for j in 0..=100 {
            let v = bernstein_interior(&c, j as f64 / 100.0)[0];
            assert!((-0.25..=0.75).contains(&v), "{v}");
        }
    }

    #[test]
    fn dofs_parse_and_name_themselves() {
        assert_eq!(CurveDofs::parse("all").unwrap(), CurveDofs::ALL);
        let d = CurveDofs::parse("rotation,rail").unwrap();
        assert!(d.rotation && d.rail && !d.distance);
        assert_eq!(d.label(), "rotation,rail");
        assert_eq!(
            CurveDofs::parse("tilt").unwrap_err().to_string(),
            "unknown DOF `tilt` (expected rotation, distance, rail or all)"
        );
        assert_eq!(
            CurveDofs::parse(" , ").unwrap_err().to_string(),
            "no DOF named (expected rotation, distance, rail or all)"
        );
        assert_eq!(
            CurveSpec::new(9, d).unwrap_err().to_string(),
            "9 coefficients per curve: expected 1 to 8"
        );
        assert!(CurveSpec::new(0, d).is_err() && CurveSpec::new(K_MAX + 1, d).is_err());
        let spec = CurveSpec::new(3, d).unwrap();
        assert_eq!(spec.len(), 6);
        let cv = spec.curves(10.0, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(cv.rotation, vec![1.0, 2.0, 3.0]);
        assert!(cv.distance.is_empty());
        assert_eq!(cv.rail, vec![4.0, 5.0, 6.0]);
    }

    #[test]
    fn bad_curves_are_refused_with_their_field() {
        let mut c = Curves {
            duration: 0.0,
            ..Curves::default()
        };
        assert_eq!(
            c.check().unwrap_err().to_string(),
            "curves.duration = 0: expected a positive number of seconds"
        );
        c.duration = 5.0;
        c.distance = vec![f64::NAN];
        assert_eq!(
            c.check().unwrap_err().to_string(),
            "curves.distance: coefficient NaN is not a finite number"
        );
        c.distance = vec![0.0; K_MAX + 1];
        assert_eq!(
            c.check().unwrap_err().to_string(),
            "curves.distance: 9 coefficients, at most 8"
        );
    }
}
