//! Epoch times on the command line: `--start-time` as RFC 3339 or Unix
//! seconds, and RFC 3339 (UTC) for what the commands print.

/// Nanoseconds per second.
const NS: i128 = 1_000_000_000;

/// Days from 1970-01-01 to the civil date (proleptic Gregorian; H. Hinnant's
/// `days_from_civil`).
fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = i64::from((m + 9) % 12);
    let doy = (153 * mp + 2) / 5 + i64::from(d) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The civil date of a day count from 1970-01-01 (`civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn days_in_month(y: i64, m: u32) -> u32 {
    match m {
        4 | 6 | 9 | 11 => 30,
        2 if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 => 29,
        2 => 28,
        _ => 31,
    }
}

/// Parse a start time: Unix seconds (`1766638800`, `1766638800.25`) or an
/// RFC 3339 date-time with an offset (`2026-12-25T04:50:00Z`,
/// `2026-12-25 05:50:00.5+01:00`). Returns Unix nanoseconds (not before 1970).
pub fn parse_start_time(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let ns = if !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
        let bad = || format!("{s:?}: not a number of Unix seconds");
        let (whole, frac) = t.split_once('.').unwrap_or((t, ""));
        if whole.len() > 12 || !frac.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        let whole: i128 = whole.parse().map_err(|_| bad())?;
        let frac: String = frac.chars().chain(std::iter::repeat('0')).take(9).collect();
        whole * NS + frac.parse::<i128>().map_err(|_| bad())?
    } else {
        parse_rfc3339(t)
            .map_err(|e| format!("{s:?}: {e} (give RFC 3339, e.g. 2026-12-25T04:50:00Z, or Unix seconds)"))?
    };
    u64::try_from(ns).map_err(|_| format!("{s:?}: before 1970 or too far ahead"))
}

fn parse_rfc3339(t: &str) -> Result<i128, String> {
    let b = t.as_bytes();
    let num = |from: usize, len: usize| -> Result<i64, String> {
        let part = t.get(from..from + len).ok_or("too short")?;
        if part.bytes().all(|c| c.is_ascii_digit()) {
            part.parse().map_err(|_| "bad number".to_string())
        } else {
            Err(format!("expected {len} digits at {from}"))
        }
    };
    let sep = |at: usize, ok: &[u8]| -> Result<(), String> {
        match b.get(at) {
            Some(c) if ok.contains(c) => Ok(()),
            _ => Err(format!("expected one of {:?} at {at}", String::from_utf8_lossy(ok))),
        }
    };
    let y = num(0, 4)?;
    sep(4, b"-")?;
    let mo = num(5, 2)? as u32;
    sep(7, b"-")?;
    let d = num(8, 2)? as u32;
    sep(10, b"Tt ")?;
    let h = num(11, 2)?;
    sep(13, b":")?;
    let mi = num(14, 2)?;
    sep(16, b":")?;
    let sec = num(17, 2)?;
    if !(1..=12).contains(&mo) || d == 0 || d > days_in_month(y, mo) || h > 23 || mi > 59 || sec > 60 {
        return Err("no such date or time".into());
    }
    let mut at = 19;
    let mut frac_ns: i128 = 0;
    if b.get(at) == Some(&b'.') {
        let start = at + 1;
        at = start;
        while b.get(at).is_some_and(u8::is_ascii_digit) {
            at += 1;
        }
        if at == start {
            return Err("no digits after the decimal point".into());
        }
        let digits = format!("{:0<9}", &t[start..at.min(start + 9)]);
        frac_ns = digits.parse().map_err(|_| "bad fraction".to_string())?;
    }
    let offset_s: i64 = match b.get(at) {
        Some(b'Z' | b'z') if at + 1 == b.len() => 0,
        Some(&c @ (b'+' | b'-')) if at + 6 == b.len() => {
            sep(at + 3, b":")?;
            let (oh, om) = (num(at + 1, 2)?, num(at + 4, 2)?);
            if oh > 23 || om > 59 {
                return Err("bad offset".into());
            }
            let o = oh * 3600 + om * 60;
            if c == b'-' { -o } else { o }
        }
        _ => return Err("expected Z or an offset like +01:00 at the end".into()),
    };
    let secs = days_from_civil(y, mo, d) * 86_400 + h * 3600 + mi * 60 + sec - offset_s;
    Ok(i128::from(secs) * NS + frac_ns)
}

/// Unix nanoseconds as RFC 3339 in UTC with milliseconds
/// (`2026-12-25T04:50:00.000Z`).
pub fn format_rfc3339(unix_ns: u64) -> String {
    let secs = (unix_ns / 1_000_000_000) as i64;
    let ms = (unix_ns % 1_000_000_000) / 1_000_000;
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    let s = secs.rem_euclid(86_400);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z", s / 3600, s / 60 % 60, s % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_and_unix_seconds_parse_to_the_same_instant() {
        // date -u -d 2026-12-25T04:50:00Z +%s = 1798174200
        let t = 1_798_174_200_000_000_000;
        assert_eq!(parse_start_time("2026-12-25T04:50:00Z"), Ok(t));
        assert_eq!(parse_start_time("2026-12-25t04:50:00z"), Ok(t));
        assert_eq!(parse_start_time("2026-12-25 05:50:00+01:00"), Ok(t));
        assert_eq!(parse_start_time("2026-12-24T23:50:00-05:00"), Ok(t));
        assert_eq!(parse_start_time("1798174200"), Ok(t));
        assert_eq!(parse_start_time("1798174200.25"), Ok(t + 250_000_000));
        assert_eq!(parse_start_time("2026-12-25T04:50:00.25Z"), Ok(t + 250_000_000));
        assert_eq!(parse_start_time("2026-12-25T04:50:00.123456789123Z"), Ok(t + 123_456_789));
        assert_eq!(parse_start_time("1970-01-01T00:00:00Z"), Ok(0));
        assert_eq!(parse_start_time("2000-02-29T00:00:00Z"), Ok(951_782_400_000_000_000));
        for bad in [
            "",
            "yesterday",
            "2026-12-25",
            "2026-12-25T04:50:00",
            "2026-13-01T00:00:00Z",
            "2026-02-29T00:00:00Z",
            "2026-12-25T24:00:00Z",
            "2026-12-25T04:50:00.Z",
            "2026-12-25T04:50:00+0100",
            "1969-12-31T23:59:59Z",
            "-5",
            "1.2.3",
        ] {
            assert!(parse_start_time(bad).is_err(), "{bad:?}");
        }
        assert!(parse_start_time("x").unwrap_err().contains("RFC 3339"));
    }

    #[test]
    fn formats_round_trip() {
        for ns in [0u64, 951_782_400_000_000_000, 1_798_174_200_123_000_000, 4_102_444_799_999_000_000] {
            let text = format_rfc3339(ns);
            assert_eq!(parse_start_time(&text), Ok(ns), "{text}");
        }
        assert_eq!(format_rfc3339(1_798_174_200_123_456_789), "2026-12-25T04:50:00.123Z");
    }
}
