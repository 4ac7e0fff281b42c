//! `ins-cli calibrate RECORDING -o calibration.toml`: estimate the sensor
//! calibration (ins_core::calibration_fit) and write it (docs/calibration.md).

use super::field::{SiteArgs, print_field, site_field};
use anyhow::Context;
use ins_core::calibration_file::{
    CalibrationFile, GyroscopeCalibration, MagnetometerCalibration, SensorCalibration, SiteCalibration,
};
use ins_core::calibration_fit::{EstimateOptions, Fit, FitSample, estimate, visited_bins};
use ins_serial::Format;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `ins-cli calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Recording in any input format (Arduino lines or CSV). Live ports are not
    /// supported yet.
    pub input: PathBuf,
    /// Input format.
    #[arg(long, default_value = "auto", value_name = "auto|arduino|csv")]
    pub format: Format,
    /// Calibration file to write.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Configuration file (units, alignment, local field).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Body-axis alignment applied before the estimate (as for the engine).
    #[arg(long, value_name = "MAP")]
    pub align: Option<ins_core::units::AxisMap>,
    /// Local field the magnetometer is scaled to, µT (default: the site's WMM
    /// field when --lat/--lon/--date are given, else `calibration.local_field_ut`).
    #[arg(long, value_name = "UT")]
    pub field: Option<f64>,
    /// Accelerometer calibration by the thesis' min/max instead of the sphere fit.
    #[arg(long)]
    pub acc_minmax: bool,
    /// Magnetometer calibration by the thesis' min/max instead of the ellipsoid fit.
    #[arg(long)]
    pub mag_minmax: bool,
    /// Still: every gyro axis within this of its median, deg/s.
    #[arg(long, default_value_t = 3.0, value_name = "DPS")]
    pub still_dps: f64,
    /// Shortest still pose, s.
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub still_s: f64,
    /// Site and date for the World Magnetic Model.
    #[command(flatten)]
    pub site: SiteArgs,
}

fn arr(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [[m[(0, 0)], m[(0, 1)], m[(0, 2)]], [m[(1, 0)], m[(1, 1)], m[(1, 2)]], [m[(2, 0)], m[(2, 1)], m[(2, 2)]]]
}

fn section(method: &str, fit: &Fit, coverage: f64) -> SensorCalibration {
    SensorCalibration {
        method: method.into(),
        offset: fit.correction.offset.into(),
        matrix: arr(&fit.correction.matrix),
        residual_rms: Some(fit.residual_rms),
        coverage: Some(coverage),
        points: Some(fit.points),
    }
}

fn v3(v: &nalgebra::Vector3<f64>) -> String {
    format!("[{:+.5}, {:+.5}, {:+.5}]", v.x, v.y, v.z)
}

/// Run `ins-cli calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let mut cfg = match &args.config {
        Some(p) => {
            let t = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            ins_core::Config::from_toml(&t).with_context(|| format!("{}", p.display()))?
        }
        None => ins_core::Config::default(),
    };
    if let Some(a) = args.align {
        cfg.alignment.body = a;
    }
    let site = site_field(&args.site)?;
    let field_ut = match (args.field, &site) {
        (Some(f), _) => f,
        (None, Some((f, _, _))) => f.total_nt / 1000.0,
        (None, None) => cfg.calibration.local_field_ut,
    };
    anyhow::ensure!(field_ut.is_finite() && field_ut > 0.0, "--field must be positive");
    let rec = ins_serial::read_file(&args.input, args.format, &cfg.units)?;
    let body = cfg.alignment.body;
    let samples: Vec<FitSample> = rec
        .samples()
        .map(|s| FitSample {
            t: s.time_s,
            gyr: body.apply(&s.gyr_dps),
            acc: body.apply(&s.acc_g),
            mag: s.mag_ut.map(|m| body.apply(&m)),
        })
        .collect();
    anyhow::ensure!(!samples.is_empty(), "{}: no samples", args.input.display());
    let mut opt = EstimateOptions { local_field_ut: field_ut, ..EstimateOptions::default() };
    opt.poses.gyro_limit_dps = args.still_dps;
    opt.poses.min_still_s = args.still_s;
    let est = estimate(&samples, &opt);

    println!(
        "{}: {} samples, {} still periods ({} rejected as motion)",
        args.input.display(),
        samples.len(),
        est.still_periods,
        est.moving_periods
    );
    let mut file = CalibrationFile {
        version: 1,
        alignment: body,
        source: Some(args.input.display().to_string()),
        accelerometer: None,
        magnetometer: None,
        gyroscope: None,
        site: None,
    };
    match &est.acc {
        Ok(a) => {
            println!(
                "accelerometer: {} distinct still poses, coverage {:.0} % of 26 directions",
                a.poses,
                a.coverage * 100.0
            );
            println!(
                "  min/max   offset {} g, residual rms {:.2} mg",
                v3(&a.minmax.offset()),
                a.minmax_fit.residual_rms * 1000.0
            );
            if let Some(s) = &a.sphere {
                println!(
                    "  sphere ({:?}) offset {} g, residual rms {:.2} mg, max {:.2} mg",
                    a.model,
                    v3(&s.correction.offset),
                    s.residual_rms * 1000.0,
                    s.residual_max * 1000.0
                );
                println!("    matrix {:?}", arr(&s.correction.matrix));
            }
            let missing = missing_bins(&est);
            if !missing.is_empty() {
                println!("  directions of gravity not visited while still: {}", missing.join(" "));
            }
            file.accelerometer = Some(match (&a.sphere, args.acc_minmax) {
                (Some(s), false) => section("sphere", s, a.coverage),
                _ => section("minmax", &a.minmax_fit, a.coverage),
            });
        }
        Err(e) => println!("accelerometer: not calibrated: {e}"),
    }
    match &est.mag {
        Some(Ok(m)) => {
            println!(
                "magnetometer: coverage {:.0} % of 26 directions, scaled to {:.3} µT",
                m.coverage * 100.0,
                field_ut
            );
            println!(
                "  hard iron {} µT, residual rms {:.2} µT (min/max: {:.2} µT)",
                v3(&m.ellipsoid.correction.offset),
                m.ellipsoid.residual_rms,
                m.minmax_fit.residual_rms
            );
            println!("  soft iron {:?}", arr(&m.ellipsoid.correction.matrix));
            let row = |name: &str, s: &[f64; 4]| {
                println!(
                    "  |B| {name:<10} mean {:7.3}  std {:6.3}  min {:7.3}  max {:7.3} µT",
                    s[0], s[1], s[2], s[3]
                )
            };
            row("raw", &m.raw_field);
            row("min/max", &m.minmax_field);
            row("ellipsoid", &m.ellipsoid_field);
            let (fit, stats, method) = if args.mag_minmax {
                (&m.minmax_fit, &m.minmax_field, "minmax")
            } else {
                (&m.ellipsoid, &m.ellipsoid_field, "ellipsoid")
            };
            file.magnetometer = Some(MagnetometerCalibration {
                correction: section(method, fit, m.coverage),
                field_ut,
                field_std_before_ut: Some(m.raw_field[1]),
                field_std_after_ut: Some(stats[1]),
            });
        }
        Some(Err(e)) => println!("magnetometer: not calibrated: {e}"),
        None => println!("magnetometer: none in the recording"),
    }
    if let Some(g) = &est.gyro {
        println!(
            "gyroscope: bias {} deg/s, std {} deg/s over {} still samples",
            v3(&g.bias_dps),
            v3(&g.std_dps),
            g.samples
        );
        file.gyroscope =
            Some(GyroscopeCalibration { bias_dps: g.bias_dps.into(), std_dps: g.std_dps.into() });
    } else {
        println!("gyroscope: no still samples");
    }
    if let Some((f, model, date)) = &site {
        print_field(f, model, date);
        file.site = Some(SiteCalibration {
            latitude_deg: args.site.lat.unwrap_or_default(),
            longitude_deg: args.site.lon.unwrap_or_default(),
            height_m: args.site.height,
            date: date.clone(),
            model: model.clone(),
            declination_deg: f.declination_deg,
            inclination_deg: f.inclination_deg,
            field_ut: f.total_nt / 1000.0,
        });
    }
    let refused = est.acc.is_err() && !matches!(est.mag, Some(Ok(_)));
    if let Some(out) = &args.out {
        if refused {
            anyhow::bail!("nothing could be calibrated; {} not written", out.display());
        }
        std::fs::write(out, file.to_toml()).with_context(|| format!("cannot write {}", out.display()))?;
        println!("wrote {}", out.display());
    }
    Ok(if refused { ExitCode::from(2) } else { ExitCode::SUCCESS })
}

/// Names of the gravity directions (of 26, as signs of x, y, z) no still pose visited.
fn missing_bins(est: &ins_core::calibration_fit::Estimate) -> Vec<String> {
    let seen = visited_bins(est.poses.iter().map(|p| p.acc_g));
    ins_core::calibration_fit::bins()
        .iter()
        .zip(seen.iter())
        .filter(|(_, s)| !**s)
        .map(|(b, _)| {
            let sgn = |x: f64| {
                if x > 0.1 {
                    "+"
                } else if x < -0.1 {
                    "-"
                } else {
                    "0"
                }
            };
            format!("{}{}{}", sgn(b.x), sgn(b.y), sgn(b.z))
        })
        .collect()
}
