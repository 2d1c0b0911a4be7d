//! The one verdict for a candidate x (docs/method.md §6): the continuous joint path of both
//! robots over a leg, in sample order, and the 161 rows evaluated on it. The explorer (CPU),
//! the WGSL shader (which mirrors this file), the SQP (values and finite-difference gradients),
//! downsampling, the slicer, `map-at`, `map`, the snapshot and the dataset all judge x here.
//!
//! Path, per robot, over the evaluated samples `k_0 < k_1 < ...` of the leg:
//! * joints 1–3: the closed-form righty / elbow-up solution, unwrapped to the 2 pi multiple
//!   nearest the previous sample (the arm does not jump a turn between samples);
//! * wrist: of the two wrist branches (principal values), the one nearest the previous sample
//!   after unwrapping q4 and q6 (squared distance over joints 4–6; the previous branch keeps
//!   ties); unwrap ties go in the preferred direction ([`crate::kinematics::WristPreference`]);
//!   at the wrist singularity q4 stays and q6 takes the determined sum
//!   ([`crate::kinematics::continue_path`]);
//! * start: a choice. With [`BranchChoice::Best`] both wrist branches are tried at the first
//!   sample; for each the 2 pi multiples `k4`, `k6` of joints 4 and 6 are chosen (exactly: the
//!   worst joint-angle row is a max of two linear functions of k) and the start whose key
//!   `(max(worst joint-angle row, worst chord-speed row), worst joint-angle row)` over joints 4–6 is
//!   smaller wins (the preferred q5 sign on ties). Every other row does not depend on the start
//!   (the flipped wrist has the same FK positions and the same `J J^T`). With
//!   [`BranchChoice::Near`] the path starts at the branch and multiples nearest given joints,
//!   which keeps the rows smooth in x during one SQP run.
//!
//! Joint-speed rows: `max(IVK speed at k, chord speed (q_k - q_{k-1}) / (tau_k - tau_{k-1}))`
//! against the limit, so a jump between samples that IVK does not see cannot pass. Reduction: NaN
//! in any row counts as violated ([`NAN_VIOLATION`]). IK failure means one thing: out of reach, or
//! a joint of the path outside its hard (URDF) limits, per (sample, robot).
//!
//! Units: rad, rad per facility second, m (as the rows, [`crate::constraints`]).

use crate::constraints::{
    group_of, ArraySink, CellSummary, Evaluator, Group, RowSink, GROUPS, GROUP_RANGES, PATH_ROWS, ROWS,
};
use crate::curves::LegRow;
use crate::kernel::Vec3;
use crate::kinematics::{continue_path, unwrap_near, Elbow, IkFailure, Joints, Shoulder, Turn, WristBranch};
use crate::mapping::{
    robot_state_into, scene_at_with, FlangeTarget, LegData, LegX, MapSettings, RobotState, Scales, ScenePose,
    StencilRotations,
};
use crate::path_rows::{knot_spacing, path_rows, reserve, ReserveInput, Reserved};
use nalgebra::Matrix3;
use std::f64::consts::PI;

pub use crate::constraints::{sanitize, NAN_VIOLATION};

/// Mean joint speed of a path between two consecutive samples `dtau` facility seconds apart
/// [rad/s]: the chord speed that the joint-speed rows hold beside the IVK speed.
pub fn chord_speed(q: &Joints, q_prev: &Joints, dtau: f64) -> Joints {
    std::array::from_fn(|j| (q[j] - q_prev[j]) / dtau)
}

/// The start branch a path took, per robot: the wrist branch at the first sample and the 2 pi
/// multiples of joints 4 and 6 relative to their principal values there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct StartBranch {
    /// The flipped wrist (`q5 > 0` for the GP12 axis signs) at the first sample.
    pub flip: bool,
    pub k4: i32,
    pub k6: i32,
}

impl StartBranch {
    /// Label such as `noflip`, `flip-q4+1`.
    pub fn label(&self) -> String {
        let mut s = String::from(if self.flip { "flip" } else { "noflip" });
        if self.k4 != 0 {
            s.push_str(&format!("-q4{:+}", self.k4));
        }
        if self.k6 != 0 {
            s.push_str(&format!("-q6{:+}", self.k6));
        }
        s
    }
}

/// How the start of each robot's path is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BranchChoice {
    /// The start with the best worst branch-dependent row (the verdict).
    Best,
    /// The branch and 2 pi multiples nearest these start joints (robot 1, robot 2): held fixed
    /// during one SQP run so that the rows stay smooth in x.
    Near([Joints; 2]),
}

/// Everything the verdict computed for one x over the evaluated samples.
#[derive(Debug, Clone)]
pub struct PathEval {
    /// Leg sample indices evaluated, increasing.
    pub samples: Vec<usize>,
    pub scene: Vec<ScenePose>,
    /// Both robots on their continuous paths (joints, IVK speeds, frames, reach).
    pub robots: Vec<[RobotState; 2]>,
    /// The 161 rows per evaluated sample, each raised by the sample's between-samples reserve
    /// (`reserve`; NaN kept as computed; reductions sanitise).
    pub rows: Vec<[f64; ROWS]>,
    /// The between-samples reserve per evaluated sample and group ([`crate::path_rows`]; zero
    /// when `[motion] path_rows = false`).
    pub reserve: Vec<[f64; GROUPS]>,
    /// The path rows of the segment ending at each evaluated sample (entry 0: `-inf`; all `-inf`
    /// when `[motion] path_rows = false`), numbered after the 161 ([`crate::constraints::PATH_LAYOUT`]).
    pub path: Vec<[f64; PATH_ROWS]>,
    /// mu1 of robot 1 and robot 2 per evaluated sample.
    pub mu: Vec<[f64; 2]>,
    pub branch: [StartBranch; 2],
    /// IK failures: (leg sample index, robot 1 or 2, why).
    pub failures: Vec<(usize, usize, IkFailure)>,
    /// The leg rows of the curves ([`crate::curves::leg_rows`]; empty for the lines).
    pub leg_rows: Vec<LegRow>,
}

impl PathEval {
    /// The largest leg row of the curves, if any.
    pub fn leg_worst(&self) -> Option<&LegRow> {
        self.leg_rows.iter().fold(None, |w: Option<&LegRow>, r| match w {
            // sanitize maps NaN to a finite violation, so the values are totally ordered.
            Some(b) if sanitize(r.value) <= sanitize(b.value) => Some(b),
            _ => Some(r),
        })
    }

    /// Reduce to the explorer's cell summary (worst per group, overall worst and where — the
    /// earliest sample and the lowest row on ties — infeasible samples, mean cost).
    pub fn summary(&self) -> CellSummary {
        let mut red = Reducer::new(Reduction::Full);
        for (i, g) in self.rows.iter().enumerate() {
            red.begin_sample(self.samples[i]);
            for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
                for (r, &v) in g[*a..*b].iter().enumerate() {
                    red.put(gi, a + r, v);
                }
            }
            red.end_sample(Some(self.mu[i]));
        }
        red.fold_path(&self.samples, &self.path);
        red.finish()
    }

    /// Worst row value at each evaluated sample (sanitised): its 161 rows with their reserve and
    /// the path rows of the segment ending there.
    pub fn sample_max(&self) -> Vec<f64> {
        self.rows
            .iter()
            .zip(&self.path)
            .map(|(g, p)| {
                g.iter()
                    .chain(p.iter())
                    .map(|v| sanitize(*v))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect()
    }
}

/// The path-independent IK data of one robot at one sample.
#[derive(Debug, Clone, Copy)]
struct IkSample {
    q123: [f64; 3],
    /// Wrist branches `[noflip, flip]`, principal values.
    br: [[f64; 3]; 2],
    reachable: bool,
    reach: f64,
}

fn ik_sample(ev: &Evaluator, t: &FlangeTarget) -> IkSample {
    let arm = &ev.arm;
    let wc = arm.wrist_centre_of(&t.pose);
    let p = arm.position_ik(&wc, Shoulder::Righty, Elbow::Up, 0.0);
    let br = arm.wrist_branches(&t.pose, (p.q1, p.q2, p.q3), 0.0);
    IkSample {
        q123: [p.q1, p.q2, p.q3],
        br,
        reachable: p.reachable,
        reach: p.reach,
    }
}

/// One robot's continuous path from a start (wrist branch index and the joints the start is
/// unwrapped towards: `None` = principal values).
fn track(ik: &[IkSample], start_branch: WristBranch, start_ref: Option<&Joints>, dir: Turn, s46: f64) -> Vec<Joints> {
    let mut out: Vec<Joints> = Vec::with_capacity(ik.len());
    let mut label = start_branch;
    for (i, s) in ik.iter().enumerate() {
        let q = if i == 0 {
            let w = s.br[start_branch.index()];
            let mut q = [s.q123[0], s.q123[1], s.q123[2], w[0], w[1], w[2]];
            if let Some(r) = start_ref {
                q[3] = unwrap_near(q[3], r[3], dir);
                q[5] = unwrap_near(q[5], r[5], dir);
            }
            q
        } else {
            let (q, l) = continue_path(s.q123, &s.br, &out[i - 1], label, dir, s46);
            label = l;
            q
        };
        out.push(q);
    }
    out
}

/// The 2 pi multiple k minimising `max(hi + 2 pi k - up, lo - (lo_q + 2 pi k))` for a path whose
/// joint spans `[qmin, qmax]` against the (margin) limits `[lo, up]`; returns (k, worst row).
pub fn best_multiple(qmin: f64, qmax: f64, lo: f64, up: f64) -> (i32, f64) {
    let worst = |k: f64| (qmax + 2.0 * PI * k - up).max(lo - qmin - 2.0 * PI * k);
    let kc = ((lo + up) - (qmin + qmax)) / (4.0 * PI);
    if !kc.is_finite() {
        return (0, worst(0.0));
    }
    let (a, b) = (kc.floor(), kc.ceil());
    let (wa, wb) = (worst(a), worst(b));
    let pick = if wb < wa || (wb == wa && b.abs() < a.abs()) {
        b
    } else {
        a
    };
    (pick as i32, worst(pick))
}

/// Worst joint-angle row and worst chord-speed row over joints 4–6 of a path (k4 = k6 = 0
/// applied), with the k4, k6 that minimise the joint-angle rows.
fn wrist_key(ev: &Evaluator, path: &[Joints], tau: &[f64]) -> (f64, f64, i32, i32) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in path {
        for j in 0..3 {
            lo[j] = lo[j].min(q[3 + j]);
            hi[j] = hi[j].max(q[3 + j]);
        }
    }
    let (k4, w4) = best_multiple(lo[0], hi[0], ev.q_lim[3].0, ev.q_lim[3].1);
    let w5 = (hi[1] - ev.q_lim[4].1).max(ev.q_lim[4].0 - lo[1]);
    let (k6, w6) = best_multiple(lo[2], hi[2], ev.q_lim[5].0, ev.q_lim[5].1);
    let mut chord = f64::NEG_INFINITY;
    for (i, w) in path.windows(2).enumerate() {
        let dt = tau[i + 1] - tau[i];
        for (j, v) in ev.v_lim.iter().enumerate().skip(3) {
            chord = chord.max(((w[1][j] - w[0][j]) / dt).abs() - v);
        }
    }
    (sanitize(w4.max(w5).max(w6)), sanitize(chord), k4, k6)
}

/// Pass 1 of the verdict: IK at every sample and both robots' continuous paths from their chosen
/// starts.
pub struct Paths {
    /// Joints per robot and evaluated sample.
    pub q: [Vec<Joints>; 2],
    ik: [Vec<IkSample>; 2],
    pub branch: [StartBranch; 2],
}

impl Paths {
    /// The IK failure of robot `r` at evaluated sample `i`, if any (out of reach, or a path
    /// joint outside the hard limits `hard`).
    fn failure(&self, hard: &[(f64, f64); 6], i: usize, r: usize) -> Option<IkFailure> {
        let q = &self.q[r][i];
        let ik = &self.ik[r][i];
        if !ik.reachable {
            Some(IkFailure::OutOfReach { reach: ik.reach })
        } else {
            (0..6)
                .find(|&j| !(q[j] >= hard[j].0 && q[j] <= hard[j].1))
                .map(|j| IkFailure::JointLimit {
                    joint: j + 1,
                    value: q[j],
                })
        }
    }
}

impl Paths {
    /// Pass 2's inputs at evaluated sample `i` (facility times `tau`, flange targets `targets`):
    /// both robots' states on their paths, written into `pair` (no copy of the frames), and
    /// their chord speeds since the previous sample (the IVK speeds at the first) and their IK
    /// failures.
    fn step_into(
        &self,
        ev: &Evaluator,
        targets: &[[FlangeTarget; 2]],
        tau: &[f64],
        hard: &[(f64, f64); 6],
        i: usize,
        pair: &mut [RobotState; 2],
    ) -> ([Joints; 2], [Option<IkFailure>; 2]) {
        let fail = [self.failure(hard, i, 0), self.failure(hard, i, 1)];
        for (r, st) in pair.iter_mut().enumerate() {
            robot_state_into(&ev.arm, &targets[i][r], self.q[r][i], fail[r], st);
        }
        let chord = if i == 0 {
            [pair[0].qd, pair[1].qd]
        } else {
            let dt = tau[i] - tau[i - 1];
            [
                chord_speed(&self.q[0][i], &self.q[0][i - 1], dt),
                chord_speed(&self.q[1][i], &self.q[1][i - 1], dt),
            ]
        };
        (chord, fail)
    }
}

/// Pass 1 for the flange targets of both robots at the evaluated samples (facility times `tau`).
pub fn paths(ev: &Evaluator, targets: &[[FlangeTarget; 2]], tau: &[f64], choice: BranchChoice) -> Paths {
    let n = targets.len();
    let dir = ev.fac.wrist.turn();
    let s46 = ev.arm.wrist_sign_product();
    let preferred = ev.fac.wrist.start();
    let mut paths: [Vec<Joints>; 2] = [Vec::new(), Vec::new()];
    let mut branch = [StartBranch::default(); 2];
    let mut ik_all: [Vec<IkSample>; 2] = [Vec::new(), Vec::new()];
    for r in 0..2 {
        let ik: Vec<IkSample> = targets.iter().map(|t| ik_sample(ev, &t[r])).collect();
        if n == 0 {
            ik_all[r] = ik;
            continue;
        }
        let (path, sb) = match choice {
            BranchChoice::Best => {
                let mut best: Option<((f64, f64), Vec<Joints>, StartBranch)> = None;
                for b in [preferred, preferred.other()] {
                    let mut p = track(&ik, b, None, dir, s46);
                    let (angle, chord, k4, k6) = wrist_key(ev, &p, tau);
                    let key = (angle.max(chord), angle);
                    if best.as_ref().is_none_or(|(bk, _, _)| key < *bk) {
                        for q in p.iter_mut() {
                            q[3] += 2.0 * PI * k4 as f64;
                            q[5] += 2.0 * PI * k6 as f64;
                        }
                        best = Some((
                            key,
                            p,
                            StartBranch {
                                flip: b == WristBranch::Flip,
                                k4,
                                k6,
                            },
                        ));
                    }
                }
                let (_, p, sb) = best.expect("two candidates");
                (p, sb)
            }
            BranchChoice::Near(start) => {
                let s = &start[r];
                let s0 = &ik[0];
                let dist = |b: WristBranch| {
                    let w = s0.br[b.index()];
                    (unwrap_near(w[0], s[3], dir) - s[3]).powi(2)
                        + (w[1] - s[4]).powi(2)
                        + (unwrap_near(w[2], s[5], dir) - s[5]).powi(2)
                };
                let b = if dist(WristBranch::Flip) < dist(WristBranch::Noflip) {
                    WristBranch::Flip
                } else {
                    WristBranch::Noflip
                };
                let p = track(&ik, b, Some(s), dir, s46);
                let k4 = ((p[0][3] - s0.br[b.index()][0]) / (2.0 * PI)).round() as i32;
                let k6 = ((p[0][5] - s0.br[b.index()][2]) / (2.0 * PI)).round() as i32;
                (
                    p,
                    StartBranch {
                        flip: b == WristBranch::Flip,
                        k4,
                        k6,
                    },
                )
            }
        };
        paths[r] = path;
        branch[r] = sb;
        ik_all[r] = ik;
    }
    Paths {
        q: paths,
        ik: ik_all,
        branch,
    }
}

/// Evaluate x on the leg with the thesis' two-point scheme (what the explorer, the SQP and the
/// slicer use); `samples` selects a subset (downsampling), `None` takes every sample.
pub fn evaluate(ev: &Evaluator, d: &LegData, x: [f64; 3], samples: Option<&[usize]>, choice: BranchChoice) -> PathEval {
    evaluate_lx(ev, d, &LegX::new(&ev.fac, x), samples, choice)
}

/// [`evaluate`] for x with curves ([`LegX::with_curves`]): the same path and rows, with the
/// curves' leg rows.
pub fn evaluate_lx(
    ev: &Evaluator,
    d: &LegData,
    lx: &LegX,
    samples: Option<&[usize]>,
    choice: BranchChoice,
) -> PathEval {
    let all: Vec<usize>;
    let idx = match samples {
        Some(s) => s,
        None => {
            all = (0..d.len()).collect();
            &all
        }
    };
    let bs = free_rotations(d, lx, idx);
    let scene = scenes(ev, d, lx, &bs, idx);
    let mut e = evaluate_scenes(ev, d, idx.to_vec(), scene, choice);
    e.leg_rows = curve_rows(ev, d, lx, idx);
    e
}

/// The leg rows of the curves of `lx` over the samples `idx` (none for the lines).
pub fn curve_rows(ev: &Evaluator, d: &LegData, lx: &LegX, idx: &[usize]) -> Vec<LegRow> {
    if lx.curves.k == [0; 3] {
        return Vec::new();
    }
    let tau: Vec<f64> = idx.iter().map(|&k| d.tau[k]).collect();
    crate::curves::leg_rows(&lx.curves, &ev.fac, ev.fac.distance_of(lx.x[2]), &tau)
}

/// Scene poses at the samples `idx` with the thesis' two-point scheme, from the free rotations
/// `bs` of [`free_rotations`].
pub fn scenes(ev: &Evaluator, d: &LegData, lx: &LegX, bs: &[Matrix3<f64>], idx: &[usize]) -> Vec<ScenePose> {
    idx.iter()
        .map(|&k| {
            let (m, p, _) = d.stencil[k];
            let b = StencilRotations {
                at: &bs[k],
                before: &bs[m],
                after: &bs[p],
            };
            let s = Scales {
                length: ev.scale,
                time: ev.fac.time_scale,
            };
            scene_at_with(d, lx, k, b, s)
        })
        .collect()
}

/// Evaluate the path and the rows for given scene poses (one per sample in `samples`, e.g. from
/// the higher-order difference scheme of `map-at`).
pub fn evaluate_scenes(
    ev: &Evaluator,
    d: &LegData,
    samples: Vec<usize>,
    scene: Vec<ScenePose>,
    choice: BranchChoice,
) -> PathEval {
    let n = samples.len();
    let tau: Vec<f64> = samples.iter().map(|&k| d.tau[k]).collect();
    let targets: Vec<[FlangeTarget; 2]> = scene.iter().map(|s| ev.mounts.flange_targets(s)).collect();
    let pp = paths(ev, &targets, &tau, choice);
    let res = sample_reserve(ev, d, &samples, &tau, &pp, &scene);
    let hard = ev.arm.spec.limits();
    let mut robots = Vec::with_capacity(n);
    let mut rows = Vec::with_capacity(n);
    let mut mu = Vec::with_capacity(n);
    let mut failures = Vec::new();
    let mut pair = [RobotState::blank(), RobotState::blank()];
    for i in 0..n {
        let (chord, fail) = pp.step_into(ev, &targets, &tau, &hard, i, &mut pair);
        for (r, f) in fail.iter().enumerate() {
            if let Some(f) = f {
                failures.push((samples[i], r + 1, *f));
            }
        }
        let mut g = [0.0; ROWS];
        match &res {
            Some(res) => ev.rows_with(
                &scene[i],
                &pair,
                d.phase[samples[i]],
                Some(&chord),
                &mut Reserved {
                    inner: &mut ArraySink(&mut g),
                    reserve: res[i],
                },
            ),
            None => ev.rows_with(
                &scene[i],
                &pair,
                d.phase[samples[i]],
                Some(&chord),
                &mut ArraySink(&mut g),
            ),
        }
        robots.push(pair);
        rows.push(g);
        mu.push([ev.mu1(&pair[0]), ev.mu1(&pair[1])]);
    }
    let path = if res.is_some() {
        let q: Vec<[Joints; 2]> = robots.iter().map(|p| [p[0].q, p[1].q]).collect();
        let qd: Vec<[Joints; 2]> = robots.iter().map(|p| [p[0].qd, p[1].qd]).collect();
        path_rows(ev, &tau, &q, &qd)
    } else {
        vec![[f64::NEG_INFINITY; PATH_ROWS]; n]
    };
    PathEval {
        samples,
        scene,
        robots,
        rows,
        reserve: res.unwrap_or_else(|| vec![[0.0; GROUPS]; n]),
        path,
        mu,
        branch: pp.branch,
        failures,
        leg_rows: Vec::new(),
    }
}

/// The between-samples reserve of the evaluated samples from pass 1's paths and the scene
/// ([`crate::path_rows::reserve`]); `None` when the facility judges the samples alone.
fn sample_reserve(
    ev: &Evaluator,
    d: &LegData,
    samples: &[usize],
    tau: &[f64],
    pp: &Paths,
    scene: &[ScenePose],
) -> Option<Vec<[f64; GROUPS]>> {
    if !crate::path_rows::enabled(ev) {
        return None;
    }
    let h = knot_spacing(d, samples);
    Some(reserve(ev, &h, tau, |i| ReserveInput {
        q: [pp.q[0][i], pp.q[1][i]],
        rel: Vec3::from_na(&(scene[i].camera.p - scene[i].target.p)),
        rail: scene[i].rail,
    }))
}

/// The verdict of a whole leg as `map-at` and `map` judge it: every sample, the scene poses by
/// the settings' difference scheme.
pub fn solve_leg(ev: &Evaluator, d: &LegData, x: [f64; 3], set: &MapSettings) -> PathEval {
    solve_leg_lx(ev, d, &LegX::new(&ev.fac, x), set)
}

/// [`solve_leg`] for x with curves.
pub fn solve_leg_lx(ev: &Evaluator, d: &LegData, lx: &LegX, set: &MapSettings) -> PathEval {
    let scene = crate::mapping::scene_of(d, &ev.fac, lx, set);
    let all: Vec<usize> = (0..d.len()).collect();
    let mut e = evaluate_scenes(ev, d, all.clone(), scene, BranchChoice::Best);
    e.leg_rows = curve_rows(ev, d, lx, &all);
    e
}

/// Every free rotation `B_k` that the samples `idx` and their stencil neighbours need, computed
/// once per x (entries no sample needs stay zero).
pub fn free_rotations(d: &LegData, lx: &LegX, idx: &[usize]) -> Vec<Matrix3<f64>> {
    let mut bs = vec![Matrix3::zeros(); d.len()];
    let mut have = vec![false; d.len()];
    for &k in idx {
        let (m, p, _) = d.stencil[k];
        for j in [k, m, p] {
            if !have[j] {
                bs[j] = lx.b(d.tau[j]);
                have[j] = true;
            }
        }
    }
    bs
}

/// What a streaming reduction of the verdict keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reduction {
    /// The whole [`CellSummary`], identical to [`PathEval::summary`].
    Full,
    /// The verdict and, for a feasible x, its cost: the walk stops at the first violated row.
    /// For an infeasible x the summary holds what was found by then: `g_max > 0` (a lower bound
    /// of the worst row), `infeasible_samples >= 1`, and `cost` is NaN.
    Verdict,
}

/// The summary reduction, one row at a time (what [`PathEval::summary`] and the streaming
/// [`reduce_scenes`] share): worst per group, overall worst and where (the earliest sample and
/// the lowest row on ties), infeasible samples, mean cost. NaN rows count as
/// [`NAN_VIOLATION`]. As a [`RowSink`] it prunes exactly: a row whose upper bound is below its
/// group's worst so far (and not positive while the sample is still feasible) cannot change any
/// field.
#[derive(Debug, Clone)]
pub struct Reducer {
    out: CellSummary,
    mode: Reduction,
    sample: usize,
    sample_max: f64,
    n: usize,
    stopped: bool,
    /// Whether each closed sample was infeasible (so that a violated path row of the segment
    /// ending there counts the sample once, [`Reducer::fold_path`]).
    flags: Vec<bool>,
}

impl Reducer {
    pub fn new(mode: Reduction) -> Self {
        Self {
            out: CellSummary::empty(),
            mode,
            sample: 0,
            sample_max: f64::NEG_INFINITY,
            n: 0,
            stopped: false,
            flags: Vec::new(),
        }
    }
    /// Start leg sample `k`.
    #[inline]
    pub fn begin_sample(&mut self, k: usize) {
        self.sample = k;
        self.sample_max = f64::NEG_INFINITY;
    }
    /// Close the sample, with both robots' mu1 (`None` when a verdict-only walk stopped).
    #[inline]
    pub fn end_sample(&mut self, mu: Option<[f64; 2]>) {
        if self.sample_max > 0.0 {
            self.out.infeasible_samples += 1;
        }
        self.flags.push(self.sample_max > 0.0);
        if let Some(m) = mu {
            self.out.cost += 0.5 * (m[0] + m[1]);
        }
        self.n += 1;
    }
    /// Stop a verdict-only walk (the x is infeasible).
    fn stop(&mut self) {
        self.stopped = true;
    }
    /// The summary (mean cost over the samples closed).
    pub fn finish(mut self) -> CellSummary {
        if self.stopped {
            self.out.cost = f64::NAN;
        } else {
            self.out.cost /= self.n.max(1) as f64;
        }
        self.out
    }
    /// Fold the path rows of every segment (`path[i]`: the segment ending at evaluated sample
    /// `samples[i]`) into the summary, after the samples' rows: group maxima, the worst row (a
    /// path row is numbered `ROWS + p`) and where, and a sample whose segment violates a path
    /// row counts as infeasible (once). A verdict-only walk that stopped, or rows all `-inf`,
    /// leave the summary as it is; a verdict-only walk that a path row decides stops here (its
    /// cost is then NaN, as for any infeasible x of such a walk).
    pub fn fold_path(&mut self, samples: &[usize], path: &[[f64; PATH_ROWS]]) {
        if self.stopped {
            return;
        }
        for (i, rows) in path.iter().enumerate() {
            self.sample = samples[i];
            let mut worst = f64::NEG_INFINITY;
            for (p, &v) in rows.iter().enumerate() {
                let row = ROWS + p;
                let v = sanitize(v);
                worst = worst.max(v);
                let g = group_of(row);
                if v > self.out.group_max[g] {
                    self.out.group_max[g] = v;
                }
                if v > self.out.g_max {
                    self.out.g_max = v;
                    self.out.worst_row = row;
                    self.out.worst_sample = self.sample;
                }
            }
            if worst > 0.0 && !self.flags.get(i).copied().unwrap_or(false) {
                self.out.infeasible_samples += 1;
                if let Some(f) = self.flags.get_mut(i) {
                    *f = true;
                }
            }
        }
        if self.mode == Reduction::Verdict && self.out.g_max > 0.0 {
            self.stop();
        }
    }

    /// Whether a verdict-only walk has its answer.
    #[inline]
    pub fn decided(&self) -> bool {
        self.mode == Reduction::Verdict && (self.sample_max > 0.0 || self.out.g_max > 0.0)
    }
}

impl RowSink for Reducer {
    const PRUNES: bool = true;
    // Per group only the worst row (the lowest on ties) can change a field, and a row below the
    // group's worst so far can change none.
    const GROUP_WORST: bool = true;
    #[inline]
    fn put(&mut self, group: usize, row: usize, v: f64) {
        let v = sanitize(v);
        if v > self.out.group_max[group] {
            self.out.group_max[group] = v;
        }
        if v > self.sample_max {
            self.sample_max = v;
        }
        if v > self.out.g_max {
            self.out.g_max = v;
            self.out.worst_row = row;
            self.out.worst_sample = self.sample;
        }
    }
    #[inline]
    fn threshold(&self, group: usize) -> f64 {
        let gm = self.out.group_max[group];
        if self.sample_max > 0.0 {
            gm
        } else {
            gm.min(0.0)
        }
    }
    #[inline]
    fn done(&mut self) -> bool {
        self.decided()
    }
}

/// The row index the verdict-only pre-pass of [`reduce_scenes`] reports with a violation it
/// finds before the full rows (it knows the group, not the row; such a summary only says that
/// the x is infeasible).
const UNNAMED_ROW: usize = 0;

/// The verdict of given scene poses reduced while walking (no per-sample storage; the
/// explorer's fast CPU path, [`crate::explore::fast`]). With [`Reduction::Full`] the result is
/// identical to `evaluate_scenes(..).summary()`; with [`Reduction::Verdict`] an infeasible x is
/// reported at its first violation, after a check of the rows that pass 1 already knows (joint
/// angles, the chord part of the joint speeds, the phase) over every sample.
pub fn reduce_scenes(
    ev: &Evaluator,
    d: &LegData,
    samples: &[usize],
    scene: &[ScenePose],
    choice: BranchChoice,
    mode: Reduction,
) -> CellSummary {
    let n = samples.len();
    let tau: Vec<f64> = samples.iter().map(|&k| d.tau[k]).collect();
    let targets: Vec<[FlangeTarget; 2]> = scene.iter().map(|s| ev.mounts.flange_targets(s)).collect();
    let pp = paths(ev, &targets, &tau, choice);
    let mut red = Reducer::new(mode);
    if mode == Reduction::Verdict {
        // Rows known from pass 1 alone: a violation there decides without FK.
        for i in 0..n {
            red.begin_sample(samples[i]);
            for r in 0..2 {
                let q = &pp.q[r][i];
                let chord = (i > 0).then(|| chord_speed(q, &pp.q[r][i - 1], tau[i] - tau[i - 1]));
                for j in 0..6 {
                    for v in ev.joint_angle_rows(j, q[j]) {
                        red.put(Group::JointAngle.index(), UNNAMED_ROW, v);
                    }
                    if let Some(c) = chord {
                        // The speed rows are max(IVK, chord) against the limit: at least this.
                        red.put(Group::JointSpeed.index(), UNNAMED_ROW, ev.speed_row(j, c[j].abs()));
                    }
                }
            }
            red.put(Group::NoShadow.index(), UNNAMED_ROW, ev.phase_row(d.phase[samples[i]]));
            if red.decided() {
                red.end_sample(None);
                red.stop();
                return red.finish();
            }
        }
        red = Reducer::new(mode);
    }
    let hard = ev.arm.spec.limits();
    let res = sample_reserve(ev, d, samples, &tau, &pp, scene);
    let mut pair = [RobotState::blank(), RobotState::blank()];
    // Joints and IVK speeds per sample, for the path rows after the walk.
    let mut qs: Vec<[Joints; 2]> = Vec::with_capacity(if res.is_some() { n } else { 0 });
    let mut qds: Vec<[Joints; 2]> = Vec::with_capacity(qs.capacity());
    for i in 0..n {
        let (chord, _) = pp.step_into(ev, &targets, &tau, &hard, i, &mut pair);
        red.begin_sample(samples[i]);
        match &res {
            Some(res) => {
                ev.rows_with(
                    &scene[i],
                    &pair,
                    d.phase[samples[i]],
                    Some(&chord),
                    &mut Reserved {
                        inner: &mut red,
                        reserve: res[i],
                    },
                );
                qs.push([pair[0].q, pair[1].q]);
                qds.push([pair[0].qd, pair[1].qd]);
            }
            None => ev.rows_with(&scene[i], &pair, d.phase[samples[i]], Some(&chord), &mut red),
        }
        if red.decided() {
            red.end_sample(None);
            red.stop();
            return red.finish();
        }
        red.end_sample(Some([ev.mu1(&pair[0]), ev.mu1(&pair[1])]));
    }
    if res.is_some() {
        red.fold_path(samples, &path_rows(ev, &tau, &qs, &qds));
    }
    red.finish()
}

/// Rows a violation of which the pre-check of [`classify_scenes`] trusts: a finite value above
/// this [m, rad] at principal joint angles is a violation on the path too (the two differ only
/// by the rounding of `sin`/`cos` of `q` against `q + 2 pi k`).
pub const PRECHECK_TOLERANCE: f64 = crate::tolerance::ROW;

/// Samples the pre-check of [`classify_scenes`] tries besides the neighbour's violated sample
/// (evenly spaced, both ends).
pub const PRECHECK_PROBES: usize = 8;

/// The sink of the pre-check: the first finite row of groups 2–6 above [`PRECHECK_TOLERANCE`].
struct PathFreeSink {
    found: Option<(f64, usize)>,
}

impl RowSink for PathFreeSink {
    const PRUNES: bool = true;
    #[inline]
    fn put(&mut self, group: usize, row: usize, v: f64) {
        if group >= Group::Reach.index() && self.found.is_none() && v.is_finite() && v > PRECHECK_TOLERANCE {
            self.found = Some((v, row));
        }
    }
    #[inline]
    fn threshold(&self, _group: usize) -> f64 {
        PRECHECK_TOLERANCE
    }
    #[inline]
    fn done(&mut self) -> bool {
        self.found.is_some()
    }
}

/// A violated path-free row at evaluated sample `i`, if one is found: the rows of groups 2–6
/// (reach, robot–robot, robot–cage, robot–lamp, no-shadow) depend on the flange targets and on
/// the positions of joints 1–3, the wrist centre and the flange only. Those are the same for
/// both wrist branches and every 2 pi multiple, so they need no path: the start choice and the
/// previous samples cannot change them. Returns (value, row).
pub fn path_free_violation(
    ev: &Evaluator,
    d: &LegData,
    samples: &[usize],
    scene: &[ScenePose],
    i: usize,
) -> Option<(f64, usize)> {
    let targets = ev.mounts.flange_targets(&scene[i]);
    // Joint speeds are not needed (groups 0-1 are skipped): no IVK.
    let st = |r: usize| {
        let s = ik_sample(ev, &targets[r]);
        let w = s.br[0];
        let q = [s.q123[0], s.q123[1], s.q123[2], w[0], w[1], w[2]];
        let wc = ev.arm.wrist_centre_of(&targets[r].pose);
        RobotState::new(ev.arm.fk_frames(&q), q, [0.0; 6], &wc, None)
    };
    let pair = [st(0), st(1)];
    let mut sink = PathFreeSink { found: None };
    ev.rows_with(&scene[i], &pair, d.phase[samples[i]], None, &mut sink);
    sink.found
}

/// What the previous x of a walk over neighbouring x (the explorer's cells along x3) tells the
/// pre-check of [`classify_scenes`]: neighbours mostly share their verdict, so after a feasible
/// x the pre-check (wasted on a feasible x) is skipped, and after a violated one the sample of
/// its violation is tried first.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Neighbour {
    /// No neighbour evaluated yet: every probe.
    #[default]
    Unknown,
    /// The neighbour was feasible: no pre-check, the verdict walk at once.
    Feasible,
    /// The neighbour was violated at this evaluated sample: that sample first, then the probes.
    ViolatedAt(usize),
}

/// The verdict and the cost of given scene poses ([`Reduction::Verdict`] of [`reduce_scenes`])
/// with a pre-check first, unless the neighbour was feasible: the path-free rows
/// ([`path_free_violation`]) at the sample where the neighbour was violated and at
/// [`PRECHECK_PROBES`] evenly spaced samples. A violation found there decides the x without
/// pass 1; otherwise the verdict walk runs. `neighbour` is updated to this x. The verdict is
/// the reference's on every x whatever `neighbour` says (it only orders the work), and the cost
/// of a feasible x is identical; for an infeasible x the summary holds one violated row as
/// found (`g_max > 0`, `infeasible_samples = 1`, cost NaN).
pub fn classify_scenes(
    ev: &Evaluator,
    d: &LegData,
    samples: &[usize],
    scene: &[ScenePose],
    neighbour: &mut Neighbour,
) -> CellSummary {
    if let Some(s) = precheck(ev, d, samples, scene, neighbour) {
        return s;
    }
    let s = reduce_scenes(ev, d, samples, scene, BranchChoice::Best, Reduction::Verdict);
    *neighbour = Neighbour::after(samples, &s);
    s
}

/// The pre-check of [`classify_scenes`] alone: unless `neighbour` is feasible, the path-free
/// rows at the neighbour's violated sample and at [`PRECHECK_PROBES`] evenly spaced samples.
/// A violation found decides the x (the summary of [`classify_scenes`], `neighbour` updated);
/// `None` leaves `neighbour` as it was.
pub fn precheck(
    ev: &Evaluator,
    d: &LegData,
    samples: &[usize],
    scene: &[ScenePose],
    neighbour: &mut Neighbour,
) -> Option<CellSummary> {
    let n = samples.len();
    let probes = match neighbour {
        Neighbour::Feasible => 0,
        _ => PRECHECK_PROBES.min(n),
    };
    let first = match *neighbour {
        Neighbour::ViolatedAt(h) if h < n => Some(h),
        _ => None,
    };
    let spaced = (0..probes).map(|j| if probes > 1 { j * (n - 1) / (probes - 1) } else { 0 });
    for i in first.into_iter().chain(spaced.filter(|&i| Some(i) != first)) {
        if let Some((v, row)) = path_free_violation(ev, d, samples, scene, i) {
            *neighbour = Neighbour::ViolatedAt(i);
            let mut red = Reducer::new(Reduction::Verdict);
            red.begin_sample(samples[i]);
            red.put(crate::constraints::group_of(row), row, v);
            red.end_sample(None);
            red.stop();
            return Some(red.finish());
        }
    }
    None
}

impl Neighbour {
    /// What an x with verdict summary `s` over `samples` tells the next x.
    pub fn after(samples: &[usize], s: &CellSummary) -> Neighbour {
        if s.feasible() {
            Neighbour::Feasible
        } else {
            samples
                .iter()
                .position(|&k| k == s.worst_sample)
                .map_or(Neighbour::Unknown, Neighbour::ViolatedAt)
        }
    }
}

/// The verdict reduced to a cell summary (the explorer's CPU path).
pub fn summarize(ev: &Evaluator, d: &LegData, x: [f64; 3], samples: Option<&[usize]>) -> CellSummary {
    evaluate(ev, d, x, samples, BranchChoice::Best).summary()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_multiple_centres_the_path_in_the_limits() {
        // A path spanning [2.5, 3.5] against [-3.4, 3.4]: k = 0 is worst 0.1, k = -1 puts it at
        // [-3.78, -2.78]: worst 0.38. k = 0 wins.
        let (k, w) = best_multiple(2.5, 3.5, -3.4, 3.4);
        assert_eq!(k, 0);
        assert!((w - 0.1).abs() < 1e-12);
        // Entirely beyond the upper limit: shift down one turn.
        let (k, w) = best_multiple(4.0, 4.5, -3.4, 3.4);
        assert_eq!(k, -1);
        assert!((w - (-3.4 - (4.0 - 2.0 * PI))).abs() < 1e-12 || w <= 0.0);
        // Exhaustive check of optimality over a range of spans.
        for i in 0..200 {
            let qmin = -10.0 + 0.1 * i as f64;
            for span in [0.0, 0.5, 3.0, 7.0] {
                let qmax = qmin + span;
                let (k, w) = best_multiple(qmin, qmax, -3.4, 3.4);
                for kk in -5..=5 {
                    let wk = (qmax + 2.0 * PI * kk as f64 - 3.4).max(-3.4 - qmin - 2.0 * PI * kk as f64);
                    assert!(w <= wk + 1e-12, "k={k} w={w} but k={kk} gives {wk}");
                }
            }
        }
    }

    #[test]
    fn nan_counts_as_violated() {
        assert_eq!(sanitize(f64::NAN), NAN_VIOLATION);
        assert_eq!(sanitize(-1.0), -1.0);
    }
}
