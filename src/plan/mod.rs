//! Setup planner (docs/method.md §12, `raffaello plan`): the lamp pose and robot 1's rail
//! position chosen per leg for a whole mission, in three rooms by stage:
//!
//! - [`search`]: the candidates scored on the one verdict (screening, verification, lamp
//!   refinement, curves) and the exact assignment over the legs ([`plan`], [`assign`]);
//! - [`file`]: `plan.json`, what the search returns and a later `map --plan` reads back
//!   ([`Plan`], [`Plan::load`], [`Plan::facility_for`]);
//! - [`report`]: `plan.md`, the plan as Markdown ([`markdown`]).
//!
//! Contract: positions in metres in the facility frame F, x = (x1 [rad], x2 [rad per facility
//! second], x3 [-]), cost mean mu1 [-], `g_max` in its worst row's unit (`<= 0`: feasible). The
//! planner draws nothing: the top-view figure is [`crate::plot::top_view`]'s, from plain data
//! the caller builds.

pub mod file;
pub mod report;
pub mod search;

pub use file::{LegPlan, Plan, PlanTiming};
pub use report::markdown;
pub use search::{assign, plan, Objective, PlanSettings, SetupScore, LAMP_REFINE_DIV};

/// Planner errors.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Explore(#[from] crate::explore::ExploreError),
    #[error(transparent)]
    Facility(#[from] crate::facility::FacilityError),
    #[error("the mission has no legs to plan")]
    NoLegs,
    #[error("{path}: {message}")]
    Read { path: std::path::PathBuf, message: String },
}
