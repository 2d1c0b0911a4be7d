//! Mapping: natural constraints for any x, R_k s_k = s_F, the inverse map, velocity errors.

use proptest::prelude::*;
use raffaello::facility::Facility;
use raffaello::mapping::{scene, DiffScheme, LegData, MapSettings};
use raffaello::mission::demo::{demo, Body};
use raffaello::mission::legs::{segment, SegmentConfig};
use raffaello::mission::Mission;
use raffaello::rotation::{angle_between, quat_to_matrix};
use raffaello::validate::inverse_map;
use raffaello::verdict::solve_leg;
use std::sync::OnceLock;

fn mission() -> &'static (Mission, Vec<raffaello::mission::legs::Leg>) {
    static M: OnceLock<(Mission, Vec<raffaello::mission::legs::Leg>)> = OnceLock::new();
    M.get_or_init(|| {
        let m = demo(Body::Itokawa).mission;
        let legs = segment(&m, &SegmentConfig::default());
        (m, legs)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn natural_constraints_hold_for_any_x(x1 in -7.0f64..7.0, x2 in -0.05f64..0.05, x3 in 0.2f64..1.0, leg_pick in 0usize..100, inv in prop::sample::select(vec![2000.0, 669.0, 1000.0])) {
        let (m, legs) = mission();
        let leg = &legs[leg_pick % legs.len()];
        let samples = leg.samples(m);
        let scale = 1.0 / inv;
        let fac = Facility::default();
        let d = LegData::new(samples, &fac, leg.hemisphere);
        let set = MapSettings { scale, scheme: DiffScheme::Thesis };
        let sc = scene(&d, &fac, [x1, x2, x3], &set);
        let s_f = fac.lamp_axis();
        let mut worst = [0.0f64; 5];
        for (k, s) in samples.iter().enumerate() {
            let p = &sc[k];
            // R_k s_k = s_F
            worst[0] = worst[0].max((p.r * s.sun - s_f).norm());
            // phase angle
            let rel = p.camera.p - p.target.p;
            let phase_f = rel.normalize().dot(&s_f).clamp(-1.0, 1.0).acos();
            let phase_n = s.r.normalize().dot(&s.sun).clamp(-1.0, 1.0).acos();
            worst[1] = worst[1].max((phase_f - phase_n).abs());
            // relative attitude C_TC
            let c_tc_f = p.target.r.transpose() * p.camera.r;
            let c_tc_n = quat_to_matrix(&s.q_nt).transpose() * quat_to_matrix(&s.q_nc);
            worst[2] = worst[2].max(angle_between(&c_tc_f, &c_tc_n));
            // relative position in T over dL (relative to |r|)
            let rt_f = p.target.r.transpose() * rel / scale;
            let rt_n = quat_to_matrix(&s.q_nt).transpose() * s.r;
            worst[3] = worst[3].max((rt_f - rt_n).norm() / s.r.norm());
            // Sun in the camera frame
            let sc_f = p.camera.r.transpose() * s_f;
            let sc_n = quat_to_matrix(&s.q_nc).transpose() * s.sun;
            worst[4] = worst[4].max((sc_f - sc_n).norm());
        }
        for (i, w) in worst.iter().enumerate() {
            prop_assert!(*w < 1e-12, "natural constraint {i} broken by {w:e} at x = ({x1}, {x2}, {x3}), leg {}", leg.id);
        }
    }
}

#[test]
fn inverse_map_recovers_the_mission_and_measures_velocity_error() {
    let (m, legs) = mission();
    // Leg 5.1 of the demo has a large feasible region; take its best cell of a coarse grid.
    let leg = legs.iter().find(|l| l.id == "5.1").unwrap();
    let samples = leg.samples(m);
    let scale = 1.0 / 2000.0;
    let fac = Facility::default();
    let d = LegData::new(samples, &fac, leg.hemisphere);
    let ev = raffaello::constraints::Evaluator::new(&fac, scale, leg.hemisphere);
    let mut x = [0.0; 3];
    let mut best = f64::INFINITY;
    for i in 0..36 {
        for j in 0..9 {
            let c = [-3.1 + 6.2 * i as f64 / 36.0, 0.001, 0.2 + 0.1 * j as f64];
            let s = raffaello::verdict::summarize(&ev, &d, c, None);
            if s.g_max < best {
                best = s.g_max;
                x = c;
            }
        }
    }
    assert!(best < 0.0, "no feasible cell on leg 5.1: {best}");
    let mut errs = Vec::new();
    for scheme in [DiffScheme::Thesis, DiffScheme::HigherOrder] {
        let set = MapSettings { scale, scheme };
        let sol = solve_leg(&ev, &d, x, &set);
        let v = inverse_map(samples, &d, &ev, &raffaello::mapping::LegX::new(&fac, x), &set, &sol);
        let s = v.summary();
        println!("{scheme:?}: position {:.2e} m, velocity {:.2e} m/s (rel {:.2e}) at sample {}, camera att {:.2e} rad, target att {:.2e} rad, sun {:.2e} rad; IK failures {}",
            s.position_max, s.velocity_max, s.velocity_relative_max, s.velocity_argmax, s.camera_attitude_max, s.target_attitude_max, s.sun_max, sol.failures.len());
        // Positions and attitudes at machine precision (positions are mission metres: /dL amplifies).
        assert!(s.position_max < 1e-8, "position {:e}", s.position_max);
        assert!(s.camera_attitude_max < 1e-12 && s.target_attitude_max < 1e-12 && s.sun_max < 1e-12);
        // The velocity check is not an echo: it is non-zero...
        assert!(s.velocity_max > 0.0);
        errs.push(v);
    }
    let (thesis, high) = (&errs[0], &errs[1]);
    let n = thesis.velocity.len();
    let interior = thesis.velocity[3..n - 3].iter().cloned().fold(0.0, f64::max);
    let ends = thesis.velocity[0].max(thesis.velocity[n - 1]);
    println!(
        "thesis scheme: ends {ends:.3e}, interior max {interior:.3e}; higher order: max {:.3e}",
        high.summary().velocity_max
    );
    // ...largest at the leg ends with one-sided differences...
    assert!(ends > interior, "ends {ends:e} vs interior {interior:e}");
    // ...and lower with the higher-order option.
    assert!(high.summary().velocity_max < thesis.summary().velocity_max);
}

#[test]
fn anti_parallel_sun_is_handled() {
    // A sample whose Sun direction is exactly -s_F uses the fixed perpendicular axis.
    let (m, legs) = mission();
    let leg = &legs[0];
    let mut samples = leg.samples(m).to_vec();
    let fac = Facility::default();
    for s in samples.iter_mut().take(3) {
        s.sun = -fac.lamp_axis();
    }
    let d = LegData::new(&samples, &fac, leg.hemisphere);
    assert_eq!(d.align_antiparallel, 3);
    for (a, s) in d.a.iter().zip(&samples).take(3) {
        assert!((a * s.sun - fac.lamp_axis()).norm() < 1e-12);
    }
}

/// The x space: the x3 ends map to the facility's distance window, the SQP bounds are the
/// documented ones, and a point outside is refused with the coordinate named.
#[test]
fn x_space_bounds_and_distance_map() {
    use raffaello::mapping::{XError, XSpace, X3_RANGE};
    let fac = Facility::default();
    let [dmin, dmax] = fac.target_distance;
    assert_eq!(X3_RANGE, XSpace::X3);
    assert_eq!(fac.distance_of(XSpace::X3.0), dmin);
    assert_eq!(fac.distance_of(XSpace::X3.1), dmax);
    let mid = 0.5 * (XSpace::X3.0 + XSpace::X3.1);
    assert!((fac.distance_of(mid) - 0.5 * (dmin + dmax)).abs() < 1e-15);
    let (lo, hi) = XSpace { x2_max: 0.02 }.sqp_bounds();
    assert_eq!(lo, [-2.0 * std::f64::consts::PI, -0.02, 0.2]);
    assert_eq!(hi, [2.0 * std::f64::consts::PI, 0.02, 1.0]);
    assert!(XSpace::check_point([3.0, -0.01, 0.2]).is_ok());
    assert!(matches!(
        XSpace::check_point([0.0, f64::NAN, 0.5]),
        Err(XError::NotFinite { index: 2, .. })
    ));
    let e = XSpace::check_point([0.0, 0.0, 1.5]).unwrap_err();
    assert_eq!(e.to_string(), "x3 must lie in [0.2, 1], got 1.5");
}

/// One leg setup holds the facility and the scale once: the evaluator, the leg data and the
/// setup agree, a plan's lamp pose and rail are applied, and a piece keeps the setup.
#[test]
fn leg_setup_is_built_once_and_consistent() {
    use raffaello::app::LegSetup;
    let (m, legs) = mission();
    let leg = legs.iter().find(|l| l.mappable()).unwrap();
    let samples = leg.samples(m);
    let mut fac = Facility::default();
    fac.rail.position = 0.5;
    let s = LegSetup::new(&fac, 1.0 / 669.0, leg.hemisphere, samples);
    assert_eq!(s.facility(), s.evaluator().facility());
    assert_eq!(s.scale(), s.evaluator().scale);
    assert_eq!(s.facility().rail.position, 0.5);
    assert_eq!(s.data().hemisphere, leg.hemisphere);
    assert_eq!(s.data().len(), samples.len());
    let piece = s.piece(&samples[..10]);
    assert_eq!(piece.data().len(), 10);
    assert_eq!(piece.facility(), s.facility());
    assert_eq!(piece.scale(), s.scale());
    // Without a plan the base facility is used as it is.
    let t = raffaello::app::leg_setup(&fac, None, leg, samples, 1.0 / 2000.0).unwrap();
    assert_eq!(t.facility(), &fac);
    assert_eq!(t.scale(), 1.0 / 2000.0);
}
