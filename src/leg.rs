//! The leg model: one leg, or one mapped piece, compiled once for its setup, in the spirit of
//! Pinocchio's model and data.
//!
//! - [`LegModel`] is what does not change along the leg: the facility at the leg's setup (lamp
//!   pose and rail position applied; body shape and scale of the mockup in `[mockup]`), the
//!   length scale dL [facility m per mission m], the camera hemisphere, the arm built once and
//!   the constraint [`Evaluator`] derived from them (margins applied, mounts, cage planes, lamp
//!   capsule). It is the library's one way to an evaluator: everything above the mapping (plan,
//!   frontier, diagnose, robot, view, snapshot, dataset, app) takes a `&LegModel` and reads the
//!   setup through its methods; a mapped piece gives its model back
//!   ([`crate::products::MappedPiece::model`]).
//! - [`LegSetup`] adds the mission's samples of the leg, precomputed for that setup
//!   ([`LegData`]: facility time, the rotations A_k, the stencils, the phase angle).
//!
//! The facility and the scale live only in the evaluator, so no two copies can disagree. Units
//! as in the crate: m, s, rad.

use crate::constraints::Evaluator;
use crate::facility::Facility;
use crate::kinematics::{Arm, Joints};
use crate::mapping::{payload_poses_of, DiffScheme, LegData, MapSettings, Mounts};
use crate::mission::Sample;
use crate::roles::Hemisphere;
use crate::rotation::Pose;

/// One leg's (or piece's) setup, compiled once: the facility at the setup, the scale, the
/// hemisphere, the arm and the constraint evaluator (module doc).
#[derive(Debug, Clone)]
pub struct LegModel {
    hemisphere: Hemisphere,
    ev: Evaluator,
}

impl LegModel {
    /// The model of a leg on `facility` (its setup already resolved) at length scale `scale`.
    pub fn new(facility: &Facility, scale: f64, hemisphere: Hemisphere) -> Self {
        Self {
            hemisphere,
            ev: Evaluator::new(facility, scale, hemisphere),
        }
    }

    /// The same model with the facility changed by `edit` (another lamp pose, rail position or
    /// time scale of one candidate setup), compiled again.
    pub fn with_facility(&self, edit: impl FnOnce(&mut Facility)) -> Self {
        let mut f = self.facility().clone();
        edit(&mut f);
        Self::new(&f, self.scale(), self.hemisphere)
    }

    /// The same setup at another length scale, compiled again (a scan over dL).
    pub fn at_scale(&self, scale: f64) -> Self {
        Self::new(self.facility(), scale, self.hemisphere)
    }

    /// The resolved facility (lamp pose and rail applied).
    pub fn facility(&self) -> &Facility {
        self.ev.facility()
    }
    /// Length scale dL [facility m per mission m].
    pub fn scale(&self) -> f64 {
        self.ev.scale
    }
    /// The camera hemisphere of the leg.
    pub fn hemisphere(&self) -> Hemisphere {
        self.hemisphere
    }
    /// The constraint evaluator of this setup.
    pub fn evaluator(&self) -> &Evaluator {
        &self.ev
    }
    /// The arm (both robots are the same arm), built once with the model.
    pub fn arm(&self) -> &Arm {
        self.ev.arm()
    }
    /// Robot 1's planned rail position [m] (at park; a rail curve is an offset from it).
    pub fn rail_position(&self) -> f64 {
        self.facility().rail.position
    }
    /// Robot 1's rail travel [m] (the position stays within `[0, travel]`).
    pub fn rail_travel(&self) -> f64 {
        self.facility().rail.travel
    }
    /// The digital twin's FK: camera C and target T in F from both robots' joints, robot 1's
    /// base where the rail at `rail` [m] puts it ([`crate::mapping::payload_poses_on_rail`] with
    /// the model's arm and mounts).
    pub fn payload_poses(&self, q1: &Joints, q2: &Joints, rail: f64) -> (Pose, Pose) {
        if rail == self.rail_position() {
            return payload_poses_of(self.arm(), &self.ev.mounts, q1, q2);
        }
        let mut f = self.facility().clone();
        f.rail.position = rail;
        payload_poses_of(self.arm(), &Mounts::new(&f, self.scale(), self.hemisphere), q1, q2)
    }
    /// The leg data of `samples` (a leg or a sub-range of one) on this setup.
    pub fn data(&self, samples: &[Sample]) -> LegData {
        LegData::new(samples, self.facility(), self.hemisphere)
    }
}

/// One leg's setup with its samples, built once and passed through explore, refine, map,
/// validate and export: the [`LegModel`] and the leg's x-independent data.
#[derive(Debug, Clone)]
pub struct LegSetup {
    model: LegModel,
    data: LegData,
}

impl LegSetup {
    /// The setup of a leg on `facility` (its setup already resolved) at length scale `scale`.
    pub fn new(facility: &Facility, scale: f64, hemisphere: Hemisphere, samples: &[Sample]) -> Self {
        let model = LegModel::new(facility, scale, hemisphere);
        let data = model.data(samples);
        Self { model, data }
    }

    /// The same setup on a sub-range of the leg (a sliced piece).
    pub fn piece(&self, samples: &[Sample]) -> Self {
        Self {
            model: self.model.clone(),
            data: self.piece_data(samples),
        }
    }

    /// The leg data of a sub-range of the leg, on this setup.
    pub fn piece_data(&self, samples: &[Sample]) -> LegData {
        self.model.data(samples)
    }

    /// The compiled setup.
    pub fn model(&self) -> &LegModel {
        &self.model
    }
    /// The resolved facility (lamp pose and rail applied).
    pub fn facility(&self) -> &Facility {
        self.model.facility()
    }
    /// Length scale dL [facility m per mission m].
    pub fn scale(&self) -> f64 {
        self.model.scale()
    }
    pub fn hemisphere(&self) -> Hemisphere {
        self.model.hemisphere()
    }
    pub fn evaluator(&self) -> &Evaluator {
        self.model.evaluator()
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
