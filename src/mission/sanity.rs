//! The units and geometry check of a mission, run before anything else (issue 39): a mission
//! written in km instead of m, with a swapped column or relative to the wrong centre reads as
//! valid numbers, and without this check it is mapped into nonsense (a camera inside the
//! target, a manoeuvre cut that vanishes) with a diagnosis that never says "units".
//!
//! Every finding names the sample (0-based index, its time `t` [s]; the caller adds the file's
//! line where it has one) and the likely cause. Checks, in the mission frame N, SI units:
//!
//! - **Camera inside the target body** ([`inside_body`]): with the body's semi-axes `(a, b, c)`
//!   [m] along T's axes, the camera at `r_T = C_NT^T r` is inside when
//!   `(x/a)^2 + (y/b)^2 + (z/c)^2 < 1`. An error when the body is the mission's own (its file or
//!   `--body`), a warning when it is only the facility's mockup standing in for a body the
//!   mission does not name. The hint says whether `1000 r` (r written in km) lies outside it.
//! - **Ranges outside a proximity mission** ([`ranges_and_speeds`]): the largest `|r|` above
//!   [`PROXIMITY_MAX_RANGE`] (the camera is not near its target: r in mm, or relative to the
//!   Sun or a planet); without a body to compare with, every `|r|` below
//!   [`UNNAMED_BODY_MIN_RANGE`] (r in km). Warnings.
//! - **Speeds outside a proximity mission**: the largest `|v|` above [`PROXIMITY_MAX_SPEED`]
//!   (v in mm/s, or another object's velocity). A warning.
//! - **Velocities that do not follow the positions** ([`velocity_consistency`]): the median over
//!   the interior samples of `|dr/dt| / |v|` (central differences) outside
//!   [[`CONSISTENT_RATIO`]^-1, `CONSISTENT_RATIO`], with the factor named (1000: r in m, v in
//!   km/s; 1/1000: r in km, v in m/s; 60: t in minutes), or the median cosine between `dr/dt`
//!   and `v` below [`CONSISTENT_COSINE`] (a swapped column, or v in another frame). A warning.
//! - **A body-to-range ratio that makes every dL hopeless** ([`scale_window`]): per leg, the
//!   camera–mockup clearance needs `dL >= (m_r + rho_c) / min_k(|r_k| - a_max)` (the linear
//!   bound of [`crate::diagnose`]) and both payloads inside the cage need
//!   `dL <= D / max_k |r_k|` (D the cage's diagonal [m]); when the lower bound exceeds the upper
//!   one on every leg no length scale maps the mission. A warning (the planner's verdicts are
//!   the data; this says why before it runs).

use super::Sample;

/// Largest camera range [m] of a proximity mission (1e5 km).
pub const PROXIMITY_MAX_RANGE: f64 = 1e8;
/// Below this largest range [m], with no body to compare with, r is probably in km.
pub const UNNAMED_BODY_MIN_RANGE: f64 = 50.0;
/// Largest relative speed [m/s] of a proximity mission (10 km/s, a fast fly-by).
pub const PROXIMITY_MAX_SPEED: f64 = 1e4;
/// `|dr/dt| / |v|` within `[1/CONSISTENT_RATIO, CONSISTENT_RATIO]` is consistent.
pub const CONSISTENT_RATIO: f64 = 2.0;
/// Median cosine between `dr/dt` and `v` below which they disagree in direction.
pub const CONSISTENT_COSINE: f64 = 0.5;

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// The mission cannot be what it says: refused.
    Error,
    /// Suspicious: printed, the run goes on.
    Warning,
}

/// One finding of the check.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub severity: Severity,
    /// 0-based sample index.
    pub sample: usize,
    /// The field it is about (`r`, `v`, `t`).
    pub field: &'static str,
    /// The sentence: what, the numbers, the likely cause (it says "units" or "km").
    pub message: String,
}

fn norm(v: &nalgebra::Vector3<f64>) -> f64 {
    v.norm()
}

/// A length or speed for a message: four decimals in [1e-3, 1e5), else three significant digits.
fn num(x: f64) -> String {
    if (1e-3..1e5).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// The camera inside the body of semi-axes `semi_axes` [m] (T frame). `body_is_missions`: the
/// body is the mission's own (an error) rather than the facility's stand-in (a warning).
pub fn inside_body(
    samples: &[Sample],
    semi_axes: [f64; 3],
    body_name: &str,
    body_is_missions: bool,
) -> Option<Finding> {
    let level = |s: &Sample, scale: f64| {
        let rt = s.q_nt.inverse_transform_vector(&(s.r * scale));
        (rt.x / semi_axes[0]).powi(2) + (rt.y / semi_axes[1]).powi(2) + (rt.z / semi_axes[2]).powi(2)
    };
    let inside: Vec<usize> = (0..samples.len()).filter(|&k| level(&samples[k], 1.0) < 1.0).collect();
    let &k = inside.first()?;
    let s = &samples[k];
    let km_outside = inside.iter().all(|&i| level(&samples[i], 1000.0) >= 1.0);
    let hint = if km_outside {
        "check the units: r looks like km (times 1000 every such sample lies outside the body); the mission CSV is in m and m/s"
    } else {
        "check the units (m, not km) and the column order (t, rx, ry, rz, vx, vy, vz, ...), and that r is the camera relative to the target's centre"
    };
    let whose = if body_is_missions {
        format!("the target body {body_name}")
    } else {
        format!("the facility's mockup {body_name} (the mission names no body; give it with --body if it is another)")
    };
    Some(Finding {
        severity: if body_is_missions {
            Severity::Error
        } else {
            Severity::Warning
        },
        sample: k,
        field: "r",
        message: format!(
            "sample {k} (t = {} s): the camera is inside {whose}: |r| = {} m against semi-axes {} {} {} m ({} of {} samples inside); {hint}",
            s.t,
            num(norm(&s.r)),
            semi_axes[0],
            semi_axes[1],
            semi_axes[2],
            inside.len(),
            samples.len()
        ),
    })
}

/// Ranges and speeds outside what a proximity mission has (warnings); `body_known`: a body is
/// there to compare ranges with (then [`inside_body`] judges small ranges instead).
pub fn ranges_and_speeds(samples: &[Sample], body_known: bool) -> Vec<Finding> {
    let mut out = Vec::new();
    let arg_max = |f: &dyn Fn(&Sample) -> f64| {
        (0..samples.len())
            .max_by(|&a, &b| f(&samples[a]).total_cmp(&f(&samples[b])))
            .unwrap_or(0)
    };
    if samples.is_empty() {
        return out;
    }
    let kr = arg_max(&|s| norm(&s.r));
    let rmax = norm(&samples[kr].r);
    if rmax > PROXIMITY_MAX_RANGE {
        out.push(Finding {
            severity: Severity::Warning,
            sample: kr,
            field: "r",
            message: format!(
                "sample {kr} (t = {} s): camera range |r| = {rmax:.3e} m, farther than a proximity mission's {PROXIMITY_MAX_RANGE:.0e} m; check the units (m, not mm) and that r is relative to the target's centre (CCSDS: the OEM's CENTER_NAME)",
                samples[kr].t
            ),
        });
    }
    if !body_known && rmax < UNNAMED_BODY_MIN_RANGE {
        out.push(Finding {
            severity: Severity::Warning,
            sample: kr,
            field: "r",
            message: format!(
                "every camera range is below {UNNAMED_BODY_MIN_RANGE} m (the largest, sample {kr}, t = {} s: |r| = {rmax:.4} m) and the mission names no body to compare with: check the units (r in km? the mission CSV is in m); name the body (`# body: NAME A B C`, --body) to have the camera checked against it",
                samples[kr].t
            ),
        });
    }
    let kv = arg_max(&|s| norm(&s.v));
    let vmax = norm(&samples[kv].v);
    if vmax > PROXIMITY_MAX_SPEED {
        out.push(Finding {
            severity: Severity::Warning,
            sample: kv,
            field: "v",
            message: format!(
                "sample {kv} (t = {} s): speed |v| = {vmax:.3e} m/s, faster than a proximity mission's {PROXIMITY_MAX_SPEED:.0e} m/s; check the units (m/s, not mm/s) and that v is the camera relative to the target",
                samples[kv].t
            ),
        });
    }
    out
}

/// The velocities against the positions' central differences (a warning when they disagree).
pub fn velocity_consistency(samples: &[Sample]) -> Option<Finding> {
    let mut ratios = Vec::new();
    let mut cosines = Vec::new();
    let mut at = Vec::new();
    for k in 1..samples.len().saturating_sub(1) {
        let (a, b) = (&samples[k - 1], &samples[k + 1]);
        let dt = b.t - a.t;
        if dt <= 0.0 {
            continue;
        }
        let d = (b.r - a.r) / dt;
        let v = samples[k].v;
        let (nd, nv) = (d.norm(), v.norm());
        if !(nd > 0.0 && nv > 0.0 && nd.is_finite() && nv.is_finite()) {
            continue;
        }
        ratios.push(nd / nv);
        cosines.push(d.dot(&v) / (nd * nv));
        at.push(k);
    }
    if ratios.len() < 3 {
        return None;
    }
    let median = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let (ratio, cosine) = (median(&ratios), median(&cosines));
    // The sample whose ratio is the median, named as an example.
    let k = at[ratios
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - ratio).abs().total_cmp(&(b.1 - ratio).abs()))
        .map(|(i, _)| i)
        .unwrap_or(0)];
    let near = |f: f64| (ratio / f).ln().abs() < 0.5f64.ln().abs();
    let cause = if near(1000.0) {
        "the positions change 1000 times faster than v says: r in m but v in km/s? the mission CSV is in m and m/s (check the units)"
    } else if near(1e-3) {
        "the positions change 1000 times slower than v says: r in km but v in m/s? the mission CSV is in m and m/s"
    } else if near(60.0) || near(3600.0) {
        "t looks like minutes or hours: the mission CSV's t is in seconds (check the units)"
    } else {
        "check the units of t, r and v and the column order (t, rx, ry, rz, vx, vy, vz)"
    };
    if !(1.0 / CONSISTENT_RATIO..=CONSISTENT_RATIO).contains(&ratio) {
        return Some(Finding {
            severity: Severity::Warning,
            sample: k,
            field: "v",
            message: format!(
                "the velocities do not match the positions: |dr/dt| / |v| = {ratio:.3e} (median over {} samples; e.g. sample {k}, t = {} s); {cause}",
                ratios.len(),
                samples[k].t
            ),
        });
    }
    if cosine < CONSISTENT_COSINE {
        return Some(Finding {
            severity: Severity::Warning,
            sample: k,
            field: "v",
            message: format!(
                "v does not point along dr/dt: median cosine {cosine:.3} over {} samples (e.g. sample {k}, t = {} s); a swapped column, v in another frame, or r and v of different objects? check the column order (t, rx, ry, rz, vx, vy, vz) and the units",
                ratios.len(),
                samples[k].t
            ),
        });
    }
    None
}

/// The length scales that could map one leg: `(lower, upper)` of the window in the module doc
/// (`lower` is infinite where the camera reaches the body's largest semi-axis), with the samples
/// that set them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleWindow {
    pub lower: f64,
    pub lower_sample: usize,
    pub upper: f64,
    pub upper_sample: usize,
}

/// The dL window of `samples` (one leg) for clearance `clearance` = `m_r + rho_c` [facility m],
/// the body's largest semi-axis `a_max` [m] and the cage's diagonal `diagonal` [facility m].
pub fn scale_window(samples: &[Sample], a_max: f64, clearance: f64, diagonal: f64) -> ScaleWindow {
    let mut w = ScaleWindow {
        lower: 0.0,
        lower_sample: 0,
        upper: f64::INFINITY,
        upper_sample: 0,
    };
    let mut closest = f64::INFINITY;
    let mut farthest = 0.0f64;
    for (k, s) in samples.iter().enumerate() {
        let r = norm(&s.r);
        if r - a_max < closest {
            closest = r - a_max;
            w.lower_sample = k;
        }
        if r > farthest {
            farthest = r;
            w.upper_sample = k;
        }
    }
    w.lower = if closest > 0.0 {
        clearance / closest
    } else {
        f64::INFINITY
    };
    if farthest > 0.0 {
        w.upper = diagonal / farthest;
    }
    w
}

/// The warning when no leg has a usable dL window (`legs`: each leg's samples, with its id and
/// the index of its first sample in the mission); `None` when some leg has one.
pub fn hopeless_scales(
    samples: &[Sample],
    legs: &[(String, std::ops::Range<usize>)],
    a_max: f64,
    clearance: f64,
    diagonal: f64,
) -> Option<Finding> {
    if legs.is_empty() {
        return None;
    }
    let windows: Vec<(usize, ScaleWindow)> = legs
        .iter()
        .map(|(_, r)| (r.start, scale_window(&samples[r.clone()], a_max, clearance, diagonal)))
        .collect();
    if windows.iter().any(|(_, w)| w.lower <= w.upper) {
        return None;
    }
    // The leg closest to having a window, as the example.
    let (i, (start, w)) = windows
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 .1.lower / a.1 .1.upper).total_cmp(&(b.1 .1.lower / b.1 .1.upper)))
        .expect("legs");
    let (kl, ku) = (start + w.lower_sample, start + w.upper_sample);
    Some(Finding {
        severity: Severity::Warning,
        sample: kl,
        field: "r",
        message: format!(
            "no length scale dL can map any of the {} legs: on leg {} (the closest to one) the camera–mockup clearance {clearance:.3} m needs dL >= {:.3e} (sample {kl}, |r| = {:.4e} m against the body's largest semi-axis {a_max} m), while both payloads stay in the cage (diagonal {diagonal:.2} m) only for dL <= {:.3e} (sample {ku}, |r| = {:.4e} m); check the units (km vs m) of r and of the body's semi-axes",
            legs.len(),
            legs[i].0,
            w.lower,
            norm(&samples[kl].r),
            w.upper,
            norm(&samples[ku].r)
        ),
    })
}
