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
use crate::kinematics::{manipulability_of, Arm};
use crate::mapping::{Mounts, RobotState, ScenePose};
use crate::roles::Hemisphere;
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

/// Number of groups.
pub const GROUPS: usize = LAYOUT.len();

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

/// Group of row `i`.
pub fn group_of(i: usize) -> usize {
    GROUP_RANGES
        .iter()
        .position(|(a, b)| i >= *a && i < *b)
        .expect("row < 161")
}

/// Capsule names per robot, in order.
pub const CAPSULES: [&str; 6] = ["base", "turret", "upper_arm", "forearm", "wrist", "payload"];

/// The 161 row names, in row order.
pub fn names() -> Vec<String> {
    let mut v = Vec::with_capacity(ROWS);
    for r in 1..=2 {
        for j in 1..=6 {
            v.push(format!("robot{r}.joint{j}.upper"));
            v.push(format!("robot{r}.joint{j}.lower"));
        }
    }
    for r in 1..=2 {
        for j in 1..=6 {
            v.push(format!("robot{r}.joint{j}.speed_pos"));
            v.push(format!("robot{r}.joint{j}.speed_neg"));
        }
    }
    for r in 1..=2 {
        v.push(format!("robot{r}.reach.max"));
        v.push(format!("robot{r}.reach.min"));
    }
    for a in CAPSULES {
        for b in CAPSULES {
            v.push(format!("robots.robot1.{a}.robot2.{b}"));
        }
    }
    for r in 1..=2 {
        for c in &CAPSULES[1..] {
            for p in CAGE_PLANES {
                v.push(format!("cage.{p}.robot{r}.{c}"));
            }
        }
    }
    for r in 1..=2 {
        for c in CAPSULES {
            v.push(format!("lamp.robot{r}.{c}"));
        }
    }
    v.push("no_shadow.phase".into());
    v
}

/// A capsule: segment `a`–`b` and radius [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    pub a: Vector3<f64>,
    pub b: Vector3<f64>,
    pub r: f64,
}

/// Distance between two segments (Ericson, Real-Time Collision Detection §5.1.9); continuous.
pub fn segment_distance(p1: &Vector3<f64>, q1: &Vector3<f64>, p2: &Vector3<f64>, q2: &Vector3<f64>) -> f64 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    segment_distance_pre(p1, &d1, d1.dot(&d1), p2, &d2, d2.dot(&d2))
}

/// [`segment_distance`] with each segment given as start, direction `d = q - p` and `|d|^2`
/// (precomputed once per capsule when a capsule enters several pairs).
#[inline]
pub fn segment_distance_pre(
    p1: &Vector3<f64>,
    d1: &Vector3<f64>,
    a: f64,
    p2: &Vector3<f64>,
    d2: &Vector3<f64>,
    e: f64,
) -> f64 {
    let r = p1 - p2;
    let f = d2.dot(&r);
    const EPS: f64 = 1e-18;
    let (s, t);
    if a <= EPS && e <= EPS {
        return r.norm();
    }
    if a <= EPS {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > EPS {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    (r + d1 * s - d2 * t).norm()
}

/// A capsule with its direction and squared length precomputed.
#[derive(Debug, Clone, Copy)]
struct PreCapsule {
    a: Vector3<f64>,
    d: Vector3<f64>,
    dd: f64,
    r: f64,
}

impl PreCapsule {
    fn new(c: &Capsule) -> Self {
        let d = c.b - c.a;
        Self {
            a: c.a,
            d,
            dd: d.dot(&d),
            r: c.r,
        }
    }
    fn distance(&self, o: &PreCapsule) -> f64 {
        segment_distance_pre(&self.a, &self.d, self.dd, &o.a, &o.d, o.dd) - self.r - o.r
    }
}

/// Fixed per-evaluation data derived from the facility (margins, radii, planes, lamp capsule).
#[derive(Debug, Clone)]
pub struct Evaluator {
    pub arm: Arm,
    pub fac: Facility,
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
}

impl Evaluator {
    /// Build for a facility (rail already resolved), a length scale and the leg's hemisphere.
    pub fn new(fac: &Facility, scale: f64, hemisphere: Hemisphere) -> Self {
        let arm = Arm::gp12();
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
            arm,
            fac: fac.clone(),
            scale,
        }
    }

    /// The six capsules of robot `i` (0 or 1) in F.
    pub fn capsules(&self, i: usize, st: &RobotState, s: &ScenePose) -> [Capsule; 6] {
        let base = &self.mounts.base[i];
        let f = &st.frames;
        let l = &self.fac.links;
        let to_f = |p: &Vector3<f64>| base.apply(p);
        let o = base.p;
        let j1 = to_f(&f.joints[0].p);
        let sh = to_f(&f.joints[1].p);
        let el = to_f(&f.joints[2].p);
        let wc = to_f(&f.wrist_centre());
        let fl = to_f(&f.flange.p);
        let payload = if i == 0 {
            Capsule {
                a: fl,
                b: s.camera.p,
                r: self.fac.camera_mount.body_radius,
            }
        } else {
            let x = s.target.r.column(0).into_owned();
            Capsule {
                a: s.target.p - x * self.mockup_half,
                b: s.target.p + x * self.mockup_half,
                r: self.mockup_radius,
            }
        };
        [
            Capsule {
                a: o,
                b: o + Vector3::new(0.0, 0.0, self.arm.geo.d1 - l.turret),
                r: l.base,
            },
            Capsule {
                a: j1,
                b: sh,
                r: l.turret,
            },
            Capsule {
                a: sh,
                b: el,
                r: l.upper_arm,
            },
            Capsule {
                a: el,
                b: wc,
                r: l.forearm,
            },
            Capsule {
                a: wc,
                b: fl,
                r: l.wrist,
            },
            payload,
        ]
    }

    /// mu1 of one robot for the configured cost kind.
    pub fn mu1(&self, st: &RobotState) -> f64 {
        // Only the block the cost needs (the same arithmetic as `kinematics::manipulability`).
        let j = self.arm.jacobian_of(&st.frames);
        let linear = || {
            let b = j.fixed_rows::<3>(0);
            manipulability_of(&(b * b.transpose())).mu1
        };
        let angular = || {
            let b = j.fixed_rows::<3>(3);
            manipulability_of(&(b * b.transpose())).mu1
        };
        match self.fac.cost {
            CostKind::Linear => linear(),
            CostKind::Angular => angular(),
            CostKind::Both => 0.5 * (linear() + angular()),
        }
    }

    /// The two joint-angle rows of joint `j` (0-based) at angle `q` [rad]: upper, lower.
    #[inline]
    pub fn joint_angle_rows(&self, j: usize, q: f64) -> [f64; 2] {
        [q - self.q_lim[j].1, self.q_lim[j].0 - q]
    }

    /// A joint-speed row of joint `j` for the signed speed `v` [rad per facility second].
    #[inline]
    pub fn speed_row(&self, j: usize, v: f64) -> f64 {
        v - self.v_lim[j]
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

    /// The rows of [`Evaluator::rows`] handed to `sink` in row order (the one definition of every
    /// row's arithmetic). A pruning sink ([`RowSink::PRUNES`]) is asked before each capsule
    /// distance for the value a row must reach to matter ([`RowSink::threshold`]); the bound is the bounding-sphere
    /// one, `dist(a, b) >= |c_a - c_b| - (h_a + r_a) - (h_b + r_b)` (centres `c`, half-lengths
    /// `h`). A sink that reports [`RowSink::done`] stops the evaluation between groups.
    pub fn rows_with<S: RowSink>(
        &self,
        s: &ScenePose,
        robots: &[RobotState; 2],
        phase: f64,
        chord: Option<&[[f64; 6]; 2]>,
        sink: &mut S,
    ) {
        let mut sink = GroupWorst::new(sink);
        self.rows_into(s, robots, phase, chord, &mut sink);
        sink.flush();
    }

    fn rows_into<S: RowSink>(
        &self,
        s: &ScenePose,
        robots: &[RobotState; 2],
        phase: f64,
        chord: Option<&[[f64; 6]; 2]>,
        sink: &mut GroupWorst<'_, S>,
    ) {
        let mut i = 0;
        for st in robots {
            for j in 0..6 {
                let [up, down] = self.joint_angle_rows(j, st.q[j]);
                sink.put(0, i, up);
                sink.put(0, i + 1, down);
                i += 2;
            }
        }
        debug_assert_eq!(i, GROUP_RANGES[1].0);
        for (r, st) in robots.iter().enumerate() {
            for j in 0..6 {
                let (up, down) = match chord {
                    Some(c) => (st.qd[j].max(c[r][j]), (-st.qd[j]).max(-c[r][j])),
                    None => (st.qd[j], -st.qd[j]),
                };
                sink.put(1, i, self.speed_row(j, up));
                sink.put(1, i + 1, self.speed_row(j, down));
                i += 2;
            }
        }
        for st in robots {
            sink.put(2, i, st.reach - self.reach_lim.1);
            sink.put(2, i + 1, self.reach_lim.0 - st.reach);
            i += 2;
        }
        if sink.done() {
            return;
        }
        let caps = [self.capsules(0, &robots[0], s), self.capsules(1, &robots[1], s)];
        let pre = [
            caps[0].map(|c| PreCapsule::new(&c)),
            caps[1].map(|c| PreCapsule::new(&c)),
        ];
        let lamp = PreCapsule::new(&self.lamp);
        let mr = self.fac.margins.robot;
        let md = self.fac.margins.distance;
        // Bounding spheres (centre, half-length + radius), only for a pruning sink.
        let sphere = |c: &PreCapsule| (c.a + c.d * 0.5, 0.5 * c.dd.sqrt() + c.r);
        let spheres = if S::PRUNES {
            [pre[0].map(|c| sphere(&c)), pre[1].map(|c| sphere(&c))]
        } else {
            [[(Vector3::zeros(), 0.0); 6]; 2]
        };
        let lamp_sphere = sphere(&lamp);
        // Whether `m - dist(a, b)` can reach the sink's threshold `thr`, from the spheres (a
        // lower bound of the distance): `m - (|c_a - c_b| - s_a - s_b) >= thr`, compared squared.
        let can_reach = |m: f64, a: &(Vector3<f64>, f64), b: &(Vector3<f64>, f64), thr: f64| {
            let r = m + a.1 + b.1 - thr;
            !(r < 0.0 || (a.0 - b.0).norm_squared() > r * r)
        };
        for (ia, a) in pre[0].iter().enumerate() {
            for (ib, b) in pre[1].iter().enumerate() {
                if !S::PRUNES || can_reach(mr, &spheres[0][ia], &spheres[1][ib], sink.threshold(3)) {
                    sink.put(3, i, mr - a.distance(b));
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
                    let sd = (n.dot(&c.a) - off).min(n.dot(&c.b) - off);
                    sink.put(4, i, c.r + md - sd);
                    i += 1;
                }
            }
        }
        if sink.done() {
            return;
        }
        for (r, cs) in pre.iter().enumerate() {
            for (ic, c) in cs.iter().enumerate() {
                if !S::PRUNES || can_reach(md, &spheres[r][ic], &lamp_sphere, sink.threshold(5)) {
                    sink.put(5, i, md - c.distance(&lamp));
                }
                i += 1;
            }
        }
        sink.put(6, i, self.phase_min - phase);
        debug_assert_eq!(i + 1, ROWS);
    }
}

/// Where [`Evaluator::rows_with`] puts its rows.
pub trait RowSink {
    /// Whether the sink may skip rows ([`RowSink::threshold`] is asked only then).
    const PRUNES: bool = false;
    /// Whether the sink needs only each group's worst row: [`Evaluator::rows_with`] then reduces
    /// every group of a call itself and puts once per group, the worst value after
    /// [`crate::verdict::sanitize`] at the lowest row reaching it (what a sink keeping
    /// per-group maxima with `>` and the first row reaching them sees from every row). It also
    /// raises the threshold of a group to the group's worst so far, which such a sink must accept.
    const GROUP_WORST: bool = false;
    /// Row `row` of group `group` has value `v` (as computed: NaN kept).
    fn put(&mut self, group: usize, row: usize, v: f64);
    /// The value a row of `group` must reach to change what the sink keeps (rows bounded
    /// strictly below it may be skipped; NaN or -inf: none may).
    #[inline]
    fn threshold(&self, _group: usize) -> f64 {
        f64::NEG_INFINITY
    }
    /// The sink has what it needs: the remaining groups of this sample may be skipped.
    #[inline]
    fn done(&self) -> bool {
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
    fn put(&mut self, group: usize, row: usize, v: f64) {
        if !S::GROUP_WORST {
            return self.inner.put(group, row, v);
        }
        if group != self.group {
            self.flush();
            self.group = group;
        }
        let v = crate::verdict::sanitize(v);
        if !self.any || v > self.v {
            self.v = v;
            self.row = row;
            self.any = true;
        }
    }
    #[inline]
    fn flush(&mut self) {
        if S::GROUP_WORST && self.any {
            self.inner.put(self.group, self.row, self.v);
            self.any = false;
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

/// Worst value per group, overall worst, infeasible sample count and cost for one x over a leg.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CellSummary {
    pub group_max: [f64; GROUPS],
    pub g_max: f64,
    /// Row index of the overall worst value and the sample where it occurs.
    pub worst_row: usize,
    pub worst_sample: usize,
    pub infeasible_samples: u32,
    pub cost: f64,
}

impl CellSummary {
    /// The summary of no samples: every maximum at -inf, nothing infeasible, zero cost.
    pub fn empty() -> Self {
        Self {
            group_max: [f64::NEG_INFINITY; GROUPS],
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
    fn there_are_161_unique_names() {
        let n = names();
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
