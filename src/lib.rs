//! raffaello — dynamics-consistent mapping of spacecraft proximity-operation trajectories into
//! the RAFFAELLO two-robot testbed (two Yaskawa GP12 arms, a static lamp as the Sun).
//!
//! Pipeline (see `README.md`): mission → legs → explore (GPU/CPU grid over x = (x1, x2, x3)) →
//! seed → refine (SQP, clarabel) → slicer → validate → camera/dataset export.
//!
//! Conventions used everywhere: SI units (m, s, rad); `C_AB` maps B-coordinates to A
//! (`v_A = C_AB v_B`); quaternions are Hamilton, scalar-first `(w, x, y, z)`.

pub mod app;
pub mod arms;
pub mod camera;
pub mod clean;
pub mod constraints;
pub mod curves;
pub mod dataset;
pub mod diagnose;
pub mod explore;
pub mod facility;
pub mod frontier;
pub mod inpaint;
pub mod interp;
pub mod io;
pub mod kernel;
pub mod kinematics;
pub mod lanes;
pub mod leg;
pub mod limits;
pub mod mapping;
pub mod mission;
pub mod optimize;
pub mod path_rows;
pub mod plan;
pub mod plot;
pub mod products;
pub mod progress;
pub mod raster;
pub mod refine;
pub mod relabel;
pub mod rng;
pub mod robot;
pub mod roles;
pub mod rotation;
pub mod scene;
pub mod shape;
pub mod snapshot;
pub mod tolerance;
pub mod validate;
pub mod verdict;
pub mod view;
pub mod xspace;
