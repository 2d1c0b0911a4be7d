//! The exporters of a mapped folder, as commands: `dataset` (frames, labels, masks, jobs, then
//! the robot runs and cells of the same pieces), `robot` (the runs and cells of every piece),
//! `urdf`, `urdf-leg`, `view`, `relabel`, `clean` and `snapshot`.
//!
//! Each takes a request (what the typed arguments say) and the staging folder it writes into
//! (the binary's output set renames it into place), and returns the exporter's summary for the
//! binary to print. A mapped folder is only read. The body is never assumed silently: the
//! binary resolves it first ([`super::export_body`]) and the request carries the result.

use super::{AppError, ExportBody};
use crate::dataset::{DatasetSummary, ExportOptions};
use crate::facility::Facility;
use crate::robot::ros::RobotOptions;
pub use crate::robot::ros::{JobPolicy, RobotExportSummary, RosFlavour};
use crate::robot::urdf::MockupPlacement;
use crate::roles::Hemisphere;
use std::path::Path;

/// `dataset`: what to export of the mapped folder `map_dir`.
#[derive(Debug, Clone)]
pub struct DatasetRequest<'a> {
    pub map_dir: &'a Path,
    /// The frames, labels, masks and per-robot jobs.
    pub images: ExportOptions,
    /// The body the lab mounts (resolved by [`super::export_body`]).
    pub body: &'a ExportBody,
    /// The coordinated INFORM jobs where the pulses are placeholders.
    pub policy: JobPolicy,
}

/// What `dataset` wrote: the images' summary, and the robot export of the pieces it exported
/// (`None` when it exported none).
#[derive(Debug)]
pub struct DatasetExport {
    pub images: DatasetSummary,
    pub robot: Option<RobotExportSummary>,
}

/// `dataset`: frames, labels and jobs, then the robot trajectories and cells of the same pieces
/// (a piece the dataset skipped gets none), all into `out`.
pub fn dataset_cmd(req: &DatasetRequest, out: &Path) -> Result<DatasetExport, AppError> {
    let images = crate::dataset::export_with(req.map_dir, out, &req.images)?;
    let folders: Vec<String> = images.legs.iter().map(|l| l.folder.clone()).collect();
    if folders.is_empty() {
        return Ok(DatasetExport { images, robot: None });
    }
    let robot = out.join("robot");
    let mut ro = RobotOptions::new(req.images.every, req.policy);
    ro.pieces = Some(folders.clone());
    ro.body_assumed = Some(req.body.assumed);
    ro.body_notice = req.body.notice.clone();
    ro.rehearsal_figure = Some(rehearsal_figure);
    let r = crate::robot::ros::export_all_with(req.map_dir, &robot, &ro)?;
    for f in &folders {
        crate::robot::urdf::write_pieces(req.map_dir, Some(f), &robot)?;
    }
    Ok(DatasetExport { images, robot: Some(r) })
}

/// The rehearsal figure of every exported piece (`plot::rehearsal`).
fn rehearsal_figure(
    path: &Path,
    r: &crate::robot::rehearse::Rehearsal,
    trace: &crate::robot::rehearse::Trace,
    run: &crate::robot::run::Run,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    Ok(crate::plot::rehearsal::figure(path, r, trace, run)?)
}

/// `robot`: what to export of the mapped folder `map_dir`.
#[derive(Debug, Clone)]
pub struct RobotRequest<'a> {
    pub map_dir: &'a Path,
    /// Every `every`-th sample of a piece.
    pub every: usize,
    pub policy: JobPolicy,
    pub flavour: RosFlavour,
    /// Write a run that is not runnable as runnable all the same (`--export-violating`).
    pub export_violating: bool,
    pub body: &'a ExportBody,
}

/// `robot`: ROS trajectories, joint CSV and coordinated INFORM job of every piece, and the cell
/// (URDF) of every piece's setup; returns the export's summary and the URDF names.
pub fn robot_cmd(req: &RobotRequest, out: &Path) -> Result<(RobotExportSummary, Vec<String>), AppError> {
    let o = RobotOptions {
        every: req.every,
        policy: req.policy,
        flavour: req.flavour,
        export_violating: req.export_violating,
        pieces: None,
        body_assumed: Some(req.body.assumed),
        body_notice: req.body.notice.clone(),
        rehearsal_figure: Some(rehearsal_figure),
    };
    let r = crate::robot::ros::export_all_with(req.map_dir, out, &o)?;
    // The cell of every piece's setup (lamp pose, rail, the mockup in its hemisphere's mount).
    let urdfs = crate::robot::urdf::write_pieces(req.map_dir, None, out)?;
    Ok((r, urdfs))
}

/// `urdf`: the cell of `facility`, with the mockup at `scale` in `hemisphere`'s mount when a
/// scale is given; returns the file written.
pub fn urdf_cmd(
    facility: &Facility,
    scale: Option<f64>,
    hemisphere: Option<Hemisphere>,
    out: &Path,
) -> Result<std::path::PathBuf, AppError> {
    let mockup = scale.map(|scale| MockupPlacement {
        scale,
        hemisphere: hemisphere.unwrap_or(Hemisphere::North),
    });
    Ok(crate::robot::urdf::write(facility, mockup.as_ref(), out)?)
}

/// `urdf-leg`: the cell of each piece of leg `leg` of `map_dir`; returns the file names.
pub fn urdf_leg_cmd(map_dir: &Path, leg: &str, out: &Path) -> Result<Vec<String>, AppError> {
    Ok(crate::robot::urdf::write_pieces(map_dir, Some(leg), out)?)
}

/// `view`: the replay page of every piece (or of leg `leg`), with the dataset's frames when
/// `dataset` is given.
pub fn view_cmd(
    map_dir: &Path,
    leg: Option<&str>,
    dataset: Option<&Path>,
    out: &Path,
) -> Result<Vec<crate::view::ViewReport>, AppError> {
    Ok(crate::view::view_cmd(map_dir, leg, dataset, out)?)
}

/// What `relabel` and `clean` read: the mapped folder, the recorded joint states, the leg (when
/// the folder has several pieces) and the dataset.
#[derive(Debug, Clone, Copy)]
pub struct RecordedRun<'a> {
    pub map_dir: &'a Path,
    pub joints: &'a Path,
    pub leg: Option<&'a str>,
}

/// `relabel`: the labels of the dataset's frames from the joints the robots really had.
pub fn relabel_cmd(
    run: RecordedRun,
    dataset: Option<&Path>,
    out: &Path,
) -> Result<crate::relabel::RelabelSummary, AppError> {
    Ok(crate::relabel::relabel_cmd(
        run.map_dir,
        run.joints,
        run.leg,
        dataset,
        out,
    )?)
}

/// `clean`: the lab's photos of `photos`, cleaned of the plug, the dots, the arm and the cage.
pub fn clean_cmd(
    run: RecordedRun,
    photos: &Path,
    dataset: &Path,
    out: &Path,
) -> Result<crate::clean::CleanSummary, AppError> {
    Ok(crate::clean::clean_cmd(
        run.map_dir,
        run.joints,
        run.leg,
        photos,
        dataset,
        out,
    )?)
}
