//! The `[job]` table of the facility file: the settings of the dataset's per-robot
//! stop-and-dwell INFORM jobs (joint speed VJ in percent of each axis' maximum), and the
//! facility's tolerance on a frame's camera-to-mockup relative pose against its label (mm of
//! the target origin in the camera frame, deg of the relative attitude; facility scale). The
//! pulse conversion is not here: it is the `[controller]` calibration ([`crate::robot::pulses`]).

/// The per-robot stop-and-dwell INFORM jobs of the dataset (`[job]`). Their pulses come from
/// the `[controller]` calibration ([`crate::robot::pulses::ControllerCalibration`]), the one
/// pulse setting of both robots that the coordinated job uses too.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JobConfig {
    /// Joint speed used between capture poses, percent of the maximum (VJ). Default 5.
    pub speed_percent: f64,
    /// Largest error of a frame's camera-to-mockup relative position against its label [mm]
    /// (the target origin in the camera frame, facility scale). A job whose modelled pulse
    /// misses it is not written. Default 1 mm (docs/method.md §14: below the lab's ground-truth
    /// chain, so the trigger adds nothing measurable to a label's error).
    pub frame_tolerance_mm: f64,
    /// Largest error of a frame's camera-to-mockup relative attitude against its label [deg].
    /// Default 0.1 deg.
    pub frame_tolerance_deg: f64,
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
            frame_tolerance_mm: 1.0,
            frame_tolerance_deg: 0.1,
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
        for (field, v) in [
            ("frame_tolerance_mm", self.frame_tolerance_mm),
            ("frame_tolerance_deg", self.frame_tolerance_deg),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(JobConfigError::Tolerance { field, value: v });
            }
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
    /// A frame tolerance that is not a positive number.
    #[error("job.{field} must be a positive number, got {value}")]
    Tolerance { field: &'static str, value: f64 },
}
