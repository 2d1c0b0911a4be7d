//! CCSDS Navigation Data Messages as mission input (KVN text form only).
//!
//! A small TOML manifest names four files (paths relative to the manifest):
//!
//! ```toml
//! camera_oem = "camera.oem"   # OEM: camera position/velocity relative to the target centre
//! camera_aem = "camera.aem"   # AEM: camera attitude (body frame = camera frame C, OpenCV axes)
//! target_aem = "target.aem"   # AEM: target attitude (body frame = target frame T)
//! sun_oem    = "sun.oem"      # OEM: Sun position relative to the target centre (direction used)
//! ```
//!
//! # Messages
//!
//! Every file is read against the keyword tables of its message type and version
//! ([`kvn`]): the header (`CCSDS_*_VERS` first; `CREATION_DATE`, `ORIGINATOR` mandatory;
//! `MESSAGE_ID`, `CLASSIFICATION` from ODM 3.0 / ADM 2.0), then one or more segments
//! `META_START .. META_STOP` + data. A missing mandatory keyword, an unknown keyword, a keyword
//! of another version, a repeated keyword and an empty value are errors naming file, line and
//! keyword (a missing keyword is reported on the line that opened its block). `COMMENT` lines
//! are allowed anywhere.
//!
//! - **OEM** (502.0-B, versions 1.0–3.0). META: `OBJECT_NAME`, `OBJECT_ID`, `CENTER_NAME`,
//!   `REF_FRAME`, `TIME_SYSTEM`, `START_TIME`, `STOP_TIME` mandatory; `REF_FRAME_EPOCH` (2.0+),
//!   `USEABLE_START_TIME`, `USEABLE_STOP_TIME`, `INTERPOLATION`, `INTERPOLATION_DEGREE`
//!   optional. Data lines `epoch x y z vx vy vz [ax ay az]` in km, km/s (km/s², read and
//!   ignored; 2.0+). `COVARIANCE_START .. COVARIANCE_STOP` (2.0+): each matrix is `EPOCH`,
//!   optional `COV_REF_FRAME`, then the 6 rows of the lower triangle (1..6 values); values are
//!   checked (finite, variances >= 0, correlations <= 1 within 1e-3) and kept, not used.
//! - **AEM** (504.0-B, versions 1.0 and 2.0). META: `OBJECT_NAME`, `OBJECT_ID`,
//!   `REF_FRAME_A`, `REF_FRAME_B`, `TIME_SYSTEM`, `START_TIME`, `STOP_TIME`, `ATTITUDE_TYPE`
//!   mandatory, `ATTITUDE_DIR` mandatory in 1.0 and not allowed in 2.0 (which always rotates
//!   A to B), `QUATERNION_TYPE` mandatory for quaternion types in 1.0 and not allowed in 2.0
//!   (which writes `Q1 Q2 Q3 QC`), `RATE_FRAME` 1.0 only, `ANGVEL_FRAME` 2.0 only (mandatory for
//!   `*/ANGVEL`), `EULER_ROT_SEQ` mandatory for Euler types. One of `REF_FRAME_A/B` must be a
//!   spacecraft body frame (`SC_BODY_1`, `INSTRUMENT_CAMERA`, …) and the other a reference frame.
//!   Data `DATA_START .. DATA_STOP`, one line per epoch. Types read: `QUATERNION`,
//!   `QUATERNION/DERIVATIVE` (the 4 derivative columns are checked finite and ignored),
//!   `QUATERNION/RATE` (1.0) and `QUATERNION/ANGVEL` (2.0) (3 rate columns ignored),
//!   `EULER_ANGLE`, `EULER_ANGLE/RATE` (1.0), `EULER_ANGLE/DERIVATIVE` and
//!   `EULER_ANGLE/ANGVEL` (2.0) (angles in degrees, rates ignored). `SPIN*` types are refused.
//!   Quaternions are normalised when their norm is within [`QUAT_TOL`] of 1 (files print 5 or
//!   so decimals) and rejected otherwise.
//!
//! Frames ([`frames`]): the mapping needs one inertial frame and this reader does not convert,
//! so OEM `REF_FRAME` and the reference end of an AEM must be inertial (`EME2000`/`J2000`,
//! `GCRF`, `ICRF`, `MCI`); of-date (`TOD`, `MOD`, `TEME`), Earth- or body-fixed (`ITRF*`,
//! `GTOD`, `GRC`, `TDR`, `IAU_*`, `*_FIXED`) and orbit-relative frames are refused with the
//! reason. Time systems and epochs: [`time`] (hifitime, leap seconds in UTC).
//!
//! # Segments
//!
//! Segments are kept as segments. Epochs increase strictly inside a segment. A segment covers
//! its useable window (`USEABLE_START_TIME`..`USEABLE_STOP_TIME`, defaulting to
//! `START_TIME`..`STOP_TIME`, which must contain them) intersected with the span of its data
//! lines; data outside the window may support interpolation but is never sampled. Where
//! windows overlap, the later segment in the file supersedes the earlier one (a segment that
//! starts at the previous one's last epoch, the usual way to write a manoeuvre, replaces that
//! state). A gap between segments is never interpolated across: a gap in the camera OEM stops
//! the mission with an error naming it (split the mission there); a camera epoch falling in a
//! gap of another file is an error naming both.
//!
//! # Quaternion convention (the frame mapping)
//!
//! CCSDS ADM (504.0-B, annex on quaternions) defines, for a quaternion `(q1, q2, q3, qc)` that
//! rotates from frame X to frame Y, the direction cosine matrix
//!
//! ```text
//!     | q1²-q2²-q3²+qc²   2(q1q2+q3qc)      2(q1q3-q2qc)    |
//! M = | 2(q1q2-q3qc)      -q1²+q2²-q3²+qc²  2(q2q3+q1qc)    |      v_Y = M v_X
//!     | 2(q1q3+q2qc)      2(q2q3-q1qc)      -q1²-q2²+q3²+qc² |
//! ```
//!
//! i.e. `M = C_YX` (maps X coordinates to Y). `M` is the *transpose* of the Hamilton rotation
//! matrix `R(q)` of the same components taken as `(w, x, y, z) = (qc, q1, q2, q3)`; hence
//! `R(q) = M^T = C_XY`. With X = the source frame (A for `A2B` and always in ADM 2.0, B for
//! `B2A`) and Y the destination:
//!
//! - the inertial frame N is the source (e.g. `REF_FRAME_A = EME2000`, body B, `A2B`):
//!   `C_N,body = R(q)`, the Hamilton quaternion `(qc, q1, q2, q3)` as is;
//! - N is the destination (`B2A` with A = N, or `A2B` with A = the body): `C_N,body = R(q)^T`,
//!   the conjugate.
//!
//! Euler angles `(a1, a2, a3)` with `EULER_ROT_SEQ = ijk` rotate X into Y by successive frame
//! rotations about axis i, then the new j, then the new k (`M = M_k(a3) M_j(a2) M_i(a1)`), so
//! `C_XY = R_i(a1) R_j(a2) R_k(a3)` with active rotations `R`.
//!
//! Worked case (used in the tests): a body frame turned +90 deg about z from N (body x along
//! N y) is `C_NB = Rz(90)`; CCSDS `A2B` with A = N writes `q1 q2 q3 qc = 0 0 0.7071 0.7071`, and
//! `M = Rz(-90)` maps N y to body x, as the standard says.
//!
//! Which of `REF_FRAME_A` / `REF_FRAME_B` is N is decided by matching the camera OEM's
//! `REF_FRAME` (`J2000` is taken as `EME2000`); an AEM where neither matches is rejected, as is
//! a Sun OEM in another frame or with another centre than the camera OEM, any segment of the
//! camera OEM in another frame or centre than its first, or any file in another `TIME_SYSTEM`.
//! The camera body frame is taken to be the OpenCV camera frame C (x right, y down, z
//! boresight) and the target body frame to be T (z = north pole); the program's samples get
//! `q_nc = C_NC`, `q_nt = C_NT`.
//!
//! # Resampling
//!
//! Mission time is `t = epoch - first camera epoch` [SI s]. Both AEMs and the Sun OEM are
//! resampled onto the camera OEM epochs, each inside the one segment that covers the epoch:
//! attitudes by quaternion slerp (shortest arc) between the bracketing records, the Sun by
//! linear interpolation of the position and normalisation. A camera epoch outside a file's
//! coverage (tolerance [`SPAN_TOL`]) is an error naming the camera OEM line and the other file.

use std::path::{Path, PathBuf};

pub use hifitime::Epoch;
use hifitime::Unit;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::{check_count, read_text, stem_name};
use super::{Mission, MissionError, Sample};

mod aem;
pub mod frames;
mod kvn;
mod oem;
pub mod time;

pub use aem::parse_aem;
pub use oem::parse_oem;
pub use time::{parse_epoch, seconds_between, TimeSystem};

use kvn::{err, Block};

/// Tolerance on an epoch being inside a segment's coverage [s].
pub const SPAN_TOL: f64 = 1e-6;

/// Largest accepted deviation of an AEM quaternion's norm from 1 (the quaternion is then
/// normalised).
pub const QUAT_TOL: f64 = 1e-3;

/// Manifest naming the four CCSDS files (paths relative to the manifest).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub camera_oem: PathBuf,
    pub camera_aem: PathBuf,
    pub target_aem: PathBuf,
    pub sun_oem: PathBuf,
}

/// A time-tagged record of a CCSDS file.
#[derive(Debug, Clone, PartialEq)]
pub struct Record<T> {
    pub epoch: Epoch,
    pub epoch_text: String,
    pub line: usize,
    pub value: T,
}

/// An OEM state: position [m] and velocity [m/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub r: Vector3<f64>,
    pub v: Vector3<f64>,
}

/// The metadata every segment has.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentMeta {
    /// Line of `META_START`.
    pub meta_line: usize,
    pub object_name: String,
    pub object_id: String,
    pub center_name: Option<String>,
    pub time_system: TimeSystem,
    pub time_system_line: usize,
    pub start: Epoch,
    pub stop: Epoch,
    pub useable_start: Option<Epoch>,
    pub useable_stop: Option<Epoch>,
}

impl SegmentMeta {
    /// The useable window (module doc).
    pub fn window(&self) -> (Epoch, Epoch) {
        (
            self.useable_start.unwrap_or(self.start),
            self.useable_stop.unwrap_or(self.stop),
        )
    }
}

/// A 6x6 OEM covariance (km, km/s), symmetric.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    /// Line of its `EPOCH`.
    pub line: usize,
    pub epoch: Epoch,
    pub epoch_text: String,
    pub frame: Option<String>,
    pub matrix: [[f64; 6]; 6],
}

/// One OEM segment.
#[derive(Debug, Clone, PartialEq)]
pub struct OemSegment {
    pub meta: SegmentMeta,
    /// Canonical inertial frame name.
    pub ref_frame: String,
    pub ref_frame_line: usize,
    pub records: Vec<Record<State>>,
    pub covariances: Vec<Covariance>,
}

/// A parsed OEM.
#[derive(Debug, Clone, PartialEq)]
pub struct Oem {
    pub path: PathBuf,
    pub version: String,
    /// Of the first segment.
    pub center_name: String,
    /// Of the first segment.
    pub ref_frame: String,
    /// Of the first segment.
    pub time_system: String,
    /// The useable records of all segments, later segments superseding overlaps, in time order.
    pub records: Vec<Record<State>>,
    pub segments: Vec<OemSegment>,
}

/// A parsed AEM attitude in Hamilton order `(w, x, y, z)`, with the frames it rotates from
/// (`src`) and to (`dst`): `R(q) = C_src,dst`.
#[derive(Debug, Clone, PartialEq)]
pub struct AemQuat {
    pub q: UnitQuaternion<f64>,
    pub src: String,
    pub dst: String,
}

/// One AEM segment.
#[derive(Debug, Clone, PartialEq)]
pub struct AemSegment {
    pub meta: SegmentMeta,
    /// `ATTITUDE_TYPE`, upper case.
    pub attitude_type: String,
    pub records: Vec<Record<AemQuat>>,
}

/// A parsed AEM.
#[derive(Debug, Clone, PartialEq)]
pub struct Aem {
    pub path: PathBuf,
    pub version: String,
    /// Of the first segment.
    pub time_system: String,
    /// The useable records of all segments, later segments superseding overlaps, in time order.
    pub records: Vec<Record<AemQuat>>,
    pub segments: Vec<AemSegment>,
}

fn tol() -> hifitime::Duration {
    Unit::Microsecond * (SPAN_TOL * 1e6)
}

/// Parse an epoch field, or an error naming it.
pub(crate) fn parse_epoch_at(
    s: &str,
    ts: TimeSystem,
    path: &Path,
    line: usize,
    field: &str,
) -> Result<Epoch, MissionError> {
    parse_epoch(s, ts).ok_or_else(|| {
        err(
            path,
            line,
            field,
            format!(
                "`{s}` is not a {} epoch (YYYY-MM-DDThh:mm:ss[.fff] or YYYY-DDDThh:mm:ss[.fff]; ss = 60 only in a UTC leap second)",
                ts.name()
            ),
        )
    })
}

/// What a reader does after each segment's META block (the OEM's ephemeris and covariance
/// lines, the AEM's data block); the header and the META blocks are read by [`read_kvn`].
trait SegmentBody {
    /// `META_STOP`: the segment's META block `meta` is complete.
    fn open(&mut self, meta: &Block) -> Result<(), MissionError>;
    /// Whether a `META_START` here ends the current segment (otherwise the line goes to
    /// [`SegmentBody::line`]).
    fn may_close(&self) -> bool;
    /// A `META_START` that ends the current segment.
    fn close(&mut self) -> Result<(), MissionError>;
    /// A line after `META_STOP` that is neither blank nor a comment.
    fn line(&mut self, line: usize, l: kvn::Line<'_>) -> Result<(), MissionError>;
    /// The end of the file after a `META_STOP`; `last` is the last line number.
    fn end(&mut self, last: usize) -> Result<(), MissionError>;
}

/// The message type's keyword tables for [`read_kvn`].
struct KvnSpec<'a> {
    /// `CCSDS_OEM_VERS` or `CCSDS_AEM_VERS`.
    version_key: &'a str,
    versions: &'a [u8],
    /// `"OEM"` or `"AEM"` (in messages).
    kind: &'a str,
    header: &'a [kvn::Key],
    meta: &'a [kvn::Key],
}

/// The KVN state machine shared by the OEM and AEM readers: the version line, the header,
/// then segments of a `META_START .. META_STOP` block followed by a body that `make(version)`
/// reads. Returns the body and the version text.
fn read_kvn<B: SegmentBody>(
    text: &str,
    path: &Path,
    spec: &KvnSpec,
    make: impl FnOnce(u8) -> B,
) -> Result<(B, String), MissionError> {
    use kvn::Line;
    #[derive(PartialEq)]
    enum St {
        Header,
        Meta,
        Body,
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (v, version, vline) = kvn::version(text, spec.version_key, spec.versions, path)?;
    let mut body = make(v);
    let mut st = St::Header;
    let mut header = Block::new(vline, "header");
    let mut meta = Block::new(0, "META block");
    let n_lines = text.lines().count().max(1);
    for (i, raw) in text.lines().enumerate().skip(vline) {
        let line = i + 1;
        match (&st, kvn::classify(raw)) {
            (_, Line::Blank | Line::Comment) => {}
            (St::Header, Line::Keyword(k, val)) => header.push(k, val, line, spec.header, spec.kind, v, path)?,
            (St::Header, Line::Other("META_START")) => {
                header_checks(&header, path)?;
                meta = Block::new(line, "META block");
                st = St::Meta;
            }
            (St::Body, Line::Other("META_START")) if body.may_close() => {
                body.close()?;
                meta = Block::new(line, "META block");
                st = St::Meta;
            }
            (St::Header, Line::Other(t)) => {
                return Err(err(
                    path,
                    line,
                    kvn::first_word(t),
                    "expected a header keyword or META_START",
                ))
            }
            (St::Meta, Line::Keyword(k, val)) => meta.push(k, val, line, spec.meta, spec.kind, v, path)?,
            (St::Meta, Line::Other("META_STOP")) => {
                body.open(&meta)?;
                st = St::Body;
            }
            (St::Meta, Line::Other(t)) => {
                return Err(err(
                    path,
                    line,
                    kvn::first_word(t),
                    "expected a metadata keyword or META_STOP",
                ))
            }
            (St::Body, l) => body.line(line, l)?,
        }
    }
    match st {
        St::Header => return Err(err(path, n_lines, "META_START", "no segment")),
        St::Meta => return Err(err(path, meta.line, "META_STOP", "META block not closed")),
        St::Body => body.end(n_lines)?,
    }
    Ok((body, version))
}

/// The header's mandatory keywords.
fn header_checks(h: &Block, path: &Path) -> Result<(), MissionError> {
    let c = h.need("CREATION_DATE", path)?;
    parse_epoch_at(&c.value, TimeSystem::Utc, path, c.line, "CREATION_DATE")?;
    h.need("ORIGINATOR", path)?;
    Ok(())
}

/// The metadata common to OEM and AEM segments (`center` required for OEM).
fn segment_meta(b: &Block, center: bool, path: &Path) -> Result<SegmentMeta, MissionError> {
    let object_name = b.need("OBJECT_NAME", path)?.value.clone();
    let object_id = b.need("OBJECT_ID", path)?.value.clone();
    let center_name = if center {
        Some(b.need("CENTER_NAME", path)?.value.trim().to_ascii_uppercase())
    } else {
        b.get("CENTER_NAME").map(|e| e.value.trim().to_ascii_uppercase())
    };
    let t = b.need("TIME_SYSTEM", path)?;
    let ts = TimeSystem::parse(&t.value).map_err(|m| err(path, t.line, "TIME_SYSTEM", m))?;
    let ep = |key: &str| -> Result<Option<(Epoch, usize)>, MissionError> {
        b.get(key)
            .map(|e| parse_epoch_at(&e.value, ts, path, e.line, key).map(|x| (x, e.line)))
            .transpose()
    };
    b.need("START_TIME", path)?;
    b.need("STOP_TIME", path)?;
    let (start, _) = ep("START_TIME")?.expect("checked");
    let (stop, stop_line) = ep("STOP_TIME")?.expect("checked");
    if stop < start {
        return Err(err(path, stop_line, "STOP_TIME", "STOP_TIME is before START_TIME"));
    }
    let us = ep("USEABLE_START_TIME")?;
    let ue = ep("USEABLE_STOP_TIME")?;
    for (v, key) in [(us, "USEABLE_START_TIME"), (ue, "USEABLE_STOP_TIME")] {
        if let Some((x, l)) = v {
            if x < start || x > stop {
                return Err(err(path, l, key, format!("{key} is outside START_TIME .. STOP_TIME")));
            }
        }
    }
    if let (Some((a, _)), Some((z, l))) = (us, ue) {
        if z < a {
            return Err(err(
                path,
                l,
                "USEABLE_STOP_TIME",
                "USEABLE_STOP_TIME is before USEABLE_START_TIME",
            ));
        }
    }
    Ok(SegmentMeta {
        meta_line: b.line,
        object_name,
        object_id,
        center_name,
        time_system: ts,
        time_system_line: t.line,
        start,
        stop,
        useable_start: us.map(|x| x.0),
        useable_stop: ue.map(|x| x.0),
    })
}

/// Append a record to a segment; epochs must increase strictly inside a segment.
fn push_sorted<T>(records: &mut Vec<Record<T>>, rec: Record<T>, path: &Path) -> Result<(), MissionError> {
    if let Some(last) = records.last() {
        if rec.epoch <= last.epoch {
            let kind = if rec.epoch == last.epoch {
                "duplicate"
            } else {
                "unsorted"
            };
            return Err(err(
                path,
                rec.line,
                "EPOCH",
                format!(
                    "epoch {} is not after the previous record's {} (line {}) in the same segment: {kind}",
                    rec.epoch_text, last.epoch_text, last.line
                ),
            ));
        }
    }
    records.push(rec);
    Ok(())
}

/// What a segment covers: its useable window within the span of its records.
fn coverage<T>(meta: &SegmentMeta, recs: &[Record<T>]) -> Option<(Epoch, Epoch)> {
    let (w0, w1) = meta.window();
    let (r0, r1) = (recs.first()?.epoch, recs.last()?.epoch);
    let (lo, hi) = (w0.max(r0), w1.min(r1));
    (lo <= hi + tol()).then_some((lo, hi))
}

fn covers(c: Option<(Epoch, Epoch)>, t: Epoch) -> bool {
    c.is_some_and(|(lo, hi)| t >= lo - tol() && t <= hi + tol())
}

/// The records that are sampled: inside their segment's coverage and not superseded by a
/// later segment (one that covers the epoch, its ends included), in time order.
fn merged<'a, T: Clone + 'a>(segs: impl Iterator<Item = (&'a SegmentMeta, &'a [Record<T>])>) -> Vec<Record<T>> {
    let segs: Vec<_> = segs.collect();
    let covs: Vec<_> = segs.iter().map(|(m, r)| coverage(m, r)).collect();
    let mut out: Vec<Record<T>> = Vec::new();
    for (k, (_, recs)) in segs.iter().enumerate() {
        for r in recs.iter() {
            if covers(covs[k], r.epoch) && !covs[k + 1..].iter().any(|c| covers(*c, r.epoch)) {
                out.push(r.clone());
            }
        }
    }
    out.sort_by_key(|a| a.epoch);
    out
}

/// Where an epoch falls in a segmented file.
enum Lookup {
    /// Segment index, bracketing record index and fraction.
    At(usize, usize, f64),
    /// Between two segments' coverage: descriptions of the one before and the one after.
    Gap(String, String),
    Outside,
}

fn describe(meta: &SegmentMeta, c: (Epoch, Epoch)) -> String {
    let s = meta.time_system.scale();
    format!(
        "segment of line {} ({} .. {})",
        meta.meta_line,
        c.0.to_time_scale(s),
        c.1.to_time_scale(s)
    )
}

fn locate<T>(segs: &[(&SegmentMeta, &[Record<T>])], t: Epoch) -> Lookup {
    let covs: Vec<_> = segs.iter().map(|(m, r)| coverage(m, r)).collect();
    for k in (0..segs.len()).rev() {
        if covers(covs[k], t) {
            let recs = segs[k].1;
            if recs.len() == 1 {
                return Lookup::At(k, 0, 0.0);
            }
            let j = recs.partition_point(|r| r.epoch <= t).clamp(1, recs.len() - 1) - 1;
            let span = seconds_between(recs[j + 1].epoch, recs[j].epoch);
            let u = (seconds_between(t, recs[j].epoch) / span).clamp(0.0, 1.0);
            return Lookup::At(k, j, u);
        }
    }
    let before = (0..segs.len())
        .filter_map(|k| covs[k].map(|c| (k, c)))
        .filter(|(_, c)| c.1 < t)
        .max_by(|a, b| a.1 .1.cmp(&b.1 .1));
    let after = (0..segs.len())
        .filter_map(|k| covs[k].map(|c| (k, c)))
        .filter(|(_, c)| c.0 > t)
        .min_by(|a, b| a.1 .0.cmp(&b.1 .0));
    match (before, after) {
        (Some((kb, cb)), Some((ka, ca))) => Lookup::Gap(describe(segs[kb].0, cb), describe(segs[ka].0, ca)),
        _ => Lookup::Outside,
    }
}

impl Aem {
    /// The sampled records as `C_N,body`, with N the frame named `n_frame` (module doc).
    pub fn c_n_body(&self, n_frame: &str) -> Result<Vec<(Epoch, UnitQuaternion<f64>)>, MissionError> {
        self.records
            .iter()
            .map(|r| c_n_body(&self.path, r, &frames::key(n_frame)).map(|q| (r.epoch, q)))
            .collect()
    }
}

fn c_n_body(path: &Path, r: &Record<AemQuat>, n: &str) -> Result<UnitQuaternion<f64>, MissionError> {
    let a = &r.value;
    if a.src == n {
        Ok(a.q)
    } else if a.dst == n {
        Ok(a.q.inverse())
    } else {
        Err(err(
            path,
            r.line,
            "REF_FRAME_A",
            format!(
                "neither REF_FRAME_A nor REF_FRAME_B ({} / {}) is the camera OEM frame {n}",
                a.src, a.dst
            ),
        ))
    }
}

fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, u: f64) -> UnitQuaternion<f64> {
    let qb: Quaternion<f64> = if a.coords.dot(&b.coords) < 0.0 {
        -b.into_inner()
    } else {
        b.into_inner()
    };
    let b = UnitQuaternion::new_unchecked(qb);
    a.try_slerp(&b, u, 1e-12).unwrap_or(if u < 0.5 { *a } else { b })
}

fn span_text<T>(recs: &[Record<T>]) -> String {
    format!(
        "{} .. {}",
        recs.first().map(|r| r.epoch_text.as_str()).unwrap_or(""),
        recs.last().map(|r| r.epoch_text.as_str()).unwrap_or("")
    )
}

/// Resample one segmented file at a camera record (error names the camera line and the file).
fn sample_at<T>(
    cam: &Oem,
    rec: &Record<State>,
    other: &Path,
    segs: &[(&SegmentMeta, &[Record<T>])],
    merged: &[Record<T>],
) -> Result<(usize, usize, f64), MissionError> {
    match locate(segs, rec.epoch) {
        Lookup::At(k, j, u) => Ok((k, j, u)),
        Lookup::Gap(before, after) => Err(MissionError::Gap {
            path: cam.path.clone(),
            line: rec.line,
            epoch: rec.epoch_text.clone(),
            other: other.to_path_buf(),
            between: format!("between the {before} and the {after}"),
        }),
        Lookup::Outside => Err(MissionError::OutOfSpan {
            path: cam.path.clone(),
            line: rec.line,
            epoch: rec.epoch_text.clone(),
            other: other.to_path_buf(),
            span: span_text(merged),
        }),
    }
}

fn aem_segs(a: &Aem) -> Vec<(&SegmentMeta, &[Record<AemQuat>])> {
    a.segments.iter().map(|s| (&s.meta, s.records.as_slice())).collect()
}

/// Frame and centre of every segment of `oem` must be `frame` / `center` (role for messages).
fn same_frame(oem: &Oem, frame: &str, center: &str, role: &str) -> Result<(), MissionError> {
    for s in &oem.segments {
        if s.ref_frame != frame {
            return Err(err(
                &oem.path,
                s.ref_frame_line,
                "REF_FRAME",
                format!(
                    "{} differs from {role}'s {frame}: this reader does not convert between frames",
                    s.ref_frame
                ),
            ));
        }
        let c = s.meta.center_name.as_deref().unwrap_or("");
        if c != center {
            return Err(err(
                &oem.path,
                s.meta.meta_line,
                "CENTER_NAME",
                format!("{c} differs from {role}'s {center} (every position must be relative to the target)"),
            ));
        }
    }
    Ok(())
}

/// Combine parsed files into a mission (module doc); `name` becomes the mission name.
pub fn assemble(name: &str, cam: &Oem, cam_att: &Aem, tgt_att: &Aem, sun: &Oem) -> Result<Mission, MissionError> {
    let Some(first) = cam.records.first() else {
        return Err(MissionError::TooFewSamples {
            path: cam.path.clone(),
            line: cam.segments.first().map_or(1, |s| s.meta.meta_line),
            field: "DATA".into(),
            count: 0,
        });
    };
    let e0 = first.epoch;
    let ts = cam.segments[0].meta.time_system;
    let metas = |p: &Path, m: Vec<&SegmentMeta>| -> Result<(), MissionError> {
        for s in m {
            if s.time_system != ts {
                return Err(err(
                    p,
                    s.time_system_line,
                    "TIME_SYSTEM",
                    format!("{} differs from the camera OEM's {}", s.time_system.name(), ts.name()),
                ));
            }
        }
        Ok(())
    };
    metas(&cam.path, cam.segments.iter().map(|s| &s.meta).collect())?;
    metas(&cam_att.path, cam_att.segments.iter().map(|s| &s.meta).collect())?;
    metas(&tgt_att.path, tgt_att.segments.iter().map(|s| &s.meta).collect())?;
    metas(&sun.path, sun.segments.iter().map(|s| &s.meta).collect())?;
    same_frame(cam, &cam.ref_frame, &cam.center_name, "the first segment")?;
    same_frame(sun, &cam.ref_frame, &cam.center_name, "the camera OEM")?;

    // A gap in the camera OEM: the samples on either side would be joined.
    let cam_segs: Vec<_> = cam.segments.iter().map(|s| (&s.meta, s.records.as_slice())).collect();
    let mut covs: Vec<(Epoch, Epoch)> = cam_segs.iter().filter_map(|(m, r)| coverage(m, r)).collect();
    covs.sort_by_key(|a| a.0);
    let mut reach = covs.first().map(|c| c.1);
    for c in covs.iter().skip(1) {
        let end = reach.expect("set");
        if c.0 > end + tol() {
            let next = cam.records.iter().find(|r| r.epoch >= c.0).unwrap_or(first);
            let prev = cam.records.iter().rev().find(|r| r.epoch <= end).unwrap_or(first);
            return Err(err(
                &cam.path,
                next.line,
                "EPOCH",
                format!(
                    "gap between segments: no useable data from {} (line {}) to {}; the mission would be \
                     interpolated across it — split the mission at the gap",
                    prev.epoch_text, prev.line, next.epoch_text
                ),
            ));
        }
        reach = Some(end.max(c.1));
    }

    let n = cam.ref_frame.as_str();
    let att = |a: &Aem| -> Result<Vec<Vec<UnitQuaternion<f64>>>, MissionError> {
        a.segments
            .iter()
            .map(|s| s.records.iter().map(|r| c_n_body(&a.path, r, n)).collect())
            .collect()
    };
    let (qc, qt) = (att(cam_att)?, att(tgt_att)?);
    let (sc, st) = (aem_segs(cam_att), aem_segs(tgt_att));
    let ss: Vec<_> = sun.segments.iter().map(|s| (&s.meta, s.records.as_slice())).collect();
    let interp = |q: &[UnitQuaternion<f64>], j: usize, u: f64| slerp(&q[j], &q[(j + 1).min(q.len() - 1)], u);
    let mut samples = Vec::with_capacity(cam.records.len());
    for rec in &cam.records {
        let t = seconds_between(rec.epoch, e0);
        let (kc, jc, uc) = sample_at(cam, rec, &cam_att.path, &sc, &cam_att.records)?;
        let (kt, jt, ut) = sample_at(cam, rec, &tgt_att.path, &st, &tgt_att.records)?;
        let (ks, js, us) = sample_at(cam, rec, &sun.path, &ss, &sun.records)?;
        let srec = &sun.segments[ks].records;
        let s = srec[js].value.r * (1.0 - us) + srec[(js + 1).min(srec.len() - 1)].value.r * us;
        let norm = s.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(err(&sun.path, srec[js].line, "X", "Sun position is zero"));
        }
        samples.push(Sample {
            t,
            r: rec.value.r,
            v: rec.value.v,
            q_nc: interp(&qc[kc], jc, uc),
            q_nt: interp(&qt[kt], jt, ut),
            sun: s / norm,
        });
    }
    check_count(
        samples.len(),
        &cam.path,
        cam.records.last().map_or(1, |r| r.line),
        "DATA",
    )?;
    Ok(Mission {
        name: name.to_string(),
        samples,
    })
}

/// Load a mission from a TOML manifest naming the four CCSDS files (module doc). The mission
/// name is the manifest's file stem.
pub fn load(manifest: &Path) -> Result<Mission, MissionError> {
    let text = read_text(manifest)?;
    let man: Manifest = toml::from_str(&text).map_err(|e| MissionError::Manifest {
        path: manifest.to_path_buf(),
        message: e.to_string(),
    })?;
    let dir = manifest.parent().unwrap_or(Path::new(""));
    let p = |f: &Path| dir.join(f);
    let (pco, pca, pta, pso) = (
        p(&man.camera_oem),
        p(&man.camera_aem),
        p(&man.target_aem),
        p(&man.sun_oem),
    );
    let cam = parse_oem(&read_text(&pco)?, &pco)?;
    let cam_att = parse_aem(&read_text(&pca)?, &pca)?;
    let tgt_att = parse_aem(&read_text(&pta)?, &pta)?;
    let sun = parse_oem(&read_text(&pso)?, &pso)?;
    assemble(&stem_name(manifest), &cam, &cam_att, &tgt_att, &sun)
}
