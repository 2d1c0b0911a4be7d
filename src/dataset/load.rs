//! The load and check phases of an export ([`super::export`]): every leg's `facility.toml`,
//! `solution.json` and `trajectory.csv` read and checked as it is read, then what the legs must
//! agree on (one camera, distinct ids, the mission's body) and the verdicts, then the mockup
//! shapes. Nothing is written here: an error stops the export before any output exists.
//!
//! Shapes are in the target frame T, [m] at facility scale (the mockup's semi-axes times the
//! leg's length scale `dL`).

use super::export::Export;
use super::{file_stem, read_solution, read_trajectory, DatasetError, ExportOptions, SolutionInfo, TrajectoryRow};
use crate::camera::Shape;
use crate::facility::Facility;
use crate::products::{MappedPiece, PieceError};
use std::path::{Path, PathBuf};

/// One leg as the export reads it.
pub(super) struct LegInput {
    pub(super) folder: String,
    pub(super) facility: Facility,
    pub(super) facility_path: PathBuf,
    pub(super) solution: SolutionInfo,
    pub(super) rows: Vec<TrajectoryRow>,
    /// The same folder as a mapped piece: the distance schedule and the exposure factors.
    pub(super) piece: MappedPiece,
}

/// The leg folders under `map_dir/legs/` that hold a `trajectory.csv`, sorted by name.
fn list_legs(map_dir: &Path) -> Result<Vec<(String, PathBuf)>, DatasetError> {
    let legs_dir = map_dir.join("legs");
    let rd = std::fs::read_dir(&legs_dir).map_err(|e| DatasetError::Read {
        path: legs_dir.clone(),
        source: e,
    })?;
    let mut out = Vec::new();
    for e in rd {
        let e = e.map_err(|e| DatasetError::Read {
            path: legs_dir.clone(),
            source: e,
        })?;
        let p = e.path();
        if p.is_dir() && p.join("trajectory.csv").is_file() {
            out.push((e.file_name().to_string_lossy().into_owned(), p));
        }
    }
    out.sort();
    if out.is_empty() {
        return Err(DatasetError::NoLegs { path: legs_dir });
    }
    Ok(out)
}

/// Read leg folder `dir`: its facility (camera and `[job]` checked), verdict, trajectory and
/// piece; a piece whose distance follows a curve needs its `x`.
fn read_leg(folder: String, dir: &Path) -> Result<LegInput, DatasetError> {
    let facility_path = dir.join("facility.toml");
    let facility = Facility::load(&facility_path)?;
    facility.camera.validate().map_err(|e| DatasetError::Camera {
        path: facility_path.clone(),
        source: e,
    })?;
    facility.job.validate().map_err(|e| DatasetError::JobConfig {
        path: facility_path.clone(),
        source: e,
    })?;
    let solution = read_solution(&dir.join("solution.json"), &folder).map_err(PieceError::from)?;
    let rows = read_trajectory(&dir.join("trajectory.csv"))?;
    let piece = crate::products::read_piece(dir)?;
    if piece.distance_moves() && piece.x.is_none() {
        return Err(DatasetError::Invalid {
            path: dir.join("solution.json"),
            message: "the distance follows a curve but `x` is missing: the exposure factors need d(x3)".into(),
        });
    }
    Ok(LegInput {
        folder,
        facility,
        facility_path,
        solution,
        rows,
        piece,
    })
}

/// The shape of a leg's mockup when it is not the previous leg's: the OBJ shape model, or the
/// procedural shape (the ellipsoid when no frames are rendered), with its description.
fn leg_shape(l: &LegInput, opts: &ExportOptions) -> Result<(Shape, String), DatasetError> {
    let a = l.facility.mockup.semi_axes;
    let semi = [
        a[0] * l.solution.scale,
        a[1] * l.solution.scale,
        a[2] * l.solution.scale,
    ];
    match &l.facility.mockup.shape_model {
        Some(path) => {
            let desc = format!("OBJ shape model {}", path.display());
            let shape = Shape::from_obj(path, semi).map_err(|e| DatasetError::Invalid {
                path: l.facility_path.clone(),
                message: format!("[mockup] shape_model: {e}"),
            })?;
            Ok((shape, desc))
        }
        None => {
            let desc = format!(
                "procedural cratered shape on the semi-axes (seed {}, level {})",
                opts.shape_seed, opts.shape_level
            );
            let shape = if opts.frames {
                Shape::procedural(semi, opts.shape_seed, opts.shape_level)
            } else {
                Shape::Ellipsoid(semi)
            };
            Ok((shape, desc))
        }
    }
}

impl<'a> Export<'a> {
    /// Load phase: every leg under `map_dir/legs/` (sorted by folder), each file checked as it
    /// is read ([`DatasetError`] names the first bad one); the camera is the first leg's.
    pub(super) fn load(map_dir: &'a Path, out: &'a Path, opts: &'a ExportOptions) -> Result<Self, DatasetError> {
        let mut legs = Vec::new();
        for (folder, dir) in list_legs(map_dir)? {
            legs.push(read_leg(folder, &dir)?);
        }
        let camera = legs[0].facility.camera.clone();
        Ok(Export {
            map_dir,
            out,
            opts,
            legs,
            camera,
            missing_verdict: Vec::new(),
            skipped_infeasible: Vec::new(),
            shapes: Vec::new(),
            shape_desc: String::new(),
            rays: None,
            any_moves: false,
            frames: Default::default(),
            progress: None,
        })
    }

    /// Check phase: one camera for every leg, distinct leg ids, every mockup the mission's body
    /// (unless allowed otherwise), then the verdicts: pieces without one are listed, and those
    /// not feasible are dropped and listed unless `include_infeasible`.
    pub(super) fn check(&mut self) -> Result<(), DatasetError> {
        let legs = &self.legs;
        for l in &legs[1..] {
            if l.facility.camera != self.camera {
                return Err(DatasetError::Invalid {
                    path: l.facility_path.clone(),
                    message: format!(
                        "[camera] differs from the one of leg `{}`: one dataset needs one camera",
                        legs[0].folder
                    ),
                });
            }
        }
        let mut stems: Vec<String> = legs.iter().map(|l| file_stem(&l.solution.leg)).collect();
        stems.sort();
        if let Some(w) = stems.windows(2).find(|w| w[0] == w[1]) {
            return Err(DatasetError::Invalid {
                path: self.map_dir.join("legs"),
                message: format!("two legs share the id `{}`", w[0]),
            });
        }
        self.check_body()?;

        // A missing verdict never passes as feasible (issue 30): such pieces are listed apart so
        // that the caller can warn, and skipped like the infeasible ones.
        self.missing_verdict = self
            .legs
            .iter()
            .filter(|l| !l.solution.verdict_written)
            .map(|l| l.solution.leg.clone())
            .collect();
        if !self.opts.include_infeasible {
            let skipped = &mut self.skipped_infeasible;
            self.legs.retain(|l| {
                let keep = l.solution.feasible;
                if !keep {
                    skipped.push(l.solution.leg.clone());
                }
                keep
            });
        }
        Ok(())
    }

    /// The mission's body against every leg's mockup (a `map` run records it in its
    /// `summary.json`; `map-at` does not), unless `allow_body_mismatch`.
    fn check_body(&self) -> Result<(), DatasetError> {
        let map_dir = self.map_dir;
        let summary_path = map_dir.join("summary.json");
        if !summary_path.is_file() || self.opts.allow_body_mismatch {
            return Ok(());
        }
        let s = crate::products::MapSummary::read(map_dir).map_err(DatasetError::Product)?;
        let Some(b) = s.body.filter(|b| b.mission != crate::products::UNSPECIFIED_BODY) else {
            return Ok(());
        };
        let want = crate::mission::body::TargetBody {
            name: b.mockup.clone(),
            semi_axes: b.semi_axes,
            shape_model: b.shape_model.clone(),
        };
        let Some(l) = self.legs.iter().find(|l| !want.matches(&l.facility.mockup)) else {
            return Ok(());
        };
        // Name the shape model where the two differ only by it (same name, same axes).
        let shape = |m: &Option<std::path::PathBuf>| {
            m.as_ref().map_or_else(
                || "no shape model".to_string(),
                |p| format!("shape model {}", p.display()),
            )
        };
        let model = if l.facility.mockup.shape_model != b.shape_model {
            (
                format!(", {}", shape(&l.facility.mockup.shape_model)),
                format!(", {}", shape(&b.shape_model)),
            )
        } else {
            Default::default()
        };
        Err(DatasetError::BodyMismatch {
            path: l.facility_path.clone(),
            message: format!(
                "the mockup is {} (semi-axes {:?} m{}) but the mission's body is {} (semi-axes {:?} m{}, {})",
                l.facility.mockup.body,
                l.facility.mockup.semi_axes,
                model.0,
                b.mission,
                b.semi_axes,
                model.1,
                summary_path.display()
            ),
        })
    }

    /// Shapes, loaded before anything is written (an unreadable OBJ stops the export here): a
    /// leg with the previous leg's scale and mockup shares its shape.
    pub(super) fn load_shapes(&mut self) -> Result<(), DatasetError> {
        let legs = &self.legs;
        for l in legs {
            let same = self.shapes.last().filter(|_| {
                let p = &legs[self.shapes.len() - 1];
                p.solution.scale == l.solution.scale && p.facility.mockup == l.facility.mockup
            });
            let shape = match same {
                Some(s) => s.clone(),
                None => {
                    let (shape, desc) = leg_shape(l, self.opts)?;
                    self.shape_desc = desc;
                    shape
                }
            };
            self.shapes.push(shape);
        }
        Ok(())
    }
}
