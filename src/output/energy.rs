//! The energies of a run against time, read back from its `.ev` file at the end (so a restarted
//! run's figure covers the whole run): `energy.png`, and the largest change of the total over
//! the run in units of the initial potential energy, which summary.json reports.

use crate::output::timeseries::{Thinned, each_row};
use phasma_render::plot::{Annotation, Chart, Series, chart};
use std::path::Path;

/// The energies read from a `.ev` file.
pub struct EnergyHistory {
    /// (time, kinetic, thermal, potential, total), thinned to at most `Thinned::MAX_POINTS` rows.
    pub rows: Vec<[f64; 5]>,
    /// The first row's energies (the run's start).
    pub first: [f64; 5],
    /// max |E_tot(t) − E_tot(0)| over every row.
    pub largest_total_change: f64,
    pub row_count: usize,
}

impl EnergyHistory {
    /// Reads the columns time, ekin, etherm, epot and etot of the `.ev` file at `path`, one line
    /// at a time (memory stays bounded however long the run was).
    pub fn read(path: &Path) -> Result<EnergyHistory, String> {
        let columns = |names: &[String]| -> Result<[usize; 5], String> {
            let mut out = [0; 5];
            for (o, c) in out
                .iter_mut()
                .zip(["time", "ekin", "etherm", "epot", "etot"])
            {
                *o = names
                    .iter()
                    .position(|n| n == c)
                    .ok_or_else(|| format!("{} has no column '{c}'", path.display()))?;
            }
            Ok(out)
        };
        let mut cols: Option<Result<[usize; 5], String>> = None;
        let mut kept = Thinned::default();
        let mut largest = 0.0f64;
        let mut first_total = None;
        let names = each_row(path, |names, values| {
            let Ok(cols) = cols.get_or_insert_with(|| columns(names)) else {
                return;
            };
            let total = values[cols[4]];
            largest = largest.max((total - *first_total.get_or_insert(total)).abs());
            kept.push(cols.iter().map(|&c| values[c]).collect());
        })?;
        cols.unwrap_or_else(|| columns(&names))?;
        let as_row = |r: &Vec<f64>| [r[0], r[1], r[2], r[3], r[4]];
        let first = kept
            .first
            .as_ref()
            .map(as_row)
            .ok_or_else(|| format!("{} has no rows", path.display()))?;
        Ok(EnergyHistory {
            rows: kept.rows.iter().map(as_row).collect(),
            first,
            largest_total_change: largest,
            row_count: kept.count,
        })
    }

    /// The largest change of the total energy over |E_pot(0)| (over |E_tot(0)| where the run
    /// starts without potential energy).
    pub fn largest_change_relative(&self) -> f64 {
        let scale = if self.first[3] != 0.0 {
            self.first[3].abs()
        } else {
            self.first[4].abs()
        };
        if scale > 0.0 {
            self.largest_total_change / scale
        } else {
            self.largest_total_change
        }
    }

    /// The four energies against time, one curve each, as a PNG.
    pub fn draw(&self, png: &Path) -> Result<(), String> {
        let curve = |label: &str, k: usize| Series {
            label: label.into(),
            points: self.rows.iter().map(|r| (r[0], r[k])).collect(),
        };
        let c = Chart {
            series: vec![
                curve("kinetic", 1),
                curve("thermal", 2),
                curve("potential", 3),
                curve("total", 4),
            ],
            lines_only: true,
            annotation: Annotation::new("time", "energy", ""),
            ..Chart::default()
        };
        let img = chart(&c, 1100).map_err(|e| e.to_string())?;
        phasma_render::output::write_png(png, &img).map_err(|e| e.to_string())
    }
}
