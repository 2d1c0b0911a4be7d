//! The cell URDF: parsed by `urdf-rs`, its joint names and limits, and its FK (walking the parsed
//! chain here, independently of the library) against the program's own FK.

use crate::common::run_in;
use nalgebra::{Matrix3, Vector3};
use raffaello::facility::Facility;
use raffaello::kinematics::{Arm, GP12};
use raffaello::rng::XorShift64;
use raffaello::robot::urdf::{rail_joint, JOINT_NAMES, RAIL_JOINT};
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
    let mut args = vec!["urdf", "--out", out.to_str().unwrap(), "--force"];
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
    // The rail joint is the rail robot's (`r1_rail` or `r2_rail`), its only prismatic joint.
    let rail_name = rail_joint(fac.roles, fac.rail_robot());
    let rail = robot.joints.iter().find(|x| x.name == rail_name).unwrap();
    assert_eq!(
        robot
            .joints
            .iter()
            .filter(|x| matches!(x.joint_type, urdf_rs::JointType::Prismatic))
            .count(),
        1
    );
    let carriage = format!("r{}_rail_carriage", fac.roles.number(fac.rail_robot()));
    assert_eq!(rail.child.link, carriage);
    let mount = format!("r{}_base_mount", fac.roles.number(fac.rail_robot()));
    let m = robot.joints.iter().find(|x| x.name == mount).unwrap();
    assert_eq!(m.parent.link, carriage, "the rail robot's base hangs from its carriage");
    assert!(matches!(rail.joint_type, urdf_rs::JointType::Prismatic));
    assert_eq!((rail.limit.lower, rail.limit.upper), (0.0, fac.rail.travel));
    // The rail's speed limit: the controller's top speed where the file calibrates one.
    let rail_speed = fac.controller.as_ref().map_or(1.0, |c| c.rail_max_speed);
    assert_eq!(rail.limit.velocity, rail_speed);
    let axis = Vector3::from(fac.rail.axis).normalize();
    let got = Vector3::new(rail.axis.xyz[0], rail.axis.xyz[1], rail.axis.xyz[2]);
    assert!((got - axis).norm() < 1e-15, "rail axis {got:?}, facility {axis:?}");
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
        vals.insert(rail_name.to_string(), s);
        let mut f1 = fac.clone();
        f1.rail.position = s;
        let want = [
            f1.base_pose(Robot::Camera).compose(&arm.fk(&q[0])),
            f1.base_pose(Robot::Mockup).compose(&arm.fk(&q[1])),
        ];
        // The robot off the rail stands where its table puts it, whatever the rail's value.
        let off = fac.rail_robot().other();
        assert_eq!(f1.base_pose(off), fac.base_pose(off));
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
    // A rail along +y (robot 1 travels across the cell) and a calibrated controller, whose
    // `rail_max_speed` becomes the rail joint's speed limit.
    let text = "[robot1]\nposition = [-1.0, -1.0, 0.0]\nyaw_deg = 10.0\n[rail]\naxis = [0.0, 1.0, 0.0]\n\
                travel = 2.0\nposition = 1.0\n[controller]\nsource = \"test: invented values\"\n\
                rail_max_speed = 0.4\n";
    let f = dir.path().join("fac_y.toml");
    std::fs::write(&f, text).unwrap();
    let fac = Facility::load(&f).unwrap();
    check_cell(dir.path(), Some(&f), &fac);
    let urdf = std::fs::read_to_string(dir.path().join("urdf/raffaello_cell.urdf")).unwrap();
    assert!(urdf.contains("its speed limit (0.4 m/s) is the controller's rail_max_speed"));
    assert!(urdf.contains("robot 1 on a rail"));
    // The rail under robot 2 (the mockup arm), along +y across the cell, and along the line
    // between the bases, away from robot 1: robot 2's base hangs from `r2_rail_carriage`.
    for (name, text) in [
        (
            "fac_r2_y.toml",
            "[robot2]\nposition = [1.0, -1.0, 0.0]\nyaw_deg = 170.0\n[rail]\nrobot = 2\naxis = [0.0, 1.0, 0.0]\n\
             travel = 2.0\nposition = 1.0\n",
        ),
        (
            "fac_r2_x.toml",
            "[robot2]\nposition = [0.6, 0.0, 0.0]\n[rail]\nrobot = 2\naxis = [1.0, 0.0, 0.0]\ntravel = 1.2\n",
        ),
    ] {
        let f = dir.path().join(name);
        std::fs::write(&f, text).unwrap();
        let fac = Facility::load(&f).unwrap();
        assert_eq!(fac.rail_robot(), Robot::Mockup);
        check_cell(dir.path(), Some(&f), &fac);
        let urdf = std::fs::read_to_string(dir.path().join("urdf/raffaello_cell.urdf")).unwrap();
        assert!(
            urdf.contains("robot 2 on a rail") && !urdf.contains("r1_rail"),
            "{name}"
        );
    }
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

// ---- per-leg cells -------------------------------------------------------------------------

/// Map one demo leg at a fixed x with `map-at` into `root/<out>` (mission `m.csv` in `root`).
fn map_at(root: &Path, leg: &str, x: [&str; 3], out: &str) {
    if !root.join("m.csv").is_file() {
        let o = run_in(root, &["mission", "demo", "--out", "m.csv"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // The x are the reference map's solutions under the thesis' verdict at the samples
    // (`[motion] path_rows = false`): this test holds the URDF's geometry, not the verdict.
    std::fs::write(root.join("thesis.toml"), "[motion]\npath_rows = false\n").unwrap();
    let o = run_in(
        root,
        &[
            "map-at",
            "m.csv",
            "--leg",
            leg,
            "--x",
            x[0],
            x[1],
            x[2],
            "--scale",
            "1/2000",
            "--facility",
            "thesis.toml",
            "--out",
            out,
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Joint values of one trajectory row under the URDF names (the rail from its `rail` column).
fn row_values(r: &raffaello::products::TrajectoryRow) -> HashMap<String, f64> {
    let mut vals = HashMap::new();
    for (names, q) in JOINT_NAMES.iter().zip(r.q_lab()) {
        for (n, v) in names.iter().zip(q) {
            vals.insert(n.to_string(), v);
        }
    }
    vals.insert(RAIL_JOINT.to_string(), r.rail);
    vals
}

/// Worst position [m] and rotation (Frobenius) difference of `link` against `want(row)` over the
/// rows of a feasible piece.
fn worst_against(
    robot: &urdf_rs::Robot,
    rows: &[raffaello::products::TrajectoryRow],
    link: &str,
    want: impl Fn(&raffaello::products::TrajectoryRow) -> Pose,
) -> (f64, f64) {
    let mut w = (0.0f64, 0.0f64);
    for r in rows {
        let got = fk_parsed(robot, link, &row_values(r));
        let t = want(r);
        w.0 = w.0.max((got.p - t.p).norm());
        w.1 = w.1.max((got.r - t.r).norm());
    }
    w
}

#[test]
fn per_leg_urdf_puts_the_mockup_at_tgt_on_southern_and_northern_legs() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    // Leg 3.2 is southern, leg 1.1 northern; both x are the reference map's (feasible) solutions.
    map_at(
        root,
        "3.2",
        ["-2.809194168331272", "2.8469390200213333e-06", "0.7161254784210197"],
        "south",
    );
    map_at(
        root,
        "1.1",
        ["2.583376828335062", "0.0014513426391123442", "0.2"],
        "north",
    );
    for (map, leg, hemisphere) in [("south", "3.2", Hemisphere::South), ("north", "1.1", Hemisphere::North)] {
        let piece = raffaello::products::read_piece(&root.join(map).join("legs").join(leg)).unwrap();
        assert_eq!(piece.hemisphere, hemisphere);
        let out = format!("u_{map}");
        let o = run_in(root, &["urdf", "--map", map, "--leg", leg, "--out", &out]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(root.join(&out).join(format!("{leg}.urdf"))).unwrap();
        assert!(
            text.contains(&format!("{hemisphere}ern hemisphere")),
            "the comment names the hemisphere"
        );
        let robot = urdf_rs::read_from_string(&text).unwrap();
        let rows =
            raffaello::products::TrajectoryRow::read_all(&root.join(map).join("legs").join(leg).join("trajectory.csv"))
                .unwrap();
        assert!(
            rows.len() > 100 && rows.iter().all(|r| r.g_max <= 0.0),
            "a feasible piece"
        );
        let (tp, tr) = worst_against(&robot, &rows, "r2_mockup", |r| r.target());
        let (cp, cr) = worst_against(&robot, &rows, "r1_camera", |r| r.camera());
        println!(
            "leg {leg} ({hemisphere}): r2_mockup vs tgt_* {tp:.1e} m {tr:.1e}; r1_camera vs cam_* {cp:.1e} m {cr:.1e}"
        );
        assert!(tp < 1e-9 && tr < 1e-9, "leg {leg}: mockup {tp:e} m, {tr:e}");
        assert!(cp < 1e-9 && cr < 1e-9, "leg {leg}: camera {cp:e} m, {cr:e}");
        // The lamp link is the leg's lamp pose.
        let lamp = fk_parsed(&robot, "lamp", &HashMap::new());
        assert!((lamp.p - piece.facility.lamp_position()).norm() < 1e-12);
    }
    // The northern mount on the southern leg is the defect this replaces: pi about T's x axis.
    let o = run_in(
        root,
        &[
            "urdf",
            "--facility",
            "south/legs/3.2/facility.toml",
            "--scale",
            "1/2000",
            "--out",
            "u_n",
        ],
    );
    assert!(o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("northern"),
        "warns that it describes a northern leg"
    );
    let robot =
        urdf_rs::read_from_string(&std::fs::read_to_string(root.join("u_n/raffaello_cell.urdf")).unwrap()).unwrap();
    let rows = raffaello::products::TrajectoryRow::read_all(&root.join("south/legs/3.2/trajectory.csv")).unwrap();
    let r = &rows[rows.len() / 2];
    let got = fk_parsed(&robot, "r2_mockup", &row_values(r));
    let rel = r.target().r.transpose() * got.r;
    let angle = ((rel.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    assert!(
        (angle - std::f64::consts::PI).abs() < 1e-6,
        "northern mount on a southern leg: {angle} rad"
    );
    assert!((rel.column(0) - Vector3::x()).norm() < 1e-6, "about T's x axis");
    // --hemisphere south gives the leg's mount.
    let o = run_in(
        root,
        &[
            "urdf",
            "--facility",
            "south/legs/3.2/facility.toml",
            "--scale",
            "1/2000",
            "--hemisphere",
            "south",
            "--out",
            "u_s",
        ],
    );
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("warning"));
    let robot =
        urdf_rs::read_from_string(&std::fs::read_to_string(root.join("u_s/raffaello_cell.urdf")).unwrap()).unwrap();
    let (tp, tr) = worst_against(&robot, &rows, "r2_mockup", |r| r.target());
    assert!(tp < 1e-9 && tr < 1e-9);
    // `robot` writes the same per-leg cell beside the trajectories.
    let o = run_in(root, &["robot", "south", "--out", "rb", "--allow-placeholder-pulses"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(root.join("rb/3.2.urdf")).unwrap(),
        std::fs::read_to_string(root.join("u_south/3.2.urdf")).unwrap()
    );
    // A leg that is not there is named.
    let o = run_in(root, &["urdf", "--map", "south", "--leg", "9.9", "--out", "u_x"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("9.9"));
}

/// Whether `p` (in F) lies in one of `shapes` (each a URDF primitive at its pose in F), within
/// `tol` [m].
fn inside_any(p: &Vector3<f64>, shapes: &[(Pose, urdf_rs::Geometry)], tol: f64) -> bool {
    shapes.iter().any(|(pose, g)| {
        let l = pose.r.transpose() * (p - pose.p);
        match g {
            urdf_rs::Geometry::Sphere { radius } => l.norm() <= radius + tol,
            urdf_rs::Geometry::Cylinder { radius, length } => {
                l.z.abs() <= length / 2.0 + tol && (l.x * l.x + l.y * l.y).sqrt() <= radius + tol
            }
            urdf_rs::Geometry::Box { size } => (0..3).all(|i| l[i].abs() <= size[i] / 2.0 + tol),
            _ => false,
        }
    })
}

/// Collision shapes of `links` posed in F for the joint values `vals`.
fn posed_shapes(
    robot: &urdf_rs::Robot,
    links: &[String],
    vals: &HashMap<String, f64>,
) -> Vec<(Pose, urdf_rs::Geometry)> {
    let mut out = Vec::new();
    for name in links {
        let link = robot
            .links
            .iter()
            .find(|l| &l.name == name)
            .unwrap_or_else(|| panic!("link {name}"));
        assert!(!link.collision.is_empty(), "link {name} has collision shapes");
        let t = fk_parsed(robot, name, vals);
        for c in &link.collision {
            let o = Pose::new(rpy(c.origin.rpy[0], c.origin.rpy[1], c.origin.rpy[2]), v(&c.origin.xyz));
            out.push((t.compose(&o), c.geometry.clone()));
        }
    }
    out
}

/// Points of a capsule: its two tips, points on its surface (cylinder and caps) and inside.
fn capsule_points(c: &raffaello::constraints::Capsule, rng: &mut XorShift64, n: usize) -> Vec<Vector3<f64>> {
    let d = c.b - c.a;
    let len = d.norm();
    let axis = if len > 1e-12 { d / len } else { Vector3::z() };
    let mut pts = vec![c.a - axis * c.r, c.b + axis * c.r];
    while pts.len() < n {
        // Uniform in the capsule's bounding box along the axis, kept when within r of the segment.
        let p = c.a
            + d * rng.uniform(-c.r / len.max(1e-12), 1.0 + c.r / len.max(1e-12))
            + Vector3::new(rng.uniform(-c.r, c.r), rng.uniform(-c.r, c.r), rng.uniform(-c.r, c.r));
        let s = ((p - c.a).dot(&d) / d.norm_squared().max(1e-300)).clamp(0.0, 1.0);
        let q = c.a + d * s;
        let dist = (p - q).norm();
        if dist > c.r || dist < 1e-9 {
            continue;
        }
        // Half inside, half pushed onto the surface.
        pts.push(if pts.len() % 2 == 0 {
            p
        } else {
            q + (p - q) * (c.r / dist)
        });
    }
    pts
}

#[test]
fn urdf_collision_shapes_contain_every_planner_capsule() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    for hemisphere in [Hemisphere::North, Hemisphere::South] {
        let out = format!("u_{hemisphere}");
        let o = run_in(
            root,
            &[
                "urdf",
                "--scale",
                "1/2000",
                "--hemisphere",
                &hemisphere.to_string(),
                "--out",
                &out,
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(root.join(&out).join("raffaello_cell.urdf")).unwrap();
        let robot = urdf_rs::read_from_string(&text).unwrap();
        // Efforts: the published GP12 values on the arm joints.
        for names in JOINT_NAMES {
            for (j, n) in names.iter().enumerate() {
                let pj = robot.joints.iter().find(|x| x.name == *n).unwrap();
                assert_eq!(pj.limit.effort, GP12.joints[j].effort);
                assert!(pj.limit.effort > 0.0);
            }
        }
        let fac = Facility::default();
        let scale = 1.0 / 2000.0;
        let ev = raffaello::constraints::Evaluator::new(&fac, scale, hemisphere);
        let arm = Arm::gp12();
        let mut rng = XorShift64::new(23);
        let mut checked = 0usize;
        for _ in 0..40 {
            let q: [[f64; 6]; 2] = std::array::from_fn(|_| {
                std::array::from_fn(|j| rng.uniform(GP12.joints[j].lower, GP12.joints[j].upper))
            });
            let mut vals = HashMap::new();
            for (names, qr) in JOINT_NAMES.iter().zip(&q) {
                for (n, v) in names.iter().zip(qr) {
                    vals.insert(n.to_string(), *v);
                }
            }
            vals.insert(RAIL_JOINT.to_string(), fac.rail.position);
            let (camera, target) = raffaello::mapping::payload_poses(&fac, scale, hemisphere, &q[0], &q[1]);
            let scene = raffaello::mapping::ScenePose::at_rest(camera, target, 0.0, 0.0);
            for robot_id in Robot::BOTH {
                let i = robot_id.index();
                let frames = arm.fk_frames(&q[i]);
                let st = raffaello::mapping::RobotState::new(frames, q[i], [0.0; 6], &frames.wrist_centre(), None);
                let caps = ev.capsules(robot_id, &st, &scene);
                let p = format!("r{}_", i + 1);
                let payload = if i == 0 {
                    format!("{p}tool0")
                } else {
                    "r2_mockup".to_string()
                };
                let links: [Vec<String>; 6] = [
                    vec![format!("{p}base_link")],
                    vec![format!("{p}link_1_s")],
                    vec![format!("{p}link_2_l")],
                    vec![format!("{p}link_3_u"), format!("{p}link_4_r")],
                    vec![format!("{p}link_5_b"), format!("{p}link_6_t")],
                    vec![payload],
                ];
                for (c, names) in caps.iter().zip(&links) {
                    let shapes = posed_shapes(&robot, names, &vals);
                    // The shapes are the capsule, not more: 1 % of r beyond either tip is outside.
                    let axis = (c.b - c.a).try_normalize(1e-12).unwrap_or_else(Vector3::z);
                    for tip in [c.a - axis * (1.01 * c.r), c.b + axis * (1.01 * c.r)] {
                        assert!(
                            !inside_any(&tip, &shapes, 1e-9),
                            "{names:?}: shapes reach beyond the capsule"
                        );
                    }
                    for pt in capsule_points(c, &mut rng, 200) {
                        assert!(
                            inside_any(&pt, &shapes, 1e-9),
                            "{hemisphere}: a point of the planner capsule of {names:?} lies outside its URDF shapes"
                        );
                        checked += 1;
                    }
                }
            }
        }
        // The lamp.
        let shapes = posed_shapes(&robot, &["lamp".to_string()], &HashMap::new());
        for pt in capsule_points(&ev.lamp, &mut rng, 500) {
            assert!(
                inside_any(&pt, &shapes, 1e-9),
                "a point of the lamp capsule lies outside the lamp's shapes"
            );
        }
        assert!(checked >= 40 * 12 * 200);
    }
}
