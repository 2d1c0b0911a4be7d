//! The `[job]` table of the facility file: the settings of the dataset's per-robot
//! stop-and-dwell INFORM jobs (joint speed VJ in percent of each axis' maximum). The tolerance
//! on a frame's camera-to-mockup relative pose against its label is the run's, for every
//! trigger path (`[motion] frame_tolerance_m`, `frame_tolerance_deg`). The
//! pulse conversion is not here: it is the `[controller]` calibration ([`crate::robot::pulses`]).

/// The per-robot stop-and-dwell INFORM jobs of the dataset (`[job]`). Their pulses come from
/// the `[controller]` calibration ([`crate::robot::pulses::ControllerCalibration`]), the one
/// pulse setting of both robots that the coordinated job uses too.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JobConfig {
    /// Joint speed used between capture poses, percent of the maximum (VJ). Default 5.
    pub speed_percent: f64,
    /// The old `[job]` pulse keys, read only to say where they went.
    #[serde(rename = "pulses_per_degree", skip_serializing)]
    moved_pulses_per_degree: Option<serde::de::IgnoredAny>,
    #[serde(rename = "zero_offset_pulses", skip_serializing)]
    moved_zero_offset_pulses: Option<serde::de::IgnoredAny>,
}

impl Default for JobConfig {
    fn default() -> Self {
        Self::new(5.0)
    }
}

impl JobConfig {
    /// Jobs moving at `speed_percent` of the maximum joint speed.
    pub fn new(speed_percent: f64) -> Self {
        Self {
            speed_percent,
            moved_pulses_per_degree: None,
            moved_zero_offset_pulses: None,
        }
    }

    /// Check the settings (and refuse the old pulse keys, naming their new home).
    pub fn validate(&self) -> Result<(), JobConfigError> {
        if self.moved_pulses_per_degree.is_some() || self.moved_zero_offset_pulses.is_some() {
            return Err(JobConfigError::MovedPulses);
        }
        if !(0.01..=100.0).contains(&self.speed_percent) {
            return Err(JobConfigError::Speed(self.speed_percent));
        }
        Ok(())
    }
}

/// A `[job]` table that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobConfigError {
    /// The old pulse keys, which moved to `[controller]`.
    #[error(
        "job.pulses_per_degree and job.zero_offset_pulses moved to the [controller] table \
         (r1_pulses_per_degree, r1_zero_pulses, r2_pulses_per_degree, r2_zero_pulses, with `source`): \
         one pulse calibration per robot, for the dataset's jobs and the coordinated job alike; \
         remove them from [job]"
    )]
    MovedPulses,
    /// `speed_percent` outside [0.01, 100] [%].
    #[error("job.speed_percent must be in [0.01, 100], got {0}")]
    Speed(f64),
}
