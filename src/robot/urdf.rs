//! The whole cell as one URDF: both GP12 chains, robot 1's rail, the lamp, the cage, the camera
//! and the mockup mount; per mapped leg, the cell of that leg's setup ([`piece_cell`]).
//!
//! Tree (every frame in metres and radians; URDF conventions: a joint's `origin` is the child
//! frame in the parent link, `rpy` is `R = Rz(yaw) Ry(pitch) Rx(roll)`, the axis is in the child
//! frame):
//!
//! ```text
//! world (= facility frame F)
//! ├─ r1_rail_base  (fixed at robot1.position)
//! │  └─ r1_rail    (prismatic along the unit rail axis, [0, travel])  → r1_rail_carriage
//! │     └─ fixed (yaw of robot 1) → r1_base_link → r1_joint_1_s … r1_joint_6_t → r1_tool0
//! │                                                                     └─ r1_camera (optical frame C)
//! ├─ fixed (robot2 pose) → r2_base_link → r2_joint_1_s … r2_joint_6_t → r2_tool0
//! │                                                                     └─ r2_mockup_mount (plug)
//! │                                                                        └─ r2_mockup (T, with --scale)
//! ├─ lamp  (fixed at lamp.position, z along the lamp axis s_F)
//! └─ cage  (fixed, six thin walls just outside the cage planes)
//! ```
//!
//! The arm joints come from the facility's arm description ([`Facility::arm`]: origins, axes,
//! limits, speeds, joint names);
//! the poses from the [`Facility`]. So `FK_URDF(world → rI_tool0)(rail, q) =
//! base_pose(I, rail) · Arm::fk(q)` exactly, which `tests/integration/urdf.rs` checks on the
//! parsed file.
//!
//! A leg's cell: the leg's resolved `facility.toml` (its lamp pose), its scale and its camera
//! hemisphere, which decides the mockup mount `E2 in T` ([`Facility::flange_in_target`], the
//! one definition the mapping and the constraints use too): over the north the plug is on the
//! south pole, over the south T is turned by pi about its x axis. The leg's rail position is the
//! value of the prismatic joint `r1_rail` (the trajectories carry it; the file's comment states
//! it). When the leg's rail follows a curve the joint's value changes per sample (the
//! trajectories carry it too; [`sample_joint_values`] gives a sample's values, and the comment
//! states the curve's range). So `FK_URDF(r2_mockup) = tgt_*` and `FK_URDF(r1_camera) = cam_*`
//! of the leg's `trajectory.csv` wherever IK reached the pose.
//!
//! Collision geometry is the constraint model's capsules, exactly: URDF has no capsule, so each
//! capsule (segment a–b, radius r; [`crate::facility::LinkRadii`], the camera body from the
//! flange to the lens, the mockup capsule along T's x axis, the lamp) is a cylinder over the
//! segment plus a sphere of radius r at each end. The forearm capsule (elbow → wrist centre)
//! puts its distal sphere on `link_4_r` and the wrist capsule (wrist centre → flange) its
//! proximal sphere on `link_5_b` (a sphere about the wrist centre is the same set whichever of
//! links 3–6 carries it), so every moving link has a shape and the union of the shapes is the
//! union of the planner's capsules. Efforts are the description's (the published GP12 URDF's; 0 in
//! the other presets' descriptions, written as 0 and said unknown in the header); the rail
//! has no published effort and URDF requires the attribute (urdfdom refuses a `<limit>` without
//! it), so the rail's is written as 0 and the comment says it is unknown.

use crate::facility::Facility;
use crate::products::MappedPiece;
use crate::roles::{Hemisphere, Robot, Roles};
use crate::rotation::{align, Pose};
use nalgebra::{Matrix3, Vector3};
use std::fmt::Write as _;
use std::path::Path;

/// Prefix of every link and joint of lab robot 1 and lab robot 2 (lab order; which carries the
/// camera is the facility's [`Roles`], [`Roles::prefix`]).
pub use crate::roles::LAB_PREFIXES as ROBOT_PREFIXES;

pub use crate::robot::poly::{joint_names, rail_joint, robot_joint_names, JOINT_NAMES, RAIL_JOINT};

/// Root link (the facility frame F).
pub const ROOT_LINK: &str = "world";

/// The flange link (`rN_tool0`) of the robot that has role `robot`.
pub fn tool_link(roles: Roles, robot: Robot) -> String {
    format!("{}tool0", roles.prefix(robot))
}

/// The carriage link of the rail under the robot that has role `robot` (`r1_rail_carriage` or
/// `r2_rail_carriage`).
pub fn rail_carriage(roles: Roles, robot: Robot) -> String {
    format!("{}rail_carriage", roles.prefix(robot))
}

/// Camera optical frame link (C: x right, y down, z along the boresight) on the camera arm's
/// flange: `r1_camera` in the built-in cell.
pub fn camera_link(roles: Roles) -> String {
    format!("{}camera", roles.prefix(Robot::Camera))
}

/// The mockup mount link on the mockup arm's flange (`r2_mockup_mount` in the built-in cell),
/// and the mockup's link under it (`r2_mockup`).
pub fn mockup_links(roles: Roles) -> [String; 2] {
    let p = roles.prefix(Robot::Mockup);
    [format!("{p}mockup_mount"), format!("{p}mockup")]
}

/// Errors of the URDF export.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// A mapped folder without the piece asked for, or without pieces.
    #[error(transparent)]
    Product(#[from] crate::products::ProductError),
    /// A mapped piece that cannot be read (file, line and field named).
    #[error(transparent)]
    Piece(#[from] crate::products::PieceError),
}

/// A frame offset: translation [m] and URDF roll, pitch, yaw [rad].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Origin {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

impl Origin {
    pub fn identity() -> Self {
        Self {
            xyz: [0.0; 3],
            rpy: [0.0; 3],
        }
    }
    pub fn of_pose(p: &Pose) -> Self {
        Self {
            xyz: [p.p.x, p.p.y, p.p.z],
            rpy: rpy_of(&p.r),
        }
    }
    pub fn pose(&self) -> Pose {
        Pose::new(
            crate::rotation::rpy(self.rpy[0], self.rpy[1], self.rpy[2]),
            Vector3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
        )
    }
}

/// URDF roll, pitch, yaw of a rotation (`R = Rz(y) Ry(p) Rx(r)`); at pitch ±pi/2 roll is 0.
pub fn rpy_of(r: &Matrix3<f64>) -> [f64; 3] {
    let sp = (-r[(2, 0)]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    if r[(2, 0)].abs() < 1.0 - 1e-12 {
        [r[(2, 1)].atan2(r[(2, 2)]), pitch, r[(1, 0)].atan2(r[(0, 0)])]
    } else {
        // Gimbal lock: only yaw -/+ roll is defined; roll = 0.
        [0.0, pitch, (-r[(0, 1)]).atan2(r[(1, 1)])]
    }
}

/// Primitive geometry (URDF `box`, `cylinder` along local z, `sphere`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Geometry {
    Box { size: [f64; 3] },
    Cylinder { radius: f64, length: f64 },
    Sphere { radius: f64 },
}

/// One visual + collision element of a link.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Shape {
    pub origin: Origin,
    pub geometry: Geometry,
    /// URDF material name (see [`MATERIALS`]).
    pub material: &'static str,
}

/// Materials: name and RGBA.
pub const MATERIALS: [(&str, [f64; 4]); 6] = [
    ("yaskawa_blue", [0.12, 0.30, 0.65, 1.0]),
    ("rail_grey", [0.45, 0.45, 0.45, 1.0]),
    ("lamp_yellow", [0.95, 0.85, 0.30, 1.0]),
    ("cage_wire", [0.60, 0.60, 0.60, 0.25]),
    ("camera_black", [0.10, 0.10, 0.10, 1.0]),
    ("mockup_brown", [0.55, 0.45, 0.35, 1.0]),
];

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Link {
    pub name: String,
    pub shapes: Vec<Shape>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    Fixed,
    Revolute,
    Prismatic,
}

/// A URDF joint. `lower`, `upper` [rad or m] and `velocity` [rad/s or m/s] are unused for fixed
/// joints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    pub origin: Origin,
    pub axis: [f64; 3],
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    /// Effort limit [N m or N] where a public source gives it; `None`: unknown (written 0, the
    /// attribute being required).
    pub effort: Option<f64>,
}

/// The cell: links and joints, joints in tree order (a parent link appears before its children).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Cell {
    pub name: String,
    /// The arm of both robots (the facility's preset).
    pub arm: &'static crate::arms::Preset,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// Whether the rail joint's speed limit is assumed ([`rail_velocity`]).
    #[serde(skip)]
    pub rail_speed_assumed: bool,
    /// The robot the rail carries (the header says it).
    #[serde(skip)]
    pub rail_robot: Robot,
    /// Which lab robot has which role (the header numbers the rail's robot by it).
    #[serde(skip)]
    pub roles: Roles,
}

/// Rail speed written into the URDF limit when the facility has no `[controller]` table [m/s]:
/// not given by the facility data, 1 m/s assumed (the controller's default `rail_max_speed`).
pub const RAIL_VELOCITY: f64 = 1.0;

/// The rail's speed limit of the URDF [m/s] and whether it is assumed: the controller's
/// `rail_max_speed` (its speed at VJ = 100, the hardware's top speed) where the facility
/// calibrates a controller, else [`RAIL_VELOCITY`].
pub fn rail_velocity(fac: &Facility) -> (f64, bool) {
    match &fac.controller {
        Some(c) => (c.rail_max_speed, false),
        None => (RAIL_VELOCITY, true),
    }
}

/// Wall thickness of the cage's collision boxes [m].
pub const CAGE_WALL: f64 = 0.02;

/// Thickness of the rail beam drawn below the floor [m].
pub const RAIL_THICKNESS: f64 = 0.04;

/// Box size in the rail frame (`ra`: local z along the rail) for a beam `width` wide (floor plane)
/// and [`RAIL_THICKNESS`] thick (vertical).
fn rail_box(ra: &Matrix3<f64>, width: f64, length: f64) -> [f64; 3] {
    // Which local axis (x or y) is vertical in F.
    let vertical_x = ra.column(0).z.abs() >= ra.column(1).z.abs();
    if vertical_x {
        [RAIL_THICKNESS, width, length]
    } else {
        [width, RAIL_THICKNESS, length]
    }
}

/// Radius of the mockup plug [m] (not in the facility data: assumed).
pub const PLUG_RADIUS: f64 = crate::facility::Mockup::DEFAULT_PLUG_RADIUS;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// The capsule `a`–`b`, radius `r`, of a link frame as URDF primitives: the cylinder over the
/// segment (none for a point) and, where `ends` says, the sphere of radius `r` at each end.
fn capsule(a: Vector3<f64>, b: Vector3<f64>, radius: f64, ends: [bool; 2], material: &'static str) -> Vec<Shape> {
    let mut v: Vec<Shape> = segment(a, b, radius, material).into_iter().collect();
    let point = (b - a).norm() < crate::tolerance::LENGTH_M;
    for (i, (p, on)) in [a, b].iter().zip(ends).enumerate() {
        // A point capsule is one sphere.
        if on && radius > 0.0 && !(point && i == 1 && ends[0]) {
            v.push(sphere(*p, radius, material));
        }
    }
    v
}

/// A sphere at `c` of a link frame.
fn sphere(c: Vector3<f64>, radius: f64, material: &'static str) -> Shape {
    Shape {
        origin: Origin {
            xyz: [c.x, c.y, c.z],
            rpy: [0.0; 3],
        },
        geometry: Geometry::Sphere { radius },
        material,
    }
}

/// A cylinder between points `a` and `b` of a link frame.
fn segment(a: Vector3<f64>, b: Vector3<f64>, radius: f64, material: &'static str) -> Option<Shape> {
    let d = b - a;
    let len = d.norm();
    if len < crate::tolerance::LENGTH_M || radius <= 0.0 {
        return None;
    }
    let (r, _) = align(&Vector3::z(), &(d / len));
    Some(Shape {
        origin: Origin::of_pose(&Pose::new(r, (a + b) * 0.5)),
        geometry: Geometry::Cylinder { radius, length: len },
        material,
    })
}

fn fixed(name: &str, parent: &str, child: &str, origin: Origin) -> Joint {
    Joint {
        name: name.into(),
        kind: JointKind::Fixed,
        parent: parent.into(),
        child: child.into(),
        origin,
        axis: [1.0, 0.0, 0.0],
        lower: 0.0,
        upper: 0.0,
        velocity: 0.0,
        effort: None,
    }
}

/// The mockup at length scale `scale`: T's pose in robot 2's flange and the capsule the
/// constraints use (along T's x: radius `dL max(b, c)`, half-length `dL (a - max(b, c))`).
/// The hemisphere is the camera's (a leg's): it decides the plug pole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MockupPlacement {
    pub scale: f64,
    pub hemisphere: Hemisphere,
}

impl MockupPlacement {
    /// The mockup of a mapped piece: its scale and its hemisphere.
    pub fn of_piece(p: &MappedPiece) -> Self {
        Self {
            scale: p.scale,
            hemisphere: p.hemisphere,
        }
    }
}

/// Build the cell of a facility (robot 1's rail at `fac.rail.position` is the joint's zero: the
/// rail joint value is the rail position itself). With `mockup`, the scaled mockup is a link too.
pub fn cell(fac: &Facility, mockup: Option<&MockupPlacement>) -> Cell {
    let mut c = Cell {
        name: "raffaello_cell".into(),
        arm: fac.arm_preset(),
        links: vec![Link {
            name: ROOT_LINK.into(),
            shapes: vec![],
        }],
        joints: Vec::new(),
        rail_speed_assumed: rail_velocity(fac).1,
        rail_robot: fac.rail_robot(),
        roles: fac.roles,
    };
    c.add_rail(fac);
    for robot in fac.roles.lab_order() {
        c.add_arm(fac, robot);
    }
    c.add_camera(fac);
    c.add_mockup(fac, mockup);
    c.add_lamp(fac);
    c.add_cage(fac);
    c
}

impl Cell {
    /// The rail under its robot ([`Facility::rail_robot`]): its beam (fixed to the floor at the
    /// robot's position) and the prismatic carriage (`rN_rail_base`, `rN_rail`,
    /// `rN_rail_carriage`, N the robot's lab number).
    fn add_rail(&mut self, fac: &Facility) {
        let lr = &fac.links;
        let (on, roles) = (fac.rail_robot(), fac.roles);
        let prefix = roles.prefix(on);
        let axis = v3(fac.rail.axis).normalize();
        let (ra, _) = align(&Vector3::z(), &axis);
        let rail_len = fac.rail.travel + 2.0 * lr.base;
        let rail_centre = axis * (0.5 * fac.rail.travel);
        let rail_base = format!("{prefix}rail_base");
        self.links.push(Link {
            name: rail_base.clone(),
            shapes: vec![Shape {
                // A flat beam just below the floor level (local z along the rail).
                origin: Origin::of_pose(&Pose::new(
                    ra,
                    rail_centre + Vector3::new(0.0, 0.0, -RAIL_THICKNESS / 2.0),
                )),
                geometry: Geometry::Box {
                    size: rail_box(&ra, 2.0 * lr.base, rail_len),
                },
                material: "rail_grey",
            }],
        });
        self.joints.push(fixed(
            &format!("{prefix}rail_mount"),
            ROOT_LINK,
            &rail_base,
            Origin {
                xyz: fac.robot_base(on).position,
                rpy: [0.0; 3],
            },
        ));
        self.links.push(Link {
            name: rail_carriage(roles, on),
            shapes: vec![],
        });
        self.joints.push(Joint {
            name: rail_joint(roles, on).into(),
            kind: JointKind::Prismatic,
            parent: rail_base,
            child: rail_carriage(roles, on),
            origin: Origin::identity(),
            axis: [axis.x, axis.y, axis.z],
            lower: 0.0,
            upper: fac.rail.travel,
            velocity: rail_velocity(fac).0,
            effort: None,
        });
    }

    /// The chain of the robot that has role `robot` (its lab prefix `rN_`): base (on the
    /// carriage or the floor), the six links with the constraint model's capsules, the flange
    /// `tool0`: the facility's arm ([`Facility::arm`]).
    fn add_arm(&mut self, fac: &Facility, robot: Robot) {
        let lr = &fac.links;
        let arm = fac.arm();
        let (spec, d1) = (arm.spec, arm.geo.d1);
        let (roles, prefix) = (fac.roles, fac.roles.prefix(robot));
        let names = robot_joint_names(&spec, roles, robot);
        let base = fac.robot_base(robot);
        let (parent, origin) = if robot == fac.rail_robot() {
            (
                rail_carriage(roles, robot),
                Origin {
                    xyz: [0.0; 3],
                    rpy: [0.0, 0.0, base.yaw_deg.to_radians()],
                },
            )
        } else {
            (
                ROOT_LINK.to_string(),
                Origin {
                    xyz: base.position,
                    rpy: [0.0, 0.0, base.yaw_deg.to_radians()],
                },
            )
        };
        let base_link = format!("{prefix}base_link");
        self.joints
            .push(fixed(&format!("{prefix}base_mount"), &parent, &base_link, origin));
        self.links.push(Link {
            name: base_link.clone(),
            shapes: capsule(
                Vector3::zeros(),
                Vector3::new(0.0, 0.0, d1 - lr.turret),
                lr.base,
                [true, true],
                "yaskawa_blue",
            ),
        });
        // The constraint model's capsules (`constraints::Evaluator::caps`): link i's runs from
        // its own origin to the next joint's origin (turret, upper arm, forearm to the wrist
        // centre); the forearm's distal sphere sits on link 4 and the wrist capsule's proximal
        // one on link 5 (both about the wrist centre, their origin); link 6 carries the wrist
        // capsule's cylinder and its sphere at the flange. The wrist centre is joint 5's origin,
        // which lies on joint 4's axis (so in link 3 it is joint 4's origin plus joint 5's, and
        // in link 4 joint 5's), and joint 6's origin lies on joint 6's axis (so in link 6 the
        // wrist centre is minus joint 6's origin): both zero on the GP12.
        let mut parent = base_link;
        let zero = Vector3::zeros();
        let blue = "yaskawa_blue";
        let wc_in_3 = v3(spec.joints[3].origin) + v3(spec.joints[4].origin);
        let wc_in_4 = v3(spec.joints[4].origin);
        let wc_in_6 = zero - v3(spec.joints[5].origin);
        for (j, js) in spec.joints.iter().enumerate() {
            let child = format!("{prefix}link_{}", js.name.strip_prefix("joint_").unwrap_or(js.name));
            let shapes = match j {
                0 | 1 => capsule(
                    zero,
                    v3(spec.joints[j + 1].origin),
                    [lr.turret, lr.upper_arm][j],
                    [true, true],
                    blue,
                ),
                2 => capsule(zero, wc_in_3, lr.forearm, [true, false], blue),
                3 => vec![sphere(wc_in_4, lr.forearm, blue)],
                4 => vec![sphere(zero, lr.wrist, blue)],
                _ => capsule(wc_in_6, v3(spec.tool_origin), lr.wrist, [false, true], blue),
            };
            self.links.push(Link {
                name: child.clone(),
                shapes,
            });
            self.joints.push(Joint {
                name: names[j].into(),
                kind: JointKind::Revolute,
                parent: parent.clone(),
                child: child.clone(),
                origin: Origin {
                    xyz: js.origin,
                    rpy: [0.0; 3],
                },
                axis: js.axis,
                lower: js.lower,
                upper: js.upper,
                velocity: js.max_speed,
                effort: Some(js.effort),
            });
            parent = child;
        }
        let tool = tool_link(roles, robot);
        self.joints.push(fixed(
            &format!("{parent}-tool0"),
            &parent,
            &tool,
            Origin {
                xyz: spec.tool_origin,
                rpy: spec.tool_rpy,
            },
        ));
        let mut tool_shapes = Vec::new();
        if robot == Robot::Camera {
            tool_shapes.extend(capsule(
                Vector3::zeros(),
                v3(fac.camera_mount.translation),
                fac.camera_mount.body_radius,
                [true, true],
                "camera_black",
            ));
        }
        self.links.push(Link {
            name: tool,
            shapes: tool_shapes,
        });
    }

    /// The camera optical frame on the camera arm's flange.
    fn add_camera(&mut self, fac: &Facility) {
        // Camera optical frame.
        let tool = tool_link(fac.roles, Robot::Camera);
        self.joints.push(fixed(
            &format!("{tool}-camera"),
            &tool,
            &camera_link(fac.roles),
            Origin::of_pose(&fac.camera_in_flange()),
        ));
        self.links.push(Link {
            name: camera_link(fac.roles),
            shapes: vec![],
        });
    }

    /// The mockup mount on the mockup arm's flange and, with `mockup`, the scaled mockup.
    fn add_mockup(&mut self, fac: &Facility, mockup: Option<&MockupPlacement>) {
        // Mockup mount: the plug along the flange z axis (both hemispheres put T at +c on it).
        let plug = fac.mockup.plug_length;
        let tool = tool_link(fac.roles, Robot::Mockup);
        let [mount, body] = mockup_links(fac.roles);
        self.joints.push(fixed(
            &format!("{tool}-mockup_mount"),
            &tool,
            &mount,
            Origin::identity(),
        ));
        self.links.push(Link {
            name: mount.clone(),
            shapes: segment(
                Vector3::zeros(),
                Vector3::new(0.0, 0.0, plug),
                fac.mockup.plug_radius,
                "rail_grey",
            )
            .into_iter()
            .collect(),
        });
        if let Some(m) = mockup {
            let t_in_e2 = fac.flange_in_target(m.hemisphere, m.scale).inverse();
            let a = fac.mockup.semi_axes;
            let rad = m.scale * a[1].max(a[2]);
            let half = (m.scale * a[0] - rad).max(0.0);
            let shapes = capsule(
                Vector3::new(-half, 0.0, 0.0),
                Vector3::new(half, 0.0, 0.0),
                rad,
                [true, true],
                "mockup_brown",
            );
            self.joints.push(fixed(
                &format!("{mount}-mockup"),
                &mount,
                &body,
                Origin::of_pose(&t_in_e2),
            ));
            self.links.push(Link { name: body, shapes });
        }
    }

    /// The lamp: z along s_F, the emitting face at the origin, the body behind it.
    fn add_lamp(&mut self, fac: &Facility) {
        // Lamp: z along s_F, the emitting face at the origin, the body behind it.
        let s = fac.lamp_axis();
        let (rl, _) = align(&Vector3::z(), &s);
        self.joints.push(fixed(
            "lamp_mount",
            ROOT_LINK,
            "lamp",
            Origin::of_pose(&Pose::new(rl, fac.lamp_position())),
        ));
        self.links.push(Link {
            name: "lamp".into(),
            shapes: capsule(
                Vector3::zeros(),
                Vector3::new(0.0, 0.0, fac.lamp.length),
                fac.lamp.radius,
                [true, true],
                "lamp_yellow",
            ),
        });
    }

    /// The cage: six thin boxes just outside the planes.
    fn add_cage(&mut self, fac: &Facility) {
        // Cage: six thin boxes just outside the planes.
        let c = &fac.cage;
        let (sx, sy, sz) = (c.x[1] - c.x[0], c.y[1] - c.y[0], c.z[1] - c.z[0]);
        let (mx, my, mz) = (
            0.5 * (c.x[0] + c.x[1]),
            0.5 * (c.y[0] + c.y[1]),
            0.5 * (c.z[0] + c.z[1]),
        );
        let w = CAGE_WALL;
        let boxes = [
            ([mx, my, c.z[0] - w / 2.0], [sx, sy, w]),
            ([mx, my, c.z[1] + w / 2.0], [sx, sy, w]),
            ([c.x[0] - w / 2.0, my, mz], [w, sy, sz]),
            ([c.x[1] + w / 2.0, my, mz], [w, sy, sz]),
            ([mx, c.y[0] - w / 2.0, mz], [sx, w, sz]),
            ([mx, c.y[1] + w / 2.0, mz], [sx, w, sz]),
        ];
        self.joints
            .push(fixed("cage_mount", ROOT_LINK, "cage", Origin::identity()));
        self.links.push(Link {
            name: "cage".into(),
            shapes: boxes
                .iter()
                .map(|(xyz, size)| Shape {
                    origin: Origin {
                        xyz: *xyz,
                        rpy: [0.0; 3],
                    },
                    geometry: Geometry::Box { size: *size },
                    material: "cage_wire",
                })
                .collect(),
        });
    }
}

fn f(v: f64) -> String {
    // Shortest round-trip representation: the parsed file reproduces every f64 exactly.
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v}")
    }
}

fn f3(v: &[f64; 3]) -> String {
    format!("{} {} {}", f(v[0]), f(v[1]), f(v[2]))
}

fn geometry_xml(g: &Geometry) -> String {
    match g {
        Geometry::Box { size } => format!("<box size=\"{}\"/>", f3(size)),
        Geometry::Cylinder { radius, length } => {
            format!("<cylinder radius=\"{}\" length=\"{}\"/>", f(*radius), f(*length))
        }
        Geometry::Sphere { radius } => format!("<sphere radius=\"{}\"/>", f(*radius)),
    }
}

/// The URDF text of a cell (deterministic).
pub fn to_urdf(cell: &Cell, note: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let arm = cell.arm;
    let rail_speed = cell
        .joints
        .iter()
        .find(|j| j.kind == JointKind::Prismatic)
        .map_or(RAIL_VELOCITY, |j| j.velocity);
    let rail_note = if cell.rail_speed_assumed {
        format!("({rail_speed} m/s) is assumed")
    } else {
        format!("({rail_speed} m/s) is the controller's rail_max_speed")
    };
    if arm.key == crate::facility::RobotBase::DEFAULT_ARM {
        let _ = writeln!(
            s,
            "<!-- Generated by raffaello {} (`raffaello urdf`): two Yaskawa GP12 (ROS-Industrial \
             motoman_gp12_support joint chain), robot {} on a rail, lamp, cage, camera and mockup mount.\n     \
             {}\n     GP12 joint efforts [N m] are the published motoman_gp12_support URDF's. The rail's \
             effort is not known: URDF requires the attribute, so it is written as 0 (unknown, not a \
             limit of zero); its speed limit {}.\n     Collision shapes: the planner's \
             capsules as cylinder + end spheres. -->",
            env!("CARGO_PKG_VERSION"),
            cell.roles.number(cell.rail_robot),
            note.replace("--", "- -"),
            rail_note
        );
    } else {
        let _ = writeln!(
            s,
            "<!-- Generated by raffaello {} (`raffaello urdf`): two {} (joint chain of {}), robot {} \
             on a rail, lamp, cage, camera and mockup mount.\n     {}\n     Joint efforts are 0 as \
             in that description (unknown, not a limit of zero; URDF requires the attribute), as is \
             the rail's; the rail's speed limit {}.\n     \
             Collision shapes: the planner's capsules as cylinder + end spheres (radii: {}). -->",
            env!("CARGO_PKG_VERSION"),
            arm.spec.name,
            arm.description.label(),
            cell.roles.number(cell.rail_robot),
            note.replace("--", "- -"),
            rail_note,
            arm.links_source.replace("--", "- -"),
        );
    }
    let _ = writeln!(s, "<robot name=\"{}\">", cell.name);
    for (name, rgba) in MATERIALS {
        let _ = writeln!(
            s,
            "  <material name=\"{name}\"><color rgba=\"{} {} {} {}\"/></material>",
            f(rgba[0]),
            f(rgba[1]),
            f(rgba[2]),
            f(rgba[3])
        );
    }
    for l in &cell.links {
        if l.shapes.is_empty() {
            let _ = writeln!(s, "  <link name=\"{}\"/>", l.name);
            continue;
        }
        let _ = writeln!(s, "  <link name=\"{}\">", l.name);
        for sh in &l.shapes {
            let o = format!(
                "<origin xyz=\"{}\" rpy=\"{}\"/>",
                f3(&sh.origin.xyz),
                f3(&sh.origin.rpy)
            );
            let g = geometry_xml(&sh.geometry);
            let _ = writeln!(
                s,
                "    <visual>{o}<geometry>{g}</geometry><material name=\"{}\"/></visual>",
                sh.material
            );
            let _ = writeln!(s, "    <collision>{o}<geometry>{g}</geometry></collision>");
        }
        let _ = writeln!(s, "  </link>");
    }
    for j in &cell.joints {
        let kind = match j.kind {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        };
        let _ = writeln!(s, "  <joint name=\"{}\" type=\"{kind}\">", j.name);
        let _ = writeln!(s, "    <parent link=\"{}\"/>", j.parent);
        let _ = writeln!(s, "    <child link=\"{}\"/>", j.child);
        let _ = writeln!(
            s,
            "    <origin xyz=\"{}\" rpy=\"{}\"/>",
            f3(&j.origin.xyz),
            f3(&j.origin.rpy)
        );
        if j.kind != JointKind::Fixed {
            let _ = writeln!(s, "    <axis xyz=\"{}\"/>", f3(&j.axis));
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                f(j.lower),
                f(j.upper),
                f(j.effort.unwrap_or(0.0)),
                f(j.velocity)
            );
        }
        let _ = writeln!(s, "  </joint>");
    }
    let _ = writeln!(s, "</robot>");
    s
}

impl Cell {
    /// Pose in `world` of every link for the given joint values (joints not named: 0), in link
    /// order. The same walk as a URDF consumer's: `T_child = T_parent · origin · motion(q)`.
    pub fn link_poses(&self, values: &dyn Fn(&str) -> f64) -> Vec<(String, Pose)> {
        let mut out: Vec<(String, Pose)> = vec![(ROOT_LINK.to_string(), Pose::identity())];
        for j in &self.joints {
            let parent = out
                .iter()
                .find(|(n, _)| *n == j.parent)
                .map(|(_, p)| *p)
                .expect("joints are in tree order");
            let q = values(&j.name);
            let a = v3(j.axis);
            let motion = match j.kind {
                JointKind::Fixed => Pose::identity(),
                JointKind::Revolute => Pose::new(crate::rotation::rodrigues(&a, q), Vector3::zeros()),
                JointKind::Prismatic => Pose::new(Matrix3::identity(), a * q),
            };
            out.push((j.child.clone(), parent.compose(&j.origin.pose()).compose(&motion)));
        }
        out
    }
}

/// Write `DIR/raffaello_cell.urdf`; returns the file path.
pub fn write(fac: &Facility, mockup: Option<&MockupPlacement>, dir: &Path) -> Result<std::path::PathBuf, UrdfError> {
    crate::io::create_dir_all(dir)?;
    let c = cell(fac, mockup);
    let path = dir.join("raffaello_cell.urdf");
    let mut note = format!("Facility: {}", fac.note);
    if let Some(m) = mockup {
        let _ = write!(
            note,
            "\n     Mockup r2_mockup at scale {} for a {}ern-hemisphere leg (plug on the {} pole).",
            f(m.scale),
            m.hemisphere,
            plug_pole(m.hemisphere)
        );
    }
    crate::io::write_atomic(&path, to_urdf(&c, &note).as_bytes())?;
    Ok(path)
}

/// The pole the plug is on for a camera hemisphere.
fn plug_pole(h: Hemisphere) -> &'static str {
    match h {
        Hemisphere::North => "south",
        Hemisphere::South => "north",
    }
}

/// The cell of a mapped piece's setup: its resolved facility (lamp pose), its mockup in its
/// hemisphere's mount at its scale. Its rail position is the value of `r1_rail`.
pub fn piece_cell(p: &MappedPiece) -> Cell {
    cell(&p.facility, Some(&MockupPlacement::of_piece(p)))
}

/// The URDF text of a mapped piece's cell ([`piece_cell`]); the comment names the leg, its
/// hemisphere, scale, lamp pose and rail value.
pub fn piece_urdf(p: &MappedPiece) -> String {
    let fac = &p.facility;
    let lp = fac.lamp_position();
    let la = fac.lamp_axis();
    let rail_note = if p.rail_moves() {
        let (lo, hi) = (0..p.len())
            .map(|k| p.rail_state(k)[0])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        format!(
            "; it follows the leg's rail curve over [{}, {}] m during the run, per sample in the trajectories",
            f(lo),
            f(hi)
        )
    } else {
        String::new()
    };
    let note = format!(
        "Leg {} ({}ern hemisphere: plug on the {} pole), scale {}, lamp at ({}, {}, {}) m aimed along \
         ({}, {}, {}), rail: set joint {} = {} m (the leg's rail position{rail_note}; the trajectories carry it).\n     \
         Facility: {}",
        p.leg,
        p.hemisphere,
        plug_pole(p.hemisphere),
        f(p.scale),
        f(lp.x),
        f(lp.y),
        f(lp.z),
        f(la.x),
        f(la.y),
        f(la.z),
        rail_joint(fac.roles, fac.rail_robot()),
        f(p.rail),
        fac.note
    );
    to_urdf(&piece_cell(p), &note)
}

/// The joint values of the cell at mapped sample `k` of a piece: the rail joint at the rail's
/// position there ([`MappedPiece::rail_state`]: the piece's rail position, or its curve) and
/// both robots' mapped joints, under the URDF joint names (for [`Cell::link_poses`]).
pub fn sample_joint_values(p: &MappedPiece, k: usize) -> Vec<(&'static str, f64)> {
    let (fac, roles) = (&p.facility, p.facility.roles);
    let mut v = vec![(rail_joint(roles, fac.rail_robot()), p.rail_state(k)[0])];
    for robot in roles.lab_order() {
        let names = robot_joint_names(&fac.arm_preset().spec, roles, robot);
        v.extend(names.into_iter().zip(p.q[robot.index()][k]));
    }
    v
}

/// Write `<stem>.urdf` of a mapped piece into `out`; returns the file name.
pub fn write_piece(p: &MappedPiece, out: &Path, stem: &str) -> Result<String, UrdfError> {
    crate::io::create_dir_all(out)?;
    let name = format!("{stem}.urdf");
    crate::io::write_atomic(&out.join(&name), piece_urdf(p).as_bytes())?;
    Ok(name)
}

/// Write the URDF of every mapped piece of `map_dir` (or of the piece `leg`) into `out` as
/// `<stem>.urdf`; returns the file names in leg order.
pub fn write_pieces(map_dir: &Path, leg: Option<&str>, out: &Path) -> Result<Vec<String>, UrdfError> {
    let dirs = crate::products::piece_dirs(map_dir, leg)?;
    let mut names = Vec::with_capacity(dirs.len());
    for d in &dirs {
        let p = crate::products::read_piece(d)?;
        names.push(write_piece(&p, out, &crate::products::file_stem(&p.leg))?);
    }
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::GP12;

    #[test]
    fn joint_names_are_the_gp12_names_prefixed() {
        for (r, prefix) in ROBOT_PREFIXES.iter().enumerate() {
            for (j, spec) in GP12.joints.iter().enumerate() {
                assert_eq!(JOINT_NAMES[r][j], format!("{prefix}{}", spec.name));
            }
        }
    }

    #[test]
    fn every_arm_names_its_joints_from_its_description() {
        assert_eq!(joint_names(&GP12), JOINT_NAMES);
        for p in &crate::arms::PRESETS {
            let n = joint_names(&p.spec);
            for (r, prefix) in ROBOT_PREFIXES.iter().enumerate() {
                for (j, spec) in p.spec.joints.iter().enumerate() {
                    assert_eq!(n[r][j], format!("{prefix}{}", spec.name), "{}", p.key);
                }
            }
            // Built once per arm: the same strings on every call.
            assert!(std::ptr::eq(n[1][5], joint_names(&p.spec)[1][5]), "{}", p.key);
        }
    }

    #[test]
    fn rpy_round_trips() {
        let mut rng = crate::rng::XorShift64::new(7);
        for _ in 0..1000 {
            let a = [rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)];
            let r = crate::rotation::rpy(a[0], a[1], a[2]);
            let b = rpy_of(&r);
            let r2 = crate::rotation::rpy(b[0], b[1], b[2]);
            assert!((r - r2).norm() < 1e-12, "{a:?} -> {b:?}");
        }
        let r = crate::rotation::rpy(0.3, std::f64::consts::FRAC_PI_2, 0.2);
        let b = rpy_of(&r);
        assert!((crate::rotation::rpy(b[0], b[1], b[2]) - r).norm() < 1e-12);
    }

    #[test]
    fn cell_walk_equals_program_fk() {
        for name in crate::facility::cells::CELLS {
            cell_walk_equals_program_fk_in(&crate::facility::cells::cell(name).unwrap());
        }
    }

    fn cell_walk_equals_program_fk_in(fac: &Facility) {
        let fac = fac.clone();
        let c = cell(&fac, None);
        let arm = fac.arm();
        let names = joint_names(&arm.spec);
        let q1 = [0.3, -0.2, 0.5, 1.0, -0.7, 2.0];
        let q2 = [-1.0, 0.4, -0.3, -2.0, 0.9, -4.0];
        let rail = 0.7;
        let vals = |n: &str| {
            if n == RAIL_JOINT {
                return rail;
            }
            for (r, names) in names.iter().enumerate() {
                if let Some(j) = names.iter().position(|x| *x == n) {
                    return if r == 0 { q1[j] } else { q2[j] };
                }
            }
            0.0
        };
        let poses = c.link_poses(&vals);
        let get = |n: &str| poses.iter().find(|(k, _)| k == n).unwrap().1;
        let mut f1 = fac.clone();
        f1.rail.position = rail;
        let e1 = f1.base_pose(Robot::Camera).compose(&arm.fk(&q1));
        let e2 = fac.base_pose(Robot::Mockup).compose(&arm.fk(&q2));
        let t1 = get("r1_tool0");
        let t2 = get("r2_tool0");
        assert!((t1.p - e1.p).norm() < 1e-12 && (t1.r - e1.r).norm() < 1e-12);
        assert!((t2.p - e2.p).norm() < 1e-12 && (t2.r - e2.r).norm() < 1e-12);
        let cam = get(&camera_link(Roles::BUILT_IN));
        let want = e1.compose(&fac.camera_in_flange());
        assert!((cam.p - want.p).norm() < 1e-12);
        // The capsules sit on the chain points the rows use, wherever the description puts the
        // link origins: links 4 and 5 carry a sphere at the wrist centre, and the cylinders of
        // links 3 and 6 are centred between the elbow and the wrist centre, and between the
        // wrist centre and the flange.
        let fr = arm.fk_frames(&q1);
        let b1 = f1.base_pose(Robot::Camera);
        let wc = b1.apply(&fr.wrist_centre());
        let elbow = b1.apply(&fr.joints[2].p);
        let link = |j: usize| {
            let js = &arm.spec.joints[j - 1];
            format!("r1_link_{}", js.name.strip_prefix("joint_").unwrap_or(js.name))
        };
        let shape_at = |l: &str, k: usize| {
            let sh = &c.links.iter().find(|x| x.name == l).unwrap().shapes[k];
            (get(l).apply(&Vector3::from(sh.origin.xyz)), sh.geometry)
        };
        for (l, k, want, sphere) in [
            (link(4), 0, wc, true),
            (link(5), 0, wc, true),
            (link(3), 0, 0.5 * (elbow + wc), false),
            (link(6), 0, 0.5 * (wc + e1.p), false),
        ] {
            let (at, g) = shape_at(&l, k);
            assert_eq!(matches!(g, Geometry::Sphere { .. }), sphere, "{l} {k}");
            let d = (at - want).norm();
            assert!(d < 1e-12, "{}: {l} shape {k} is {d} m off", arm.spec.name);
        }
    }
}
