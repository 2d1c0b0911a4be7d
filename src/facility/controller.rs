//! The robot controller's calibration, the optional `[controller]` table of the facility file:
//! encoder pulses per degree and zero pulses of every axis of both GP12, pulses per millimetre
//! of robot 1's rail, and the I/O numbers the INFORM jobs use.
//!
//! Conversion (per axis): `pulses = round(deg(q) * pulses_per_degree + zero_pulses)`, `q` [rad];
//! the rail: `pulses = round(1000 * s[m] * pulses_per_mm + zero_pulses)`. These numbers belong to
//! the specific controller (its ALL.PRM / RC.PRM parameters); they are not derivable from the
//! URDF. Without the table, or with the legacy placeholder values (1000 pulses per degree on
//! every axis) or no `source`, the calibration is a placeholder
//! ([`ControllerCalibration::placeholder_reason`]); the robot export refuses it unless allowed
//! ([`crate::robot::pulses::check`]).

use crate::kinematics::Joints;
use crate::roles::{Robot, Roles};

/// The legacy placeholder value (pulses per degree, pulses per mm).
pub const PLACEHOLDER_PULSES: f64 = 1000.0;

/// The `[controller]` table.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerCalibration {
    /// Where the numbers were read (e.g. "YRC1000 #1234 ALL.PRM, 2026-11-02"). Empty: placeholder.
    pub source: String,
    /// Pulses per degree of robot 1's axes S, L, U, R, B, T.
    pub r1_pulses_per_degree: [f64; 6],
    /// Pulses at joint angle zero of robot 1's axes.
    pub r1_zero_pulses: [i64; 6],
    pub r2_pulses_per_degree: [f64; 6],
    pub r2_zero_pulses: [i64; 6],
    /// Pulses per millimetre of the rail (base axis of robot 1's group).
    pub rail_pulses_per_mm: f64,
    /// Pulses at rail position 0.
    pub rail_zero_pulses: i64,
    /// The rail's speed at VJ = 100 [m/s] (controller parameter).
    pub rail_max_speed: f64,
    /// Universal output number pulsed at every frame pose (camera trigger), `OT#(n)`.
    pub camera_output: u32,
    /// Universal input the job waits for before the first motion (camera ready), `IN#(n)`; 0: none.
    pub ready_input: u32,
    /// Position level `PL` of the motion lines between poses (0 = exact stop ... 8).
    pub position_level: u8,
    /// Width of the camera trigger pulse `PULSE OT#(n) T=...` [s] (0.01 s resolution).
    pub trigger_pulse_s: f64,
    /// Radius of the positioning zone of `position_level` [mm] (the controller's parameter
    /// S1CxG033..S1CxG040 for PL 1..8; ASSUMED default 25 mm): with PL > 0 the instruction
    /// after a motion line runs when robot 1's tool point enters this zone of its target.
    pub pl_zone_mm: f64,
    /// Where the camera pulses go ([`crate::robot::inform_model`]): `stop` (default) writes the
    /// line that reaches each frame's pose with PL=0, so that its PULSE runs once both groups
    /// stand at the pose; `zone` keeps `position_level` on those lines and places each PULSE by
    /// the modelled zone entry (the job is refused where that is off its label by more than
    /// `[motion] frame_tolerance_m` / `frame_tolerance_deg`).
    pub trigger_placement: TriggerPlacement,
    /// From the PULSE instruction to the end of the camera's exposure [s] (output delay,
    /// camera trigger delay, exposure; ASSUMED 0.05): the frame is taken in this window. With
    /// `stop` placement both robots hold still this long after the pulse (`TIMER T=`).
    pub exposure_s: f64,
    /// Time a PL=0 line adds to its VJ duration [s] (deceleration to rest, positioning
    /// completion, acceleration; ASSUMED 0.1): the timing cost of a stop, reported in the job's
    /// duration, not a pose error.
    pub stop_settle_s: f64,
}

/// How the coordinated job places the camera pulses (`[controller] trigger_placement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TriggerPlacement {
    /// PL=0 on the line that reaches a frame's pose; the PULSE runs at the pose.
    #[default]
    Stop,
    /// PL=`position_level` throughout; the PULSE after the line whose zone entry is nearest
    /// the frame's time.
    Zone,
}

impl Default for ControllerCalibration {
    fn default() -> Self {
        Self {
            source: String::new(),
            r1_pulses_per_degree: [PLACEHOLDER_PULSES; 6],
            r1_zero_pulses: [0; 6],
            r2_pulses_per_degree: [PLACEHOLDER_PULSES; 6],
            r2_zero_pulses: [0; 6],
            rail_pulses_per_mm: PLACEHOLDER_PULSES,
            rail_zero_pulses: 0,
            rail_max_speed: 1.0,
            camera_output: 1,
            ready_input: 1,
            position_level: 3,
            trigger_pulse_s: 0.02,
            pl_zone_mm: 25.0,
            trigger_placement: TriggerPlacement::Stop,
            exposure_s: 0.05,
            stop_settle_s: 0.1,
        }
    }
}

/// Why a calibration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("[controller]: {0}")]
    Invalid(String),
    #[error(
        "[controller]: the pulse calibration is a placeholder ({0}); put the controller's values in the \
         facility file's [controller] table (with `source`), or pass --allow-placeholder-pulses to write \
         jobs marked DO NOT RUN"
    )]
    Placeholder(String),
}

impl ControllerCalibration {
    /// Why this calibration is a placeholder, or `None` when it names a source and no axis has
    /// the legacy placeholder value.
    pub fn placeholder_reason(&self) -> Option<String> {
        if self.source.trim().is_empty() {
            return Some("no `source`".into());
        }
        let all = self.r1_pulses_per_degree.iter().chain(&self.r2_pulses_per_degree);
        if all.clone().any(|p| *p == PLACEHOLDER_PULSES) || self.rail_pulses_per_mm == PLACEHOLDER_PULSES {
            return Some(format!("an axis has the placeholder value {PLACEHOLDER_PULSES}"));
        }
        None
    }

    /// Finite, non-zero factors, a positive rail speed, a valid PL and output number.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let bad = |m: String| Err(CalibrationError::Invalid(m));
        for (name, v) in [
            ("r1_pulses_per_degree", &self.r1_pulses_per_degree),
            ("r2_pulses_per_degree", &self.r2_pulses_per_degree),
        ] {
            if !v.iter().all(|p| p.is_finite() && *p != 0.0) {
                return bad(format!("field `{name}`: must be finite and non-zero, got {v:?}"));
            }
        }
        if !(self.rail_pulses_per_mm.is_finite() && self.rail_pulses_per_mm != 0.0) {
            return bad(format!(
                "field `rail_pulses_per_mm`: must be finite and non-zero, got {}",
                self.rail_pulses_per_mm
            ));
        }
        if !(self.rail_max_speed > 0.0 && self.rail_max_speed.is_finite()) {
            return bad(format!(
                "field `rail_max_speed`: must be > 0, got {}",
                self.rail_max_speed
            ));
        }
        if self.position_level > 8 {
            return bad(format!(
                "field `position_level`: must be 0..=8, got {}",
                self.position_level
            ));
        }
        if !(self.trigger_pulse_s >= 0.01 && self.trigger_pulse_s <= 10.0) {
            return bad(format!(
                "field `trigger_pulse_s`: must lie in [0.01, 10] s, got {}",
                self.trigger_pulse_s
            ));
        }
        if !(self.pl_zone_mm >= 0.0 && self.pl_zone_mm <= 10_000.0) {
            return bad(format!(
                "field `pl_zone_mm`: must lie in [0, 10000] mm, got {}",
                self.pl_zone_mm
            ));
        }
        for (name, v) in [("exposure_s", self.exposure_s), ("stop_settle_s", self.stop_settle_s)] {
            if !(0.0..=10.0).contains(&v) {
                return bad(format!("field `{name}`: must lie in [0, 10] s, got {v}"));
            }
        }
        if self.camera_output == 0 {
            return bad("field `camera_output`: output numbers start at 1".into());
        }
        Ok(())
    }

    /// The calibration of the lab robot that has role `robot` (the tables are by lab number,
    /// `r1_*` and `r2_*`).
    fn of(&self, roles: Roles, robot: Robot) -> (&[f64; 6], &[i64; 6]) {
        match roles.number(robot) {
            1 => (&self.r1_pulses_per_degree, &self.r1_zero_pulses),
            _ => (&self.r2_pulses_per_degree, &self.r2_zero_pulses),
        }
    }

    /// Pulses of the robot that has role `robot` at joints `q` [rad].
    pub fn pulses(&self, roles: Roles, robot: Robot, q: &Joints) -> [i64; 6] {
        let (k, z) = self.of(roles, robot);
        std::array::from_fn(|i| (q[i].to_degrees() * k[i] + z[i] as f64).round() as i64)
    }

    /// Joints [rad] of the robot that has role `robot` at pulses `p` (the inverse of
    /// [`Self::pulses`]: what the controller is commanded once the joints are rounded to whole
    /// pulses).
    pub fn joints(&self, roles: Roles, robot: Robot, p: &[i64; 6]) -> Joints {
        let (k, z) = self.of(roles, robot);
        std::array::from_fn(|i| ((p[i] - z[i]) as f64 / k[i]).to_radians())
    }

    /// Rail position [m] at pulses `p` (the inverse of [`Self::rail_pulses`]).
    pub fn rail_position(&self, p: i64) -> f64 {
        (p - self.rail_zero_pulses) as f64 / self.rail_pulses_per_mm / 1000.0
    }

    /// Pulses of the rail at position `s` [m].
    pub fn rail_pulses(&self, s: f64) -> i64 {
        (s * 1000.0 * self.rail_pulses_per_mm + self.rail_zero_pulses as f64).round() as i64
    }
}

/// A calibration with measured-looking pulses (no placeholder), for the crate's unit tests.
#[cfg(test)]
pub(crate) fn test_calibration() -> ControllerCalibration {
    ControllerCalibration {
        source: "test controller".into(),
        r1_pulses_per_degree: [1435.0, 1435.0, 1300.0, 800.0, 800.0, 500.0],
        r2_pulses_per_degree: [1435.0, 1435.0, 1300.0, 800.0, 800.0, 500.0],
        rail_pulses_per_mm: 200.0,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real() -> ControllerCalibration {
        test_calibration()
    }

    #[test]
    fn pulse_conversion() {
        let mut c = real();
        c.r1_zero_pulses = [10, 0, 0, 0, 0, -5];
        let p = c.pulses(
            Roles::BUILT_IN,
            Robot::Camera,
            &[
                1f64.to_radians(),
                0.0,
                -2f64.to_radians(),
                0.0,
                0.0,
                0.5f64.to_radians(),
            ],
        );
        assert_eq!(p, [1445, 0, -2600, 0, 0, 245]);
        // Back to joints: within half a pulse of the angles.
        let q = c.joints(Roles::BUILT_IN, Robot::Camera, &p);
        assert!((q[0] - 1f64.to_radians()).abs() <= (0.5 / 1435.0f64).to_radians());
        assert!((q[5] - 0.5f64.to_radians()).abs() <= (0.5 / 500.0f64).to_radians());
        c.rail_zero_pulses = 7;
        assert_eq!(c.rail_pulses(0.25), 50_007);
        assert!((c.rail_position(50_007) - 0.25).abs() < 1e-15);
    }
}
