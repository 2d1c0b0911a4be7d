//! A runnable piece: the mapped span with the motion a controller needs around it, and the
//! verdict of that motion. The entry to its rooms, whose items it re-exports (one path for the
//! callers outside `robot`):
//!
//! - [`crate::robot::poly`] — the polynomials: the 13 axes and their limits, the rest-to-rest
//!   quintic, the lead-in and lead-out quartics, the controller's Hermite segments;
//! - [`crate::robot::run`] — the run: blends, parts, goals, triggers ([`plan_run`]);
//! - [`crate::robot::verdict`] — the run's verdict: the rows at the commanded joints, every
//!   part's [`SpanCheck`], the reasons a run is refused ([`Violation`]);
//! - [`crate::robot::park`] — the park scan ([`choose_park`]).
//!
//! Axes (13, the order of every array here and of the exported messages): robot 1's rail
//! `r1_rail` [m], robot 1's joints 1–6, robot 2's joints 1–6 [rad]. Time: seconds from the start
//! of the run, kept as whole nanoseconds (the exported `time_from_start`).

pub use crate::robot::park::*;
pub use crate::robot::poly::*;
pub use crate::robot::run::*;
pub use crate::robot::verdict::*;
