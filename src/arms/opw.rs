//! An arm described by its OPW parameters (ortho-parallel basis and spherical wrist: Brandstötter,
//! Angerer and Hofbaur's seven lengths `a1, a2, b, c1, c2, c3, c4` [m], the parameters of the
//! `opw_kinematics` solvers), with joint-zero offsets [rad] and sign corrections, as a facility
//! file writes it (`[arms.<key>]`, docs/formats.md).
//!
//! The OPW model's zero is the arm straight up (`z` of the base): joint 1 about `z`, joint 2 at
//! `(a1, b, c1)` about `y`, joint 3 `c2` above it about `y`, the wrist centre at `(a2, 0, c3)`
//! from joint 3, joints 4-6 about `z`, `y`, `z`, the flange `c4` along the last `z`. The OPW
//! angle of a controller angle `q` is `s q - offset` (`s` the sign correction), as
//! `opw_kinematics` defines them. [`OpwArm::chain`] rewrites that chain as the URDF-style chain
//! of [`crate::kinematics`] (joint origins in parent links with no rotation, axes in child links,
//! zero at the controller's zero): with `C_i = Rot(e_i, -offset_i)` and `G_i = C_1 ... C_i`,
//! joint `i`'s axis is `s_i G_i e_i`; joint 1's origin is `(0, 0, c1)` and joint `i`'s (i > 1)
//! is `G_{i-1} p_{i-1}`, with `p_1 = (a1, b, 0)`, `p_2 = (0, 0, c2)`, `p_3 = (a2, 0, c3)` and
//! `p_4 = p_5 = 0`; `tool0` is `G_6 Trans(0, 0, c4) Rot(tool_rpy)`. Entries of `G_i` within
//! 1e-14 of -1, 0 or 1 are snapped, so quarter-turn offsets give exact axes. The closed-form IK
//! then takes the arm when its structure is PUMA-like
//! ([`crate::kinematics::ArmSpec::check_puma_structure`]): `b = 0`, the offsets of joints 1, 4
//! and 5 multiples of pi, those of joints 2 and 3 summing to a quarter turn (the forearm and the
//! wrist's X-Y-X pattern along `x` at the controller's zero); joint 6's offset is free.

use super::{Description, LinkRadii, Preset};
use crate::kinematics::{Arm, ArmSpec, JointSpec, NotPuma};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::sync::Mutex;

/// An arm in OPW terms (`[arms.<key>]` of a facility file). Lengths in metres, angles in
/// radians, speeds in rad/s.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpwArm {
    /// The arm's name, as the URDF and reports print it.
    pub name: String,
    /// The maker: `Yaskawa` gets INFORM jobs; any other gets none, and the export names the ROS 2
    /// driver ([`super::ros2_driver`]).
    pub vendor: String,
    /// Where the numbers come from (a data sheet, a description), printed with the arm.
    pub source: String,
    pub a1: f64,
    pub a2: f64,
    /// Lateral offset; the closed-form IK takes only `b = 0`.
    pub b: f64,
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    /// Controller zero in OPW angles: `q_opw = sign * q - offset` [rad].
    #[serde(default)]
    pub offsets: [f64; 6],
    /// Each +1 or -1 (default all +1).
    #[serde(default = "plus_ones")]
    pub sign_corrections: [i32; 6],
    /// Joint limits [rad] and maximum speeds [rad/s] of axes 1-6.
    pub lower: [f64; 6],
    pub upper: [f64; 6],
    pub max_speed: [f64; 6],
    /// Joint names (default `joint_1` ... `joint_6`); the exports prefix them `r1_`, `r2_`.
    #[serde(default = "default_names")]
    pub joint_names: [String; 6],
    /// `tool0` in OPW's flange frame (roll, pitch, yaw [rad]; default the flange frame itself).
    #[serde(default)]
    pub tool_rpy: [f64; 3],
    /// The radii of the five collision capsules (base, turret, upper arm, forearm, wrist [m]),
    /// which the rows use; required, since no default fits an arm the program does not know.
    pub links: LinkRadii,
}

fn plus_ones() -> [i32; 6] {
    [1; 6]
}

fn default_names() -> [String; 6] {
    std::array::from_fn(|i| format!("joint_{}", i + 1))
}

/// Why an OPW description is refused; `field` is the key inside `[arms.<key>]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct OpwError {
    pub field: &'static str,
    pub message: String,
}

fn bad(field: &'static str, message: impl Into<String>) -> OpwError {
    OpwError {
        field,
        message: message.into(),
    }
}

/// OPW's joint axes in their own links: z, y, y, z, y, z.
const E: [[f64; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// Entries within 1e-14 of -1, 0 or 1 set to them.
fn snap(m: Matrix3<f64>) -> Matrix3<f64> {
    m.map(|v| {
        let r = v.round();
        if r.abs() <= 1.0 && (v - r).abs() < 1e-14 {
            r
        } else {
            v
        }
    })
}

fn arr(v: Vector3<f64>) -> [f64; 3] {
    // `+ 0.0` turns a -0.0 into 0.0, so that written chains read as published ones do.
    [v.x + 0.0, v.y + 0.0, v.z + 0.0]
}

impl OpwArm {
    /// Values in range: finite (the facility loader checks), each sign +-1, `lower < upper`,
    /// positive speeds, `c2`, `c3` positive, distinct non-empty joint names.
    pub fn check(&self) -> Result<(), OpwError> {
        if self.name.trim().is_empty() {
            return Err(bad("name", "give the arm a name"));
        }
        if self.sign_corrections.iter().any(|s| s.abs() != 1) {
            return Err(bad(
                "sign_corrections",
                format!("each must be 1 or -1, got {:?}", self.sign_corrections),
            ));
        }
        for (f, v) in [("c2", self.c2), ("c3", self.c3)] {
            if v <= 0.0 {
                return Err(bad(
                    f,
                    format!("{v} m: the upper arm and the forearm need a positive length"),
                ));
            }
        }
        for (f, v) in [
            ("a1", self.a1),
            ("a2", self.a2),
            ("b", self.b),
            ("c1", self.c1),
            ("c2", self.c2),
            ("c3", self.c3),
            ("c4", self.c4),
        ] {
            if v.abs() > 10.0 {
                return Err(bad(f, format!("{v} m is outside [-10, 10] m")));
            }
        }
        for i in 0..6 {
            if self.lower[i] >= self.upper[i] {
                return Err(bad(
                    "lower",
                    format!(
                        "axis {}: lower {} must be below upper {} rad",
                        i + 1,
                        self.lower[i],
                        self.upper[i]
                    ),
                ));
            }
            if self.max_speed[i] <= 0.0 {
                return Err(bad(
                    "max_speed",
                    format!("axis {}: {} rad/s must be positive", i + 1, self.max_speed[i]),
                ));
            }
        }
        let names = &self.joint_names;
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(bad("joint_names", format!("{n:?}: letters, digits and _ only")));
            }
            if names[..i].contains(n) {
                return Err(bad("joint_names", format!("{n:?} is named twice")));
            }
        }
        Ok(())
    }

    /// The URDF-style chain (module doc), with the names given ('static: the caller interns
    /// them, [`intern`]).
    pub fn chain(&self, name: &'static str, joint_names: [&'static str; 6]) -> ArmSpec {
        // Translations after each OPW joint: to joint 2, to joint 3, to the wrist centre, none.
        let p = [
            Vector3::new(self.a1, self.b, 0.0),
            Vector3::new(0.0, 0.0, self.c2),
            Vector3::new(self.a2, 0.0, self.c3),
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
        ];
        let mut g = Matrix3::identity();
        let mut joints = [JointSpec {
            name: "",
            origin: [0.0; 3],
            axis: [0.0; 3],
            lower: 0.0,
            upper: 0.0,
            max_speed: 0.0,
            effort: 0.0,
        }; 6];
        let mut origin = Vector3::new(0.0, 0.0, self.c1);
        for i in 0..6 {
            let e = Vector3::from(E[i]);
            let c = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(e), -self.offsets[i]);
            g = snap(g * c.matrix());
            joints[i] = JointSpec {
                name: joint_names[i],
                origin: arr(origin),
                axis: arr(g * e * f64::from(self.sign_corrections[i])),
                lower: self.lower[i],
                upper: self.upper[i],
                max_speed: self.max_speed[i],
                effort: 0.0,
            };
            origin = g * p[i];
        }
        let tool = g * crate::rotation::rpy(self.tool_rpy[0], self.tool_rpy[1], self.tool_rpy[2]);
        let (r, pitch, y) = Rotation3::from_matrix_unchecked(snap(tool)).euler_angles();
        ArmSpec {
            name,
            joints,
            tool_origin: arr(g * Vector3::new(0.0, 0.0, self.c4)),
            tool_rpy: [r + 0.0, pitch + 0.0, y + 0.0],
        }
    }

    /// The closed-form IK's model of the arm, or why it cannot take it.
    pub fn arm(&self) -> Result<Arm, OpwError> {
        self.check()?;
        if self.b != 0.0 {
            return Err(bad(
                "b",
                format!("{} m: the closed-form IK takes no lateral offset (b = 0)", self.b),
            ));
        }
        let names = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"];
        Arm::new(self.chain("", names)).map_err(|NotPuma(why)| {
            bad(
                "offsets",
                format!(
                    "with these offsets the chain at the controller's zero is not one the closed-form IK takes: {why}"
                ),
            )
        })
    }
}

/// Arms built from descriptions, kept for the process: a facility's `[arms.<key>]` becomes a
/// [`Preset`] like a built-in one. The same key and description give the same entry, so a
/// facility loaded many times costs one.
static INTERNED: Mutex<Vec<(String, OpwArm, &'static Preset)>> = Mutex::new(Vec::new());

fn leak(s: &str) -> &'static str {
    Box::leak(s.to_string().into_boxed_str())
}

/// The preset of the description `arm` under `key` (checked: [`OpwArm::arm`]).
pub fn intern(key: &str, arm: &OpwArm) -> Result<&'static Preset, OpwError> {
    let mut table = INTERNED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, _, p)) = table.iter().find(|(k, a, _)| k == key && a == arm) {
        return Ok(p);
    }
    // Checked once, when first seen (an entry in the table passed).
    arm.arm()?;
    let names = std::array::from_fn(|i| leak(&arm.joint_names[i]));
    let preset: &'static Preset = Box::leak(Box::new(Preset {
        key: leak(key),
        vendor: leak(&arm.vendor),
        spec: arm.chain(leak(&arm.name), names),
        description: Description {
            repository: leak(&arm.source),
            commit: "",
            package: "",
            xacro: "",
        },
        deviation: "",
        links: arm.links,
        links_source: "the facility file's [arms] table",
    }));
    table.push((key.to_string(), arm.clone(), preset));
    Ok(preset)
}

#[cfg(test)]
mod tests {
    use super::tests_support::opw_fk;
    use super::*;
    use crate::arms::preset;
    use std::f64::consts::FRAC_PI_2;

    /// Each preset in OPW terms. The ABB IRB 2400's seven lengths and offsets are the published
    /// `opw_kinematics` example (`makeIrb2400_10`); the others are read off each description's
    /// chain, the KUKA signs and offsets as `opw_kinematics`' KR 6 R700 sixx example has them.
    fn opw(key: &str) -> OpwArm {
        let p = preset(key).unwrap();
        let (a1, a2, c1, c2, c3, c4, off, sign, rpy) = match key {
            "gp12" => (
                0.155,
                -0.2,
                0.45,
                0.614,
                0.64,
                0.1,
                [0.0, 0.0, -FRAC_PI_2],
                [1, 1, -1, -1, -1, -1],
                [0.0, 0.0, std::f64::consts::PI],
            ),
            "kuka_kr6_r900_sixx" => (
                0.025,
                -0.035,
                0.4,
                0.455,
                0.42,
                0.08,
                [0.0, -FRAC_PI_2, 0.0],
                [-1, 1, 1, -1, 1, -1],
                [0.0; 3],
            ),
            "kuka_kr16_2" => (
                0.26,
                0.035,
                0.675,
                0.68,
                0.67,
                0.158,
                [0.0, -FRAC_PI_2, 0.0],
                [-1, 1, 1, -1, 1, -1],
                [0.0; 3],
            ),
            "abb_irb2400" => (
                0.1,
                -0.135,
                0.615,
                0.705,
                0.755,
                0.085,
                [0.0, 0.0, -FRAC_PI_2],
                [1; 6],
                [0.0; 3],
            ),
            "fanuc_lrmate200id" => (
                0.05,
                -0.035,
                0.33,
                0.33,
                0.335,
                0.08,
                [0.0, 0.0, -FRAC_PI_2],
                [1, 1, -1, -1, -1, -1],
                [0.0, 0.0, std::f64::consts::PI],
            ),
            _ => unreachable!(),
        };
        OpwArm {
            name: format!("{} (OPW)", p.spec.name),
            vendor: p.vendor.into(),
            source: "test".into(),
            a1,
            a2,
            b: 0.0,
            c1,
            c2,
            c3,
            c4,
            offsets: [off[0], off[1], off[2], 0.0, 0.0, 0.0],
            sign_corrections: sign,
            lower: p.spec.joints.map(|j| j.lower),
            upper: p.spec.joints.map(|j| j.upper),
            max_speed: p.spec.joints.map(|j| j.max_speed),
            joint_names: p.spec.joints.map(|j| j.name.to_string()),
            tool_rpy: rpy,
            links: p.links,
        }
    }

    #[test]
    fn every_preset_written_in_opw_terms_is_the_preset() {
        let mut rng = crate::rng::XorShift64::new(41);
        for key in [
            "gp12",
            "kuka_kr6_r900_sixx",
            "kuka_kr16_2",
            "abb_irb2400",
            "fanuc_lrmate200id",
        ] {
            let o = opw(key);
            let p = preset(key).unwrap();
            let (a, b) = (o.arm().unwrap_or_else(|e| panic!("{key}: {e}")), p.arm().unwrap());
            // The chain: the same axes, and origins that give the same link lengths.
            for i in 0..6 {
                assert_eq!(a.spec.joints[i].axis, b.spec.joints[i].axis, "{key} axis {}", i + 1);
            }
            let (ga, gb) = (a.geo, b.geo);
            for (x, y, what) in [
                (ga.d1, gb.d1, "d1"),
                (ga.a1, gb.a1, "a1"),
                (ga.a2x, gb.a2x, "a2x"),
                (ga.a2z, gb.a2z, "a2z"),
                (ga.fx, gb.fx, "fx"),
                (ga.fz, gb.fz, "fz"),
                (ga.d6, gb.d6, "d6"),
            ] {
                assert!((x - y).abs() < 1e-15, "{key} {what}: {x} vs {y}");
            }
            let (mut dp, mut dr, mut dref) = (0.0f64, 0.0f64, 0.0f64);
            for _ in 0..2000 {
                let q: [f64; 6] = std::array::from_fn(|i| {
                    let j = &b.spec.joints[i];
                    j.lower + (j.upper - j.lower) * rng.next_f64()
                });
                let (fa, fb) = (a.fk(&q), b.fk(&q));
                dp = dp.max((fa.p - fb.p).norm());
                dr = dr.max(crate::rotation::angle_between(&fa.r, &fb.r));
                let (p, r) = opw_fk(&o, &q);
                dref = dref
                    .max((fa.p - p).norm())
                    .max(crate::rotation::angle_between(&fa.r, &r));
            }
            // The ABB description rounds tool0's pitch to 1.57079632679 (5e-12 rad off pi/2).
            let tol = if key == "abb_irb2400" { 1e-11 } else { 1e-12 };
            assert!(
                dp < 1e-12 && dr < tol && dref < 1e-12,
                "{key}: {dp:e} m, {dr:e} rad, {dref:e} against OPW's own FK"
            );
        }
    }

    #[test]
    fn descriptions_the_ik_cannot_take_are_refused_with_their_field() {
        let mut o = opw("kuka_kr16_2");
        o.b = 0.02;
        assert_eq!(o.arm().unwrap_err().field, "b");
        let mut o = opw("kuka_kr16_2");
        o.offsets[2] = 0.3;
        let e = o.arm().unwrap_err();
        assert!(e.field == "offsets" && e.message.contains("wrist"), "{e:?}");
        let mut o = opw("gp12");
        o.sign_corrections[4] = 0;
        assert_eq!(o.arm().unwrap_err().field, "sign_corrections");
        let mut o = opw("gp12");
        o.lower[1] = 3.0;
        assert!(o.arm().unwrap_err().message.contains("axis 2"));
        let mut o = opw("gp12");
        o.joint_names[5] = o.joint_names[0].clone();
        assert_eq!(o.arm().unwrap_err().field, "joint_names");
    }

    #[test]
    fn the_same_description_is_interned_once() {
        let o = opw("abb_irb2400");
        let (a, b) = (intern("lab", &o).unwrap(), intern("lab", &o).unwrap());
        assert!(std::ptr::eq(a, b));
        assert_eq!(a.spec.joints[3].name, "joint_4");
        assert_eq!(a.description.label(), "test");
        let mut o2 = o.clone();
        o2.c4 = 0.2;
        assert!(!std::ptr::eq(a, intern("lab", &o2).unwrap()));
    }
}

#[cfg(test)]
mod properties {
    use super::tests_support::{opw_fk, random_arm};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        /// Any description the IK takes: the chain's FK is OPW's own, and every IK branch
        /// round-trips, with the joints it came from among them.
        #[test]
        fn any_described_arm_is_its_opw_model(
            geo in prop::array::uniform6(0.0f64..1.0),
            pick in prop::array::uniform6(0usize..4),
            u in prop::array::uniform6(0.0f64..1.0),
            tool in prop::array::uniform3(-3.0f64..3.0),
        ) {
            let o = random_arm(geo, pick, tool);
            let arm = o.arm().map_err(|e| TestCaseError::fail(format!("{e:?} for {o:?}")))?;
            let q: [f64; 6] = std::array::from_fn(|i| -3.0 + 6.0 * u[i]);
            let f = arm.fk(&q);
            let (p, r) = opw_fk(&o, &q);
            prop_assert!((f.p - p).norm() < 1e-12 && crate::rotation::angle_between(&f.r, &r) < 1e-12);
            // Away from the wrist singularity (only q4 + q6 determined) and from the shoulder's
            // (the wrist centre on axis 1), every branch gives the pose back.
            let wc = arm.wrist_centre_of(&f);
            prop_assume!(q[4].sin().abs() > 1e-3 && wc.xy().norm() > 1e-3);
            let sols = arm.ik_all(&f);
            prop_assert!(!sols.is_empty());
            let mut found = false;
            for s in &sols {
                let g = arm.fk(&s.joints);
                prop_assert!((g.p - f.p).norm() < 1e-10 && crate::rotation::angle_between(&g.r, &f.r) < 1e-10, "{}", s.branch());
                found |= s.joints.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-7);
            }
            prop_assert!(found, "{q:?} not among {} branches of {o:?}", sols.len());
        }
    }
}

#[cfg(test)]
pub(crate) mod tests_support {
    use super::OpwArm;
    use nalgebra::{Matrix3, Rotation3, Vector3};
    use std::f64::consts::{FRAC_PI_2, PI};

    /// `opw_kinematics`' forward kinematics, written from its definition (module doc), as the
    /// reference the chain must equal.
    pub fn opw_fk(o: &OpwArm, qr: &[f64; 6]) -> (Vector3<f64>, Matrix3<f64>) {
        let q: [f64; 6] = std::array::from_fn(|i| qr[i] * f64::from(o.sign_corrections[i]) - o.offsets[i]);
        let rz = |a: f64| *Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix();
        let ry = |a: f64| *Rotation3::from_axis_angle(&Vector3::y_axis(), a).matrix();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let k = o.c2 * q[1].sin() + o.c3 * s23 + o.a2 * c23 + o.a1;
        let wc_arm = Vector3::new(k, o.b, o.c2 * q[1].cos() + o.c3 * c23 - o.a2 * s23);
        let wc = rz(q[0]) * wc_arm + Vector3::new(0.0, 0.0, o.c1);
        let r = rz(q[0]) * ry(q[1] + q[2]) * rz(q[3]) * ry(q[4]) * rz(q[5]);
        let flange = wc + r * Vector3::new(0.0, 0.0, o.c4);
        (
            flange,
            r * crate::rotation::rpy(o.tool_rpy[0], o.tool_rpy[1], o.tool_rpy[2]),
        )
    }

    /// A description of the structure the IK takes, from uniform numbers: lengths in ranges
    /// industrial arms have, joint 1's offset 0 or pi, joints 2-3 offsets summing to a quarter
    /// turn either way, joints 4-5 offsets 0 or pi, joint 6's any, random signs and tool frame;
    /// limits +-pi (+-2 pi on joint 6).
    pub fn random_arm(g: [f64; 6], pick: [usize; 6], tool: [f64; 3]) -> OpwArm {
        let half = |k: usize| if k % 2 == 0 { 0.0 } else { PI };
        let (o2, o3) = [(0.0, -FRAC_PI_2), (-FRAC_PI_2, 0.0), (FRAC_PI_2, -PI), (0.0, FRAC_PI_2)][pick[1]];
        let sign = |k: usize| if k < 2 { 1 } else { -1 };
        OpwArm {
            name: "random".into(),
            vendor: "none".into(),
            source: "proptest".into(),
            a1: 0.4 * g[0],
            a2: -0.3 + 0.6 * g[1],
            b: 0.0,
            c1: 0.2 + 0.8 * g[2],
            c2: 0.2 + g[3],
            c3: 0.2 + g[4],
            c4: 0.02 + 0.3 * g[5],
            offsets: [
                half(pick[0]),
                o2,
                o3,
                half(pick[3]),
                half(pick[4]),
                -PI + (2.0 * PI / 4.0) * pick[5] as f64,
            ],
            sign_corrections: [
                sign(pick[0]),
                sign(pick[2]),
                sign(pick[3]),
                sign(pick[4]),
                sign(pick[5]),
                sign(pick[1]),
            ],
            lower: [-PI, -PI, -PI, -PI, -PI, -2.0 * PI],
            upper: [PI, PI, PI, PI, PI, 2.0 * PI],
            max_speed: [1.0; 6],
            joint_names: std::array::from_fn(|i| format!("j{i}")),
            tool_rpy: tool,
            links: crate::arms::GP12_LINKS,
        }
    }
}
