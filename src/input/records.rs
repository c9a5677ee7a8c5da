//! Fortran-style records of binary files (Gadget's binary snapshots): a 4-byte length, the
//! payload, the length again, either byte order. Every length is checked against what is left of
//! the file, and a damaged record is named by its byte offset.

use std::path::Path;

/// Reads a whole regular file (refusing devices and pipes, which have no size to check), after
/// checking its size against the memory available.
pub fn read_file(path: &Path) -> Result<Vec<u8>, String> {
    let meta =
        std::fs::metadata(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!(
            "{}: not a regular file (a device or a pipe has no size to check)",
            path.display()
        ));
    }
    if let Some(free) = crate::memory::available_bytes()
        && meta.len() as f64 > 0.5 * free
    {
        return Err(format!(
            "{}: {:.2} GB, more than half the memory available ({:.2} GB)",
            path.display(),
            meta.len() as f64 / 1e9,
            free / 1e9
        ));
    }
    std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// A damaged record: where, and what was wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordError {
    pub offset: usize,
    pub message: String,
}

/// A cursor over a file's bytes.
pub struct Records<'a> {
    pub path: &'a Path,
    pub bytes: &'a [u8],
    pub pos: usize,
    pub big_endian: bool,
}

impl<'a> Records<'a> {
    pub fn new(path: &'a Path, bytes: &'a [u8], big_endian: bool) -> Self {
        Records {
            path,
            bytes,
            pos: 0,
            big_endian,
        }
    }

    pub fn fail(&self, offset: usize, message: impl std::fmt::Display) -> String {
        format!("{}: byte {offset}: {message}", self.path.display())
    }

    /// A damaged record as text (the message with the file and offset).
    pub fn text(&self, e: RecordError) -> String {
        self.fail(e.offset, e.message)
    }

    pub fn u32_at(&self, at: usize) -> Option<u32> {
        let b: [u8; 4] = self.bytes.get(at..at.checked_add(4)?)?.try_into().ok()?;
        Some(if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    pub fn at_end(&self) -> bool {
        self.pos >= self.bytes.len()
    }

    /// The next record's payload, both markers checked; `what` names it in messages.
    pub fn record(&mut self, what: &str) -> Result<&'a [u8], RecordError> {
        let start = self.pos;
        let fail = |offset: usize, message: String| RecordError { offset, message };
        let len = self.u32_at(start).ok_or_else(|| {
            fail(
                start,
                format!(
                    "the file ends ({} bytes) where the record of {what} should start",
                    self.bytes.len()
                ),
            )
        })? as usize;
        let end = start + 4 + len;
        if end + 4 > self.bytes.len() {
            return Err(fail(
                start,
                format!(
                    "the record of {what} claims {len} bytes but only {} remain: the file is \
                     truncated or the marker is wrong",
                    self.bytes.len().saturating_sub(start + 8)
                ),
            ));
        }
        let closing = self.u32_at(end).expect("checked above") as usize;
        if closing != len {
            return Err(fail(
                end,
                format!(
                    "wrong record marker closing the record of {what}: expected {len} (the \
                     opening marker at byte {start}), found {closing}"
                ),
            ));
        }
        self.pos = end + 4;
        Ok(&self.bytes[start + 4..end])
    }

    pub fn i32_in(&self, payload: &[u8], at: usize) -> i32 {
        let b: [u8; 4] = payload[at..at + 4].try_into().expect("4 bytes");
        if self.big_endian {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        }
    }

    pub fn u32_in(&self, payload: &[u8], at: usize) -> u32 {
        self.i32_in(payload, at) as u32
    }

    pub fn f64_in(&self, payload: &[u8], at: usize) -> f64 {
        let b: [u8; 8] = payload[at..at + 8].try_into().expect("8 bytes");
        if self.big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }
    }

    /// `payload` as reals of `size` bytes (4 or 8).
    pub fn reals(&self, payload: &[u8], size: usize) -> Vec<f64> {
        let big = self.big_endian;
        match size {
            4 => payload
                .chunks_exact(4)
                .map(|c| {
                    let b: [u8; 4] = c.try_into().expect("4 bytes");
                    f64::from(if big {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    })
                })
                .collect(),
            _ => payload
                .chunks_exact(8)
                .map(|c| {
                    let b: [u8; 8] = c.try_into().expect("8 bytes");
                    if big {
                        f64::from_be_bytes(b)
                    } else {
                        f64::from_le_bytes(b)
                    }
                })
                .collect(),
        }
    }

    /// `payload` as unsigned integers of `size` bytes (4 or 8).
    pub fn ids(&self, payload: &[u8], size: usize) -> Vec<u64> {
        let big = self.big_endian;
        match size {
            4 => payload
                .chunks_exact(4)
                .map(|c| {
                    let b: [u8; 4] = c.try_into().expect("4 bytes");
                    u64::from(if big {
                        u32::from_be_bytes(b)
                    } else {
                        u32::from_le_bytes(b)
                    })
                })
                .collect(),
            _ => payload
                .chunks_exact(8)
                .map(|c| {
                    let b: [u8; 8] = c.try_into().expect("8 bytes");
                    if big {
                        u64::from_be_bytes(b)
                    } else {
                        u64::from_le_bytes(b)
                    }
                })
                .collect(),
        }
    }
}
