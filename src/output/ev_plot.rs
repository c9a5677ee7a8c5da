//! Time-series plots of any `.ev` column (a run's own, or a sink's file), drawn at the end of a
//! run (`[[timeseries]]` tables) or from a finished run's file (`phasma plot`): one curve per
//! column against time (or another column), optionally as the change from the first row,
//! absolute or relative, which is how a conservation law is read off.

use crate::options::{Options, Visitor};
use crate::output::timeseries::{Thinned, each_row};
use phasma_render::plot::{Annotation, Chart, Series, chart};
use std::path::Path;

/// What a curve shows of its column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    /// The values themselves.
    None,
    /// X(t) − X(t₀).
    Absolute,
    /// (X(t) − X(t₀)) / |X(t₀)|.
    Relative,
}

pub const CHANGES: &[(&str, Change)] = &[
    ("none", Change::None),
    ("absolute", Change::Absolute),
    ("relative", Change::Relative),
];

/// One `[[timeseries]]` plot.
#[derive(Clone, Debug, PartialEq)]
pub struct EvPlot {
    /// Written as NAME.png.
    pub name: String,
    pub columns: Vec<String>,
    /// The column on the horizontal axis.
    pub x: String,
    pub log: bool,
    pub change: Change,
    pub width: usize,
}

impl Default for EvPlot {
    fn default() -> Self {
        EvPlot {
            name: "energies".into(),
            columns: vec!["etot".into()],
            x: "time".into(),
            log: false,
            change: Change::None,
            width: 1100,
        }
    }
}

impl Options for EvPlot {
    fn visit(&mut self, v: &mut Visitor) {
        v.file_name("name", &mut self.name, "the plot is written as NAME.png");
        v.texts(
            "columns",
            &mut self.columns,
            10,
            "the .ev columns drawn, one curve each (their names are the .ev file's header)",
        );
        v.text("x", &mut self.x, "the column on the horizontal axis");
        v.flag(
            "log",
            &mut self.log,
            "logarithmic vertical axis, of |value| (so negative energies and changes show)",
        );
        v.choice(
            "change",
            &mut self.change,
            CHANGES,
            "what is drawn of each column: its values, X − X(first row), or (X − X(first row))/|X(first row)|",
        );
        v.count(
            "width",
            &mut self.width,
            200,
            8000,
            "figure width in pixels",
        );
    }
}

impl EvPlot {
    /// The first of this plot's columns (and its x) missing from `names`, as a message.
    pub fn check_columns(&self, names: &[String]) -> Result<(), String> {
        for c in std::iter::once(&self.x).chain(&self.columns) {
            if !names.iter().any(|n| n == c) {
                return Err(format!(
                    "timeseries '{}': the .ev file has no column '{c}' (its columns: {})",
                    self.name,
                    names.join(" ")
                ));
            }
        }
        Ok(())
    }

    /// Reads `ev` (one row at a time, the curves thinned to a bounded number of points) and
    /// writes the plot to `png`, atomically. Returns the number of rows read.
    pub fn draw(&self, ev: &Path, png: &Path) -> Result<usize, String> {
        let mut wanted: Option<Result<Vec<usize>, String>> = None;
        let mut rows = Thinned::default();
        let names = each_row(ev, |names, values| {
            let Ok(cols) = wanted.get_or_insert_with(|| {
                let names: Vec<String> = names.to_vec();
                self.check_columns(&names)
                    .map_err(|e| format!("{}: {e}", ev.display()))?;
                let at = |c: &String| names.iter().position(|n| n == c).expect("checked");
                Ok(std::iter::once(&self.x)
                    .chain(&self.columns)
                    .map(at)
                    .collect())
            }) else {
                return;
            };
            rows.push(cols.iter().map(|&c| values[c]).collect());
        })?;
        match wanted {
            Some(Err(e)) => return Err(e),
            None => {
                self.check_columns(&names)
                    .map_err(|e| format!("{}: {e}", ev.display()))?;
                return Err(format!("{}: no rows to plot", ev.display()));
            }
            Some(Ok(_)) => {}
        }
        let first = rows.first.clone().expect("a row was read");
        let mut change = vec![self.change; self.columns.len()];
        for (k, c) in self.columns.iter().enumerate() {
            if self.change == Change::Relative && first[k + 1] == 0.0 {
                tracing::warn!(
                    "timeseries '{}': {c} starts at 0, so its absolute change is drawn, not its \
                     relative one",
                    self.name
                );
                change[k] = Change::Absolute;
            }
        }
        let series = self
            .columns
            .iter()
            .enumerate()
            .map(|(k, label)| Series {
                label: label.clone(),
                points: rows
                    .rows
                    .iter()
                    .map(|r| {
                        let (x0, v) = (first[k + 1], r[k + 1]);
                        let y = match change[k] {
                            Change::None => v,
                            Change::Absolute => v - x0,
                            Change::Relative => (v - x0) / x0.abs(),
                        };
                        (r[0], if self.log { y.abs() } else { y })
                    })
                    .collect(),
            })
            .collect();
        let y_label = match (self.change, self.columns.len()) {
            (Change::None, 1) => self.columns[0].clone(),
            (Change::None, _) => "value".into(),
            (Change::Absolute, _) => "X − X(0)".into(),
            (Change::Relative, _) => "(X − X(0)) / |X(0)|".into(),
        };
        let y_label = if self.log {
            format!("|{y_label}|")
        } else {
            y_label
        };
        let c = Chart {
            series,
            log_y: self.log,
            lines_only: true,
            annotation: Annotation::new(&self.x, &y_label, ""),
            ..Chart::default()
        };
        let img = chart(&c, self.width as u32).map_err(|e| format!("{}: {e}", png.display()))?;
        phasma_render::output::write_png(png, &img)
            .map_err(|e| format!("cannot write {}: {e}", png.display()))?;
        Ok(rows.count)
    }
}
