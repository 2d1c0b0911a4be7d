//! CCSDS time systems and epochs, through `hifitime`.
//!
//! Epochs are `YYYY-MM-DDThh:mm:ss[.d…][Z]` or `YYYY-DDDThh:mm:ss[.d…][Z]` (day of year), read
//! in the segment's `TIME_SYSTEM` and held as `hifitime::Epoch` in that scale (nanosecond
//! resolution; more fraction digits are rounded to the nearest ns), except UTC, held in TAI so
//! that its differences count the leap seconds between them (hifitime's IERS table); `ss = 60`
//! is accepted only at the end of a UTC day that had a leap second.
//!
//! # Which seconds
//!
//! The scales tick at different rates: TT = TAI + 32.184 s and GPS = TAI - 19 s tick with TAI
//! (SI seconds on the geoid); TDB differs from TT by a periodic term of about 1.7 ms amplitude
//! (annual; hifitime's series, which omits the 22 µs Jupiter term of the full series: absolute
//! TDB - TT to about 25 µs, intervals of hours to better than 1 ns), TCB runs faster than TDB by `L_B = 1.550519768e-8` and TCG faster
//! than TT by `L_G = 6.969290134e-10`. An interval of 7 h thus differs by up to ~5 µs between
//! TDB and TT seconds, and by 0.39 ms between TCB and TDB seconds. [`seconds_in`] differences two
//! epochs in a chosen scale (each converted to it exactly by hifitime); [`TimeSystem::count_scale`]
//! is the scale a file's own seconds count in (its `TIME_SYSTEM`, with UTC counted as TAI
//! seconds). TCB and TCG are converted here, by their defining linear relations to TDB and TT
//! (IAU 2006 B3, IAU 2000 B1.9), and held as TDB and TT epochs: hifitime 4.3's own TCB gives
//! TCB - TT = -17.79 s at the SOFA example date instead of +14.21 s. Mission time counts in the
//! camera OEM's count scale, because the OEM's velocities
//! are per second of that scale; the other files' epochs are converted to it.
//! [`seconds_between`] (TAI seconds) is used only to order and to measure small tolerances.
//!
//! Supported `TIME_SYSTEM` values: UTC, TAI, TT, TDB, TCB, TCG, GPS. Refused, with the
//! reason: UT1 (needs Earth-orientation data), GMST (an angle, not a time scale), MET and MRT
//! (relative to a mission epoch not in the file), SCLK (spacecraft clock: needs a
//! correlation). Any other value is not a CCSDS time system.

use hifitime::{Duration, Epoch, TimeScale, Unit};

/// A supported CCSDS time system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeSystem {
    Utc,
    Tai,
    Tt,
    Tdb,
    Tcb,
    Tcg,
    Gps,
}

impl TimeSystem {
    /// The CCSDS name (`TIME_SYSTEM` value).
    pub fn name(self) -> &'static str {
        match self {
            Self::Utc => "UTC",
            Self::Tai => "TAI",
            Self::Tt => "TT",
            Self::Tdb => "TDB",
            Self::Tcb => "TCB",
            Self::Tcg => "TCG",
            Self::Gps => "GPS",
        }
    }

    /// The hifitime scale an epoch of this system is held in: its own, except TCB (held in
    /// TDB) and TCG (held in TT), which this module converts itself (module doc).
    pub fn scale(self) -> TimeScale {
        match self {
            Self::Utc => TimeScale::UTC,
            Self::Tai => TimeScale::TAI,
            Self::Tt | Self::Tcg => TimeScale::TT,
            Self::Tdb | Self::Tcb => TimeScale::TDB,
            Self::Gps => TimeScale::GPST,
        }
    }

    /// The scale the seconds of a file in this time system count in: its own, except UTC,
    /// whose intervals are counted in TAI (SI) seconds, leap seconds included ([`seconds_in`]).
    pub fn count_scale(self) -> TimeScale {
        match self {
            Self::Utc => TimeScale::TAI,
            Self::Tcb => TimeScale::TCB,
            Self::Tcg => TimeScale::TCG,
            other => other.scale(),
        }
    }

    /// The name of [`TimeSystem::count_scale`] (`"TAI"` for UTC).
    pub fn count_name(self) -> &'static str {
        match self {
            Self::Utc => "TAI",
            other => other.name(),
        }
    }

    /// Read a `TIME_SYSTEM` value (case-insensitive); `Err` gives why it is refused.
    pub fn parse(s: &str) -> Result<Self, TimeSystemError> {
        Ok(match s.trim().to_ascii_uppercase().as_str() {
            "UTC" => Self::Utc,
            "TAI" => Self::Tai,
            "TT" => Self::Tt,
            "TDB" => Self::Tdb,
            "TCB" => Self::Tcb,
            "TCG" => Self::Tcg,
            "GPS" => Self::Gps,
            "UT1" => return Err(TimeSystemError::Ut1),
            "GMST" => return Err(TimeSystemError::Gmst),
            "MET" | "MRT" => {
                return Err(TimeSystemError::MissionEpoch {
                    name: s.trim().to_string(),
                })
            }
            "SCLK" => return Err(TimeSystemError::Sclk),
            other => {
                return Err(TimeSystemError::Unknown {
                    name: other.to_string(),
                })
            }
        })
    }
}

/// Why a `TIME_SYSTEM` value is refused ([`TimeSystem::parse`]; the caller names the file,
/// line and field).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TimeSystemError {
    #[error("UT1 is not supported: converting it needs Earth-orientation data")]
    Ut1,
    #[error("GMST is a sidereal angle, not a time scale the reader can difference")]
    Gmst,
    /// `MET` or `MRT`, as written.
    #[error("{name} is not supported: it counts from a mission epoch the message does not give")]
    MissionEpoch { name: String },
    #[error("SCLK is not supported: a spacecraft clock needs a clock correlation")]
    Sclk,
    /// Not a CCSDS time system (the value upper-cased).
    #[error("`{name}` is not a CCSDS time system")]
    Unknown { name: String },
}

fn digits(s: &str, n: usize) -> Option<u32> {
    if s.len() == n && s.bytes().all(|b| b.is_ascii_digit()) {
        s.parse().ok()
    } else {
        None
    }
}

fn is_leap(y: i32) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

/// Parse a CCSDS ASCII epoch in time system `ts` (module doc), held in `ts` (UTC in TAI);
/// `None` if malformed or not a real instant (bad date, `ss = 60` outside a UTC leap second).
pub fn parse_epoch(s: &str, ts: TimeSystem) -> Option<Epoch> {
    let s = s.trim();
    let s = s.strip_suffix('Z').unwrap_or(s);
    let (date, time) = s.split_once('T')?;
    let mut dp = date.split('-');
    let year = digits(dp.next()?, 4)? as i32;
    let second = dp.next()?;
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
    let (month, day) = match dp.next() {
        Some(dd) => {
            let (mo, d) = (digits(second, 2)?, digits(dd, 2)?);
            if !(1..=12).contains(&mo) || d < 1 || d > mdays[(mo - 1) as usize] {
                return None;
            }
            (mo, d)
        }
        None => {
            let mut doy = digits(second, 3)?;
            if doy < 1 || doy > if is_leap(year) { 366 } else { 365 } {
                return None;
            }
            let mut mo = 1;
            for m in mdays {
                if doy <= m {
                    break;
                }
                doy -= m;
                mo += 1;
            }
            (mo, doy)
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
    let ss = digits(int, 2)?;
    if !frac.bytes().all(|b| b.is_ascii_digit()) || ss > 60 {
        return None;
    }
    // Fraction to nanoseconds, rounded (carry into the seconds below).
    let mut ns: u64 = 0;
    for (k, b) in frac.bytes().enumerate() {
        if k == 9 {
            if b >= b'5' {
                ns += 1;
            }
            break;
        }
        ns = ns * 10 + (b - b'0') as u64;
    }
    if frac.len() < 9 {
        ns *= 10u64.pow(9 - frac.len() as u32);
    }
    // Held in the file's scale (UTC in TAI, so that sums count leap seconds; TCB in TDB and
    // TCG in TT, converted below).
    let held = match ts {
        TimeSystem::Utc => TimeScale::TAI,
        other => other.scale(),
    };
    let whole = |sec: u32| {
        Epoch::maybe_from_gregorian(
            year,
            month as u8,
            day as u8,
            hh as u8,
            mm as u8,
            sec as u8,
            0,
            ts.scale(),
        )
        .ok()
        .map(|e| e.to_time_scale(held))
    };
    let base = if ss == 60 {
        // A leap second: only 23:59:60 of a UTC day whose end inserts one.
        if ts != TimeSystem::Utc || hh != 23 || mm != 59 {
            return None;
        }
        let e59 = whole(59)?;
        let (ny, nm, nd) = if day < mdays[(month - 1) as usize] {
            (year, month, day + 1)
        } else if month < 12 {
            (year, month + 1, 1)
        } else {
            (year + 1, 1, 1)
        };
        let next = Epoch::maybe_from_gregorian(ny, nm as u8, nd as u8, 0, 0, 0, 0, TimeScale::UTC)
            .ok()?
            .to_time_scale(TimeScale::TAI);
        if seconds_between(next, e59) != 2.0 {
            return None;
        }
        e59 + Unit::Second * 1
    } else {
        whole(ss)?
    };
    let label = base + Duration::from_total_nanoseconds(ns as i128);
    Some(match ts {
        // IAU 2006 B3: TDB = TCB - L_B (TCB - T0) + TDB0; `label` holds the TCB reading as TDB.
        TimeSystem::Tcb => {
            let s = (label - Epoch::from_gregorian(2000, 1, 1, 12, 0, 0, 0, TimeScale::TDB)).to_seconds();
            label - Unit::Second * (L_B * (s - T0_J2000) - TDB0)
        }
        // IAU 2000 B1.9: TT = TCG - L_G (TCG - T0); `label` holds the TCG reading as TT.
        TimeSystem::Tcg => {
            let s = (label - Epoch::from_gregorian(2000, 1, 1, 12, 0, 0, 0, TimeScale::TT)).to_seconds();
            label - Unit::Second * (L_G * (s - T0_J2000))
        }
        _ => label,
    })
}

/// `1 - d(TDB)/d(TCB)` (IAU 2006 resolution B3).
pub const L_B: f64 = 1.550519768e-8;
/// `1 - d(TT)/d(TCG)` (IAU 2000 resolution B1.9).
pub const L_G: f64 = 6.969290134e-10;
/// `TDB - TCB` at `T0` [s] (IAU 2006 resolution B3).
pub const TDB0: f64 = -6.55e-5;
/// `T0` = 1977-01-01T00:00:32.184 TT (JD 2443144.5003725), in seconds from J2000 (JD 2451545.0).
pub const T0_J2000: f64 = (2443144.5003725 - 2451545.0) * 86400.0;

/// `a - b` in SI seconds (taken in TAI, so that UTC leap seconds count).
pub fn seconds_between(a: Epoch, b: Epoch) -> f64 {
    (a.to_time_scale(TimeScale::TAI) - b.to_time_scale(TimeScale::TAI)).to_seconds()
}

/// `a - b` in seconds of `scale`, both converted to it first (module doc); TCB and TCG
/// intervals from the TDB and TT ones by their defining rates.
pub fn seconds_in(a: Epoch, b: Epoch, scale: TimeScale) -> f64 {
    let d = |s: TimeScale| (a.to_time_scale(s) - b.to_time_scale(s)).to_seconds();
    match scale {
        TimeScale::TCB => d(TimeScale::TDB) / (1.0 - L_B),
        TimeScale::TCG => d(TimeScale::TT) / (1.0 - L_G),
        s => d(s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs_and_leap_seconds() {
        let u = TimeSystem::Utc;
        let a = parse_epoch("2000-01-01T00:00:00", u).unwrap();
        let b = parse_epoch("2000-032T01:00:00.5Z", u).unwrap();
        let c = parse_epoch("2000-02-01T01:00:00.5", u).unwrap();
        assert_eq!(b, c);
        assert_eq!(seconds_between(b, a), 31.0 * 86400.0 + 3600.5);
        assert_eq!(
            parse_epoch("2024-366T00:00:00", u),
            parse_epoch("2024-12-31T00:00:00", u)
        );
        // 2016-12-31 ended with a leap second: the UTC day is 86401 s long.
        let d0 = parse_epoch("2016-12-31T00:00:00", u).unwrap();
        let d1 = parse_epoch("2017-01-01T00:00:00", u).unwrap();
        assert_eq!(seconds_between(d1, d0), 86401.0);
        let l = parse_epoch("2016-12-31T23:59:60.25", u).unwrap();
        assert_eq!(seconds_between(d1, l), 0.75);
        // ... but not in TAI, and not on an ordinary day.
        let t0 = parse_epoch("2016-12-31T00:00:00", TimeSystem::Tai).unwrap();
        let t1 = parse_epoch("2017-01-01T00:00:00", TimeSystem::Tai).unwrap();
        assert_eq!(seconds_between(t1, t0), 86400.0);
        assert!(parse_epoch("2016-12-31T23:59:60", TimeSystem::Tai).is_none());
        assert!(parse_epoch("2017-12-31T23:59:60", u).is_none());
        // Fractions beyond ns are rounded.
        let f = parse_epoch("2000-01-01T00:00:00.0000000016", u).unwrap();
        assert_eq!((f - a).total_nanoseconds(), 2);
        for bad in [
            "2023-366T00:00:00",
            "2000-13-01T00:00:00",
            "2000-02-30T00:00:00",
            "2000-01-01 00:00:00",
            "2000-01-01T24:00:00",
            "x",
            "2000-01-01T00:00:0a",
            "2000-01-01T00:00:61",
        ] {
            assert!(parse_epoch(bad, u).is_none(), "{bad}");
        }
    }

    #[test]
    fn time_systems() {
        assert_eq!(TimeSystem::parse("utc"), Ok(TimeSystem::Utc));
        assert_eq!(TimeSystem::parse("GPS"), Ok(TimeSystem::Gps));
        for bad in ["UT1", "MET", "SCLK", "GMST", "LOCAL"] {
            assert!(TimeSystem::parse(bad).is_err(), "{bad}");
        }
        let msg = |v: &str| TimeSystem::parse(v).unwrap_err().to_string();
        assert_eq!(
            msg(" met "),
            "met is not supported: it counts from a mission epoch the message does not give"
        );
        assert_eq!(msg("local"), "`LOCAL` is not a CCSDS time system");
        // TDB and TT differ by less than 2 ms.
        let tt = parse_epoch("2025-03-01T12:00:00", TimeSystem::Tt).unwrap();
        let tdb = parse_epoch("2025-03-01T12:00:00", TimeSystem::Tdb).unwrap();
        assert!(seconds_between(tt, tdb).abs() < 2e-3);
    }

    #[test]
    fn tdb_and_tcb_against_the_sofa_example() {
        // SOFA "Time Scale and Calendar Tools", worked example: UTC 2006-01-15 21:24:37.5 is
        // TT 21:25:42.684000, TDB 21:25:42.684373, TCB 21:25:56.893952 (TDB - TT = +373 µs,
        // TCB - TT = 14.209952 s). hifitime's TDB series keeps the annual term only
        // (0.001657 s sin(g + 0.0167 sin g)) and omits the Jupiter term of 22 µs amplitude that
        // SOFA's full series has: it gives 352.8 µs here, 20 µs short; TDB - TT is asked to
        // 25 µs. (On an interval of hours that offset changes by far less than 1 ns.)
        let utc = parse_epoch("2006-01-15T21:24:37.5", TimeSystem::Utc).unwrap();
        let tt = parse_epoch("2006-01-15T21:25:42.684", TimeSystem::Tt).unwrap();
        assert_eq!(seconds_between(tt, utc), 0.0, "TT - UTC = 32.184 s + 33 leap seconds");
        let tdb = parse_epoch("2006-01-15T21:25:42.684", TimeSystem::Tdb).unwrap();
        // The same label in TDB is the earlier instant by TDB - TT.
        let tdb_minus_tt = seconds_between(tt, tdb);
        println!("TDB - TT = {tdb_minus_tt:e} s (SOFA 3.73e-4 s)");
        assert!((tdb_minus_tt - 3.73e-4).abs() < 2.5e-5, "{tdb_minus_tt}");
        let tcb = parse_epoch("2006-01-15T21:25:42.684", TimeSystem::Tcb).unwrap();
        let tcb_minus_tt = seconds_between(tt, tcb);
        println!("TCB - TT = {tcb_minus_tt} s (SOFA 14.209952 s)");
        // TCB - TDB is exact; the rest is hifitime's TDB - TT.
        assert!((tcb_minus_tt - 14.209952).abs() < 2.5e-5, "{tcb_minus_tt}");
        let tcg = parse_epoch("2006-01-15T21:25:43.322690", TimeSystem::Tcg).unwrap();
        let e = seconds_between(tcg, tt).abs();
        println!("TCG reading of SOFA's TCG label vs TT: {e:e} s");
        assert!(e < 1e-6, "{e}");
        // Over 7 h, TCB seconds outnumber TDB seconds by L_B: 0.39 ms.
        let a = parse_epoch("2025-03-01T00:00:00", TimeSystem::Tcb).unwrap();
        let b = parse_epoch("2025-03-01T07:00:00", TimeSystem::Tcb).unwrap();
        let in_tcb = seconds_in(b, a, TimeScale::TCB);
        let in_tdb = seconds_in(b, a, TimeScale::TDB);
        assert!((in_tcb - 25200.0).abs() < crate::tolerance::TIME_S, "{in_tcb}");
        assert!(
            (in_tcb - in_tdb - 25200.0 * 1.550519768e-8).abs() < 2e-6,
            "{}",
            in_tcb - in_tdb
        );
    }
}
