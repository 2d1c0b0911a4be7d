//! `plan.json`, the planner's file (docs/method.md §12): the lamp poses, the rail positions and
//! what was chosen for every leg, and reading it back.
//!
//! Contract: positions in metres in the facility frame F (lamp poses, rail positions along the
//! rail from its zero end), x as (x1 [rad], x2 [rad per facility second], x3 [-]), costs dimensionless (mean mu1),
//! `g_max` in its worst row's unit (m, rad or rad/s; `<= 0`: feasible), wall times in seconds.
//! Fields added later are optional on reading (`#[serde(default)]`), so older plans load. A plan
//! records the facility it was made on ([`Plan::facility_toml`]): [`Plan::facility_difference`]
//! names the keys another facility changes, [`Plan::facility_for`] gives a leg's setup.

use super::PlanError;
use crate::facility::{Facility, LampPose};

/// What the plan chose for one leg.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LegPlan {
    pub leg: String,
    pub samples: usize,
    /// Index into [`Plan::lamps`].
    pub lamp: usize,
    pub lamp_name: String,
    pub rail: f64,
    pub feasible: bool,
    pub screened_fraction: f64,
    pub x: [f64; 3],
    pub cost: f64,
    /// `-g_max` at `x` (positive: inside every limit); kept for older readers, the surfaces
    /// print [`LegPlan::g_max`] and [`LegPlan::worst_row`] (one sign convention: g <= 0 holds).
    pub margin: f64,
    /// The largest row value at `x` over every row and sample (`<= 0`: feasible), in the unit of
    /// [`LegPlan::worst_row`]'s group (m, rad or rad/s).
    #[serde(default)]
    pub g_max: f64,
    /// The row that gives [`LegPlan::g_max`].
    #[serde(default)]
    pub worst_row: String,
    /// Why the leg cannot be mapped with any candidate (empty when it can).
    pub reason: String,
    /// For a leg with no feasible setup: the binding row and whether any DOF can move it
    /// ([`crate::diagnose`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<crate::diagnose::Diagnosis>,
    /// The curves that map the leg whole on its setup (`plan --curves`; absent: the lines do,
    /// or nothing does). `map --plan --curves` finds them again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves: Option<crate::curves::Curves>,
}

/// Wall time per stage [s].
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlanTiming {
    pub candidates: f64,
    pub screening: f64,
    pub verification: f64,
    pub assignment: f64,
    pub audit: f64,
    /// Finer lamp poses for the legs no candidate maps ([`PlanSettings::lamp_refine`](super::PlanSettings::lamp_refine)).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lamp_refinement: f64,
    /// Curve refinement of the legs the lines do not map (`plan --curves`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub curves: f64,
    pub total: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero_count(v: &usize) -> bool {
    *v == 0
}

/// `plan.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    pub mission: String,
    pub scale: f64,
    pub lamps: Vec<LampPose>,
    /// Family candidates dropped for their geometry (outside the cage, on a robot base, target
    /// range leaving the cage).
    pub lamps_dropped: usize,
    /// How many of `lamps` (the last ones) are refined family poses
    /// ([`PlanSettings::lamp_refine`](super::PlanSettings::lamp_refine)).
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub lamps_refined: usize,
    pub rails: Vec<f64>,
    pub legs: Vec<LegPlan>,
    pub legs_unmappable: usize,
    pub lamp_moves: usize,
    pub total_cost: f64,
    pub backend: String,
    /// (leg, lamp, rail) setups evaluated, and cell-sample evaluations in screening.
    pub setups: usize,
    pub screening_evaluations: u64,
    /// Setups screening rejected that a full-sample check of the same grid keeps (audit only).
    pub dropped_by_screening: Option<usize>,
    pub timing: PlanTiming,
    /// The facility the plan was made on (its TOML, before any leg's setup): `map --plan` and
    /// `explore --plan` refuse the plan on another facility and name the keys that differ.
    /// Empty in plans written before it existed (then not checked).
    #[serde(default)]
    pub facility_toml: String,
}

impl Plan {
    /// The facility of leg `id` under this plan (lamp pose and rail position set).
    pub fn facility_for(&self, base: &Facility, id: &str) -> Option<Facility> {
        let lp = self.legs.iter().find(|l| l.leg == id)?;
        Some(base.with_setup(&self.lamps[lp.lamp], lp.rail))
    }

    /// The difference between the facility the plan was made on and `fac` (`None`: the same,
    /// or a plan that does not record its facility): the differing keys, at most five, as
    /// `key: plan value -> this value`.
    pub fn facility_difference(&self, fac: &Facility) -> Option<String> {
        if self.facility_toml.is_empty() {
            return None;
        }
        let flat = |text: &str| -> std::collections::BTreeMap<String, String> {
            let mut out = std::collections::BTreeMap::new();
            if let Ok(v) = text.parse::<toml::Value>() {
                flatten_toml("", &v, &mut out);
            }
            out
        };
        let (a, b) = (flat(&self.facility_toml), flat(&fac.to_toml()));
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        let none = "(absent)".to_string();
        let diffs: Vec<String> = keys
            .into_iter()
            .filter(|k| a.get(*k) != b.get(*k))
            .map(|k| format!("{k}: {} -> {}", a.get(k).unwrap_or(&none), b.get(k).unwrap_or(&none)))
            .collect();
        match diffs.len() {
            0 => None,
            n if n > 5 => Some(format!("{}; and {} more", diffs[..5].join("; "), n - 5)),
            _ => Some(diffs.join("; ")),
        }
    }

    /// Read `plan.json`.
    pub fn load(path: &std::path::Path) -> Result<Plan, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlanError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| PlanError::Read {
            path: path.to_path_buf(),
            message: format!("line {}: {e}", e.line()),
        })
    }
}

/// Every leaf of a TOML value as `section.key = value` text (arrays whole).
fn flatten_toml(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten_toml(&key, x, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}
