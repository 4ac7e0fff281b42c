//! World Magnetic Model: the main field from spherical-harmonic coefficients
//! (degree 12) with secular variation, as in the WMM technical report
//! (geodetic → geocentric spherical coordinates, Schmidt semi-normalised
//! associated Legendre functions, rotation of the spherical components back
//! to the geodetic frame).
//!
//! The coefficient files (WMM2015, WMM2020, WMM2025; public domain, see
//! `crates/ins-core/data/wmm/README.md`) are embedded at compile time.

/// Why the field could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WmmError {
    /// A coefficient file could not be parsed.
    #[error("WMM coefficients, line {line}: {why}")]
    Parse {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// The date is outside every shipped model.
    #[error("date {year:.3} is outside the shipped models (2015.0 to 2030.0)")]
    OutOfRange {
        /// Decimal year.
        year: f64,
    },
    /// A coordinate is out of range or not finite.
    #[error("{what} out of range: {value}")]
    Coordinate {
        /// Which.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A date that is not `YYYY-MM-DD`.
    #[error("date {0:?}: expected YYYY-MM-DD")]
    Date(String),
}

const MAX_N: usize = 12;
const N_COEF: usize = (MAX_N + 1) * (MAX_N + 2) / 2;

/// One model: Gauss coefficients at the epoch and their yearly change, nT.
#[derive(Debug, Clone, PartialEq)]
pub struct Wmm {
    /// Epoch, decimal year.
    pub epoch: f64,
    /// Model name from the header (e.g. `WMM-2015`).
    pub name: String,
    g: [f64; N_COEF],
    h: [f64; N_COEF],
    gdot: [f64; N_COEF],
    hdot: [f64; N_COEF],
}

fn idx(n: usize, m: usize) -> usize {
    n * (n + 1) / 2 + m
}

/// The field at a point, as the WMM reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// North component X, nT.
    pub north_nt: f64,
    /// East component Y, nT.
    pub east_nt: f64,
    /// Vertical component Z (down positive), nT.
    pub down_nt: f64,
    /// Horizontal intensity H, nT.
    pub horizontal_nt: f64,
    /// Total intensity F, nT.
    pub total_nt: f64,
    /// Declination D (east positive), degrees.
    pub declination_deg: f64,
    /// Inclination I (down positive), degrees.
    pub inclination_deg: f64,
}

const WMM2015: &str = include_str!("../data/wmm/WMM_2015.COF");
const WMM2020: &str = include_str!("../data/wmm/WMM_2020.COF");
const WMM2025: &str = include_str!("../data/wmm/WMM_2025.COF");

impl Wmm {
    /// Parse a `.COF` file: a header line `epoch name date`, then lines
    /// `n m g h gdot hdot`, ended by a line of 9s.
    pub fn from_cof(text: &str) -> Result<Wmm, WmmError> {
        let mut lines = text.lines().enumerate();
        let (_, header) = lines.next().ok_or(WmmError::Parse { line: 1, why: "empty" })?;
        let mut head = header.split_whitespace();
        let epoch: f64 = head
            .next()
            .and_then(|e| e.parse().ok())
            .ok_or(WmmError::Parse { line: 1, why: "no epoch in the header" })?;
        let name = head.next().unwrap_or("WMM").to_string();
        let mut w =
            Wmm { epoch, name, g: [0.0; N_COEF], h: [0.0; N_COEF], gdot: [0.0; N_COEF], hdot: [0.0; N_COEF] };
        let mut seen = 0usize;
        for (i, line) in lines {
            let line_no = i + 1;
            if line.trim_start().starts_with("9999") {
                break;
            }
            if line.trim().is_empty() {
                continue;
            }
            let f: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| WmmError::Parse { line: line_no, why: "not a number" })?;
            let [n, m, g, h, gd, hd] = f[..] else {
                return Err(WmmError::Parse { line: line_no, why: "expected 6 columns" });
            };
            if !(1.0..=MAX_N as f64).contains(&n)
                || !(0.0..=n).contains(&m)
                || n.fract() != 0.0
                || m.fract() != 0.0
            {
                return Err(WmmError::Parse { line: line_no, why: "degree or order out of range" });
            }
            let k = idx(n as usize, m as usize);
            (w.g[k], w.h[k], w.gdot[k], w.hdot[k]) = (g, h, gd, hd);
            seen += 1;
        }
        if seen != N_COEF - 1 {
            return Err(WmmError::Parse { line: 1, why: "expected 90 coefficient lines (degree 12)" });
        }
        Ok(w)
    }

    /// The shipped model for a decimal year (WMM2015 for 2015.0–2020.0,
    /// WMM2020 for 2020.0–2025.0, WMM2025 for 2025.0–2030.0).
    pub fn for_year(year: f64) -> Result<Wmm, WmmError> {
        let text = match year {
            y if (2015.0..2020.0).contains(&y) => WMM2015,
            y if (2020.0..2025.0).contains(&y) => WMM2020,
            y if (2025.0..=2030.0).contains(&y) => WMM2025,
            _ => return Err(WmmError::OutOfRange { year }),
        };
        Wmm::from_cof(text)
    }

    /// The field at geodetic latitude and longitude (degrees), height above
    /// the WGS-84 ellipsoid (m), at a decimal year.
    pub fn field(&self, lat_deg: f64, lon_deg: f64, height_m: f64, year: f64) -> Result<Field, WmmError> {
        let check = |what, v: f64, lim: f64| {
            if v.is_finite() && v.abs() <= lim {
                Ok(())
            } else {
                Err(WmmError::Coordinate { what, value: v })
            }
        };
        check("latitude", lat_deg, 90.0)?;
        check("longitude", lon_deg, 360.0)?;
        check("height", height_m, 1.0e6)?;
        check("year", year, 1.0e4)?;
        let dt = year - self.epoch;
        // WGS-84 and the WMM reference radius, km
        let a_wgs = 6378.137;
        let f = 1.0 / 298.257_223_563;
        let e2 = f * (2.0 - f);
        let re = 6371.2;
        let phi = lat_deg.to_radians();
        let lam = lon_deg.to_radians();
        let h = height_m / 1000.0;
        let rc = a_wgs / (1.0 - e2 * phi.sin().powi(2)).sqrt();
        let p = (rc + h) * phi.cos();
        let z = (rc * (1.0 - e2) + h) * phi.sin();
        let r = p.hypot(z);
        let phi_c = (z / r).asin();
        // Schmidt semi-normalised P(n,m)(cos θ) and dP/dθ, θ the colatitude
        let (ct, st) = (phi_c.sin(), phi_c.cos());
        let mut pnm = [0.0; N_COEF];
        let mut dp = [0.0; N_COEF];
        pnm[0] = 1.0;
        for n in 1..=MAX_N {
            let nf = n as f64;
            for m in 0..=n {
                let mf = m as f64;
                let k = idx(n, m);
                if m == n {
                    let c = if n == 1 { 1.0 } else { (1.0 - 1.0 / (2.0 * nf)).sqrt() };
                    let prev = idx(n - 1, n - 1);
                    pnm[k] = c * st * pnm[prev];
                    dp[k] = c * (ct * pnm[prev] + st * dp[prev]);
                } else {
                    let a = (2.0 * nf - 1.0) / (nf * nf - mf * mf).sqrt();
                    let b = if n >= m + 2 {
                        (((nf - 1.0).powi(2) - mf * mf) / (nf * nf - mf * mf)).sqrt()
                    } else {
                        0.0
                    };
                    let p1 = pnm[idx(n - 1, m)];
                    let d1 = dp[idx(n - 1, m)];
                    let (p2, d2) =
                        if n >= m + 2 { (pnm[idx(n - 2, m)], dp[idx(n - 2, m)]) } else { (0.0, 0.0) };
                    pnm[k] = a * ct * p1 - b * p2;
                    dp[k] = a * (ct * d1 - st * p1) - b * d2;
                }
            }
        }
        let (mut xs, mut ys, mut zs) = (0.0, 0.0, 0.0);
        let ratio = re / r;
        let mut rn = ratio * ratio; // (a/r)^(n+2) for n = 0
        for n in 1..=MAX_N {
            rn *= ratio;
            let nf = n as f64;
            for m in 0..=n {
                let k = idx(n, m);
                let g = self.g[k] + dt * self.gdot[k];
                let hh = self.h[k] + dt * self.hdot[k];
                let (sm, cm) = (m as f64 * lam).sin_cos();
                let gc = g * cm + hh * sm;
                xs += rn * gc * dp[k];
                ys += rn * m as f64 * (g * sm - hh * cm) * pnm[k];
                zs -= rn * (nf + 1.0) * gc * pnm[k];
            }
        }
        // X' = −B_θ = Σ (a/r)^(n+2) (g cos mλ + h sin mλ) dP/dθ, Y' = B_λ carries 1/sin θ
        let ys = if st.abs() > 1e-12 { ys / st } else { 0.0 };
        let d = phi_c - phi;
        let x = xs * d.cos() - zs * d.sin();
        let zz = xs * d.sin() + zs * d.cos();
        let hz = x.hypot(ys);
        Ok(Field {
            north_nt: x,
            east_nt: ys,
            down_nt: zz,
            horizontal_nt: hz,
            total_nt: hz.hypot(zz),
            declination_deg: ys.atan2(x).to_degrees(),
            inclination_deg: zz.atan2(hz).to_degrees(),
        })
    }
}

/// Decimal year of a `YYYY-MM-DD` date (day 1 at 00:00 of the day, as the
/// NOAA calculators do).
pub fn decimal_year(date: &str) -> Result<f64, WmmError> {
    let bad = || WmmError::Date(date.to_string());
    let mut it = date.trim().split('-');
    let mut next = || it.next().and_then(|s| s.parse::<u32>().ok()).ok_or_else(bad);
    let (y, m, d) = (next()?, next()?, next()?);
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = [31, if leap { 29 } else { 28 }, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];
    if !(1..=12).contains(&m) || d == 0 || d > days[(m - 1) as usize] {
        return Err(bad());
    }
    let doy: u32 = days[..(m - 1) as usize].iter().sum::<u32>() + d - 1;
    let len = if leap { 366.0 } else { 365.0 };
    Ok(f64::from(y) + f64::from(doy) / len)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brno_2015_matches_tables_4_1_and_4_2_within_their_uncertainty() {
        // Table 4.1: WMM2015, Kohoutovice, 49.1962214 N 16.5407075 E, 360 m, 2015-04-16
        let year = decimal_year("2015-04-16").unwrap();
        let w = Wmm::for_year(year).unwrap();
        assert_eq!(w.name, "WMM-2015");
        let f = w.field(49.196_221_4, 16.540_707_5, 360.0, year).unwrap();
        let close = |got: f64, want: f64, tol: f64, what: &str| {
            assert!((got - want).abs() <= tol, "{what}: {got} vs {want} ± {tol}");
        };
        close(f.declination_deg, 4.1030, 0.36, "D");
        close(f.inclination_deg, 65.4184, 0.22, "I");
        close(f.horizontal_nt, 20340.9, 133.0, "H");
        close(f.north_nt, 20288.7, 138.0, "X");
        close(f.east_nt, 1455.4, 89.0, "Y");
        close(f.down_nt, 44466.1, 165.0, "Z");
        close(f.total_nt, 48897.7, 152.0, "F");
        // Table 4.2 gives 4.02° E ± 0.36°
        close(f.declination_deg, 4.02, 0.36, "D (Table 4.2)");
        // the computation is the model itself: much closer than the uncertainty
        // Table 4.2's 4.02° is the model at that date to the printed digit
        close(f.declination_deg, 4.02, 0.005, "D exact (Table 4.2)");
        close(f.north_nt, 20288.7, 2.0, "X exact");
        // Table 4.1's D, Y, Z, F are the same model about 0.7 years later (its
        // own change per year, e.g. Y +43.7 nT/yr, explains the 29 nT): within
        // the stated uncertainty either way
        let y2 = decimal_year("2015-12-20").unwrap();
        let g = w.field(49.196_221_4, 16.540_707_5, 360.0, y2).unwrap();
        close(g.declination_deg, 4.1030, 0.01, "D at end of 2015");
        close(g.total_nt, 48897.7, 3.0, "F at end of 2015");
        close(g.east_nt, 1455.4, 3.0, "Y at end of 2015");
    }

    #[test]
    fn thesis_sites_of_b1() {
        let year = decimal_year("2015-04-16").unwrap();
        let w = Wmm::for_year(year).unwrap();
        // Stamicova (Kohoutovice) and Tomanova (Cerna pole): B.3 uses 489.151 mG and 4.21°
        for (lat, lon, h) in [(49.195_22, 16.607_96, 361.0), (49.207_876_6, 16.617_8, 239.0)] {
            let f = w.field(lat, lon, h, year).unwrap();
            assert!((f.total_nt - 48915.1).abs() < 152.0, "{f:?}");
            assert!((f.declination_deg - 4.16).abs() < 0.36, "{f:?}");
        }
    }

    #[test]
    fn shipped_models_parse_and_refuse_outside_their_span() {
        for y in [2015.0, 2022.5, 2029.9] {
            let w = Wmm::for_year(y).unwrap();
            let f = w.field(0.0, 0.0, 0.0, y).unwrap();
            assert!(f.total_nt > 20_000.0 && f.total_nt < 70_000.0);
        }
        assert!(matches!(Wmm::for_year(2031.0), Err(WmmError::OutOfRange { .. })));
        assert!(Wmm::from_cof("2015.0 x\n 1 0 a b c d\n").is_err());
        assert!(decimal_year("2015-02-30").is_err());
        assert_eq!(decimal_year("2016-01-01").unwrap(), 2016.0);
        assert!(w_field_rejects_nan());
    }

    fn w_field_rejects_nan() -> bool {
        Wmm::for_year(2020.0).unwrap().field(f64::NAN, 0.0, 0.0, 2020.0).is_err()
    }
}
