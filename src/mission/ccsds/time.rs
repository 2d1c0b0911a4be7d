//! CCSDS time systems and epochs, through `hifitime`.
//!
//! Epochs are `YYYY-MM-DDThh:mm:ss[.d…][Z]` or `YYYY-DDDThh:mm:ss[.d…][Z]` (day of year), read
//! in the segment's `TIME_SYSTEM` and held as `hifitime::Epoch` (nanosecond resolution; more
//! fraction digits are rounded to the nearest ns). Differences between epochs are SI seconds:
//! in UTC they count the leap seconds between them (hifitime's IERS table), and `ss = 60` is
//! accepted only at the end of a UTC day that had a leap second.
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

    /// The hifitime scale.
    pub fn scale(self) -> TimeScale {
        match self {
            Self::Utc => TimeScale::UTC,
            Self::Tai => TimeScale::TAI,
            Self::Tt => TimeScale::TT,
            Self::Tdb => TimeScale::TDB,
            Self::Tcb => TimeScale::TCB,
            Self::Tcg => TimeScale::TCG,
            Self::Gps => TimeScale::GPST,
        }
    }

    /// Read a `TIME_SYSTEM` value (case-insensitive); `Err` gives why it is refused.
    pub fn parse(s: &str) -> Result<Self, String> {
        Ok(match s.trim().to_ascii_uppercase().as_str() {
            "UTC" => Self::Utc,
            "TAI" => Self::Tai,
            "TT" => Self::Tt,
            "TDB" => Self::Tdb,
            "TCB" => Self::Tcb,
            "TCG" => Self::Tcg,
            "GPS" => Self::Gps,
            "UT1" => return Err("UT1 is not supported: converting it needs Earth-orientation data".into()),
            "GMST" => return Err("GMST is a sidereal angle, not a time scale the reader can difference".into()),
            "MET" | "MRT" => {
                return Err(format!(
                    "{} is not supported: it counts from a mission epoch the message does not give",
                    s.trim()
                ))
            }
            "SCLK" => return Err("SCLK is not supported: a spacecraft clock needs a clock correlation".into()),
            other => return Err(format!("`{other}` is not a CCSDS time system")),
        })
    }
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

/// Parse a CCSDS ASCII epoch in time system `ts` (module doc), returned in TAI; `None` if
/// malformed or not a real instant (bad date, `ss = 60` outside a UTC leap second).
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
    // Every epoch is held in TAI, so that comparisons and sums are in SI seconds.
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
        .map(|e| e.to_time_scale(TimeScale::TAI))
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
    Some(base + Duration::from_total_nanoseconds(ns as i128))
}

/// `a - b` in SI seconds (taken in TAI, so that UTC leap seconds count).
pub fn seconds_between(a: Epoch, b: Epoch) -> f64 {
    (a.to_time_scale(TimeScale::TAI) - b.to_time_scale(TimeScale::TAI)).to_seconds()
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
        // TDB and TT differ by less than 2 ms.
        let tt = parse_epoch("2025-03-01T12:00:00", TimeSystem::Tt).unwrap();
        let tdb = parse_epoch("2025-03-01T12:00:00", TimeSystem::Tdb).unwrap();
        assert!(seconds_between(tt, tdb).abs() < 2e-3);
    }
}
