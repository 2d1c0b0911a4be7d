//! One kernel: the arm's kinematics (FK, the closed-form IK and a continuous path step, the
//! Jacobian, IVK, mu1; [`arm`]) written once over a scalar type ([`real::Real`]) that `f64` and
//! the 4-lane type [`crate::lanes::V`] implement, on the 3-vectors and 3x3 matrices of
//! [`linalg`]. The 161 constraint rows are written once the same way, in
//! [`crate::constraints`] (`Evaluator::rows_generic`).
//!
//! The `f64` instantiation is the reference: bit for bit the arithmetic the project has always
//! used (held by `tests/integration/golden.rs`). The lane instantiation walks four explorer
//! cells at once ([`crate::explore::simd`]); its results equal the reference to rounding, and
//! every decision within [`arm::NEAR`] of tipping is reported so that the lane walk can hand
//! the cell to the `f64` walk. Units and frames: SI (m, rad, s), the arm's `base_link`.

pub mod arm;
pub mod linalg;
pub mod real;

pub use linalg::{Mat3, Pose3, Vec3};
pub use real::Real;
