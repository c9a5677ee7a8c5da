//! Tipsy snapshots (Gasoline, ChaNGa, PKDGRAV): a header (time as a double, then the counts
//! nbodies, ndim, nsph, ndark, nstar, and in most files 4 bytes of padding), then the gas, dark
//! and star particles as 32-bit reals — gas: mass, pos[3], vel[3], rho, temp, hsmooth, metals,
//! phi; dark: mass, pos[3], vel[3], eps, phi; star: mass, pos[3], vel[3], metals, tform, eps,
//! phi. Big-endian (XDR, the standard) or the machine's order, told from which one makes the
//! counts add up to the file's size. The gas's `hsmooth` is the gravitational softening in
//! Gasoline and ChaNGa, not the SPH smoothing length (that goes to an auxiliary file), so the
//! smoothing lengths are found from the neighbours.

use super::gadget_hdf5::{Code, Header, Particles};
use super::records::read_file;
use std::path::Path;

const GAS: usize = 12;
const DARK: usize = 9;
const STAR: usize = 11;

/// The layout of a tipsy file: byte order, header size, the three counts.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layout {
    big: bool,
    header: usize,
    counts: [usize; 3],
}

/// The layout a file of `len` bytes starting with `head` (28 bytes at least) has, if any.
fn layout(head: &[u8], len: u64) -> Option<Layout> {
    let bytes = head;
    for big in [true, false] {
        let int = |at: usize| -> Option<i64> {
            let b: [u8; 4] = bytes.get(at..at + 4)?.try_into().ok()?;
            Some(i64::from(if big {
                i32::from_be_bytes(b)
            } else {
                i32::from_le_bytes(b)
            }))
        };
        let (n, ndim, nsph, ndark, nstar) = (int(8)?, int(12)?, int(16)?, int(20)?, int(24)?);
        if !(1..=3).contains(&ndim)
            || nsph < 0
            || ndark < 0
            || nstar < 0
            || n != nsph + ndark + nstar
        {
            continue;
        }
        let body = 4
            * (GAS as u64 * nsph as u64 + DARK as u64 * ndark as u64 + STAR as u64 * nstar as u64);
        for header in [32u64, 28] {
            if header + body == len {
                return Some(Layout {
                    big,
                    header: header as usize,
                    counts: [nsph as usize, ndark as usize, nstar as usize],
                });
            }
        }
    }
    None
}

/// True for a file of `len` bytes starting with `head` whose header's counts account for its
/// size exactly.
pub fn fits(head: &[u8], len: u64) -> bool {
    head.len() >= 28 && layout(head, len).is_some()
}

/// Reads a tipsy file: the header (types gas, dm, stars) and each type's particles.
pub fn read(path: &Path) -> Result<(Header, Vec<Particles>), String> {
    let bytes = read_file(path)?;
    let l = layout(&bytes, bytes.len() as u64).ok_or_else(|| {
        format!(
            "{}: not a tipsy file (no byte order makes the header's counts fill its {} bytes)",
            path.display(),
            bytes.len()
        )
    })?;
    crate::memory::check_particles(
        l.counts.iter().sum::<usize>() as f64,
        &format!("{}'s header", path.display()),
        crate::memory::available_bytes(),
    )?;
    let time = {
        let b: [u8; 8] = bytes[..8].try_into().expect("8 bytes");
        if l.big {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }
    };
    let real = |at: usize| -> f64 {
        let b: [u8; 4] = bytes[at..at + 4]
            .try_into()
            .expect("inside the checked size");
        f64::from(if l.big {
            f32::from_be_bytes(b)
        } else {
            f32::from_le_bytes(b)
        })
    };
    let mut at = l.header;
    let mut types = Vec::new();
    for (k, width) in [GAS, DARK, STAR].into_iter().enumerate() {
        let n = l.counts[k];
        let mut p = Particles {
            vel: Some(Vec::with_capacity(n)),
            id: Some((0..n as u64).collect()),
            ..Particles::default()
        };
        if k == 0 {
            p.rho = Some(Vec::with_capacity(n));
            p.u = None;
        }
        for _ in 0..n {
            let r = |j: usize| real(at + 4 * j);
            p.m.push(r(0));
            p.pos.push([r(1), r(2), r(3)]);
            p.vel.as_mut().expect("set above").push([r(4), r(5), r(6)]);
            if k == 0 {
                p.rho.as_mut().expect("set above").push(r(7));
            }
            at += 4 * width;
        }
        types.push(p);
    }
    let header = Header {
        code: Code::Tipsy,
        total: l.counts.iter().map(|&n| n as u64).collect(),
        mass_table: vec![0.0; 3],
        time,
        redshift: 0.0,
        box_size: [0.0; 3],
        dimension: 3,
        files: vec![path.to_path_buf()],
        units: None,
        cosmological: false,
        hubble: None,
        kernel: None,
        kernel_gamma: None,
        kernel_id: None,
    };
    Ok((header, types))
}
