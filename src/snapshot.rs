//! Digital-twin snapshot (thesis fig. 7): the facility at one sample of a mapped leg — cage, both
//! arms as their collision capsules, lamp, mockup, camera frustum — drawn from above (x–y) and
//! from the side (x–z), with the five most critical constraints of that sample. The cage is the
//! dark outline (drawn with 0.3 m of floor space around it), the lamp beam the pale band along
//! the lamp axis (collimated, as wide as the lamp, towards the scene) up to where the axis leaves
//! the cage and clipped to the cage's outline, the mockup the brown outline of its scaled
//! ellipsoid at the target pose (the convex hull of its projected surface), the lamp drawn last
//! with a black edge so no arm hides it, and a legend under the views names every element. The
//! title gives the sample's mission and facility times [s].
//!
//! Input: a folder written by `map` or `map-at` (`legs/ID/trajectory.csv`, `facility.toml`,
//! `solution.json`). The poses are recomputed by FK of the mapped joints. This module returns
//! the figure's data ([`Snapshot`]); `crate::plot::twin` draws it (the caller, `app::snapshot`,
//! calls both).

use crate::constraints::Capsule;
use crate::facility::Facility;
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::mapping::{RobotState, ScenePose};
use crate::roles::Robot;
use crate::rotation::Pose;
use std::path::{Path, PathBuf};

/// Snapshot errors name the file.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    #[error(transparent)]
    Product(#[from] crate::products::ProductError),
    #[error(transparent)]
    Facility(#[from] crate::facility::FacilityError),
    #[error(transparent)]
    Piece(#[from] crate::products::PieceError),
}

fn input(path: &Path, message: impl Into<String>) -> SnapshotError {
    SnapshotError::Input {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// One row of `trajectory.csv` as needed here.
struct Row {
    q: [Joints; 2],
    qd: [Joints; 2],
    t: f64,
    t_facility: f64,
    /// Robot 1's rail position [m].
    rail: f64,
}

fn read_row(path: &Path, k: usize, roles: crate::roles::Roles) -> Result<Row, SnapshotError> {
    let rows = crate::products::TrajectoryRow::read_all(path)?;
    let Some(r) = rows.get(k) else {
        let n = rows.len();
        return Err(input(
            path,
            format!(
                "sample {k} does not exist: the leg has {n} samples (0..{})",
                n.saturating_sub(1)
            ),
        ));
    };
    Ok(Row {
        q: r.q(roles),
        qd: r.dq(roles),
        t: r.t_mission,
        t_facility: r.t_facility,
        rail: r.rail,
    })
}

/// The snapshot of one sample: what the figure shows (drawn by the caller into [`Snapshot::path`],
/// e.g. with `crate::plot::twin`) and the text report around it.
pub struct Snapshot {
    pub facility: Facility,
    /// Both arms' collision capsules (robot 1 first) and the lamp's, in F.
    pub caps: [[Capsule; 6]; 2],
    pub lamp: Capsule,
    pub camera: Pose,
    pub target: Pose,
    /// The mockup's semi-axes at the leg's scale [m].
    pub semi_axes: [f64; 3],
    pub title: String,
    /// Where the figure goes: `out/snapshot_ID_K.png`.
    pub path: PathBuf,
    /// The report's five most critical rows (before the `wrote` line).
    rows: String,
    /// The report's closing verdict line (after the `wrote` line).
    verdict: String,
}

impl Snapshot {
    /// The text report: the five most critical rows, the `wrote` line of [`Snapshot::path`] and,
    /// last, the verdict line of that sample (`FEASIBLE` when every row is `<= 0`).
    pub fn report(&self) -> String {
        format!("{}wrote {}\n{}", self.rows, self.path.display(), self.verdict)
    }
}

/// The snapshot of `dir/legs/ID` at sample `k`, its figure to go into `out/snapshot_ID_K.png`
/// (the mapped folder is only read; nothing is written here).
pub fn compute(dir: &Path, leg: &str, k: usize, out: &Path) -> Result<Snapshot, SnapshotError> {
    let ld = dir.join("legs").join(leg);
    let sol_path = ld.join("solution.json");
    let sol = crate::products::SolutionHead::read(&sol_path)?;
    let (scale, hem) = (sol.scale, sol.hemisphere);
    let fac = Facility::load(&ld.join("facility.toml"))?;
    let row = read_row(&ld.join("trajectory.csv"), k, fac.roles)?;
    let model = LegModel::new(&fac, scale, hem);
    let (arm, ev) = (model.arm(), model.evaluator());
    // The rail robot's base where the rail is at this sample (its planned position unless the rail
    // follows a curve: `trajectory.csv`'s rail column).
    let rail_offset = row.rail - fac.rail.position;
    let (camera, target) = model.payload_poses(&row.q[0], &row.q[1], row.rail);
    let state = |i: usize| {
        let frames = arm.fk_frames(&row.q[i]);
        let wc = frames.wrist_centre();
        RobotState::new(frames, row.q[i], row.qd[i], &wc, None)
    };
    let robots = [state(0), state(1)];
    let scene = ScenePose::at_rest(camera, target, rail_offset, 0.0);
    // The verdict's rows at this sample as the map judged them (crate::view::piece_rows): the
    // mapped path's joints, IVK and chord speeds, the between-samples reserve, the path rows of
    // the segment ending here.
    let piece = crate::products::read_piece(&ld)?;
    let phase: Vec<f64> = crate::products::TrajectoryRow::read_all(&ld.join("trajectory.csv"))?
        .iter()
        .map(|r| r.phase_deg)
        .collect();
    let g = crate::view::piece_rows(&piece, &phase).swap_remove(k);
    let mut order: Vec<usize> = (0..g.len()).collect();
    order.sort_by(|a, b| g[*b].total_cmp(&g[*a]));
    let nm = crate::constraints::all_names(fac.roles);
    let mut text = format!(
        "leg {leg}, sample {k} (t = {} s): five most critical constraints (g <= 0 is satisfied)\n",
        row.t
    );
    for &i in order.iter().take(5) {
        let unit = crate::constraints::LAYOUT[crate::constraints::group_of(i)].unit;
        text.push_str(&format!("  {:<40} {:>+10.4} {unit}\n", nm[i], g[i]));
    }
    let caps = Robot::BOTH.map(|r| ev.capsules(r, &robots[r.index()], &scene));
    let path = out.join(format!("snapshot_{leg}_{k}.png"));
    let a = fac.mockup.semi_axes.map(|x| x * scale);
    let title = format!(
        "Digital twin, leg {leg} sample {k}: t = {:.1} s (mission), {:.2} s (facility)",
        row.t, row.t_facility
    );
    // The closing verdict line (issue 30): this sample's worst row, and the piece's verdict.
    let w = order[0];
    let piece = match (sol.verdict_written, sol.feasible) {
        (false, _) => "the piece's solution.json carries no verdict (counted infeasible)",
        (true, true) => "the piece is feasible on every sample",
        (true, false) => "the piece fails the verdict on some sample",
    };
    let verdict = format!(
        "{}: sample {k} of leg {leg}: worst row {} = {:+.4} {}; {piece}\n",
        if g[w] <= 0.0 { "FEASIBLE" } else { "INFEASIBLE" },
        nm[w],
        g[w],
        crate::constraints::ALL_LAYOUT[crate::constraints::group_of(w)].unit
    );
    Ok(Snapshot {
        lamp: ev.lamp,
        facility: fac,
        caps,
        camera,
        target,
        semi_axes: a,
        title,
        path,
        rows: text,
        verdict,
    })
}
