//! CCSDS Navigation Data Messages as mission input (KVN, and NDM/XML through the `xml` module).
//!
//! A small TOML manifest names four files (paths relative to the manifest):
//!
//! ```toml
//! camera_oem = "camera.oem"   # OEM: camera position/velocity relative to the target centre
//! camera_aem = "camera.aem"   # AEM: camera attitude (body frame = camera frame C, OpenCV axes)
//! target_aem = "target.aem"   # AEM: target attitude (body frame = target frame T)
//! sun_oem    = "sun.oem"      # OEM: Sun position relative to the target centre (direction used)
//! gap_factor = 3              # optional: a step above 3 x the segment's median step is a hole
//! in_segment_gap = "cut"      # optional: "cut" (default) or "refuse" a hole inside a segment
//! ```
//!
//! # Messages
//!
//! A file that starts with `<` is NDM/XML and is translated into KVN first (module `xml`:
//! the same rules, errors at the XML line and element). Every file is read against the keyword
//! tables of its message type and version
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
//!   `EULER_ANGLE/ANGVEL` (2.0) (angles in degrees, rates ignored), `SPIN`, `SPIN/NUTATION`
//!   (1.0 and 2.0) and `SPIN/NUTATION_MOM` (2.0) (section "Spin states").
//!   Quaternions are normalised when their norm is within [`QUAT_TOL`] of 1 (files print 5 or
//!   so decimals) and rejected otherwise.
//!
//! A record that repeats the previous one of its segment exactly (same epoch, same numbers,
//! however written: an export artefact) is dropped, and the file's notes say which lines; the
//! same epoch with other numbers is a conflicting duplicate and is refused.
//!
//! Frames ([`frames`]): the mapping needs one inertial frame and this reader does not convert,
//! so OEM `REF_FRAME` and the reference end of an AEM must be inertial (`EME2000`/`J2000`,
//! `GCRF`, `ICRF`, `MCI`); of-date (`TOD`, `MOD`, `TEME`), Earth- or body-fixed (`ITRF*`,
//! `GTOD`, `GRC`, `TDR`, `IAU_*`, `*_FIXED`) and orbit-relative frames are refused with the
//! reason. Time systems and epochs: [`time`] (hifitime, leap seconds in UTC).
//!
//! # Segments and gaps
//!
//! Segments are kept as segments. Epochs increase strictly inside a segment. A segment covers
//! its useable window (`USEABLE_START_TIME`..`USEABLE_STOP_TIME`, defaulting to
//! `START_TIME`..`STOP_TIME`, which must contain them) intersected with the span of its data
//! lines; data outside the window may support interpolation but is never sampled. Where
//! windows overlap, the later segment in the file supersedes the earlier one (a segment that
//! starts at the previous one's last epoch, the usual way to write a manoeuvre, replaces that
//! state).
//!
//! Nothing is ever interpolated across a hole in any of the four files. A hole is
//!
//! - a gap between segments: an interval no segment's coverage reaches;
//! - a hole inside a segment: a step between two of its sampled records longer than
//!   `gap_factor` (manifest, default [`GAP_FACTOR`] = 3) times the segment's median step (the
//!   lower median of its steps, in the file's own seconds; segments of fewer than 3 records
//!   have none), unless a later segment covers that step.
//!
//! A camera OEM state inside a hole of another file (strictly, beyond [`SPAN_TOL`]) has no
//! attitude or Sun to go with it and is dropped, with a note naming the lines and the hole.
//! Between two consecutive kept camera states with a hole of any file between them, the mission
//! gets a [`DataCut`]: the legs end there ([`crate::mission::LegEnd::SegmentGap`], or
//! [`crate::mission::LegEnd::DataGap`] for a hole inside a segment) and the next leg starts a
//! new arc, as after a manoeuvre. With `in_segment_gap = "refuse"` a hole inside a segment that
//! meets the camera span refuses the mission instead, naming the file and the line after the
//! hole (gaps between segments are always cuts).
//!
//! # Spin states
//!
//! ADM 504.0-B defines the spin types by the 3-1-3 sequence of frame rotations from the
//! reference frame to the body: `(90 deg + SPIN_ALPHA, 90 deg - SPIN_DELTA, SPIN_ANGLE)`, so
//! `C_ref,body = Rz(90 deg + alpha) Rx(90 deg - delta) Rz(phi)` (active rotations): body z is
//! the spin axis, at right ascension `SPIN_ALPHA` and declination `SPIN_DELTA` in the
//! reference frame, and `SPIN_ANGLE` is the phase about it from the node of the reference
//! equator. The rotation always goes from the reference frame to the body (a spin type with
//! the body as the source, ADM 1.0 `B2A` with A the reference, is refused). The motion between
//! records is the torque-free symmetric top: the body turns about its z at the spin-angle rate
//! `w` (`SPIN_ANGLE_VEL`, deg/s) and z precesses about the fixed angular momentum `h` at `W`, so
//! that `dt` seconds (of the file's scale) after a record
//!
//! ```text
//! C_ref,body(t + dt) = Rot(h, W dt) C_ref,body(t) Rz(w dt)
//! ```
//!
//! (the 3-1-3 angles from a frame with z along `h` advance by `W dt` and `w dt`). `SPIN`:
//! `W = 0`. `SPIN/NUTATION`: `NUTATION` `theta` [deg], `NUTATION_PER` `P` [s] (`W = 2 pi / P`),
//! `NUTATION_PHASE` `psi` [deg] give `h` in body axes `(sin theta cos psi, -sin theta sin psi,
//! cos theta)`. `SPIN/NUTATION_MOM`: `MOMENTUM_ALPHA/DELTA` give `h` in the reference frame and
//! `NUTATION_VEL` is `W` [deg/s]. Between two records each is carried to the epoch by its own
//! motion and the two are slerped (exact for a motion that the records share).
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
//! `REF_FRAME` (`J2000` is taken as `EME2000`); an AEM where neither matches is rejected
//! (naming its `REF_FRAME_A` line), as is a Sun OEM in another frame or with another centre than
//! the camera OEM, or any segment of the camera OEM in another frame or centre than its first.
//! The camera body frame is taken to be the OpenCV camera frame C (x right, y down, z
//! boresight) and the target body frame to be T (z = north pole); the program's samples get
//! `q_nc = C_NC`, `q_nt = C_NT`.
//!
//! # Time
//!
//! Epochs are read in each segment's `TIME_SYSTEM` ([`time`]). Mission time is
//! `t = epoch - first camera epoch` counted in seconds of the camera OEM's time scale (its
//! `TIME_SYSTEM`; UTC counts TAI seconds, leap seconds included), because the OEM's
//! velocities are per second of that scale; the other files may be in another supported
//! system and their epochs are converted to it exactly with hifitime. Facility time is mission
//! time times the facility's `time_scale`. The mission says which scale it counts in
//! ([`Mission::time_scale`] and a note).
//!
//! # Resampling
//!
//! Both AEMs and the Sun OEM are resampled onto the kept camera OEM epochs, each inside the one
//! segment that covers the epoch: attitudes by quaternion slerp (shortest arc) between the
//! bracketing records, after carrying spin states by their motion; exactly on a record the
//! record itself; the result normalised (norm within 1e-15 of 1). The Sun by linear
//! interpolation of the position and normalisation. A camera epoch outside a file's coverage
//! (tolerance [`SPAN_TOL`]) is an error naming the camera OEM line and the other file.
//!
//! # Checks on the assembled mission
//!
//! An AEM whose `CENTER_NAME` differs from the camera OEM's is used (an attitude does not depend
//! on the centre) with a note. When the target centre lies more than [`FOV_HALF_ANGLE_DEG`]
//! from the camera boresight on more than [`FOV_SAMPLES`] samples, a warning says so: the
//! camera AEM is likely read in the wrong convention (a scalar-first quaternion written where
//! scalar-last belongs, a conjugate, another body frame). It cannot see an error that leaves
//! the boresight on the target (a wrong roll only).

use std::path::{Path, PathBuf};

pub use hifitime::Epoch;
use hifitime::Unit;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::{check_count, read_text, stem_name};
use super::{DataCut, GapKind, Mission, MissionError, Sample};

mod aem;
mod assemble;
pub mod frames;
mod kvn;
mod oem;
pub mod time;
mod timeline;
mod xml;

pub use assemble::{assemble, assemble_with, fov_note, FOV_HALF_ANGLE_DEG, FOV_SAMPLES};
pub use time::{parse_epoch, seconds_between, seconds_in, TimeSystem};
pub use timeline::slerp;
use timeline::*;

use kvn::{err, Block};

/// Tolerance on an epoch being inside a segment's coverage [s].
pub const SPAN_TOL: f64 = 1e-6;

/// Largest accepted deviation of an AEM quaternion's norm from 1 (the quaternion is then
/// normalised).
pub const QUAT_TOL: f64 = 1e-3;

/// Default of [`Manifest::gap_factor`].
pub const GAP_FACTOR: f64 = 3.0;

/// What a hole inside one segment does ([`Manifest::in_segment_gap`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GapPolicy {
    /// The legs are cut at the hole (default).
    #[default]
    Cut,
    /// The mission is refused, naming the hole.
    Refuse,
}

fn default_gap_factor() -> f64 {
    GAP_FACTOR
}

/// Manifest naming the four CCSDS files (paths relative to the manifest), and the gap rule.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub camera_oem: PathBuf,
    pub camera_aem: PathBuf,
    pub target_aem: PathBuf,
    pub sun_oem: PathBuf,
    /// A step inside a segment longer than this many times the segment's median step is a
    /// hole (module doc). Default [`GAP_FACTOR`]; must be above 1.
    #[serde(default = "default_gap_factor")]
    pub gap_factor: f64,
    /// `"cut"` (default: the legs are cut at a hole) or `"refuse"` (the mission is refused).
    #[serde(default)]
    pub in_segment_gap: GapPolicy,
    /// The target body: `"itokawa"`, `"bennu"`, semi-axes `"a b c"` [m] (optionally after a
    /// name) or an OBJ path relative to the manifest ([`crate::mission::body`]).
    #[serde(default)]
    pub body: Option<String>,
}

/// How [`assemble`] treats gaps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapRule {
    pub factor: f64,
    pub policy: GapPolicy,
}

impl Default for GapRule {
    fn default() -> Self {
        Self {
            factor: GAP_FACTOR,
            policy: GapPolicy::Cut,
        }
    }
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
    /// Lines of the exact duplicate records dropped (module doc).
    pub duplicates: Vec<usize>,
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
    /// Line of the segment's `REF_FRAME_A` (named when neither frame is the mission's).
    pub frame_line: usize,
    /// For the spin types: the torque-free motion that carries the attitude away from the
    /// record's epoch (`src` is then always the reference frame, `dst` the body).
    pub spin: Option<Spin>,
}

/// The motion of a spin-state record (module doc, "Spin states"): the body turns about its
/// own z axis at `spin_rate`, and that axis precesses about the fixed unit vector `h` (the
/// angular momentum, in the reference frame) at `nutation_rate`; rates in rad per second of
/// the file's time scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spin {
    pub h: Vector3<f64>,
    pub spin_rate: f64,
    pub nutation_rate: f64,
}

impl Spin {
    /// `C_ref,body` at `dt` seconds after the record whose attitude is `q`:
    /// `Rot(h, nutation_rate dt) q Rz(spin_rate dt)`.
    pub fn propagate(&self, q: &UnitQuaternion<f64>, dt: f64) -> UnitQuaternion<f64> {
        if dt == 0.0 {
            return *q;
        }
        let z = nalgebra::Unit::new_unchecked(Vector3::z());
        let spin = UnitQuaternion::from_axis_angle(&z, self.spin_rate * dt);
        let out = if self.nutation_rate == 0.0 {
            q * spin
        } else {
            let h = nalgebra::Unit::new_normalize(self.h);
            UnitQuaternion::from_axis_angle(&h, self.nutation_rate * dt) * q * spin
        };
        UnitQuaternion::new_normalize(out.into_inner())
    }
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
    /// Lines of the exact duplicate records dropped (module doc).
    pub duplicates: Vec<usize>,
    pub version: String,
    /// Of the first segment.
    pub time_system: String,
    /// The useable records of all segments, later segments superseding overlaps, in time order.
    pub records: Vec<Record<AemQuat>>,
    pub segments: Vec<AemSegment>,
}

impl SegmentMeta {
    fn remap(&mut self, map: &[usize]) {
        self.meta_line = xml::back(map, self.meta_line);
        self.time_system_line = xml::back(map, self.time_system_line);
    }
}

impl Oem {
    /// Line numbers of a translated NDM/XML file back to the XML lines.
    fn remap(&mut self, map: &[usize]) {
        for s in &mut self.segments {
            s.meta.remap(map);
            s.ref_frame_line = xml::back(map, s.ref_frame_line);
            for r in &mut s.records {
                r.line = xml::back(map, r.line);
            }
            for c in &mut s.covariances {
                c.line = xml::back(map, c.line);
            }
        }
        for r in &mut self.records {
            r.line = xml::back(map, r.line);
        }
        for l in &mut self.duplicates {
            *l = xml::back(map, *l);
        }
    }
}

impl Aem {
    /// Line numbers of a translated NDM/XML file back to the XML lines.
    fn remap(&mut self, map: &[usize]) {
        for s in &mut self.segments {
            s.meta.remap(map);
            for r in &mut s.records {
                r.line = xml::back(map, r.line);
                r.value.frame_line = xml::back(map, r.value.frame_line);
            }
        }
        for r in &mut self.records {
            r.line = xml::back(map, r.line);
            r.value.frame_line = xml::back(map, r.value.frame_line);
        }
        for l in &mut self.duplicates {
            *l = xml::back(map, *l);
        }
    }
}

/// Parse an OEM, KVN or NDM/XML (the `xml` module); `path` is used in messages.
pub fn parse_oem(text: &str, path: &Path) -> Result<Oem, MissionError> {
    if xml::is_xml(text) {
        let (kvn, map) = xml::to_kvn(text, "oem", path)?;
        let mut o = oem::parse_oem_kvn(&kvn, path).map_err(|e| xml::remap_error(e, &map))?;
        o.remap(&map);
        return Ok(o);
    }
    oem::parse_oem_kvn(text, path)
}

/// Parse an AEM, KVN or NDM/XML (the `xml` module); `path` is used in messages.
pub fn parse_aem(text: &str, path: &Path) -> Result<Aem, MissionError> {
    if xml::is_xml(text) {
        let (kvn, map) = xml::to_kvn(text, "aem", path)?;
        let mut a = aem::parse_aem_kvn(&kvn, path).map_err(|e| xml::remap_error(e, &map))?;
        a.remap(&map);
        return Ok(a);
    }
    aem::parse_aem_kvn(text, path)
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
    let grammar = |table| kvn::Grammar {
        table,
        kind: spec.kind,
        version: v,
        path,
    };
    let (header_keys, meta_keys) = (grammar(spec.header), grammar(spec.meta));
    for (i, raw) in text.lines().enumerate().skip(vline) {
        let line = i + 1;
        match (&st, kvn::classify(raw)) {
            (_, Line::Blank | Line::Comment) => {}
            (St::Header, Line::Keyword(k, val)) => header.push(k, val, line, &header_keys)?,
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
            (St::Meta, Line::Keyword(k, val)) => meta.push(k, val, line, &meta_keys)?,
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
    let ts = TimeSystem::parse(&t.value).map_err(|m| err(path, t.line, "TIME_SYSTEM", m.to_string()))?;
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

/// Exact duplicate records seen by a reader: the line of each dropped copy.
#[derive(Debug, Default)]
pub(crate) struct Duplicates {
    pub(crate) lines: Vec<usize>,
    /// The numbers of the last record kept, to tell an exact duplicate from a conflict.
    last_raw: Vec<f64>,
}

/// The note of a file that had exact duplicates dropped at `lines` (`None` when none).
pub fn duplicates_note(path: &Path, lines: &[usize]) -> Option<String> {
    let n = lines.len();
    (n > 0).then(|| {
        let shown: Vec<String> = lines.iter().take(8).map(|l| l.to_string()).collect();
        format!(
            "{}: {n} exact duplicate record{} dropped (line{} {}{}): same epoch and same values as the record before",
            path.display(),
            if n == 1 { "" } else { "s" },
            if n == 1 { "" } else { "s" },
            shown.join(", "),
            if n > 8 { ", ..." } else { "" }
        )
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
    if !(man.gap_factor.is_finite() && man.gap_factor > 1.0) {
        return Err(MissionError::Manifest {
            path: manifest.to_path_buf(),
            message: format!(
                "gap_factor = {}: must be a number above 1 (a step that many times the median is a hole)",
                man.gap_factor
            ),
        });
    }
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
    let rule = GapRule {
        factor: man.gap_factor,
        policy: man.in_segment_gap,
    };
    let body = match &man.body {
        None => None,
        Some(v) => Some(
            crate::mission::body::TargetBody::parse(v, dir).map_err(|message| MissionError::Body {
                path: manifest.to_path_buf(),
                line: key_line(&text, "body"),
                field: "body".into(),
                message,
            })?,
        ),
    };
    let mut m = assemble_with(&stem_name(manifest), &cam, &cam_att, &tgt_att, &sun, &rule)?;
    m.body = body;
    Ok(m)
}

/// 1-based line of the TOML key `key` in `text` (1 when not found on a line of its own).
fn key_line(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(1, |i| i + 1)
}
