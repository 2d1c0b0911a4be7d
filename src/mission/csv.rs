//! Mission CSV format: one sample per line, comma-separated, with exactly this header
//! (lines whose first non-blank character is `#` are comments; blank lines are ignored):
//!
//! ```text
//! t,rx,ry,rz,vx,vy,vz,qc_w,qc_x,qc_y,qc_z,qt_w,qt_x,qt_y,qt_z,sx,sy,sz
//! ```
//!
//! - `t` [s], strictly increasing;
//! - `r = (rx, ry, rz)` [m] camera position relative to the target centre of mass, in N;
//! - `v = (vx, vy, vz)` [m/s] its velocity in N;
//! - `qc = (qc_w, qc_x, qc_y, qc_z)`: camera attitude `C_NC` (maps camera-frame coordinates to
//!   N), Hamilton, scalar first;
//! - `qt`: target attitude `C_NT`, same convention;
//! - `s = (sx, sy, sz)`: unit vector from the target towards the Sun, in N.
//!
//! Two comment lines name the target ([`crate::mission::body`]), anywhere in the file, at most
//! once each: `# body: bennu` (or `itokawa`, semi-axes `A B C` [m], optionally after a name, or
//! an OBJ path) and `# shape: FILE.obj` (relative to the CSV; alone, the body's semi-axes come
//! from the model). A bad value is an error naming the line and the field `body` / `shape`.
//!
//! Validation (every error names the file, the 1-based line and the field): exact header,
//! exactly 18 columns per line, finite numbers, strictly increasing `t`, quaternion and Sun
//! norms within [`QUAT_NORM_TOL`](super::QUAT_NORM_TOL) of 1 (normalised when within it),
//! at least [`MIN_SAMPLES`](super::MIN_SAMPLES) samples, and the physical ranges of
//! [`check_samples`](super::check_samples) (no `r = 0`, no overflowing values, no vanishing
//! time steps). Lines may end in `\n`, `\r\n` or a lone `\r`; the file must be UTF-8.
//!
//! Writing uses Rust's shortest round-trip float formatting (`{}`), so `read(write(m)) == m`
//! bit for bit, and goes through [`crate::io::write_atomic`]: a failed write leaves no file.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use super::body::{BodyError, TargetBody};
use super::{check_count, check_times, read_text, stem_name, unit_quat, unit_sun};
use super::{Mission, MissionError, Sample};

/// The column names, in order.
pub const HEADER: [&str; 18] = [
    "t", "rx", "ry", "rz", "vx", "vy", "vz", "qc_w", "qc_x", "qc_y", "qc_z", "qt_w", "qt_x", "qt_y", "qt_z", "sx",
    "sy", "sz",
];

/// Read and validate a mission CSV file; the mission name is the file stem.
pub fn read(path: &Path) -> Result<Mission, MissionError> {
    let text = read_text(path)?;
    parse(&text, path, &stem_name(path))
}

/// Parse mission CSV text (`path` is used in error messages only).
pub fn parse(text: &str, path: &Path, name: &str) -> Result<Mission, MissionError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut header_seen = false;
    let (mut body_line, mut shape_line): (Tagged, Tagged) = (None, None);
    let mut samples = Vec::new();
    let mut lines = Vec::new();
    let mut last_line = 0;
    for (i, raw) in super::text_lines(text).enumerate() {
        let line = i + 1;
        last_line = line;
        let trimmed = raw.trim();
        if let Some(c) = trimmed.strip_prefix('#') {
            // `# body: ...` / `# shape: ...` name the target ([`crate::mission::body`]).
            let c = c.trim_start();
            for (key, slot) in [("body:", &mut body_line), ("shape:", &mut shape_line)] {
                if let Some(v) = c.strip_prefix(key) {
                    if slot.is_some() {
                        return Err(body_err(path, line, &key[..key.len() - 1], BodyError::Repeated { key }));
                    }
                    *slot = Some((line, v.trim().to_string()));
                }
            }
            continue;
        }
        if trimmed.is_empty() {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        if !header_seen {
            check_header(&fields, path, line)?;
            header_seen = true;
            continue;
        }
        samples.push(parse_row(&fields, path, line)?);
        lines.push(line);
    }
    if !header_seen {
        return Err(MissionError::Header {
            path: path.to_path_buf(),
            line: last_line.max(1),
            field: HEADER[0].into(),
            message: format!("no header line (expected `{}`)", HEADER.join(",")),
        });
    }
    check_times(&samples, &lines, path, "t")?;
    check_count(samples.len(), path, last_line, "t")?;
    super::check_samples(&samples, Some(&lines), path)?;
    let mut m = Mission::new(name, samples);
    m.body = target_body(body_line, shape_line, path)?;
    Ok(m)
}

/// The 1-based line of every sample of a mission CSV text, as [`parse`] reads them (comments and
/// blank lines skipped, the first other line the header), for messages about a sample.
pub fn sample_lines(text: &str) -> Vec<usize> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut header_seen = false;
    let mut lines = Vec::new();
    for (i, raw) in super::text_lines(text).enumerate() {
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if header_seen {
            lines.push(i + 1);
        }
        header_seen = true;
    }
    lines
}

/// A `# key: value` line: its number and value.
type Tagged = Option<(usize, String)>;

fn body_err(path: &Path, line: usize, field: &str, message: BodyError) -> MissionError {
    MissionError::Body {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message,
    }
}

/// The body of the `# body:` and `# shape:` lines: the body's name or semi-axes, the shape's OBJ
/// model (alone, its semi-axes come from the model; with a body, the body's semi-axes stay).
fn target_body(body: Tagged, shape: Tagged, path: &Path) -> Result<Option<TargetBody>, MissionError> {
    let base = path.parent().unwrap_or(Path::new(""));
    let mut b = match &body {
        Some((line, v)) => Some(TargetBody::parse(v, base).map_err(|e| body_err(path, *line, "body", e))?),
        None => None,
    };
    if let Some((line, v)) = &shape {
        if !v.to_ascii_lowercase().ends_with(".obj") {
            return Err(body_err(path, *line, "shape", BodyError::NotObj { value: v.clone() }));
        }
        let s = TargetBody::of_obj(&base.join(v)).map_err(|e| body_err(path, *line, "shape", e))?;
        b = Some(match b {
            Some(mut named) => {
                named.shape_model = s.shape_model;
                named
            }
            None => s,
        });
    }
    Ok(b)
}

fn check_header(fields: &[&str], path: &Path, line: usize) -> Result<(), MissionError> {
    let err = |field: &str, message: String| MissionError::Header {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message,
    };
    for (k, want) in HEADER.iter().enumerate() {
        match fields.get(k) {
            None => return Err(err(want, format!("missing column `{want}`"))),
            Some(got) if got != want => {
                return Err(err(want, format!("column {} is `{got}`, expected `{want}`", k + 1)))
            }
            Some(_) => {}
        }
    }
    if fields.len() > HEADER.len() {
        let extra = fields[HEADER.len()];
        return Err(err(
            extra,
            format!(
                "extra column {} `{extra}` ({} columns, expected {})",
                HEADER.len() + 1,
                fields.len(),
                HEADER.len()
            ),
        ));
    }
    Ok(())
}

fn parse_row(fields: &[&str], path: &Path, line: usize) -> Result<Sample, MissionError> {
    if fields.len() < HEADER.len() {
        let missing = HEADER[fields.len()];
        return Err(MissionError::Columns {
            path: path.to_path_buf(),
            line,
            field: missing.to_string(),
            message: format!(
                "missing column `{missing}` ({} columns, expected {})",
                fields.len(),
                HEADER.len()
            ),
        });
    }
    if fields.len() > HEADER.len() {
        let field = format!("column {}", HEADER.len() + 1);
        return Err(MissionError::Columns {
            path: path.to_path_buf(),
            line,
            message: format!("extra column ({} columns, expected {})", fields.len(), HEADER.len()),
            field,
        });
    }
    let mut x = [0.0; 18];
    for (k, f) in fields.iter().enumerate() {
        x[k] = parse_finite(f, path, line, HEADER[k])?;
    }
    let q_nc = unit_quat([x[7], x[8], x[9], x[10]], path, line, "qc")?;
    let q_nt = unit_quat([x[11], x[12], x[13], x[14]], path, line, "qt")?;
    let sun = unit_sun(Vector3::new(x[15], x[16], x[17]), path, line, "s")?;
    Ok(Sample {
        t: x[0],
        r: Vector3::new(x[1], x[2], x[3]),
        v: Vector3::new(x[4], x[5], x[6]),
        q_nc,
        q_nt,
        sun,
    })
}

/// Parse a finite `f64`, naming the file, line and field on failure.
pub(crate) fn parse_finite(s: &str, path: &Path, line: usize, field: &str) -> Result<f64, MissionError> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(MissionError::NotFinite {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            value: s.to_string(),
        }),
    }
}

/// Render a mission as CSV text (a comment line with the name, the header, one line per sample).
pub fn to_string(m: &Mission) -> String {
    let mut out = String::with_capacity(64 + m.samples.len() * 300);
    let name: String = m.name.chars().filter(|c| *c != '\n' && *c != '\r').collect();
    let _ = writeln!(out, "# raffaello mission: {name}");
    if let Some(b) = &m.body {
        match &b.shape_model {
            // A built-in or semi-axes body round-trips; an OBJ is named by its path.
            Some(p) => {
                let _ = writeln!(out, "# shape: {}", p.display());
            }
            None if b.name == "semi-axes" => {
                let _ = writeln!(out, "# body: {} {} {}", b.semi_axes[0], b.semi_axes[1], b.semi_axes[2]);
            }
            None if b.name.parse::<super::body::Body>().is_ok() => {
                let _ = writeln!(out, "# body: {}", b.name);
            }
            None => {
                let _ = writeln!(
                    out,
                    "# body: {} {} {} {}",
                    b.name, b.semi_axes[0], b.semi_axes[1], b.semi_axes[2]
                );
            }
        }
    }
    let _ = writeln!(
        out,
        "# units: t [s], r [m], v [m/s]; qc = C_NC, qt = C_NT (Hamilton, w first); s unit, in N"
    );
    out.push_str(&HEADER.join(","));
    out.push('\n');
    for s in &m.samples {
        let vals = [
            s.t, s.r.x, s.r.y, s.r.z, s.v.x, s.v.y, s.v.z, s.q_nc.w, s.q_nc.i, s.q_nc.j, s.q_nc.k, s.q_nt.w, s.q_nt.i,
            s.q_nt.j, s.q_nt.k, s.sun.x, s.sun.y, s.sun.z,
        ];
        for (k, v) in vals.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            let _ = write!(out, "{v}");
        }
        out.push('\n');
    }
    out
}

/// Write a mission CSV atomically.
pub fn write(path: &Path, m: &Mission) -> Result<(), MissionError> {
    crate::io::write_atomic(path, to_string(m).as_bytes())?;
    Ok(())
}
