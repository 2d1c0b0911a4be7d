//! Standard test problems with known optima (Hock–Schittkowski style), shared by the unit
//! tests of `raffaello::optimize`, the integration tests and the peer-comparison benchmark
//! (each includes this file as a module; its parent must have `Evaluation` and `Problem` of
//! `raffaello::optimize` in scope). Test fixtures only: not part of the library.
//!
//! Every problem is a [`TestProblem`]: a cost, a list of scalar constraints `g_i(x) <= 0`
//! (also usable one at a time, as the peer solvers need), bounds, a start point and the known
//! solution.

#![allow(dead_code)]

use super::{Evaluation, Problem};

type Scalar = Box<dyn Fn(&[f64]) -> f64 + Send + Sync>;

/// A test problem with scalar constraint functions and a known solution.
pub struct TestProblem {
    /// Short name (e.g. `"hs21"`).
    pub name: &'static str,
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
    /// Standard start point.
    pub x0: Vec<f64>,
    /// Known minimiser (or, for infeasible problems, the violation minimiser).
    pub x_star: Vec<f64>,
    /// Known optimal cost (for infeasible problems: the cost at `x_star`).
    pub f_star: f64,
    /// `true` if the problem has no feasible point.
    pub infeasible: bool,
    cost: Scalar,
    constraints: Vec<Scalar>,
}

impl TestProblem {
    #[allow(clippy::too_many_arguments)]
    fn new(
        name: &'static str,
        lower: Vec<f64>,
        upper: Vec<f64>,
        x0: Vec<f64>,
        x_star: Vec<f64>,
        f_star: f64,
        cost: Scalar,
        constraints: Vec<Scalar>,
    ) -> Self {
        Self {
            name,
            lower,
            upper,
            x0,
            x_star,
            f_star,
            infeasible: false,
            cost,
            constraints,
        }
    }
    /// Cost at `x`.
    pub fn cost(&self, x: &[f64]) -> f64 {
        (self.cost)(x)
    }
    /// Constraint `i` at `x`.
    pub fn constraint(&self, i: usize, x: &[f64]) -> f64 {
        (self.constraints[i])(x)
    }
    /// Number of constraints.
    pub fn num_constraints(&self) -> usize {
        self.constraints.len()
    }
}

impl Problem for TestProblem {
    fn dim(&self) -> usize {
        self.x0.len()
    }
    fn lower(&self) -> Vec<f64> {
        self.lower.clone()
    }
    fn upper(&self) -> Vec<f64> {
        self.upper.clone()
    }
    fn eval(&self, x: &[f64]) -> Evaluation {
        Evaluation {
            cost: self.cost(x),
            g: self.constraints.iter().map(|c| c(x)).collect(),
        }
    }
    fn constraint_name(&self, i: usize) -> String {
        format!("{}.g[{i}]", self.name)
    }
}

const INF: f64 = f64::INFINITY;

/// HS21: `min 0.01 x1² + x2² − 100` s.t. `10 x1 − x2 >= 10`, `2 <= x1 <= 50`,
/// `−50 <= x2 <= 50`; start `(−1, −1)` (outside the box, clamped); `x* = (2, 0)`, `f* = −99.96`.
pub fn hs21() -> TestProblem {
    TestProblem::new(
        "hs21",
        vec![2.0, -50.0],
        vec![50.0, 50.0],
        vec![-1.0, -1.0],
        vec![2.0, 0.0],
        -99.96,
        Box::new(|x| 0.01 * x[0] * x[0] + x[1] * x[1] - 100.0),
        vec![Box::new(|x| -(10.0 * x[0] - x[1] - 10.0))],
    )
}

/// HS35 (Beale): `min 9 − 8x1 − 6x2 − 4x3 + 2x1² + 2x2² + x3² + 2x1x2 + 2x1x3` s.t.
/// `x1 + x2 + 2x3 <= 3`, `x >= 0`; start `(0.5, 0.5, 0.5)`; `x* = (4/3, 7/9, 4/9)`, `f* = 1/9`.
pub fn hs35() -> TestProblem {
    TestProblem::new(
        "hs35",
        vec![0.0; 3],
        vec![INF; 3],
        vec![0.5; 3],
        vec![4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0],
        1.0 / 9.0,
        Box::new(|x| {
            9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                + 2.0 * x[0] * x[0]
                + 2.0 * x[1] * x[1]
                + x[2] * x[2]
                + 2.0 * x[0] * x[1]
                + 2.0 * x[0] * x[2]
        }),
        vec![Box::new(|x| x[0] + x[1] + 2.0 * x[2] - 3.0)],
    )
}

/// HS43 (Rosen–Suzuki), three nonlinear inequalities, box `[−10, 10]⁴` (inactive); start
/// `0`; `x* = (0, 1, 2, −1)`, `f* = −44`.
pub fn hs43() -> TestProblem {
    TestProblem::new(
        "hs43",
        vec![-10.0; 4],
        vec![10.0; 4],
        vec![0.0; 4],
        vec![0.0, 1.0, 2.0, -1.0],
        -44.0,
        Box::new(|x| {
            x[0] * x[0] + x[1] * x[1] + 2.0 * x[2] * x[2] + x[3] * x[3] - 5.0 * x[0] - 5.0 * x[1] - 21.0 * x[2]
                + 7.0 * x[3]
        }),
        vec![
            Box::new(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[0] - x[1] + x[2] - x[3] - 8.0),
            Box::new(|x| x[0] * x[0] + 2.0 * x[1] * x[1] + x[2] * x[2] + 2.0 * x[3] * x[3] - x[0] - x[3] - 10.0),
            Box::new(|x| 2.0 * x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + 2.0 * x[0] - x[1] - x[3] - 5.0),
        ],
    )
}

/// HS71 with its equality relaxed to an inequality:
/// `min x1 x4 (x1 + x2 + x3) + x3` s.t. `x1 x2 x3 x4 >= 25`, `Σ x_i² <= 40`, `1 <= x <= 5`;
/// start `(1, 5, 5, 1)`. The relaxed constraint stays active (its HS71 multiplier has the
/// inequality's sign), so the HS71 solution `x* = (1, 4.7429994, 3.8211503, 1.3794082)`,
/// `f* = 17.0140173` is kept.
pub fn hs71_inequality() -> TestProblem {
    TestProblem::new(
        "hs71i",
        vec![1.0; 4],
        vec![5.0; 4],
        vec![1.0, 5.0, 5.0, 1.0],
        vec![1.0, 4.742_999_64, 3.821_149_98, 1.379_408_29],
        17.014_017_29,
        Box::new(|x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]),
        vec![
            Box::new(|x| 25.0 - x[0] * x[1] * x[2] * x[3]),
            Box::new(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] - 40.0),
        ],
    )
}

/// Rosenbrock in the unit disc: `min (1 − x)² + 100 (y − x²)²` s.t. `x² + y² <= 1`, box
/// `[−2, 2]²`, start `(−1.2, 1)` (infeasible); `x* = (0.7864152, 0.6176983)`, `f* = 0.0456748`.
pub fn rosenbrock_disc() -> TestProblem {
    TestProblem::new(
        "rosenbrock_disc",
        vec![-2.0, -2.0],
        vec![2.0, 2.0],
        vec![-1.2, 1.0],
        vec![0.786_415_2, 0.617_698_3],
        0.045_674_8,
        Box::new(|x| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)),
        vec![Box::new(|x| x[0] * x[0] + x[1] * x[1] - 1.0)],
    )
}

/// Many redundant constraints (3-D, like the refine stage): `min |x − c|²`, `c = (2, 1, 0.5)`,
/// s.t. `copies` scaled duplicates `s_k (|x|² − 1) <= 0` (`s_k ∈ [0.5, 2]`, LICQ fails on
/// purpose) and `halfplanes` loose half-spaces `a_kᵀx <= 1.2` (`|a_k| = 1`, never active in the
/// unit ball); box `[−2, 2]³`, start `(0.1, −0.2, 0.3)`; `x* = c/|c|`, `f* = (|c| − 1)²`.
pub fn redundant_sphere(copies: usize, halfplanes: usize) -> TestProblem {
    let c: [f64; 3] = [2.0, 1.0, 0.5];
    let nc = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let mut cons: Vec<Scalar> = Vec::with_capacity(copies + halfplanes);
    for k in 0..copies {
        let sk = 0.5 + 1.5 * k as f64 / (copies.max(2) - 1) as f64;
        cons.push(Box::new(move |x: &[f64]| {
            sk * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 1.0)
        }));
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for k in 0..halfplanes {
        // Fibonacci sphere directions
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / halfplanes as f64;
        let r = (1.0 - z * z).sqrt();
        let t = golden * k as f64;
        let a = [r * t.cos(), r * t.sin(), z];
        cons.push(Box::new(move |x: &[f64]| a[0] * x[0] + a[1] * x[1] + a[2] * x[2] - 1.2));
    }
    TestProblem::new(
        "redundant_sphere",
        vec![-2.0; 3],
        vec![2.0; 3],
        vec![0.1, -0.2, 0.3],
        c.iter().map(|v| v / nc).collect(),
        (nc - 1.0).powi(2),
        Box::new(move |x| (x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2)),
        cons,
    )
}

/// Linearisation infeasible at the start: `min x1 + x2` s.t. `(x1 − 3)² + (x2 − 3)² <= 1`, box
/// `[−5, 5]²`, start `(−3, −3)`. With the default trust radius (0.1 → `|d_j| <= 1`) the
/// linearised constraint `71 − 12 d1 − 12 d2 <= 0` cannot be met, so the elastic QP must
/// steer towards feasibility; `x* = (3 − 1/√2, 3 − 1/√2)`, `f* = 6 − √2`.
pub fn far_disc() -> TestProblem {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    TestProblem::new(
        "far_disc",
        vec![-5.0, -5.0],
        vec![5.0, 5.0],
        vec![-3.0, -3.0],
        vec![3.0 - h, 3.0 - h],
        6.0 - 2f64.sqrt(),
        Box::new(|x| x[0] + x[1]),
        vec![Box::new(|x| (x[0] - 3.0).powi(2) + (x[1] - 3.0).powi(2) - 1.0)],
    )
}

/// Truly infeasible: two disjoint unit discs centred at `(0, 0)` and `(3, 0)`, `min x1`, box
/// `[−5, 5]²`, start `(0.5, 1)`. The `l1` violation is minimised at `x = (1.5, 0)` where both
/// constraints equal `1.25`.
pub fn disjoint_discs() -> TestProblem {
    let mut p = TestProblem::new(
        "disjoint_discs",
        vec![-5.0, -5.0],
        vec![5.0, 5.0],
        vec![0.5, 1.0],
        vec![1.5, 0.0],
        1.5,
        Box::new(|x| x[0]),
        vec![
            Box::new(|x| x[0] * x[0] + x[1] * x[1] - 1.0),
            Box::new(|x| (x[0] - 3.0).powi(2) + x[1] * x[1] - 1.0),
        ],
    );
    p.infeasible = true;
    p
}

/// The feasible test problems with known optima, at moderate size.
pub fn standard_set() -> Vec<TestProblem> {
    vec![
        hs21(),
        hs35(),
        hs43(),
        hs71_inequality(),
        rosenbrock_disc(),
        redundant_sphere(1000, 4000),
        far_disc(),
    ]
}

/// A refine-stage look-alike (no known closed-form optimum): `x = (x1, x2, x3)` with
/// `x1 ∈ [−2π, 2π]` (periodic), `x2 ∈ [−0.8, 0.8]`, `x3 ∈ [0.2, 1]`, a smooth cost
/// `5 − 2 x3 − cos(x1 − 1) + x2²` (minimum at the bound `x3 = 1`, `x1 = 1`, `x2 = 0`) and
/// `161 × samples` smooth constraints
/// `x3 (0.5 + 0.5 cos(x1 − φ_c)) (1 + 0.3 τ_k) + 0.4 x2 sin(ψ_c + τ_k) − b_c <= 0`
/// that cut the unconstrained minimiser off. Start `(0.5, 0.3, 0.5)`. `x_star`/`f_star` hold
/// a reference solution computed with tight tolerances (see the integration tests).
pub fn leg_like(samples: usize) -> TestProblem {
    let pi = std::f64::consts::PI;
    let mut cons: Vec<Scalar> = Vec::with_capacity(161 * samples);
    for k in 0..samples {
        let tau = k as f64 / (samples.max(2) - 1) as f64;
        for c in 0..161 {
            let cf = c as f64;
            let phi = 2.0 * pi * cf / 161.0;
            let psi = 0.37 * cf;
            let b = 0.9 + 0.3 * (1.3 * cf).sin();
            cons.push(Box::new(move |x: &[f64]| {
                x[2] * (0.5 + 0.5 * (x[0] - phi).cos()) * (1.0 + 0.3 * tau) + 0.4 * x[1] * (psi + tau).sin() - b
            }));
        }
    }
    TestProblem::new(
        "leg_like",
        vec![-2.0 * pi, -0.8, 0.2],
        vec![2.0 * pi, 0.8, 1.0],
        vec![0.5, 0.3, 0.5],
        vec![f64::NAN; 3],
        f64::NAN,
        Box::new(|x| 5.0 - 2.0 * x[2] - (x[0] - 1.0).cos() + x[1] * x[1]),
        cons,
    )
}
