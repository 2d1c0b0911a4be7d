//! The controller's path between samples (docs/method.md §6.1): what the verdict adds to the
//! thesis' 161 rows so that a mapped piece the program calls feasible is a piece the controller
//! runs.
//!
//! The controller (ros2_controllers' joint_trajectory_controller, MotoROS2 behind it) moves each
//! joint between two waypoints `(q, qdot, qddot)` at facility times `tau_k`, `tau_{k+1}` along
//! the quintic Hermite polynomial through them ([`crate::interp::hermite`]); the export writes
//! the mapped joints, their IVK speeds and accelerations by finite differences of those speeds
//! ([`crate::interp::mapped_accelerations`]). Two things follow, both judged here from the same
//! numbers:
//!
//! 1. **Path rows** ([`path_rows`], counted apart: [`crate::constraints::PATH_LAYOUT`]): per
//!    segment between two consecutive evaluated samples and per joint of both robots, the exact
//!    peak |acceleration| and |jerk| of that polynomial ([`crate::interp::Poly::acc_jerk_peaks`])
//!    minus `[motion] max_acceleration` / `max_jerk` [rad/s^2, rad/s^3]. Near the wrist
//!    singularity (`q5 -> 0`) the IVK speeds of joints 4 and 6 grow as `1 / sin q5` and these rows
//!    bind first.
//! 2. **Between-samples reserve** ([`reserve`]): the 161 rows hold at the samples; between them the
//!    controller's path is a polynomial, so each row is judged at a sample as `g + delta`, with
//!    `delta` a bound of how far the row can rise between that sample and its neighbours. For a row
//!    that is a distance between points of the cell (capsule segments, cage planes, the lamp,
//!    reach: 1-Lipschitz in the points), `g(t) <= (1 - l) g_k + l g_{k+1} + h^2 / 8 sup |p''|`
//!    on a segment of duration `h` (each candidate pair of points is a C2 function whose
//!    distance has second derivative at most the pair's relative acceleration, and the row is a
//!    maximum over such pairs). A point of a revolute chain at most `R` from every joint axis
//!    has `|p''| <= R (sum |qddot_j| + 3/2 (sum |qdot_j|)^2)` (`p'' = sum J_j qddot_j +
//!    sum dJ_j/dt qdot_j` with `|J_j| <= R` and `|dJ_j/dt| <= R (S_{<j} + S)`, `S` the sum of
//!    |qdot|, `S_{<j}` of the joints before j); `R` is the robot's chain length from
//!    joint 1 to the far end of its payload ([`lever_arm`]). With `M_r` that bound per robot,
//!    `delta_length = h^2 / 4 max(M_1, M_2)` (robot-robot pairs need `M_1 + M_2`, reach pairs
//!    `2 M_r`). Joint angles: `delta = h^2 / 8 max |qddot|`; joint speeds: `h^2 / 8 max |jerk|`;
//!    the phase angle of camera minus target, `x`: `|phi''| <= |x''| / |x| + (3 + cot phi_min)
//!    |x'|^2 / |x|^2` (the geodesic distance on the sphere), with `x'`, `x''` from the scene's own
//!    differences, doubled. The joint speeds and accelerations are estimated from the path's
//!    joints at the evaluated samples (chords and second differences, so the reserve is known
//!    before the rows are walked), `h` is the leg's own sample spacing (the controller's knots)
//!    and the reserve at a sample is the larger of its two segments'. On the demo (0.6 s
//!    between samples, joint speeds below 0.03 rad/s) the length reserve is about 0.1 mm.
//!
//! `[motion] path_rows = false` turns both off: the thesis' verdict at the samples alone.
//! Units: rad, rad/s, rad/s^2, rad/s^3, m, facility seconds.

use crate::constraints::{Evaluator, Group, RowSink, GROUPS, PATH_ROWS};
use crate::interp::{hermite, mapped_accelerations};
use crate::kernel::{Real, Vec3};
use crate::kinematics::Joints;
use crate::mapping::LegData;

/// The path rows of the segments between consecutive evaluated samples at facility times `tau`,
/// from both robots' joints `q` and IVK speeds `qd` per sample: entry `i` holds segment
/// `(i - 1, i)` (entry 0, which has no segment, holds `-inf`). Rows: the acceleration of robot
/// 1's joints 1–6, robot 2's joints 1–6, then the jerk in the same order.
pub fn path_rows(ev: &Evaluator, tau: &[f64], q: &[[Joints; 2]], qd: &[[Joints; 2]]) -> Vec<[f64; PATH_ROWS]> {
    let n = tau.len();
    let mut out = vec![[f64::NEG_INFINITY; PATH_ROWS]; n];
    if n < 2 {
        return out;
    }
    let m = &ev.fac.motion;
    let acc: [Vec<Joints>; 2] = std::array::from_fn(|r| {
        let v: Vec<Joints> = qd.iter().map(|p| p[r]).collect();
        mapped_accelerations(tau, &v)
    });
    for i in 1..n {
        let h = tau[i] - tau[i - 1];
        for r in 0..2 {
            for j in 0..6 {
                let p = hermite(
                    [q[i - 1][r][j], qd[i - 1][r][j], acc[r][i - 1][j]],
                    [q[i][r][j], qd[i][r][j], acc[r][i][j]],
                    h,
                    true,
                );
                let [pa, pj] = p.acc_jerk_peaks();
                out[i][6 * r + j] = pa - m.max_acceleration[j];
                out[i][12 + 6 * r + j] = pj - m.max_jerk[j];
            }
        }
    }
    out
}

/// The largest distance from a joint axis to a point of robot `r`'s capsules that the joints
/// move [m]: the chain from joint 1 (its offset to the shoulder, the upper arm, the forearm, the
/// wrist to the flange) plus the payload (robot 1: flange to the camera lens; robot 2: flange to
/// the mockup's centre plus the mockup capsule's half-length).
pub fn lever_arm(ev: &Evaluator, robot: usize) -> f64 {
    let g = &ev.arm.geo;
    let chain = (g.a1 * g.a1 + g.d1 * g.d1).sqrt() + g.a2.abs() + (g.fx * g.fx + g.fz * g.fz).sqrt() + g.d6.abs();
    let payload = if robot == 0 {
        ev.mounts.camera_in_flange.p.norm()
    } else {
        ev.mounts.flange_in_target.p.norm() + ev.mockup_half
    };
    chain + payload
}

/// What [`reserve`] reads of one evaluated sample: both robots' path joints, camera minus target
/// position in F [m] and robot 1's rail offset [m].
#[derive(Debug, Clone, Copy)]
pub struct ReserveInput<T> {
    pub q: [[T; 6]; 2],
    pub rel: Vec3<T>,
    pub rail: f64,
}

/// The leg's own largest sample spacing inside each evaluated segment [s] (the controller's
/// knots are the leg's samples, also when the explorer evaluates fewer).
pub fn knot_spacing(d: &LegData, samples: &[usize]) -> Vec<f64> {
    samples
        .windows(2)
        .map(|w| (w[0]..w[1]).map(|k| d.tau[k + 1] - d.tau[k]).fold(0.0, f64::max))
        .collect()
}

/// The between-samples reserve of every evaluated sample, per group of the 161 rows (module
/// doc): `h` the knot spacing of each evaluated segment ([`knot_spacing`]), `tau` the evaluated
/// samples' facility times, `at(i)` sample `i`'s [`ReserveInput`]. Zero for fewer than two
/// samples. Generic over [`Real`]: the f64 reference and the explorer's lanes compute it alike.
pub fn reserve<T: Real>(
    ev: &Evaluator,
    h: &[f64],
    tau: &[f64],
    at: impl Fn(usize) -> ReserveInput<T>,
) -> Vec<[T; GROUPS]> {
    let n = tau.len();
    let zero = [T::zero(); GROUPS];
    let mut out = vec![zero; n];
    if n < 2 {
        return out;
    }
    let inputs: Vec<ReserveInput<T>> = (0..n).map(&at).collect();
    let lever = [lever_arm(ev, 0), lever_arm(ev, 1)];
    // Chord speeds per segment, second differences per sample (ends: their neighbour's).
    let chord = |s: usize, r: usize, j: usize| (inputs[s + 1].q[r][j] - inputs[s].q[r][j]) / (tau[s + 1] - tau[s]);
    let second = |i: usize, r: usize, j: usize| {
        if n < 3 {
            return T::zero();
        }
        let i = i.clamp(1, n - 2);
        (chord(i, r, j) - chord(i - 1, r, j)) / ((tau[i + 1] - tau[i - 1]) * 0.5)
    };
    let rel_vel = |s: usize| inputs[s + 1].rel.sub(inputs[s].rel).norm() / (tau[s + 1] - tau[s]);
    let rel_acc = |i: usize| {
        if n < 3 {
            return T::zero();
        }
        let i = i.clamp(1, n - 2);
        let a = inputs[i + 1]
            .rel
            .sub(inputs[i].rel)
            .scale_f(1.0 / (tau[i + 1] - tau[i]));
        let b = inputs[i]
            .rel
            .sub(inputs[i - 1].rel)
            .scale_f(1.0 / (tau[i] - tau[i - 1]));
        a.sub(b).norm() / ((tau[i + 1] - tau[i - 1]) * 0.5)
    };
    let rail_acc = |i: usize| {
        if n < 3 {
            return 0.0;
        }
        let i = i.clamp(1, n - 2);
        let a = (inputs[i + 1].rail - inputs[i].rail) / (tau[i + 1] - tau[i]);
        let b = (inputs[i].rail - inputs[i - 1].rail) / (tau[i] - tau[i - 1]);
        ((a - b) / ((tau[i + 1] - tau[i - 1]) * 0.5)).abs()
    };
    let cot = {
        let pm = ev.phase_min.max(1e-3);
        (pm.cos() / pm.sin()).min(1e3)
    };
    let mut seg = vec![zero; n - 1];
    for (s, out_s) in seg.iter_mut().enumerate() {
        let hs = tau[s + 1] - tau[s];
        let mut m = [T::zero(); 2];
        let mut a_max = T::zero();
        let mut j_max = T::zero();
        for r in 0..2 {
            let mut sa = T::zero();
            let mut sv = T::zero();
            for j in 0..6 {
                let (a0, a1) = (second(s, r, j), second(s + 1, r, j));
                let a = a0.abs().max(a1.abs());
                let v = chord(s, r, j).abs() + a * (0.5 * hs);
                sa += a;
                sv += v;
                a_max = a_max.max(a);
                j_max = j_max.max((a1 - a0).abs() / hs);
            }
            m[r] = (sa + sv * sv * 1.5) * lever[r];
        }
        let rail = rail_acc(s).max(rail_acc(s + 1));
        m[ev.mounts.rail_slot] += T::splat(rail);
        let c = T::splat(h[s] * h[s] / 8.0);
        let len = c * m[0].max(m[1]) * 2.0;
        let r_min = inputs[s].rel.norm().min(inputs[s + 1].rel.norm());
        let (xv, xa) = (rel_vel(s) * 2.0, rel_acc(s).max(rel_acc(s + 1)) * 2.0);
        let phase = c * (xa / r_min + xv * xv * (3.0 + cot) / (r_min * r_min));
        let mut g = zero;
        g[Group::JointAngle.index()] = c * a_max;
        g[Group::JointSpeed.index()] = c * j_max;
        for grp in [Group::Reach, Group::RobotRobot, Group::RobotCage, Group::RobotLamp] {
            g[grp.index()] = len;
        }
        g[Group::NoShadow.index()] = phase;
        *out_s = g;
    }
    for (i, o) in out.iter_mut().enumerate() {
        let left = if i > 0 { seg[i - 1] } else { zero };
        let right = if i < n - 1 { seg[i] } else { zero };
        *o = std::array::from_fn(|g| left[g].max(right[g]));
    }
    out
}

/// Whether the facility judges the controller's path ([`path_rows`] and [`reserve`]).
pub fn enabled(ev: &Evaluator) -> bool {
    ev.fac.motion.path_rows
}

/// A sink that sees every row of group `g` raised by `reserve[g]` (the between-samples reserve
/// of one sample): puts add it, thresholds subtract it, so a pruning sink skips exactly what it
/// would skip on the raised rows.
pub struct Reserved<'a, T: Real, S: RowSink<T>> {
    pub inner: &'a mut S,
    pub reserve: [T; GROUPS],
}

impl<T: Real, S: RowSink<T>> RowSink<T> for Reserved<'_, T, S> {
    const PRUNES: bool = S::PRUNES;
    const GROUP_WORST: bool = S::GROUP_WORST;
    #[inline(always)]
    fn put(&mut self, group: usize, row: usize, v: T) {
        self.inner.put(group, row, v + self.reserve[group]);
    }
    #[inline(always)]
    fn threshold(&self, group: usize) -> T {
        self.inner.threshold(group) - self.reserve[group]
    }
    #[inline(always)]
    fn done(&mut self) -> bool {
        self.inner.done()
    }
}

/// A piece's reserve per sample and group, and its path rows per segment (see [`of_piece`]).
pub type PieceRows = (Vec<[f64; GROUPS]>, Vec<[f64; PATH_ROWS]>);

/// The between-samples reserve and the path rows of a piece's written samples, as the verdict
/// computed them for the map (`trajectory.csv`'s `g_max` is the worst of the rows plus the
/// reserve and of the path rows ending at each sample): facility times `t` [s], both robots'
/// joints `q` and IVK speeds `qd`, camera minus target `rel` in F [m] (FK of the joints, equal
/// to the mapped poses to rounding) and robot 1's rail offset `rail` [m] per sample. `None`
/// when the facility judges the samples alone.
pub fn of_piece(
    ev: &Evaluator,
    t: &[f64],
    q: &[[Joints; 2]],
    qd: &[[Joints; 2]],
    rel: &[nalgebra::Vector3<f64>],
    rail: &[f64],
) -> Option<PieceRows> {
    if !enabled(ev) {
        return None;
    }
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let res = reserve(ev, &h, t, |i| ReserveInput {
        q: q[i],
        rel: Vec3::from_na(&rel[i]),
        rail: rail[i],
    });
    Some((res, path_rows(ev, t, q, qd)))
}
