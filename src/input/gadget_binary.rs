//! Gadget's binary snapshots, SnapFormat 1 and 2 (Springel 2005, Gadget-2's user guide §6):
//! Fortran records in either byte order. Format 1 is a fixed order of unnamed blocks — the
//! 256-byte header, POS, VEL, ID, MASS (for the types the header's mass table leaves at 0), then
//! the gas's U, RHO and HSML where written; format 2 puts an 8-byte record naming each block
//! ("HEAD", "POS ", …) before it. Positions and the other reals are single or double precision
//! (told from a block's size), IDs 32 or 64 bits. A snapshot split over files NAME.0, NAME.1, …
//! (`num_files` in the header) is read whole. The smoothing length is the kernel's support
//! radius, as in Gadget's HDF5 files.

use super::gadget_hdf5::{Code, Header, Particles};
use super::records::{Records, read_file};
use std::path::{Path, PathBuf};

/// The format of a file that starts like a Gadget binary snapshot, if it does: 1 or 2, and its
/// byte order (big-endian true).
pub fn sniff(bytes: &[u8]) -> Option<(u8, bool)> {
    let first: [u8; 4] = bytes.get(..4)?.try_into().ok()?;
    for big in [false, true] {
        let v = if big {
            u32::from_be_bytes(first)
        } else {
            u32::from_le_bytes(first)
        };
        if v == 256 {
            return Some((1, big));
        }
        if v == 8 && bytes.get(4..8) == Some(b"HEAD") {
            return Some((2, big));
        }
    }
    None
}

/// The 256-byte header's fields.
struct RawHeader {
    npart: [u64; 6],
    mass: [f64; 6],
    time: f64,
    redshift: f64,
    total: [u64; 6],
    num_files: i32,
    box_size: f64,
    omega0: f64,
    hubble: f64,
}

fn parse_header(r: &Records, h: &[u8], at: usize) -> Result<RawHeader, String> {
    if h.len() != 256 {
        return Err(r.fail(
            at,
            format!("the header record holds {} bytes, expected 256", h.len()),
        ));
    }
    let mut npart = [0u64; 6];
    let mut total = [0u64; 6];
    for t in 0..6 {
        let n = r.i32_in(h, 4 * t);
        if n < 0 {
            return Err(r.fail(
                at + 4 + 4 * t,
                format!("npart[{t}] = {n}: expected a count"),
            ));
        }
        npart[t] = n as u64;
        // npartTotal (unsigned) at 96, its high words at 168.
        total[t] = u64::from(r.u32_in(h, 96 + 4 * t)) + (u64::from(r.u32_in(h, 168 + 4 * t)) << 32);
    }
    let mass: [f64; 6] = std::array::from_fn(|t| r.f64_in(h, 24 + 8 * t));
    Ok(RawHeader {
        npart,
        mass,
        time: r.f64_in(h, 72),
        redshift: r.f64_in(h, 80),
        total,
        num_files: r.i32_in(h, 124),
        box_size: r.f64_in(h, 128),
        omega0: r.f64_in(h, 136),
        hubble: r.f64_in(h, 152),
    })
}

/// The blocks of one file by name (format 2's labels; format 1's in Gadget-2's order), with the
/// offset of each for messages.
/// A block: its name, the offset of its record, its payload.
type Block<'a> = (String, usize, &'a [u8]);

fn blocks<'a>(r: &mut Records<'a>, format: u8) -> Result<Vec<Block<'a>>, String> {
    let mut out = Vec::new();
    // Format 1 has no labels: Gadget-2 writes a MASS block only when some type that has
    // particles has no mass in the table, and the gas's blocks come after it.
    let mut order = vec!["HEAD", "POS", "VEL", "ID", "MASS", "U", "RHO", "HSML"];
    let mut k = 0;
    while !r.at_end() {
        let name = if format == 2 {
            let at = r.pos;
            let label = r.record("a block label").map_err(|e| r.text(e))?;
            if label.len() != 8 {
                return Err(r.fail(
                    at,
                    format!("a block label of {} bytes, expected 8", label.len()),
                ));
            }
            String::from_utf8_lossy(&label[..4]).trim().to_string()
        } else {
            order
                .get(k)
                .map_or_else(|| format!("block{k}"), |s| s.to_string())
        };
        let at = r.pos;
        let payload = r.record(&format!("block {name}")).map_err(|e| r.text(e))?;
        if format == 1 && k == 0 && payload.len() >= 72 {
            let mass_block = (0..6)
                .any(|t| r.u32_in(payload, 4 * t) > 0 && r.f64_in(payload, 24 + 8 * t) == 0.0);
            if !mass_block {
                order.retain(|n| *n != "MASS");
            }
        }
        out.push((name, at, payload));
        k += 1;
    }
    Ok(out)
}

/// Reads a Gadget binary snapshot (any of its files): the header and the particles of each type.
pub fn read(path: &Path) -> Result<(Header, Vec<Particles>), String> {
    let first = read_file(path)?;
    let (format, big) =
        sniff(&first).ok_or_else(|| format!("{}: not a Gadget binary snapshot", path.display()))?;
    let mut r = Records::new(path, &first, big);
    if format == 2 {
        r.record("the HEAD label").map_err(|e| r.text(e))?;
    }
    let at = r.pos;
    let head = r.record("the header").map_err(|e| r.text(e))?;
    let raw = parse_header(&r, head, at)?;
    if !(1..=100_000).contains(&raw.num_files) {
        return Err(r.fail(
            at + 4 + 124,
            format!("num_files = {}: expected a count", raw.num_files),
        ));
    }
    let files = super::multi_file_parts(path, raw.num_files as usize)?;
    let table_mass = raw.mass;
    if let Some(t) = (0..6).find(|&t| !(table_mass[t] >= 0.0 && table_mass[t].is_finite())) {
        return Err(r.fail(
            at + 4 + 24 + 8 * t,
            format!("mass[{t}] = {}", table_mass[t]),
        ));
    }
    let total_claimed: f64 = raw.total.iter().map(|&n| n as f64).sum();
    crate::memory::check_particles(
        total_claimed,
        &format!("{}'s header", path.display()),
        crate::memory::available_bytes(),
    )?;
    let mut types: Vec<Particles> = vec![Particles::default(); 6];
    for file in &files {
        let owned;
        let bytes: &[u8] = if file == path {
            &first
        } else {
            owned = read_file(file)?;
            &owned
        };
        let mut r = Records::new(file, bytes, big);
        read_part(&mut r, format, &table_mass, &mut types)?;
    }
    for (t, p) in types.iter().enumerate() {
        if p.pos.len() as u64 != raw.total[t] && raw.total[t] > 0 {
            return Err(format!(
                "{}: the files hold {} particles of type {t}, the header's total is {}",
                path.display(),
                p.pos.len(),
                raw.total[t]
            ));
        }
    }
    let cosmological = raw.redshift > 0.0 && raw.omega0 > 0.0;
    let header = Header {
        code: Code::Gadget,
        total: types.iter().map(|p| p.pos.len() as u64).collect(),
        mass_table: table_mass.to_vec(),
        time: raw.time,
        redshift: raw.redshift,
        box_size: [raw.box_size; 3],
        dimension: 3,
        files,
        units: None,
        cosmological,
        hubble: (raw.hubble > 0.0).then_some(raw.hubble),
        kernel: None,
        kernel_gamma: None,
        kernel_id: None,
    };
    Ok((header, types))
}

/// One file's blocks into the types' particles.
fn read_part(
    r: &mut Records,
    format: u8,
    table_mass: &[f64; 6],
    types: &mut [Particles],
) -> Result<(), String> {
    let list = blocks(r, format)?;
    let find = |name: &str| list.iter().find(|(n, ..)| n == name);
    let (_, head_at, head) = find("HEAD").ok_or_else(|| r.fail(0, "no header block"))?;
    let h = parse_header(r, head, *head_at)?;
    let n: u64 = h.npart.iter().sum();
    let n_usize = usize::try_from(n).map_err(|_| r.fail(*head_at, "an absurd particle count"))?;
    let gas = h.npart[0] as usize;
    let variable: usize = (0..6)
        .filter(|&t| table_mass[t] == 0.0)
        .map(|t| h.npart[t] as usize)
        .sum();
    // A block of `count` items of `width` reals: its precision from its size.
    let reals = |name: &str,
                 count: usize,
                 width: usize,
                 required: bool|
     -> Result<Option<Vec<f64>>, String> {
        let Some((_, at, payload)) = find(name) else {
            return if required {
                Err(r.fail(r.bytes.len(), format!("no {name} block")))
            } else {
                Ok(None)
            };
        };
        let items = count * width;
        match payload.len() {
            l if l == 4 * items => Ok(Some(r.reals(payload, 4))),
            l if l == 8 * items => Ok(Some(r.reals(payload, 8))),
            l => Err(r.fail(
                *at,
                format!(
                    "the {name} block holds {l} bytes, expected {items} reals of 4 or 8 bytes \
                     ({count} particles)"
                ),
            )),
        }
    };
    let pos = reals("POS", n_usize, 3, true)?.expect("required");
    let vel = reals("VEL", n_usize, 3, false)?;
    let ids = match find("ID") {
        Some((_, at, payload)) => match payload.len() {
            l if l == 4 * n_usize => Some(r.ids(payload, 4)),
            l if l == 8 * n_usize => Some(r.ids(payload, 8)),
            l => {
                return Err(r.fail(
                    *at,
                    format!("the ID block holds {l} bytes for {n} particles"),
                ));
            }
        },
        None => None,
    };
    let masses = if variable > 0 {
        reals("MASS", variable, 1, true)?
    } else {
        None
    };
    let gas_field = |name: &str| -> Result<Option<Vec<f64>>, String> {
        if gas == 0 {
            Ok(None)
        } else {
            reals(name, gas, 1, false)
        }
    };
    let (u, rho, hsml) = (gas_field("U")?, gas_field("RHO")?, gas_field("HSML")?);
    let (mut start, mut mass_at) = (0usize, 0usize);
    for t in 0..6 {
        let count = h.npart[t] as usize;
        if count == 0 {
            continue;
        }
        let p = &mut types[t];
        p.pos
            .extend((start..start + count).map(|i| [pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]]));
        let v3 = vel.as_ref().map(|v| {
            (start..start + count)
                .map(|i| [v[3 * i], v[3 * i + 1], v[3 * i + 2]])
                .collect::<Vec<_>>()
        });
        extend(&mut p.vel, v3);
        extend(
            &mut p.id,
            ids.as_ref().map(|v| v[start..start + count].to_vec()),
        );
        if table_mass[t] > 0.0 {
            p.m.extend(std::iter::repeat_n(table_mass[t], count));
        } else {
            let m = masses.as_ref().expect("read where any type needs it");
            p.m.extend(&m[mass_at..mass_at + count]);
            mass_at += count;
        }
        if t == 0 {
            extend(&mut p.u, u.clone());
            extend(&mut p.rho, rho.clone());
            extend(&mut p.h, hsml.clone());
        }
        start += count;
    }
    Ok(())
}

fn extend<T>(into: &mut Option<Vec<T>>, more: Option<Vec<T>>) {
    match (into.as_mut(), more) {
        (Some(a), Some(b)) => a.extend(b),
        (None, Some(b)) => *into = Some(b),
        _ => {}
    }
}

/// The first part of the multi-file binary snapshot `path` belongs to (grouping its files).
pub fn snapshot_key(path: &Path) -> Option<PathBuf> {
    use std::io::Read;
    let mut head = vec![0u8; 4 + 256 + 8 + 8];
    std::fs::File::open(path).ok()?.read_exact(&mut head).ok()?;
    let (format, big) = sniff(&head)?;
    let offset = if format == 2 { 16 } else { 0 };
    let r = Records::new(path, &head, big);
    let num_files = r.i32_in(&head, offset + 4 + 124);
    if num_files <= 1 || num_files > 100_000 {
        return None;
    }
    super::multi_file_parts(path, num_files as usize)
        .ok()?
        .into_iter()
        .next()
}
