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
//!
//! The built-in bodies ([`Body`]) carry the model the demo mission ([`super::demo`]) flies
//! around: gravitational parameter, rotation, pole, heliocentric orbit and Sun direction.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};

/// Mean anomaly of the body's heliocentric orbit at t = 0 [deg] (a fixed, arbitrary choice).
pub const MEAN_ANOMALY_EPOCH_DEG: f64 = 45.0;
/// Obliquity of the ecliptic (J2000) [deg].
pub const OBLIQUITY_DEG: f64 = 23.43928;
/// Sun gravitational parameter [m^3/s^2].
pub const GM_SUN: f64 = 1.327_124_400_18e20;
/// Astronomical unit [m].
pub const AU: f64 = 1.495_978_707e11;

/// A built-in target body: the demo mission's (docs/method.md §9), and a name a mission may give
/// (module doc). Its physical model (attitude, heliocentric orbit) is the demo's, described in
/// [`super::demo`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Body {
    Itokawa,
    Bennu,
}

/// Heliocentric Kepler elements (ecliptic J2000; angles in rad, `a` in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kepler {
    pub a: f64,
    pub e: f64,
    pub i: f64,
    pub raan: f64,
    pub argp: f64,
    /// Mean anomaly at t = 0.
    pub m0: f64,
}

impl Body {
    /// Lower-case name (`"itokawa"`, `"bennu"`).
    pub fn name(self) -> &'static str {
        match self {
            Body::Itokawa => "itokawa",
            Body::Bennu => "bennu",
        }
    }

    /// Gravitational parameter [m^3/s^2].
    pub fn gm(self) -> f64 {
        match self {
            Body::Itokawa => 2.34,
            Body::Bennu => 4.892,
        }
    }

    /// Triaxial-ellipsoid semi-axes [m].
    pub fn semi_axes(self) -> [f64; 3] {
        match self {
            Body::Itokawa => [267.0, 147.0, 104.0],
            Body::Bennu => [282.5, 267.5, 254.0],
        }
    }

    /// Rotation period [s].
    pub fn period(self) -> f64 {
        3600.0
            * match self {
                Body::Itokawa => 12.132,
                Body::Bennu => 4.296,
            }
    }

    /// Pole right ascension and declination (ICRF) [rad].
    pub fn pole_ra_dec(self) -> (f64, f64) {
        let (ra, dec): (f64, f64) = match self {
            Body::Itokawa => (90.53, -66.30),
            Body::Bennu => (85.65, -60.17),
        };
        (ra.to_radians(), dec.to_radians())
    }

    /// Unit spin axis (target z) in N.
    pub fn pole(self) -> Vector3<f64> {
        let (ra, dec) = self.pole_ra_dec();
        Vector3::new(dec.cos() * ra.cos(), dec.cos() * ra.sin(), dec.sin())
    }

    /// Heliocentric orbit.
    pub fn orbit(self) -> Kepler {
        let (a, e, i, raan, argp): (f64, f64, f64, f64, f64) = match self {
            Body::Itokawa => (1.3241, 0.2801, 1.6214, 69.081, 162.82),
            Body::Bennu => (1.126, 0.2037, 6.035, 2.061, 66.22),
        };
        Kepler {
            a: a * AU,
            e,
            i: i.to_radians(),
            raan: raan.to_radians(),
            argp: argp.to_radians(),
            m0: MEAN_ANOMALY_EPOCH_DEG.to_radians(),
        }
    }

    /// `C_NP`: the pole frame P (= T at rotation angle 0) in N.
    pub fn q_np(self) -> UnitQuaternion<f64> {
        let (ra, dec) = self.pole_ra_dec();
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI / 2.0 + ra)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI / 2.0 - dec)
    }

    /// Target attitude `C_NT(t)`.
    pub fn q_nt(self, t: f64) -> UnitQuaternion<f64> {
        let w = 2.0 * PI * t / self.period();
        self.q_np() * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), w)
    }

    /// Unit vector from the body towards the Sun in N at time `t` [s].
    pub fn sun_dir(self, t: f64) -> Vector3<f64> {
        let k = self.orbit();
        let n = (GM_SUN / k.a.powi(3)).sqrt();
        let m = k.m0 + n * t;
        // Kepler's equation by Newton iteration.
        let mut ea = if k.e < 0.8 { m } else { PI };
        for _ in 0..50 {
            let f = ea - k.e * ea.sin() - m;
            let step = f / (1.0 - k.e * ea.cos());
            ea -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        let pf = Vector3::new(k.a * (ea.cos() - k.e), k.a * (1.0 - k.e * k.e).sqrt() * ea.sin(), 0.0);
        let ecl = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), k.raan)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), k.i)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), k.argp);
        let eq = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), OBLIQUITY_DEG.to_radians());
        -(eq * ecl * pf).normalize()
    }
}

impl std::fmt::Display for Body {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`Body::from_str`](std::str::FromStr).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown demo body `{0}` (expected `itokawa` or `bennu`)")]
pub struct UnknownBody(pub String);

impl std::str::FromStr for Body {
    type Err = UnknownBody;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "itokawa" => Ok(Body::Itokawa),
            "bennu" => Ok(Body::Bennu),
            _ => Err(UnknownBody(s.to_string())),
        }
    }
}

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

/// Why the body a mission or a flag names cannot be read: a sentence without the file that
/// names the body (the caller names it, with the line and field; an OBJ's own path is in it).
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// An empty value.
    #[error("empty body: expected itokawa, bennu, semi-axes `a b c` [m] or an OBJ path")]
    Empty,
    /// A value of none of the three forms.
    #[error("body `{value}`: expected itokawa, bennu, semi-axes `a b c` [m] (optionally after a name) or an OBJ path")]
    Form { value: String },
    /// Semi-axis `index` (1-based) is not a number.
    #[error("body `{value}`: semi-axis {index} `{word}` is not a number")]
    NotANumber { value: String, index: usize, word: String },
    /// Semi-axis `index` (1-based) outside `(0, MAX_SEMI_AXIS]`.
    #[error("body `{value}`: semi-axis {index} = {word} m must be in (0, {MAX_SEMI_AXIS:e}] m")]
    SemiAxis { value: String, index: usize, word: String },
    /// The shape reader refused the OBJ (as the frames would read it).
    #[error("{0}")]
    Shape(crate::shape::ShapeError),
    /// The OBJ cannot be read as text.
    #[error("{}: cannot read: {error}", path.display())]
    Read { path: PathBuf, error: std::io::Error },
    /// A CSV mission's second `# body:` or `# shape:` line (`key` with its colon).
    #[error("a second `# {key}` line")]
    Repeated { key: &'static str },
    /// A `# shape:` value that is not an OBJ path.
    #[error("`{value}`: expected an OBJ file path")]
    NotObj { value: String },
    /// The OBJ's semi-axes (largest |x|, |y|, |z|) outside `(0, MAX_SEMI_AXIS]`.
    #[error("{}: OBJ shape model semi-axes {semi_axes:?} m must each be in (0, {MAX_SEMI_AXIS:e}] m", path.display())]
    ObjSemiAxes { path: PathBuf, semi_axes: [f64; 3] },
}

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
    pub fn parse(value: &str, base: &Path) -> Result<Self, BodyError> {
        let v = value.trim();
        if v.is_empty() {
            return Err(BodyError::Empty);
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
            _ => return Err(BodyError::Form { value: v.to_string() }),
        };
        let mut a = [0.0; 3];
        for (i, w) in nums.iter().enumerate() {
            let x: f64 = w.parse().map_err(|_| BodyError::NotANumber {
                value: v.to_string(),
                index: i + 1,
                word: w.to_string(),
            })?;
            if !(x.is_finite() && x > 0.0 && x <= MAX_SEMI_AXIS) {
                return Err(BodyError::SemiAxis {
                    value: v.to_string(),
                    index: i + 1,
                    word: w.to_string(),
                });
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
    pub fn of_obj(path: &Path) -> Result<Self, BodyError> {
        // The shape reader's checks (triangles, finite vertices), as the frames will read it.
        crate::shape::Shape::from_obj(path, [1.0, 1.0, 1.0]).map_err(BodyError::Shape)?;
        let a = raw_extent(path)?;
        if !a.iter().all(|x| x.is_finite() && *x > 0.0 && *x <= MAX_SEMI_AXIS) {
            return Err(BodyError::ObjSemiAxes {
                path: path.to_path_buf(),
                semi_axes: a,
            });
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
fn raw_extent(path: &Path) -> Result<[f64; 3], BodyError> {
    let text = std::fs::read_to_string(path).map_err(|error| BodyError::Read {
        path: path.to_path_buf(),
        error,
    })?;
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
    fn body_names_round_trip() {
        for b in [Body::Itokawa, Body::Bennu] {
            assert_eq!(b.to_string().parse::<Body>(), Ok(b));
        }
        assert!("ceres".parse::<Body>().is_err());
    }

    #[test]
    fn the_error_sentences_are_the_messages() {
        let msg = |v: &str| TargetBody::parse(v, Path::new(".")).unwrap_err().to_string();
        assert_eq!(
            msg(" "),
            "empty body: expected itokawa, bennu, semi-axes `a b c` [m] or an OBJ path"
        );
        assert_eq!(
            msg("1 2"),
            "body `1 2`: expected itokawa, bennu, semi-axes `a b c` [m] (optionally after a name) or an OBJ path"
        );
        assert_eq!(msg("rock 1 x 3"), "body `rock 1 x 3`: semi-axis 2 `x` is not a number");
        assert_eq!(
            msg("1 2 1e9"),
            "body `1 2 1e9`: semi-axis 3 = 1e9 m must be in (0, 1e7] m"
        );
    }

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
