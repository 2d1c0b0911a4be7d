//! Lane-parallel walk: the verdict of [`crate::verdict`] for [`LANES`] cells at once, one cell
//! per SIMD lane ([`crate::lanes`]). Each lane reads its own scene poses, so a pack may hold
//! cells of several (x1, x2) groups ([`crate::explore::fast`] packs full summaries across
//! groups, classification along x3 within a group); a lane's values depend on its own cell
//! alone.
//!
//! The math is the kernel's, the same code as the `f64` reference instantiated over
//! [`crate::lanes::V`]: [`crate::kernel::arm`] (IK, the path step, FK, IVK, mu1) and
//! [`Evaluator::rows_generic`] (capsules and the 161 rows). What is here is lane-only control:
//! the packing of the flange targets, both wrist starts with their 2 pi multiples and the key
//! `(max(angle, chord), angle)` per lane, the reductions ([`Mode::Verdict`]: the verdict and a
//! feasible cell's cost, stopping at the first violation; [`Mode::Full`]: the whole
//! [`CellSummary`]) and the hand-back. Values agree with the reference to rounding (the
//! transcendentals are the lanes' own, within a few ulp of libm), so:
//! * a lane any of whose sample maxima (or whose worst row) lies within [`SIMD_TOLERANCE`] of 0
//!   is re-evaluated by the scalar reference ([`Outcome::Scalar`]): the verdict and the count of
//!   infeasible samples are the reference's on every cell;
//! * so is a lane at any discrete decision the rounding could tip ([`crate::kernel::arm::NEAR`]):
//!   a wrist or shoulder singularity, an unwrap or branch near-tie, a start-key or 2 pi-multiple
//!   near-tie, a principal value near ±pi at the first sample, a degenerate capsule, a NaN (or
//!   infinite) row, and (full summaries) two rows within [`TIE_TOLERANCE`] of the worst, where
//!   the worst row and sample could change;
//! * a decided lane's summary (group maxima, worst row and sample, cost) is the reference's to
//!   rounding (held by the parity tests, which report the worst difference).
//!
//! Units and frames as in [`crate::verdict`] (rad, rad per facility second, m; robot base frames
//! for the kinematics, F for the rows). Needs an arm whose joints turn about principal axes (the
//! GP12); [`walkable`] says whether this evaluator qualifies. [`classify_pack`] and
//! [`summarize_pack`] run an AVX2 build where the CPU has it ([`uses_avx2`]) and the plain (SSE2)
//! build otherwise, with the same results.

use crate::constraints::{group_of, CellSummary, Evaluator, RobotRows, RowSink, SceneRows, GROUPS, ROWS};
use crate::kernel::arm::{self, Elbow, Shoulder, WristBranch, NEAR};
use crate::kernel::{Mat3, Vec3};
use crate::kinematics::Joints;
use crate::lanes::{select, LANES, M, V};
use crate::mapping::{LegData, ScenePose};
use crate::path_rows::{knot_spacing, path_rows, reserve, ReserveInput, Reserved};
use crate::verdict::best_multiple;
use std::f64::consts::PI;

/// Rows within this of 0 [m, rad] are re-evaluated by the scalar reference: far above the lanes'
/// rounding against the reference (about 1e-15 on the demo legs, reported by the parity tests).
pub const SIMD_TOLERANCE: f64 = 1e-7;

/// Path rows ([`crate::path_rows`]) within this of 0, or of the cell's worst, go to the scalar
/// reference [rad/s^2, rad/s^3]. They are accelerations and jerks by finite differences of the
/// IVK speeds over samples `h` apart, so the lanes' rounding of those speeds (which near a
/// singular pose the IVK amplifies, as it does the cost's) reaches them divided by `h` to `h^3`:
/// about 2e-4 at worst on the demo legs' infeasible near-singular cells (the parity tests report
/// it), 1e-12 on feasible ones.
pub const PATH_TOLERANCE: f64 = 1e-2;

/// Two rows whose values differ by less than this [m, rad] may swap places as the worst under
/// the lanes' rounding: a full summary whose worst is such a near-tie goes to the reference.
pub const TIE_TOLERANCE: f64 = 1e-12;

/// What the lanes decided for one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The verdict and, for a feasible cell (or any cell of a full summary), its summary to
    /// rounding; for an infeasible cell of a verdict-only walk one violated row as found
    /// (`g_max > SIMD_TOLERANCE`, `infeasible_samples = 1`, cost NaN).
    Decided(CellSummary),
    /// Inside the tolerance or at a near-tie: evaluate with the scalar reference.
    Scalar,
}

/// What a lane walk computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The verdict and a feasible cell's cost ([`crate::verdict::Reduction::Verdict`]).
    Verdict,
    /// The whole summary ([`crate::verdict::Reduction::Full`]).
    Full,
}

/// Whether the lane walk applies to this evaluator (every joint about a principal axis).
pub fn walkable(ev: &Evaluator) -> bool {
    ev.arm.principal_axes().is_some()
}

/// Per-lane reduction of the rows (the lanes' [`crate::verdict::Reducer`]): per-group maxima,
/// the worst row and where, the sample's worst, the count of infeasible samples, NaN seen, and
/// the lanes to hand back. Rows arrive in group order; each row updates only its group's worst
/// in this sample (and the row reaching it first), and a group is folded into the summary when
/// the next begins ([`Red::fold`]): in row order with `>`, as the reference's reduction does
/// row by row. Inactive lanes ask for nothing (an infinite threshold).
struct Red {
    group_max: [V; GROUPS],
    g_max: V,
    worst_row: V,
    worst_sample: V,
    sample_max: V,
    infeasible: V,
    tie: M,
    active: M,
    sample: f64,
    full: bool,
    /// The group being reduced, its worst in this sample and the row reaching it first.
    group: usize,
    gs: V,
    gr: V,
}

impl Red {
    #[inline(always)]
    fn new(active: M, full: bool) -> Red {
        Red {
            group_max: [V::splat(f64::NEG_INFINITY); GROUPS],
            g_max: V::splat(f64::NEG_INFINITY),
            worst_row: V::zero(),
            worst_sample: V::zero(),
            sample_max: V::splat(f64::NEG_INFINITY),
            infeasible: V::zero(),
            tie: M::splat(false),
            active,
            sample: 0.0,
            full,
            group: 0,
            gs: V::splat(f64::NEG_INFINITY),
            gr: V::zero(),
        }
    }
    #[inline(always)]
    fn begin_sample(&mut self, k: usize) {
        self.sample = k as f64;
        self.sample_max = V::splat(f64::NEG_INFINITY);
        self.group = 0;
        self.gs = V::splat(f64::NEG_INFINITY);
    }
    /// Fold the group being reduced into the summary. In a full summary the worst row and sample
    /// of the reference could differ where this group's worst comes within [`TIE_TOLERANCE`] of
    /// the worst so far (the same row at a later sample is an exact repeat in both and keeps the
    /// earliest sample).
    #[inline(always)]
    fn fold(&mut self) {
        let (v, row) = (self.gs, self.gr);
        let gm = &mut self.group_max[self.group];
        *gm = select(v.gt(*gm), v, *gm);
        self.sample_max = select(v.gt(self.sample_max), v, self.sample_max);
        if self.full {
            let close = (v - self.g_max).abs().lt(V::splat(TIE_TOLERANCE));
            let same = v.eq_lanes(self.g_max) & row.eq_lanes(self.worst_row);
            self.tie = self.tie | (close & !same);
        }
        let w = v.gt(self.g_max);
        self.g_max = select(w, v, self.g_max);
        self.worst_row = select(w, row, self.worst_row);
        self.worst_sample = select(w, V::splat(self.sample), self.worst_sample);
        self.gs = V::splat(f64::NEG_INFINITY);
    }
    /// Close the sample: count it if violated; a sample maximum within the tolerance of 0 could
    /// count otherwise in the reference.
    #[inline(always)]
    fn end_sample(&mut self) {
        self.fold();
        let m = self.sample_max;
        self.infeasible += select(m.gt(V::zero()), V::splat(1.0), V::zero());
        self.tie = self.tie | m.abs().le(V::splat(SIMD_TOLERANCE));
    }
    /// The lanes that have seen a NaN (or an infinite) row, after [`Red::end_sample`]: their
    /// worst is +inf ([`RowSink::put`] takes NaN for +inf); they go to the scalar reference.
    #[inline(always)]
    fn nan(&self) -> M {
        self.g_max.eq_lanes(V::splat(f64::INFINITY))
    }
}

impl RowSink<V> for Red {
    const PRUNES: bool = true;
    #[inline(always)]
    fn put(&mut self, group: usize, row: usize, v: V) {
        if group != self.group {
            self.fold();
            self.group = group;
        }
        // A NaN row counts as +inf: the worst, and it marks the lane ([`Red::nan`]). (Cheaper
        // than a mask of NaN rows kept per row, which LLVM keeps in memory.)
        let v = select(v.is_nan(), V::splat(f64::INFINITY), v);
        let w = v.gt(self.gs);
        self.gs = select(w, v, self.gs);
        // (Rows are few: through u32, the conversion is one instruction.)
        self.gr = select(w, V::splat(f64::from(row as u32)), self.gr);
    }
    #[inline(always)]
    fn threshold(&self, group: usize) -> V {
        // A row matters if it can exceed its group's worst so far (over the leg and in this
        // sample), or 0 while the sample holds no violation yet.
        let gs = if group == self.group {
            self.gs
        } else {
            V::splat(f64::NEG_INFINITY)
        };
        let gm = self.group_max[group].max(gs);
        let sm = self.sample_max.max(self.gs);
        let t = select(sm.gt(V::zero()), gm, gm.min(V::zero()));
        select(self.active, t, V::splat(f64::INFINITY))
    }
}

/// Per-sample inputs of one robot: link 6's orientation, the wrist centre the flange target asks
/// for, and the flange twist.
#[derive(Clone, Copy)]
struct TargetLanes {
    r06: Mat3<V>,
    wc: Vec3<V>,
    v: Vec3<V>,
    w: Vec3<V>,
}

/// Per-sample inputs of both robots and of the scene rows.
#[derive(Clone, Copy)]
struct Inputs {
    robots: [TargetLanes; 2],
    scene: SceneRows<V>,
}

/// One robot's pass-1 data at one sample: joints 1–3 and both wrist branches (principal values).
#[derive(Clone, Copy)]
struct IkLanes {
    q123: [V; 3],
    br: [[V; 3]; 2],
}

/// Classify up to [`LANES`] cells whose scene poses (one per evaluated sample) are `scenes`;
/// `samples` are the evaluated leg samples. Returns one outcome per given cell.
pub fn classify_pack(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]]) -> Vec<Outcome> {
    dispatch(ev, d, samples, scenes, Mode::Verdict)
}

/// Full summaries of up to [`LANES`] cells (as [`classify_pack`]).
pub fn summarize_pack(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]]) -> Vec<Outcome> {
    dispatch(ev, d, samples, scenes, Mode::Full)
}

fn dispatch(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]], mode: Mode) -> Vec<Outcome> {
    assert!(!scenes.is_empty() && scenes.len() <= LANES, "1..=LANES cells per pack");
    assert!(walkable(ev), "the lane walk needs principal joint axes");
    #[cfg(target_arch = "x86_64")]
    {
        if uses_avx2() {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { walk_avx2(ev, d, samples, scenes, mode) };
        }
    }
    walk(ev, d, samples, scenes, mode)
}

/// Whether the lane walks run their AVX2 build on this CPU (the same results either way).
pub fn uses_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`walk`] compiled for AVX2 (the same operations, so the same results, in 256-bit lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn walk_avx2(
    ev: &Evaluator,
    d: &LegData,
    samples: &[usize],
    scenes: &[&[ScenePose]],
    mode: Mode,
) -> Vec<Outcome> {
    walk(ev, d, samples, scenes, mode)
}

/// The scene poses of one evaluated sample as lanes, each lane from its own scene pose: the
/// lanes of one pack may come from different (x1, x2) groups.
#[derive(Clone, Copy)]
struct SceneLanes {
    cam: Vec3<V>,
    tgt: Vec3<V>,
    cam_r: Mat3<V>,
    tgt_r: Mat3<V>,
    v_cam: Vec3<V>,
    w_cam: Vec3<V>,
    w_tgt: Vec3<V>,
}

/// [`SceneLanes`] at evaluated sample `i`. (Gathered in a loop of its own, before
/// [`targets`]: in one expression with the products, LLVM leaves those scalar or 2 wide.)
#[inline(always)]
fn scene_lanes(lane_scene: &impl Fn(usize) -> usize, scenes: &[&[ScenePose]], i: usize) -> SceneLanes {
    const _: () = assert!(LANES == 4, "the gather below is written for 4 lanes");
    let s: [&ScenePose; LANES] = std::array::from_fn(|l| &scenes[lane_scene(l)][i]);
    // Each lane vector built at once from its four values (not written lane by lane into
    // vectors on the stack, which stalls the loads that follow).
    macro_rules! lanes {
        ($($f:tt)+) => {
            V([s[0].$($f)+, s[1].$($f)+, s[2].$($f)+, s[3].$($f)+])
        };
    }
    macro_rules! vec3 {
        ($($f:tt)+) => {
            Vec3::new(lanes!($($f)+.x), lanes!($($f)+.y), lanes!($($f)+.z))
        };
    }
    macro_rules! col {
        ($j:literal, $($f:tt)+) => {
            Vec3::new(lanes!($($f)+[(0, $j)]), lanes!($($f)+[(1, $j)]), lanes!($($f)+[(2, $j)]))
        };
    }
    macro_rules! mat3 {
        ($($f:tt)+) => {
            Mat3 {
                c: [col!(0, $($f)+), col!(1, $($f)+), col!(2, $($f)+)],
            }
        };
    }
    SceneLanes {
        cam: vec3!(camera.p),
        tgt: vec3!(target.p),
        cam_r: mat3!(camera.r),
        tgt_r: mat3!(target.r),
        v_cam: vec3!(v_camera),
        w_cam: vec3!(w_camera),
        w_tgt: vec3!(w_target),
    }
}

/// The flange targets of both robots at one evaluated sample, as lanes
/// ([`crate::mapping::Mounts::flange_targets`]). The kernel's matrix products are nalgebra's
/// operation order, so each lane holds the f64 reference's values.
#[inline(always)]
fn targets(ev: &Evaluator, sl: &SceneLanes) -> Inputs {
    let m = &ev.mounts;
    let SceneLanes {
        cam,
        tgt,
        cam_r,
        tgt_r,
        v_cam,
        w_cam,
        w_tgt,
    } = *sl;
    // Robot 1: E1 = C * (C in E1)^-1; robot 2: E2 = T * (E2 in T).
    let c_off = cam_r.mul_vec(Vec3::splat(&m.flange_in_camera.p));
    let t_off = tgt_r.mul_vec(Vec3::splat(&m.flange_in_target.p));
    let e_rot = [
        cam_r.mul(&Mat3::splat(&m.flange_in_camera.r)),
        tgt_r.mul(&Mat3::splat(&m.flange_in_target.r)),
    ];
    // `black_box` (an identity) cuts the chain of products into shorter expressions: LLVM's
    // vectoriser gives up on a long one and leaves it in scalar and 2-wide code (measured: a
    // tenth fewer instructions in the walk, the targets about twice as fast).
    let (e_rot, c_off, t_off) = std::hint::black_box((e_rot, c_off, t_off));
    let e_p = [cam.add(c_off), tgt.add(t_off)];
    let v = [v_cam.add(w_cam.cross(c_off)), w_tgt.cross(t_off)];
    let w = [w_cam, w_tgt];
    let x6_in_flange = Vec3::splat(&ev.arm.x6_in_flange());
    let mut robots = [TargetLanes {
        r06: Mat3::identity(),
        wc: Vec3::zero(),
        v: Vec3::zero(),
        w: Vec3::zero(),
    }; 2];
    // A loop rather than a closure: a closure over lanes is not always inlined (and then runs
    // outside the AVX2 build's target features).
    for (r, out) in robots.iter_mut().enumerate() {
        let bi = &m.base_inv[r];
        let bir = Mat3::splat(&bi.r);
        let rot = std::hint::black_box(bir.mul(&e_rot[r])); // (as above)
        let x6 = rot.mul_vec(x6_in_flange);
        let p = bir.mul_vec(e_p[r]).add(Vec3::splat(&bi.p));
        *out = TargetLanes {
            r06: arm::r06_of(&ev.arm, &rot),
            wc: p.sub(x6.scale_f(ev.arm.geo.d6)),
            v: bir.mul_vec(v[r]),
            w: bir.mul_vec(w[r]),
        };
    }
    Inputs {
        robots,
        scene: SceneRows {
            camera: cam,
            target: tgt,
            target_x: tgt_r.c[0],
            // The explorer judges lines only: the rail stands at its planned position.
            rail: 0.0,
        },
    }
}

/// The lane walk of one pack: the scene lanes and flange targets of every sample, IK (pass 1),
/// the wrist starts and their path, then the rows per sample with the reductions of `mode`, and
/// the hand-back per lane ([`Outcome`]).
///
/// It stays one function on purpose (the house's 150-line rule gives way here): it is the body
/// of both builds, inlined (`#[inline(always)]`) into [`walk_avx2`] under
/// `#[target_feature(enable = "avx2,fma")]`, and a piece split out that the compiler does not
/// inline runs outside the AVX2 build's target features (as the note in [`targets`] says of a
/// closure over lanes); the lanes' flags, reducer and cost live across the sample loop, in
/// registers where the compiler can, instead of crossing function boundaries.
#[inline(always)]
fn walk(ev: &Evaluator, d: &LegData, samples: &[usize], scenes: &[&[ScenePose]], mode: Mode) -> Vec<Outcome> {
    let n = samples.len();
    let used = scenes.len();
    let lane_scene = |l: usize| l.min(used - 1);
    let arm = &ev.arm;
    let preferred = ev.fac.wrist.start();
    let (dir, s46) = (ev.fac.wrist.turn(), arm.wrist_sign_product());
    let tau: Vec<f64> = samples.iter().map(|&k| d.tau[k]).collect();

    // Lanes that go to the scalar reference, and lanes decided.
    let mut flag = M::splat(false);
    let mut out: [Option<CellSummary>; LANES] = [None; LANES];

    let mut gathered: Vec<SceneLanes> = Vec::with_capacity(n);
    for i in 0..n {
        gathered.push(scene_lanes(&lane_scene, scenes, i));
    }
    let mut inputs: Vec<Inputs> = Vec::with_capacity(n);
    for sl in &gathered {
        inputs.push(targets(ev, sl));
    }

    // Pass 1: IK at every sample (righty, elbow up; both wrist branches).
    let mut ik: Vec<[IkLanes; 2]> = Vec::with_capacity(n);
    for (i, t) in inputs.iter().enumerate() {
        let mut pair = [IkLanes {
            q123: [V::zero(); 3],
            br: [[V::zero(); 3]; 2],
        }; 2];
        for (r, t) in t.robots.iter().enumerate() {
            let p = arm::position_ik(arm, t.wc, Shoulder::Righty, Elbow::Up, V::zero());
            let w = arm::wrist_branches(arm, &t.r06, p.q, V::zero());
            flag = flag | p.near | w.near;
            if i == 0 {
                // A principal value of joints 1-3 near +-pi: the rounding could pick the other
                // end, and the path would start a turn away. (A wrist start a turn away is the
                // same path after its 2 pi multiple is chosen.)
                for v in &p.q {
                    flag = flag | v.abs().gt(V::splat(PI - NEAR));
                }
            }
            pair[r] = IkLanes { q123: p.q, br: w.br };
        }
        ik.push(pair);
    }

    // Pass 1: both robots' paths from the better start.
    let mut path: [Vec<[V; 6]>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for r in 0..2 {
        // Joints 1-3 do not depend on the start.
        let mut q123: Vec<[V; 3]> = Vec::with_capacity(n);
        for (i, s) in ik.iter().enumerate() {
            let q = s[r].q123;
            if i == 0 {
                q123.push(q);
            } else {
                let p = q123[i - 1];
                let prev = [p[0], p[1], p[2], V::zero(), V::zero(), V::zero()];
                q123.push(arm::unwrap_joints123(q, &prev, dir, &mut flag));
            }
        }
        let mut cand: [Vec<[V; 6]>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
        for (p, b) in cand.iter_mut().zip([preferred, preferred.other()]) {
            let mut label = M::splat(b == WristBranch::Flip);
            for (i, s) in ik.iter().enumerate() {
                let s = &s[r];
                let q = q123[i];
                if i == 0 {
                    let w = s.br[b.index()];
                    p.push([q[0], q[1], q[2], w[0], w[1], w[2]]);
                    continue;
                }
                let (w, l) = arm::wrist_step(&s.br, &p[i - 1], label, dir, s46, &mut flag);
                label = l;
                p.push([q[0], q[1], q[2], w[0], w[1], w[2]]);
            }
        }
        // The start key per candidate and lane, and the 2 pi multiples.
        let keys = [
            start_key(ev, &cand[0], &tau, &mut flag),
            start_key(ev, &cand[1], &tau, &mut flag),
        ];
        let mut second = M::splat(false);
        let (mut k4, mut k6) = (V::zero(), V::zero());
        for (l, (&a, &b)) in keys[0].iter().zip(&keys[1]).enumerate() {
            // Exact ties are structural (a flipped wrist mirrors q5, whose limits are
            // symmetric, and leaves the chord speeds) and exact in the reference too: the
            // preferred start, as there. A near-tie could go either way.
            let near = |x: f64, y: f64| x != y && (x - y).abs() < NEAR;
            if near(a.0, b.0) || (a.0 == b.0 && near(a.1, b.1)) {
                flag.0[l] = true;
            }
            let pick = if (b.0, b.1) < (a.0, a.1) { b } else { a };
            second.0[l] = (b.0, b.1) < (a.0, a.1);
            k4.0[l] = pick.2 as f64;
            k6.0[l] = pick.3 as f64;
        }
        for (a, b) in cand[0].iter().zip(&cand[1]) {
            let mut q: [V; 6] = std::array::from_fn(|j| select(second, b[j], a[j]));
            q[3] += k4 * (2.0 * PI);
            q[5] += k6 * (2.0 * PI);
            path[r].push(q);
        }
    }

    let mut active = !flag;
    for l in used..LANES {
        active.0[l] = false;
    }

    if mode == Mode::Verdict {
        // The rows pass 1 knows (joint angles, chord speeds, phase): a violation decides a lane.
        for i in 0..n {
            if active.none() {
                break;
            }
            let mut worst = V::splat(f64::NEG_INFINITY);
            let mut nan = M::splat(false);
            for p in &path {
                for (j, &q) in p[i].iter().enumerate() {
                    let [up, down] = ev.joint_angle_rows(j, q);
                    worst = worst.max(up).max(down);
                    nan = nan | q.is_nan();
                    if i > 0 {
                        let c = ((q - p[i - 1][j]) / (tau[i] - tau[i - 1])).abs();
                        worst = worst.max(ev.speed_row(j, c));
                    }
                }
            }
            worst = worst.max(V::splat(ev.phase_row(d.phase[samples[i]])));
            let violated = active & (worst.gt(V::zero()) | nan);
            decide_violated(&mut out, &mut active, violated, worst, nan, samples[i]);
        }
    }

    // A capsule of constant length near the point limit of the segment distance (the lamp, the
    // camera body, the mockup): the reference's own branch.
    let near_point = |l2: f64| l2 != 0.0 && l2 <= 1e-12;
    let lamp_point = (ev.lamp.b - ev.lamp.a).norm_squared() <= 1e-12;
    if lamp_point
        || near_point(ev.mounts.camera_in_flange.p.norm_squared())
        || near_point(4.0 * ev.mockup_half * ev.mockup_half)
    {
        active = M::splat(false);
        flag = M::splat(true);
    }

    // The between-samples reserve from pass 1's paths (crate::path_rows), as the reference.
    let res: Option<Vec<[V; GROUPS]>> = crate::path_rows::enabled(ev).then(|| {
        let h = knot_spacing(d, samples);
        reserve(ev, &h, &tau, |i| ReserveInput {
            q: [path[0][i], path[1][i]],
            rel: inputs[i].scene.camera.sub(inputs[i].scene.target),
            rail: 0.0,
        })
    });
    // IVK speeds per sample, for the path rows after the walk.
    let mut qds: Vec<[[V; 6]; 2]> = Vec::with_capacity(if res.is_some() { n } else { 0 });

    // Pass 2: FK, IVK, rows and mu1 per sample.
    let mut red = Red::new(active, mode == Mode::Full);
    let mut cost = V::zero();
    for i in 0..n {
        if active.none() {
            break;
        }
        red.active = active;
        red.begin_sample(samples[i]);
        let mut mu = [V::zero(); 2];
        let mut rr = [RobotRows {
            q: [V::zero(); 6],
            qd: [V::zero(); 6],
            reach: V::zero(),
            points: [Vec3::zero(); 5],
        }; 2];
        let mut chord = [[V::zero(); 6]; 2];
        for r in 0..2 {
            let t = &inputs[i].robots[r];
            let q = path[r][i];
            let j3 = arm::fk(arm, &q).joints3();
            mu[r] = arm::mu1(&j3, ev.blocks);
            rr[r] = RobotRows {
                q,
                qd: arm::ivk(&j3, t.v, t.w),
                reach: t.wc.sub(j3.p[1]).norm(),
                points: [j3.p[0], j3.p[1], j3.p[2], j3.p[4], j3.flange],
            };
            if i == 0 {
                chord[r] = rr[r].qd;
            } else {
                let dt = tau[i] - tau[i - 1];
                for j in 0..6 {
                    chord[r][j] = (path[r][i][j] - path[r][i - 1][j]) / dt;
                }
            }
        }
        match &res {
            Some(res) => {
                let mut sink = Reserved {
                    inner: &mut red,
                    reserve: res[i],
                };
                ev.rows_generic(&inputs[i].scene, &rr, d.phase[samples[i]], Some(&chord), &mut sink);
                qds.push([rr[0].qd, rr[1].qd]);
            }
            None => ev.rows_generic(&inputs[i].scene, &rr, d.phase[samples[i]], Some(&chord), &mut red),
        }
        red.end_sample();
        active = active & !flag;
        if mode == Mode::Verdict {
            let violated = active & (red.sample_max.gt(V::zero()) | red.nan());
            let (sm, nan) = (red.sample_max, red.nan());
            decide_violated(&mut out, &mut active, violated, sm, nan, samples[i]);
        }
        cost += (mu[0] + mu[1]) * 0.5;
    }
    let hand_back = flag | red.nan() | if mode == Mode::Full { red.tie } else { M::splat(false) };
    let inv_n = 1.0 / n.max(1) as f64;
    (0..used)
        .map(|l| {
            if let Some(s) = out[l] {
                return Outcome::Decided(s);
            }
            if hand_back.0[l] || (mode == Mode::Verdict && (!active.0[l] || red.g_max.lane(l) >= -SIMD_TOLERANCE)) {
                return Outcome::Scalar;
            }
            let mut s = CellSummary {
                group_max: std::array::from_fn(|gi| {
                    if gi < GROUPS {
                        red.group_max[gi].lane(l)
                    } else {
                        f64::NEG_INFINITY
                    }
                }),
                g_max: red.g_max.lane(l),
                worst_row: red.worst_row.lane(l) as usize,
                worst_sample: red.worst_sample.lane(l) as usize,
                infeasible_samples: red.infeasible.lane(l) as u32,
                cost: cost.lane(l) * inv_n,
            };
            let paths = LanePaths {
                tau: &tau,
                samples,
                path: &path,
                qds: &qds,
            };
            if res.is_some() && !lane_path_rows(ev, &paths, l, mode, &mut s) {
                return Outcome::Scalar;
            }
            Outcome::Decided(s)
        })
        .collect()
}

/// What [`lane_path_rows`] reads of a walk, every lane at once: the evaluated samples' times
/// `tau` and indices, both robots' path joints per sample and their IVK speeds per sample.
#[derive(Clone, Copy)]
struct LanePaths<'a> {
    tau: &'a [f64],
    samples: &'a [usize],
    path: &'a [Vec<[V; 6]>; 2],
    qds: &'a [[[V; 6]; 2]],
}

/// The path rows of lane `l` ([`crate::path_rows::path_rows`] in f64 on the lane's joints and
/// IVK speeds), folded into its summary `s`. `false` hands the lane to the scalar reference:
/// a path row within [`PATH_TOLERANCE`] of 0, or one that comes within it of the cell's worst (it could change the worst row or the count of infeasible samples). A
/// verdict-only walk whose lane a path row violates is decided there (one violated row, cost
/// NaN).
fn lane_path_rows(ev: &Evaluator, paths: &LanePaths<'_>, l: usize, mode: Mode, s: &mut CellSummary) -> bool {
    let LanePaths {
        tau,
        samples,
        path,
        qds,
    } = *paths;
    let n = tau.len();
    let q: Vec<[Joints; 2]> = (0..n)
        .map(|i| [0, 1].map(|r| std::array::from_fn(|j| path[r][i][j].lane(l))))
        .collect();
    let qd: Vec<[Joints; 2]> = qds
        .iter()
        .map(|p| [0, 1].map(|r| std::array::from_fn(|j| p[r][j].lane(l))))
        .collect();
    let rows = path_rows(ev, tau, &q, &qd);
    let mut worst = (f64::NEG_INFINITY, 0, 0);
    for (i, r) in rows.iter().enumerate() {
        for (p, &v) in r.iter().enumerate() {
            if v.is_nan() {
                return false;
            }
            let g = group_of(ROWS + p);
            s.group_max[g] = s.group_max[g].max(v);
            if v > worst.0 {
                worst = (v, ROWS + p, samples[i]);
            }
        }
    }
    if worst.0.abs() <= PATH_TOLERANCE {
        return false;
    }
    if mode == Mode::Verdict && worst.0 > 0.0 {
        let mut v = CellSummary::empty();
        v.g_max = worst.0;
        v.worst_row = worst.1;
        v.worst_sample = worst.2;
        v.infeasible_samples = 1;
        v.cost = f64::NAN;
        *s = v;
        return true;
    }
    // The 161 rows keep the worst row and the count only if every path row stays clear of both.
    worst.0 < s.g_max.min(-PATH_TOLERANCE) - PATH_TOLERANCE
}

/// The start key of one candidate path per lane, `(max(angle, chord), angle, k4, k6)`: the worst
/// wrist joint-angle row after the best 2 pi multiples of q4 and q6 ([`best_multiple`]) and the
/// worst wrist chord-speed row; a near-tie between two multiples marks the lane in `flag`.
#[inline(always)]
fn start_key(ev: &Evaluator, wrist: &[[V; 6]], tau: &[f64], flag: &mut M) -> [(f64, f64, i32, i32); LANES] {
    let (mut lo, mut hi) = ([V::splat(f64::INFINITY); 3], [V::splat(f64::NEG_INFINITY); 3]);
    for w in wrist {
        for j in 0..3 {
            lo[j] = lo[j].min(w[3 + j]);
            hi[j] = hi[j].max(w[3 + j]);
        }
    }
    let mut chord = V::splat(f64::NEG_INFINITY);
    for (i, w) in wrist.windows(2).enumerate() {
        let dt = tau[i + 1] - tau[i];
        for (j, v_lim) in ev.v_lim.iter().enumerate().skip(3) {
            chord = chord.max(((w[1][j] - w[0][j]) / dt).abs() - *v_lim);
        }
    }
    let mut out = [(0.0, 0.0, 0, 0); LANES];
    for (l, o) in out.iter_mut().enumerate() {
        let (k4, w4, t4) = multiple(lo[0].lane(l), hi[0].lane(l), ev.q_lim[3]);
        let w5 = (hi[1].lane(l) - ev.q_lim[4].1).max(ev.q_lim[4].0 - lo[1].lane(l));
        let (k6, w6, t6) = multiple(lo[2].lane(l), hi[2].lane(l), ev.q_lim[5]);
        if t4 || t6 {
            flag.0[l] = true;
        }
        let angle = crate::constraints::sanitize(w4.max(w5).max(w6));
        *o = (angle.max(crate::constraints::sanitize(chord.lane(l))), angle, k4, k6);
    }
    out
}

/// Lanes of `violated` leave the walk: decided with the value `worst` found at leg sample `k`
/// when it is clear of the tolerance (and not NaN), for the scalar reference otherwise.
#[inline(always)]
fn decide_violated(out: &mut [Option<CellSummary>; LANES], active: &mut M, violated: M, worst: V, nan: M, k: usize) {
    if violated.none() {
        return;
    }
    for (l, o) in out.iter_mut().enumerate() {
        if !violated.0[l] {
            continue;
        }
        active.0[l] = false;
        let v = worst.lane(l);
        if !nan.0[l] && v > SIMD_TOLERANCE {
            let mut s = CellSummary::empty();
            s.g_max = v;
            s.worst_sample = k;
            s.infeasible_samples = 1;
            s.cost = f64::NAN;
            *o = Some(s);
        }
    }
}

/// [`best_multiple`] with a flag for a near-tie between the two candidate multiples.
fn multiple(qmin: f64, qmax: f64, lim: (f64, f64)) -> (i32, f64, bool) {
    let (k, w) = best_multiple(qmin, qmax, lim.0, lim.1);
    let worst = |k: f64| (qmax + 2.0 * PI * k - lim.1).max(lim.0 - qmin - 2.0 * PI * k);
    let kc = ((lim.0 + lim.1) - (qmin + qmax)) / (4.0 * PI);
    let tie = kc.is_finite() && (worst(kc.floor()) - worst(kc.ceil())).abs() < NEAR;
    (k, w, tie)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::XorShift64;

    fn lanes(f: impl FnMut(usize) -> f64) -> V {
        V(std::array::from_fn(f))
    }

    fn v3(rng: &mut XorShift64, lo: f64, hi: f64) -> Vec3<V> {
        Vec3::new(
            lanes(|_| rng.uniform(lo, hi)),
            lanes(|_| rng.uniform(lo, hi)),
            lanes(|_| rng.uniform(lo, hi)),
        )
    }

    fn lane3(v: &Vec3<V>, l: usize) -> Vec3<f64> {
        Vec3::new(v.x.lane(l), v.y.lane(l), v.z.lane(l))
    }

    /// The kernel instantiated over lanes against its f64 instantiation (the reference), lane by
    /// lane: wrap, unwrap, position and wrist IK, FK, IVK, mu1 and the segment distance agree to
    /// rounding away from the near-ties the lanes report.
    #[test]
    fn the_lane_kernel_equals_the_reference_to_rounding() {
        let arm = crate::kinematics::Arm::gp12();
        let mut rng = XorShift64::new(7);
        let mut worst = [0.0f64; 7];
        let mut compared = 0;
        for _ in 0..2000 {
            // wrap_pi and unwrap_near away from ties.
            let a: [f64; LANES] = std::array::from_fn(|_| rng.uniform(-20.0, 20.0));
            let r: [f64; LANES] = std::array::from_fn(|_| rng.uniform(-20.0, 20.0));
            let w = crate::kernel::Real::wrap_pi(V(a));
            let mut tie = M::splat(false);
            let u = arm::unwrap_near(V(a), V(r), arm::Turn::Positive, &mut tie);
            // IK at a wrist centre in reach, then FK and IVK at the joints found.
            let wc = v3(&mut rng, 0.3, 1.2);
            let p = arm::position_ik(&arm, wc, Shoulder::Righty, Elbow::Up, V::zero());
            let rot = Mat3::<V>::splat(&crate::rotation::rodrigues(
                &nalgebra::Vector3::new(0.3, -0.5, 0.81).normalize(),
                rng.uniform(-3.0, 3.0),
            ));
            let wb = arm::wrist_branches(&arm, &rot, p.q, V::zero());
            let q: [V; 6] = [p.q[0], p.q[1], p.q[2], wb.br[0][0], wb.br[0][1], wb.br[0][2]];
            let j3 = arm::fk(&arm, &q).joints3();
            let (tv, tw) = (v3(&mut rng, -0.1, 0.1), v3(&mut rng, -0.2, 0.2));
            let qd = arm::ivk(&j3, tv, tw);
            let mu = arm::mu1(&j3, arm::Blocks::Both);
            let seg: [Vec3<V>; 4] = std::array::from_fn(|_| v3(&mut rng, -1.0, 1.0));
            let (d1, d2) = (seg[1].sub(seg[0]), seg[3].sub(seg[2]));
            let dist = crate::constraints::segment_distance_pre(seg[0], d1, d1.dot(d1), seg[2], d2, d2.dot(d2));
            for l in 0..LANES {
                worst[0] = worst[0].max((w.lane(l) - crate::kinematics::wrap_pi(a[l])).abs());
                if !tie.0[l] {
                    worst[1] = worst[1]
                        .max((u.lane(l) - crate::kinematics::unwrap_near(a[l], r[l], arm::Turn::Positive)).abs());
                }
                if p.near.0[l] || wb.near.0[l] {
                    continue;
                }
                compared += 1;
                let pr = arm::position_ik(&arm, lane3(&wc, l), Shoulder::Righty, Elbow::Up, 0.0);
                let rot_l = Mat3 {
                    c: rot.c.map(|c| lane3(&c, l)),
                };
                let wr = arm::wrist_branches(&arm, &rot_l, pr.q, 0.0);
                let ql: [f64; 6] = [pr.q[0], pr.q[1], pr.q[2], wr.br[0][0], wr.br[0][1], wr.br[0][2]];
                for j in 0..6 {
                    worst[2] = worst[2].max((q[j].lane(l) - ql[j]).abs());
                }
                let jr = arm::fk(&arm, &ql).joints3();
                worst[3] = worst[3].max(lane3(&j3.flange, l).sub(jr.flange).norm());
                // IVK and mu1 amplify rounding by the conditioning: compared where the arm is
                // well away from a singularity (mu1 of both blocks below 20, the reach 5 cm inside its
                // window).
                let mr = arm::mu1(&jr, arm::Blocks::Both);
                // (An unreachable wrist centre leaves the arm stretched: a singular elbow.)
                let (lo, hi) = arm.reach_bounds();
                let conditioned = pr.reach > lo + 0.05
                    && pr.reach < hi - 0.05
                    && arm::mu1(&jr, arm::Blocks::Linear) < 20.0
                    && arm::mu1(&jr, arm::Blocks::Angular) < 20.0;
                if conditioned {
                    let qdr = arm::ivk(&jr, lane3(&tv, l), lane3(&tw, l));
                    let scale = qdr.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                    for j in 0..6 {
                        worst[4] = worst[4].max((qd[j].lane(l) - qdr[j]).abs() / scale);
                    }
                    worst[5] = worst[5].max((mu.lane(l) - mr).abs() / mr);
                }
                let e = crate::constraints::segment_distance(
                    &lane3(&seg[0], l).to_na(),
                    &lane3(&seg[1], l).to_na(),
                    &lane3(&seg[2], l).to_na(),
                    &lane3(&seg[3], l).to_na(),
                );
                worst[6] = worst[6].max((dist.lane(l) - e).abs());
            }
        }
        eprintln!(
            "{compared} lanes: wrap_pi {:e}, unwrap_near {:e}, IK joints {:e}, FK flange {:e} m, IVK (relative) {:e}, \
             mu1 (relative) {:e}, segment distance {:e}",
            worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6]
        );
        assert!(compared > 7000, "{compared}");
        assert!(worst[0] <= 1e-14 && worst[1] <= 1e-14, "{worst:?}");
        assert!(worst[2] <= 1e-12 && worst[3] <= 1e-13, "{worst:?}");
        assert!(worst[4] <= 1e-10 && worst[5] <= 1e-12 && worst[6] <= 1e-14, "{worst:?}");
    }

    #[test]
    fn the_avx2_and_the_plain_build_agree_bit_for_bit() {
        // `classify_pack` runs the AVX2 build where the CPU has it; the plain build (SSE2) must
        // give the same outcomes, bit for bit, on a domain-rich leg.
        use crate::explore::{downsample_indices, Grid};
        use crate::facility::Facility;
        use crate::mapping::LegX;
        use crate::mission::demo::{demo, Body};
        use crate::mission::legs::{segment, SegmentConfig};
        use crate::verdict::{free_rotations, scenes};
        let m = demo(Body::Itokawa).mission;
        let fac = Facility::default();
        let leg = segment(&m, &SegmentConfig::default())
            .into_iter()
            .find(|l| l.id == "6.2")
            .unwrap();
        let h = leg.hemisphere;
        let d = LegData::new(leg.samples(&m), &fac, h);
        let ev = Evaluator::new(&fac, 1.0 / 2000.0, h);
        let samples = downsample_indices(d.len(), Some(20));
        let cells = Grid::new(6, 1, 8, 0.0).unwrap().points();
        let (mut feasible, mut packs) = (0, 0);
        // Columns along x3 at fixed x1.
        for i1 in 0..6 {
            let column: Vec<[f64; 3]> = cells.iter().copied().filter(|x| x[0] == cells[i1][0]).collect();
            for pack in column.chunks(LANES) {
                let sc: Vec<Vec<ScenePose>> = pack
                    .iter()
                    .map(|&x| {
                        let lx = LegX::new(&ev.fac, x);
                        scenes(&ev, &d, &lx, &free_rotations(&d, &lx, &samples), &samples)
                    })
                    .collect();
                let refs: Vec<&[ScenePose]> = sc.iter().map(|s| s.as_slice()).collect();
                let dispatched = classify_pack(&ev, &d, &samples, &refs);
                let plain = walk(&ev, &d, &samples, &refs, Mode::Verdict);
                let full = summarize_pack(&ev, &d, &samples, &refs);
                let full_plain = walk(&ev, &d, &samples, &refs, Mode::Full);
                assert_eq!(format!("{full:?}"), format!("{full_plain:?}"));
                assert_eq!(format!("{dispatched:?}"), format!("{plain:?}"));
                feasible += dispatched
                    .iter()
                    .filter(|o| matches!(o, Outcome::Decided(s) if s.feasible()))
                    .count();
                packs += 1;
            }
        }
        eprintln!(
            "{packs} packs, {feasible} feasible cells, AVX2 build used: {}",
            uses_avx2()
        );
        assert!(feasible > 0);
    }

    #[test]
    fn unwrap_ties_are_flagged() {
        let mut tie = M::splat(false);
        let a = V([0.0, 0.0, 0.3, 1.0]);
        let r = V([PI, 1.0, 0.3 - PI + 1e-9, -2.0]);
        arm::unwrap_near(a, r, arm::Turn::Positive, &mut tie);
        assert_eq!(tie.0, [true, false, true, false]);
    }

    #[test]
    fn violations_inside_the_tolerance_go_to_the_reference() {
        let mut out = [None; LANES];
        let mut active = M::splat(true);
        let worst = V([SIMD_TOLERANCE * 0.5, 0.25, 3.0, -1.0]);
        let nan = M([false, false, true, false]);
        decide_violated(&mut out, &mut active, M([true, true, true, false]), worst, nan, 17);
        assert_eq!(active.0, [false, false, false, true]);
        assert!(out[0].is_none() && out[2].is_none() && out[3].is_none());
        let s = out[1].expect("decided");
        assert_eq!((s.g_max, s.worst_sample, s.infeasible_samples), (0.25, 17, 1));
        assert!(s.cost.is_nan() && !s.feasible());
    }
}
