//! The decision space x = (x1 [rad], x2 [rad per facility second], x3 [-]) of a leg's mapping
//! ([`crate::mapping`], docs/method.md §5): its bounds and the one map from x3 to the target's
//! distance from the lamp, `d(x3) = d_min + (x3 - 0.2) / 0.8 (d_max - d_min)` [m]
//! ([`XSpace::distance_of`]; [`crate::facility::Facility::distance_of`] applies it with the
//! facility's `target_distance`). x1 is an angle about the lamp axis s_F (facility frame F), x2
//! its rate. No other state: both the facility and the mapping import it from here.

/// The space of the decision vector x = (x1 [rad], x2 [rad per facility second], x3 [-]): its
/// bounds and the map from x3 to the target's distance from the lamp. x1 is periodic: the
/// explorer grid covers one turn [-pi, pi), the SQP may move over two turns either side
/// ([`XSpace::X1_SQP`]) and wraps afterwards. x2's half-range is a setting of the explorer grid
/// and the SQP (`x2_max`). x3 runs from [`XSpace::X3`]`.0` (target at `d_min` from the lamp) to
/// `.1` (at `d_max`), linearly ([`XSpace::distance_of`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XSpace {
    /// Half-range of x2 [rad per facility second].
    pub x2_max: f64,
}

impl XSpace {
    /// The explorer grid's range of x1 [rad] (one turn; the upper end excluded).
    pub const X1_GRID: (f64, f64) = (-std::f64::consts::PI, std::f64::consts::PI);
    /// The SQP's bounds on x1 [rad] (x1 is periodic; wrapped to [-pi, pi) afterwards).
    pub const X1_SQP: (f64, f64) = (-2.0 * std::f64::consts::PI, 2.0 * std::f64::consts::PI);
    /// Range of x3 [-].
    pub const X3: (f64, f64) = (0.2, 1.0);

    /// Target distance from the lamp [m] for x3: `d_min + (x3 - x3_lo) / (x3_hi - x3_lo)
    /// (d_max - d_min)`.
    pub fn distance_of(x3: f64, d_min: f64, d_max: f64) -> f64 {
        let (lo, hi) = Self::X3;
        d_min + (x3 - lo) / (hi - lo) * (d_max - d_min)
    }

    /// Lower and upper bounds of x for the SQP: x1 over [`Self::X1_SQP`], x2 over
    /// `[-x2_max, x2_max]`, x3 over [`Self::X3`].
    pub fn sqp_bounds(&self) -> ([f64; 3], [f64; 3]) {
        (
            [Self::X1_SQP.0, -self.x2_max, Self::X3.0],
            [Self::X1_SQP.1, self.x2_max, Self::X3.1],
        )
    }

    /// A point of x given by a user (`map-at --x`): finite, x3 within [`Self::X3`].
    pub fn check_point(x: [f64; 3]) -> Result<(), XError> {
        for (i, v) in x.iter().enumerate() {
            if !v.is_finite() {
                return Err(XError::NotFinite {
                    index: i + 1,
                    value: *v,
                });
            }
        }
        let (lo, hi) = Self::X3;
        if !(lo..=hi).contains(&x[2]) {
            return Err(XError::X3OutOfRange { value: x[2], lo, hi });
        }
        Ok(())
    }
}

/// A point outside [`XSpace`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum XError {
    #[error("x{index} must be a finite number, got {value}")]
    NotFinite { index: usize, value: f64 },
    #[error("x3 must lie in [{lo}, {hi}], got {value}")]
    X3OutOfRange { value: f64, lo: f64, hi: f64 },
}

/// Range of x3 [-]: [`XSpace::X3`] (the explorer's grid and shader constants read it under
/// this name).
pub const X3_RANGE: (f64, f64) = XSpace::X3;
