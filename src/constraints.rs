//! The 161 constraints per sample and the manipulability cost (f64 reference evaluator).
//!
//! Every row has the form `g <= 0` and a stable name. Groups, in row order (docs/method.md §6, thesis
//! table 1 margins from [`crate::facility::Margins`], each applied exactly once):
//!
//! | rows    | group        | g                                                                  | unit  |
//! |---------|--------------|--------------------------------------------------------------------|-------|
//! | 0–23    | joint angle  | `q - (upper - m_q)`, `(lower + m_q) - q`, 2 robots x 6 joints      | rad   |
//! | 24–47   | joint speed  | `±qdot - (vmax - m_v)`, per facility second                        | rad/s |
//! | 48–51   | reach        | `d - (r_max - m_d)`, `(r_min + m_d) - d`, d = shoulder→wrist centre | m     |
//! | 52–87   | robot-robot  | `r_a + r_b + m_r - dist(a, b)`, 6 x 6 capsules                     | m     |
//! | 88–147  | robot-cage   | `r + m_d - min signed distance to plane`, 2 x 5 moving x 6 planes  | m     |
//! | 148–159 | robot-lamp   | `r + r_L + m_d - dist(capsule, lamp)`, 2 x 6                       | m     |
//! | 160     | no-shadow    | `phase_min - phase`                                                | rad   |
//!
//! Capsules per robot: base column (fixed), turret (joint 1 axis → shoulder), upper arm
//! (shoulder → elbow), forearm (elbow → wrist centre), wrist (wrist centre → flange), payload
//! (camera body: flange → lens; mockup: a capsule along T's x axis bounding the ellipsoid with
//! semi-axes `dL (a, b, c)`: radius `dL max(b, c)`, half-length `dL (a - max(b, c))`).
//! Where IK has no solution the arm is evaluated at the nearest reachable configuration and the
//! reach rows carry the violation, so every value is finite and continuous in x.
//!
//! Cost: mean over samples and both robots of `mu1` of `A_v`, `A_w` or their mean
//! ([`crate::facility::CostKind`]).

use crate::facility::{CostKind, Facility, CAGE_PLANES};
use crate::kernel::arm::Blocks;
use crate::kernel::{Pose3, Real, Vec3};
use crate::kinematics::{joints3, Arm};
use crate::mapping::{Mounts, RobotState, ScenePose};
use crate::roles::{Hemisphere, Robot, Roles};
use nalgebra::Vector3;

/// Constraint groups, in row order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Group {
    JointAngle,
    JointSpeed,
    Reach,
    RobotRobot,
    RobotCage,
    RobotLamp,
    NoShadow,
    /// The controller's path between samples ([`PATH_LAYOUT`], counted apart from the 161).
    JointAcceleration,
    JointJerk,
}

impl Group {
    /// The group's position in [`LAYOUT`] (and in every per-group array).
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// One constraint group of the layout: name (CSV headers, shader constants), rows per sample and
/// the unit of its g values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GroupSpec {
    pub group: Group,
    pub name: &'static str,
    pub rows: usize,
    pub unit: &'static str,
}

/// The constraint layout, defined once: every count, range and name below (and the shader's
/// group constants, [`crate::explore::layout::shader_source`]) derives from this table.
pub const LAYOUT: [GroupSpec; 7] = [
    GroupSpec {
        group: Group::JointAngle,
        name: "joint_angle",
        rows: 24,
        unit: "rad",
    },
    GroupSpec {
        group: Group::JointSpeed,
        name: "joint_speed",
        rows: 24,
        unit: "rad/s",
    },
    GroupSpec {
        group: Group::Reach,
        name: "reach",
        rows: 4,
        unit: "m",
    },
    GroupSpec {
        group: Group::RobotRobot,
        name: "robot_robot",
        rows: 36,
        unit: "m",
    },
    GroupSpec {
        group: Group::RobotCage,
        name: "robot_cage",
        rows: 60,
        unit: "m",
    },
    GroupSpec {
        group: Group::RobotLamp,
        name: "robot_lamp",
        rows: 12,
        unit: "m",
    },
    GroupSpec {
        group: Group::NoShadow,
        name: "no_shadow",
        rows: 1,
        unit: "rad",
    },
];

/// Number of groups of the 161 per-sample rows.
pub const GROUPS: usize = LAYOUT.len();

/// The rows of the controller's path, counted apart from the thesis' 161 (docs/method.md §6.1):
/// per segment between two consecutive evaluated samples and per joint of both robots, the peak
/// |acceleration| and |jerk| of the quintic Hermite interpolation the controller runs through
/// them ([`crate::path_rows`]), against `[motion] max_acceleration` and `max_jerk`. Numbered
/// after the 161 ([`ALL_GROUP_RANGES`]); the shader does not evaluate them (the explorer judges
/// them on the CPU for the cells the shader finds feasible, [`crate::explore::gpu`]).
pub const PATH_LAYOUT: [GroupSpec; 2] = [
    GroupSpec {
        group: Group::JointAcceleration,
        name: "joint_acceleration",
        rows: 12,
        unit: "rad/s^2",
    },
    GroupSpec {
        group: Group::JointJerk,
        name: "joint_jerk",
        rows: 12,
        unit: "rad/s^3",
    },
];

/// Number of groups of the path rows.
pub const PATH_GROUPS: usize = PATH_LAYOUT.len();

/// Every group: the 161 rows' [`GROUPS`], then the path rows' [`PATH_GROUPS`].
pub const ALL_GROUPS: usize = GROUPS + PATH_GROUPS;

const fn all_layout() -> [GroupSpec; ALL_GROUPS] {
    let mut out = [LAYOUT[0]; ALL_GROUPS];
    let mut i = 0;
    while i < ALL_GROUPS {
        out[i] = if i < GROUPS { LAYOUT[i] } else { PATH_LAYOUT[i - GROUPS] };
        i += 1;
    }
    out
}

/// [`LAYOUT`] followed by [`PATH_LAYOUT`]: the group index of every summary array.
pub const ALL_LAYOUT: [GroupSpec; ALL_GROUPS] = all_layout();

const fn group_names() -> [&'static str; GROUPS] {
    let mut out = [""; GROUPS];
    let mut i = 0;
    while i < GROUPS {
        out[i] = LAYOUT[i].name;
        i += 1;
    }
    out
}

const fn group_ranges() -> [(usize, usize); GROUPS] {
    let mut out = [(0, 0); GROUPS];
    let mut i = 0;
    let mut a = 0;
    while i < GROUPS {
        out[i] = (a, a + LAYOUT[i].rows);
        a += LAYOUT[i].rows;
        i += 1;
    }
    out
}

/// Group names as used in CSV headers.
pub const GROUP_NAMES: [&str; GROUPS] = group_names();

/// Row ranges of the groups, end exclusive.
pub const GROUP_RANGES: [(usize, usize); GROUPS] = group_ranges();

/// Rows per sample.
pub const ROWS: usize = GROUP_RANGES[GROUPS - 1].1;

const fn all_group_names() -> [&'static str; ALL_GROUPS] {
    let mut out = [""; ALL_GROUPS];
    let mut i = 0;
    while i < ALL_GROUPS {
        out[i] = ALL_LAYOUT[i].name;
        i += 1;
    }
    out
}

const fn all_group_ranges() -> [(usize, usize); ALL_GROUPS] {
    let mut out = [(0, 0); ALL_GROUPS];
    let mut i = 0;
    let mut a = 0;
    while i < ALL_GROUPS {
        out[i] = (a, a + ALL_LAYOUT[i].rows);
        a += ALL_LAYOUT[i].rows;
        i += 1;
    }
    out
}

/// Names of every group, the 161 rows' then the path rows' (CSV headers, summaries).
pub const ALL_GROUP_NAMES: [&str; ALL_GROUPS] = all_group_names();

/// Row ranges of every group, end exclusive: the path rows are numbered `ROWS..ALL_ROWS`.
pub const ALL_GROUP_RANGES: [(usize, usize); ALL_GROUPS] = all_group_ranges();

/// Path rows per segment (acceleration and jerk of 12 joints).
pub const PATH_ROWS: usize = ALL_GROUP_RANGES[ALL_GROUPS - 1].1 - ROWS;

/// Every row number: the 161, then the path rows.
pub const ALL_ROWS: usize = ROWS + PATH_ROWS;

/// A row value for a message: four decimals, or three significant digits where four decimals
/// would print a violation smaller than 0.5 mm (or 0.0005 rad) as `0.0000` or `-0.0000`.
pub fn value_text(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || v.abs() >= 5e-4 {
        format!("{v:.4}")
    } else {
        format!("{v:.2e}")
    }
}

/// A row's g value as the surfaces print it (one convention everywhere: `g <= 0` is satisfied):
/// `g_max -0.0150 m (cage.floor.robot2.payload)`, the sign always written, the unit of the row's
/// group; an unknown name (no row) prints the value alone.
pub fn g_max_text(g: f64, row: &str) -> String {
    let unit = row_unit(row);
    let num = if g == 0.0 || !g.is_finite() || g.abs() >= 5e-4 {
        format!("{g:+.4}")
    } else {
        format!("{g:+.2e}")
    };
    match (unit.is_empty(), row.is_empty()) {
        (_, true) => format!("g_max {num}"),
        (true, false) => format!("g_max {num} ({row})"),
        (false, false) => format!("g_max {num} {unit} ({row})"),
    }
}

/// Group of row `i` (a path row's for `i >= ROWS`), an index into [`ALL_LAYOUT`].
pub fn group_of(i: usize) -> usize {
    ALL_GROUP_RANGES
        .iter()
        .position(|(a, b)| i >= *a && i < *b)
        .expect("row < ALL_ROWS")
}

/// Capsule names per robot, in order.
pub const CAPSULES: [&str; 6] = ["base", "turret", "upper_arm", "forearm", "wrist", "payload"];

/// The unit of the row named `row` (`m`, `rad`, `rad/s`, ...: its group's, [`ALL_LAYOUT`]) in
/// either lab numbering (a row has the same group in both); empty for a name that is no row.
pub fn row_unit(row: &str) -> &'static str {
    [Roles::BUILT_IN, Roles { camera: 2 }]
        .iter()
        .find_map(|&r| all_names(r).iter().position(|n| n == row))
        .map(|i| ALL_LAYOUT[group_of(i)].unit)
        .unwrap_or("")
}

/// The 161 row names, in row order (the thesis' order: the camera arm's rows first), each robot
/// named by its lab number (`roles`: `robot1` is the camera arm in the built-in cell; pair rows
/// name the camera arm first).
pub fn names(roles: Roles) -> Vec<String> {
    let lab = Robot::BOTH.map(|r| roles.number(r));
    let (c, m) = (lab[0], lab[1]);
    let mut v = Vec::with_capacity(ROWS);
    for r in lab {
        for j in 1..=6 {
            v.push(format!("robot{r}.joint{j}.upper"));
            v.push(format!("robot{r}.joint{j}.lower"));
        }
    }
    for r in lab {
        for j in 1..=6 {
            v.push(format!("robot{r}.joint{j}.speed_pos"));
            v.push(format!("robot{r}.joint{j}.speed_neg"));
        }
    }
    for r in lab {
        v.push(format!("robot{r}.reach.max"));
        v.push(format!("robot{r}.reach.min"));
    }
    for a in CAPSULES {
        for b in CAPSULES {
            v.push(format!("robots.robot{c}.{a}.robot{m}.{b}"));
        }
    }
    for r in lab {
        for c in &CAPSULES[1..] {
            for p in CAGE_PLANES {
                v.push(format!("cage.{p}.robot{r}.{c}"));
            }
        }
    }
    for r in lab {
        for c in CAPSULES {
            v.push(format!("lamp.robot{r}.{c}"));
        }
    }
    v.push("no_shadow.phase".into());
    v
}

/// The path row names, in row order (numbers `ROWS..ALL_ROWS`), by the lab numbers of `roles`.
pub fn path_names(roles: Roles) -> Vec<String> {
    let mut v = Vec::with_capacity(PATH_ROWS);
    for what in ["acceleration", "jerk"] {
        for r in Robot::BOTH.map(|r| roles.number(r)) {
            for j in 1..=6 {
                v.push(format!("robot{r}.joint{j}.{what}"));
            }
        }
    }
    v
}

/// Every row name: the 161 of [`names`], then the [`path_names`], by the lab numbers of
/// `roles`.
pub fn all_names(roles: Roles) -> Vec<String> {
    let mut v = names(roles);
    v.extend(path_names(roles));
    v
}

/// A capsule: segment `a`–`b` and radius [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    pub a: Vector3<f64>,
    pub b: Vector3<f64>,
    pub r: f64,
}

/// Below this squared length [m^2] a capsule's segment is a point in [`segment_distance_pre`].
pub const SEGMENT_EPS: f64 = 1e-18;

/// Distance between two segments (Ericson, Real-Time Collision Detection §5.1.9); continuous.
pub fn segment_distance(p1: &Vector3<f64>, q1: &Vector3<f64>, p2: &Vector3<f64>, q2: &Vector3<f64>) -> f64 {
    let (p1, p2) = (Vec3::from_na(p1), Vec3::from_na(p2));
    let d1 = Vec3::from_na(q1).sub(p1);
    let d2 = Vec3::from_na(q2).sub(p2);
    segment_distance_pre(p1, d1, d1.dot(d1), p2, d2, d2.dot(d2))
}

/// [`segment_distance`] with each segment given as start, direction `d = q - p` and `|d|^2`
/// (precomputed once per capsule when a capsule enters several pairs). Degenerate segments
/// (`|d|^2 <= SEGMENT_EPS`) are points; every branch is a mask, so lanes take their own.
#[inline(always)]
pub fn segment_distance_pre<T: Real>(p1: Vec3<T>, d1: Vec3<T>, a: T, p2: Vec3<T>, d2: Vec3<T>, e: T) -> T {
    let eps = T::splat(SEGMENT_EPS);
    let r = p1.sub(p2);
    let f = d2.dot(r);
    let (pa, pe) = (a.le(eps), e.le(eps));
    let both = pa & pe;
    let c = d1.dot(r);
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let s0 = T::select(denom.gt(eps), ((b * f - c * e) / denom).clamp(0.0, 1.0), T::zero());
    let t0 = (b * s0 + f) / e;
    let (lt, gt) = (t0.lt(T::zero()), t0.gt(T::splat(1.0)));
    let mut s = T::select(
        lt,
        (-c / a).clamp(0.0, 1.0),
        T::select(gt, ((b - c) / a).clamp(0.0, 1.0), s0),
    );
    let mut t = T::select(lt, T::zero(), T::select(gt, T::splat(1.0), t0));
    // (Lanes take the rare paths always, [`Real::BRANCH_FREE`]; the result is pinned,
    // [`Real::pin`]: both for 4-wide code.)
    if T::BRANCH_FREE || T::any(pa | pe) {
        // A point against a segment (or two points).
        s = T::select(pa, T::zero(), T::select(pe, (-c / a).clamp(0.0, 1.0), s));
        t = T::select(pa, (f / e).clamp(0.0, 1.0), T::select(pe, T::zero(), t));
    }
    let d = r.add(d1.scale(s)).sub(d2.scale(t)).norm();
    if T::BRANCH_FREE || T::any(both) {
        return T::select(both, r.norm(), d).pin();
    }
    d
}

/// A capsule over a [`Real`] with its direction and squared length precomputed.
#[derive(Debug, Clone, Copy)]
pub struct Cap<T> {
    pub a: Vec3<T>,
    pub b: Vec3<T>,
    d: Vec3<T>,
    dd: T,
    pub r: f64,
}

impl<T: Real> Cap<T> {
    #[inline(always)]
    pub fn new(a: Vec3<T>, b: Vec3<T>, r: f64) -> Self {
        let d = b.sub(a);
        Self {
            a,
            b,
            d,
            dd: d.dot(d),
            r,
        }
    }
    /// Surface distance to `o` (negative when they overlap).
    #[inline(always)]
    pub fn distance(&self, o: &Cap<T>) -> T {
        segment_distance_pre(self.a, self.d, self.dd, o.a, o.d, o.dd) - self.r - o.r
    }
    /// Bounding sphere: centre and radius (half-length plus radius).
    #[inline(always)]
    fn sphere(&self) -> (Vec3<T>, T) {
        (self.a.add(self.d.scale_f(0.5)), self.dd.sqrt() * 0.5 + self.r)
    }
}

/// One robot at one sample as its rows see it: joints, IVK speeds, reach (shoulder to the wrist
/// centre the flange target asks for) and the chain points of its capsules in the robot's base
/// frame (joint 1 origin, shoulder, elbow, wrist centre, flange).
#[derive(Debug, Clone, Copy)]
pub struct RobotRows<T> {
    pub q: [T; 6],
    pub qd: [T; 6],
    pub reach: T,
    pub points: [Vec3<T>; 5],
}

impl RobotRows<f64> {
    /// From a reference robot state.
    #[inline]
    pub fn of(st: &RobotState) -> Self {
        let f = &st.frames;
        let v = Vec3::from_na;
        RobotRows {
            q: st.q,
            qd: st.qd,
            reach: st.reach,
            points: [
                v(&f.joints[0].p),
                v(&f.joints[1].p),
                v(&f.joints[2].p),
                v(&f.wrist_centre()),
                v(&f.flange.p),
            ],
        }
    }
}

/// What the rows need of a scene pose: the camera centre, the target centre and the target's x
/// axis (the mockup capsule's axis), in F.
#[derive(Debug, Clone, Copy)]
pub struct SceneRows<T> {
    pub camera: Vec3<T>,
    pub target: Vec3<T>,
    pub target_x: Vec3<T>,
    /// The rail's offset from the facility's `rail.position` [m] (moves the rail robot's base;
    /// the same for every lane; non-zero only when the rail follows a curve).
    pub rail: f64,
}

impl SceneRows<f64> {
    pub fn of(s: &ScenePose) -> Self {
        SceneRows {
            camera: Vec3::from_na(&s.camera.p),
            target: Vec3::from_na(&s.target.p),
            target_x: Vec3::from_na(&s.target.r.column(0).into_owned()),
            rail: s.rail,
        }
    }
}

/// Fixed per-evaluation data derived from the facility (margins, radii, planes, lamp capsule).
#[derive(Debug, Clone)]
pub struct Evaluator {
    /// The arm and the facility at the setup: read them through [`Evaluator::arm`] and
    /// [`Evaluator::facility`] (or the leg model's methods).
    pub(crate) arm: Arm,
    pub(crate) fac: Facility,
    pub scale: f64,
    pub mounts: Mounts,
    pub planes: [(Vector3<f64>, f64); 6],
    pub lamp: Capsule,
    /// Joint limits with the angle margin applied: (lower + m, upper - m).
    pub q_lim: [(f64, f64); 6],
    /// Speed limits with the margin applied.
    pub v_lim: [f64; 6],
    /// Reach window with the margin applied: (r_min + m, r_max - m).
    pub reach_lim: (f64, f64),
    pub phase_min: f64,
    /// Mockup capsule in T: half-length along x and radius.
    pub mockup_half: f64,
    pub mockup_radius: f64,
    /// The Jacobian blocks of the cost ([`Facility::cost`]).
    pub blocks: Blocks,
}

/// The group index of `g` in the row layout.
#[inline(always)]
const fn gi(g: Group) -> usize {
    g.index()
}

impl Evaluator {
    /// Build for a facility (rail already resolved), a length scale and the leg's hemisphere.
    /// The library builds it through its leg model ([`crate::leg::LegModel`], once per leg or
    /// piece); tests and benches may build it directly.
    pub fn new(fac: &Facility, scale: f64, hemisphere: Hemisphere) -> Self {
        let arm = fac.arm();
        let m = &fac.margins;
        let mq = m.joint_angle_deg.to_radians();
        let mut q_lim = [(0.0, 0.0); 6];
        let mut v_lim = [0.0; 6];
        for (i, j) in arm.spec.joints.iter().enumerate() {
            q_lim[i] = (j.lower + mq, j.upper - mq);
            v_lim[i] = j.max_speed - m.joint_speed;
        }
        let (rmin, rmax) = arm.reach_bounds();
        let s = fac.lamp_axis();
        let pl = fac.lamp_position();
        let [a, b, c] = fac.mockup.semi_axes;
        let rad = b.max(c);
        Self {
            mounts: Mounts::new(fac, scale, hemisphere),
            planes: fac.cage.planes(),
            lamp: Capsule {
                a: pl,
                b: pl + s * fac.lamp.length,
                r: fac.lamp.radius,
            },
            q_lim,
            v_lim,
            reach_lim: (rmin + m.distance, rmax - m.distance),
            phase_min: m.phase_deg.to_radians(),
            mockup_half: (a - rad).max(0.0) * scale,
            mockup_radius: rad * scale,
            blocks: match fac.cost {
                CostKind::Linear => Blocks::Linear,
                CostKind::Angular => Blocks::Angular,
                CostKind::Both => Blocks::Both,
            },
            arm,
            fac: fac.clone(),
            scale,
        }
    }

    /// The facility at the setup (lamp pose and rail applied).
    pub fn facility(&self) -> &Facility {
        &self.fac
    }
    /// The arm of both robots (the facility's, [`Facility::arm`]).
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The six capsules of `robot` in F, from its chain points in its base frame
    /// ([`RobotRows::points`]) and the scene.
    #[inline(always)]
    pub fn caps<T: Real>(&self, robot: Robot, points: &[Vec3<T>; 5], s: &SceneRows<T>) -> [Cap<T>; 6] {
        let i = robot.index();
        let base_f64 = if i == self.mounts.rail_slot && s.rail != 0.0 {
            self.mounts.base_at_rail(s.rail)
        } else {
            self.mounts.base[i]
        };
        let base = Pose3::<T>::splat(&base_f64);
        let l = &self.fac.links;
        let o = Vec3::splat(&base_f64.p);
        // Element by element rather than `points.map(..)`: an array map or a closure over lanes
        // is not always inlined (and then runs outside the caller's target features).
        let [j1, sh, el, wc, fl] = [
            base.apply(points[0]),
            base.apply(points[1]),
            base.apply(points[2]),
            base.apply(points[3]),
            base.apply(points[4]),
        ];
        let payload = self.payload_cap(robot, fl, s);
        let top = Vec3::splat(&(base_f64.p + Vector3::new(0.0, 0.0, self.arm.geo.d1 - l.turret)));
        [
            Cap::new(o, top, l.base),
            Cap::new(j1, sh, l.turret),
            Cap::new(sh, el, l.upper_arm),
            Cap::new(el, wc, l.forearm),
            Cap::new(wc, fl, l.wrist),
            payload,
        ]
    }

    /// The payload capsule of `robot` in F from its flange point `fl` in F: the camera body
    /// (flange to lens, fixed radius) or the mockup (along T's x axis, scaled by dL).
    #[inline(always)]
    pub fn payload_cap<T: Real>(&self, robot: Robot, fl: Vec3<T>, s: &SceneRows<T>) -> Cap<T> {
        match robot {
            Robot::Camera => Cap::new(fl, s.camera, self.fac.camera_mount.body_radius),
            Robot::Mockup => {
                let h = s.target_x.scale_f(self.mockup_half);
                Cap::new(s.target.sub(h), s.target.add(h), self.mockup_radius)
            }
        }
    }

    /// The six capsules of `robot` in F.
    pub fn capsules(&self, robot: Robot, st: &RobotState, s: &ScenePose) -> [Capsule; 6] {
        self.caps(robot, &RobotRows::of(st).points, &SceneRows::of(s))
            .map(|c| Capsule {
                a: c.a.to_na(),
                b: c.b.to_na(),
                r: c.r,
            })
    }

    /// mu1 of one robot for the configured cost kind ([`crate::kernel::arm::mu1`]).
    pub fn mu1(&self, st: &RobotState) -> f64 {
        crate::kernel::arm::mu1(&joints3(&st.frames), self.blocks)
    }

    /// The two joint-angle rows of joint `j` (0-based) at angle `q` [rad]: upper, lower.
    #[inline(always)]
    pub fn joint_angle_rows<T: Real>(&self, j: usize, q: T) -> [T; 2] {
        [q - self.q_lim[j].1, T::splat(self.q_lim[j].0) - q]
    }

    /// A joint-speed row of joint `j` for the signed speed `v` [rad per facility second].
    #[inline(always)]
    pub fn speed_row<T: Real>(&self, j: usize, v: T) -> T {
        v - self.v_lim[j]
    }

    /// The no-shadow row at a sample of phase angle `phase` [rad].
    #[inline(always)]
    pub fn phase_row(&self, phase: f64) -> f64 {
        self.phase_min - phase
    }

    /// All 161 rows at one sample given the robots' states; returns the per-robot mu1 too.
    /// `chord` holds each robot's mean joint speed since the previous sample of its path
    /// (`(q_k - q_{k-1}) / dtau`, [`crate::verdict`]); the speed rows take the larger of it and
    /// the IVK speed, so a jump between samples cannot pass.
    pub fn rows(
        &self,
        s: &ScenePose,
        robots: &[RobotState; 2],
        phase: f64,
        chord: Option<&[[f64; 6]; 2]>,
        g: &mut [f64; ROWS],
    ) -> [f64; 2] {
        self.rows_with(s, robots, phase, chord, &mut ArraySink(g));
        [self.mu1(&robots[0]), self.mu1(&robots[1])]
    }

    /// The rows of [`Evaluator::rows`] handed to `sink` in row order ([`Evaluator::rows_generic`]
    /// in f64, behind the [`RowSink::GROUP_WORST`] reduction when the sink asks for it).
    pub fn rows_with<S: RowSink>(
        &self,
        s: &ScenePose,
        robots: &[RobotState; 2],
        phase: f64,
        chord: Option<&[[f64; 6]; 2]>,
        sink: &mut S,
    ) {
        let mut sink = GroupWorst::new(sink);
        let rr = [RobotRows::of(&robots[0]), RobotRows::of(&robots[1])];
        self.rows_generic(&SceneRows::of(s), &rr, phase, chord, &mut sink);
        sink.flush();
    }

    /// The one definition of every row's arithmetic, over a [`Real`], handed to `sink` in row
    /// order. A pruning sink ([`RowSink::PRUNES`]) is asked before each capsule distance for the
    /// value a row must reach to matter ([`RowSink::threshold`]); the bound is the
    /// bounding-sphere one, `dist(a, b) >= |c_a - c_b| - (h_a + r_a) - (h_b + r_b)` (centres
    /// `c`, half-lengths `h`), and a distance is computed when any lane may reach its threshold.
    /// A sink that reports [`RowSink::done`] stops the evaluation between groups.
    #[inline(always)]
    pub fn rows_generic<T: Real, S: RowSink<T>>(
        &self,
        s: &SceneRows<T>,
        robots: &[RobotRows<T>; 2],
        phase: f64,
        chord: Option<&[[T; 6]; 2]>,
        sink: &mut S,
    ) {
        let mut i = 0;
        for st in robots {
            for j in 0..6 {
                let [up, down] = self.joint_angle_rows(j, st.q[j]);
                sink.put(gi(Group::JointAngle), i, up);
                sink.put(gi(Group::JointAngle), i + 1, down);
                i += 2;
            }
        }
        debug_assert_eq!(i, GROUP_RANGES[gi(Group::JointSpeed)].0);
        for (r, st) in robots.iter().enumerate() {
            for j in 0..6 {
                let (up, down) = match chord {
                    Some(c) => (st.qd[j].max(c[r][j]), (-st.qd[j]).max(-c[r][j])),
                    None => (st.qd[j], -st.qd[j]),
                };
                sink.put(gi(Group::JointSpeed), i, self.speed_row(j, up));
                sink.put(gi(Group::JointSpeed), i + 1, self.speed_row(j, down));
                i += 2;
            }
        }
        for st in robots {
            sink.put(gi(Group::Reach), i, st.reach - self.reach_lim.1);
            sink.put(gi(Group::Reach), i + 1, T::splat(self.reach_lim.0) - st.reach);
            i += 2;
        }
        if sink.done() {
            return;
        }
        let [ra, rb] = Robot::BOTH;
        let caps = [
            self.caps(ra, &robots[ra.index()].points, s),
            self.caps(rb, &robots[rb.index()].points, s),
        ];
        let lamp = Cap::new(Vec3::splat(&self.lamp.a), Vec3::splat(&self.lamp.b), self.lamp.r);
        let mr = self.fac.margins.robot;
        let md = self.fac.margins.distance;
        // Bounding spheres, only for a pruning sink.
        let spheres = if S::PRUNES {
            [spheres(&caps[0]), spheres(&caps[1])]
        } else {
            [[(Vec3::zero(), T::zero()); 6]; 2]
        };
        let lamp_sphere = lamp.sphere();
        // A group's threshold changes only with a put into the sink: asked once, then after each.
        let g = gi(Group::RobotRobot);
        let mut thr = prune_threshold(sink, g);
        for (ia, a) in caps[0].iter().enumerate() {
            for (ib, b) in caps[1].iter().enumerate() {
                if !S::PRUNES || can_reach(mr, &spheres[0][ia], &spheres[1][ib], thr) {
                    sink.put(g, i, T::splat(mr) - a.distance(b));
                    thr = prune_threshold(sink, g);
                }
                i += 1;
            }
        }
        if sink.done() {
            return;
        }
        for cs in &caps {
            for c in &cs[1..] {
                for (n, off) in &self.planes {
                    let n = Vec3::splat(n);
                    let sd = (n.dot(c.a) - *off).min(n.dot(c.b) - *off);
                    sink.put(gi(Group::RobotCage), i, T::splat(c.r + md) - sd);
                    i += 1;
                }
            }
        }
        if sink.done() {
            return;
        }
        let g = gi(Group::RobotLamp);
        let mut thr = prune_threshold(sink, g);
        for (r, cs) in caps.iter().enumerate() {
            for (ic, c) in cs.iter().enumerate() {
                if !S::PRUNES || can_reach(md, &spheres[r][ic], &lamp_sphere, thr) {
                    sink.put(g, i, T::splat(md) - c.distance(&lamp));
                    thr = prune_threshold(sink, g);
                }
                i += 1;
            }
        }
        sink.put(gi(Group::NoShadow), i, T::splat(self.phase_row(phase)));
        debug_assert_eq!(i + 1, ROWS);
    }
}

/// The sink's [`RowSink::threshold`] for `group`, asked only of a pruning sink.
#[inline(always)]
fn prune_threshold<T: Real, S: RowSink<T>>(sink: &S, group: usize) -> T {
    if S::PRUNES {
        sink.threshold(group)
    } else {
        T::splat(f64::NEG_INFINITY)
    }
}

/// The bounding spheres of six capsules ([`Cap::sphere`]), element by element (see
/// [`Evaluator::caps`]).
#[inline(always)]
fn spheres<T: Real>(c: &[Cap<T>; 6]) -> [(Vec3<T>, T); 6] {
    [
        c[0].sphere(),
        c[1].sphere(),
        c[2].sphere(),
        c[3].sphere(),
        c[4].sphere(),
        c[5].sphere(),
    ]
}

/// Whether `m - dist(a, b)` can reach the sink's threshold `thr` in any lane, from the bounding
/// spheres `(centre, radius)` (a lower bound of the distance): `m - (|c_a - c_b| - s_a - s_b) >=
/// thr`, compared squared.
#[inline(always)]
fn can_reach<T: Real>(m: f64, a: &(Vec3<T>, T), b: &(Vec3<T>, T), thr: T) -> bool {
    let r = a.1 + m + b.1 - thr;
    T::any(!(r.lt(T::zero()) | a.0.sub(b.0).norm_squared().gt(r * r)))
}

/// Where [`Evaluator::rows_generic`] puts its rows (`T`: `f64`, or the lanes).
pub trait RowSink<T: Real = f64> {
    /// Whether the sink may skip rows ([`RowSink::threshold`] is asked only then).
    const PRUNES: bool = false;
    /// Whether the sink needs only each group's worst row: [`Evaluator::rows_with`] then reduces
    /// every group of a call itself and puts once per group, the worst value after
    /// [`sanitize`] at the lowest row reaching it (what a sink keeping per-group maxima with `>`
    /// and the first row reaching them sees from every row). It also raises the threshold of a
    /// group to the group's worst so far, which such a sink must accept.
    const GROUP_WORST: bool = false;
    /// Row `row` of group `group` has value `v` (as computed: NaN kept).
    fn put(&mut self, group: usize, row: usize, v: T);
    /// The value a row of `group` must reach to change what the sink keeps (rows bounded
    /// strictly below it may be skipped; NaN or -inf: none may). It may change only with a
    /// [`RowSink::put`]: [`Evaluator::rows_generic`] asks it once per group and again after each
    /// put.
    #[inline]
    fn threshold(&self, _group: usize) -> T {
        T::splat(f64::NEG_INFINITY)
    }
    /// The sink has what it needs: the remaining groups of this sample may be skipped.
    #[inline]
    fn done(&mut self) -> bool {
        false
    }
}

/// The per-group reduction of [`RowSink::GROUP_WORST`] in front of a sink (a plain pass-through
/// for the others). Rows arrive in group order; the worst of a group is put when the next group
/// starts, before [`RowSink::done`] is asked and at the end ([`GroupWorst::flush`]).
struct GroupWorst<'a, S: RowSink> {
    inner: &'a mut S,
    group: usize,
    row: usize,
    v: f64,
    any: bool,
}

impl<'a, S: RowSink> GroupWorst<'a, S> {
    fn new(inner: &'a mut S) -> Self {
        Self {
            inner,
            group: 0,
            row: 0,
            v: f64::NEG_INFINITY,
            any: false,
        }
    }
    #[inline]
    fn flush(&mut self) {
        if S::GROUP_WORST && self.any {
            self.inner.put(self.group, self.row, self.v);
            self.any = false;
        }
    }
}

impl<S: RowSink> RowSink for GroupWorst<'_, S> {
    const PRUNES: bool = S::PRUNES;
    #[inline]
    fn put(&mut self, group: usize, row: usize, v: f64) {
        if !S::GROUP_WORST {
            return self.inner.put(group, row, v);
        }
        if group != self.group {
            self.flush();
            self.group = group;
        }
        let v = sanitize(v);
        if !self.any || v > self.v {
            self.v = v;
            self.row = row;
            self.any = true;
        }
    }
    #[inline]
    fn threshold(&self, group: usize) -> f64 {
        let t = self.inner.threshold(group);
        if S::GROUP_WORST && self.any && group == self.group {
            t.max(self.v)
        } else {
            t
        }
    }
    #[inline]
    fn done(&mut self) -> bool {
        self.flush();
        self.inner.done()
    }
}

/// The sink that keeps every row.
pub struct ArraySink<'a>(pub &'a mut [f64; ROWS]);

impl RowSink for ArraySink<'_> {
    #[inline]
    fn put(&mut self, _group: usize, row: usize, v: f64) {
        self.0[row] = v;
    }
}

/// The value a NaN row takes in every reduction (CPU and shader): violated, and finite in f32
/// and in JSON.
pub const NAN_VIOLATION: f64 = 1e30;

/// A row value as the reductions see it: NaN counts as violated ([`NAN_VIOLATION`]).
#[inline(always)]
pub fn sanitize(v: f64) -> f64 {
    if v.is_nan() {
        NAN_VIOLATION
    } else {
        v
    }
}

/// Worst value per group, overall worst, infeasible sample count and cost for one x over a leg.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CellSummary {
    /// Worst value per group of [`ALL_LAYOUT`] (the path groups NaN where they were not
    /// judged: a cell the shader refused, [`crate::explore::gpu`]).
    pub group_max: [f64; ALL_GROUPS],
    pub g_max: f64,
    /// Row index of the overall worst value (a path row's, `>= ROWS`, when that is the worst:
    /// [`all_names`]) and the sample where it occurs (a path row's: the segment's end).
    pub worst_row: usize,
    pub worst_sample: usize,
    pub infeasible_samples: u32,
    pub cost: f64,
}

impl CellSummary {
    /// The summary of no samples: every maximum at -inf, nothing infeasible, zero cost.
    pub fn empty() -> Self {
        Self {
            group_max: [f64::NEG_INFINITY; ALL_GROUPS],
            g_max: f64::NEG_INFINITY,
            worst_row: 0,
            worst_sample: 0,
            infeasible_samples: 0,
            cost: 0.0,
        }
    }

    pub fn feasible(&self) -> bool {
        self.g_max <= 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_violations_are_not_printed_as_zero() {
        assert_eq!(value_text(3.2e-5), "3.20e-5");
        assert_eq!(value_text(-4.0e-7), "-4.00e-7");
        assert_eq!(value_text(0.0123456), "0.0123");
        assert_eq!(value_text(-0.08), "-0.0800");
        assert_eq!(value_text(0.0), "0.0000");
    }

    /// Every row handed on one by one, without the per-group reduction.
    struct PerRow<'a>(&'a mut crate::verdict::Reducer);

    impl RowSink for PerRow<'_> {
        fn put(&mut self, group: usize, row: usize, v: f64) {
            self.0.put(group, row, v);
        }
    }

    /// The per-group reduction in front of the summary reducer gives the summary of every row
    /// put one by one: random rows in group order over many samples, drawn from few values
    /// (ties), with NaN and infinities, in both reductions.
    #[test]
    fn the_group_worst_reduction_keeps_the_summary() {
        use crate::verdict::{Reducer, Reduction};
        let mut rng = crate::rng::XorShift64::new(3);
        let values = [
            -0.5,
            -0.1,
            0.0,
            0.2,
            0.2,
            f64::NAN,
            f64::NEG_INFINITY,
            f64::INFINITY,
            -0.1,
        ];
        for case in 0..2000 {
            let mode = if case % 2 == 0 {
                Reduction::Full
            } else {
                Reduction::Verdict
            };
            let (mut a, mut b) = (Reducer::new(mode), Reducer::new(mode));
            for k in 0..1 + case % 7 {
                a.begin_sample(k);
                b.begin_sample(k);
                let mut ga = GroupWorst::new(&mut a);
                let mut row = 0;
                for group in 0..GROUPS {
                    for _ in 0..(rng.next_f64() * 5.0) as usize {
                        let v = values[(rng.next_f64() * values.len() as f64) as usize % values.len()];
                        ga.put(group, row, v);
                        PerRow(&mut b).put(group, row, v);
                        row += 1;
                    }
                }
                ga.flush();
                a.end_sample(Some([1.0, 2.0]));
                b.end_sample(Some([1.0, 2.0]));
            }
            let (sa, sb) = (a.finish(), b.finish());
            assert_eq!(format!("{sa:?}"), format!("{sb:?}"), "case {case}");
        }
    }

    #[test]
    fn names_follow_the_lab_numbers() {
        // With the camera on robot 2 every name is the built-in one with robot1 and robot2
        // swapped, row by row (the rows stay in role order).
        let swap = |n: &str| {
            n.replace("robot1", "\u{0}")
                .replace("robot2", "robot1")
                .replace('\u{0}', "robot2")
        };
        let (b, s) = (all_names(Roles::BUILT_IN), all_names(Roles { camera: 2 }));
        assert_eq!(b.len(), ALL_ROWS);
        for (x, y) in b.iter().zip(&s) {
            assert_eq!(&swap(x), y);
        }
        assert_eq!(s[0], "robot2.joint1.upper");
        assert!(s.contains(&"robots.robot2.payload.robot1.payload".to_string()));
        assert_eq!(row_unit("robots.robot2.turret.robot1.wrist"), "m");
        assert_eq!(row_unit("robot3.joint1.upper"), "");
    }

    #[test]
    fn there_are_161_unique_names() {
        let n = names(Roles::BUILT_IN);
        assert_eq!(n.len(), ROWS);
        let set: std::collections::HashSet<_> = n.iter().collect();
        assert_eq!(set.len(), ROWS);
        for (g, (a, b)) in GROUP_RANGES.iter().enumerate() {
            assert_eq!(group_of(*a), g);
            assert_eq!(group_of(b - 1), g);
        }
        assert_eq!(GROUP_RANGES[GROUPS - 1].1, ROWS);
    }

    #[test]
    fn segment_distance_against_brute_force() {
        let mut rng = crate::rng::XorShift64::new(12345);
        let mut rnd = || rng.uniform(-1.0, 1.0);
        for _ in 0..300 {
            let p: Vec<Vector3<f64>> = (0..4).map(|_| Vector3::new(rnd(), rnd(), rnd())).collect();
            let d = segment_distance(&p[0], &p[1], &p[2], &p[3]);
            let mut best = f64::INFINITY;
            let n = 200;
            for i in 0..=n {
                let a = p[0] + (p[1] - p[0]) * (i as f64 / n as f64);
                // exact distance from a point to the second segment
                let ab = p[3] - p[2];
                let t = ((a - p[2]).dot(&ab) / ab.dot(&ab)).clamp(0.0, 1.0);
                best = best.min((a - (p[2] + ab * t)).norm());
            }
            assert!(d <= best + 1e-12, "analytic {d} > sampled {best}");
            assert!(best - d < 2e-2, "analytic {d} far below sampled {best}");
        }
        // parallel segments
        let d = segment_distance(
            &Vector3::zeros(),
            &Vector3::x(),
            &Vector3::new(0.5, 1.0, 0.0),
            &Vector3::new(2.0, 1.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-15);
    }
}
