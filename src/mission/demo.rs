//! Built-in demo missions (docs/method.md §9): a camera spacecraft on ballistic arcs around 25143
//! Itokawa (or 101955 Bennu, for tests), joined by impulsive manoeuvres, with arcs that cross
//! the target equator so that legs arise from both cuts, as in the thesis' fig. 2.
//!
//! # Model (all in SI units; N = ICRF-aligned axes centred on the target's centre of mass)
//!
//! - **Gravity**: point mass, `a = -GM r / |r|^3`; no SRP, no third body, no irregular field.
//! - **Integrator**: classical fixed-step RK4, step [`RK4_STEP`] = 10 s; samples every
//!   [`SAMPLE_DT`] = 60 s (exact multiples of the step, so the samples are integrator nodes).
//! - **Arcs**: waypoints are given in the pole frame P (= T at rotation angle 0) as
//!   (longitude relative to the Sun's longitude in P at t = 0, latitude, radius) and a time of
//!   flight (see [`WAYPOINTS`]). Each arc starts where the previous one ended (position
//!   continuous) with the initial velocity that makes the propagated arc hit its end waypoint
//!   at the end time (Newton shooting on the RK4 propagation, finite-difference Jacobian, miss
//!   below 1e-6 m). The velocity change at the join is the impulsive manoeuvre (a few cm/s);
//!   the join sample carries the post-manoeuvre velocity. Waypoint latitudes alternate sign, so
//!   each arc crosses the equator once. The sweep in longitude keeps the phase angle (Sun–
//!   target–camera) roughly within 30–130 deg, and the distance within about 1.1–2.2 km.
//! - **Target attitude** (IAU-style): `C_NT(t) = Rz(90 deg + RA) Rx(90 deg - Dec) Rz(W)`,
//!   `W = 2 pi t / P`, `W(0) = 0`. The pole given (RA, Dec) is the spin axis by the right-hand
//!   rule; for Itokawa (Dec -66.30 deg, near the south ecliptic pole) this is its retrograde
//!   rotation.
//! - **Sun direction**: the body's heliocentric two-body Kepler orbit (a, e, i, RAAN, argument
//!   of perihelion, ecliptic J2000) with mean anomaly [`MEAN_ANOMALY_EPOCH_DEG`] at t = 0, GM_sun
//!   = 1.32712440018e20 m^3/s^2, 1 AU = 1.495978707e11 m; the ecliptic position is rotated to
//!   the equatorial frame N by the obliquity 23.43928 deg; `s = -r_helio / |r_helio|`.
//! - **Camera attitude**: boresight at the target centre, `z_C = -r/|r|`; image "up" (`-y_C`)
//!   towards the target's pole: `y_C = -normalize(p - (p.z_C) z_C)` with `p` the pole in N
//!   (when `r` is within 1e-6 rad of the pole, the N z axis, then the N x axis, is used
//!   instead); `x_C = y_C x z_C`; `C_NC = [x_C y_C z_C]`.
//!
//! Deterministic: no random numbers; the same build gives the same mission bit for bit.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::body::TargetBody;
use super::legs::{pole_z, Hemisphere};
use super::{Mission, Sample};
use crate::rotation::matrix_to_quat;

/// Sampling step of the demo [s].
pub const SAMPLE_DT: f64 = 60.0;
/// RK4 integration step [s].
pub const RK4_STEP: f64 = 10.0;

/// Arc end points in the pole frame: (longitude from the Sun's longitude [deg], latitude [deg],
/// radius [m], duration of the arc ending there in 60 s samples). The first row is the start point (its sample
/// count is unused).
pub const WAYPOINTS: [(f64, f64, f64, usize); 8] = [
    (125.0, 12.0, 2200.0, 0),
    (110.0, -10.0, 1900.0, 420),
    (96.0, 13.0, 1600.0, 400),
    (82.0, -12.0, 1350.0, 380),
    (68.0, 10.0, 1250.0, 360),
    (54.0, -12.0, 1450.0, 440),
    (41.0, 11.0, 1800.0, 400),
    (30.0, -10.0, 2150.0, 420),
];

// The built-in bodies live in `super::body` (the demo uses them; `body` needs nothing of the
// demo); re-exported here, where the demo's callers name them.
pub use super::body::{Body, Kepler, UnknownBody, AU, GM_SUN, MEAN_ANOMALY_EPOCH_DEG, OBLIQUITY_DEG};

/// Something the generator did on purpose, for checking the segmentation.
#[derive(Debug, Clone, PartialEq)]
pub enum DemoEvent {
    /// Impulsive manoeuvre: sample `index` is the first of the new arc and carries the
    /// post-manoeuvre velocity; `dv` [m/s] in N.
    Manoeuvre { index: usize, t: f64, dv: [f64; 3] },
    /// Equator crossing: sample `index` is the first in hemisphere `to`.
    EquatorCrossing { index: usize, t: f64, to: Hemisphere },
}

impl DemoEvent {
    /// Sample index of the event.
    pub fn index(&self) -> usize {
        match self {
            DemoEvent::Manoeuvre { index, .. } | DemoEvent::EquatorCrossing { index, .. } => *index,
        }
    }
}

/// A generated mission and its injected events (sorted by index).
#[derive(Debug, Clone, PartialEq)]
pub struct DemoMission {
    pub mission: Mission,
    pub events: Vec<DemoEvent>,
}

fn accel(gm: f64, r: &Vector3<f64>) -> Vector3<f64> {
    let d = r.norm();
    -gm * r / (d * d * d)
}

fn rk4(gm: f64, r: Vector3<f64>, v: Vector3<f64>, h: f64) -> (Vector3<f64>, Vector3<f64>) {
    let k1v = accel(gm, &r);
    let k1r = v;
    let k2v = accel(gm, &(r + k1r * (h / 2.0)));
    let k2r = v + k1v * (h / 2.0);
    let k3v = accel(gm, &(r + k2r * (h / 2.0)));
    let k3r = v + k2v * (h / 2.0);
    let k4v = accel(gm, &(r + k3r * h));
    let k4r = v + k3v * h;
    (
        r + (k1r + 2.0 * k2r + 2.0 * k3r + k4r) * (h / 6.0),
        v + (k1v + 2.0 * k2v + 2.0 * k3v + k4v) * (h / 6.0),
    )
}

/// Propagate `n` samples of `steps` RK4 steps each; returns the states at samples 1..=n.
fn propagate(gm: f64, r0: Vector3<f64>, v0: Vector3<f64>, n: usize, steps: usize) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let (mut r, mut v) = (r0, v0);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        for _ in 0..steps {
            (r, v) = rk4(gm, r, v, RK4_STEP);
        }
        out.push((r, v));
    }
    out
}

fn end_of(gm: f64, r0: Vector3<f64>, v0: Vector3<f64>, steps: usize) -> Vector3<f64> {
    propagate(gm, r0, v0, 1, steps).last().map_or(r0, |s| s.0)
}

/// Initial velocity that reaches `r1` from `r0` in `steps` RK4 steps (Newton shooting).
fn shoot(gm: f64, r0: Vector3<f64>, r1: Vector3<f64>, steps: usize) -> Vector3<f64> {
    let n = steps;
    let tof = steps as f64 * RK4_STEP;
    // Straight-line guess plus the mean gravity pull.
    let mut v = (r1 - r0) / tof - accel(gm, &((r0 + r1) * 0.5)) * (tof / 2.0);
    for _ in 0..30 {
        let miss = end_of(gm, r0, v, n) - r1;
        if miss.norm() < 1e-7 {
            break;
        }
        let dv = 1e-7;
        let mut jac = Matrix3::zeros();
        for j in 0..3 {
            let mut vp = v;
            vp[j] += dv;
            let col = (end_of(gm, r0, vp, n) - r1 - miss) / dv;
            jac.set_column(j, &col);
        }
        match jac.try_inverse() {
            Some(inv) => v -= inv * miss,
            None => v -= miss / tof,
        }
    }
    v
}

/// Camera attitude `C_NC` looking at the target centre from `r` (module doc).
pub fn camera_attitude(r: &Vector3<f64>, pole: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = -r.normalize();
    let mut up = Vector3::zeros();
    for cand in [*pole, Vector3::z(), Vector3::x()] {
        let u = cand - z * cand.dot(&z);
        if u.norm() > 1e-6 {
            up = u.normalize();
            break;
        }
    }
    let y = -up;
    let x = y.cross(&z);
    matrix_to_quat(&Matrix3::from_columns(&[x, y, z]))
}

/// Generate the demo mission for `body` (module doc), sampled every [`SAMPLE_DT`].
pub fn demo(body: Body) -> DemoMission {
    build(body, (SAMPLE_DT / RK4_STEP) as usize)
}

/// The same trajectory sampled every `sample_dt` [s] instead of [`SAMPLE_DT`]. `sample_dt` must
/// be a multiple of [`RK4_STEP`] that divides every arc duration (i.e. a divisor of 1200 s:
/// 10, 20, 30, 40, 60, 120, 300, 600, 1200 s ...); otherwise `None`. The integrator takes the
/// same steps whatever the sampling, so `demo_sampled(b, 30.0)` subsampled every second sample
/// equals `demo(b)` bit for bit.
pub fn demo_sampled(body: Body, sample_dt: f64) -> Option<DemoMission> {
    let steps = (sample_dt / RK4_STEP).round();
    if steps.is_nan() || steps < 1.0 || (steps * RK4_STEP - sample_dt).abs() > crate::tolerance::TIME_S {
        return None;
    }
    let steps = steps as usize;
    let arc_steps = (SAMPLE_DT / RK4_STEP) as usize;
    if WAYPOINTS.iter().skip(1).any(|w| (w.3 * arc_steps) % steps != 0) {
        return None;
    }
    Some(build(body, steps))
}

fn build(body: Body, steps_per_sample: usize) -> DemoMission {
    let sample_dt = steps_per_sample as f64 * RK4_STEP;
    let arc_steps = (SAMPLE_DT / RK4_STEP) as usize;
    let gm = body.gm();
    let q_np = body.q_np();
    let s_p = q_np.inverse_transform_vector(&body.sun_dir(0.0));
    let lon_sun = s_p.y.atan2(s_p.x);
    let point = |(dlon, lat, rad, _): (f64, f64, f64, usize)| -> Vector3<f64> {
        let (lon, lat) = (lon_sun + dlon.to_radians(), lat.to_radians());
        q_np * Vector3::new(
            rad * lat.cos() * lon.cos(),
            rad * lat.cos() * lon.sin(),
            rad * lat.sin(),
        )
    };

    let mut states: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
    let mut events = Vec::new();
    let mut r = point(WAYPOINTS[0]);
    let mut v_prev: Option<Vector3<f64>> = None;
    for wp in WAYPOINTS.iter().skip(1) {
        let total = wp.3 * arc_steps;
        let n = total / steps_per_sample;
        let v0 = shoot(gm, r, point(*wp), total);
        if let Some(vp) = v_prev {
            let dv = v0 - vp;
            let index = states.len();
            events.push(DemoEvent::Manoeuvre {
                index,
                t: index as f64 * sample_dt,
                dv: [dv.x, dv.y, dv.z],
            });
        }
        let arc = propagate(gm, r, v0, n, steps_per_sample);
        states.push((r, v0));
        let (mut r_end, mut v_end) = (r, v0);
        for (k, s) in arc.iter().enumerate() {
            if k + 1 < n {
                states.push(*s);
            }
            (r_end, v_end) = *s;
        }
        r = r_end;
        v_prev = Some(v_end);
    }
    if let Some(v) = v_prev {
        states.push((r, v));
    }

    let pole = body.pole();
    let samples: Vec<Sample> = states
        .iter()
        .enumerate()
        .map(|(k, (r, v))| {
            let t = k as f64 * sample_dt;
            Sample {
                t,
                r: *r,
                v: *v,
                q_nc: camera_attitude(r, &pole),
                q_nt: body.q_nt(t),
                sun: body.sun_dir(t),
            }
        })
        .collect();

    for k in 1..samples.len() {
        let (a, b) = (pole_z(&samples[k - 1]), pole_z(&samples[k]));
        let (ha, hb) = (Hemisphere::of_z(a), Hemisphere::of_z(b));
        if ha != hb {
            events.push(DemoEvent::EquatorCrossing {
                index: k,
                t: samples[k].t,
                to: hb,
            });
        }
    }
    events.sort_by_key(DemoEvent::index);
    DemoMission {
        mission: {
            let mut m = Mission::new(format!("demo-{}", body.name()), samples);
            m.body = Some(TargetBody::builtin(body));
            m
        },
        events,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pole_and_sun_are_unit_and_camera_looks_at_target() {
        let b = Body::Itokawa;
        assert!((b.q_nt(1234.0) * Vector3::z() - b.pole()).norm() < 1e-14);
        assert!((b.sun_dir(0.0).norm() - 1.0).abs() < 1e-14);
        let r = Vector3::new(1000.0, -200.0, 300.0);
        let q = camera_attitude(&r, &b.pole());
        assert!((q * Vector3::z() + r.normalize()).norm() < 1e-14);
        // Image "up" (-y_C) has a positive component along the pole.
        assert!((q * -Vector3::y()).dot(&b.pole()) > 0.0);
        // Over the pole: no NaN.
        let q = camera_attitude(&(b.pole() * 1500.0), &b.pole());
        assert!(q.coords.iter().all(|c| c.is_finite()));
    }

    #[test]
    fn sampling_options() {
        assert!(demo_sampled(Body::Bennu, 35.0).is_none());
        assert!(demo_sampled(Body::Bennu, 0.0).is_none());
        assert!(demo_sampled(Body::Bennu, 7.0).is_none());
    }
}
