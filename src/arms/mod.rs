//! The built-in arms, as data: each preset is a URDF joint chain ([`ArmSpec`]: joint origins in
//! the parent link [m], axes in the child link, limits [rad] and speeds [rad/s], `tool0` on link
//! 6) transcribed from a published ROS-Industrial robot description, with that description named
//! (repository, commit, package, top-level xacro) so that `scripts/check_arm_presets.py` can
//! expand it and hold the preset to it in pinocchio.
//!
//! Every preset has the structure the closed-form IK takes ([`ArmSpec::check_puma_structure`]:
//! joint 1 about z, joints 2–3 about y, an X–Y–X spherical wrist, no lateral offset); the
//! kinematics of [`crate::kinematics`] run on any of them. Values are the published ones, digit
//! for digit (the expanded xacro's numbers, which for `radians(d)` are the shortest round-trip
//! decimal of the f64), and `effort` is the description's (0 where it gives none).
//!
//! A facility names its robots' arm by key (`[robot1] arm`, both robots alike); the preset
//! carries the link capsule radii the 161 rows use ([`Preset::links`], enclosing the
//! description's collision meshes, `scripts/capsule_radii.py`). The WGSL kernel and the CPU
//! lanes take every preset. A facility file may also describe its arm in OPW terms
//! (`[arms.<key>]`, [`opw`]), which becomes a preset of its own for the process.

// The published digits are kept as published (e.g. `radians(360)` = 6.283185307179586).
#![allow(clippy::approx_constant)]

use crate::kinematics::{Arm, ArmSpec, JointSpec, NotPuma, GP12};

pub mod opw;
pub use opw::OpwArm;
use std::f64::consts::PI;

/// Where a preset's values come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Description {
    /// GitHub repository (`owner/name`).
    pub repository: &'static str,
    /// The commit the values were read at.
    pub commit: &'static str,
    /// ROS package and the top-level xacro in its `urdf/` folder.
    pub package: &'static str,
    pub xacro: &'static str,
}

impl Description {
    /// `owner/name@commit12 package/urdf/xacro`; an arm described in a facility file
    /// ([`opw::intern`]) has no commit, and its label is its `source`.
    pub fn label(&self) -> String {
        if self.commit.is_empty() {
            return self.repository.to_string();
        }
        format!(
            "{}@{} {}/urdf/{}",
            self.repository,
            &self.commit[..12],
            self.package,
            self.xacro
        )
    }
}

/// One built-in arm.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Preset {
    /// The name a facility or `--arm` uses.
    pub key: &'static str,
    pub vendor: &'static str,
    /// The joint chain (serialised flat: `name`, `joints`, `tool_origin`, `tool_rpy`).
    #[serde(flatten)]
    pub spec: ArmSpec,
    pub description: Description,
    /// What the published description rounds that the preset keeps exact (empty: nothing).
    pub deviation: &'static str,
    /// The radii of the collision capsules the constraint rows use (a facility's `[links]`
    /// default for a cell of this arm).
    pub links: LinkRadii,
    /// Where [`Preset::links`] come from.
    pub links_source: &'static str,
}

/// Collision capsule radii of an arm's links [m]: base column (floor to the shoulder height less
/// the turret radius), turret (joint 1's origin to joint 2's), upper arm (joint 2 to joint 3),
/// forearm (joint 3 to the wrist centre), wrist (wrist centre to the flange); see
/// [`crate::constraints`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinkRadii {
    pub base: f64,
    pub turret: f64,
    pub upper_arm: f64,
    pub forearm: f64,
    pub wrist: f64,
}

/// The GP12's radii: estimates from the GP12 outline (base about 0.36 m wide, upper arm about
/// 0.2 m, wrist about 0.13 m), rounded up; the thesis' cell, kept as it always was.
pub const GP12_LINKS: LinkRadii = LinkRadii {
    base: 0.18,
    turret: 0.17,
    upper_arm: 0.11,
    forearm: 0.09,
    wrist: 0.07,
};

impl LinkRadii {
    /// The radii with their TOML keys, base to wrist.
    pub fn fields(&self) -> [(&'static str, f64); 5] {
        [
            ("base", self.base),
            ("turret", self.turret),
            ("upper_arm", self.upper_arm),
            ("forearm", self.forearm),
            ("wrist", self.wrist),
        ]
    }
}

impl Default for LinkRadii {
    /// The GP12's ([`GP12_LINKS`]).
    fn default() -> Self {
        GP12_LINKS
    }
}

/// How the other presets' radii were obtained (`scripts/capsule_radii.py`).
const MESH_RADII: &str = "the largest distance of the description's collision-mesh vertices from each capsule's segment, rounded up to 0.01 m (scripts/capsule_radii.py, results/arms/capsule_radii.md)";

impl Preset {
    /// The arm's kinematic model.
    pub fn arm(&self) -> Result<Arm, NotPuma> {
        Arm::new(self.spec)
    }
}

/// Errors of the preset table.
#[derive(Debug, thiserror::Error)]
pub enum ArmsError {
    #[error("unknown arm {name:?}: the built-in arms are {known}")]
    Unknown { name: String, known: String },
}

const fn joint(name: &'static str, origin: [f64; 3], axis: [f64; 3], lim: [f64; 3]) -> JointSpec {
    JointSpec {
        name,
        origin,
        axis,
        lower: lim[0],
        upper: lim[1],
        max_speed: lim[2],
        effort: 0.0,
    }
}

/// KUKA KR 6 R900 sixx (KR AGILUS), `kuka_kr6_support`.
pub const KUKA_KR6_R900_SIXX: ArmSpec = ArmSpec {
    name: "KUKA KR 6 R900 sixx",
    joints: [
        // +-170 deg, 360 deg/s
        joint(
            "joint_a1",
            [0.0, 0.0, 0.400],
            [0.0, 0.0, -1.0],
            [-2.9670597283903604, 2.9670597283903604, 6.283185307179586],
        ),
        // -190..45 deg, 300 deg/s
        joint(
            "joint_a2",
            [0.025, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-3.3161255787892263, 0.7853981633974483, 5.235987755982989],
        ),
        // -120..156 deg, 360 deg/s
        joint(
            "joint_a3",
            [0.455, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-2.0943951023931953, 2.722713633111154, 6.283185307179586],
        ),
        // +-185 deg, 381 deg/s
        joint(
            "joint_a4",
            [0.0, 0.0, 0.035],
            [-1.0, 0.0, 0.0],
            [-3.2288591161895095, 3.2288591161895095, 6.649704450098396],
        ),
        // +-120 deg, 388 deg/s
        joint(
            "joint_a5",
            [0.420, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-2.0943951023931953, 2.0943951023931953, 6.771877497737998],
        ),
        // +-350 deg, 615 deg/s
        joint(
            "joint_a6",
            [0.080, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-6.1086523819801535, 6.1086523819801535, 10.733774899765127],
        ),
    ],
    tool_origin: [0.0, 0.0, 0.0],
    tool_rpy: [0.0, 1.5707963267948966, 0.0],
};

/// KUKA KR 16-2, `kuka_kr16_support`.
pub const KUKA_KR16_2: ArmSpec = ArmSpec {
    name: "KUKA KR 16-2",
    joints: [
        // +-185 deg, 156 deg/s
        joint(
            "joint_a1",
            [0.0, 0.0, 0.675],
            [0.0, 0.0, -1.0],
            [-3.2288591161895095, 3.2288591161895095, 2.722713633111154],
        ),
        // -155..35 deg, 156 deg/s
        joint(
            "joint_a2",
            [0.26, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-2.705260340591211, 0.6108652381980153, 2.722713633111154],
        ),
        // -130..154 deg, 156 deg/s
        joint(
            "joint_a3",
            [0.68, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-2.2689280275926285, 2.6878070480712677, 2.722713633111154],
        ),
        // +-350 deg, 330 deg/s
        joint(
            "joint_a4",
            [0.67, 0.0, -0.035],
            [-1.0, 0.0, 0.0],
            [-6.1086523819801535, 6.1086523819801535, 5.759586531581287],
        ),
        // +-130 deg, 330 deg/s
        joint(
            "joint_a5",
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-2.2689280275926285, 2.2689280275926285, 5.759586531581287],
        ),
        // +-350 deg, 615 deg/s
        joint(
            "joint_a6",
            [0.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-6.1086523819801535, 6.1086523819801535, 10.733774899765127],
        ),
    ],
    // `flange` 0.158 m along link 6 x, `tool0` turned 90 deg about y on it.
    tool_origin: [0.158, 0.0, 0.0],
    tool_rpy: [0.0, 1.5707963267948966, 0.0],
};

/// ABB IRB 2400, `abb_irb2400_support`.
pub const ABB_IRB2400: ArmSpec = ArmSpec {
    name: "ABB IRB 2400",
    joints: [
        joint("joint_1", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [-3.1416, 3.1416, 2.618]),
        joint("joint_2", [0.1, 0.0, 0.615], [0.0, 1.0, 0.0], [-1.7453, 1.9199, 2.618]),
        joint("joint_3", [0.0, 0.0, 0.705], [0.0, 1.0, 0.0], [-1.0472, 1.1345, 2.618]),
        joint("joint_4", [0.258, 0.0, 0.135], [1.0, 0.0, 0.0], [-3.49, 3.49, 6.2832]),
        joint("joint_5", [0.497, 0.0, 0.0], [0.0, 1.0, 0.0], [-2.0944, 2.0944, 6.2832]),
        joint("joint_6", [0.085, 0.0, 0.0], [1.0, 0.0, 0.0], [-6.9813, 6.9813, 7.854]),
    ],
    tool_origin: [0.0, 0.0, 0.0],
    // As published (pi/2 to 11 digits).
    tool_rpy: [0.0, 1.57079632679, 0.0],
};

/// FANUC LR Mate 200iD, `fanuc_lrmate200id_support`.
pub const FANUC_LRMATE200ID: ArmSpec = ArmSpec {
    name: "FANUC LR Mate 200iD",
    joints: [
        // +-170 deg, 450 deg/s
        joint(
            "joint_1",
            [0.0, 0.0, 0.330],
            [0.0, 0.0, 1.0],
            [-2.9670597283903604, 2.9670597283903604, 7.853981633974483],
        ),
        // -100..145 deg, 380 deg/s
        joint(
            "joint_2",
            [0.050, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.7453292519943295, 2.530727415391778, 6.632251157578453],
        ),
        // -70..205 deg, 520 deg/s
        joint(
            "joint_3",
            [0.0, 0.0, 0.330],
            [0.0, -1.0, 0.0],
            [-1.2217304763960306, 3.5779249665883754, 9.075712110370514],
        ),
        // +-190 deg, 550 deg/s
        joint(
            "joint_4",
            [0.0, 0.0, 0.035],
            [-1.0, 0.0, 0.0],
            [-3.3161255787892263, 3.3161255787892263, 9.599310885968812],
        ),
        // +-125 deg, 545 deg/s
        joint(
            "joint_5",
            [0.335, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [-2.181661564992912, 2.181661564992912, 9.512044423369096],
        ),
        // +-360 deg, 1000 deg/s
        joint(
            "joint_6",
            [0.080, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-6.283185307179586, 6.283185307179586, 17.453292519943297],
        ),
    ],
    tool_origin: [0.0, 0.0, 0.0],
    tool_rpy: [PI, -PI / 2.0, 0.0],
};

/// Every built-in arm, the GP12 first.
pub const PRESETS: [Preset; 5] = [
    Preset {
        key: "gp12",
        vendor: "Yaskawa",
        spec: GP12,
        description: Description {
            repository: "ros-industrial/motoman",
            commit: "433be15f6a27cb9a5715cc3887b1cd15ff33a8cb",
            package: "motoman_gp12_support",
            xacro: "gp12.xacro",
        },
        deviation: "tool0's rpy is exactly (pi, -pi/2, 0); the description rounds it to (3.1415926, -1.570796, 0)",
        links: GP12_LINKS,
        links_source: "assumed from the GP12 outline (docs/method.md §4); kept as the thesis cell has always had them",
    },
    Preset {
        key: "kuka_kr6_r900_sixx",
        vendor: "KUKA",
        spec: KUKA_KR6_R900_SIXX,
        description: Description {
            repository: "ros-industrial/kuka_experimental",
            commit: "e78bbd15edb2b39c9053ff3b963ef2947e10a531",
            package: "kuka_kr6_support",
            xacro: "kr6r900sixx.xacro",
        },
        deviation: "",
        links: LinkRadii {
            base: 0.23,
            turret: 0.22,
            upper_arm: 0.14,
            forearm: 0.11,
            wrist: 0.06,
        },
        links_source: MESH_RADII,
    },
    Preset {
        key: "kuka_kr16_2",
        vendor: "KUKA",
        spec: KUKA_KR16_2,
        description: Description {
            repository: "ros-industrial/kuka_experimental",
            commit: "e78bbd15edb2b39c9053ff3b963ef2947e10a531",
            package: "kuka_kr16_support",
            xacro: "kr16_2.xacro",
        },
        deviation: "",
        links: LinkRadii {
            base: 0.45,
            turret: 0.4,
            upper_arm: 0.29,
            forearm: 0.37,
            wrist: 0.12,
        },
        links_source: MESH_RADII,
    },
    Preset {
        key: "abb_irb2400",
        vendor: "ABB",
        spec: ABB_IRB2400,
        description: Description {
            repository: "ros-industrial/abb",
            commit: "77db19bdb098f50d9569d1cab03ee657627e934e",
            package: "abb_irb2400_support",
            xacro: "irb2400.xacro",
        },
        deviation: "",
        links: LinkRadii {
            base: 0.49,
            turret: 0.47,
            upper_arm: 0.23,
            forearm: 0.32,
            wrist: 0.07,
        },
        links_source: MESH_RADII,
    },
    Preset {
        key: "fanuc_lrmate200id",
        vendor: "FANUC",
        spec: FANUC_LRMATE200ID,
        description: Description {
            repository: "ros-industrial/fanuc",
            commit: "8fee5e30e535378758ace26dfdffb8ab0403e23c",
            package: "fanuc_lrmate200id_support",
            xacro: "lrmate200id.xacro",
        },
        deviation: "",
        links: LinkRadii {
            base: 0.13,
            turret: 0.19,
            upper_arm: 0.13,
            forearm: 0.11,
            wrist: 0.06,
        },
        links_source: MESH_RADII,
    },
];

/// The ROS 2 driver a lab would run a vendor's arms through (the JointTrajectory goals of
/// `robot`); INFORM jobs are written for Yaskawa arms only.
pub fn ros2_driver(vendor: &str) -> &'static str {
    match vendor {
        "Yaskawa" => "MotoROS2, Yaskawa-Global/motoros2",
        "KUKA" => "kuka_drivers, the KSS driver over RSI, kroshu/kuka_drivers",
        "ABB" => "abb_ros2 (Externally Guided Motion), PickNikRobotics/abb_ros2",
        "FANUC" => "fanuc_driver, FANUC's ros2_control driver (controller software options required)",
        _ => "the vendor's ROS 2 driver",
    }
}

/// The preset named `name`.
pub fn preset(name: &str) -> Result<&'static Preset, ArmsError> {
    PRESETS
        .iter()
        .find(|p| p.key == name)
        .ok_or_else(|| ArmsError::Unknown {
            name: name.to_string(),
            known: PRESETS.iter().map(|p| p.key).collect::<Vec<_>>().join(", "),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::Pose;
    use proptest::prelude::*;

    #[test]
    fn every_preset_has_the_ik_structure_and_the_gp12_is_the_kinematics_gp12() {
        for p in &PRESETS {
            let arm = p.arm().unwrap_or_else(|e| panic!("{}: {e}", p.key));
            assert!(
                arm.spec.joints.iter().all(|j| j.lower < j.upper && j.max_speed > 0.0),
                "{}",
                p.key
            );
        }
        assert_eq!(preset("gp12").unwrap().spec, GP12);
        let e = preset("ur5").unwrap_err().to_string();
        assert!(e.contains("ur5") && e.contains("kuka_kr16_2"), "{e}");
    }

    #[test]
    fn the_gp12_geometry_is_the_one_it_always_was() {
        // The generalised structure (upper-arm and wrist offsets) adds exact zeros on the GP12.
        let g = Arm::gp12().geo;
        assert_eq!((g.d1, g.a1, g.a2, g.a2x, g.a2z), (0.450, 0.155, 0.614, 0.0, 0.614));
        assert_eq!((g.fx, g.fz, g.d6), (0.640, 0.200, 0.100));
        assert_eq!(Arm::gp12().forearm_angle(), 0.200f64.atan2(0.640));
        // The KUKA KR 6: upper arm along link 2 x, wrist offsets along joint 4's axis.
        let k = preset("kuka_kr6_r900_sixx").unwrap().arm().unwrap().geo;
        assert_eq!(
            (k.d1, k.a1, k.a2x, k.a2z, k.fx, k.fz, k.d6),
            (0.4, 0.025, 0.455, 0.0, 0.420, 0.035, 0.080)
        );
        // The ABB IRB 2400: joint 2's origin 0.615 m up adds to joint 1's.
        let a = preset("abb_irb2400").unwrap().arm().unwrap().geo;
        assert_eq!((a.d1, a.fx, a.d6), (0.615, 0.258 + 0.497, 0.085));
    }

    fn within(arm: &Arm, u: [f64; 6]) -> [f64; 6] {
        std::array::from_fn(|i| {
            let j = &arm.spec.joints[i];
            // Inside the limits, and off them by a little so that the source branch is kept.
            let (lo, hi) = (j.lower.max(-2.0 * PI) + 1e-6, j.upper.min(2.0 * PI) - 1e-6);
            lo + (hi - lo) * u[i]
        })
    }

    fn close(a: &Pose, b: &Pose) -> (f64, f64) {
        let dp = (a.p - b.p).norm();
        let dr = crate::rotation::angle_between(&a.r, &b.r);
        (dp, dr)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        /// FK(IK(FK(q))) = FK(q) on every branch, and q itself among the branches, for every preset.
        #[test]
        fn every_branch_round_trips_on_every_preset(u in prop::array::uniform6(0.0f64..1.0), k in 0usize..PRESETS.len()) {
            let arm = PRESETS[k].arm().unwrap();
            let q = within(&arm, u);
            // Keep away from the wrist singularity, where only q4 + q6 is determined.
            prop_assume!(q[4].sin().abs() > 1e-3);
            let pose = arm.fk(&q);
            let sols = arm.ik_all(&pose);
            prop_assert!(!sols.is_empty(), "{}: no branch for {q:?}", PRESETS[k].key);
            let mut found = false;
            for s in &sols {
                let (dp, dr) = close(&arm.fk(&s.joints), &pose);
                prop_assert!(dp < 1e-12 && dr < 1e-12, "{} {}: {dp:e} m {dr:e} rad", PRESETS[k].key, s.branch());
                found |= s.joints.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9);
            }
            prop_assert!(found, "{}: {q:?} not among {} branches", PRESETS[k].key, sols.len());
        }
    }
}
