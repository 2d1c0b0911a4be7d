//! The polynomials of a run, per axis, in a part's local time `s` in `[0, T]` [s]: positions
//! [rad; the rail m], velocities [rad/s; m/s], accelerations, jerk. Axes: the 13 of [`AXES`]
//! (the rail, the camera arm's joints 1–6, the mockup arm's joints 1–6: role order, named by
//! the lab's numbers through [`Roles`]); times are whole
//! nanoseconds from the run's start ([`ns`], [`secs`]).
//!
//! - rest to rest (approach, return, the rail between pieces): the minimum-jerk quintic
//!   `q = q0 + D (10 u^3 - 15 u^4 + 6 u^5)`, `u = s / T`, peaks `1.875 |D| / T`,
//!   `5.7735 |D| / T^2`, `60 |D| / T^3` ([`rest_move`], [`rail_move_duration`]);
//! - lead-in and lead-out: the jerk-optimal quartic from rest to a mapped state and its mirror
//!   ([`Blend`], [`Poly::lead_in`], [`Poly::lead_out`]);
//! - between the points of a goal: the controller's Hermite segment ([`Interpolation`]: the
//!   quintic through positions, velocities and accelerations at both ends, or the cubic through
//!   positions and velocities), sampled at [`RATE_HZ`].
//!
//! Every duration is the smallest multiple of `[motion] point_step_s` that keeps the limits
//! ([`AxisLimits`]). A part of a run ([`Part`]) is its segments ([`Segment`]) back to back.

use crate::facility::MotionConfig;
pub use crate::interp::{mapped_accelerations, Poly};
use crate::kinematics::{ArmSpec, GP12};
use crate::roles::{Robot, Roles};

/// The controller's update rate [Hz] (joint_trajectory_controller; the rehearsal's grid).
pub const RATE_HZ: f64 = 250.0;

/// The URDF names of both lab robots' joints (ROS-Industrial `joint_1_s … joint_6_t`, prefixed
/// `r1_` for lab robot 1, `r2_` for lab robot 2: lab order). The unprefixed part equals
/// [`GP12`]'s joint names (unit test in [`crate::robot::urdf`]).
pub const JOINT_NAMES: [[&str; 6]; 2] = [
    [
        "r1_joint_1_s",
        "r1_joint_2_l",
        "r1_joint_3_u",
        "r1_joint_4_r",
        "r1_joint_5_b",
        "r1_joint_6_t",
    ],
    [
        "r2_joint_1_s",
        "r2_joint_2_l",
        "r2_joint_3_u",
        "r2_joint_4_r",
        "r2_joint_5_b",
        "r2_joint_6_t",
    ],
];

/// The URDF names of both lab robots' joints for `arm` (lab order): its description's joint
/// names prefixed `r1_` and `r2_` ([`JOINT_NAMES`] for the GP12). Other arms' names are built
/// once per arm and kept for the process (a few bytes each). [`robot_joint_names`] gives one
/// role's.
pub fn joint_names(arm: &ArmSpec) -> [[&'static str; 6]; 2] {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    if arm.joints.iter().map(|j| j.name).eq(GP12.joints.iter().map(|j| j.name)) {
        return JOINT_NAMES;
    }
    type Names = [[&'static str; 6]; 2];
    static BUILT: OnceLock<Mutex<HashMap<[&'static str; 6], Names>>> = OnceLock::new();
    let key = arm.joints.map(|j| j.name);
    let mut built = BUILT
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    *built.entry(key).or_insert_with(|| {
        crate::roles::LAB_PREFIXES.map(|prefix| key.map(|n| &*Box::leak(format!("{prefix}{n}").into_boxed_str())))
    })
}

/// The URDF names of the joints of the robot that has role `robot`: lab robot N's prefix
/// `rN_` ([`Roles::prefix`]).
pub fn robot_joint_names(arm: &ArmSpec, roles: Roles, robot: Robot) -> [&'static str; 6] {
    joint_names(arm)[roles.number(robot) as usize - 1]
}

/// The prismatic joint of the rail under lab robot 1 (the default cell's).
pub const RAIL_JOINT: &str = "r1_rail";

/// The prismatic joint of the rail under the robot that has role `robot` (`r1_rail` or
/// `r2_rail`, prefixed like the robot's joints; [`crate::facility::Facility::rail_robot`]).
pub const fn rail_joint(roles: Roles, robot: Robot) -> &'static str {
    match roles.number(robot) {
        1 => RAIL_JOINT,
        _ => "r2_rail",
    }
}

/// How the controller interpolates between two points of a goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// The quintic Hermite through positions, velocities and accelerations at both ends.
    Quintic,
    /// The cubic Hermite through positions and velocities (points without accelerations).
    Cubic,
}

impl Interpolation {
    /// The segment of duration `h` [s] from `p0` to `p1` (`[position, velocity, acceleration]`
    /// each; the cubic ignores the accelerations): [`crate::interp::hermite`].
    pub fn segment(self, p0: [f64; 3], p1: [f64; 3], h: f64) -> Poly {
        crate::interp::hermite(p0, p1, h, self == Interpolation::Quintic)
    }
}

/// Which blend joins rest to the mapped span.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Blend {
    /// From rest to the first mapped sample's state.
    LeadIn,
    /// From the last mapped sample's state to rest.
    LeadOut,
}

impl Blend {
    /// The blend's part.
    pub fn part(self) -> PartKind {
        match self {
            Blend::LeadIn => PartKind::LeadIn,
            Blend::LeadOut => PartKind::LeadOut,
        }
    }

    /// The blend of every axis of duration `t` [s] to (from) the state `s` (positions,
    /// velocities, accelerations of the 13 axes).
    pub fn polys(self, s: &[[f64; AXES]; 3], t: f64) -> [Poly; AXES] {
        std::array::from_fn(|i| match self {
            Blend::LeadOut => Poly::lead_out(s[0][i], s[1][i], s[2][i], t),
            Blend::LeadIn => Poly::lead_in(s[0][i], s[1][i], s[2][i], t),
        })
    }
}

/// Axes of a run: the rail (under either robot), the camera arm's six joints, the mockup arm's
/// six joints.
pub const AXES: usize = 13;

/// Names of the 13 axes (the URDF's joint names for `arm`, the rail's under `rail`, by the lab
/// numbers of `roles`), in order.
pub fn axis_names(arm: &ArmSpec, roles: Roles, rail: Robot) -> [&'static str; AXES] {
    let mut n = [rail_joint(roles, rail); AXES];
    n[1..7].copy_from_slice(&robot_joint_names(arm, roles, Robot::Camera));
    n[7..13].copy_from_slice(&robot_joint_names(arm, roles, Robot::Mockup));
    n
}

/// Nanoseconds of a time [s] (rounded).
pub fn ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// Seconds of a time in nanoseconds.
pub fn secs(t_ns: i64) -> f64 {
    t_ns as f64 * 1e-9
}

/// The limits of the 13 axes: speed [rad/s, m/s], acceleration, jerk.
#[derive(Debug, Clone, Copy)]
pub struct AxisLimits {
    pub speed: [f64; AXES],
    pub acc: [f64; AXES],
    pub jerk: [f64; AXES],
}

impl AxisLimits {
    /// From `[motion]` and the arm's maximum joint speeds (its description's).
    pub fn of(m: &MotionConfig, arm: &ArmSpec) -> Self {
        let mut l = AxisLimits {
            speed: [m.rail_max_speed; AXES],
            acc: [m.rail_max_acceleration; AXES],
            jerk: [m.rail_max_jerk; AXES],
        };
        for r in 0..2 {
            for j in 0..6 {
                l.speed[1 + 6 * r + j] = arm.joints[j].max_speed;
                l.acc[1 + 6 * r + j] = m.max_acceleration[j];
                l.jerk[1 + 6 * r + j] = m.max_jerk[j];
            }
        }
        l
    }
}

/// The parts of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PartKind {
    Approach,
    LeadIn,
    Mapped,
    LeadOut,
    Return,
}

impl PartKind {
    pub fn name(self) -> &'static str {
        match self {
            PartKind::Approach => "approach",
            PartKind::LeadIn => "lead_in",
            PartKind::Mapped => "mapped",
            PartKind::LeadOut => "lead_out",
            PartKind::Return => "return",
        }
    }
}

/// One part: its time span [ns from the run's start] and, for the polynomial parts, each axis'
/// polynomial in the part's local time.
/// One polynomial segment of a part: from `t0_ns` [ns from the run's start], each axis'
/// polynomial in the segment's local time `s` in `[0, dur]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub t0_ns: i64,
    pub polys: [Poly; AXES],
}

impl Segment {
    /// The segment's end [ns from the run's start].
    pub fn t1_ns(&self) -> i64 {
        self.t0_ns + ns(self.polys[0].dur)
    }

    /// Position, velocity, acceleration and jerk of every axis at local time `s` [s].
    pub fn at(&self, s: f64) -> [[f64; 4]; AXES] {
        std::array::from_fn(|i| self.polys[i].eval(s))
    }
}

/// One part: its time span [ns from the run's start] and its motion as the controller follows
/// it: the rest-to-rest quintic(s) of the approach and return (one per move of the planned
/// path: several where via-points were needed, [`crate::robot::paths`]), the quartic of the
/// lead-in and of the lead-out, and the quintic Hermite segments between the mapped span's
/// knots ([`crate::robot::knots`]; one per sample when no knot was dropped).
#[derive(Debug, Clone)]
pub struct Part {
    pub kind: PartKind,
    pub t0_ns: i64,
    pub t1_ns: i64,
    pub segments: Vec<Segment>,
}

impl Part {
    /// Short label of the part for figures.
    pub fn part_label(&self) -> &'static str {
        self.kind.name()
    }
}

/// Why a run cannot be planned (numerical outcomes: the numbers are in the message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("leg {leg}: {message}")]
    Infeasible { leg: String, message: String },
}

/// The smallest multiple of `step` (at least `t_min`) for which `ok` holds, scanning up to
/// `t_max`.
pub(crate) fn shortest(step: f64, t_min: f64, t_max: f64, ok: impl Fn(f64) -> bool) -> Option<f64> {
    let step_ns = ns(step).max(1);
    let mut k = (ns(t_min) + step_ns - 1) / step_ns;
    k = k.max(1);
    loop {
        let t = secs(k * step_ns);
        if t > t_max {
            return None;
        }
        if ok(t) {
            return Some(t);
        }
        k += 1;
    }
}

/// Longest blend or approach searched [s].
pub const MAX_PART_S: f64 = 3600.0;

/// How far the rail may lie outside `[0, travel]` before a run is refused [m] (rounding).
pub const RAIL_TOL: f64 = crate::tolerance::LENGTH_M;

/// The rest-to-rest move of all axes from `a` to `b` within the limits (approach speed).
pub fn rest_move(a: &[f64; AXES], b: &[f64; AXES], m: &MotionConfig, lim: &AxisLimits) -> [Poly; AXES] {
    let f = m.approach_speed_percent / 100.0;
    let mut t: f64 = m.min_duration_s;
    for i in 0..AXES {
        let d = (b[i] - a[i]).abs();
        t = t
            .max(1.875 * d / (f * lim.speed[i]))
            .max((5.773_502_691_896_258 * d / lim.acc[i]).sqrt())
            .max((60.0 * d / lim.jerk[i]).cbrt());
    }
    let step = ns(m.point_step_s).max(1);
    let t = secs((ns(t) + step - 1) / step * step);
    std::array::from_fn(|i| Poly::rest_to_rest(a[i], b[i], t))
}

/// Whether a blend of duration `t` keeps every axis within its acceleration and jerk limits,
/// and the rail within its speed limit too (the joints' speeds are rows of the verdict; the
/// rail's is not).
pub(crate) fn within(polys: &[Poly; AXES], lim: &AxisLimits) -> bool {
    polys.iter().enumerate().all(|(i, p)| {
        let [v, a, j] = p.peaks();
        a <= lim.acc[i] && j <= lim.jerk[i] && (i != 0 || v <= lim.speed[0])
    })
}

/// Least and largest position of a polynomial over `[0, dur]`: its ends and every turning
/// point (a sign change of the velocity on a 256-interval grid, bisected to rounding).
pub fn position_range(p: &Poly) -> [f64; 2] {
    let mut r = [f64::INFINITY, f64::NEG_INFINITY];
    let mut take = |s: f64| {
        let q = p.eval(s)[0];
        r[0] = r[0].min(q);
        r[1] = r[1].max(q);
    };
    take(0.0);
    take(p.dur);
    let n = 256;
    let at = |i: usize| p.dur * i as f64 / n as f64;
    for i in 0..n {
        let (mut a, mut b) = (at(i), at(i + 1));
        let (va, vb) = (p.eval(a)[1], p.eval(b)[1]);
        take(b);
        if va == 0.0 || va.signum() == vb.signum() {
            continue;
        }
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if p.eval(m)[1].signum() == va.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        take(0.5 * (a + b));
    }
    r
}

/// Duration of a rest-to-rest rail move of `d` metres within `[motion]`'s rail limits [s].
pub fn rail_move_duration(m: &MotionConfig, d: f64) -> f64 {
    let d = d.abs();
    m.min_duration_s
        .max(1.875 * d / m.rail_max_speed)
        .max((5.773_502_691_896_258 * d / m.rail_max_acceleration).sqrt())
        .max((60.0 * d / m.rail_max_jerk).cbrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Joints;

    #[test]
    fn blends_meet_rest_and_the_mapped_state() {
        let (q, v, a, t) = (0.7, 0.042, -0.003, 2.5);
        let li = Poly::lead_in(q, v, a, t);
        let [q0, v0, a0, _] = li.eval(0.0);
        let [q1, v1, a1, _] = li.eval(t);
        assert!(v0 == 0.0 && a0 == 0.0, "{v0} {a0}");
        assert!((q1 - q).abs() < 1e-15 && (v1 - v).abs() < 1e-15 && (a1 - a).abs() < 1e-15);
        // Displacement of the lead-in: the integral of the velocity cubic.
        assert!((q - q0 - (v * t / 2.0 - a * t * t / 12.0)).abs() < 1e-15, "{}", q - q0);
        let lo = Poly::lead_out(q, v, a, t);
        let [qe, ve, ae, _] = lo.eval(0.0);
        let [_, vz, az, _] = lo.eval(t);
        assert!((qe - q).abs() < 1e-15 && (ve - v).abs() < 1e-15 && (ae - a).abs() < 1e-15);
        assert!(vz.abs() < 1e-15 && az.abs() < 1e-15, "{vz} {az}");
        // The lead-out is the lead-in run backwards with the velocity negated.
        let mirror = Poly::lead_in(q, -v, a, t);
        for s in [0.0, 0.3, 1.1, 2.5] {
            let x = lo.eval(s);
            let y = mirror.eval(t - s);
            assert!((x[0] - y[0]).abs() < 1e-14 && (x[1] + y[1]).abs() < 1e-14 && (x[2] - y[2]).abs() < 1e-14);
        }
    }

    #[test]
    fn peaks_are_the_maxima_on_a_fine_grid() {
        for p in [
            Poly::lead_in(0.1, 0.05, 0.01, 1.7),
            Poly::lead_out(0.1, -0.05, 0.02, 3.1),
            Poly::rest_to_rest(-1.0, 0.5, 4.0),
        ] {
            let pk = p.peaks();
            let mut fine = [0.0f64; 3];
            for k in 0..=100_000 {
                let e = p.eval(p.dur * k as f64 / 100_000.0);
                for i in 0..3 {
                    fine[i] = fine[i].max(e[i + 1].abs());
                }
            }
            for i in 0..3 {
                assert!(
                    pk[i] >= fine[i] * (1.0 - 1e-9) && pk[i] <= fine[i] * (1.0 + 1e-6),
                    "{i}: {pk:?} vs {fine:?}"
                );
            }
        }
        // The minimum-jerk quintic's peaks in closed form.
        let p = Poly::rest_to_rest(0.0, 2.0, 4.0);
        let pk = p.peaks();
        assert!((pk[0] - 1.875 * 2.0 / 4.0).abs() < 1e-12);
        assert!((pk[1] - 5.773_502_691_896_258 * 2.0 / 16.0).abs() < 1e-9);
        assert!((pk[2] - 60.0 * 2.0 / 64.0).abs() < 1e-12);
    }

    #[test]
    fn position_range_is_the_extremes_on_a_fine_grid() {
        // A lead-in whose velocity changes sign (the turning point inside the part).
        for p in [
            Poly::lead_in(0.5, 0.05, 0.2, 2.0),
            Poly::lead_out(0.5, -0.05, 0.3, 2.5),
            Poly::rest_to_rest(0.2, 0.7, 3.0),
        ] {
            let [lo, hi] = position_range(&p);
            let (mut flo, mut fhi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..=100_000 {
                let q = p.eval(p.dur * k as f64 / 100_000.0)[0];
                flo = flo.min(q);
                fhi = fhi.max(q);
            }
            assert!(lo <= flo + 1e-12 && (lo - flo).abs() < 1e-6, "{lo} vs {flo}");
            assert!(hi >= fhi - 1e-12 && (hi - fhi).abs() < 1e-6, "{hi} vs {fhi}");
        }
    }

    #[test]
    fn accelerations_are_exact_on_a_quadratic_velocity() {
        let t = [0.0, 0.4, 1.0, 1.3, 2.2];
        let v: Vec<Joints> = t.iter().map(|&x| [x * x, 3.0 * x, 1.0, 0.0, 0.0, 0.0]).collect();
        let a = mapped_accelerations(&t, &v);
        for (k, &x) in t.iter().enumerate() {
            assert!((a[k][0] - 2.0 * x).abs() < 1e-12, "{k}: {}", a[k][0]);
            assert!((a[k][1] - 3.0).abs() < 1e-12 && a[k][2].abs() < 1e-12);
        }
    }

    #[test]
    fn hermite_matches_both_ends_and_reproduces_a_quintic() {
        let p = Poly {
            c: [0.3, -0.2, 0.05, 0.01, -0.004, 0.0007],
            dur: 2.0,
        };
        let a = p.eval(0.0);
        let b = p.eval(2.0);
        let h = Interpolation::Quintic.segment([a[0], a[1], a[2]], [b[0], b[1], b[2]], 2.0);
        for (x, y) in h.c.iter().zip(p.c) {
            assert!((x - y).abs() < 1e-14, "{:?} vs {:?}", h.c, p.c);
        }
        let c = Interpolation::Cubic.segment([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], 1.5);
        let (e0, e1) = (c.eval(0.0), c.eval(1.5));
        assert!((e0[0]).abs() < 1e-15 && (e0[1] - 1.0).abs() < 1e-15);
        assert!((e1[0] - 1.0).abs() < 1e-14 && e1[1].abs() < 1e-14);
    }
}
