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
//! # OEM (CCSDS 502.0-B, versions 1–3)
//!
//! `CCSDS_OEM_VERS` first, header keywords, then one or more segments: `META_START` ..
//! `META_STOP` (requires `CENTER_NAME`, `REF_FRAME`, `TIME_SYSTEM`), then data lines
//! `epoch x y z vx vy vz [ax ay az]` in km, km/s (km/s^2, ignored). `COMMENT` lines are skipped
//! anywhere, `COVARIANCE_START` .. `COVARIANCE_STOP` blocks are skipped. Epochs must increase
//! strictly inside a segment; when a segment starts at the last epoch of the previous one (a
//! common way to write a manoeuvre), the later segment's state replaces the earlier one.
//!
//! # AEM (CCSDS 504.0-B-1 and 504.0-B-2)
//!
//! `CCSDS_AEM_VERS = 1.0 | 2.0`, segments `META_START` .. `META_STOP` with `REF_FRAME_A`,
//! `REF_FRAME_B`, `TIME_SYSTEM`, `ATTITUDE_TYPE = QUATERNION` (other types are rejected),
//! `QUATERNION_TYPE = FIRST | LAST` and `ATTITUDE_DIR = A2B | B2A`, then `DATA_START` ..
//! `DATA_STOP` with lines `epoch q q q q`. Version 1 requires both `QUATERNION_TYPE` and
//! `ATTITUDE_DIR`; in version 2 (which dropped `QUATERNION_TYPE` and fixed the order to
//! `Q1 Q2 Q3 QC`) missing keywords default to `LAST` and `A2B`.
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
//! `R(q) = M^T = C_XY`. With X = the source frame of `ATTITUDE_DIR` (A for `A2B`, B for `B2A`)
//! and Y the destination:
//!
//! - the inertial frame N is the source (e.g. `REF_FRAME_A = EME2000`, body B, `A2B`):
//!   `C_N,body = R(q)`, the Hamilton quaternion `(qc, q1, q2, q3)` as is;
//! - N is the destination (`B2A` with A = N, or `A2B` with A = the body): `C_N,body = R(q)^T`,
//!   the conjugate.
//!
//! Worked case (used in the tests): a body frame turned +90 deg about z from N (body x along
//! N y) is `C_NB = Rz(90)`; CCSDS `A2B` with A = N writes `q1 q2 q3 qc = 0 0 0.7071 0.7071`, and
//! `M = Rz(-90)` maps N y to body x, as the standard says.
//!
//! Which of `REF_FRAME_A` / `REF_FRAME_B` is N is decided by matching the camera OEM's
//! `REF_FRAME` (case-insensitive; `J2000` is taken as `EME2000`); an AEM where neither matches
//! is rejected, as is a Sun OEM in another frame, with another centre than the camera OEM, or
//! any file in another `TIME_SYSTEM`. The camera body frame is taken to be the OpenCV camera
//! frame C (x right, y down, z boresight) and the target body frame to be T (z = north pole);
//! the program's samples get `q_nc = C_NC`, `q_nt = C_NT`.
//!
//! # Epochs and resampling
//!
//! Epochs `YYYY-MM-DDThh:mm:ss[.s…][Z]` and `YYYY-DDDThh:mm:ss[.s…][Z]` are converted to a day
//! number (proleptic Gregorian) and seconds of day; differences are taken in the file's time
//! system as a uniform scale with **no leap seconds** (an `ss = 60` is counted as an ordinary
//! second; for UTC across a leap second the result is off by 1 s). Mission time is
//! `t = epoch - first camera OEM epoch` [s]. Both AEMs and the Sun OEM are resampled onto the
//! camera OEM epochs: attitudes by quaternion slerp (shortest arc) between the bracketing
//! records, the Sun by linear interpolation of the position and normalisation. A camera epoch
//! outside a file's span (tolerance [`SPAN_TOL`]) is an error naming the camera OEM line and the
//! other file with its span.

use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

use super::csv::parse_finite;
use super::{check_count, read_text, stem_name, unit_quat};
use super::{Mission, MissionError, Sample};

/// Tolerance on an epoch being inside a resampled file's span [s].
pub const SPAN_TOL: f64 = 1e-6;

/// Manifest naming the four CCSDS files (paths relative to the manifest).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub camera_oem: PathBuf,
    pub camera_aem: PathBuf,
    pub target_aem: PathBuf,
    pub sun_oem: PathBuf,
}

/// A calendar epoch: day number since 2000-01-01 and seconds of that day.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epoch {
    pub day: i64,
    pub sec: f64,
}

impl Epoch {
    /// `self - other` [s] (no leap seconds).
    pub fn seconds_since(&self, other: &Epoch) -> f64 {
        (self.day - other.day) as f64 * 86400.0 + (self.sec - other.sec)
    }
}

/// Days from 1970-01-01 to a proleptic Gregorian date (H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn is_leap(y: i64) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

fn digits(s: &str, n: usize) -> Option<i64> {
    if s.len() == n && s.bytes().all(|b| b.is_ascii_digit()) {
        s.parse().ok()
    } else {
        None
    }
}

/// Parse a CCSDS ASCII epoch (`YYYY-MM-DDThh:mm:ss[.fff]` or `YYYY-DDDThh:mm:ss[.fff]`,
/// optional trailing `Z`).
pub fn parse_epoch(s: &str) -> Option<Epoch> {
    let s = s.trim();
    let s = s.strip_suffix('Z').unwrap_or(s);
    let (date, time) = s.split_once('T')?;
    let mut dp = date.split('-');
    let year = digits(dp.next()?, 4)?;
    let second = dp.next()?;
    let day0 = days_from_civil(2000, 1, 1);
    let day = match dp.next() {
        Some(dd) => {
            let (mo, d) = (digits(second, 2)?, digits(dd, 2)?);
            let mdays = [
                31,
                if is_leap(year) { 29 } else { 28 },
                31,
                30,
                31,
                30,
                31,
                31,
                30,
                31,
                30,
                31,
            ];
            if !(1..=12).contains(&mo) || d < 1 || d > mdays[(mo - 1) as usize] {
                return None;
            }
            days_from_civil(year, mo, d)
        }
        None => {
            let doy = digits(second, 3)?;
            if doy < 1 || doy > if is_leap(year) { 366 } else { 365 } {
                return None;
            }
            days_from_civil(year, 1, 1) + doy - 1
        }
    };
    if dp.next().is_some() {
        return None;
    }
    let mut tp = time.split(':');
    let hh = digits(tp.next()?, 2)?;
    let mm = digits(tp.next()?, 2)?;
    let ss_text = tp.next()?;
    if tp.next().is_some() || hh > 23 || mm > 59 {
        return None;
    }
    let (int, frac) = ss_text.split_once('.').unwrap_or((ss_text, ""));
    if digits(int, 2).is_none() || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let ss: f64 = ss_text.parse().ok()?;
    if !(0.0..61.0).contains(&ss) {
        return None;
    }
    Some(Epoch {
        day: day - day0,
        sec: hh as f64 * 3600.0 + mm as f64 * 60.0 + ss,
    })
}

/// One line of a KVN file, classified.
enum Kvn<'a> {
    Blank,
    Comment,
    Keyword(&'a str, &'a str),
    Other(&'a str),
}

fn classify(raw: &str) -> Kvn<'_> {
    let t = raw.trim();
    if t.is_empty() {
        Kvn::Blank
    } else if t == "COMMENT" || t.starts_with("COMMENT ") || t.starts_with("COMMENT\t") {
        Kvn::Comment
    } else if let Some((k, v)) = t.split_once('=') {
        Kvn::Keyword(k.trim(), v.trim())
    } else {
        Kvn::Other(t)
    }
}

fn frame_key(s: &str) -> String {
    let u = s.trim().to_ascii_uppercase();
    if u == "J2000" {
        "EME2000".into()
    } else {
        u
    }
}

fn ccsds_err(path: &Path, line: usize, field: &str, message: impl Into<String>) -> MissionError {
    MissionError::Ccsds {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message: message.into(),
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

/// A parsed OEM (all segments merged).
#[derive(Debug, Clone, PartialEq)]
pub struct Oem {
    pub path: PathBuf,
    pub version: String,
    pub center_name: String,
    pub ref_frame: String,
    pub time_system: String,
    pub records: Vec<Record<State>>,
}

/// A parsed AEM quaternion record, in Hamilton order `(w, x, y, z)`, with the frames it
/// rotates from (`src`) and to (`dst`) by `ATTITUDE_DIR`: `R(q) = C_src,dst`.
#[derive(Debug, Clone, PartialEq)]
pub struct AemQuat {
    pub q: UnitQuaternion<f64>,
    pub src: String,
    pub dst: String,
}

/// A parsed AEM (all segments merged).
#[derive(Debug, Clone, PartialEq)]
pub struct Aem {
    pub path: PathBuf,
    pub version: String,
    pub time_system: String,
    pub records: Vec<Record<AemQuat>>,
}

#[derive(Default)]
struct Meta {
    line: usize,
    keys: Vec<(String, String, usize)>,
}

impl Meta {
    /// A keyword with two allowed values: `true` for `values.0`, `false` for `values.1`;
    /// required when `required` (AEM 1.0), otherwise `default` when absent.
    fn choice(
        &self,
        key: &str,
        values: (&str, &str),
        required: bool,
        default: bool,
        path: &Path,
    ) -> Result<bool, MissionError> {
        match self.get(key) {
            Some((v, l)) => {
                let u = v.to_ascii_uppercase();
                if u == values.0 {
                    Ok(true)
                } else if u == values.1 {
                    Ok(false)
                } else {
                    Err(ccsds_err(
                        path,
                        l,
                        key,
                        format!("`{v}` (expected {} or {})", values.0, values.1),
                    ))
                }
            }
            None if required => Err(ccsds_err(
                path,
                self.line,
                key,
                format!("missing keyword {key} (required in AEM 1.0)"),
            )),
            None => Ok(default),
        }
    }

    fn get(&self, k: &str) -> Option<(&str, usize)> {
        self.keys
            .iter()
            .find(|(key, _, _)| key == k)
            .map(|(_, v, l)| (v.as_str(), *l))
    }
    fn need(&self, k: &str, path: &Path) -> Result<(&str, usize), MissionError> {
        self.get(k)
            .ok_or_else(|| ccsds_err(path, self.line, k, format!("missing keyword {k} in META block")))
    }
}

fn push_record<T>(
    records: &mut Vec<Record<T>>,
    rec: Record<T>,
    segment_first: bool,
    path: &Path,
) -> Result<(), MissionError> {
    if let Some(last) = records.last() {
        let dt = rec.epoch.seconds_since(&last.epoch);
        if dt == 0.0 && segment_first {
            records.pop();
        } else if dt <= 0.0 {
            let kind = if dt == 0.0 { "duplicate" } else { "unsorted" };
            return Err(ccsds_err(
                path,
                rec.line,
                "EPOCH",
                format!(
                    "epoch {} is not after the previous record's {} (line {}): {kind}",
                    rec.epoch_text, last.epoch_text, last.line
                ),
            ));
        }
    }
    records.push(rec);
    Ok(())
}

fn parse_epoch_field(s: &str, path: &Path, line: usize) -> Result<Epoch, MissionError> {
    parse_epoch(s).ok_or_else(|| {
        ccsds_err(
            path,
            line,
            "EPOCH",
            format!("`{s}` is not a CCSDS epoch (YYYY-MM-DDThh:mm:ss[.fff] or YYYY-DDDThh:mm:ss[.fff])"),
        )
    })
}

fn check_version(text: &str, path: &Path, key: &str) -> Result<(String, usize), MissionError> {
    for (i, raw) in text.lines().enumerate() {
        match classify(raw) {
            Kvn::Blank | Kvn::Comment => continue,
            Kvn::Keyword(k, v) if k == key => return Ok((v.to_string(), i + 1)),
            _ => return Err(ccsds_err(path, i + 1, key, format!("the first keyword must be {key}"))),
        }
    }
    Err(ccsds_err(path, 1, key, format!("empty file: no {key}")))
}

/// Parse an OEM (KVN); `path` is used in messages.
pub fn parse_oem(text: &str, path: &Path) -> Result<Oem, MissionError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (version, vline) = check_version(text, path, "CCSDS_OEM_VERS")?;
    if !matches!(version.as_str(), "1.0" | "2.0" | "3.0") {
        return Err(ccsds_err(
            path,
            vline,
            "CCSDS_OEM_VERS",
            format!("unsupported version `{version}`"),
        ));
    }
    #[derive(PartialEq)]
    enum St {
        Header,
        Meta,
        Data,
        Cov,
    }
    let mut st = St::Header;
    let mut meta = Meta::default();
    let mut frame: Option<(String, String, String)> = None;
    let mut records = Vec::new();
    let mut segment_first = false;
    for (i, raw) in text.lines().enumerate().skip(vline) {
        let line = i + 1;
        let kvn = classify(raw);
        match (&st, kvn) {
            (_, Kvn::Blank | Kvn::Comment) => {}
            (St::Cov, Kvn::Other("COVARIANCE_STOP")) => st = St::Data,
            (St::Cov, _) => {}
            (St::Header | St::Data, Kvn::Other("META_START")) => {
                st = St::Meta;
                meta = Meta { line, keys: Vec::new() };
            }
            (St::Header, Kvn::Keyword(..)) => {}
            (St::Meta, Kvn::Keyword(k, v)) => meta.keys.push((k.to_string(), v.to_string(), line)),
            (St::Meta, Kvn::Other("META_STOP")) => {
                let (c, _) = meta.need("CENTER_NAME", path)?;
                let (f, fl) = meta.need("REF_FRAME", path)?;
                let (ts, tl) = meta.need("TIME_SYSTEM", path)?;
                let this = (
                    c.trim().to_ascii_uppercase(),
                    frame_key(f),
                    ts.trim().to_ascii_uppercase(),
                );
                if let Some(prev) = &frame {
                    if prev.1 != this.1 {
                        return Err(ccsds_err(
                            path,
                            fl,
                            "REF_FRAME",
                            format!("segment frame {} differs from the first segment's {}", this.1, prev.1),
                        ));
                    }
                    if prev.0 != this.0 {
                        return Err(ccsds_err(
                            path,
                            meta.line,
                            "CENTER_NAME",
                            format!("segment centre {} differs from the first segment's {}", this.0, prev.0),
                        ));
                    }
                    if prev.2 != this.2 {
                        return Err(ccsds_err(
                            path,
                            tl,
                            "TIME_SYSTEM",
                            format!(
                                "segment time system {} differs from the first segment's {}",
                                this.2, prev.2
                            ),
                        ));
                    }
                }
                frame = Some(this);
                st = St::Data;
                segment_first = true;
            }
            (St::Data, Kvn::Other("COVARIANCE_START")) => st = St::Cov,
            (St::Data, Kvn::Other("DATA_START" | "DATA_STOP")) => {}
            (St::Data, Kvn::Other(t)) => {
                let f: Vec<&str> = t.split_whitespace().collect();
                if f.len() != 7 && f.len() != 10 {
                    return Err(ccsds_err(
                        path,
                        line,
                        "DATA",
                        format!(
                            "{} fields, expected `epoch x y z vx vy vz` (7) or with accelerations (10)",
                            f.len()
                        ),
                    ));
                }
                let epoch = parse_epoch_field(f[0], path, line)?;
                const NAMES: [&str; 6] = ["X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT"];
                let mut x = [0.0; 6];
                for k in 0..6 {
                    x[k] = parse_finite(f[k + 1], path, line, NAMES[k])? * 1e3;
                }
                for (k, name) in ["X_DDOT", "Y_DDOT", "Z_DDOT"].iter().enumerate() {
                    if let Some(s) = f.get(7 + k) {
                        parse_finite(s, path, line, name)?;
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
                push_record(&mut records, rec, segment_first, path)?;
                segment_first = false;
            }
            (St::Header, Kvn::Other(t)) => {
                return Err(ccsds_err(path, line, t, "expected a header keyword or META_START"))
            }
            (St::Meta, Kvn::Other(t)) => {
                return Err(ccsds_err(path, line, t, "expected a metadata keyword or META_STOP"))
            }
            (St::Data, Kvn::Keyword(k, _)) => return Err(ccsds_err(path, line, k, "keyword outside a META block")),
        }
    }
    if st == St::Meta {
        return Err(ccsds_err(path, meta.line, "META_STOP", "META block not closed"));
    }
    if st == St::Cov {
        return Err(ccsds_err(
            path,
            text.lines().count(),
            "COVARIANCE_STOP",
            "covariance block not closed",
        ));
    }
    let Some((center_name, ref_frame, time_system)) = frame else {
        return Err(ccsds_err(path, text.lines().count().max(1), "META_START", "no segment"));
    };
    Ok(Oem {
        path: path.to_path_buf(),
        version,
        center_name,
        ref_frame,
        time_system,
        records,
    })
}

/// Parse an AEM (KVN); `path` is used in messages.
pub fn parse_aem(text: &str, path: &Path) -> Result<Aem, MissionError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let (version, vline) = check_version(text, path, "CCSDS_AEM_VERS")?;
    let v1 = match version.as_str() {
        "1.0" => true,
        "2.0" => false,
        _ => {
            return Err(ccsds_err(
                path,
                vline,
                "CCSDS_AEM_VERS",
                format!("unsupported version `{version}` (1.0 or 2.0)"),
            ))
        }
    };
    #[derive(PartialEq)]
    enum St {
        Header,
        Meta,
        Between,
        Data,
    }
    let mut st = St::Header;
    let mut meta = Meta::default();
    let mut seg: Option<(bool, String, String)> = None; // (scalar first, src, dst)
    let mut time_system: Option<String> = None;
    let mut records = Vec::new();
    let mut segment_first = false;
    for (i, raw) in text.lines().enumerate().skip(vline) {
        let line = i + 1;
        match (&st, classify(raw)) {
            (_, Kvn::Blank | Kvn::Comment) => {}
            (St::Header | St::Between, Kvn::Other("META_START")) => {
                st = St::Meta;
                meta = Meta { line, keys: Vec::new() };
            }
            (St::Header, Kvn::Keyword(..)) => {}
            (St::Meta, Kvn::Keyword(k, v)) => meta.keys.push((k.to_string(), v.to_string(), line)),
            (St::Meta, Kvn::Other("META_STOP")) => {
                let (a, _) = meta.need("REF_FRAME_A", path)?;
                let (b, _) = meta.need("REF_FRAME_B", path)?;
                let (ts, tl) = meta.need("TIME_SYSTEM", path)?;
                let ts = ts.trim().to_ascii_uppercase();
                if let Some(prev) = &time_system {
                    if *prev != ts {
                        return Err(ccsds_err(
                            path,
                            tl,
                            "TIME_SYSTEM",
                            format!("segment time system {ts} differs from the first segment's {prev}"),
                        ));
                    }
                }
                time_system = Some(ts);
                let (at, al) = meta.need("ATTITUDE_TYPE", path)?;
                if !at.eq_ignore_ascii_case("QUATERNION") {
                    return Err(ccsds_err(
                        path,
                        al,
                        "ATTITUDE_TYPE",
                        format!("`{at}` is not supported (only QUATERNION)"),
                    ));
                }
                let qt = meta.choice("QUATERNION_TYPE", ("FIRST", "LAST"), v1, false, path)?;
                let a2b = meta.choice("ATTITUDE_DIR", ("A2B", "B2A"), v1, true, path)?;
                let (a, b) = (frame_key(a), frame_key(b));
                seg = Some(if a2b { (qt, a, b) } else { (qt, b, a) });
                st = St::Between;
            }
            (St::Between, Kvn::Other("DATA_START")) => {
                st = St::Data;
                segment_first = true;
            }
            (St::Data, Kvn::Other("DATA_STOP")) => st = St::Between,
            (St::Data, Kvn::Other(t)) => {
                let Some((first, src, dst)) = &seg else {
                    return Err(ccsds_err(path, line, "DATA_START", "data before metadata"));
                };
                let f: Vec<&str> = t.split_whitespace().collect();
                if f.len() != 5 {
                    return Err(ccsds_err(
                        path,
                        line,
                        "DATA",
                        format!("{} fields, expected `epoch` and 4 quaternion components", f.len()),
                    ));
                }
                let epoch = parse_epoch_field(f[0], path, line)?;
                let names: [&str; 4] = if *first {
                    ["QC", "Q1", "Q2", "Q3"]
                } else {
                    ["Q1", "Q2", "Q3", "QC"]
                };
                let mut x = [0.0; 4];
                for k in 0..4 {
                    x[k] = parse_finite(f[k + 1], path, line, names[k])?;
                }
                let wxyz = if *first { x } else { [x[3], x[0], x[1], x[2]] };
                let q = unit_quat(wxyz, path, line, "quaternion")?;
                let rec = Record {
                    epoch,
                    epoch_text: f[0].to_string(),
                    line,
                    value: AemQuat {
                        q,
                        src: src.clone(),
                        dst: dst.clone(),
                    },
                };
                push_record(&mut records, rec, segment_first, path)?;
                segment_first = false;
            }
            (St::Header, Kvn::Other(t)) => {
                return Err(ccsds_err(path, line, t, "expected a header keyword or META_START"))
            }
            (St::Meta, Kvn::Other(t)) => {
                return Err(ccsds_err(path, line, t, "expected a metadata keyword or META_STOP"))
            }
            (St::Between, Kvn::Other(t)) => return Err(ccsds_err(path, line, t, "expected DATA_START or META_START")),
            (St::Between | St::Data, Kvn::Keyword(k, _)) => {
                return Err(ccsds_err(path, line, k, "keyword outside a META block"))
            }
        }
    }
    let end = text.lines().count().max(1);
    match st {
        St::Meta => return Err(ccsds_err(path, meta.line, "META_STOP", "META block not closed")),
        St::Data => return Err(ccsds_err(path, end, "DATA_STOP", "DATA block not closed")),
        _ => {}
    }
    let Some(time_system) = time_system else {
        return Err(ccsds_err(path, end, "META_START", "no segment"));
    };
    if records.is_empty() {
        return Err(ccsds_err(path, end, "DATA_START", "no attitude records"));
    }
    Ok(Aem {
        path: path.to_path_buf(),
        version,
        time_system,
        records,
    })
}

impl Aem {
    /// The records as `C_N,body`, with N the frame named `n_frame` (module doc).
    pub fn c_n_body(&self, n_frame: &str) -> Result<Vec<(Epoch, UnitQuaternion<f64>)>, MissionError> {
        let n = frame_key(n_frame);
        self.records
            .iter()
            .map(|r| {
                let a = &r.value;
                if a.src == n {
                    Ok((r.epoch, a.q))
                } else if a.dst == n {
                    Ok((r.epoch, a.q.inverse()))
                } else {
                    Err(ccsds_err(
                        &self.path,
                        r.line,
                        "REF_FRAME_A",
                        format!(
                            "neither REF_FRAME_A nor REF_FRAME_B ({} / {}) is the camera OEM frame {n}",
                            a.src, a.dst
                        ),
                    ))
                }
            })
            .collect()
    }
}

/// Bracketing interval and fraction for time `t` in sorted `ts`, or `None` outside the span.
fn bracket(ts: &[f64], t: f64) -> Option<(usize, f64)> {
    let (first, last) = (*ts.first()?, *ts.last()?);
    if t < first - SPAN_TOL || t > last + SPAN_TOL {
        return None;
    }
    if ts.len() == 1 {
        return Some((0, 0.0));
    }
    let j = ts.partition_point(|&x| x <= t).clamp(1, ts.len() - 1) - 1;
    let u = ((t - ts[j]) / (ts[j + 1] - ts[j])).clamp(0.0, 1.0);
    Some((j, u))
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

fn out_of_span<T>(cam: &Oem, rec: &Record<State>, other: &Path, recs: &[Record<T>]) -> MissionError {
    MissionError::OutOfSpan {
        path: cam.path.clone(),
        line: rec.line,
        epoch: rec.epoch_text.clone(),
        other: other.to_path_buf(),
        span: format!(
            "{} .. {}",
            recs.first().map(|r| r.epoch_text.as_str()).unwrap_or(""),
            recs.last().map(|r| r.epoch_text.as_str()).unwrap_or("")
        ),
    }
}

/// Combine parsed files into a mission (module doc); `name` becomes the mission name.
pub fn assemble(name: &str, cam: &Oem, cam_att: &Aem, tgt_att: &Aem, sun: &Oem) -> Result<Mission, MissionError> {
    let Some(first) = cam.records.first() else {
        return Err(MissionError::TooFewSamples {
            path: cam.path.clone(),
            line: 1,
            field: "DATA".into(),
            count: 0,
        });
    };
    let e0 = first.epoch;
    for (p, ts, line) in [
        (
            &cam_att.path,
            &cam_att.time_system,
            cam_att.records.first().map_or(1, |r| r.line),
        ),
        (
            &tgt_att.path,
            &tgt_att.time_system,
            tgt_att.records.first().map_or(1, |r| r.line),
        ),
        (&sun.path, &sun.time_system, sun.records.first().map_or(1, |r| r.line)),
    ] {
        if *ts != cam.time_system {
            return Err(ccsds_err(
                p,
                line,
                "TIME_SYSTEM",
                format!("{ts} differs from the camera OEM's {}", cam.time_system),
            ));
        }
    }
    if sun.ref_frame != cam.ref_frame {
        return Err(ccsds_err(
            &sun.path,
            1,
            "REF_FRAME",
            format!("{} differs from the camera OEM's {}", sun.ref_frame, cam.ref_frame),
        ));
    }
    if sun.center_name != cam.center_name {
        return Err(ccsds_err(
            &sun.path,
            1,
            "CENTER_NAME",
            format!(
                "{} differs from the camera OEM's {} (both must be the target)",
                sun.center_name, cam.center_name
            ),
        ));
    }
    let qc = cam_att.c_n_body(&cam.ref_frame)?;
    let qt = tgt_att.c_n_body(&cam.ref_frame)?;
    let rel = |v: &[(Epoch, UnitQuaternion<f64>)]| -> Vec<f64> { v.iter().map(|x| x.0.seconds_since(&e0)).collect() };
    let (tc, tt) = (rel(&qc), rel(&qt));
    let ts: Vec<f64> = sun.records.iter().map(|r| r.epoch.seconds_since(&e0)).collect();
    let mut samples = Vec::with_capacity(cam.records.len());
    for rec in &cam.records {
        let t = rec.epoch.seconds_since(&e0);
        let (jc, uc) = bracket(&tc, t).ok_or_else(|| out_of_span(cam, rec, &cam_att.path, &cam_att.records))?;
        let (jt, ut) = bracket(&tt, t).ok_or_else(|| out_of_span(cam, rec, &tgt_att.path, &tgt_att.records))?;
        let (js, us) = bracket(&ts, t).ok_or_else(|| out_of_span(cam, rec, &sun.path, &sun.records))?;
        let q_nc = slerp(&qc[jc].1, &qc[(jc + 1).min(qc.len() - 1)].1, uc);
        let q_nt = slerp(&qt[jt].1, &qt[(jt + 1).min(qt.len() - 1)].1, ut);
        let sa = sun.records[js].value.r;
        let sb = sun.records[(js + 1).min(sun.records.len() - 1)].value.r;
        let s = sa * (1.0 - us) + sb * us;
        let norm = s.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(ccsds_err(&sun.path, sun.records[js].line, "X", "Sun position is zero"));
        }
        samples.push(Sample {
            t,
            r: rec.value.r,
            v: rec.value.v,
            q_nc,
            q_nt,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs() {
        let a = parse_epoch("2000-01-01T00:00:00").unwrap();
        assert_eq!(a, Epoch { day: 0, sec: 0.0 });
        let b = parse_epoch("2000-032T01:00:00.5Z").unwrap();
        let c = parse_epoch("2000-02-01T01:00:00.5").unwrap();
        assert_eq!(b, c);
        assert_eq!(b.seconds_since(&a), 31.0 * 86400.0 + 3600.5);
        let d = parse_epoch("2024-366T00:00:00").unwrap();
        assert_eq!(d, parse_epoch("2024-12-31T00:00:00").unwrap());
        for bad in [
            "2023-366T00:00:00",
            "2000-13-01T00:00:00",
            "2000-02-30T00:00:00",
            "2000-01-01 00:00:00",
            "2000-01-01T24:00:00",
            "x",
            "2000-01-01T00:00:0a",
        ] {
            assert!(parse_epoch(bad).is_none(), "{bad}");
        }
    }
}
