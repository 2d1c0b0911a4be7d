//! The settings of the SQP ([`SqpSettings`]): tolerances (scaled KKT residual, scaled step,
//! constraint feasibility in constraint units), finite-difference steps (relative to
//! `max(1, |x_j|)`), the relative trust radius `Δ` (a box `|d_j| <= Δ s_j` in the scaled
//! variables), the step-ratio thresholds on `ared/pred`, the `l1` penalty, the quasi-Newton
//! start and Clarabel's QP limits. Every default is written once ([`defaults`]);
//! [`SqpSettings::validate`] checks every setting and [`super::sqp`] refuses invalid ones as
//! [`super::SqpStatus::InvalidInput`].

use super::{FdScheme, HessianStart};
use serde::{Deserialize, Serialize};

/// Settings of [`super::sqp`]. Every field has a default, written once in [`defaults`] (the field docs
/// and [`SqpSettings::default`] refer to it); with `#[serde(default)]` a partial TOML/JSON table
/// only overrides what it names. [`SqpSettings::validate`] checks every setting.
///
/// | field | meaning |
/// |---|---|
/// | `max_iterations` | QP subproblems (accepted or rejected) before [`super::SqpStatus::IterationLimit`] |
/// | `kkt_tol` | scaled KKT residual `max(‖(B d)∘s‖∞, max λ_i·|g_i|) / (1 + |f|)` |
/// | `step_tol` | scaled step `‖d ./ s‖∞` below which a feasible iterate has converged |
/// | `feasibility_tol` | an iterate is feasible if `max_i g_i <= feasibility_tol` |
/// | `infeasibility_tol` | violation-stationarity threshold for [`super::SqpStatus::ConvergedInfeasible`] |
/// | `fd_scheme` | [`FdScheme`]: forward (n evaluations) or central (2n) differences |
/// | `fd_step` | relative central-difference step, `h_j = fd_step·max(1, |x_j|)` |
/// | `fd_forward_step` | relative forward-difference step (≈ √ε) |
/// | `parallel_fd` | run the finite-difference evaluations in parallel (rayon) |
/// | `active_band` | near-active band (constraint units), see below |
/// | `initial_trust_radius` | relative box radius: `|d_j| <= Δ·s_j` |
/// | `min_trust_radius` | below this [`super::SqpStatus::TrustRegionCollapsed`] |
/// | `max_trust_radius` | cap on `Δ` |
/// | `acceptance_ratio` | accept a step if `ared/pred >= acceptance_ratio` |
/// | `shrink_ratio` | ratio below which `Δ` shrinks |
/// | `expand_ratio` | ratio above which `Δ` doubles (if the step hit the radius) |
/// | `initial_penalty` | initial `μ` of the `l1` merit |
/// | `max_penalty` | cap on `μ` |
/// | `constraint_generation` | QP over the candidates by adding violated rows to the near-active ones |
/// | `elastic_mode` | solve the elastic QP when the linearised QP is infeasible |
/// | `second_order_correction` | one SOC step after a rejected step that violated constraints |
/// | `bfgs_damping` | Powell damping threshold `θ` (`sᵀy >= θ sᵀBs` enforced) |
/// | `hessian_start` | [`HessianStart`]: `B0 = initial_hessian·diag(1/s_j²)`, or `·I` rescaled at the first update |
/// | `initial_hessian` | multiple of `B0` |
/// | `curvature_from_rejections` | a rejected interior step corrects `B` along it from the measured curvature |
/// | `qp_max_iterations` | Clarabel iteration limit per QP |
/// | `qp_tol` | Clarabel gap and feasibility tolerances |
/// | `verbose` | print one line per iteration to stderr |
///
/// **Scaling.** `s_j = upper_j − lower_j` for finite bounds, otherwise `max(1, |x0_j|)`.
/// The trust region and the convergence tests use the scaled step `d_j / s_j`, so the
/// defaults work unchanged for `x1 ∈ [−2π, 2π]`, `x3 ∈ [0.2, 1]`.
///
/// **Finite differences.** By default forward differences `(F(x+h e_j) − F(x)) / h` with
/// `h ≈ √ε·max(1, |x_j|)`: n evaluations per accepted iterate (the iterate's own evaluation is
/// reused), truncation error `½ h ∂²F/∂x_j²`. For an evaluator that is smooth to rounding
/// error this moves the computed optimum by about `h/2` in x, far below the tolerances, at
/// half the cost of central differences (`fd_scheme = central`: 2n evaluations, `O(h²)`,
/// `h ≈ ε^{1/3}`). The evaluations are independent and run in parallel. Near a bound the
/// stencil turns inside the box (backward difference; for central differences a second-order
/// one-sided formula), so the evaluator is never called outside `[lower, upper]`.
///
/// **Quasi-Newton start.** `hessian_start = scaled` (default) starts BFGS from
/// `initial_hessian·diag(1/s_j²)`, the identity in the variables `x_j/s_j`, and keeps it
/// through the first update; `identity` is the former start (`I`, replaced by `(yᵀy/sᵀy) I` at
/// the first update), whose one scalar takes the stiffest direction's curvature for all
/// directions when the variables' curvatures differ by orders of magnitude.
///
/// **Near-active constraints.** Constraint `i` is linearised if
/// `g_i + Σ_j |∂g_i/∂x_j|·Δ·s_j > −active_band` (its linear model can get within the band of
/// zero somewhere in the trust region — this includes every `g_i > −active_band`), or it had a
/// positive multiplier in the previous QP, or it was violated at a rejected trial point from
/// the current iterate. Set `active_band = f64::INFINITY` to linearise everything.
/// With `constraint_generation` (default) Clarabel first sees only the candidates with
/// `g_i > −active_band` (plus kept/forced rows); every other candidate that the QP solution
/// violates is added and the QP re-solved, so the final QP solution is that of the QP over
/// all candidates while the QP size stays near the number of truly active constraints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SqpSettings {
    /// Maximum number of QP subproblems (accepted or rejected steps). Default [`defaults::MAX_ITERATIONS`].
    pub max_iterations: usize,
    /// Scaled KKT tolerance. Default [`defaults::KKT_TOL`].
    pub kkt_tol: f64,
    /// Scaled step tolerance. Default [`defaults::STEP_TOL`].
    pub step_tol: f64,
    /// Feasibility tolerance on `max_i g_i`. Default [`defaults::FEASIBILITY_TOL`].
    pub feasibility_tol: f64,
    /// Stationarity tolerance of the violation (locally infeasible problems). Default [`defaults::INFEASIBILITY_TOL`].
    pub infeasibility_tol: f64,
    /// Finite-difference formula. Default [`defaults::FD_SCHEME`].
    pub fd_scheme: FdScheme,
    /// Relative central-difference step. Default [`defaults::FD_STEP`].
    pub fd_step: f64,
    /// Relative forward-difference step. Default [`defaults::FD_FORWARD_STEP`].
    pub fd_forward_step: f64,
    /// Evaluate the finite-difference stencil in parallel with rayon. Default [`defaults::PARALLEL_FD`].
    pub parallel_fd: bool,
    /// Near-active band in constraint units. Default [`defaults::ACTIVE_BAND`].
    pub active_band: f64,
    /// Initial relative trust radius. Default [`defaults::INITIAL_TRUST_RADIUS`].
    pub initial_trust_radius: f64,
    /// Minimum relative trust radius. Default [`defaults::MIN_TRUST_RADIUS`].
    pub min_trust_radius: f64,
    /// Maximum relative trust radius. Default [`defaults::MAX_TRUST_RADIUS`].
    pub max_trust_radius: f64,
    /// Step acceptance threshold on `ared/pred`. Default [`defaults::ACCEPTANCE_RATIO`].
    pub acceptance_ratio: f64,
    /// Shrink the radius below this ratio. Default [`defaults::SHRINK_RATIO`].
    pub shrink_ratio: f64,
    /// Expand the radius above this ratio. Default [`defaults::EXPAND_RATIO`].
    pub expand_ratio: f64,
    /// Initial `l1` penalty parameter. Default [`defaults::INITIAL_PENALTY`].
    pub initial_penalty: f64,
    /// Largest `l1` penalty parameter. Default [`defaults::MAX_PENALTY`].
    pub max_penalty: f64,
    /// Constraint generation inside each QP (start from the near-active rows, add violated
    /// candidates, re-solve; same solution, much smaller QPs). Default [`defaults::CONSTRAINT_GENERATION`].
    pub constraint_generation: bool,
    /// Use the elastic QP when the linearised QP is infeasible. Default [`defaults::ELASTIC_MODE`].
    pub elastic_mode: bool,
    /// Try one second-order correction after a rejected step. Default [`defaults::SECOND_ORDER_CORRECTION`].
    pub second_order_correction: bool,
    /// Powell damping threshold. Default [`defaults::BFGS_DAMPING`].
    pub bfgs_damping: f64,
    /// Start of the quasi-Newton matrix. Default [`defaults::HESSIAN_START`].
    pub hessian_start: HessianStart,
    /// Multiple of the initial quasi-Newton matrix. Default [`defaults::INITIAL_HESSIAN`].
    pub initial_hessian: f64,
    /// After a rejected step with no multiplier and no violation, give `B` the cost's
    /// curvature measured along the step where `B` has less (rank-one, stays positive
    /// definite). Default [`defaults::CURVATURE_FROM_REJECTIONS`].
    pub curvature_from_rejections: bool,
    /// Clarabel iteration limit per QP. Default [`defaults::QP_MAX_ITERATIONS`].
    pub qp_max_iterations: u32,
    /// Clarabel tolerances. Default [`defaults::QP_TOL`].
    pub qp_tol: f64,
    /// Print iterations to stderr. Default [`defaults::VERBOSE`].
    pub verbose: bool,
}

/// The default of every setting of [`SqpSettings`], each written once.
pub mod defaults {
    use super::{FdScheme, HessianStart};

    /// [`super::SqpSettings::max_iterations`].
    pub const MAX_ITERATIONS: usize = 100;
    /// [`super::SqpSettings::kkt_tol`].
    pub const KKT_TOL: f64 = 1e-6;
    /// [`super::SqpSettings::step_tol`].
    pub const STEP_TOL: f64 = 1e-9;
    /// [`super::SqpSettings::feasibility_tol`].
    pub const FEASIBILITY_TOL: f64 = 1e-6;
    /// [`super::SqpSettings::infeasibility_tol`].
    pub const INFEASIBILITY_TOL: f64 = 1e-7;
    /// [`super::SqpSettings::fd_scheme`].
    pub const FD_SCHEME: FdScheme = FdScheme::Forward;
    /// [`super::SqpSettings::fd_step`] (≈ cube root of machine epsilon).
    pub const FD_STEP: f64 = 6e-6;
    /// [`super::SqpSettings::fd_forward_step`] (≈ square root of machine epsilon).
    pub const FD_FORWARD_STEP: f64 = 1.5e-8;
    /// [`super::SqpSettings::parallel_fd`].
    pub const PARALLEL_FD: bool = true;
    /// [`super::SqpSettings::active_band`].
    pub const ACTIVE_BAND: f64 = 0.1;
    /// [`super::SqpSettings::initial_trust_radius`].
    pub const INITIAL_TRUST_RADIUS: f64 = 0.1;
    /// [`super::SqpSettings::min_trust_radius`].
    pub const MIN_TRUST_RADIUS: f64 = 1e-10;
    /// [`super::SqpSettings::max_trust_radius`].
    pub const MAX_TRUST_RADIUS: f64 = 1.0;
    /// [`super::SqpSettings::acceptance_ratio`].
    pub const ACCEPTANCE_RATIO: f64 = 1e-4;
    /// [`super::SqpSettings::shrink_ratio`].
    pub const SHRINK_RATIO: f64 = 0.25;
    /// [`super::SqpSettings::expand_ratio`].
    pub const EXPAND_RATIO: f64 = 0.75;
    /// [`super::SqpSettings::initial_penalty`].
    pub const INITIAL_PENALTY: f64 = 1.0;
    /// [`super::SqpSettings::max_penalty`].
    pub const MAX_PENALTY: f64 = 1e10;
    /// [`super::SqpSettings::constraint_generation`].
    pub const CONSTRAINT_GENERATION: bool = true;
    /// [`super::SqpSettings::elastic_mode`].
    pub const ELASTIC_MODE: bool = true;
    /// [`super::SqpSettings::second_order_correction`].
    pub const SECOND_ORDER_CORRECTION: bool = true;
    /// [`super::SqpSettings::bfgs_damping`].
    pub const BFGS_DAMPING: f64 = 0.2;
    /// [`super::SqpSettings::hessian_start`].
    pub const HESSIAN_START: HessianStart = HessianStart::Scaled;
    /// [`super::SqpSettings::initial_hessian`].
    pub const INITIAL_HESSIAN: f64 = 1.0;
    /// [`super::SqpSettings::curvature_from_rejections`].
    pub const CURVATURE_FROM_REJECTIONS: bool = true;
    /// [`super::SqpSettings::qp_max_iterations`].
    pub const QP_MAX_ITERATIONS: u32 = 200;
    /// [`super::SqpSettings::qp_tol`].
    pub const QP_TOL: f64 = 1e-9;
    /// [`super::SqpSettings::verbose`].
    pub const VERBOSE: bool = false;
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: defaults::MAX_ITERATIONS,
            kkt_tol: defaults::KKT_TOL,
            step_tol: defaults::STEP_TOL,
            feasibility_tol: defaults::FEASIBILITY_TOL,
            infeasibility_tol: defaults::INFEASIBILITY_TOL,
            fd_scheme: defaults::FD_SCHEME,
            fd_step: defaults::FD_STEP,
            fd_forward_step: defaults::FD_FORWARD_STEP,
            parallel_fd: defaults::PARALLEL_FD,
            active_band: defaults::ACTIVE_BAND,
            initial_trust_radius: defaults::INITIAL_TRUST_RADIUS,
            min_trust_radius: defaults::MIN_TRUST_RADIUS,
            max_trust_radius: defaults::MAX_TRUST_RADIUS,
            acceptance_ratio: defaults::ACCEPTANCE_RATIO,
            shrink_ratio: defaults::SHRINK_RATIO,
            expand_ratio: defaults::EXPAND_RATIO,
            initial_penalty: defaults::INITIAL_PENALTY,
            max_penalty: defaults::MAX_PENALTY,
            constraint_generation: defaults::CONSTRAINT_GENERATION,
            elastic_mode: defaults::ELASTIC_MODE,
            second_order_correction: defaults::SECOND_ORDER_CORRECTION,
            bfgs_damping: defaults::BFGS_DAMPING,
            hessian_start: defaults::HESSIAN_START,
            initial_hessian: defaults::INITIAL_HESSIAN,
            curvature_from_rejections: defaults::CURVATURE_FROM_REJECTIONS,
            qp_max_iterations: defaults::QP_MAX_ITERATIONS,
            qp_tol: defaults::QP_TOL,
            verbose: defaults::VERBOSE,
        }
    }
}

/// A setting of [`SqpSettings`] outside its domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// The trust radii and finite-difference steps (checked first, as they always were).
    #[error("trust radii and finite-difference steps must be positive, max >= initial")]
    TrustOrStep,
    /// Any other setting: its name, the domain it must lie in and its value.
    #[error("setting `{name}` must be {domain}, got {value}")]
    Out {
        name: &'static str,
        domain: &'static str,
        value: f64,
    },
}

impl SqpSettings {
    /// Check every setting: positive finite tolerances, steps and radii (`max_trust_radius >=
    /// initial_trust_radius >= min_trust_radius`), ratios `0 <= acceptance_ratio <= shrink_ratio
    /// < expand_ratio <= 1`, penalties `0 < initial_penalty <= max_penalty`, damping in [0, 1),
    /// a positive finite `initial_hessian`, `active_band > 0` (infinity allowed: linearise
    /// everything), at least one iteration and one QP iteration. Booleans and the two enums
    /// need no check.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.initial_trust_radius > 0.0
            && self.min_trust_radius > 0.0
            && self.max_trust_radius >= self.initial_trust_radius
            && self.fd_step > 0.0
            && self.fd_forward_step > 0.0)
        {
            return Err(SettingsError::TrustOrStep);
        }
        let out =
            |name: &'static str, domain: &'static str, value: f64| Err(SettingsError::Out { name, domain, value });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.max_iterations == 0 {
            return out("max_iterations", "at least 1", 0.0);
        }
        for (name, v) in [
            ("kkt_tol", self.kkt_tol),
            ("step_tol", self.step_tol),
            ("infeasibility_tol", self.infeasibility_tol),
            ("fd_step", self.fd_step),
            ("fd_forward_step", self.fd_forward_step),
            ("initial_trust_radius", self.initial_trust_radius),
            ("min_trust_radius", self.min_trust_radius),
            ("max_trust_radius", self.max_trust_radius),
            ("initial_penalty", self.initial_penalty),
            ("initial_hessian", self.initial_hessian),
            ("qp_tol", self.qp_tol),
        ] {
            if !positive(v) {
                return out(name, "a positive finite number", v);
            }
        }
        if !(self.feasibility_tol.is_finite() && self.feasibility_tol >= 0.0) {
            return out("feasibility_tol", "a finite number >= 0", self.feasibility_tol);
        }
        if self.active_band.is_nan() || self.active_band <= 0.0 {
            return out(
                "active_band",
                "> 0 (infinity linearises every constraint)",
                self.active_band,
            );
        }
        if self.min_trust_radius > self.initial_trust_radius {
            return out(
                "min_trust_radius",
                "at most initial_trust_radius",
                self.min_trust_radius,
            );
        }
        if !(0.0..1.0).contains(&self.acceptance_ratio) {
            return out("acceptance_ratio", "in [0, 1)", self.acceptance_ratio);
        }
        if !(self.shrink_ratio >= self.acceptance_ratio && self.shrink_ratio < 1.0) {
            return out("shrink_ratio", "in [acceptance_ratio, 1)", self.shrink_ratio);
        }
        if !(self.expand_ratio > self.shrink_ratio && self.expand_ratio <= 1.0) {
            return out("expand_ratio", "in (shrink_ratio, 1]", self.expand_ratio);
        }
        if !(self.max_penalty >= self.initial_penalty && self.max_penalty.is_finite()) {
            return out("max_penalty", "finite and at least initial_penalty", self.max_penalty);
        }
        if !(0.0..1.0).contains(&self.bfgs_damping) {
            return out("bfgs_damping", "in [0, 1)", self.bfgs_damping);
        }
        if self.qp_max_iterations == 0 {
            return out("qp_max_iterations", "at least 1", 0.0);
        }
        Ok(())
    }
}
