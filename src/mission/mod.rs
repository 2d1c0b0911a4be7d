//! Mission model: the input trajectory in the target-centred inertial frame N.
//!
//! A [`Sample`] holds time `t` [s], camera position `r` [m] and velocity `v` [m/s] relative to the
//! target centre in N, camera attitude `C_NC` and target attitude `C_NT` (unit quaternions,
//! Hamilton, scalar-first), and the unit Sun direction `s` (from the target towards the Sun) in N.
//! Camera frame C is OpenCV (x right, y down, z boresight); target frame T has z on the north pole.
//!
//! A mission also carries what its reader found and did not pass on silently: [`DataCut`]s
//! (sample indices where the input has a gap; the legs are cut there and nothing is
//! interpolated across, [`legs`]) and notes (human-readable lines: dropped duplicate records,
//! the time scale mission time counts in, warnings). Time `t` counts SI seconds of one time
//! scale, named by [`Mission::time_scale`] when the reader knows it (CCSDS: the camera OEM's
//! `TIME_SYSTEM`, UTC counted as TAI seconds; CSV: the file's own seconds).

use nalgebra::{UnitQuaternion, Vector3};

/// One input sample (frames and units in the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub r: Vector3<f64>,
    pub v: Vector3<f64>,
    /// `C_NC`: camera attitude.
    pub q_nc: UnitQuaternion<f64>,
    /// `C_NT`: target attitude.
    pub q_nt: UnitQuaternion<f64>,
    /// Unit vector from the target towards the Sun, in N.
    pub sun: Vector3<f64>,
}

/// A whole mission: samples strictly increasing in time.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Human-readable name (file stem or generator name).
    pub name: String,
    pub samples: Vec<Sample>,
    /// Gaps in the input, in increasing sample order: the legs are cut there (module doc).
    pub cuts: Vec<DataCut>,
    /// What the reader did and says about the input (dropped duplicates, time scale, warnings).
    pub notes: Vec<String>,
    /// The time scale `t` counts in (`"TDB"`, `"TAI"`, ...), when the reader knows it.
    pub time_scale: Option<String>,
    /// The target body the mission names (`body` / `# body:` / `# shape:`), when it names one.
    pub body: Option<body::TargetBody>,
}

impl Mission {
    /// A mission without cuts, notes or a named time scale.
    pub fn new(name: impl Into<String>, samples: Vec<Sample>) -> Self {
        Self {
            name: name.into(),
            samples,
            cuts: Vec::new(),
            notes: Vec::new(),
            time_scale: None,
            body: None,
        }
    }
}

/// Why the input has a hole before a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum GapKind {
    /// Between two segments of a CCSDS file.
    Segment,
    /// Inside one segment: a step longer than the gap factor times the segment's median step.
    InSegment,
}

/// A cut in the mission: sample `index` is the first after a gap in the input data (the legs
/// end before it with [`LegEnd::SegmentGap`] or [`LegEnd::DataGap`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DataCut {
    /// First sample after the gap.
    pub index: usize,
    pub kind: GapKind,
    /// Which file, which lines, how long (for the legs table and the notes).
    pub note: String,
}

pub mod body;
pub mod ccsds;
pub mod csv;
pub mod demo;
pub mod legs;
pub mod sanity;

pub use legs::{find_leg, legs_table, segment, write_legs_json, Hemisphere, Leg, LegEnd, SegmentConfig};

use std::path::{Path, PathBuf};

/// Largest accepted deviation of a quaternion norm (or of the Sun vector norm) from 1. Inputs
/// within it are normalised; inputs outside it are rejected ([`MissionError::QuatNorm`],
/// [`MissionError::SunNorm`]).
pub const QUAT_NORM_TOL: f64 = 1e-6;

/// Fewest samples a mission may have (finite differences need three).
pub const MIN_SAMPLES: usize = 3;

/// Below this deviation of the norm from 1 a vector is taken as already unit and its bits are
/// kept, so that writing and re-reading a mission is exact (normalising is not idempotent in
/// floating point).
pub(crate) const UNIT_EXACT: f64 = 1e-15;

/// Why a mission file was rejected. Every variant names the file; those about one value also
/// give the 1-based line number and the field (CSV column or CCSDS keyword / data column).
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Writing output failed.
    #[error(transparent)]
    Write(#[from] crate::io::IoError),
    /// Wrong or missing header line.
    #[error("{}:{line}: field `{field}`: bad header: {message}", path.display())]
    Header {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    /// A data line with a missing or an extra column.
    #[error("{}:{line}: field `{field}`: {message}", path.display())]
    Columns {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    /// A value that is not a finite number (NaN, inf, garbage).
    #[error("{}:{line}: field `{field}`: `{value}` is not a finite number", path.display())]
    NotFinite {
        path: PathBuf,
        line: usize,
        field: String,
        value: String,
    },
    /// Time not strictly increasing (unsorted or duplicate).
    #[error("{}:{line}: field `{field}`: time {t} s is not after the previous sample's {prev} s ({kind})", path.display())]
    Time {
        path: PathBuf,
        line: usize,
        field: String,
        t: f64,
        prev: f64,
        kind: &'static str,
    },
    /// Quaternion norm farther than [`QUAT_NORM_TOL`] from 1.
    #[error("{}:{line}: field `{field}`: quaternion norm {norm} differs from 1 by more than {tol}", path.display(), tol = QUAT_NORM_TOL)]
    QuatNorm {
        path: PathBuf,
        line: usize,
        field: String,
        norm: f64,
    },
    /// Sun vector norm farther than [`QUAT_NORM_TOL`] from 1.
    #[error("{}:{line}: field `{field}`: Sun vector norm {norm} differs from 1 by more than {tol}", path.display(), tol = QUAT_NORM_TOL)]
    SunNorm {
        path: PathBuf,
        line: usize,
        field: String,
        norm: f64,
    },
    /// Fewer than [`MIN_SAMPLES`] samples.
    #[error("{}:{line}: field `{field}`: {count} samples, at least {min} needed", path.display(), min = MIN_SAMPLES)]
    TooFewSamples {
        path: PathBuf,
        /// Last line read.
        line: usize,
        field: String,
        count: usize,
    },
    /// A CCSDS syntax or content error.
    #[error("{}:{line}: field `{field}`: {message}", path.display())]
    Ccsds {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    /// An orbit epoch outside the span of an attitude or Sun file.
    #[error("{}:{line}: field `EPOCH`: epoch {epoch} is outside the span {span} of {}", path.display(), other.display())]
    OutOfSpan {
        path: PathBuf,
        line: usize,
        epoch: String,
        other: PathBuf,
        /// `"first .. last"` epochs of the other file.
        span: String,
    },
    /// An orbit epoch in a gap between two segments of an attitude or Sun file (segments are
    /// never interpolated across).
    #[error("{}:{line}: field `EPOCH`: epoch {epoch} falls in a gap of {}, {between}; segments are not interpolated across", path.display(), other.display())]
    Gap {
        path: PathBuf,
        line: usize,
        epoch: String,
        other: PathBuf,
        /// `"between the segment ... and the segment ..."`.
        between: String,
    },
    /// A target body that cannot be read (`body` key, `# body:` / `# shape:` line or flag).
    #[error("{}:{line}: field `{field}`: {message}", path.display())]
    Body {
        path: PathBuf,
        line: usize,
        field: String,
        message: body::BodyError,
    },
    /// A bad CCSDS manifest.
    #[error("{}: manifest: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
    /// A file type `load` does not know.
    #[error("{}: unknown mission file type (expected .csv or .toml)", path.display())]
    UnknownFormat { path: PathBuf },
    /// Bytes that are not UTF-8 text.
    #[error("{}:{line}: invalid UTF-8 at byte {byte} (column {column}); the file must be UTF-8 text", path.display())]
    Encoding {
        path: PathBuf,
        line: usize,
        column: usize,
        /// 0-based byte offset in the file.
        byte: usize,
    },
    /// A mission whose units or geometry cannot be right ([`sanity`]: the camera inside the
    /// target body); the message names the sample and the likely cause.
    #[error("{}{}: field `{field}`: {message}", path.display(), match line { Some(l) => format!(":{l}"), None => String::new() })]
    Units {
        path: PathBuf,
        /// 1-based line of the sample, when known (CSV).
        line: Option<usize>,
        field: String,
        message: String,
    },
    /// A finite value outside its physical range (sample-level checks, [`check_samples`]).
    #[error("{}{}: field `{field}`: {message}", path.display(), match line { Some(l) => format!(":{l}"), None => format!(" (sample {sample})") })]
    Range {
        path: PathBuf,
        /// 1-based line, when the reader knows it.
        line: Option<usize>,
        /// 0-based sample index.
        sample: usize,
        field: String,
        message: String,
    },
}

/// Smallest accepted camera range `|r|` [m]: the camera is never at the target centre (the
/// phase angle and the pointing direction are undefined there).
pub const MIN_RANGE: f64 = 1e-3;
/// Largest accepted camera range `|r|` [m] (about 7 AU).
pub const MAX_RANGE: f64 = 1e12;
/// Largest accepted relative speed `|v|` [m/s].
pub const MAX_SPEED: f64 = 1e5;
/// Largest accepted `|t|` [s] (about 32 000 years).
pub const MAX_TIME: f64 = 1e12;
/// Smallest accepted time step [s] (finite differences divide by it).
pub const MIN_STEP: f64 = 1e-6;

/// Sample-level physical checks, shared by every reader: every value finite, the range in
/// `[MIN_RANGE, MAX_RANGE]`, the speed at most [`MAX_SPEED`], `|t| <= MAX_TIME`, steps of at
/// least [`MIN_STEP`], unit quaternions and a unit Sun vector. `lines[k]`, when given, is the
/// line of sample `k`.
pub fn check_samples(samples: &[Sample], lines: Option<&[usize]>, path: &Path) -> Result<(), MissionError> {
    for (k, s) in samples.iter().enumerate() {
        let err = |field: &str, message: String| MissionError::Range {
            path: path.to_path_buf(),
            line: lines.and_then(|l| l.get(k).copied()),
            sample: k,
            field: field.to_string(),
            message,
        };
        let vals = [
            ("t", s.t),
            ("rx", s.r.x),
            ("ry", s.r.y),
            ("rz", s.r.z),
            ("vx", s.v.x),
            ("vy", s.v.y),
            ("vz", s.v.z),
            ("qc", s.q_nc.w + s.q_nc.i + s.q_nc.j + s.q_nc.k),
            ("qt", s.q_nt.w + s.q_nt.i + s.q_nt.j + s.q_nt.k),
            ("s", s.sun.x + s.sun.y + s.sun.z),
        ];
        for (name, v) in vals {
            if !v.is_finite() {
                return Err(err(name, format!("{v} is not a finite number")));
            }
        }
        if s.t.abs() > MAX_TIME {
            return Err(err("t", format!("time {} s is beyond ±{MAX_TIME:e} s", s.t)));
        }
        let r = s.r.amax();
        let range = if r > 0.0 { r * (s.r / r).norm() } else { 0.0 };
        if !(MIN_RANGE..=MAX_RANGE).contains(&range) {
            return Err(err(
                "r",
                format!(
                    "camera range |r| = {range:e} m must lie in [{MIN_RANGE:e}, {MAX_RANGE:e}] m (r = 0 is the target centre)"
                ),
            ));
        }
        let v = s.v.amax();
        let speed = if v > 0.0 { v * (s.v / v).norm() } else { 0.0 };
        if speed > MAX_SPEED {
            return Err(err(
                "v",
                format!("speed |v| = {speed:e} m/s is above {MAX_SPEED:e} m/s"),
            ));
        }
        for (name, q) in [("qc", &s.q_nc), ("qt", &s.q_nt)] {
            if (q.norm() - 1.0).abs() > QUAT_NORM_TOL {
                return Err(err(name, format!("quaternion norm {} is not 1", q.norm())));
            }
        }
        if (s.sun.norm() - 1.0).abs() > QUAT_NORM_TOL {
            return Err(err("s", format!("Sun vector norm {} is not 1", s.sun.norm())));
        }
        if k > 0 {
            let dt = s.t - samples[k - 1].t;
            if dt > 0.0 && dt < MIN_STEP {
                return Err(err(
                    "t",
                    format!("time step {dt:e} s after the previous sample is below {MIN_STEP:e} s"),
                ));
            }
        }
    }
    Ok(())
}

/// Lines of `text` split at `\n`, `\r\n` or a lone `\r` (classic Mac line endings), so that
/// line numbers are right whatever the line ending.
pub fn text_lines(text: &str) -> impl Iterator<Item = &str> {
    let mut rest = Some(text);
    std::iter::from_fn(move || {
        let t = rest?;
        match t.find(['\n', '\r']) {
            Some(i) => {
                let skip = if t[i..].starts_with("\r\n") { 2 } else { 1 };
                rest = Some(&t[i + skip..]);
                Some(&t[..i])
            }
            None => {
                rest = None;
                if t.is_empty() {
                    None
                } else {
                    Some(t)
                }
            }
        }
    })
}

/// Load a mission: `.csv` ([`csv::read`]) or `.toml` CCSDS manifest ([`ccsds::load`]).
/// The mission name is the file stem.
pub fn load(path: &Path) -> Result<Mission, MissionError> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("csv") => csv::read(path),
        Some("toml") => {
            let m = ccsds::load(path)?;
            check_samples(&m.samples, None, path)?;
            Ok(m)
        }
        _ => Err(MissionError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// File stem of `path` as a mission name.
pub(crate) fn stem_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mission".into())
}

/// Read a whole text file; bytes that are not UTF-8 are reported with their line and column.
pub(crate) fn read_text(path: &Path) -> Result<String, MissionError> {
    let bytes = std::fs::read(path).map_err(|source| MissionError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    utf8_text(bytes, path)
}

/// Bytes as UTF-8 text, or [`MissionError::Encoding`] naming the line and column of the first
/// bad byte.
pub fn utf8_text(bytes: Vec<u8>, path: &Path) -> Result<String, MissionError> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let head = &e.as_bytes()[..at];
        let line = head.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = head.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        MissionError::Encoding {
            path: path.to_path_buf(),
            line,
            column: at - line_start + 1,
            byte: at,
        }
    })
}

/// Check a unit quaternion `(w, x, y, z)` and normalise it within [`QUAT_NORM_TOL`].
pub(crate) fn unit_quat(
    q: [f64; 4],
    path: &Path,
    line: usize,
    field: &str,
) -> Result<UnitQuaternion<f64>, MissionError> {
    let raw = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = raw.norm();
    if !norm.is_finite() || (norm - 1.0).abs() > QUAT_NORM_TOL {
        return Err(MissionError::QuatNorm {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            norm,
        });
    }
    if (norm - 1.0).abs() <= UNIT_EXACT {
        Ok(UnitQuaternion::new_unchecked(raw))
    } else {
        Ok(UnitQuaternion::new_normalize(raw))
    }
}

/// Check a unit Sun vector and normalise it within [`QUAT_NORM_TOL`].
pub(crate) fn unit_sun(s: Vector3<f64>, path: &Path, line: usize, field: &str) -> Result<Vector3<f64>, MissionError> {
    let norm = s.norm();
    if !norm.is_finite() || (norm - 1.0).abs() > QUAT_NORM_TOL {
        return Err(MissionError::SunNorm {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            norm,
        });
    }
    if (norm - 1.0).abs() <= UNIT_EXACT {
        Ok(s)
    } else {
        Ok(s / norm)
    }
}

/// Check that times strictly increase; `lines[k]` is the line of sample `k`.
pub(crate) fn check_times(samples: &[Sample], lines: &[usize], path: &Path, field: &str) -> Result<(), MissionError> {
    for k in 1..samples.len() {
        let (prev, t) = (samples[k - 1].t, samples[k].t);
        if t <= prev {
            return Err(MissionError::Time {
                path: path.to_path_buf(),
                line: lines.get(k).copied().unwrap_or(0),
                field: field.to_string(),
                t,
                prev,
                kind: if t == prev { "duplicate" } else { "unsorted" },
            });
        }
    }
    Ok(())
}

/// Check the sample count.
pub(crate) fn check_count(n: usize, path: &Path, last_line: usize, field: &str) -> Result<(), MissionError> {
    if n < MIN_SAMPLES {
        return Err(MissionError::TooFewSamples {
            path: path.to_path_buf(),
            line: last_line,
            field: field.to_string(),
            count: n,
        });
    }
    Ok(())
}
