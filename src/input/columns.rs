//! Particles as named columns, as SPLASH and sarracen take them: CSV or whitespace-separated text
//! with a header line naming the columns (`x y z m h …`, optionally after `#`), or a NumPy `.npy`
//! structured array whose fields are the columns, or a `.npz` archive of them (`np.savez`: one 1D
//! array per column, named by its key, or structured arrays whose fields are columns). Every
//! value is checked as it is read; a bad one is named by its line and column (text) or its field
//! (npy), and a damaged archive by its member.

use super::records::read_file;
use std::path::Path;

/// Columns of equal length, by name (as written).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Columns {
    pub names: Vec<String>,
    pub values: Vec<Vec<f64>>,
}

/// The most columns a file may name (bounds what a damaged header can claim).
const MAX_COLUMNS: usize = 256;

impl Columns {
    /// The column called any of `names` (case-insensitive).
    pub fn get(&self, names: &[&str]) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| names.iter().any(|w| n.eq_ignore_ascii_case(w)))
            .map(|k| self.values[k].as_slice())
    }

    pub fn rows(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }
}

/// True for a `.npy` file (its magic bytes).
pub fn is_npy(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x93NUMPY")
}

/// True for text whose first non-blank, non-comment-only line names columns including x.
pub fn is_text_table(head: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(&head[..head.len().min(4096)])
        .or_else(|e| std::str::from_utf8(&head[..e.valid_up_to()]))
    else {
        return false;
    };
    header_line(text).is_some_and(|names| names.iter().any(|n| n.eq_ignore_ascii_case("x")))
}

/// The column names of the first line that has any (`# x y z` or `x,y,z`), if it is not a
/// line of numbers.
fn header_line(text: &str) -> Option<Vec<String>> {
    let line = text
        .lines()
        .map(|l| l.trim())
        .find(|l| !l.is_empty() && l.trim_start_matches('#').trim() != "")?;
    let line = line.trim_start_matches('#').trim();
    let names = split(line);
    (!names.is_empty() && names.iter().all(|n| n.parse::<f64>().is_err())).then(|| {
        names
            .into_iter()
            .map(|n| n.trim_matches('"').to_string())
            .collect()
    })
}

fn split(line: &str) -> Vec<&str> {
    if line.contains(',') {
        line.split(',').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Reads a CSV or whitespace-separated table with a header line.
pub fn read_text(path: &Path) -> Result<Columns, String> {
    let bytes = read_file(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        format!(
            "{}: not text (byte {} is not UTF-8)",
            path.display(),
            e.valid_up_to()
        )
    })?;
    let names = header_line(text).ok_or_else(|| {
        format!(
            "{}: no header line naming the columns (x y z m h …)",
            path.display()
        )
    })?;
    if names.len() > MAX_COLUMNS {
        return Err(format!(
            "{}: {} columns, more than {MAX_COLUMNS}",
            path.display(),
            names.len()
        ));
    }
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut past_header = false;
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields = split(line);
        if !past_header {
            past_header = true;
            if fields.iter().all(|f| f.parse::<f64>().is_err()) {
                continue;
            }
        }
        if fields.len() != names.len() {
            return Err(format!(
                "{}: line {}: {} values for the {} columns",
                path.display(),
                k + 1,
                fields.len(),
                names.len()
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                format!(
                    "{}: line {}, column {} ({}): '{f}' is not a number",
                    path.display(),
                    k + 1,
                    c + 1,
                    names[c]
                )
            })?;
            values[c].push(v);
        }
    }
    Ok(Columns { names, values })
}

/// True for a `.npz` file: a zip archive (its local-file magic) whose first member is a `.npy`.
pub fn is_npz(head: &[u8]) -> bool {
    if !head.starts_with(b"PK\x03\x04") || head.len() < 30 {
        return false;
    }
    let name_len = u16::from_le_bytes([head[26], head[27]]) as usize;
    head.get(30..30 + name_len)
        .is_some_and(|name| name.ends_with(b".npy"))
}

/// Reads a `.npy` structured array (little- or big-endian reals and integers of 1–8 bytes per
/// field; no nested or object fields), or a plain 2D array of reals with `names` for its columns.
pub fn read_npy(path: &Path) -> Result<Columns, String> {
    let bytes = read_file(path)?;
    parse_npy(&bytes, None, &|m| format!("{}: {m}", path.display()))
}

/// Reads a `.npz` archive (stored or deflated, as `np.savez` and `np.savez_compressed` write
/// it): its members' columns together — a 1D array is the column named by its key, a structured
/// or 2D array gives its own — all of one length. Each member's size is checked against the
/// memory available before it is inflated, and against what inflating it gave.
pub fn read_npz(path: &Path) -> Result<Columns, String> {
    use std::io::Read;
    let file =
        std::fs::File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let mut archive = zip::ZipArchive::new(file)
        .map_err(|e| format!("{}: not a readable .npz (zip) archive: {e}", path.display()))?;
    let free = crate::memory::available_bytes();
    let mut all = Columns::default();
    let mut held = 0.0;
    for k in 0..archive.len() {
        let mut member = archive
            .by_index(k)
            .map_err(|e| format!("{}: member {k}: {e}", path.display()))?;
        let name = member
            .name()
            .map_err(|e| format!("{}: member {k}: {e}", path.display()))?
            .to_string();
        let fail = |m: String| format!("{} member {name}: {m}", path.display());
        let Some(key) = name.strip_suffix(".npy") else {
            return Err(fail("not a .npy array".into()));
        };
        let size = member.size();
        if free.is_some_and(|f| size as f64 > 0.5 * f) || size > isize::MAX as u64 {
            return Err(fail(format!(
                "{:.2} GB inflated, more than half the memory available",
                size as f64 / 1e9
            )));
        }
        // What the archive claims is not reserved up front beyond 64 MiB: the read grows it.
        let mut bytes = Vec::with_capacity((size as usize).min(64 << 20));
        member
            .by_ref()
            .take(size + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| fail(format!("cannot inflate: {e}")))?;
        if bytes.len() as u64 != size {
            return Err(fail(format!(
                "{} bytes inflated, the archive says {size}",
                bytes.len()
            )));
        }
        let cols = parse_npy(&bytes, Some(key), &fail)?;
        drop(bytes);
        held += cols
            .values
            .iter()
            .map(|v| 8.0 * v.len() as f64)
            .sum::<f64>();
        if free.is_some_and(|f| held > 0.5 * f) {
            return Err(fail(format!(
                "the archive's columns so far are {:.2} GB as reals, more than half the memory \
                 available",
                held / 1e9
            )));
        }
        for (n, v) in cols.names.into_iter().zip(cols.values) {
            if all.names.iter().any(|m| m.eq_ignore_ascii_case(&n)) {
                return Err(fail(format!("column '{n}' is given twice")));
            }
            if let Some(rows) = all.values.first().map(Vec::len)
                && rows != v.len()
            {
                return Err(fail(format!(
                    "{} rows of {n}, the earlier columns have {rows}",
                    v.len()
                )));
            }
            all.names.push(n);
            all.values.push(v);
        }
    }
    if all.names.is_empty() {
        return Err(format!("{}: an empty .npz archive", path.display()));
    }
    Ok(all)
}

/// A `.npy` file's columns from its bytes; `key` names a 1D array's one column (in `.npz`
/// archives, where each column can be its own array).
fn parse_npy(
    bytes: &[u8],
    key: Option<&str>,
    fail: &dyn Fn(String) -> String,
) -> Result<Columns, String> {
    if !is_npy(bytes) || bytes.len() < 10 {
        return Err(fail("not a .npy file".into()));
    }
    let (header_len, start): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(fail("truncated header".into()));
            }
            let len = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
            (len as usize, 12)
        }
        v => return Err(fail(format!("format version {v} is not known"))),
    };
    let end = start
        .checked_add(header_len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| {
            fail(format!(
                "the header claims {header_len} bytes, past the file's end"
            ))
        })?;
    let header = std::str::from_utf8(&bytes[start..end])
        .map_err(|_| fail("the header is not text".into()))?;
    let descr =
        header_value(header, "descr").ok_or_else(|| fail("no 'descr' in the header".into()))?;
    if header_value(header, "fortran_order").is_some_and(|v| v.trim() == "True") {
        return Err(fail(
            "Fortran-ordered arrays are not read: save it in C order".into(),
        ));
    }
    let shape_text =
        header_value(header, "shape").ok_or_else(|| fail("no 'shape' in the header".into()))?;
    let shape: Vec<usize> = shape_text
        .trim()
        .trim_start_matches('(')
        .trim_end_matches(')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse()
                .map_err(|_| fail(format!("shape {shape_text}: '{s}' is not a length")))
        })
        .collect::<Result<_, _>>()?;
    // The fields: a structured array's (name, type) pairs, or one type for a 2D array.
    let fields: Vec<(String, String)> = if descr.trim_start().starts_with('[') {
        parse_fields(descr).ok_or_else(|| fail(format!("cannot read the fields of {descr}")))?
    } else {
        let t = descr.trim().trim_matches('\'').to_string();
        match (shape.as_slice(), key) {
            ([_], Some(key)) => vec![(key.to_string(), t.clone())],
            ([_, cols], _) if *cols <= MAX_COLUMNS => ["x", "y", "z", "m", "h"]
                .iter()
                .take(*cols)
                .map(|n| (n.to_string(), t.clone()))
                .chain((5..*cols).map(|k| (format!("column{k}"), t.clone())))
                .collect(),
            _ => {
                return Err(fail(format!(
                    "a plain array of shape {shape:?}: expected N × (3 to 5) columns x y z m h, or a \
                     structured array with named fields (or, in a .npz, one column of N)"
                )));
            }
        }
    };
    if fields.is_empty() || fields.len() > MAX_COLUMNS {
        return Err(fail(format!("{} fields", fields.len())));
    }
    let rows = *shape.first().ok_or_else(|| fail("an empty shape".into()))?;
    let mut sizes = Vec::new();
    for (name, t) in &fields {
        let size: usize = t
            .get(2..)
            .and_then(|s| s.parse().ok())
            .filter(|s| [1, 2, 4, 8].contains(s))
            .ok_or_else(|| {
                fail(format!(
                    "field {name}: type '{t}' is not a number type of 1 to 8 bytes"
                ))
            })?;
        if !matches!(t.as_bytes().get(1), Some(b'f' | b'i' | b'u'))
            || (t.as_bytes()[1] == b'f' && size < 4)
        {
            return Err(fail(format!(
                "field {name}: type '{t}' is not a real or an integer"
            )));
        }
        sizes.push(size);
    }
    let row: usize = sizes.iter().sum();
    let need = rows
        .checked_mul(row)
        .ok_or_else(|| fail(format!("{rows} rows overflow")))?;
    let data = &bytes[end..];
    if data.len() != need {
        return Err(fail(format!(
            "{} bytes of data for {rows} rows of {row} bytes ({need} expected)",
            data.len()
        )));
    }
    // Every value becomes an f64: 8 bytes each, up to 8 times its size in the file.
    let decoded = (rows as f64) * fields.len() as f64 * 8.0;
    if let Some(free) = crate::memory::available_bytes()
        && decoded > 0.5 * free
    {
        return Err(fail(format!(
            "{rows} rows of {} columns are {:.2} GB as reals, more than half the memory \
             available ({:.2} GB)",
            fields.len(),
            decoded / 1e9,
            free / 1e9
        )));
    }
    let mut values: Vec<Vec<f64>> = vec![Vec::with_capacity(rows); fields.len()];
    let mut at = 0;
    for _ in 0..rows {
        for (c, ((_, t), &size)) in fields.iter().zip(&sizes).enumerate() {
            values[c].push(decode(&data[at..at + size], t));
            at += size;
        }
    }
    Ok(Columns {
        names: fields.into_iter().map(|(n, _)| n).collect(),
        values,
    })
}

/// The text of `key`'s value in a header dict (`{'descr': …, 'shape': (…), }`).
fn header_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))? + key.len() + 2;
    let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
    // Up to the comma that closes the value at depth 0.
    let mut depth = 0i32;
    let mut quoted = false;
    for (k, ch) in rest.char_indices() {
        match ch {
            '\'' => quoted = !quoted,
            '[' | '(' if !quoted => depth += 1,
            ']' | ')' if !quoted => depth -= 1,
            ',' | '}' if !quoted && depth == 0 => return Some(&rest[..k]),
            _ => {}
        }
    }
    None
}

/// `[('x', '<f8'), ('m', '<f4')]` → [("x", "<f8"), ("m", "<f4")].
fn parse_fields(descr: &str) -> Option<Vec<(String, String)>> {
    let inner = descr.trim().strip_prefix('[')?.strip_suffix(']')?;
    let mut out = Vec::new();
    for part in inner.split(')') {
        let part = part.trim().trim_start_matches(',').trim();
        if part.is_empty() {
            continue;
        }
        let part = part.strip_prefix('(')?;
        let quoted: Vec<&str> = part.split('\'').collect();
        // ['', name, ', ', type, ''] (a third element, a sub-shape, is refused).
        if quoted.len() != 5 || !quoted[4].trim().is_empty() {
            return None;
        }
        out.push((quoted[1].to_string(), quoted[3].to_string()));
    }
    Some(out)
}

fn decode(b: &[u8], t: &str) -> f64 {
    let big = t.starts_with('>');
    macro_rules! num {
        ($ty:ty, $n:literal) => {{
            let a: [u8; $n] = b.try_into().expect("sized above");
            (if big {
                <$ty>::from_be_bytes(a)
            } else {
                <$ty>::from_le_bytes(a)
            }) as f64
        }};
    }
    match (t.as_bytes()[1], b.len()) {
        (b'f', 4) => num!(f32, 4),
        (b'f', _) => num!(f64, 8),
        (b'i', 1) => b[0] as i8 as f64,
        (b'i', 2) => num!(i16, 2),
        (b'i', 4) => num!(i32, 4),
        (b'i', _) => num!(i64, 8),
        (_, 1) => b[0] as f64,
        (_, 2) => num!(u16, 2),
        (_, 4) => num!(u32, 4),
        (_, _) => num!(u64, 8),
    }
}
