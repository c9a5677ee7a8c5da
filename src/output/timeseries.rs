//! The time series of a run, `DIR/NAME.ev`: a header line of column names, then one row of
//! whitespace-separated diagnostics per step, as PHANTOM's .ev files; and one file per sink
//! particle, `DIR/NAME_sink01.ev`, ..., with its position, velocity, mass, spin and what it
//! accreted at every step (as PHANTOM's per-sink files).

use crate::diagnostics::Diagnostics;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub struct EvFile {
    path: PathBuf,
    out: BufWriter<File>,
    pub rows: usize,
}

impl EvFile {
    /// A new file (or, with `append`, the end of an existing one: a restart continues it).
    pub fn open(path: &Path, append: bool) -> Result<EvFile, String> {
        Self::open_with(path, append, Diagnostics::HEADER)
    }

    /// The same with its own column names.
    pub fn open_with(path: &Path, append: bool, header: &str) -> Result<EvFile, String> {
        let exists = path.exists();
        let file = if append {
            OpenOptions::new().create(true).append(true).open(path)
        } else {
            File::create(path)
        }
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        let mut ev = EvFile {
            path: path.to_path_buf(),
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
        self.rows += 1;
        self.line(&d.row())
    }

    pub fn flush(&mut self) -> Result<(), String> {
        self.out
            .flush()
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))
    }
}

/// The per-sink time series.
pub struct SinkEvFiles(Vec<EvFile>);

impl SinkEvFiles {
    pub const HEADER: &'static str =
        "time x y z vx vy vz m spinx spiny spinz accreted_mass accreted_count";

    /// `DIR/NAME_sinkKK.ev` for each of `count` sinks (continued after `time` on a restart).
    pub fn open(
        dir: &Path,
        name: &str,
        count: usize,
        restart_time: Option<f64>,
    ) -> Result<SinkEvFiles, String> {
        let mut files = Vec::with_capacity(count);
        for k in 0..count {
            let path = dir.join(format!("{name}_sink{:02}.ev", k + 1));
            if let Some(t) = restart_time {
                truncate_after(&path, t)?;
            }
            files.push(EvFile::open_with(
                &path,
                restart_time.is_some(),
                Self::HEADER,
            )?);
        }
        Ok(SinkEvFiles(files))
    }

    /// One row per sink at `time`.
    pub fn rows(&mut self, time: f64, sinks: &[crate::sinks::Sink]) -> Result<(), String> {
        for (f, s) in self.0.iter_mut().zip(sinks) {
            f.rows += 1;
            f.line(&format!(
                "{time:.10e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.6e} \
                 {:.6e} {:.6e} {:.12e} {}",
                s.x.x,
                s.x.y,
                s.x.z,
                s.v.x,
                s.v.y,
                s.v.z,
                s.m,
                s.spin.x,
                s.spin.y,
                s.spin.z,
                s.accreted_mass,
                s.accreted_count
            ))?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> Result<(), String> {
        self.0.iter_mut().try_for_each(EvFile::flush)
    }
}

/// Reads an .ev file back: the column names and the rows.
pub fn read(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header = lines
        .next()
        .and_then(|l| l.strip_prefix('#'))
        .ok_or_else(|| {
            format!(
                "{}: the first line must be '# column names'",
                path.display()
            )
        })?;
    let names: Vec<String> = header.split_whitespace().map(str::to_string).collect();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let row: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse::<f64>).collect();
        let row = row.map_err(|e| format!("{} line {}: {e}", path.display(), k + 2))?;
        if row.len() != names.len() {
            return Err(format!(
                "{} line {}: {} columns, the header names {}",
                path.display(),
                k + 2,
                row.len(),
                names.len()
            ));
        }
        rows.push(row);
    }
    Ok((names, rows))
}

/// Drops the rows of an existing .ev file whose time is later than `t` (a restart from an
/// earlier snapshot); a missing file is left missing.
pub fn truncate_after(path: &Path, t: f64) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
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
