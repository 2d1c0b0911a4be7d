//! Diagnosis of a leg the setup planner cannot map whole (issue #28): which row binds, and can
//! any degree of freedom move it?
//!
//! **Which rows no DOF changes.** The decision is x = (x1, x2, x3) and the setup (lamp pose,
//! robot 1's rail position). In the facility frame F ([`crate::mapping`]) every mission vector
//! of sample k enters through the one rotation `R_k = B_k A_k` (`A_k` from the Sun direction
//! and the lamp axis, `B_k = Rot(s_F, x1 + x2 tau_k)`), and the target centre `p_T` (x3 and the
//! lamp pose) is a translation of the whole scene:
//! - camera lens `p_C = p_T + dL R_k r_k`, camera attitude `C_FC = R_k C_NC`, so robot 1's flange
//!   (the camera mount, fixed in C) is `p_C - C_FC o` with `o` the lens offset in C;
//! - mockup capsule centred at `p_T` along `C_FT e_x = R_k C_NT e_x`, radius `dL max(b, c)` and
//!   half-length `dL (a - max(b, c))`.
//!
//! The distance between two capsules is invariant under a common rotation and translation, so
//! the camera–mockup row `robots.robot1.payload.robot2.payload = m_r - dist(camera, mockup)` is
//! a function of (r_k, C_NC, C_NT, dL, the camera mount, the body) only: no x, lamp pose or rail
//! changes it (where robot 1 reaches its pose; where it does not, a reach row is violated
//! instead, so the leg fails either way). The no-shadow row `phase_min - phase_k` depends on the
//! mission alone (r_k and the Sun direction), not even on dL. Every other row depends on the
//! joint angles, the base positions, the lamp or the target centre, which the DOF move. These
//! two rows are computed here by the same arithmetic the verdict uses
//! ([`Evaluator::payload_cap`], [`Evaluator::phase_row`]), per sample, at any x.
//!
//! **Scales at which a fixed row holds.** The separation row at sample k is
//! `m_r + rho_c + dL rho_M - segdist(camera(dL), mockup(dL))`; with a spherical mockup and the
//! lens as the camera's nearest point it is `m_r + rho_c - dL (|r_k| - a)`, linear in dL, so it
//! holds for `dL >= (m_r + rho_c) / min_k (|r_k| - a)` ([`linear_separation_bound`]). For the
//! general capsule pair the set of dL where the maximum over samples is `<= 0` is found by
//! [`scale_intervals`] (a log-spaced scan, then bisection in log dL of each sign change) on the
//! exact row. The phase row has no such scale. Units: m for the separation, rad for the phase,
//! dL in facility m per mission m.
//!
//! A leg with a violated fixed row is "unmappable at this scale"; otherwise its binding row is
//! the planner's least violation with lines (`x1 + x2 tau`, constant x3, fixed rail), which
//! finer lamp poses and curves (`plan --curves K`) may lower; the planner spends neither on a
//! leg with a violated fixed row ([`fixed_row_violated`]).

use crate::constraints::{names, Evaluator, Group, SceneRows, GROUP_RANGES};
use crate::facility::Facility;
use crate::kernel::Vec3;
use crate::leg::LegModel;
use crate::mapping::{LegData, LegX, X3_RANGE};
use crate::roles::Robot;

/// Row index of `robots.robot1.payload.robot2.payload` (6 x 6 capsule pairs, payload last).
pub const SEPARATION_ROW: usize = GROUP_RANGES[Group::RobotRobot.index()].0 + 6 * 5 + 5;
/// Row index of `no_shadow.phase`.
pub const PHASE_ROW: usize = GROUP_RANGES[Group::NoShadow.index()].0;

/// Whether row `i` is one no DOF (x, lamp pose, rail) changes at a given scale.
pub fn dof_independent(i: usize) -> bool {
    i == SEPARATION_ROW || i == PHASE_ROW
}

/// Diagnosis classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiagnosisClass {
    /// A DOF-independent row is violated on some sample: no setup or x maps the leg at this dL.
    UnmappableAtThisScale,
    /// Only DOF-dependent rows bind: the least violation reached with lines.
    LeastViolationWithLines,
}

/// A DOF-independent row of the leg at the planned scale.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FixedRow {
    pub row: String,
    /// Worst value over the leg's samples (m or rad) and the sample where it occurs.
    pub value: f64,
    pub sample: usize,
    /// dL intervals (facility m per mission m) inside `searched` on which the row holds on every
    /// sample; empty: none (the phase row never has one).
    pub holds_on: Vec<[f64; 2]>,
    pub searched: [f64; 2],
    /// Closed form `dL >= (m_r + rho_c) / min_k(|r_k| - a)` (spherical mockup, lens nearest),
    /// separation row only.
    pub linear_bound: Option<f64>,
}

/// The diagnosis of one leg that has no feasible setup.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Diagnosis {
    pub class: DiagnosisClass,
    /// The planner's least-violation row over every candidate setup, and its value.
    pub binding_row: String,
    pub binding_value: f64,
    pub binding_dof_independent: bool,
    /// The DOF-independent rows that are violated at this scale.
    pub fixed_rows: Vec<FixedRow>,
    /// One line for the console and the table.
    pub summary: String,
    /// The least violation reached with curves (`plan --curves`), and its row.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves_value: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves_row: Option<String>,
}

impl Diagnosis {
    /// Add the least violation reached with curves on the `candidates` least-violating setups.
    pub fn with_curves(&mut self, spec: &crate::curves::CurveSpec, candidates: usize, value: f64, row: &str) {
        self.curves_value = Some(value);
        self.curves_row = Some(row.to_string());
        if self.class == DiagnosisClass::LeastViolationWithLines {
            self.summary = format!(
                "least violation with lines {:.4} ({}), with curves ({} coefficients on {}, {} setups) {value:.4} ({row}); DOF-dependent rows, no curve of this size maps it",
                self.binding_value,
                self.binding_row,
                spec.k,
                spec.dofs.label(),
                candidates
            );
        }
    }
}

/// Per-sample values of the two DOF-independent rows on `model` (its scale): (separation [m],
/// phase [rad]). `d` is the leg's data for any lamp axis (both rows are invariant under it).
pub fn fixed_rows(model: &LegModel, d: &LegData) -> Vec<[f64; 2]> {
    fixed_rows_of(model.evaluator(), d)
}

/// [`fixed_rows`] with an evaluator already built (any setup of the leg: the rows do not depend
/// on it).
pub fn fixed_rows_of(ev: &Evaluator, d: &LegData) -> Vec<[f64; 2]> {
    let fac = ev.facility();
    // Any x: the rows are invariant under R_k and p_T (module doc).
    let lx = LegX::new(fac, [0.0, 0.0, X3_RANGE.0]);
    let idx: Vec<usize> = (0..d.len()).collect();
    let bs = crate::verdict::free_rotations(d, &lx, &idx);
    let scenes = crate::verdict::scenes(ev, d, &lx, &bs, &idx);
    let mr = fac.margins.robot;
    scenes
        .iter()
        .enumerate()
        .map(|(k, sc)| {
            let s = SceneRows::of(sc);
            let flange = sc.camera.compose(&ev.mounts.flange_in_camera).p;
            let cam = ev.payload_cap(Robot::Camera, Vec3::splat(&flange), &s);
            let mock = ev.payload_cap(Robot::Mockup, s.target, &s);
            [mr - cam.distance(&mock), ev.phase_row(d.phase[k])]
        })
        .collect()
}

/// Whether a DOF-independent row is violated on some sample of `model` (its scale): then no
/// setup, lamp refinement or curve can map the leg, and the planner does not try them.
pub fn fixed_row_violated(model: &LegModel, d: &LegData) -> bool {
    fixed_row_violated_of(model.evaluator(), d)
}

/// [`fixed_row_violated`] with an evaluator already built.
pub fn fixed_row_violated_of(ev: &Evaluator, d: &LegData) -> bool {
    fixed_rows_of(ev, d).iter().any(|r| r[0] > 0.0 || r[1] > 0.0)
}

/// Worst value and its sample of column `c` of [`fixed_rows`].
fn worst(rows: &[[f64; 2]], c: usize) -> (f64, usize) {
    rows.iter().enumerate().fold(
        (f64::NEG_INFINITY, 0),
        |acc, (k, r)| if r[c] > acc.0 { (r[c], k) } else { acc },
    )
}

/// `(m_r + rho_c) / min_k(|r_k| - a)` (module doc), `None` when some `|r_k| <= a`.
pub fn linear_separation_bound(fac: &Facility, d: &LegData) -> Option<f64> {
    let a = fac.mockup.semi_axes.iter().cloned().fold(0.0, f64::max);
    let m = d.ar.iter().map(|r| r.norm() - a).fold(f64::INFINITY, f64::min);
    (m > 0.0).then(|| (fac.margins.robot + fac.camera_mount.body_radius) / m)
}

/// Log-spaced scales from `lo` to `hi` inclusive (`n >= 2`).
pub fn log_scales(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n)
        .map(|i| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// The dL intervals on which `holds(dL)` is true, from a verdict at each of `scan` (increasing):
/// every change of verdict between neighbours is bisected in log dL until the bracket's ratio is
/// below `1 + rel`; the interval ends are the last scales that hold. Assumes at most one change
/// of verdict between two scan points (a feasible island narrower than the scan step is missed).
/// Returns the intervals and the number of `holds` calls made by the bisection.
pub fn scale_intervals<E>(
    scan: &[f64],
    verdicts: &[bool],
    rel: f64,
    holds: &mut dyn FnMut(f64) -> Result<bool, E>,
) -> Result<(Vec<[f64; 2]>, usize), E> {
    let mut calls = 0;
    let mut bisect = |mut ok: f64, mut bad: f64| -> Result<f64, E> {
        while (ok / bad).max(bad / ok) > 1.0 + rel {
            let mid = (ok * bad).sqrt();
            calls += 1;
            if holds(mid)? {
                ok = mid;
            } else {
                bad = mid;
            }
        }
        Ok(ok)
    };
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    for i in 0..scan.len() {
        match (verdicts[i], i > 0 && verdicts[i - 1]) {
            (true, false) => start = Some(if i == 0 { scan[0] } else { bisect(scan[i], scan[i - 1])? }),
            (false, true) => {
                let end = bisect(scan[i - 1], scan[i])?;
                out.push([start.take().expect("open interval"), end]);
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push([s, *scan.last().expect("scan")]);
    }
    Ok((out, calls))
}

/// Scan range of the fixed rows' scales (facility m per mission m).
pub const FIXED_SCAN: [f64; 2] = [1e-5, 1.0];

/// Diagnose a leg with no feasible setup on `model` (its scale): the planner's least-violation
/// row `binding` (name) with value `binding_value`, and the DOF-independent rows recomputed here
/// (and at the scales of a scan).
pub fn diagnose(model: &LegModel, d: &LegData, binding: &str, binding_value: f64) -> Diagnosis {
    let rows = fixed_rows(model, d);
    let all = names(model.facility().roles);
    let mut fixed = Vec::new();
    for (c, row) in [(0, SEPARATION_ROW), (1, PHASE_ROW)] {
        let (value, sample) = worst(&rows, c);
        if value <= 0.0 {
            continue;
        }
        let scan = log_scales(FIXED_SCAN[0], FIXED_SCAN[1], 61);
        let mut holds = |s: f64| -> Result<bool, std::convert::Infallible> {
            Ok(worst(&fixed_rows(&model.at_scale(s), d), c).0 <= 0.0)
        };
        let verdicts: Vec<bool> = scan.iter().map(|&s| holds(s).expect("infallible")).collect();
        let (holds_on, _) = scale_intervals(&scan, &verdicts, 1e-4, &mut holds).expect("infallible");
        fixed.push(FixedRow {
            row: all[row].clone(),
            value,
            sample,
            holds_on,
            searched: FIXED_SCAN,
            linear_bound: (row == SEPARATION_ROW)
                .then(|| linear_separation_bound(model.facility(), d))
                .flatten(),
        });
    }
    let binding_dof_independent = all.iter().position(|n| n == binding).is_some_and(dof_independent);
    let (class, summary) = if let Some(f) = fixed.first() {
        let at = if f.holds_on.is_empty() {
            "no scale in 1e-5..1 clears it (the phase row does not depend on dL)".to_string()
        } else {
            let iv: Vec<String> = f
                .holds_on
                .iter()
                .map(|[a, b]| format!("1/{:.0}..1/{:.0}", 1.0 / a, 1.0 / b))
                .collect();
            format!("it holds for dL in {}", iv.join(", "))
        };
        (
            DiagnosisClass::UnmappableAtThisScale,
            format!(
                "unmappable at this scale: {} = {:.4} (sample {}) no DOF changes; {at}",
                f.row, f.value, f.sample
            ),
        )
    } else {
        (
            DiagnosisClass::LeastViolationWithLines,
            format!(
                "least violation with lines {binding_value:.4} ({binding}), a DOF-dependent row; curves or a moving rail (`plan --curves K`) might help"
            ),
        )
    };
    Diagnosis {
        class,
        binding_row: binding.to_string(),
        binding_value,
        binding_dof_independent,
        fixed_rows: fixed,
        summary,
        curves_value: None,
        curves_row: None,
    }
}
