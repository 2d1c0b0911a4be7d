//! The target body a mission names, and the mockup it asks for.
//!
//! A mission names its target in one of three forms, the same in every place that takes one
//! (the CCSDS manifest's `body` key, a CSV mission's `# body:` / `# shape:` header lines, the
//! `--body` / `--shape` flags):
//!
//! - a built-in body: `itokawa` or `bennu` (its triaxial semi-axes, [`Body::semi_axes`]);
//! - semi-axes `a b c` [m] along T's x, y, z (spaces or commas between them; positive, finite,
//!   at most 1e7 m), optionally after a name: `didymos 390 390 305`;
//! - an OBJ shape model (a path ending in `.obj`, relative paths taken from the file that names
//!   it): vertices in T, metres, centred on the body's centre; its semi-axes are the largest
//!   |x|, |y|, |z| of its vertices.
//!
//! The body replaces the facility's `[mockup]` body, semi-axes and shape model
//! ([`TargetBody::apply`]): the clearance rows (the mockup capsule, `dL` times the semi-axes) and
//! the dataset frames then use it. Units: metres, in the target body frame T.

use super::demo::Body;
use std::path::{Path, PathBuf};

/// The body a mission names.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TargetBody {
    /// Name for reports (`bennu`, the name before semi-axes, the OBJ's file stem, or
    /// `semi-axes`).
    pub name: String,
    /// Semi-axes along T's x, y, z [m].
    pub semi_axes: [f64; 3],
    /// OBJ shape model, when named.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape_model: Option<PathBuf>,
}

/// Largest accepted semi-axis [m].
pub const MAX_SEMI_AXIS: f64 = 1e7;

impl TargetBody {
    /// A built-in body.
    pub fn builtin(b: Body) -> Self {
        Self {
            name: b.name().into(),
            semi_axes: b.semi_axes(),
            shape_model: None,
        }
    }

    /// Parse a body value (module doc); `base` is the folder relative OBJ paths are taken from.
    /// The error is a sentence without the file (the caller names it).
    pub fn parse(value: &str, base: &Path) -> Result<Self, String> {
        let v = value.trim();
        if v.is_empty() {
            return Err("empty body: expected itokawa, bennu, semi-axes `a b c` [m] or an OBJ path".into());
        }
        if v.to_ascii_lowercase().ends_with(".obj") {
            return Self::of_obj(&base.join(v));
        }
        if let Ok(b) = v.parse::<Body>() {
            return Ok(Self::builtin(b));
        }
        let words: Vec<&str> = v
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|w| !w.is_empty())
            .collect();
        let (name, nums) = match words.first().map(|w| w.parse::<f64>().is_ok()) {
            Some(false) if words.len() == 4 => (words[0].to_string(), &words[1..]),
            Some(true) if words.len() == 3 => ("semi-axes".to_string(), &words[..]),
            _ => {
                return Err(format!(
                "body `{v}`: expected itokawa, bennu, semi-axes `a b c` [m] (optionally after a name) or an OBJ path"
            ))
            }
        };
        let mut a = [0.0; 3];
        for (i, w) in nums.iter().enumerate() {
            let x: f64 = w
                .parse()
                .map_err(|_| format!("body `{v}`: semi-axis {} `{w}` is not a number", i + 1))?;
            if !(x.is_finite() && x > 0.0 && x <= MAX_SEMI_AXIS) {
                return Err(format!(
                    "body `{v}`: semi-axis {} = {w} m must be in (0, {MAX_SEMI_AXIS:e}] m",
                    i + 1
                ));
            }
            a[i] = x;
        }
        Ok(Self {
            name,
            semi_axes: a,
            shape_model: None,
        })
    }

    /// A body from an OBJ shape model: its semi-axes are the largest |x|, |y|, |z| of the vertices.
    pub fn of_obj(path: &Path) -> Result<Self, String> {
        // The shape reader's checks (triangles, finite vertices), as the frames will read it.
        crate::shape::Shape::from_obj(path, [1.0, 1.0, 1.0]).map_err(|e| e.to_string())?;
        let a = raw_extent(path)?;
        if !a.iter().all(|x| x.is_finite() && *x > 0.0 && *x <= MAX_SEMI_AXIS) {
            return Err(format!(
                "{}: OBJ shape model semi-axes {a:?} m must each be in (0, {MAX_SEMI_AXIS:e}] m",
                path.display()
            ));
        }
        Ok(Self {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "shape".into()),
            semi_axes: a,
            shape_model: Some(path.to_path_buf()),
        })
    }

    /// The facility with its `[mockup]` made this body (body name, semi-axes, shape model; the
    /// plug stays the facility's).
    pub fn apply(&self, fac: &crate::facility::Facility) -> crate::facility::Facility {
        let mut f = fac.clone();
        f.mockup.body = self.name.clone();
        f.mockup.semi_axes = self.semi_axes;
        f.mockup.shape_model = self.shape_model.clone();
        f
    }

    /// Whether the facility's `[mockup]` is this body (name, semi-axes to [`crate::tolerance::RELATIVE`], shape).
    pub fn matches(&self, m: &crate::facility::Mockup) -> bool {
        m.body == self.name
            && self
                .semi_axes
                .iter()
                .zip(&m.semi_axes)
                .all(|(a, b)| (a - b).abs() <= crate::tolerance::RELATIVE * a.abs().max(b.abs()))
            && m.shape_model == self.shape_model
    }
}

/// Largest |x|, |y|, |z| of an OBJ's vertices, read as plain text (`v x y z` lines).
fn raw_extent(path: &Path) -> Result<[f64; 3], String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut ext = [0.0f64; 3];
    for line in text.lines() {
        let mut w = line.split_whitespace();
        if w.next() == Some("v") {
            for (e, x) in ext.iter_mut().zip(w.take(3)) {
                if let Ok(x) = x.parse::<f64>() {
                    *e = e.max(x.abs());
                }
            }
        }
    }
    Ok(ext)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_forms_parse() {
        let b = TargetBody::parse("bennu", Path::new(".")).unwrap();
        assert_eq!(b.semi_axes, Body::Bennu.semi_axes());
        let b = TargetBody::parse(" 390, 390 305 ", Path::new(".")).unwrap();
        assert_eq!((b.name.as_str(), b.semi_axes), ("semi-axes", [390.0, 390.0, 305.0]));
        let b = TargetBody::parse("didymos 390 390 305", Path::new(".")).unwrap();
        assert_eq!(b.name, "didymos");
        for bad in ["", "ceres", "1 2", "1 2 -3", "1 2 nan", "a 1 2 3 4", "1 2 1e9"] {
            assert!(TargetBody::parse(bad, Path::new(".")).is_err(), "{bad}");
        }
    }

    #[test]
    fn an_obj_gives_its_own_semi_axes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rock.obj");
        std::fs::write(
            &p,
            "v 300 0 0\nv -300 0 0\nv 0 200 0\nv 0 -200 0\nv 0 0 100\nv 0 0 -100\n\
             f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
        )
        .unwrap();
        let b = TargetBody::parse("rock.obj", dir.path()).unwrap();
        assert_eq!(b.name, "rock");
        assert_eq!(b.semi_axes, [300.0, 200.0, 100.0]);
        assert_eq!(b.shape_model.as_deref(), Some(p.as_path()));
        assert!(TargetBody::parse("missing.obj", dir.path()).is_err());
    }
}
