//! Integration tests of `raffaello::optimize` (trust-region SQP) on Hock–Schittkowski-style
//! problems with known optima, many-constraint problems, elastic mode, infeasibility and
//! status reporting.

#[path = "../support/problems.rs"]
mod problems;

use problems::TestProblem;
use raffaello::optimize::{sqp, Evaluation, Problem, SqpResult, SqpSettings, SqpStatus};

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max)
}

fn settings() -> SqpSettings {
    SqpSettings {
        verbose: std::env::var("SQP_VERBOSE").is_ok(),
        ..SqpSettings::default()
    }
}

fn solve(p: &TestProblem) -> SqpResult {
    let r = sqp(p, &p.x0, &settings());
    eprintln!(
        "{:>18}: {:?} it {:>3} evals {:>4} |x-x*| {:.1e} |f-f*| {:.1e} viol {:.1e} {:.4} s",
        p.name,
        r.status,
        r.iterations,
        r.evaluations,
        dist(&r.x, &p.x_star),
        (r.cost - p.f_star).abs(),
        r.max_violation,
        r.seconds
    );
    r
}

/// Stated accuracy: `‖x − x*‖∞ <= 1e-5`, `|f − f*| <= 1e-6 (1 + |f*|)`, `max g <= 1e-6`.
fn assert_optimal(p: &TestProblem, r: &SqpResult) {
    assert_eq!(r.status, SqpStatus::Converged, "{}: {r:?}", p.name);
    assert!(r.max_violation <= 1e-6, "{}: violation {}", p.name, r.max_violation);
    assert!(
        dist(&r.x, &p.x_star) <= 1e-5,
        "{}: x {:?} vs {:?}",
        p.name,
        r.x,
        p.x_star
    );
    assert!(
        (r.cost - p.f_star).abs() <= 1e-6 * (1.0 + p.f_star.abs()),
        "{}: f {} vs {}",
        p.name,
        r.cost,
        p.f_star
    );
}

#[test]
fn optimize_standard_problems_reach_known_optima() {
    for p in problems::standard_set() {
        let r = solve(&p);
        assert_optimal(&p, &r);
        assert_eq!(r.log.len(), r.iterations);
    }
}

#[test]
fn optimize_thousands_of_redundant_constraints() {
    let p = problems::redundant_sphere(3000, 8000);
    let r = solve(&p);
    assert_optimal(&p, &r);
    // the near-active filter leaves the 8000 loose half-planes out of most QPs
    let last = r.log.last().unwrap();
    assert!(last.linearised < 11_000, "linearised {}", last.linearised);
}

#[test]
fn optimize_elastic_mode_recovers_from_infeasible_linearisation() {
    let p = problems::far_disc();
    let r = solve(&p);
    assert_optimal(&p, &r);
    assert!(r.log[0].elastic, "first QP must be elastic");
    // without elastic mode the same start is a reported QP failure, not a panic
    let r = sqp(
        &p,
        &p.x0,
        &SqpSettings {
            elastic_mode: false,
            ..settings()
        },
    );
    assert!(matches!(r.status, SqpStatus::QpFailure(_)), "{:?}", r.status);
}

#[test]
fn optimize_reports_local_infeasibility_with_violation() {
    let p = problems::disjoint_discs();
    let r = solve(&p);
    assert_eq!(r.status, SqpStatus::ConvergedInfeasible, "{r:?}");
    assert!(dist(&r.x, &p.x_star) < 1e-3, "{:?}", r.x);
    assert!((r.max_violation - 1.25).abs() < 1e-4, "{}", r.max_violation);
    assert!(r.worst_index < 2);
}

#[test]
fn optimize_iteration_limit_is_a_status() {
    let p = problems::rosenbrock_disc();
    let r = sqp(
        &p,
        &p.x0,
        &SqpSettings {
            max_iterations: 3,
            ..settings()
        },
    );
    assert_eq!(r.status, SqpStatus::IterationLimit);
    assert_eq!(r.iterations, 3);
    assert_eq!(r.log.len(), 3);
    assert!(r.cost.is_finite());
    // the log serialises
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("IterationLimit"));
}

struct Nan {
    /// cost and constraint are NaN for x0 > cut
    cut: f64,
}
impl Problem for Nan {
    fn dim(&self) -> usize {
        2
    }
    fn lower(&self) -> Vec<f64> {
        vec![-3.0, -3.0]
    }
    fn upper(&self) -> Vec<f64> {
        vec![3.0, 3.0]
    }
    fn eval(&self, x: &[f64]) -> Evaluation {
        let bad = x[0] > self.cut;
        let v = |y: f64| if bad { f64::NAN } else { y };
        // min (x0-1)² + (x1-1)² s.t. x0 + x1 <= 1  →  (0.5, 0.5)
        Evaluation {
            cost: v((x[0] - 1.0).powi(2) + (x[1] - 1.0).powi(2)),
            g: vec![v(x[0] + x[1] - 1.0)],
        }
    }
}

#[test]
fn optimize_non_finite_values_are_statuses() {
    // NaN at the start point
    let r = sqp(&Nan { cut: -10.0 }, &[0.0, 0.0], &settings());
    assert_eq!(r.status, SqpStatus::NonFiniteEvaluation);
    // NaN region next to the path: trial points there are rejected, the run still converges
    let r = sqp(
        &Nan { cut: 0.7 },
        &[-2.0, 2.5],
        &SqpSettings {
            initial_trust_radius: 0.5,
            ..settings()
        },
    );
    assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
    assert!(dist(&r.x, &[0.5, 0.5]) < 1e-6, "{:?}", r.x);
    // inconsistent input
    let r = sqp(&Nan { cut: 10.0 }, &[0.0], &settings());
    assert!(matches!(r.status, SqpStatus::InvalidInput(_)));
}

#[test]
fn optimize_leg_like_problem_beats_grid_search() {
    let p = problems::leg_like(50); // 8050 constraints
    let lo = p.lower();
    let hi = p.upper();
    // coarse grid: best feasible point
    let (na, nb, nc) = (48, 9, 9);
    let mut best = (f64::INFINITY, vec![0.0; 3]);
    for a in 0..na {
        for b in 0..nb {
            for c in 0..nc {
                let x = [
                    lo[0] + (hi[0] - lo[0]) * a as f64 / (na - 1) as f64,
                    lo[1] + (hi[1] - lo[1]) * b as f64 / (nb - 1) as f64,
                    lo[2] + (hi[2] - lo[2]) * c as f64 / (nc - 1) as f64,
                ];
                let e = p.eval(&x);
                if e.max_violation().0 <= 0.0 && e.cost < best.0 {
                    best = (e.cost, x.to_vec());
                }
            }
        }
    }
    assert!(best.0.is_finite());
    let r = sqp(&p, &best.1, &settings());
    eprintln!(
        "leg_like: grid best {:.6} at {:?}; sqp {:?} {:.8} at {:?}, {} it, {} evals",
        best.0, best.1, r.status, r.cost, r.x, r.iterations, r.evaluations
    );
    assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
    assert!(r.max_violation <= 1e-6);
    assert!(r.cost <= best.0 + 1e-12);
    // and from the standard start
    let r0 = solve(&p);
    assert_eq!(r0.status, SqpStatus::Converged, "{r0:?}");
    assert!(r0.max_violation <= 1e-6);
    assert!(r0.log.iter().all(|l| l.linearised <= p.num_constraints()));
}
