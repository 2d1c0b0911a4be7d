//! The typed identifiers the whole pipeline shares: which robot ([`Robot`]) and which side of the
//! target's equator the camera is over ([`Hemisphere`]). They replace the numbers and signs that
//! used to travel as `usize` (1/2 in some modules, 0/1 in others) and `f64` (±1): a swapped
//! argument no longer compiles. No math here; the signs and indices the math needs come from
//! [`Robot::index`], [`Robot::number`] and [`Hemisphere::sign`].

use serde::{Deserialize, Serialize};

/// One of the two arms. Robot 1 carries the navigation camera and stands on the rail; robot 2
/// carries the asteroid mockup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Robot {
    /// Robot 1: the camera, on the linear rail.
    Camera,
    /// Robot 2: the mockup.
    Mockup,
}

impl Robot {
    /// Both robots in their order (robot 1, robot 2).
    pub const BOTH: [Robot; 2] = [Robot::Camera, Robot::Mockup];

    /// 0 for robot 1, 1 for robot 2: the position in per-robot arrays.
    pub const fn index(self) -> usize {
        match self {
            Robot::Camera => 0,
            Robot::Mockup => 1,
        }
    }

    /// 1 or 2: the number the lab, the files and the row names use.
    pub const fn number(self) -> u8 {
        self.index() as u8 + 1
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

    /// The robot numbered `n` (1 or 2); `None` otherwise.
    pub const fn from_number(n: u8) -> Option<Robot> {
        match n {
            1 => Some(Robot::Camera),
            2 => Some(Robot::Mockup),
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

impl std::fmt::Display for Robot {
    /// `robot1` / `robot2`, as in the constraint row names.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "robot{}", self.number())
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
            assert_eq!(Robot::from_number(r.number()), Some(r));
            assert_eq!(r.other().other(), r);
            assert_ne!(r.other(), r);
        }
        assert_eq!(Robot::Camera.to_string(), "robot1");
        assert_eq!(Robot::from_index(2), None);
        assert_eq!(Robot::from_number(0), None);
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
