//! The cell URDF: parsed by `urdf-rs`, its joint names and limits, and its FK (walking the parsed
//! chain here, independently of the library) against the program's own FK.

use crate::common::run_in;
use nalgebra::{Matrix3, Vector3};
use raffaello::facility::Facility;
use raffaello::kinematics::{Arm, GP12};
use raffaello::rng::XorShift64;
use raffaello::robot::urdf::{JOINT_NAMES, RAIL_JOINT};
use raffaello::roles::{Hemisphere, Robot};
use raffaello::rotation::{rodrigues, rpy, Pose};
use std::collections::HashMap;
use std::path::Path;

fn v(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Pose of `link` in the root: walk parent joints up from `link`, then compose root-first.
fn fk_parsed(robot: &urdf_rs::Robot, link: &str, values: &HashMap<String, f64>) -> Pose {
    let by_child: HashMap<&str, &urdf_rs::Joint> = robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
    let mut chain = Vec::new();
    let mut cur = link;
    while let Some(j) = by_child.get(cur) {
        chain.push(*j);
        cur = j.parent.link.as_str();
    }
    assert_eq!(cur, "world", "{link} does not hang from world");
    let mut t = Pose::identity();
    for j in chain.iter().rev() {
        let o = Pose::new(rpy(j.origin.rpy[0], j.origin.rpy[1], j.origin.rpy[2]), v(&j.origin.xyz));
        let q = values.get(&j.name).copied().unwrap_or(0.0);
        let a = v(&j.axis.xyz);
        let m = match j.joint_type {
            urdf_rs::JointType::Revolute => Pose::new(rodrigues(&a, q), Vector3::zeros()),
            urdf_rs::JointType::Prismatic => Pose::new(Matrix3::identity(), a * q),
            urdf_rs::JointType::Fixed => Pose::identity(),
            ref other => panic!("unexpected joint type {other:?}"),
        };
        t = t.compose(&o).compose(&m);
    }
    t
}

fn check_cell(dir: &Path, facility: Option<&Path>, fac: &Facility) {
    let out = dir.join("urdf");
    let mut args = vec!["urdf", "--out", out.to_str().unwrap()];
    if let Some(f) = facility {
        args.extend(["--facility", f.to_str().unwrap()]);
    }
    let o = run_in(dir, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("raffaello_cell.urdf")).unwrap();
    let robot = urdf_rs::read_from_string(&text).expect("urdf-rs parses the cell");

    // Names and limits from the one arm description.
    for names in JOINT_NAMES {
        for (j, n) in names.iter().enumerate() {
            let pj = robot
                .joints
                .iter()
                .find(|x| x.name == *n)
                .unwrap_or_else(|| panic!("joint {n}"));
            assert!(matches!(pj.joint_type, urdf_rs::JointType::Revolute));
            assert_eq!(pj.limit.lower, GP12.joints[j].lower);
            assert_eq!(pj.limit.upper, GP12.joints[j].upper);
            assert_eq!(pj.limit.velocity, GP12.joints[j].max_speed);
        }
    }
    let rail = robot.joints.iter().find(|x| x.name == RAIL_JOINT).unwrap();
    assert!(matches!(rail.joint_type, urdf_rs::JointType::Prismatic));
    assert_eq!((rail.limit.lower, rail.limit.upper), (0.0, fac.rail.travel));
    for l in ["lamp", "cage", "r2_mockup_mount", "r1_camera"] {
        let link = robot
            .links
            .iter()
            .find(|x| x.name == l)
            .unwrap_or_else(|| panic!("link {l}"));
        if l != "r1_camera" {
            assert!(!link.collision.is_empty(), "{l} has collision geometry");
        }
    }

    let arm = Arm::gp12();
    let mut rng = XorShift64::new(17);
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let mut vals = HashMap::new();
        let mut q = [[0.0; 6]; 2];
        for r in 0..2 {
            for (j, spec) in GP12.joints.iter().enumerate() {
                q[r][j] = rng.uniform(spec.lower, spec.upper);
                vals.insert(JOINT_NAMES[r][j].to_string(), q[r][j]);
            }
        }
        let s = rng.uniform(0.0, fac.rail.travel);
        vals.insert(RAIL_JOINT.to_string(), s);
        let mut f1 = fac.clone();
        f1.rail.position = s;
        let want = [
            f1.base_pose(Robot::Camera).compose(&arm.fk(&q[0])),
            fac.base_pose(Robot::Mockup).compose(&arm.fk(&q[1])),
        ];
        for (r, w) in want.iter().enumerate() {
            let got = fk_parsed(&robot, &format!("r{}_tool0", r + 1), &vals);
            worst = worst.max((got.p - w.p).norm()).max((got.r - w.r).norm());
        }
        let cam = fk_parsed(&robot, "r1_camera", &vals);
        let want_cam = want[0].compose(&fac.camera_in_flange());
        worst = worst.max((cam.p - want_cam.p).norm()).max((cam.r - want_cam.r).norm());
        let lamp = fk_parsed(&robot, "lamp", &vals);
        worst = worst.max((lamp.p - fac.lamp_position()).norm());
        worst = worst.max((lamp.r.column(2) - fac.lamp_axis()).norm());
    }
    assert!(worst < 1e-9, "URDF FK differs from the program's FK by {worst:e}");
}

#[test]
fn urdf_parses_and_its_fk_is_the_programs_fk() {
    let dir = tempfile::tempdir().unwrap();
    check_cell(dir.path(), None, &Facility::default());
    // A facility with turned bases and a diagonal rail.
    let text = "[robot1]\nposition = [-1.2, 0.1, 0.0]\nyaw_deg = 20.0\n[robot2]\nposition = [1.0, -0.2, 0.0]\n\
                yaw_deg = -150.0\n[rail]\naxis = [-1.0, 0.2, 0.0]\ntravel = 1.5\n";
    let f = dir.path().join("fac.toml");
    std::fs::write(&f, text).unwrap();
    let fac = Facility::load(&f).unwrap();
    check_cell(dir.path(), Some(&f), &fac);
}

#[test]
fn urdf_rejects_a_bad_facility_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, "[lamp]\naxis = [0.0, 0.0, 0.0]\n").unwrap();
    let o = run_in(dir.path(), &["urdf", "--facility", f.to_str().unwrap(), "--out", "u"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.toml") && e.contains("lamp.axis"), "{e}");
}

#[test]
fn urdf_mockup_link_is_the_mapped_target_frame() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["urdf", "--scale", "1/2000", "--out", "u"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.path().join("u/raffaello_cell.urdf")).unwrap();
    let robot = urdf_rs::read_from_string(&text).unwrap();
    let fac = Facility::default();
    let mut rng = XorShift64::new(5);
    for _ in 0..50 {
        let q1: [f64; 6] = std::array::from_fn(|j| rng.uniform(GP12.joints[j].lower, GP12.joints[j].upper));
        let q2: [f64; 6] = std::array::from_fn(|j| rng.uniform(GP12.joints[j].lower, GP12.joints[j].upper));
        let mut vals = HashMap::new();
        for j in 0..6 {
            vals.insert(JOINT_NAMES[0][j].to_string(), q1[j]);
            vals.insert(JOINT_NAMES[1][j].to_string(), q2[j]);
        }
        vals.insert(RAIL_JOINT.to_string(), fac.rail.position);
        let (cam, tgt) = raffaello::mapping::payload_poses(&fac, 1.0 / 2000.0, Hemisphere::North, &q1, &q2);
        let t = fk_parsed(&robot, "r2_mockup", &vals);
        let c = fk_parsed(&robot, "r1_camera", &vals);
        assert!((t.p - tgt.p).norm() < 1e-9 && (t.r - tgt.r).norm() < 1e-9);
        assert!((c.p - cam.p).norm() < 1e-9 && (c.r - cam.r).norm() < 1e-9);
    }
}
