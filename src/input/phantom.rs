//! PHANTOM's native binary dump format, read from its specification (no Fortran involved).
//!
//! A dump is a Fortran unformatted sequential file: every record is a 4-byte length, the payload
//! and the same length again. In order:
//! 1. the magic record: int 60769, a real 60878 (its size gives the default real: 8 bytes in full
//!    dumps, 4 in small ones), int 60878, int iversion, int 690706; the first int also gives the
//!    byte order;
//! 2. the file identifier (100 characters: `F`ull or `S`mall, `T`agged, `:Phantom:` version...);
//! 3. the header: for each of the 8 data types (default int, int*1, int*2, int*4, int*8, default
//!    real, real*4, real*8) a count n, then (if n > 0) n 16-character tags and n values;
//! 4. the number of array blocks; then per block its length (int*8) and 8 counts of arrays per
//!    data type;
//! 5. per block, per data type, per array: a tag record and a record of `length` values.
//!
//! Every length read from the file is checked against what is left of the file before anything
//! is allocated, so a corrupt or hostile file gives an error naming the byte offset, never a
//! panic or a huge allocation.

use std::fmt;
use std::path::{Path, PathBuf};

const MAGIC_INT1: i32 = 60769;
const MAGIC_INT2: i32 = 60878;
const MAGIC_INT3: i32 = 690706;
const TAG_LEN: usize = 16;
/// More blocks than any PHANTOM build writes (particles, sinks, MHD, MPI ranks): anything above
/// is a corrupt count.
const MAX_BLOCKS: usize = 1 << 16;

/// A fault in a dump: the file, the byte offset where it was found, and what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DumpError {
    pub path: PathBuf,
    pub offset: u64,
    pub message: String,
}

impl fmt::Display for DumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: byte {}: {}",
            self.path.display(),
            self.offset,
            self.message
        )
    }
}

impl std::error::Error for DumpError {}

/// The eight data types of the format, in file order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataType {
    DefaultInt,
    Int1,
    Int2,
    Int4,
    Int8,
    DefaultReal,
    Real4,
    Real8,
}

impl DataType {
    const ALL: [DataType; 8] = [
        DataType::DefaultInt,
        DataType::Int1,
        DataType::Int2,
        DataType::Int4,
        DataType::Int8,
        DataType::DefaultReal,
        DataType::Real4,
        DataType::Real8,
    ];

    fn size(self, default_real: usize) -> usize {
        match self {
            DataType::DefaultInt | DataType::Int4 | DataType::Real4 => 4,
            DataType::Int1 => 1,
            DataType::Int2 => 2,
            DataType::Int8 | DataType::Real8 => 8,
            DataType::DefaultReal => default_real,
        }
    }

    pub fn name(self, default_real: usize) -> String {
        match self {
            DataType::DefaultInt => "int".into(),
            DataType::Int1 => "int*1".into(),
            DataType::Int2 => "int*2".into(),
            DataType::Int4 => "int*4".into(),
            DataType::Int8 => "int*8".into(),
            DataType::DefaultReal => format!("real (default, real*{default_real})"),
            DataType::Real4 => "real*4".into(),
            DataType::Real8 => "real*8".into(),
        }
    }

    fn is_real(self) -> bool {
        matches!(
            self,
            DataType::DefaultReal | DataType::Real4 | DataType::Real8
        )
    }
}

/// The values of one array, in the type the file stores.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Int1(Vec<i8>),
    Int2(Vec<i16>),
    Int4(Vec<i32>),
    Int8(Vec<i64>),
    Real4(Vec<f32>),
    Real8(Vec<f64>),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Values::Int1(v) => v.len(),
            Values::Int2(v) => v.len(),
            Values::Int4(v) => v.len(),
            Values::Int8(v) => v.len(),
            Values::Real4(v) => v.len(),
            Values::Real8(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every value widened to f64.
    pub fn to_f64(&self) -> Vec<f64> {
        match self {
            Values::Int1(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Int2(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Int4(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Int8(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Real4(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Real8(v) => v.clone(),
        }
    }

    /// Integer arrays as i64 (None for reals).
    pub fn to_i64(&self) -> Option<Vec<i64>> {
        Some(match self {
            Values::Int1(v) => v.iter().map(|&x| x as i64).collect(),
            Values::Int2(v) => v.iter().map(|&x| x as i64).collect(),
            Values::Int4(v) => v.iter().map(|&x| x as i64).collect(),
            Values::Int8(v) => v.clone(),
            Values::Real4(_) | Values::Real8(_) => return None,
        })
    }

    /// The stored type's name ("real*4", ...).
    pub fn type_name(&self) -> &'static str {
        match self {
            Values::Int1(_) => "int*1",
            Values::Int2(_) => "int*2",
            Values::Int4(_) => "int*4",
            Values::Int8(_) => "int*8",
            Values::Real4(_) => "real*4",
            Values::Real8(_) => "real*8",
        }
    }
}

/// One tagged array of a block.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub tag: String,
    pub values: Values,
}

/// One array block: the particles (block 1), the sink particles (block 2), more with MHD.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Block {
    pub length: usize,
    pub arrays: Vec<Array>,
}

impl Block {
    pub fn get(&self, tag: &str) -> Option<&Values> {
        self.arrays.iter().find(|a| a.tag == tag).map(|a| &a.values)
    }
}

/// A header value: integer or real, in file order (tags may repeat: one `npartoftype` and one
/// `massoftype` per particle type).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeaderValue {
    Int(i64),
    Real(f64),
}

/// A whole dump.
#[derive(Clone, Debug, PartialEq)]
pub struct Dump {
    pub path: PathBuf,
    /// The 100-character file identifier, trimmed.
    pub file_id: String,
    /// A full dump (every array) rather than a small one (positions, h and a few more).
    pub full: bool,
    pub big_endian: bool,
    /// Bytes of the default real: 8 in full dumps, 4 in small ones.
    pub default_real: usize,
    pub header: Vec<(String, HeaderValue)>,
    pub blocks: Vec<Block>,
}

/// PHANTOM's particle types (`itype`), 1-based, as its `part.F90` numbers them.
pub fn type_name(itype: i64) -> &'static str {
    match itype {
        1 => "gas",
        2 => "dead",
        3 => "boundary",
        4 => "star",
        5 => "dark matter",
        6 => "bulge",
        7 => "dust",
        _ => "other",
    }
}

/// A cursor over the file's bytes that checks every length against what is left (Fortran
/// records: `super::records`), with PHANTOM's errors.
struct Reader<'a> {
    rec: super::records::Records<'a>,
}

impl<'a> Reader<'a> {
    fn new(path: &'a Path, bytes: &'a [u8], big_endian: bool) -> Self {
        Reader {
            rec: super::records::Records::new(path, bytes, big_endian),
        }
    }

    fn fail(&self, offset: usize, message: impl Into<String>) -> DumpError {
        DumpError {
            path: self.rec.path.to_path_buf(),
            offset: offset as u64,
            message: message.into(),
        }
    }

    fn u32_at(&self, at: usize) -> Option<u32> {
        self.rec.u32_at(at)
    }

    /// The next record's payload, with both length markers checked. `what` names the record
    /// for messages.
    fn record(&mut self, what: &str) -> Result<&'a [u8], DumpError> {
        self.rec
            .record(what)
            .map_err(|e| self.fail(e.offset, e.message))
    }

    /// A record that must hold exactly `n` items of `size` bytes.
    fn record_of(&mut self, what: &str, n: usize, size: usize) -> Result<&'a [u8], DumpError> {
        let start = self.rec.pos;
        let payload = self.record(what)?;
        let want = n.checked_mul(size).ok_or_else(|| {
            self.fail(
                start,
                format!("{what}: {n} values of {size} bytes overflow"),
            )
        })?;
        if payload.len() != want {
            return Err(self.fail(
                start,
                format!(
                    "the record of {what} holds {} bytes, expected {n} × {size} = {want}",
                    payload.len()
                ),
            ));
        }
        Ok(payload)
    }

    fn int_in(&self, payload: &[u8], k: usize) -> i32 {
        self.rec.i32_in(payload, 4 * k)
    }
}

/// Decodes `n` values of type `t` from `payload` (which holds exactly that many).
fn decode(payload: &[u8], t: DataType, default_real: usize, big: bool) -> Values {
    macro_rules! each {
        ($ty:ty, $n:literal) => {
            payload
                .chunks_exact($n)
                .map(|c| {
                    let b: [u8; $n] = c.try_into().expect("exact chunk");
                    if big {
                        <$ty>::from_be_bytes(b)
                    } else {
                        <$ty>::from_le_bytes(b)
                    }
                })
                .collect()
        };
    }
    match (t, t.size(default_real)) {
        (DataType::Int1, _) => Values::Int1(payload.iter().map(|&b| b as i8).collect()),
        (DataType::Int2, _) => Values::Int2(each!(i16, 2)),
        (DataType::DefaultInt | DataType::Int4, _) => Values::Int4(each!(i32, 4)),
        (DataType::Int8, _) => Values::Int8(each!(i64, 8)),
        (_, 4) => Values::Real4(each!(f32, 4)),
        _ => Values::Real8(each!(f64, 8)),
    }
}

fn tags(payload: &[u8]) -> Vec<String> {
    payload
        .chunks_exact(TAG_LEN)
        .map(|c| String::from_utf8_lossy(c).trim().to_string())
        .collect()
}

impl Dump {
    /// Reads a dump file.
    pub fn read(path: &Path) -> Result<Dump, DumpError> {
        let error = |message: String| DumpError {
            path: path.to_path_buf(),
            offset: 0,
            message,
        };
        // A dump is read whole: a device or a pipe (/dev/zero) would never end.
        let meta = std::fs::metadata(path).map_err(|e| error(format!("cannot read: {e}")))?;
        if !meta.is_file() {
            return Err(error(
                "not a regular file (a device, pipe or folder): a dump is read whole from a file"
                    .into(),
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| error(format!("cannot read: {e}")))?;
        Dump::parse(path, &bytes)
    }

    /// Parses the bytes of a dump; `path` is used in messages only.
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<Dump, DumpError> {
        // The byte order: the first record is 24 (full) or 20 (small) bytes long and starts with
        // 60769.
        let probe = |big: bool| {
            let r = Reader::new(path, bytes, big);
            matches!(r.u32_at(0), Some(20 | 24)) && r.u32_at(4) == Some(MAGIC_INT1 as u32)
        };
        let big_endian = if probe(false) {
            false
        } else if probe(true) {
            true
        } else {
            return Err(DumpError {
                path: path.to_path_buf(),
                offset: 0,
                message: format!(
                    "not a PHANTOM dump: expected a first record of 20 or 24 bytes starting with {MAGIC_INT1} (either byte order)"
                ),
            });
        };
        let mut r = Reader::new(path, bytes, big_endian);
        let magic = r.record("the format check")?;
        let default_real = magic.len() - 16;
        let ints = [
            r.int_in(magic, 0),
            r.int_in(&magic[4 + default_real..], 0),
            r.int_in(&magic[8 + default_real..], 0),
            r.int_in(&magic[12 + default_real..], 0),
        ];
        let real = match default_real {
            8 => {
                let b: [u8; 8] = magic[4..12].try_into().expect("8 bytes");
                if big_endian {
                    f64::from_be_bytes(b)
                } else {
                    f64::from_le_bytes(b)
                }
            }
            _ => {
                let b: [u8; 4] = magic[4..8].try_into().expect("4 bytes");
                (if big_endian {
                    f32::from_be_bytes(b)
                } else {
                    f32::from_le_bytes(b)
                }) as f64
            }
        };
        if ints[1] != MAGIC_INT2 || ints[3] != MAGIC_INT3 || real != MAGIC_INT2 as f64 {
            return Err(r.fail(
                4,
                format!(
                    "format check failed: expected ({MAGIC_INT1}, {MAGIC_INT2}.0, {MAGIC_INT2}, iversion, {MAGIC_INT3}), found ({}, {real}, {}, {}, {})",
                    ints[0], ints[1], ints[2], ints[3]
                ),
            ));
        }
        let id_at = r.rec.pos;
        let id = r.record("the file identifier")?;
        let file_id = String::from_utf8_lossy(id).trim().to_string();
        let full = match file_id.as_bytes().first() {
            Some(b'F') => true,
            Some(b'S') => false,
            _ => {
                return Err(r.fail(
                    id_at,
                    format!("the file identifier '{file_id}' should start with F (full dump) or S (small dump)"),
                ));
            }
        };
        if file_id.as_bytes().get(1) != Some(&b'T') {
            return Err(r.fail(
                id_at,
                format!("the file identifier '{file_id}' is not of a tagged dump (second character T): untagged dumps from before 2017 are not read"),
            ));
        }

        // The header: per data type, a count, the tags, the values.
        let mut header = Vec::new();
        for t in DataType::ALL {
            let what = format!("the header's {} count", t.name(default_real));
            let at = r.rec.pos;
            let count = r.record_of(&what, 1, 4)?;
            let n = r.int_in(count, 0);
            let remaining = bytes.len() - r.rec.pos;
            if n < 0 {
                return Err(r.fail(
                    at,
                    format!("absurd count {n} of {} header values", t.name(default_real)),
                ));
            }
            if (n as usize).saturating_mul(TAG_LEN) > remaining {
                return Err(r.fail(
                    at,
                    format!(
                        "{n} header values of {} need {} bytes of tags alone but only {remaining} \
                         remain: the file is truncated (or the count is wrong)",
                        t.name(default_real),
                        (n as usize).saturating_mul(TAG_LEN)
                    ),
                ));
            }
            let n = n as usize;
            if n == 0 {
                continue;
            }
            let names = tags(r.record_of(&format!("{n} header tags"), n, TAG_LEN)?);
            let size = t.size(default_real);
            let values = decode(
                r.record_of(
                    &format!("{n} header values of {}", t.name(default_real)),
                    n,
                    size,
                )?,
                t,
                default_real,
                big_endian,
            );
            let values: Vec<HeaderValue> = if t.is_real() {
                values.to_f64().into_iter().map(HeaderValue::Real).collect()
            } else {
                values
                    .to_i64()
                    .expect("integer type")
                    .into_iter()
                    .map(HeaderValue::Int)
                    .collect()
            };
            header.extend(names.into_iter().zip(values));
        }

        // The array blocks.
        let at = r.rec.pos;
        let rec = r.record_of("the number of array blocks", 1, 4)?;
        let nblocks = r.int_in(rec, 0);
        if nblocks < 0 || nblocks as usize > MAX_BLOCKS {
            return Err(r.fail(at, format!("absurd number of array blocks {nblocks}")));
        }
        let mut layout = Vec::with_capacity(nblocks as usize);
        for b in 0..nblocks as usize {
            let at = r.rec.pos;
            let rec = r.record_of(&format!("block {} header", b + 1), 1, 8 + 8 * 4)?;
            let len_bytes: [u8; 8] = rec[..8].try_into().expect("8 bytes");
            let length = if big_endian {
                i64::from_be_bytes(len_bytes)
            } else {
                i64::from_le_bytes(len_bytes)
            };
            let counts: Vec<i32> = (0..8).map(|k| r.int_in(&rec[8..], k)).collect();
            // Every particle of a block takes at least a byte of the file.
            if length < 0 || length as u64 > bytes.len() as u64 || counts.iter().any(|&c| c < 0) {
                return Err(r.fail(
                    at,
                    format!(
                        "block {} header: absurd length {length} or array counts {counts:?} for a file of {} bytes",
                        b + 1,
                        bytes.len()
                    ),
                ));
            }
            layout.push((length as u64, counts));
        }
        let mut blocks = Vec::with_capacity(layout.len());
        for (b, (length, counts)) in layout.iter().enumerate() {
            let mut block = Block {
                length: 0,
                arrays: Vec::new(),
            };
            for (t, &count) in DataType::ALL.iter().zip(counts) {
                for _ in 0..count {
                    let tag_at = r.rec.pos;
                    let tag_rec =
                        r.record_of(&format!("an array tag of block {}", b + 1), 1, TAG_LEN)?;
                    let tag = tags(tag_rec).remove(0);
                    let size = t.size(default_real) as u64;
                    let remaining = (bytes.len() - r.rec.pos) as u64;
                    if length.saturating_mul(size) > remaining {
                        return Err(r.fail(
                            tag_at,
                            format!(
                                "array '{tag}' of block {}: {length} values of {} need {} bytes but only {remaining} remain: the file is truncated",
                                b + 1,
                                t.name(default_real),
                                length.saturating_mul(size)
                            ),
                        ));
                    }
                    let payload = r.record_of(
                        &format!(
                            "array '{tag}' ({length} values of {})",
                            t.name(default_real)
                        ),
                        *length as usize,
                        size as usize,
                    )?;
                    block.arrays.push(Array {
                        tag,
                        values: decode(payload, *t, default_real, big_endian),
                    });
                }
            }
            block.length = *length as usize;
            blocks.push(block);
        }
        Ok(Dump {
            path: path.to_path_buf(),
            file_id,
            full,
            big_endian,
            default_real,
            header,
            blocks,
        })
    }

    /// The first header value called `tag`.
    pub fn get(&self, tag: &str) -> Option<HeaderValue> {
        self.header.iter().find(|(t, _)| t == tag).map(|(_, v)| *v)
    }

    /// Every header value called `tag`, in order (one per particle type for `npartoftype`).
    pub fn all(&self, tag: &str) -> Vec<HeaderValue> {
        self.header
            .iter()
            .filter(|(t, _)| t == tag)
            .map(|(_, v)| *v)
            .collect()
    }

    fn fail(&self, message: String) -> DumpError {
        DumpError {
            path: self.path.clone(),
            offset: 0,
            message,
        }
    }

    /// A real header value (integers are widened).
    pub fn real(&self, tag: &str) -> Result<f64, DumpError> {
        match self.get(tag) {
            Some(HeaderValue::Real(x)) => Ok(x),
            Some(HeaderValue::Int(i)) => Ok(i as f64),
            None => Err(self.fail(format!("the header has no '{tag}'"))),
        }
    }

    pub fn time(&self) -> Result<f64, DumpError> {
        self.real("time")
    }

    /// (udist, umass, utime) in cgs; 1 where the header has none.
    pub fn units(&self) -> (f64, f64, f64) {
        let u = |t: &str| self.real(t).unwrap_or(1.0);
        (u("udist"), u("umass"), u("utime"))
    }

    /// Particles of each type (from the int*8 copy of the header where present).
    pub fn npartoftype(&self) -> Vec<i64> {
        // The integer header appears twice (int32 and int*8); take the int*8 copy if its count
        // matches, else the first.
        let all: Vec<i64> = self
            .all("npartoftype")
            .into_iter()
            .filter_map(|v| match v {
                HeaderValue::Int(i) => Some(i),
                HeaderValue::Real(_) => None,
            })
            .collect();
        let ntypes = match self.get("ntypes") {
            Some(HeaderValue::Int(n)) if n > 0 && (n as usize) <= all.len() => n as usize,
            _ => all.len(),
        };
        if all.len() >= 2 * ntypes {
            all[ntypes..2 * ntypes].to_vec()
        } else {
            all[..ntypes.min(all.len())].to_vec()
        }
    }

    /// The particle mass of each type.
    pub fn massoftype(&self) -> Vec<f64> {
        self.all("massoftype")
            .into_iter()
            .map(|v| match v {
                HeaderValue::Real(x) => x,
                HeaderValue::Int(i) => i as f64,
            })
            .collect()
    }

    /// The particle block (block 1).
    pub fn particles(&self) -> Result<&Block, DumpError> {
        self.blocks
            .first()
            .ok_or_else(|| self.fail("the dump has no particle block".into()))
    }

    /// A particle array widened to f64, by tag.
    pub fn array(&self, tag: &str) -> Result<Vec<f64>, DumpError> {
        let block = self.particles()?;
        block.get(tag).map(Values::to_f64).ok_or_else(|| {
            self.fail(format!(
                "no particle array '{tag}' (the dump has: {})",
                block
                    .arrays
                    .iter()
                    .map(|a| a.tag.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
    }

    /// Each particle's type (`itype`, 1-based); all gas when the dump has no `itype` array.
    pub fn itype(&self) -> Result<Vec<i64>, DumpError> {
        let block = self.particles()?;
        match block.get("itype") {
            Some(v) => v
                .to_i64()
                .ok_or_else(|| self.fail("'itype' is stored as reals".into())),
            None => Ok(vec![1; block.length]),
        }
    }

    /// Each particle's mass, from `massoftype` of its type.
    pub fn masses(&self) -> Result<Vec<f64>, DumpError> {
        let mass = self.massoftype();
        self.itype()?
            .into_iter()
            .enumerate()
            .map(|(i, t)| {
                usize::try_from(t - 1)
                    .ok()
                    .and_then(|k| mass.get(k).copied())
                    .ok_or_else(|| {
                        self.fail(format!(
                            "particle {} has type {t}, but the header has masses for {} types",
                            i + 1,
                            mass.len()
                        ))
                    })
            })
            .collect()
    }

    /// Density from h and the mass, ρ = m (hfact/h)³, as SPLASH computes it (dumps do not store
    /// it). Particles with h ≤ 0 (dead or accreted) get 0.
    pub fn densities(&self) -> Result<Vec<f64>, DumpError> {
        let hfact = self.real("hfact")?;
        let h = self.array("h")?;
        let m = self.masses()?;
        Ok(h.iter()
            .zip(&m)
            .map(|(&h, &m)| {
                if h > 0.0 {
                    m * (hfact / h).powi(3)
                } else {
                    0.0
                }
            })
            .collect())
    }
}
