//! The commands of the program as library functions, one file per command family: each takes
//! typed options (parsed once, in `main.rs`), loads and checks its inputs first, then computes,
//! then writes every product atomically, and returns the text the binary prints.
//!
//! - [`mission`] — `mission demo`, `legs`, and mission loading for the others
//! - [`explore`] — `explore` (one scale or several side by side)
//! - [`map`] — `map-at`, `map` (explore, seed, refine, slice, validate, write)
//! - [`plan`] — `plan` (lamp pose and rail per leg)
//! - [`demo`] — `demo` (the whole chain on the built-in Itokawa mission)
//! - [`tables`] — `table scales | downsampling | fractions`
//! - [`kinematics`] — `kin fk | ik | jac`, `validate-kinematics`
//! - [`leg_plots`] — the figures of a mapped leg
//!
//! One [`LegSetup`] per leg carries the resolved facility, the scale, the hemisphere, the
//! evaluator and the leg's data through explore, refine, map, validate and export. Units as in
//! the crate: m, s, rad; the length scale dL is facility metres per mission metre.

pub mod demo;
pub mod explore;
pub mod kinematics;
pub mod leg_plots;
pub mod map;
pub mod mission;
pub mod plan;
pub mod tables;

pub use demo::demo;
pub use explore::{explore_cmd, explore_one, explore_with, ExploreRequest};
pub use kinematics::{kin_fk, kin_ik, kin_jac, pose_from_args, singularity_map, validate_kinematics};
pub use map::{
    check_solution, map_and_write, map_at, map_cmd, map_mission, map_table, write_leg_products, LegCheck, LegProducts,
    MapOptions, MappedLeg,
};
pub use mission::{legs, load_mission, mission_demo, LoadedMission};
pub use plan::{plan_cmd, plan_mission, write_plan};
pub use tables::{table_downsampling, table_fractions, table_scales};

use crate::constraints::Evaluator;
use crate::facility::{Facility, FacilityError};
use crate::io::IoError;
use crate::mapping::{DiffScheme, LegData, MapSettings};
use crate::mission::legs::{Hemisphere, Leg};
use crate::mission::{MissionError, Sample};
use crate::plot::PlotError;
use std::path::{Path, PathBuf};

/// Errors of the commands.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Mission(#[from] MissionError),
    #[error(transparent)]
    Facility(#[from] FacilityError),
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Explore(#[from] crate::explore::ExploreError),
    #[error(transparent)]
    Plan(#[from] crate::plan::PlanError),
    #[error(transparent)]
    Product(#[from] crate::products::ProductError),
    #[error(transparent)]
    Snapshot(#[from] crate::snapshot::SnapshotError),
    #[error(transparent)]
    X(#[from] crate::mapping::XError),
    #[error("{file}: no leg `{id}`; the legs are: {available}")]
    NoSuchLeg {
        file: PathBuf,
        id: String,
        available: String,
    },
    #[error("{}: leg `{id}` (samples {start}..{end}) cannot be mapped: {reason}", file.display())]
    Unmappable {
        file: PathBuf,
        id: String,
        start: usize,
        end: usize,
        reason: String,
    },
    #[error("invalid length scale `{0}`: give a positive number such as 1/2000 or 0.0005")]
    BadScale(String),
    #[error("the plan was made at {plan} but the map runs at {map}")]
    PlanScale { plan: String, map: String },
    #[error("the plan has no setup for leg {0} (was it made for another mission?)")]
    PlanMissingLeg(String),
    #[error("every pose value must be a finite number, got {0:?}")]
    NonFinitePose([f64; 7]),
    #[error("quaternion (w, x, y, z) = ({}, {}, {}, {}) has norm {norm}, not 1 (tolerance {tol})", q[0], q[1], q[2], q[3])]
    QuaternionNorm { q: [f64; 4], norm: f64, tol: f64 },
}

/// Parse a length scale: `1/2000`, `0.0005` or `5e-4` (finite and > 0).
pub fn parse_scale(s: &str) -> Result<f64, AppError> {
    let v = if let Some((a, b)) = s.split_once('/') {
        let a: f64 = a.trim().parse().map_err(|_| AppError::BadScale(s.into()))?;
        let b: f64 = b.trim().parse().map_err(|_| AppError::BadScale(s.into()))?;
        a / b
    } else {
        s.trim().parse().map_err(|_| AppError::BadScale(s.into()))?
    };
    if !(v.is_finite() && v > 0.0) {
        return Err(AppError::BadScale(s.into()));
    }
    Ok(v)
}

/// Human form of a scale: `1/2000`.
pub fn scale_label(s: f64) -> String {
    let inv = 1.0 / s;
    if (inv - inv.round()).abs() < 1e-6 * inv {
        format!("1/{}", inv.round())
    } else {
        format!("{s}")
    }
}

/// Facility from a file or the built-in default.
pub fn load_facility(path: Option<&Path>) -> Result<Facility, AppError> {
    Ok(match path {
        Some(p) => Facility::load(p)?,
        None => Facility::default(),
    })
}

/// `snapshot`: render the digital twin of a mapped leg at one sample.
pub fn snapshot(dir: &Path, leg: &str, sample: usize) -> Result<String, AppError> {
    Ok(crate::snapshot::render(dir, leg, sample)?)
}

/// One leg's setup, built once and passed through explore, refine, map, validate and export:
/// the facility with the leg's lamp pose and rail position applied, the length scale, the
/// camera hemisphere, the constraint evaluator and the leg's x-independent data. The facility
/// and the scale live only in the evaluator, so no two copies can disagree.
#[derive(Debug, Clone)]
pub struct LegSetup {
    hemisphere: Hemisphere,
    ev: Evaluator,
    data: LegData,
}

impl LegSetup {
    /// The setup of a leg on `facility` (its setup already resolved) at length scale `scale`.
    pub fn new(facility: &Facility, scale: f64, hemisphere: Hemisphere, samples: &[Sample]) -> Self {
        Self {
            hemisphere,
            ev: Evaluator::new(facility, scale, hemisphere),
            data: LegData::new(samples, facility, hemisphere),
        }
    }

    /// The setup of `leg` (of `samples`): the plan's lamp pose and rail for it when a plan is
    /// given, else `base` as it is.
    pub fn of_leg(
        base: &Facility,
        plan: Option<&crate::plan::Plan>,
        leg: &Leg,
        samples: &[Sample],
        scale: f64,
    ) -> Result<Self, AppError> {
        let fac = match plan {
            Some(p) => p
                .facility_for(base, &leg.id)
                .ok_or_else(|| AppError::PlanMissingLeg(leg.id.clone()))?,
            None => base.clone(),
        };
        Ok(Self::new(&fac, scale, leg.hemisphere, samples))
    }

    /// The same setup on a sub-range of the leg (a sliced piece).
    pub fn piece(&self, samples: &[Sample]) -> Self {
        Self {
            hemisphere: self.hemisphere,
            ev: self.ev.clone(),
            data: self.piece_data(samples),
        }
    }

    /// The leg data of a sub-range of the leg, on this setup.
    pub fn piece_data(&self, samples: &[Sample]) -> LegData {
        LegData::new(samples, self.facility(), self.hemisphere)
    }

    /// The resolved facility (lamp pose and rail applied).
    pub fn facility(&self) -> &Facility {
        &self.ev.fac
    }
    /// Length scale dL [facility m per mission m].
    pub fn scale(&self) -> f64 {
        self.ev.scale
    }
    pub fn hemisphere(&self) -> Hemisphere {
        self.hemisphere
    }
    pub fn evaluator(&self) -> &Evaluator {
        &self.ev
    }
    pub fn data(&self) -> &LegData {
        &self.data
    }
    /// Mapping settings at this setup's scale.
    pub fn settings(&self, scheme: DiffScheme) -> MapSettings {
        MapSettings {
            scale: self.scale(),
            scheme,
        }
    }
}
