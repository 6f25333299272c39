//! `dhole dem FILE [--at LAT,LON ...]`: read a DEM file (GeoTIFF or SRTM
//! `.hgt`) as the planner would, print what it holds and the height at the
//! positions asked for. Exit 2 when the file cannot be used or a position
//! has no height (outside the DEM or over a void).

use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::terrain::dem::Dem;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Read a DEM file and print its extent, range and heights.
#[derive(ClapArgs)]
pub struct Args {
    /// GeoTIFF (.tif) or SRTM tile (.hgt, named like N36W085.hgt).
    pub file: PathBuf,
    /// A position LAT,LON (degrees) to print the height at; repeatable.
    #[arg(long, value_parser = parse_lat_lon)]
    pub at: Vec<(f64, f64)>,
}

fn parse_lat_lon(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected LAT,LON, got {s:?}"))?;
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{t:?} is not a number"))
    };
    Ok((num(a)?, num(b)?))
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let dem = Dem::load(&args.file).map_err(CliError::bad_input)?;
    let [cols, rows] = dem.dims();
    let [lat_min, lat_max, lon_min, lon_max] = dem.extent();
    let l = dem.lattice();
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "file     {}", args.file.display());
    let _ = writeln!(
        out,
        "samples  {cols} x {rows}, every {:.3}\" east and {:.3}\" north",
        l.dlon * 3600.0,
        l.dlat.abs() * 3600.0
    );
    let _ = writeln!(
        out,
        "extent   lat {lat_min:.6} .. {lat_max:.6}, lon {lon_min:.6} .. {lon_max:.6} (sample positions, WGS84)"
    );
    match dem.range() {
        Some([lo, hi]) => {
            let _ = writeln!(
                out,
                "heights  {lo:.1} .. {hi:.1} m above {}",
                dem.datum().name()
            );
        }
        None => {
            let _ = writeln!(out, "heights  none: every sample is a void");
        }
    }
    for &(lat, lon) in &args.at {
        let h = dem
            .height(lat, lon)
            .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", args.file.display())))?;
        let _ = writeln!(out, "at       {lat:.6}, {lon:.6}: {h:.2} m");
    }
    Ok(ExitCode::SUCCESS)
}
