//! The one load step of the mission commands (`map`, `map-at`, `plan`, `explore`, `frontier`,
//! `demo`): the mission file read, segmented and checked for units and geometry
//! ([`super::load_mission`]), the `--body` / `--shape` body set and checked, the `--leg` found
//! among the mappable legs, the facility read
//! (the mission's body as its mockup) and checked against the mission, and every plan read and
//! checked against mission, facility and scale ([`super::check_plan`]). All of it happens before
//! any work or GPU probe, so a bad input is refused before anything is computed or written.

use super::{check_plan, AppError, LoadedMission};
use crate::facility::Facility;
use crate::mission::body::TargetBody;
use crate::plan::Plan;
use std::path::Path;

/// What a mission command reads.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// The mission file (CSV or a CCSDS manifest).
    pub mission: &'a Path,
    /// The facility file (`None`: the mission's, or the default facility).
    pub facility: Option<&'a Path>,
    /// The body `--body` / `--shape` names, for a mission that names none.
    pub body: Option<&'a TargetBody>,
    /// The one leg the command works on (`--leg`), which must be mappable.
    pub leg: Option<&'a str>,
    /// Plan files (`--plan`), one per scale.
    pub plans: &'a [&'a Path],
    /// The length scale the plans must have been made at (`None`: each plan's own).
    pub scale: Option<f64>,
}

impl<'a> Inputs<'a> {
    /// The mission on `facility` with the body `body` names, no plan.
    pub fn new(mission: &'a Path, facility: Option<&'a Path>, body: Option<&'a TargetBody>) -> Self {
        Inputs {
            facility,
            body,
            ..Self::mission(mission)
        }
    }

    /// The mission alone: its facility or the default one, no body flag, no plan.
    pub fn mission(mission: &'a Path) -> Self {
        Inputs {
            mission,
            facility: None,
            body: None,
            leg: None,
            plans: &[],
            scale: None,
        }
    }
}

/// The inputs read and checked.
pub struct Loaded {
    pub mission: LoadedMission,
    /// The facility with the mission's body as its mockup.
    pub facility: Facility,
    /// The plans, in the order given.
    pub plans: Vec<Plan>,
}

/// Read and check every input of a mission command (module doc).
pub fn load(inputs: &Inputs) -> Result<Loaded, AppError> {
    let mut mission = super::load_mission(inputs.mission)?;
    mission.set_body_flag(inputs.body)?;
    if let Some(leg) = inputs.leg {
        mission.leg(leg)?;
    }
    let facility = mission.facility(inputs.facility)?;
    let mut plans = Vec::with_capacity(inputs.plans.len());
    for p in inputs.plans {
        let plan = Plan::load(p)?;
        check_plan(&plan, &mission, &facility, inputs.scale.unwrap_or(plan.scale))?;
        plans.push(plan);
    }
    Ok(Loaded {
        mission,
        facility,
        plans,
    })
}
