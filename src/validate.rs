//! Validation (thesis §2.3, §3.1, fig. 6; docs/method.md §8).
//!
//! Inverse map: from the joint solution, FK of both robots gives the camera C and target T frames
//! in F; with the scene rotation `R_k = B_k A_k` of the solution they are mapped back to N:
//! `r = R_k^T (p_C - p_T) / dL`, `C_NC = R_k^T C_FC`, `C_NT = R_k^T C_FT`, `s = R_k^T s_F`.
//! Velocities come from the joint speeds through the Jacobian (`v_F = J_v qdot` of robot 1,
//! carried to the camera origin) and the transport theorem inverted,
//! `v = R_k^T ((dT/dL) v_F - W_ref x (p_C - p_T)/dL)`, with `W_ref` the angular velocity of R from a
//! seven-point Fornberg stencil — an independent, higher-order derivative of the same rotation
//! sequence, so the velocity error measures the finite-difference error of the forward map's
//! scheme instead of echoing it (docs/method.md §8).
//!
//! Kinematic checks: FK(IK(p)) on random poses, and the thesis' Jacobian validation — a cubic
//! spline through task-space waypoints, IK along it, IVK joint speeds integrated with
//! Gauss–Legendre quadrature and compared with the IK angles.

use crate::constraints::Evaluator;
use crate::curves::Dof;
use crate::kinematics::{Arm, IkTracker, Joints, WristPreference};
use crate::mapping::{angular_velocity_stencil, LegData, LegX, MapSettings, Mounts};
use crate::mission::Sample;
use crate::rotation::{angle_between, quat_to_matrix, rodrigues, Pose};
use crate::verdict::PathEval;
use nalgebra::{Matrix3, Vector3};

/// Per-sample errors of the inverse map against the input.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ValidationSeries {
    /// Camera position error [m, mission scale].
    pub position: Vec<f64>,
    /// Camera velocity error [m/s, mission].
    pub velocity: Vec<f64>,
    /// Camera attitude error [rad].
    pub camera_attitude: Vec<f64>,
    /// Target attitude error [rad].
    pub target_attitude: Vec<f64>,
    /// Sun direction error [rad].
    pub sun: Vec<f64>,
    /// Relative velocity error |dv| / |v| [-].
    pub velocity_relative: Vec<f64>,
}

/// Maxima of a [`ValidationSeries`].
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct ValidationSummary {
    pub position_max: f64,
    pub velocity_max: f64,
    pub velocity_relative_max: f64,
    pub camera_attitude_max: f64,
    pub target_attitude_max: f64,
    pub sun_max: f64,
    /// Sample of the largest velocity error.
    pub velocity_argmax: usize,
}

fn max_arg(v: &[f64]) -> (f64, usize) {
    v.iter()
        .enumerate()
        .fold((0.0, 0), |(m, i), (j, &x)| if x > m { (x, j) } else { (m, i) })
}

impl ValidationSeries {
    pub fn summary(&self) -> ValidationSummary {
        let (vm, vi) = max_arg(&self.velocity);
        ValidationSummary {
            position_max: max_arg(&self.position).0,
            velocity_max: vm,
            velocity_relative_max: max_arg(&self.velocity_relative).0,
            camera_attitude_max: max_arg(&self.camera_attitude).0,
            target_attitude_max: max_arg(&self.target_attitude).0,
            sun_max: max_arg(&self.sun).0,
            velocity_argmax: vi,
        }
    }
}

/// Angular velocity of a rotation sequence at every sample by a `w`-point Fornberg stencil on the
/// rotation logarithm (shifted inwards at the ends).
pub fn angular_velocity_series(rot: &[Matrix3<f64>], t: &[f64], w: usize) -> Vec<Vector3<f64>> {
    (0..rot.len()).map(|k| angular_velocity_stencil(rot, t, k, w)).collect()
}

/// Map a joint solution back to N and compare with the input samples (on the evaluator's
/// facility, with its arm).
pub fn inverse_map(
    samples: &[Sample],
    d: &LegData,
    ev: &Evaluator,
    lx: &LegX,
    set: &MapSettings,
    sol: &PathEval,
) -> ValidationSeries {
    let (fac, arm) = (ev.facility(), ev.arm());
    let mounts = Mounts::new(fac, set.scale, d.hemisphere);
    let rs: Vec<Matrix3<f64>> = (0..d.len()).map(|k| lx.b(d.tau[k]) * d.a[k]).collect();
    let w_ref = angular_velocity_series(&rs, &d.t, 7);
    let s_f = fac.lamp_axis();
    let mut out = ValidationSeries::default();
    for (k, s) in samples.iter().enumerate() {
        let [r1, r2] = &sol.robots[k];
        // The rail robot's base where the rail puts it (its planned position unless the rail
        // follows a curve; then its offset and speed come from the commanded rail axis).
        let (rail, rail_rate) = (sol.scene[k].rail, sol.scene[k].rail_rate);
        let base = mounts.bases_at_rail(rail);
        let rail_v = |slot: usize| (rail_rate != 0.0 && mounts.rail_slot == slot).then(|| mounts.rail_axis * rail_rate);
        let e1 = base[0].compose(&r1.frames.flange);
        let e2 = base[1].compose(&r2.frames.flange);
        let cam = e1.compose(&mounts.camera_in_flange);
        let tgt = e2.compose(&mounts.flange_in_target.inverse());
        let rt = rs[k].transpose();
        let rel = (cam.p - tgt.p) / set.scale;
        let r_rec = rt * rel;
        let c_nc = rt * cam.r;
        let c_nt = rt * tgt.r;
        let s_rec = rt * s_f;
        // Velocity from the joint speeds: flange twist of robot 1 in F, carried to the camera.
        let j = arm.jacobian_of(&r1.frames);
        let tw = j * nalgebra::Vector6::from_row_slice(&r1.qd);
        let base_r = mounts.base[0].r;
        let v_fl = base_r * Vector3::new(tw[0], tw[1], tw[2]);
        let w_fl = base_r * Vector3::new(tw[3], tw[4], tw[5]);
        let mut v_cam = v_fl + w_fl.cross(&(cam.p - e1.p));
        if let Some(v) = rail_v(0) {
            v_cam += v;
        }
        if lx.curves.on(Dof::Distance) || rail_v(1).is_some() {
            // The target centre moves (along the lamp axis on a distance curve; with robot 2's
            // base on a moving rail its joints must hold it still): its velocity from robot 2's
            // joint speeds (and the rail), carried to the centre, is subtracted.
            let j2 = arm.jacobian_of(&r2.frames);
            let tw2 = j2 * nalgebra::Vector6::from_row_slice(&r2.qd);
            let b2 = mounts.base[1].r;
            let v_fl2 = b2 * Vector3::new(tw2[0], tw2[1], tw2[2]);
            let w_fl2 = b2 * Vector3::new(tw2[3], tw2[4], tw2[5]);
            v_cam -= v_fl2 + w_fl2.cross(&(tgt.p - e2.p));
            if let Some(v) = rail_v(1) {
                v_cam -= v;
            }
        }
        let v_rec = rt * (v_cam * (fac.time_scale / set.scale) - w_ref[k].cross(&rel));
        out.position.push((r_rec - s.r).norm());
        let dv = (v_rec - s.v).norm();
        out.velocity.push(dv);
        out.velocity_relative.push(dv / s.v.norm().max(1e-300));
        out.camera_attitude.push(angle_between(&c_nc, &quat_to_matrix(&s.q_nc)));
        out.target_attitude.push(angle_between(&c_nt, &quat_to_matrix(&s.q_nt)));
        out.sun.push(s_rec.cross(&s.sun).norm().atan2(s_rec.dot(&s.sun)));
    }
    out
}

/// Result of the FK(IK) check.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct FkIkCheck {
    pub poses: usize,
    pub solutions: usize,
    pub position_max: f64,
    pub attitude_max: f64,
}

/// FK(IK(p)) = p on `n` random reachable poses (joints uniform in the limits, seeded).
pub fn fk_ik_check(n: usize, seed: u64) -> FkIkCheck {
    let arm = Arm::gp12();
    let mut rng = crate::rng::XorShift64::new(seed | 1);
    let mut out = FkIkCheck {
        poses: n,
        solutions: 0,
        position_max: 0.0,
        attitude_max: 0.0,
    };
    let lim = arm.spec.limits();
    for _ in 0..n {
        let mut q = [0.0; 6];
        for i in 0..6 {
            q[i] = rng.uniform(lim[i].0, lim[i].1);
        }
        let p = arm.fk(&q);
        for s in arm.ik_all(&p) {
            let f = arm.fk(&s.joints);
            out.solutions += 1;
            out.position_max = out.position_max.max((f.p - p.p).norm());
            out.attitude_max = out.attitude_max.max(angle_between(&f.r, &p.r));
        }
    }
    out
}

/// Natural cubic spline through `(t_i, y_i)` (scalar), with derivative.
#[derive(Debug, Clone)]
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl Spline {
    pub fn new(t: &[f64], y: &[f64]) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Thomas algorithm for the second derivatives (natural ends).
            let mut a = vec![0.0; n];
            let mut b = vec![0.0; n];
            let mut c = vec![0.0; n];
            let mut r = vec![0.0; n];
            b[0] = 1.0;
            b[n - 1] = 1.0;
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                a[i] = h0;
                b[i] = 2.0 * (h0 + h1);
                c[i] = h1;
                r[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            }
            for i in 1..n {
                let w = a[i] / b[i - 1];
                b[i] -= w * c[i - 1];
                r[i] -= w * r[i - 1];
            }
            m[n - 1] = r[n - 1] / b[n - 1];
            for i in (0..n - 1).rev() {
                m[i] = (r[i] - c[i] * m[i + 1]) / b[i];
            }
        }
        Self {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    fn seg(&self, x: f64) -> usize {
        let n = self.t.len();
        match self.t.binary_search_by(|v| v.total_cmp(&x)) {
            Ok(i) => i.min(n - 2),
            Err(i) => i.saturating_sub(1).min(n - 2),
        }
    }

    /// Value and first derivative at `x`.
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let i = self.seg(x);
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - x) / h;
        let b = (x - self.t[i]) / h;
        let y = a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * self.m[i] + (b * b * b - b) * self.m[i + 1]) * h * h / 6.0;
        let dy = (self.y[i + 1] - self.y[i]) / h
            + (-(3.0 * a * a - 1.0) * self.m[i] + (3.0 * b * b - 1.0) * self.m[i + 1]) * h / 6.0;
        (y, dy)
    }
}

/// Result of the thesis' Jacobian validation.
#[derive(Debug, Clone, serde::Serialize)]
pub struct IvkCheck {
    pub waypoints: usize,
    pub samples: usize,
    /// Largest |integral of IVK speeds - IK angle| over joints and samples [deg].
    pub max_error_deg: f64,
    /// (time, per-joint error in deg) at every sample, for plots.
    pub series: Vec<(f64, [f64; 6])>,
}

/// Task-space trajectory: position and Z-Y-X Euler angles as natural cubic splines over
/// waypoints; exact velocity and angular velocity from the spline derivatives.
pub struct TaskSpline {
    comps: Vec<Spline>,
}

impl TaskSpline {
    /// `way[i] = (t, [x, y, z, yaw, pitch, roll])`.
    pub fn new(way: &[(f64, [f64; 6])]) -> Self {
        let t: Vec<f64> = way.iter().map(|w| w.0).collect();
        let comps = (0..6)
            .map(|c| Spline::new(&t, &way.iter().map(|w| w.1[c]).collect::<Vec<_>>()))
            .collect();
        Self { comps }
    }

    /// Pose, linear and angular velocity (in the base frame) at time `t`.
    pub fn at(&self, t: f64) -> (Pose, Vector3<f64>, Vector3<f64>) {
        let e: Vec<(f64, f64)> = self.comps.iter().map(|s| s.eval(t)).collect();
        let (yaw, pitch, roll) = (e[3].0, e[4].0, e[5].0);
        let rz = rodrigues(&Vector3::z(), yaw);
        let ry = rodrigues(&Vector3::y(), pitch);
        let rx = rodrigues(&Vector3::x(), roll);
        let r = rz * ry * rx;
        let w = Vector3::z() * e[3].1 + rz * Vector3::y() * e[4].1 + rz * ry * Vector3::x() * e[5].1;
        (
            Pose::new(r, Vector3::new(e[0].0, e[1].0, e[2].0)),
            Vector3::new(e[0].1, e[1].1, e[2].1),
            w,
        )
    }
}

/// The thesis' Jacobian validation on a spline through `way`, sampled at `n` intervals; IVK
/// speeds are integrated on each interval with 5-point Gauss–Legendre quadrature.
pub fn ivk_integration_check(way: &[(f64, [f64; 6])], n: usize) -> IvkCheck {
    let arm = Arm::gp12();
    let sp = TaskSpline::new(way);
    let (t0, t1) = (way[0].0, way[way.len() - 1].0);
    let mut tracker = IkTracker::new(WristPreference::default());
    let ik_at = |tr: &mut IkTracker, t: f64| -> Joints { tr.next(&arm, &sp.at(t).0).0 };
    // Gauss–Legendre 5 nodes on [-1, 1].
    const GL: [(f64, f64); 5] = [
        (0.0, 0.568_888_888_888_888_9),
        (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];
    let mut q_int = ik_at(&mut tracker, t0);
    let mut series = Vec::with_capacity(n + 1);
    series.push((t0, [0.0; 6]));
    let mut max_err = 0.0f64;
    let h = (t1 - t0) / n as f64;
    for i in 0..n {
        let (a, b) = (t0 + h * i as f64, t0 + h * (i + 1) as f64);
        let mut inc = [0.0; 6];
        for (xi, wi) in GL {
            let t = 0.5 * (a + b) + 0.5 * (b - a) * xi;
            // IVK at the IK angles of this instant (IK of the exact pose).
            let mut probe = tracker.clone();
            let q = ik_at(&mut probe, t);
            let (_, v, w) = sp.at(t);
            let qd = arm.ivk(&q, &v, &w);
            for j in 0..6 {
                inc[j] += 0.5 * (b - a) * wi * qd[j];
            }
        }
        for j in 0..6 {
            q_int[j] += inc[j];
        }
        let q_ik = ik_at(&mut tracker, b);
        let mut e = [0.0; 6];
        for j in 0..6 {
            e[j] = (q_int[j] - q_ik[j]).to_degrees();
            max_err = max_err.max(e[j].abs());
        }
        series.push((b, e));
    }
    IvkCheck {
        waypoints: way.len(),
        samples: n,
        max_error_deg: max_err,
        series,
    }
}

/// Default waypoints for the Jacobian validation: a loop in front of the robot (base frame),
/// away from singularities, 60 s long.
pub fn default_waypoints() -> Vec<(f64, [f64; 6])> {
    vec![
        (0.0, [0.80, 0.00, 1.00, 0.0, 1.2, 0.0]),
        (10.0, [0.85, 0.25, 1.10, 0.3, 1.3, 0.2]),
        (20.0, [0.70, 0.35, 0.90, 0.5, 1.1, -0.2]),
        (30.0, [0.60, 0.10, 0.80, 0.2, 1.0, 0.4]),
        (40.0, [0.75, -0.20, 0.95, -0.3, 1.25, 0.1]),
        (50.0, [0.90, -0.10, 1.15, -0.1, 1.35, -0.3]),
        (60.0, [0.80, 0.00, 1.00, 0.0, 1.2, 0.0]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_and_differentiates_a_cubic_exactly_inside() {
        let t: Vec<f64> = (0..8).map(|i| i as f64).collect();
        let y: Vec<f64> = t.iter().map(|x| 2.0 * x + 1.0).collect();
        let s = Spline::new(&t, &y);
        let (v, d) = s.eval(3.3);
        assert!((v - 7.6).abs() < 1e-12 && (d - 2.0).abs() < 1e-12);
    }
}
