//! `mission demo` and `legs`, and the loading of a mission file into its legs for every other
//! command. Times in seconds, positions in metres (the mission's own frame N).

use super::AppError;
use crate::facility::Facility;
use crate::mission::body::TargetBody;
use crate::mission::legs::{find_leg, segment, Leg, SegmentConfig};
use crate::mission::Mission;
use crate::products::{BodyRecord, UNSPECIFIED_BODY};
use std::path::{Path, PathBuf};

/// A loaded mission with its legs.
pub struct LoadedMission {
    pub path: PathBuf,
    pub mission: Mission,
    /// The mappable legs (at least [`crate::mission::legs::MIN_LEG_SAMPLES`] samples).
    pub legs: Vec<Leg>,
    /// Legs too short to map, with the reason in [`Leg::unmappable`] (never mapped or explored).
    pub unmappable: Vec<Leg>,
}

/// Load and segment a mission file; short legs go to [`LoadedMission::unmappable`]. The
/// reader's notes (dropped duplicates, gaps, the time scale, warnings) go to stderr.
pub fn load_mission(path: &Path) -> Result<LoadedMission, AppError> {
    let mission = crate::mission::load(path)?;
    for n in &mission.notes {
        eprintln!("{n}");
    }
    let (legs, unmappable) = segment(&mission, &SegmentConfig::default())
        .into_iter()
        .partition(|l| l.mappable());
    Ok(LoadedMission {
        path: path.to_path_buf(),
        mission,
        legs,
        unmappable,
    })
}

impl LoadedMission {
    /// The body of a `--body` / `--shape` flag for a mission that names none; a mission that
    /// names another body is an error naming its file (the file is the authority).
    pub fn set_body_flag(&mut self, flag: Option<&TargetBody>) -> Result<(), AppError> {
        let Some(f) = flag else { return Ok(()) };
        match &self.mission.body {
            None => {
                self.mission.body = Some(f.clone());
                Ok(())
            }
            Some(b) if b == f => Ok(()),
            Some(b) => Err(AppError::BodyConflict {
                file: self.path.clone(),
                file_body: b.name.clone(),
                flag_body: f.name.clone(),
            }),
        }
    }

    /// The facility a command maps this mission on: `path` (or the built-in one) with its
    /// `[mockup]` made the mission's body ([`TargetBody::apply`]). A mission that names no body
    /// keeps the facility's mockup, with a warning; [`Self::body_record`] says "unspecified".
    pub fn facility(&self, path: Option<&Path>) -> Result<Facility, AppError> {
        let fac = super::load_facility(path)?;
        Ok(match &self.mission.body {
            Some(b) => {
                if !b.matches(&fac.mockup) && path.is_some() {
                    eprintln!(
                        "note: the facility's [mockup] ({}, semi-axes {:?} m) is replaced by the mission's body {} (semi-axes {:?} m)",
                        fac.mockup.body, fac.mockup.semi_axes, b.name, b.semi_axes
                    );
                }
                b.apply(&fac)
            }
            None => {
                eprintln!(
                    "warning: {} names no target body (CCSDS manifest `body = ...`, CSV `# body: ...` line, or --body/--shape): \
                     using the facility's mockup {} (semi-axes {:?} m); summary.json records the body as \"unspecified\"",
                    self.path.display(),
                    fac.mockup.body,
                    fac.mockup.semi_axes
                );
                fac
            }
        })
    }

    /// What `summary.json` records of the body: the mission's name (or `unspecified`) and the
    /// mockup the legs were mapped with.
    pub fn body_record(&self, fac: &Facility) -> BodyRecord {
        BodyRecord {
            mission: self
                .mission
                .body
                .as_ref()
                .map_or_else(|| UNSPECIFIED_BODY.to_string(), |b| b.name.clone()),
            mockup: fac.mockup.body.clone(),
            semi_axes: fac.mockup.semi_axes,
            shape_model: fac.mockup.shape_model.clone(),
        }
    }

    /// The mappable leg `id`; an unmappable one is an error that says why.
    pub fn leg(&self, id: &str) -> Result<&Leg, AppError> {
        if let Some(l) = find_leg(&self.unmappable, id) {
            return Err(AppError::Unmappable {
                file: self.path.clone(),
                id: id.into(),
                start: l.start,
                end: l.end,
                reason: l.unmappable.clone().unwrap_or_else(|| "too short".into()),
            });
        }
        find_leg(&self.legs, id).ok_or_else(|| AppError::NoSuchLeg {
            file: self.path.clone(),
            id: id.into(),
            available: self.legs.iter().map(|l| l.id.as_str()).collect::<Vec<_>>().join(", "),
        })
    }
}

/// The target body of a map's pieces for `robot` and `dataset` ([`export_body`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ExportBody {
    /// The mockup the pieces were mapped with (the first piece's `[mockup] body`).
    pub mockup: String,
    /// The mission names no body and no `--body` confirmed the mockup: an assumption.
    pub assumed: bool,
    /// The notice every product that depends on the body carries when it is assumed.
    pub notice: Option<String>,
}

/// The body for an export of `map_dir`: the mission's, where the map records one (a `--body`
/// naming another mockup is an error); where it records none (the mission had no `# body:`
/// line, or an older product), `--body` must name the mockup the pieces were mapped with
/// (their verdict holds for it only), or `assume` accepts that mockup as an assumption (said in
/// `summary.json` `body_assumed`, the first line of `setup_steps.md` and the dataset summary);
/// else the export is refused.
pub fn export_body(map_dir: &Path, flag: Option<&TargetBody>, assume: bool) -> Result<ExportBody, AppError> {
    let record = crate::products::map_body(map_dir)?;
    let first = crate::products::piece_dirs(map_dir, None)?
        .into_iter()
        .next()
        .expect("piece_dirs is never empty");
    let fac = Facility::load(&first.join("facility.toml"))?;
    let mockup = fac.mockup.body.clone();
    let mismatch = |f: &TargetBody| AppError::BodyNotMapped {
        map: map_dir.to_path_buf(),
        mockup: mockup.clone(),
        flag: f.name.clone(),
    };
    let named = record.as_ref().is_some_and(|b| b.mission != UNSPECIFIED_BODY);
    if let Some(f) = flag {
        if !f.matches(&fac.mockup) {
            return Err(mismatch(f));
        }
        return Ok(ExportBody {
            mockup,
            assumed: false,
            notice: None,
        });
    }
    if named {
        return Ok(ExportBody {
            mockup,
            assumed: false,
            notice: None,
        });
    }
    if !assume {
        return Err(AppError::BodyUnnamed {
            map: map_dir.to_path_buf(),
            mockup,
        });
    }
    Ok(ExportBody {
        notice: Some(format!(
            "the mission names no target body (--assume-body): the pieces were mapped with the facility's mockup {} (semi-axes {:?} m); mount that mockup, or map the mission again with --body if its body is another",
            mockup, fac.mockup.semi_axes
        )),
        mockup,
        assumed: true,
    })
}

/// `mission demo`: write the built-in mission as CSV; returns the number of samples and events.
pub fn mission_demo(out: &Path, body: crate::mission::demo::Body) -> Result<(usize, usize), AppError> {
    let dm = crate::mission::demo::demo(body);
    crate::mission::csv::write(out, &dm.mission)?;
    Ok((dm.mission.samples.len(), dm.events.len()))
}

/// `mission export`: read a mission file (CSV or CCSDS manifest) and write it as mission CSV,
/// the samples exactly as read, each reader note and data cut as a `#` comment line before the
/// header (the CSV form has no cuts: read back, the file is one arc). The reader's notes also go
/// to stderr, as for every command that loads a mission. Returns the sample and cut counts.
pub fn mission_export(mission: &Path, out: &Path) -> Result<(usize, usize), AppError> {
    let m = crate::mission::load(mission)?;
    for n in &m.notes {
        eprintln!("{n}");
    }
    let one_line = |s: &str| s.replace(['\n', '\r'], " ");
    let mut text = crate::mission::csv::to_string(&m);
    let mut extra = format!(
        "# exported by `raffaello mission export` from {}\n",
        one_line(&mission.display().to_string())
    );
    for n in &m.notes {
        extra.push_str(&format!("# note: {}\n", one_line(n)));
    }
    for c in &m.cuts {
        extra.push_str(&format!(
            "# cut before sample {} ({:?}): {}\n",
            c.index,
            c.kind,
            one_line(&c.note)
        ));
    }
    // After the first comment line (the mission name), before the header.
    let at = text.find('\n').map_or(0, |i| i + 1);
    text.insert_str(at, &extra);
    crate::io::write_atomic(out, text.as_bytes())?;
    Ok((m.samples.len(), m.cuts.len()))
}

/// `legs`: segment a mission, write `legs.json` and `legs.png` into `out`; returns the table.
pub fn legs(mission: &Path, out: &Path) -> Result<String, AppError> {
    let lm = load_mission(mission)?;
    crate::io::create_dir_all(out)?;
    // Every leg, the unmappable ones included (they carry their reason).
    let mut all: Vec<Leg> = lm.legs.iter().chain(&lm.unmappable).cloned().collect();
    all.sort_by_key(|l| l.start);
    crate::mission::write_legs_json(&out.join("legs.json"), &lm.mission, &all)?;
    crate::mission::plot::legs_png(&lm.mission, &all, &out.join("legs.png"))?;
    Ok(crate::mission::legs_table(&all, &lm.mission))
}
