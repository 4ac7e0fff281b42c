//! `ins-cli field`: the World Magnetic Model field at a place and date.

use anyhow::Context;
use ins_core::wmm::{Field, Wmm, decimal_year};
use std::process::ExitCode;

/// Site and date arguments, shared with `calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SiteArgs {
    /// Geodetic latitude, degrees north.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub lon: Option<f64>,
    /// Height above the WGS-84 ellipsoid, m.
    #[arg(long, value_name = "M", default_value_t = 0.0, allow_hyphen_values = true)]
    pub height: f64,
    /// Date, YYYY-MM-DD (2015-01-01 to 2029-12-31).
    #[arg(long, value_name = "YYYY-MM-DD")]
    pub date: Option<String>,
}

/// The field at the site, with the model's name, or `None` when no site is given.
pub fn site_field(site: &SiteArgs) -> anyhow::Result<Option<(Field, String, String)>> {
    let (lat, lon, date) = match (site.lat, site.lon, &site.date) {
        (None, None, None) => return Ok(None),
        (Some(lat), Some(lon), Some(date)) => (lat, lon, date.clone()),
        _ => anyhow::bail!("--lat, --lon and --date go together"),
    };
    let year = decimal_year(&date)?;
    let w = Wmm::for_year(year)?;
    let f = w.field(lat, lon, site.height, year).context("World Magnetic Model")?;
    Ok(Some((f, w.name, date)))
}

/// Arguments of `ins-cli field`.
#[derive(Debug, clap::Args)]
pub struct FieldArgs {
    /// Site and date (all three required).
    #[command(flatten)]
    pub site: SiteArgs,
}

/// Print the field components.
pub fn print_field(f: &Field, model: &str, date: &str) {
    outln!("model        {model}, {date}");
    outln!("declination  D = {:9.4} deg (east +)", f.declination_deg);
    outln!("inclination  I = {:9.4} deg (down +)", f.inclination_deg);
    outln!("horizontal   H = {:9.1} nT", f.horizontal_nt);
    outln!("north        X = {:9.1} nT", f.north_nt);
    outln!("east         Y = {:9.1} nT", f.east_nt);
    outln!("vertical     Z = {:9.1} nT (down +)", f.down_nt);
    outln!("total        F = {:9.1} nT ({:.4} µT)", f.total_nt, f.total_nt / 1000.0);
}

/// Run `ins-cli field`.
pub fn run(args: FieldArgs) -> anyhow::Result<ExitCode> {
    let Some((f, model, date)) = site_field(&args.site)? else {
        anyhow::bail!("give --lat, --lon and --date");
    };
    print_field(&f, &model, &date);
    Ok(ExitCode::SUCCESS)
}
