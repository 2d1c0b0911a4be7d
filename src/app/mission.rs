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
/// reader's notes (dropped duplicates, gaps, the time scale, warnings) go to stderr. The units
/// and geometry check ([`crate::mission::sanity`]) runs first: a camera inside the body the
/// mission names is an error; ranges, speeds or velocities no proximity mission has are
/// warnings on stderr. [`LoadedMission::set_body_flag`] repeats the body check for a
/// `--body` / `--shape` body, [`LoadedMission::facility`] the rest against the facility.
pub fn load_mission(path: &Path) -> Result<LoadedMission, AppError> {
    let mission = crate::mission::load(path)?;
    for n in &mission.notes {
        eprintln!("{n}");
    }
    let (legs, unmappable) = segment(&mission, &SegmentConfig::default())
        .into_iter()
        .partition(|l| l.mappable());
    let lm = LoadedMission {
        path: path.to_path_buf(),
        mission,
        legs,
        unmappable,
    };
    if lm.mission.body.is_some() {
        lm.check_body()?;
    }
    let s = &lm.mission.samples;
    let findings = crate::mission::sanity::ranges_and_speeds(s, true)
        .into_iter()
        .chain(crate::mission::sanity::velocity_consistency(s));
    for f in findings {
        lm.report(&f)?;
    }
    Ok(lm)
}

/// Print `text` once per process on stderr (a mission loaded twice warns once).
fn warn_once(text: String) {
    static SEEN: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    if let Ok(mut seen) = SEEN.lock() {
        if seen.contains(&text) {
            return;
        }
        eprintln!("{text}");
        seen.push(text);
    }
}

impl LoadedMission {
    /// A units finding: an error as [`crate::mission::MissionError::Units`] (with the sample's
    /// line in a CSV), a warning printed once on stderr.
    fn report(&self, f: &crate::mission::sanity::Finding) -> Result<(), AppError> {
        let line = self
            .path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
            .then(|| std::fs::read_to_string(&self.path).ok())
            .flatten()
            .and_then(|t| crate::mission::csv::sample_lines(&t).get(f.sample).copied());
        let at = match line {
            Some(l) => format!("{}:{l}", self.path.display()),
            None => self.path.display().to_string(),
        };
        match f.severity {
            crate::mission::sanity::Severity::Error => Err(crate::mission::MissionError::Units {
                path: self.path.clone(),
                line,
                field: f.field.into(),
                message: f.message.clone(),
            }
            .into()),
            crate::mission::sanity::Severity::Warning => {
                warn_once(format!("warning: {at}: field `{}`: {}", f.field, f.message));
                Ok(())
            }
        }
    }

    /// The camera against the mission's body (an error when inside it), or, for a mission
    /// that names none, the ranges alone (a warning when all are tiny).
    fn check_body(&self) -> Result<(), AppError> {
        let s = &self.mission.samples;
        match &self.mission.body {
            Some(b) => match crate::mission::sanity::inside_body(s, b.semi_axes, &b.name, true) {
                Some(f) => self.report(&f),
                None => Ok(()),
            },
            None => {
                for f in crate::mission::sanity::ranges_and_speeds(s, false)
                    .into_iter()
                    .filter(|f| f.message.contains("names no body"))
                {
                    self.report(&f)?;
                }
                Ok(())
            }
        }
    }

    /// The body of a `--body` / `--shape` flag for a mission that names none; a mission that
    /// names another body is an error naming its file (the file is the authority). The camera
    /// is checked against the flag's body as against a named one.
    pub fn set_body_flag(&mut self, flag: Option<&TargetBody>) -> Result<(), AppError> {
        let Some(f) = flag else {
            // No body from the file or a flag: the ranges alone say whether r is in km.
            return if self.mission.body.is_none() {
                self.check_body()
            } else {
                Ok(())
            };
        };
        match &self.mission.body {
            None => {
                self.mission.body = Some(f.clone());
                self.check_body()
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
        let fac = self.facility_unchecked(path)?;
        let s = &self.mission.samples;
        if self.mission.body.is_none() {
            if let Some(f) = crate::mission::sanity::inside_body(s, fac.mockup.semi_axes, &fac.mockup.body, false) {
                self.report(&f)?;
            }
        }
        let legs: Vec<(String, std::ops::Range<usize>)> =
            self.legs.iter().map(|l| (l.id.clone(), l.start..l.end)).collect();
        let a_max = fac.mockup.semi_axes.iter().cloned().fold(0.0, f64::max);
        let c = &fac.cage;
        let diagonal = ((c.x[1] - c.x[0]).powi(2) + (c.y[1] - c.y[0]).powi(2) + (c.z[1] - c.z[0]).powi(2)).sqrt();
        let clearance = fac.margins.robot + fac.camera_mount.body_radius;
        if let Some(f) = crate::mission::sanity::hopeless_scales(s, &legs, a_max, clearance, diagonal) {
            self.report(&f)?;
        }
        Ok(fac)
    }

    /// [`Self::facility`] without the scale-window check.
    fn facility_unchecked(&self, path: Option<&Path>) -> Result<Facility, AppError> {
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
/// `body` is the `--body` / `--shape` of a mission that names none. Returns the table and the
/// closing verdict line ([`legs_verdict`]).
pub fn legs(mission: &Path, body: Option<&TargetBody>, out: &Path) -> Result<(String, String), AppError> {
    let mut lm = load_mission(mission)?;
    lm.set_body_flag(body)?;
    crate::io::create_dir_all(out)?;
    // Every leg, the unmappable ones included (they carry their reason).
    let mut all: Vec<Leg> = lm.legs.iter().chain(&lm.unmappable).cloned().collect();
    all.sort_by_key(|l| l.start);
    crate::mission::write_legs_json(&out.join("legs.json"), &lm.mission, &all)?;
    crate::plot::trajectory::legs_png(&lm.mission, &all, &out.join("legs.png"))?;
    Ok((crate::mission::legs_table(&all, &lm.mission), legs_verdict(&all)))
}

/// The closing line of `legs`: `LEGS: n legs, m long enough to map`, with the cuts that made
/// them and the legs too short to map, by id.
pub fn legs_verdict(all: &[Leg]) -> String {
    use crate::mission::legs::LegEnd;
    let count = |e: LegEnd| all.iter().filter(|l| l.ended_by == e).count();
    let short: Vec<&str> = all.iter().filter(|l| !l.mappable()).map(|l| l.id.as_str()).collect();
    let mappable = all.len() - short.len();
    let mut cuts = vec![
        format!("{} manoeuvre(s)", count(LegEnd::Manoeuvre)),
        format!("{} hemisphere change(s)", count(LegEnd::HemisphereChange)),
    ];
    let gaps = count(LegEnd::SegmentGap) + count(LegEnd::DataGap);
    if gaps > 0 {
        cuts.push(format!("{gaps} data gap(s)"));
    }
    let short_text = if short.is_empty() {
        String::new()
    } else {
        format!(
            "; too short to map (fewer than {} samples): {}",
            crate::mission::legs::MIN_LEG_SAMPLES,
            short.join(", ")
        )
    };
    format!(
        "LEGS: {} legs, {mappable} long enough to map; cut at {}{short_text}",
        all.len(),
        cuts.join(", ")
    )
}
