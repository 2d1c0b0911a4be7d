//! The typed identifiers the whole pipeline shares: which robot by its role ([`Robot`]: the
//! camera arm or the mockup arm), which lab robot has which role ([`Roles`]), and which side of
//! the target's equator the camera is over ([`Hemisphere`]). They replace the numbers and signs
//! that used to travel as `usize` (1/2 in some modules, 0/1 in others) and `f64` (±1): a swapped
//! argument no longer compiles. No math here; the signs and indices the math needs come from
//! [`Robot::index`] and [`Hemisphere::sign`].
//!
//! Two numberings, kept apart by type: the math's per-robot arrays are in role order
//! ([`Robot::index`]: 0 the camera arm, 1 the mockup arm, the thesis' order of the 161 rows);
//! every name the lab or a file sees (`robot1`, `r2_joint_1_s`, `///GROUP1 RB1`, `q1_*`,
//! `[robot2]`, `park_r1`) uses the lab's number of the robot, which only [`Roles::number`]
//! gives. The built-in cell's roles ([`Roles::BUILT_IN`]: the camera on robot 1) make the two
//! agree.

use serde::{Deserialize, Serialize};

/// One of the two arms, by its role: the one that carries the navigation camera, or the one that
/// carries the asteroid mockup. Which lab robot (1 or 2) that is, is the facility's
/// [`Roles`]; this type has no lab number on purpose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Robot {
    /// The arm that carries the camera (lab robot 1 in the built-in cell).
    Camera,
    /// The arm that carries the mockup (lab robot 2 in the built-in cell).
    Mockup,
}

impl Robot {
    /// Both robots in role order (the camera arm, the mockup arm).
    pub const BOTH: [Robot; 2] = [Robot::Camera, Robot::Mockup];

    /// 0 for the camera arm, 1 for the mockup arm: the position in per-robot arrays.
    pub const fn index(self) -> usize {
        match self {
            Robot::Camera => 0,
            Robot::Mockup => 1,
        }
    }

    /// What the robot carries: `camera` or `mockup`.
    pub const fn payload(self) -> &'static str {
        match self {
            Robot::Camera => "camera",
            Robot::Mockup => "mockup",
        }
    }

    /// The robot at array position `i` (0 or 1); `None` otherwise.
    pub const fn from_index(i: usize) -> Option<Robot> {
        match i {
            0 => Some(Robot::Camera),
            1 => Some(Robot::Mockup),
            _ => None,
        }
    }

    /// The other robot.
    pub const fn other(self) -> Robot {
        match self {
            Robot::Camera => Robot::Mockup,
            Robot::Mockup => Robot::Camera,
        }
    }
}

/// The prefix of lab robot 1's and lab robot 2's links and joints (URDF, JointTrajectory), in lab
/// order ([`Roles::prefix`] gives a role's).
pub const LAB_PREFIXES: [&str; 2] = ["r1_", "r2_"];

/// Which lab robot has which role: the facility's `[roles]` table. The lab numbers its two
/// robots (the controller's R1 and R2, the facility file's `[robot1]` and `[robot2]`); `camera`
/// says which of them carries the camera, and the other carries the mockup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Roles {
    /// The lab number (1 or 2) of the robot that carries the camera.
    pub camera: u8,
}

impl Default for Roles {
    fn default() -> Self {
        Roles::BUILT_IN
    }
}

impl Roles {
    /// The built-in cell's roles and the thesis': robot 1 carries the camera, robot 2 the mockup.
    pub const BUILT_IN: Roles = Roles { camera: 1 };

    /// Whether these are [`Roles::BUILT_IN`] (the facility file then omits `[roles]`).
    pub fn is_built_in(&self) -> bool {
        *self == Roles::BUILT_IN
    }

    /// Whether `camera` is a lab number (1 or 2).
    pub const fn is_valid(&self) -> bool {
        matches!(self.camera, 1 | 2)
    }

    /// The lab number (1 or 2) of the robot that has role `robot`. Invalid roles (refused by
    /// facility validation) read as the built-in ones.
    pub const fn number(self, robot: Robot) -> u8 {
        let camera = if self.is_valid() { self.camera } else { 1 };
        match robot {
            Robot::Camera => camera,
            Robot::Mockup => 3 - camera,
        }
    }

    /// The role of lab robot `n` (1 or 2); `None` for any other number.
    pub const fn robot(self, n: u8) -> Option<Robot> {
        match n {
            1 | 2 if n == self.number(Robot::Camera) => Some(Robot::Camera),
            1 | 2 => Some(Robot::Mockup),
            _ => None,
        }
    }

    /// Both robots in lab order (lab robot 1's role, then lab robot 2's): the order of the
    /// controller's groups and of every per-robot column a file writes.
    pub const fn lab_order(self) -> [Robot; 2] {
        match self.number(Robot::Camera) {
            1 => [Robot::Camera, Robot::Mockup],
            _ => [Robot::Mockup, Robot::Camera],
        }
    }

    /// `robot1` / `robot2`: the lab name of role `robot`, as in the constraint row names.
    pub fn name(self, robot: Robot) -> String {
        format!("robot{}", self.number(robot))
    }

    /// `r1_` / `r2_`: the prefix of role `robot`'s links and joints in the URDF and in
    /// JointTrajectory goals.
    pub const fn prefix(self, robot: Robot) -> &'static str {
        LAB_PREFIXES[self.number(robot) as usize - 1]
    }

    /// Two per-robot values in role order, from the file's lab order (`[lab1, lab2]`).
    pub fn from_lab<T: Copy>(self, lab: [T; 2]) -> [T; 2] {
        Robot::BOTH.map(|r| lab[self.number(r) as usize - 1])
    }

    /// Two per-robot values in lab order, from role order: [`Roles::from_lab`]'s inverse.
    pub fn to_lab<T: Copy>(self, role: [T; 2]) -> [T; 2] {
        self.lab_order().map(|r| role[r.index()])
    }
}

/// Which side of the target equator the camera is over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Hemisphere {
    North,
    South,
}

impl Hemisphere {
    /// +1 for North, -1 for South.
    pub const fn sign(self) -> f64 {
        match self {
            Hemisphere::North => 1.0,
            Hemisphere::South => -1.0,
        }
    }

    /// Hemisphere of a target-frame pole coordinate (`z >= 0` is North).
    pub fn of_z(z: f64) -> Self {
        if z >= 0.0 {
            Hemisphere::North
        } else {
            Hemisphere::South
        }
    }
}

impl std::fmt::Display for Hemisphere {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Hemisphere::North => "north",
            Hemisphere::South => "south",
        })
    }
}

/// Serde `with` module writing a [`Hemisphere`] as its sign, `1.0` / `-1.0` (the form every
/// product file has always carried), and reading a sign (any positive number is North, any
/// negative South) or a name (`"north"` / `"south"`, any case). Use it as
/// `#[serde(with = "crate::roles::hemisphere_sign")]`.
pub mod hemisphere_sign {
    use super::Hemisphere;
    use serde::{Deserialize, Deserializer, Serializer};

    /// The sign as an `f64` (`1.0` north, `-1.0` south).
    pub fn serialize<S: Serializer>(h: &Hemisphere, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(h.sign())
    }

    /// A sign or a name, as written by this program or by hand.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Hemisphere, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Written {
            Sign(f64),
            Name(String),
        }
        let w = Written::deserialize(d)?;
        let h = match &w {
            Written::Sign(v) => super::Hemisphere::of_written_sign(*v),
            Written::Name(n) => super::Hemisphere::of_name(n),
        };
        h.ok_or_else(|| {
            let got = match w {
                Written::Sign(v) => v.to_string(),
                Written::Name(n) => format!("{n:?}"),
            };
            serde::de::Error::custom(format!("hemisphere must be +1 (north) or -1 (south), got {got}"))
        })
    }
}

impl Hemisphere {
    /// The hemisphere of a sign read from a file: any positive number is North, any negative
    /// South; `None` for 0 and NaN.
    pub fn of_written_sign(s: f64) -> Option<Self> {
        if s > 0.0 {
            Some(Hemisphere::North)
        } else if s < 0.0 {
            Some(Hemisphere::South)
        } else {
            None
        }
    }

    /// The hemisphere named `"north"` or `"south"` (any case); `None` for any other word.
    pub fn of_name(s: &str) -> Option<Self> {
        if s.eq_ignore_ascii_case("north") {
            Some(Hemisphere::North)
        } else if s.eq_ignore_ascii_case("south") {
            Some(Hemisphere::South)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbering_is_one_thing() {
        for r in Robot::BOTH {
            assert_eq!(Robot::from_index(r.index()), Some(r));
            assert_eq!(r.other().other(), r);
            assert_ne!(r.other(), r);
        }
        assert_eq!(Robot::from_index(2), None);
    }

    #[test]
    fn roles_number_the_lab_robots() {
        let b = Roles::BUILT_IN;
        assert_eq!((b.number(Robot::Camera), b.number(Robot::Mockup)), (1, 2));
        assert_eq!(b.name(Robot::Camera), "robot1");
        assert_eq!(b.lab_order(), Robot::BOTH);
        let s = Roles { camera: 2 };
        assert_eq!((s.number(Robot::Camera), s.number(Robot::Mockup)), (2, 1));
        assert_eq!((s.prefix(Robot::Camera), s.prefix(Robot::Mockup)), ("r2_", "r1_"));
        assert_eq!(s.lab_order(), [Robot::Mockup, Robot::Camera]);
        for roles in [b, s] {
            for r in Robot::BOTH {
                assert_eq!(roles.robot(roles.number(r)), Some(r));
                assert_ne!(roles.number(r), roles.number(r.other()));
            }
            assert_eq!(roles.robot(0), None);
            assert_eq!(roles.robot(3), None);
            let lab = ["lab1", "lab2"];
            assert_eq!(roles.to_lab(roles.from_lab(lab)), lab);
            assert_eq!(
                roles.from_lab(lab)[Robot::Camera.index()],
                ["lab1", "lab2"][roles.camera as usize - 1]
            );
        }
        assert!(!Roles { camera: 3 }.is_valid());
        assert_eq!(Roles { camera: 3 }.number(Robot::Camera), 1);
    }

    #[test]
    fn hemisphere_signs() {
        assert_eq!(Hemisphere::of_written_sign(1.0), Some(Hemisphere::North));
        assert_eq!(Hemisphere::of_written_sign(-1.0), Some(Hemisphere::South));
        assert_eq!(Hemisphere::of_written_sign(0.0), None);
        assert_eq!(Hemisphere::of_written_sign(f64::NAN), None);
        assert_eq!(Hemisphere::of_z(0.0), Hemisphere::North);
        assert_eq!(Hemisphere::of_z(-1e-300).sign(), -1.0);
        assert_eq!(Hemisphere::of_written_sign(0.5), Some(Hemisphere::North));
        assert_eq!(Hemisphere::of_written_sign(-2.0), Some(Hemisphere::South));
        assert_eq!(Hemisphere::of_written_sign(0.0), None);
        assert_eq!(Hemisphere::of_name("SOUTH"), Some(Hemisphere::South));
        assert_eq!(Hemisphere::of_name("east"), None);
    }

    #[derive(serde::Serialize, serde::Deserialize, Debug, PartialEq)]
    struct Wrapped {
        #[serde(with = "super::hemisphere_sign")]
        h: Hemisphere,
    }

    #[test]
    fn hemisphere_sign_serde() {
        let n = Wrapped { h: Hemisphere::North };
        let s = Wrapped { h: Hemisphere::South };
        assert_eq!(serde_json::to_string(&n).unwrap(), r#"{"h":1.0}"#);
        assert_eq!(serde_json::to_string(&s).unwrap(), r#"{"h":-1.0}"#);
        for (text, want) in [
            (r#"{"h":1.0}"#, &n),
            (r#"{"h":-1}"#, &s),
            (r#"{"h":"North"}"#, &n),
            (r#"{"h":"south"}"#, &s),
        ] {
            assert_eq!(&serde_json::from_str::<Wrapped>(text).unwrap(), want, "{text}");
        }
        for bad in [r#"{"h":0}"#, r#"{"h":"east"}"#, r#"{"h":true}"#] {
            assert!(serde_json::from_str::<Wrapped>(bad).is_err(), "{bad}");
        }
    }
}
