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

    /// The hemisphere of a sign as files write it (+1 North, -1 South); `None` for any other
    /// value (0, NaN).
    pub fn of_sign(s: f64) -> Option<Self> {
        if s == 1.0 {
            Some(Hemisphere::North)
        } else if s == -1.0 {
            Some(Hemisphere::South)
        } else {
            None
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
        assert_eq!(Hemisphere::of_sign(1.0), Some(Hemisphere::North));
        assert_eq!(Hemisphere::of_sign(-1.0), Some(Hemisphere::South));
        assert_eq!(Hemisphere::of_sign(0.0), None);
        assert_eq!(Hemisphere::of_sign(f64::NAN), None);
        assert_eq!(Hemisphere::of_z(0.0), Hemisphere::North);
        assert_eq!(Hemisphere::of_z(-1e-300).sign(), -1.0);
    }
}
