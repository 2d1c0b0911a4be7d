//! Reference-frame names of the ODM and ADM, and what the mapping can use.
//!
//! The mapping works in one inertial frame N and this reader does not convert between frames,
//! so a frame is one of:
//!
//! - inertial: `EME2000` (alias `J2000`), `GCRF`, `ICRF` (`ICRF1..3`), `MCI` — accepted;
//! - of date: `TOD`, `MOD`, `TEME` — refused: their axes follow precession and nutation;
//! - Earth- or body-fixed: `ITRF*`, `ITRF-93`/`-97`, `GTOD`, `GRC`, `TDR`, `IAU_*`, `*_FIXED`
//!   — refused: they rotate with the body;
//! - orbit-relative (`RTN`, `RSW`, `RIC`, `TNW`, `QSW`, `LVLH`, `VNC`, `NSW`) — allowed only
//!   for covariances (not used), refused as an attitude reference: converting needs the orbit;
//! - spacecraft body frames of the ADM (`SC_BODY_1`, `INSTRUMENT_1`, `STARTRACKER_A`, …: a base
//!   name optionally followed by `_label`) — the body end of an AEM rotation.
//!
//! Anything else is not a frame the standards define and is rejected.

/// What a frame name is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrameKind {
    /// An inertial frame, canonical name (`J2000` becomes `EME2000`).
    Inertial(String),
    /// A frame that rotates relative to inertial space (the reason).
    Rotating(&'static str),
    /// An orbit-relative (local orbital) frame.
    OrbitRelative,
    /// An ADM spacecraft body frame.
    Body,
    /// Not a frame name of the standards.
    Unknown,
}

const BODY_BASES: [&str; 18] = [
    "SC_BODY",
    "ACC",
    "ACTUATOR",
    "AST",
    "CSS",
    "DSS",
    "ESA",
    "GYRO_FRAME",
    "GYRO",
    "IMU_FRAME",
    "IMU",
    "INSTRUMENT",
    "MTA",
    "RW",
    "SA",
    "SENSOR",
    "STARTRACKER",
    "TAM",
];

const LOCAL: [&str; 9] = ["RTN", "RSW", "RIC", "TNW", "QSW", "LVLH", "VNC", "NSW", "TNW_INERTIAL"];

/// Classify a frame name (case-insensitive).
pub fn classify(name: &str) -> FrameKind {
    let u = name.trim().to_ascii_uppercase();
    match u.as_str() {
        "EME2000" | "J2000" => return FrameKind::Inertial("EME2000".into()),
        "GCRF" | "ICRF" | "ICRF1" | "ICRF2" | "ICRF3" | "MCI" => return FrameKind::Inertial(u),
        "TOD" | "MOD" | "TEME" => {
            return FrameKind::Rotating("an of-date frame: its axes follow precession and nutation")
        }
        "GTOD" | "GRC" | "TDR" => return FrameKind::Rotating("an Earth-fixed frame: it rotates with the Earth"),
        _ => {}
    }
    if u.starts_with("ITRF") {
        return FrameKind::Rotating("an Earth-fixed frame: it rotates with the Earth");
    }
    if u.starts_with("IAU_") || u.ends_with("_FIXED") {
        return FrameKind::Rotating("a body-fixed frame: it rotates with the body");
    }
    if LOCAL.contains(&u.as_str()) {
        return FrameKind::OrbitRelative;
    }
    for base in BODY_BASES {
        if let Some(rest) = u.strip_prefix(base) {
            if rest.is_empty()
                || (rest.len() > 1
                    && rest.starts_with('_')
                    && rest[1..].bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'))
            {
                return FrameKind::Body;
            }
        }
    }
    FrameKind::Unknown
}

/// Why a frame cannot be the mission's inertial frame (`None` if it can).
pub fn not_inertial_reason(name: &str) -> Option<String> {
    match classify(name) {
        FrameKind::Inertial(_) => None,
        FrameKind::Rotating(why) => Some(format!(
            "{name} is {why}; the mapping needs an inertial frame and this reader does not convert"
        )),
        FrameKind::OrbitRelative => Some(format!(
            "{name} is an orbit-relative frame; the mapping needs an inertial frame and this reader does not convert"
        )),
        FrameKind::Body => Some(format!("{name} is a spacecraft body frame, not an inertial frame")),
        FrameKind::Unknown => Some(format!("`{name}` is not a reference frame of the CCSDS ODM/ADM")),
    }
}

/// The canonical inertial name (`J2000` -> `EME2000`), or the upper-cased name.
pub fn key(name: &str) -> String {
    match classify(name) {
        FrameKind::Inertial(n) => n,
        _ => name.trim().to_ascii_uppercase(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_classified() {
        assert_eq!(classify("J2000"), FrameKind::Inertial("EME2000".into()));
        assert_eq!(classify("icrf"), FrameKind::Inertial("ICRF".into()));
        for r in [
            "ITRF2014",
            "ITRF-93",
            "GTOD",
            "TOD",
            "TEME",
            "ITOKAWA_FIXED",
            "IAU_MARS",
        ] {
            assert!(matches!(classify(r), FrameKind::Rotating(_)), "{r}");
            assert!(not_inertial_reason(r).unwrap().contains("does not convert"), "{r}");
        }
        for b in [
            "SC_BODY_1",
            "SC_BODY",
            "INSTRUMENT_CAMERA",
            "STARTRACKER_A",
            "GYRO_FRAME_2",
        ] {
            assert_eq!(classify(b), FrameKind::Body, "{b}");
        }
        for u in ["SC_CAMERA", "SC", "INSTRUMENT_", "FOO"] {
            assert_eq!(classify(u), FrameKind::Unknown, "{u}");
        }
        assert_eq!(classify("RTN"), FrameKind::OrbitRelative);
    }
}
