//! PHANTOM's HDF5 dumps (`phantom2hdf5`, or PHANTOM built with HDF5 output): `/header` holds the
//! header's values as datasets (`npartoftype`, `massoftype`, `hfact`, `time`, `udist`, …),
//! `/particles` the arrays (`xyz` and `vxyz` as N × 3, `h`, `itype`, `u`, …) and `/sinks` the
//! sink particles (`xyz`, `m`, `h`, …). They are read into the native reader's [`Dump`], so that
//! both go through the same conversion to render data (masses from `massoftype`, ρ = m (hfact/h)³,
//! h ≤ 0 as accreted).

use super::phantom::{Array, Block, Dump, HeaderValue, Values};
use hdf5::types::TypeDescriptor;
use hdf5_metno as hdf5;
use std::path::Path;

/// True for an HDF5 file with PHANTOM's `/header` and `/particles/xyz`.
pub fn is_phantom_hdf5(file: &hdf5::File) -> bool {
    file.link_exists("header") && file.link_exists("particles") && file.link_exists("particles/xyz")
}

fn integer(d: &hdf5::Dataset) -> bool {
    matches!(
        d.dtype().and_then(|t| t.to_descriptor()),
        Ok(TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_) | TypeDescriptor::Boolean)
    )
}

/// The arrays of a group as a block of `length` entries (N × 3 datasets become three arrays).
fn block(path: &Path, g: &hdf5::Group, length: usize) -> Result<Block, String> {
    let e = |name: &str| {
        let at = format!(
            "{}: /{}/{name}",
            path.display(),
            g.name().trim_start_matches('/')
        );
        move |err: hdf5::Error| format!("{at}: {err}")
    };
    let mut arrays = Vec::new();
    for name in g.member_names().map_err(e(""))? {
        let Ok(d) = g.dataset(&name) else { continue };
        let shape = d.shape();
        match shape.as_slice() {
            [n] if *n == length => {
                let values = if integer(&d) {
                    Values::Int8(d.read_raw::<i64>().map_err(e(&name))?)
                } else {
                    Values::Real8(d.read_raw::<f64>().map_err(e(&name))?)
                };
                arrays.push(Array { tag: name, values });
            }
            [n, 3] if *n == length => {
                let flat: Vec<f64> = d.read_raw().map_err(e(&name))?;
                // xyz → x, y, z; vxyz → vx, vy, vz; any other → NAME1, NAME2, NAME3.
                let stem = name.strip_suffix("xyz").unwrap_or(&name).to_string();
                for k in 0..3 {
                    let tag = if name.ends_with("xyz") {
                        format!("{stem}{}", ["x", "y", "z"][k])
                    } else {
                        format!("{name}{}", k + 1)
                    };
                    let values = Values::Real8(flat.iter().skip(k).step_by(3).copied().collect());
                    arrays.push(Array { tag, values });
                }
            }
            // Arrays of other lengths (a second block's) are not this block's.
            _ => {}
        }
    }
    Ok(Block { length, arrays })
}

/// Reads a PHANTOM HDF5 dump into a [`Dump`].
pub fn read(path: &Path) -> Result<Dump, String> {
    let fail = |what: &str| {
        let at = format!("{}: {what}", path.display());
        move |e: hdf5::Error| format!("{at}: {e}")
    };
    let file = hdf5::File::open(path).map_err(fail("cannot open as HDF5"))?;
    let header_group = file.group("header").map_err(fail("/header"))?;
    let mut header = Vec::new();
    let mut file_id = String::new();
    for name in header_group.member_names().map_err(fail("/header"))? {
        let Ok(d) = header_group.dataset(&name) else {
            continue;
        };
        if d.size() > 1 << 16 {
            return Err(format!(
                "{}: /header/{name} holds {} values",
                path.display(),
                d.size()
            ));
        }
        if name == "fileident" {
            file_id = d
                .read_scalar::<hdf5::types::VarLenUnicode>()
                .map(|s| s.as_str().trim().to_string())
                .or_else(|_| {
                    d.read_scalar::<hdf5::types::FixedAscii<256>>()
                        .map(|s| s.as_str().trim().to_string())
                })
                .unwrap_or_default();
            continue;
        }
        if integer(&d) {
            for v in d
                .read_raw::<i64>()
                .map_err(fail(&format!("/header/{name}")))?
            {
                header.push((name.clone(), HeaderValue::Int(v)));
            }
        } else if let Ok(values) = d.read_raw::<f64>() {
            for v in values {
                header.push((name.clone(), HeaderValue::Real(v)));
            }
        }
    }
    let particles = file.group("particles").map_err(fail("/particles"))?;
    let length = particles
        .dataset("xyz")
        .map_err(fail("/particles/xyz"))?
        .shape()
        .first()
        .copied()
        .unwrap_or(0);
    crate::memory::check_particles(
        length as f64,
        &format!("{}'s /particles/xyz", path.display()),
        crate::memory::available_bytes(),
    )?;
    let mut blocks = vec![block(path, &particles, length)?];
    if let Ok(sinks) = file.group("sinks")
        && let Ok(xyz) = sinks.dataset("xyz")
    {
        let n = xyz.shape().first().copied().unwrap_or(0);
        blocks.push(block(path, &sinks, n)?);
    }
    Ok(Dump {
        path: path.to_path_buf(),
        file_id,
        full: true,
        big_endian: false,
        default_real: 8,
        header,
        blocks,
    })
}
