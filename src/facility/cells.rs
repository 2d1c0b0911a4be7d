//! The built-in cells: the default (`raffaello`, two Yaskawa GP12, [`Facility::default`]) and a
//! second one of other arms, each a [`Facility`] (frame F, metres, degrees as in the file).
//!
//! `kuka_kr16_pair` is assumed, not a lab's drawing: two KUKA KR 16-2 (reach 1.61 m against the
//! GP12's 1.44 m), so every distance of the default cell is grown by about 1.2:
//! - bases 2.4 m apart on the x axis (robot 1 at x = -1.2 m facing +x, robot 2 at x = +1.2 m
//!   facing -x), against 2.0 m;
//! - robot 1 on a 3.0 m rail along -x (against 2.0 m), the longer rail of such labs;
//! - a cage of 8 x 5 x 3.2 m (x from -5.0 to 3.0 m, y +-2.5 m), against 6 x 4 x 3 m;
//! - the nominal target at (0.4, 0, 1.3) m, 1.6 m from the lamp along the default's lamp axis
//!   (60 deg from the robot-2-to-robot-1 direction), and the default lamp family about the
//!   bases' midpoint;
//! - the link capsules of the KR 16-2 preset, which enclose its published collision meshes
//!   ([`crate::arms`]), a park pose of its own ([`KUKA_PARK_R1`]), and the default cell's
//!   margins, camera, mockup and motion limits (the KR 16-2's joint accelerations and jerks are
//!   not published here either: the GP12's assumed ones are kept).

use super::{Cage, Facility, Lamp, MotionConfig, Rail, RobotBase};

/// The KUKA cell's park poses [rad]: upper arm upright (A2 = -90 deg), forearm folded down (A3 =
/// 1.9 rad), each arm turned away from the other and from the lamp family's side (A1 about
/// -103 deg on robot 1, +86 deg on robot 2; joint 1 turns about -z). Found by trying poses
/// with `robot` on the demo mapped at the cell's recommended 1/978: this one holds every row at
/// rest over every setup of that map and the whole rail travel (4 mm inside the lamp row), and
/// all 14 runs are runnable from it; the GP12's default park is not (robot 1's forearm in the
/// lamp, 0.13 m).
pub const KUKA_PARK_R1: [f64; 6] = [-1.8, -1.57, 1.9, 0.0, 1.0, 0.0];
pub const KUKA_PARK_R2: [f64; 6] = [1.5, -1.57, 1.9, 0.0, 1.0, 0.0];

/// The park poses a built-in cell assumes for arm `key` (both robots): an assumption the robot
/// export may replace by a scanned park that holds ([`crate::robot::park::choose_park`]), as a
/// park the lab sets is not.
pub fn built_in_park(key: &str) -> [[f64; 6]; 2] {
    match key {
        "kuka_kr16_2" => [KUKA_PARK_R1, KUKA_PARK_R2],
        _ => [super::motion::PARK; 2],
    }
}

/// The built-in cells' names, the default first.
pub const CELLS: [&str; 2] = ["raffaello", "kuka_kr16_pair"];

/// Errors of the cell table.
#[derive(Debug, thiserror::Error)]
#[error("unknown cell {name:?}: the built-in cells are {}", CELLS.join(", "))]
pub struct UnknownCell {
    pub name: String,
}

/// The built-in cell `name`.
pub fn cell(name: &str) -> Result<Facility, UnknownCell> {
    match name {
        "raffaello" => Ok(Facility::default()),
        "kuka_kr16_pair" => Ok(kuka_kr16_pair()),
        _ => Err(UnknownCell { name: name.into() }),
    }
}

/// Two KUKA KR 16-2, robot 1 on a 3 m rail (module doc).
pub fn kuka_kr16_pair() -> Facility {
    let arm = "kuka_kr16_2";
    let preset = crate::arms::preset(arm).expect("a built-in arm");
    let s = [-0.5, 3f64.sqrt() / 2.0, 0.0];
    let target = [0.4, 0.0, 1.3];
    Facility {
        note: "assumed: a second built-in cell, two KUKA KR 16-2 (src/facility/cells.rs)".into(),
        cage: Cage {
            x: [-5.0, 3.0],
            y: [-2.5, 2.5],
            z: [0.0, 3.2],
        },
        robot1: RobotBase {
            position: [-1.2, 0.0, 0.0],
            yaw_deg: 0.0,
            arm: arm.into(),
        },
        robot2: RobotBase {
            position: [1.2, 0.0, 0.0],
            yaw_deg: 180.0,
            arm: arm.into(),
        },
        rail: Rail {
            axis: [-1.0, 0.0, 0.0],
            travel: 3.0,
            position: 0.0,
            candidates: None,
            robot: Rail::DEFAULT_ROBOT,
        },
        lamp: Lamp {
            position: [target[0] + 1.6 * s[0], 1.6 * s[1], target[2]],
            axis: s,
            ..Lamp::default()
        },
        links: preset.links,
        motion: MotionConfig {
            park_r1: KUKA_PARK_R1,
            park_r2: KUKA_PARK_R2,
            ..MotionConfig::default()
        },
        ..Facility::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn every_cell_is_valid_and_round_trips_through_its_toml() {
        for name in CELLS {
            let f = cell(name).unwrap();
            f.validate(Path::new(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
            let back = Facility::from_toml(&f.to_toml(), Path::new("x.toml")).unwrap();
            assert_eq!(back, f, "{name}");
        }
        assert_eq!(kuka_kr16_pair().arm().spec.name, "KUKA KR 16-2");
        let e = cell("nope").unwrap_err().to_string();
        assert!(e.contains("raffaello, kuka_kr16_pair"), "{e}");
    }
}
