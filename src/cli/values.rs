//! The value parsers of the raw flags (what clap calls for each value before any work): the
//! backend, the body, scales, grid shapes, angles with their units, counts, existing files and
//! folders; and the protection of negative `--x` values that clap would take for flags.

use anyhow::Result;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use raffaello::app;
use raffaello::explore::Backend;
use raffaello::limits;
use raffaello::mission::demo::Body;
use std::path::PathBuf;

/// Explorer backends accepted by `--backend`.
pub(super) const BACKENDS: [&str; 3] = ["auto", "gpu", "cpu"];

/// `--backend`: one of [`BACKENDS`], as the explorer's [`Backend`].
pub(super) fn backend_arg() -> impl TypedValueParser<Value = Backend> {
    PossibleValuesParser::new(BACKENDS).try_map(|s| s.parse::<Backend>())
}

/// `--body`: a demo body.
pub(super) fn body_arg() -> impl TypedValueParser<Value = Body> {
    PossibleValuesParser::new(["itokawa", "bennu"]).try_map(|s| s.parse::<Body>().map_err(|e| e.to_string()))
}

/// A length scale: `1/2000` or `0.0005`, finite, > 0 and at most 1 (the facility is smaller
/// than the mission). A value above 1 is refused with the reciprocal as a hint.
/// `--body` / `--shape`: the target body they name ([`raffaello::mission::body`]), relative
/// paths from the working directory.
pub(super) fn body_flags(
    body: Option<&str>,
    shape: Option<&std::path::Path>,
) -> Result<Option<raffaello::mission::body::TargetBody>> {
    use raffaello::mission::body::TargetBody;
    let here = std::path::Path::new("");
    let mut b = match body {
        Some(v) => Some(TargetBody::parse(v, here).map_err(|e| anyhow::anyhow!("--body: {e}"))?),
        None => None,
    };
    if let Some(p) = shape {
        let s = TargetBody::of_obj(p).map_err(|e| anyhow::anyhow!("--shape: {e}"))?;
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

/// `--hemisphere`: `north` or `south` (any case).
pub(super) fn hemisphere_arg(s: &str) -> Result<raffaello::roles::Hemisphere, String> {
    raffaello::roles::Hemisphere::of_name(s).ok_or_else(|| format!("expected north or south, got `{s}`"))
}

pub(super) fn scale_arg(s: &str) -> Result<f64, String> {
    let v = app::parse_scale(s).map_err(|e| e.to_string())?;
    if v > 1.0 {
        return Err(format!(
            "a length scale is facility metres per mission metre and must be at most 1; did you mean 1/{}?",
            s.trim()
        ));
    }
    Ok(v)
}

/// A grid shape `N1xN2xN3` [cells] within the size limits ([`limits::check_grid`]); the
/// [`Grid`] itself is built once, with `--x2-max`, in [`parse`].
pub(super) fn grid_arg(s: &str) -> Result<[usize; 3], String> {
    limits::check_grid(s).map_err(|e| e.to_string())
}

/// An angle or angular rate: a plain number is radians (per facility second for a rate); a
/// unit may be given: `165.8deg`, `165.8°`, `2.9rad`, `0.5deg/s`, `0.01rad/s`.
pub(super) fn angle_arg(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let (num, factor) = [
        ("deg/s", std::f64::consts::PI / 180.0),
        ("rad/s", 1.0),
        ("deg", std::f64::consts::PI / 180.0),
        ("°", std::f64::consts::PI / 180.0),
        ("rad", 1.0),
    ]
    .iter()
    .find_map(|(u, f)| t.strip_suffix(u).map(|n| (n.trim(), *f)))
    .unwrap_or((t, 1.0));
    let v: f64 = num
        .parse()
        .map_err(|_| format!("expected a number with an optional unit (deg, rad, deg/s, rad/s), got `{s}`"))?;
    if !v.is_finite() {
        return Err(format!("must be finite, got `{s}`"));
    }
    Ok(v * factor)
}

/// An angle as written: its value [rad] and whether a unit was given (a plain number is rad).
#[derive(Debug, Clone, Copy)]
pub struct AngleArg {
    pub value: f64,
    pub unit_given: bool,
}

/// [`angle_arg`], remembering whether the text had a unit.
pub(super) fn angle_with_unit_arg(s: &str) -> Result<AngleArg, String> {
    let t = s.trim();
    let unit_given = ["deg/s", "rad/s", "deg", "°", "rad"].iter().any(|u| t.ends_with(u));
    Ok(AngleArg {
        value: angle_arg(s)?,
        unit_given,
    })
}

/// The command line with the values of `--x` that clap would take for flags protected: a
/// negative value with a unit (`-30deg`, `-0.1deg/s`; a plain `-0.5` is a number to clap
/// already) gets a leading space, which the value parser trims. Only the three tokens after
/// `--x` change.
pub fn protect_negative_x(args: impl IntoIterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut out: Vec<std::ffi::OsString> = Vec::new();
    let mut left = 0;
    for a in args {
        if left > 0 {
            left -= 1;
            if let Some(t) = a.to_str() {
                let mut c = t.chars();
                if c.next() == Some('-') && c.next().is_some_and(|d| d.is_ascii_digit() || d == '.') {
                    out.push(format!(" {t}").into());
                    continue;
                }
            }
        }
        if a == "--x" {
            left = 3;
        }
        out.push(a);
    }
    out
}

/// `--x X1 X2 X3`: a plain x1 (rad) or x2 (rad per facility second) beyond one turn is almost
/// certainly degrees typed without the unit: refused with the hint (`85.77 rad = 4914°: did you
/// mean `85.77deg`?`); with an explicit `rad` it is taken as written.
pub(super) fn checked_x(x: &[AngleArg]) -> Result<Vec<f64>> {
    for (i, (a, unit)) in x.iter().zip(["deg", "deg/s"]).enumerate() {
        let turn = 2.0 * std::f64::consts::PI;
        if !a.unit_given && a.value.is_finite() && a.value.abs() > turn {
            anyhow::bail!(
                "--x: x{} = {} rad{} = {:.0}°{}, more than one turn: did you mean `{}{unit}`? \
                 (write `{}rad{}` to keep radians)",
                i + 1,
                a.value,
                if i == 1 { "/s" } else { "" },
                a.value.to_degrees(),
                if i == 1 { "/s" } else { "" },
                a.value,
                a.value,
                if i == 1 { "/s" } else { "" },
            );
        }
    }
    Ok(x.iter().map(|a| a.value).collect())
}

/// [`angle_arg`] that must be >= 0 (a half-range: 0 is the single slice x2 = 0).
pub(super) fn nonnegative_angle_arg(s: &str) -> Result<f64, String> {
    let v = angle_arg(s)?;
    if v < 0.0 {
        return Err(format!("must be >= 0, got `{s}`"));
    }
    Ok(v)
}

/// `--scene`: `mockup` or `full`.
pub(super) fn scene_arg() -> impl TypedValueParser<Value = raffaello::scene::SceneKind> {
    PossibleValuesParser::new(["mockup", "full"]).map(|s| match s.as_str() {
        "full" => raffaello::scene::SceneKind::Full,
        _ => raffaello::scene::SceneKind::Mockup,
    })
}

/// A fraction in `[0, 1]`.
pub(super) fn fraction_arg(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number in [0, 1], got `{s}`"))?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!("must lie in [0, 1], got {v}"));
    }
    Ok(v)
}

/// A whole number of at least `MIN`.
pub(super) fn count_arg<const MIN: usize>(s: &str) -> Result<usize, String> {
    let v: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a whole number, got `{s}`"))?;
    if v < MIN {
        return Err(format!("must be at least {MIN}, got {v}"));
    }
    Ok(v)
}

/// An input file that exists (checked before any work starts).
pub(super) fn existing_file(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match std::fs::metadata(&p) {
        Ok(m) if m.is_file() => Ok(p),
        Ok(_) => Err(format!("{s}: not a file")),
        Err(e) => Err(format!("{s}: {e}")),
    }
}

/// A mission file that exists: `.csv`, or a `.toml` CCSDS manifest. A bare OEM/AEM gets a hint.
pub(super) fn mission_file(s: &str) -> Result<PathBuf, String> {
    let p = existing_file(s)?;
    let ext = p
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "csv" | "toml" => Ok(p),
        "oem" | "aem" | "kvn" | "txt" => Err(format!(
            "{s}: a CCSDS OEM/AEM is one of the four files of a mission: name them (camera_oem, camera_aem, \
             target_aem, sun_oem) in a .toml manifest, as in examples/ccsds/mission.toml"
        )),
        _ => Err(format!(
            "{s}: unknown mission file type (expected .csv or a .toml CCSDS manifest)"
        )),
    }
}

/// An input folder that exists.
pub(super) fn existing_dir(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match std::fs::metadata(&p) {
        Ok(m) if m.is_dir() => Ok(p),
        Ok(_) => Err(format!("{s}: not a folder")),
        Err(e) => Err(format!("{s}: {e}")),
    }
}

/// `--arm`: a built-in arm's key ([`raffaello::arms::PRESETS`]).
pub(super) fn arm_preset(s: &str) -> Result<String, String> {
    raffaello::arms::preset(s)
        .map(|p| p.key.to_string())
        .map_err(|e| e.to_string())
}
