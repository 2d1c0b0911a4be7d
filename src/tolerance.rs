//! The crate's rounding tolerances, one per meaning, each with its unit.
//!
//! Every one is `1e-9`: far above the rounding of f64 arithmetic on the magnitudes the crate
//! works with (metres to kilometres, radians, seconds to hours) and far below anything a
//! facility or a mission can resolve. They are kept apart by meaning, not by value, so that a
//! comparison says what it compares and one meaning can change without touching the others.
//!
//! The generic SQP (`crate::optimize`) keeps its own solver tolerances in `optimize::defaults`
//! (`STEP_TOL`, `QP_TOL`): it has no domain imports, and its tolerances are settings of the
//! solver, not of the testbed.

/// Geometric tolerance [m]: lengths or distances closer than this are equal (a degenerate
/// segment, a point on a boundary, a floor under a length one divides by).
pub const LENGTH_M: f64 = 1e-9;

/// Angular tolerance [rad]: angles (joint angles, rotation angles) closer than this are equal.
pub const ANGLE_RAD: f64 = 1e-9;

/// Time tolerance [s]: instants or durations closer than this are the same (a grid time on a
/// sample's time, a sampling step that is a whole number of integrator steps).
pub const TIME_S: f64 = 1e-9;

/// Relative tolerance [1]: a fraction of the magnitudes compared. `x <= limit * (1 + RELATIVE)`
/// is within the limit to rounding, `|a - b| <= RELATIVE * max(|a|, |b|)` is equal to rounding.
pub const RELATIVE: f64 = 1e-9;

/// Rounding slack of grid arithmetic (values `first + k * step`) [steps where a count of steps
/// is rounded, else the grid's own unit]: `((last - first) / step + GRID).floor()` counts the
/// last grid point that rounding put a hair beyond, and a grid value within `GRID` of its
/// range's end is inside it.
pub const GRID: f64 = 1e-9;

/// Rounding slack of a constraint row's value `g` [the row's unit: m, rad, ...]: a row above
/// this is violated, not merely rounded above zero.
pub const ROW: f64 = 1e-9;
