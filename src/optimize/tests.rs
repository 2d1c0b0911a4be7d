//! Unit tests of the SQP building blocks and of the solver on the standard problems.

use nalgebra::{DMatrix, DVector};

use super::problems::*;
use super::qp::{QpData, QpMode, QpOutcome};
use super::solver::damped_bfgs;
use super::*;

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max)
}

#[test]
fn settings_defaults_and_serde_roundtrip() {
    let s = SqpSettings::default();
    assert_eq!(s.max_iterations, 100);
    assert_eq!(s.initial_trust_radius, 0.1);
    let json = serde_json::to_string(&s).unwrap();
    let back: SqpSettings = serde_json::from_str(&json).unwrap();
    assert_eq!(s, back);
    // partial tables keep the defaults
    let partial: SqpSettings = serde_json::from_str(r#"{"max_iterations": 7, "verbose": true}"#).unwrap();
    assert_eq!(partial.max_iterations, 7);
    assert!(partial.verbose);
    assert_eq!(partial.kkt_tol, s.kkt_tol);
}

#[test]
fn settings_validate_every_setting() {
    assert_eq!(SqpSettings::default().validate(), Ok(()));
    // Infinity is a valid band: linearise everything.
    let all = SqpSettings {
        active_band: f64::INFINITY,
        ..SqpSettings::default()
    };
    assert_eq!(all.validate(), Ok(()));
    let bad: [(&str, SqpSettings); 8] = [
        (
            "max_iterations",
            SqpSettings {
                max_iterations: 0,
                ..SqpSettings::default()
            },
        ),
        (
            "kkt_tol",
            SqpSettings {
                kkt_tol: f64::NAN,
                ..SqpSettings::default()
            },
        ),
        (
            "feasibility_tol",
            SqpSettings {
                feasibility_tol: -1e-6,
                ..SqpSettings::default()
            },
        ),
        (
            "active_band",
            SqpSettings {
                active_band: 0.0,
                ..SqpSettings::default()
            },
        ),
        (
            "expand_ratio",
            SqpSettings {
                expand_ratio: 0.2,
                ..SqpSettings::default()
            },
        ),
        (
            "max_penalty",
            SqpSettings {
                max_penalty: 0.5,
                ..SqpSettings::default()
            },
        ),
        (
            "bfgs_damping",
            SqpSettings {
                bfgs_damping: 1.0,
                ..SqpSettings::default()
            },
        ),
        (
            "qp_max_iterations",
            SqpSettings {
                qp_max_iterations: 0,
                ..SqpSettings::default()
            },
        ),
    ];
    for (name, s) in bad {
        match s.validate() {
            Err(SettingsError::Out { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    // The trust radii and steps keep their one message, and sqp refuses bad settings as data.
    let s = SqpSettings {
        initial_trust_radius: -1.0,
        ..SqpSettings::default()
    };
    assert_eq!(s.validate(), Err(SettingsError::TrustOrStep));
    let p = hs21();
    let r = sqp(
        &p,
        &p.x0,
        &SqpSettings {
            qp_tol: 0.0,
            ..SqpSettings::default()
        },
    );
    assert!(
        matches!(&r.status, SqpStatus::InvalidInput(m) if m.contains("qp_tol")),
        "{:?}",
        r.status
    );
}

#[test]
fn finite_differences_are_accurate_and_stay_in_bounds() {
    struct P;
    impl Problem for P {
        fn dim(&self) -> usize {
            2
        }
        fn lower(&self) -> Vec<f64> {
            vec![0.0, -1.0]
        }
        fn upper(&self) -> Vec<f64> {
            vec![1.0, 1.0]
        }
        fn eval(&self, x: &[f64]) -> Evaluation {
            assert!(
                x[0] >= 0.0 && x[0] <= 1.0 && x[1] >= -1.0 && x[1] <= 1.0,
                "outside bounds: {x:?}"
            );
            Evaluation {
                cost: x[0].exp() * x[1].sin(),
                g: vec![x[0] * x[0] * x[1], x[1].cos()],
            }
        }
    }
    for x in [[0.3, 0.2], [0.0, 1.0], [1.0, -1.0]] {
        let fd = finite_difference_jacobian(&P, &x, 6e-6).unwrap();
        let gf = [x[0].exp() * x[1].sin(), x[0].exp() * x[1].cos()];
        let jac = [2.0 * x[0] * x[1], x[0] * x[0], 0.0, -x[1].sin()];
        assert!(dist(&fd.cost_gradient, &gf) < 1e-8, "{:?} vs {gf:?}", fd.cost_gradient);
        assert!(dist(&fd.jacobian, &jac) < 1e-8, "{:?} vs {jac:?}", fd.jacobian);
        assert_eq!(fd.evaluations, 5);
    }
    // forward differences: n evaluations, inside the box, error ~ ½ h |∂²F| with h ≈ 1.5e-8
    for x in [[0.3, 0.2], [0.0, 1.0], [1.0, -1.0]] {
        let at = P.eval(&x);
        let st = {
            let step = super::fd::FdStep {
                scheme: FdScheme::Forward,
                rel_step: 1.5e-8,
                parallel: false,
            };
            super::fd::Stencil::build(&P, &x, &P.lower(), &P.upper(), step, 2).unwrap()
        };
        assert_eq!(st.evaluations(), 2);
        let mut g = vec![0.0; 2];
        st.cost_gradient(at.cost, &mut g);
        let mut jac = Vec::new();
        st.jacobian(&at.g, &mut jac);
        let gf = [x[0].exp() * x[1].sin(), x[0].exp() * x[1].cos()];
        let jr = [2.0 * x[0] * x[1], x[0] * x[0], 0.0, -x[1].sin()];
        assert!(dist(&g, &gf) < 1e-7, "{g:?} vs {gf:?}");
        assert!(dist(&jac, &jr) < 1e-7, "{jac:?} vs {jr:?}");
    }
}

#[test]
fn forward_differences_and_the_scaled_start_reach_the_same_optima_as_before() {
    // the former defaults (central differences, identity start) and the new ones agree
    let old = SqpSettings {
        fd_scheme: FdScheme::Central,
        hessian_start: HessianStart::Identity,
        curvature_from_rejections: false,
        ..SqpSettings::default()
    };
    for p in standard_set() {
        let a = sqp(&p, &p.x0, &SqpSettings::default());
        let b = sqp(&p, &p.x0, &old);
        assert_eq!(a.status, SqpStatus::Converged, "{}", p.name);
        assert_eq!(b.status, SqpStatus::Converged, "{}", p.name);
        assert!(dist(&a.x, &b.x) < 1e-6, "{}: {:?} vs {:?}", p.name, a.x, b.x);
        assert!((a.cost - b.cost).abs() < 1e-8 * (1.0 + b.cost.abs()), "{}", p.name);
    }
}

#[test]
fn damped_bfgs_keeps_positive_definite() {
    let mut b = DMatrix::<f64>::identity(3, 3);
    // negative curvature: plain BFGS would lose definiteness
    let s = DVector::from_vec(vec![1.0, 0.5, -0.2]);
    let y = DVector::from_vec(vec![-1.0, 0.1, 0.3]);
    assert!(damped_bfgs(&mut b, &s, &y, 0.2));
    let eig = b.clone().symmetric_eigen().eigenvalues;
    assert!(eig.iter().all(|&e| e > 0.0), "{eig}");
    // secant equation holds for positive curvature
    let mut b = DMatrix::<f64>::identity(2, 2);
    let s = DVector::from_vec(vec![1.0, 0.0]);
    let y = DVector::from_vec(vec![3.0, 1.0]);
    assert!(damped_bfgs(&mut b, &s, &y, 0.2));
    assert!(((&b * &s) - &y).norm() < 1e-12);
}

#[test]
fn qp_plain_elastic_and_infeasible() {
    // min ½|d|² + (-1,-1)ᵀd  s.t.  d1 + d2 <= 0.5 (c = -0.5), |d| <= 2
    let b = DMatrix::<f64>::identity(2, 2);
    let grad = [-1.0, -1.0];
    let jac = [1.0, 1.0];
    let du = [2.0, 2.0];
    let dl = [-2.0, -2.0];
    let c = [-0.5];
    let qp = QpData {
        b: &b,
        grad: &grad,
        jac: &jac,
        c: &c,
        du: &du,
        dl: &dl,
    };
    match qp.solve(QpMode::Plain, 200, defaults::QP_TOL) {
        QpOutcome::Solved(s) => {
            assert!(dist(&s.d, &[0.25, 0.25]) < 1e-7, "{:?}", s.d);
            assert!((s.lambda[0] - 0.75).abs() < 1e-6, "{:?}", s.lambda);
        }
        _ => panic!("plain QP should solve"),
    }
    // infeasible linearisation: d1 + d2 <= -10 within |d| <= 2
    let c = [10.0];
    let qp = QpData {
        b: &b,
        grad: &grad,
        jac: &jac,
        c: &c,
        du: &du,
        dl: &dl,
    };
    assert!(matches!(
        qp.solve(QpMode::Plain, 200, defaults::QP_TOL),
        QpOutcome::Infeasible
    ));
    match qp.solve(
        QpMode::Elastic {
            cost_weight: 0.0,
            rho: 1.0,
        },
        200,
        defaults::QP_TOL,
    ) {
        QpOutcome::Solved(s) => assert!((qp.linear_violation(&s.d) - 6.0).abs() < 1e-6),
        _ => panic!("feasibility LP should solve"),
    }
}

fn check(p: &TestProblem, tol_x: f64, tol_f: f64) -> SqpResult {
    let verbose = std::env::var("SQP_VERBOSE").is_ok();
    let r = sqp(
        p,
        &p.x0,
        &SqpSettings {
            verbose,
            ..SqpSettings::default()
        },
    );
    assert_eq!(r.status, SqpStatus::Converged, "{}: {:?}", p.name, r);
    assert!(r.max_violation <= 1e-6, "{}: violation {}", p.name, r.max_violation);
    assert!(
        dist(&r.x, &p.x_star) < tol_x,
        "{}: x {:?} vs {:?}",
        p.name,
        r.x,
        p.x_star
    );
    assert!(
        (r.cost - p.f_star).abs() < tol_f,
        "{}: f {} vs {}",
        p.name,
        r.cost,
        p.f_star
    );
    r
}

#[test]
fn solves_hs21() {
    check(&hs21(), 1e-6, 1e-8);
}

#[test]
fn solves_hs35() {
    check(&hs35(), 1e-5, 1e-8);
}

#[test]
fn solves_hs43() {
    check(&hs43(), 1e-5, 1e-7);
}

#[test]
fn solves_hs71_inequality() {
    check(&hs71_inequality(), 1e-5, 1e-6);
}

#[test]
fn solves_rosenbrock_disc() {
    check(&rosenbrock_disc(), 1e-5, 1e-6);
}

#[test]
fn solves_far_disc_through_elastic_mode() {
    let r = check(&far_disc(), 1e-6, 1e-8);
    assert!(r.log.iter().any(|l| l.elastic), "elastic mode expected");
}

#[test]
fn reports_local_infeasibility() {
    let p = disjoint_discs();
    let r = sqp(&p, &p.x0, &SqpSettings::default());
    assert_eq!(r.status, SqpStatus::ConvergedInfeasible, "{r:?}");
    assert!(dist(&r.x, &p.x_star) < 1e-3, "{:?}", r.x);
    assert!((r.max_violation - 1.25).abs() < 1e-4, "{}", r.max_violation);
}

#[test]
fn constraint_generation_matches_full_qp() {
    let p = leg_like(6);
    let a = sqp(&p, &p.x0, &SqpSettings::default());
    let b = sqp(
        &p,
        &p.x0,
        &SqpSettings {
            constraint_generation: false,
            ..SqpSettings::default()
        },
    );
    assert_eq!(a.status, SqpStatus::Converged);
    assert_eq!(b.status, SqpStatus::Converged);
    assert!(dist(&a.x, &b.x) < 1e-6, "{:?} vs {:?}", a.x, b.x);
    assert!(a.log.iter().zip(&b.log).all(|(u, v)| u.linearised <= v.linearised));
}

#[test]
fn a_tiny_trust_box_still_solves() {
    // One violated row `d1 + d2 <= -0.5` that no step inside the box can satisfy, in elastic
    // mode (the feasibility LP, then a large penalty): the optimum pushes both components to
    // the lower edge of the box, `d = (-h, -h)`, for every half-width h.
    let b = DMatrix::<f64>::identity(2, 2);
    let grad = [1.0, -2.0];
    let jac = [1.0, 1.0];
    let c = [0.5];
    for h in [1e-1, 1e-4, 1e-8, 1e-10] {
        let (du, dl) = ([h, h], [-h, -h]);
        let data = QpData {
            b: &b,
            grad: &grad,
            jac: &jac,
            c: &c,
            du: &du,
            dl: &dl,
        };
        for (w, rho) in [(0.0, 1.0), (1.0, 1e8)] {
            match data.solve(QpMode::Elastic { cost_weight: w, rho }, 200, defaults::QP_TOL) {
                QpOutcome::Solved(sol) => {
                    // Inside the box, and the violation as low as the box allows (to the
                    // solver's tolerance on the objective, whose constant part is 0.5).
                    assert!(
                        sol.d.iter().all(|v| v.abs() <= h * (1.0 + defaults::QP_TOL)),
                        "h = {h}: d = {:?}",
                        sol.d
                    );
                    let v = data.linear_violation(&sol.d);
                    assert!(v <= 0.5 - 2.0 * h + defaults::QP_TOL, "h = {h}, w = {w}: violation {v}");
                }
                QpOutcome::Infeasible => panic!("h = {h}, w = {w}: reported infeasible"),
                QpOutcome::Failed(m) => panic!("h = {h}, w = {w}: {m}"),
            }
        }
    }
}
