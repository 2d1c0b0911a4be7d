//! Robot-controller calibration for the INFORM jobs: encoder pulses per degree and zero pulses
//! of every axis of both GP12, pulses per millimetre of robot 1's rail, and the I/O numbers the
//! jobs use. It is the optional `[controller]` table of the facility file.
//!
//! Conversion (per axis): `pulses = round(deg(q) * pulses_per_degree + zero_pulses)`; the rail:
//! `pulses = round(1000 * s[m] * pulses_per_mm + zero_pulses)`. These numbers belong to the
//! specific controller (its ALL.PRM / RC.PRM parameters); they are not derivable from the URDF.
//! Without the table, or with the legacy placeholder values (1000 pulses per degree on every
//! axis) or no `source`, the calibration is a PLACEHOLDER and [`check`] refuses it unless the
//! caller allows placeholders explicitly.
//!
//! The table itself, its validation and the conversion are the facility's
//! ([`crate::facility::controller`]); re-exported here.

pub use crate::facility::controller::{CalibrationError, ControllerCalibration, TriggerPlacement, PLACEHOLDER_PULSES};

/// The calibration to use: the facility's table (or the placeholder default when absent),
/// validated; a placeholder is refused unless `allow_placeholder`. Returns it with the
/// placeholder reason (when allowed through).
pub fn check(
    table: Option<&ControllerCalibration>,
    allow_placeholder: bool,
) -> Result<(ControllerCalibration, Option<String>), CalibrationError> {
    let cal = table.cloned().unwrap_or_default();
    cal.validate()?;
    let reason = match (table, cal.placeholder_reason()) {
        (None, _) => Some("no [controller] table in the facility file".to_string()),
        (Some(_), r) => r,
    };
    if let Some(r) = &reason {
        if !allow_placeholder {
            return Err(CalibrationError::Placeholder(r.clone()));
        }
    }
    Ok((cal, reason))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real() -> ControllerCalibration {
        crate::facility::controller::test_calibration()
    }

    #[test]
    fn placeholders_are_refused_unless_allowed() {
        let e = check(None, false).unwrap_err().to_string();
        assert!(
            e.contains("placeholder") && e.contains("--allow-placeholder-pulses"),
            "{e}"
        );
        let (_, why) = check(None, true).unwrap();
        assert!(why.unwrap().contains("no [controller]"));
        let mut c = real();
        c.r2_pulses_per_degree[4] = PLACEHOLDER_PULSES;
        assert!(matches!(check(Some(&c), false), Err(CalibrationError::Placeholder(_))));
        c = real();
        c.source = " ".into();
        assert!(matches!(check(Some(&c), false), Err(CalibrationError::Placeholder(_))));
        assert_eq!(check(Some(&real()), false).unwrap().1, None);
    }

    #[test]
    fn invalid_values_name_the_field() {
        let mut c = real();
        c.rail_pulses_per_mm = 0.0;
        assert!(check(Some(&c), true)
            .unwrap_err()
            .to_string()
            .contains("rail_pulses_per_mm"));
        c = real();
        c.position_level = 9;
        assert!(check(Some(&c), true)
            .unwrap_err()
            .to_string()
            .contains("position_level"));
    }
}
