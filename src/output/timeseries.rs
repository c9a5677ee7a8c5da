//! The time series of a run, `DIR/NAME.ev`: a header line of column names, then one row of
//! whitespace-separated diagnostics per step, as PHANTOM's .ev files; and one file per sink
//! particle, `DIR/NAME_sink01.ev`, ..., with its position, velocity, mass, spin and what it
//! accreted at every step (as PHANTOM's per-sink files).

use crate::diagnostics::Diagnostics;
use crate::physics::SeriesRow;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub struct EvFile {
    path: PathBuf,
    header: String,
    out: BufWriter<File>,
    pub rows: usize,
}

impl EvFile {
    /// A new file for the rows of `first` (or, with `append`, the end of an existing one: a
    /// restart continues it).
    pub fn open(path: &Path, append: bool, first: &Diagnostics) -> Result<EvFile, String> {
        Self::open_with(path, append, &first.header())
    }

    /// The same with its own column names.
    pub fn open_with(path: &Path, append: bool, header: &str) -> Result<EvFile, String> {
        let exists = path.exists();
        if append && exists {
            // A restart continues the file only if its rows will line up with the old ones.
            let names = header_of(path)?;
            if names.join(" ") != header {
                return Err(format!(
                    "{}: its columns are '{}', but this run writes '{header}' (written by \
                     another version or other physics): move it aside to restart here",
                    path.display(),
                    names.join(" ")
                ));
            }
        }
        let file = if append {
            OpenOptions::new().create(true).append(true).open(path)
        } else {
            File::create(path)
        }
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        let mut ev = EvFile {
            path: path.to_path_buf(),
            header: header.to_string(),
            out: BufWriter::new(file),
            rows: 0,
        };
        if !(append && exists) {
            ev.line(&format!("# {header}"))?;
        }
        Ok(ev)
    }

    fn line(&mut self, text: &str) -> Result<(), String> {
        writeln!(self.out, "{text}")
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }

    pub fn row(&mut self, d: &Diagnostics) -> Result<(), String> {
        // The modules' columns must be the ones the header named (compared without building
        // the header anew each step).
        let fixed = Diagnostics::HEADER.split_whitespace().count();
        let names = self.header.split_whitespace().skip(fixed);
        if !names.eq(d.columns.iter().map(|c| c.name)) {
            return Err(format!(
                "{}: the columns changed during the run (from '{}' to '{}')",
                self.path.display(),
                self.header,
                d.header()
            ));
        }
        self.rows += 1;
        self.line(&d.row())
    }

    pub fn flush(&mut self) -> Result<(), String> {
        self.out
            .flush()
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }
}

/// The physics modules' own time series (the sinks' one file per sink, `DIR/NAME_sink01.ev`):
/// each file is opened when its first row arrives, or on a restart when the run resumes.
pub struct ModuleSeries {
    dir: PathBuf,
    name: String,
    /// On a restart: the snapshot's time, after which the old rows give way to the new ones.
    restart_time: Option<f64>,
    files: Vec<(String, EvFile)>,
}

impl ModuleSeries {
    pub fn new(dir: &Path, name: &str, restart_time: Option<f64>) -> ModuleSeries {
        ModuleSeries {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            restart_time,
            files: Vec::new(),
        }
    }

    /// The file of `row`, opened (and on a restart cut back to the snapshot's time) if new.
    fn file(&mut self, row: &SeriesRow) -> Result<&mut EvFile, String> {
        let k = match self.files.iter().position(|(f, _)| *f == row.file) {
            Some(k) => k,
            None => {
                let path = self.dir.join(format!("{}_{}.ev", self.name, row.file));
                if let Some(t) = self.restart_time {
                    truncate_after(&path, t)?;
                }
                let ev = EvFile::open_with(&path, self.restart_time.is_some(), row.header)?;
                self.files.push((row.file.clone(), ev));
                self.files.len() - 1
            }
        };
        Ok(&mut self.files[k].1)
    }

    /// Opens the files of `rows` without writing them (a restart resumes its files at once).
    pub fn open(&mut self, rows: &[SeriesRow]) -> Result<(), String> {
        rows.iter().try_for_each(|r| self.file(r).map(|_| ()))
    }

    /// Writes one row to each file named in `rows`.
    pub fn rows(&mut self, rows: &[SeriesRow]) -> Result<(), String> {
        for r in rows {
            let f = self.file(r)?;
            f.rows += 1;
            f.line(&r.row)?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), String> {
        self.files.iter_mut().try_for_each(|(_, f)| f.flush())
    }
}

/// The column names on an .ev file's first line.
fn header_of(path: &Path) -> Result<Vec<String>, String> {
    use std::io::BufRead;
    let mut line = String::new();
    File::open(path)
        .and_then(|f| std::io::BufReader::new(f).read_line(&mut line))
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let names = line.strip_prefix('#').ok_or_else(|| {
        format!(
            "{}: the first line must be '# column names'",
            path.display()
        )
    })?;
    Ok(names.split_whitespace().map(str::to_string).collect())
}

/// Reads an .ev file back: the column names and the rows.
pub fn read(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let mut rows = Vec::new();
    let names = each_row(path, |_, row| rows.push(row.to_vec()))?;
    Ok((names, rows))
}

/// Rows kept for a plot from a file of any length: every row is counted, at most
/// [`Thinned::MAX_POINTS`] kept (every other one dropped, and the stride doubled, when full).
#[derive(Clone, Debug, Default)]
pub struct Thinned {
    pub rows: Vec<Vec<f64>>,
    pub first: Option<Vec<f64>>,
    pub count: usize,
    stride: usize,
}

impl Thinned {
    pub const MAX_POINTS: usize = 2000;

    pub fn push(&mut self, row: Vec<f64>) {
        self.stride = self.stride.max(1);
        if self.first.is_none() {
            self.first = Some(row.clone());
        }
        if self.count.is_multiple_of(self.stride) {
            self.rows.push(row);
            if self.rows.len() > Self::MAX_POINTS {
                self.rows = std::mem::take(&mut self.rows)
                    .into_iter()
                    .step_by(2)
                    .collect();
                self.stride *= 2;
            }
        }
        self.count += 1;
    }
}

/// Reads an .ev file one line at a time (memory stays bounded however long the run was):
/// `each(names, row)` for every row; returns the column names.
pub fn each_row(
    path: &Path,
    mut each: impl FnMut(&[String], &[f64]),
) -> Result<Vec<String>, String> {
    use std::io::BufRead;
    let what = |e: std::io::Error| format!("cannot read {}: {e}", path.display());
    let mut lines = std::io::BufReader::new(File::open(path).map_err(what)?).lines();
    let first = lines.next().transpose().map_err(what)?.unwrap_or_default();
    let header = first.strip_prefix('#').ok_or_else(|| {
        format!(
            "{}: the first line must be '# column names'",
            path.display()
        )
    })?;
    let names: Vec<String> = header.split_whitespace().map(str::to_string).collect();
    let mut row = Vec::with_capacity(names.len());
    for (k, line) in lines.enumerate() {
        let line = line.map_err(what)?;
        row.clear();
        for field in line.split_whitespace() {
            let v = field
                .parse::<f64>()
                .map_err(|e| format!("{} line {}: {e}", path.display(), k + 2))?;
            row.push(v);
        }
        if row.len() != names.len() {
            return Err(format!(
                "{} line {}: {} columns, the header names {}",
                path.display(),
                k + 2,
                row.len(),
                names.len()
            ));
        }
        each(&names, &row);
    }
    Ok(names)
}

/// Drops the rows of an existing .ev file whose time is later than `t` (a restart from an
/// earlier snapshot); a missing file is left missing. Times are compared as printed (10 digits),
/// so that the row written at `t` itself stays even when its printed time rounds up.
pub fn truncate_after(path: &Path, t: f64) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let t: f64 = format!("{t:.10e}").parse().unwrap_or(t);
    let kept: String = text
        .lines()
        .filter(|line| {
            line.starts_with('#')
                || line
                    .split_whitespace()
                    .next()
                    .and_then(|v| v.parse::<f64>().ok())
                    .is_none_or(|time| time <= t)
        })
        .map(|line| format!("{line}\n"))
        .collect();
    if kept.len() != text.len() {
        crate::output::write_text_atomic(path, &kept)?;
    }
    Ok(())
}
