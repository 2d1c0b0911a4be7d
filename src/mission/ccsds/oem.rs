//! OEM reader (CCSDS 502.0-B, KVN, versions 1.0 to 3.0); layout and rules in the parent doc.

use std::path::Path;

use nalgebra::Vector3;

use super::kvn::{self, any, check_interpolation_degree, err, only, Block, Key, Line};
use super::{
    frames, merged, parse_epoch_at, read_kvn, segment_meta, Covariance, KvnSpec, Oem, OemSegment, Record, SegmentBody,
    State,
};
use crate::mission::MissionError;

const HEADER: [Key; 6] = [
    any("CCSDS_OEM_VERS"),
    any("CREATION_DATE"),
    any("ORIGINATOR"),
    only("MESSAGE_ID", 3, 9, "added in ODM 3.0"),
    only("CLASSIFICATION", 3, 9, "added in ODM 3.0"),
    any("COMMENT"),
];

const META: [Key; 12] = [
    any("OBJECT_NAME"),
    any("OBJECT_ID"),
    any("CENTER_NAME"),
    any("REF_FRAME"),
    only("REF_FRAME_EPOCH", 2, 9, "added in ODM 2.0"),
    any("TIME_SYSTEM"),
    any("START_TIME"),
    any("USEABLE_START_TIME"),
    any("USEABLE_STOP_TIME"),
    any("STOP_TIME"),
    any("INTERPOLATION"),
    any("INTERPOLATION_DEGREE"),
];

const COV: [Key; 2] = [any("EPOCH"), any("COV_REF_FRAME")];

const STATE: [&str; 6] = ["X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT"];

/// Relative slack on `|C_ij| <= sqrt(C_ii C_jj)` for rounded covariance values.
const CORR_SLACK: f64 = 1e-3;

/// A covariance matrix being read: the line of its `EPOCH`, the epoch, frame and rows so far.
struct CovRead {
    line: usize,
    epoch: (hifitime::Epoch, String),
    frame: Option<String>,
    rows: Vec<(Vec<f64>, usize)>,
}

impl CovRead {
    fn finish(self, at: usize, path: &Path) -> Result<Covariance, MissionError> {
        let (epoch, epoch_text) = self.epoch;
        if self.rows.len() != 6 {
            return Err(err(
                path,
                at,
                "COVARIANCE",
                format!("covariance matrix has {} of its 6 lower-triangle rows", self.rows.len()),
            ));
        }
        let mut m = [[0.0; 6]; 6];
        for (i, (row, _)) in self.rows.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                m[i][j] = x;
                m[j][i] = x;
            }
        }
        for (i, (_, line)) in self.rows.iter().enumerate() {
            let name = format!("C{}_{}", STATE[i], STATE[i]);
            if m[i][i] < 0.0 {
                return Err(err(path, *line, &name, format!("negative variance {}", m[i][i])));
            }
            for j in 0..i {
                let bound = (m[i][i] * m[j][j]).sqrt() * (1.0 + CORR_SLACK);
                if m[i][j].abs() > bound {
                    return Err(err(
                        path,
                        *line,
                        &format!("C{}_{}", STATE[i], STATE[j]),
                        format!(
                            "|{:e}| exceeds sqrt(C{a}_{a} C{b}_{b}) = {:e}: not a covariance (correlation above 1)",
                            m[i][j],
                            bound / (1.0 + CORR_SLACK),
                            a = STATE[i],
                            b = STATE[j],
                        ),
                    ));
                }
            }
        }
        Ok(Covariance {
            line: self.line,
            epoch,
            epoch_text,
            frame: self.frame,
            matrix: m,
        })
    }
}

/// Where the OEM reader is after a META block.
#[derive(PartialEq)]
enum St {
    Data,
    Cov,
    AfterCov,
}

/// The OEM's segment bodies: ephemeris lines, then optional covariance blocks.
struct OemBody<'p> {
    v: u8,
    path: &'p Path,
    st: St,
    segments: Vec<OemSegment>,
    cov: Option<CovRead>,
    dups: super::Duplicates,
}

impl OemBody<'_> {
    /// The last segment must have ephemeris lines.
    fn finish_segment(&self) -> Result<(), MissionError> {
        if let Some(s) = self.segments.last() {
            if s.records.is_empty() {
                return Err(err(
                    self.path,
                    s.meta.meta_line,
                    "DATA",
                    "segment without ephemeris data lines",
                ));
            }
        }
        Ok(())
    }

    fn data_line(&mut self, line: usize, t: &str) -> Result<(), MissionError> {
        let (path, v) = (self.path, self.v);
        let seg = self.segments.last_mut().expect("a segment is open in Data");
        let f: Vec<&str> = t.split_whitespace().collect();
        if f.len() == 1 && f[0].bytes().all(|b| b.is_ascii_uppercase() || b == b'_') {
            return Err(err(
                path,
                line,
                kvn::first_word(t),
                "not an OEM block marker (expected META_START or COVARIANCE_START)",
            ));
        }
        if f.len() != 7 && f.len() != 10 {
            return Err(err(
                path,
                line,
                "DATA",
                format!(
                    "{} fields, expected `epoch x y z vx vy vz` (7) or with accelerations (10)",
                    f.len()
                ),
            ));
        }
        if f.len() == 10 && v < 2 {
            return Err(err(
                path,
                line,
                "DATA",
                "accelerations are an ODM 2.0 addition, not allowed in OEM 1.0",
            ));
        }
        let epoch = parse_epoch_at(f[0], seg.meta.time_system, path, line, "EPOCH")?;
        let mut x = [0.0; 6];
        let mut raw = Vec::with_capacity(9);
        for k in 0..6 {
            let v = kvn::number(f[k + 1], path, line, STATE[k])?;
            raw.push(v);
            x[k] = v * 1e3;
        }
        for (k, name) in ["X_DDOT", "Y_DDOT", "Z_DDOT"].iter().enumerate() {
            if let Some(s) = f.get(7 + k) {
                raw.push(kvn::number(s, path, line, name)?);
            }
        }
        let rec = Record {
            epoch,
            epoch_text: f[0].to_string(),
            line,
            value: State {
                r: Vector3::new(x[0], x[1], x[2]),
                v: Vector3::new(x[3], x[4], x[5]),
            },
        };
        super::push_sorted(&mut seg.records, rec, raw, &mut self.dups, path)
    }

    fn cov_keyword(&mut self, line: usize, k: &str, val: &str) -> Result<(), MissionError> {
        let (path, v) = (self.path, self.v);
        let ts = self.segments.last().expect("segment").meta.time_system;
        // Unknown keywords and empty values are refused by the table.
        let g = kvn::Grammar {
            table: &COV,
            kind: "OEM",
            version: v,
            path,
        };
        Block::new(line, "covariance block").push(k, val, line, &g)?;
        if k == "EPOCH" {
            if let Some(c) = self.cov.take() {
                let c = c.finish(line, path)?;
                self.segments.last_mut().expect("segment").covariances.push(c);
            }
            let e = parse_epoch_at(val, ts, path, line, "EPOCH")?;
            self.cov = Some(CovRead {
                line,
                epoch: (e, val.to_string()),
                frame: None,
                rows: Vec::new(),
            });
        } else {
            let c = self
                .cov
                .as_mut()
                .ok_or_else(|| err(path, line, k, "a covariance matrix starts with EPOCH"))?;
            if !c.rows.is_empty() {
                return Err(err(
                    path,
                    line,
                    k,
                    format!(
                        "keyword inside a covariance matrix (row {} of 6 expected)",
                        c.rows.len() + 1
                    ),
                ));
            }
            if c.frame.is_some() {
                return Err(err(path, line, k, "repeated keyword in a covariance matrix"));
            }
            if matches!(
                frames::classify(val),
                frames::FrameKind::Unknown | frames::FrameKind::Body
            ) {
                return Err(err(
                    path,
                    line,
                    k,
                    format!("`{val}` is not a covariance reference frame of the ODM"),
                ));
            }
            c.frame = Some(val.to_ascii_uppercase());
        }
        Ok(())
    }

    fn cov_row(&mut self, line: usize, t: &str) -> Result<(), MissionError> {
        let path = self.path;
        let c = self
            .cov
            .as_mut()
            .ok_or_else(|| err(path, line, "EPOCH", "a covariance matrix starts with EPOCH"))?;
        let row = c.rows.len();
        let f: Vec<&str> = t.split_whitespace().collect();
        if row == 6 {
            return Err(err(
                path,
                line,
                "COVARIANCE",
                "a 7th row: a covariance matrix has 6 lower-triangle rows (a new one starts with EPOCH)",
            ));
        }
        if f.len() != row + 1 {
            return Err(err(
                path,
                line,
                "COVARIANCE",
                format!(
                    "row {} of the lower triangle has {} values, expected {}",
                    row + 1,
                    f.len(),
                    row + 1
                ),
            ));
        }
        let mut vals = Vec::with_capacity(f.len());
        for (j, s) in f.iter().enumerate() {
            vals.push(kvn::number(s, path, line, &format!("C{}_{}", STATE[row], STATE[j]))?);
        }
        c.rows.push((vals, line));
        Ok(())
    }
}

impl SegmentBody for OemBody<'_> {
    fn open(&mut self, meta: &Block) -> Result<(), MissionError> {
        let path = self.path;
        let sm = segment_meta(meta, true, path)?;
        let f = meta.need("REF_FRAME", path)?;
        if let Some(why) = frames::not_inertial_reason(&f.value) {
            return Err(err(path, f.line, "REF_FRAME", why));
        }
        if let Some(e) = meta.get("REF_FRAME_EPOCH") {
            parse_epoch_at(&e.value, sm.time_system, path, e.line, "REF_FRAME_EPOCH")?;
        }
        check_interpolation_degree(meta, path)?;
        self.segments.push(OemSegment {
            ref_frame: frames::key(&f.value),
            ref_frame_line: f.line,
            meta: sm,
            records: Vec::new(),
            covariances: Vec::new(),
        });
        self.st = St::Data;
        Ok(())
    }

    fn may_close(&self) -> bool {
        self.st != St::Cov
    }

    fn close(&mut self) -> Result<(), MissionError> {
        self.finish_segment()
    }

    fn line(&mut self, line: usize, l: Line<'_>) -> Result<(), MissionError> {
        let (path, v) = (self.path, self.v);
        match (&self.st, l) {
            (St::Data, Line::Other("COVARIANCE_START")) => {
                if v < 2 {
                    return Err(err(
                        path,
                        line,
                        "COVARIANCE_START",
                        "covariance blocks are an ODM 2.0 addition, not allowed in OEM 1.0",
                    ));
                }
                self.finish_segment()?;
                self.st = St::Cov;
            }
            (St::Data, Line::Other(t)) => self.data_line(line, t)?,
            (St::Data, Line::Keyword(k, _)) => {
                return Err(err(
                    path,
                    line,
                    k,
                    "keyword inside ephemeris data (a new segment starts with META_START)",
                ))
            }
            (St::Cov, Line::Other("COVARIANCE_STOP")) => {
                let c = self
                    .cov
                    .take()
                    .ok_or_else(|| err(path, line, "COVARIANCE_STOP", "empty covariance block"))?;
                let c = c.finish(line, path)?;
                self.segments.last_mut().expect("segment").covariances.push(c);
                self.st = St::AfterCov;
            }
            (St::Cov, Line::Keyword(k, val)) => self.cov_keyword(line, k, val)?,
            (St::Cov, Line::Other(t)) => self.cov_row(line, t)?,
            (St::AfterCov, Line::Keyword(k, _)) => {
                return Err(err(
                    path,
                    line,
                    k,
                    "after COVARIANCE_STOP only a new segment (META_START) may follow",
                ))
            }
            (St::AfterCov, Line::Other(t)) => {
                return Err(err(
                    path,
                    line,
                    kvn::first_word(t),
                    "after COVARIANCE_STOP only a new segment (META_START) may follow",
                ))
            }
            (_, Line::Blank | Line::Comment) => {}
        }
        Ok(())
    }

    fn end(&mut self, last: usize) -> Result<(), MissionError> {
        match self.st {
            St::Cov => Err(err(self.path, last, "COVARIANCE_STOP", "covariance block not closed")),
            St::Data => self.finish_segment(),
            St::AfterCov => Ok(()),
        }
    }
}

/// Parse an OEM in KVN; `path` is used in messages.
pub(super) fn parse_oem_kvn(text: &str, path: &Path) -> Result<Oem, MissionError> {
    let spec = KvnSpec {
        version_key: "CCSDS_OEM_VERS",
        versions: &[1, 2, 3],
        kind: "OEM",
        header: &HEADER,
        meta: &META,
    };
    let (body, version) = read_kvn(text, path, &spec, |v| OemBody {
        v,
        path,
        st: St::Data,
        segments: Vec::new(),
        cov: None,
        dups: Default::default(),
    })?;
    let duplicates = body.dups.lines;
    let segments = body.segments;
    let first = &segments[0];
    let records = merged(segments.iter().map(|s| (&s.meta, s.records.as_slice())));
    Ok(Oem {
        path: path.to_path_buf(),
        duplicates,
        version,
        center_name: first.meta.center_name.clone().unwrap_or_default(),
        ref_frame: first.ref_frame.clone(),
        time_system: first.meta.time_system.name().to_string(),
        records,
        segments,
    })
}
