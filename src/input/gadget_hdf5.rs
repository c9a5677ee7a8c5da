//! Gadget-style HDF5 snapshots as the codes of that family write them: Gadget-2/3/4, SWIFT,
//! GIZMO and AREPO. `/Header` holds the counts (`NumPart_ThisFile`, `NumPart_Total` with its
//! `_HighWord`), the `MassTable` (the mass of every particle of a type whose `Masses` dataset is
//! absent), `Time`, `Redshift`, `BoxSize` and `NumFilesPerSnapshot`; `/PartType0` … `/PartType5`
//! the particles of each type. A snapshot may be split over files `NAME.0.hdf5`, `NAME.1.hdf5`, …,
//! read here together. Each code names a few fields its own way (`SmoothingLength` or SWIFT's
//! `SmoothingLengths`, `Density` or `Densities`) and means its own thing by the smoothing length:
//! Gadget, GIZMO and AREPO store the kernel's support radius H, SWIFT stores h with H = γ_K h
//! (γ_K of its kernel, Dehnen & Aly 2012). [`support_radius`] gives H for every code.

use hdf5_metno as hdf5;
use std::path::{Path, PathBuf};

/// The kernel's support radius H of each particle from the smoothing lengths `h` a code stored:
/// SWIFT stores h = H / γ_K (`gamma`); the others store H itself.
pub fn support_radius(code: Code, h: &[f64], gamma: f64) -> Vec<f64> {
    match code {
        Code::Swift => h.iter().map(|&v| v * gamma).collect(),
        _ => h.to_vec(),
    }
}

/// The code that wrote a snapshot, from its own marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Code {
    Gadget,
    Gadget4,
    Swift,
    Gizmo,
    Arepo,
    /// Not Gadget's family, but read into the same types: tipsy files (gas, dark, stars).
    Tipsy,
}

impl Code {
    pub fn name(self) -> &'static str {
        match self {
            Code::Gadget => "Gadget-2/3",
            Code::Gadget4 => "Gadget-4",
            Code::Swift => "SWIFT",
            Code::Gizmo => "GIZMO",
            Code::Arepo => "AREPO",
            Code::Tipsy => "tipsy",
        }
    }
}

/// The particle types of the Gadget layout, with the names `--type` takes.
pub const GADGET_TYPES: [&str; 6] = ["gas", "dm", "disk", "bulge", "stars", "bh"];

/// SWIFT's types (7 in current versions; older ones wrote fewer).
pub const SWIFT_TYPES: [&str; 7] = [
    "gas",
    "dm",
    "dm_background",
    "sinks",
    "stars",
    "bh",
    "neutrinos",
];

/// The most particle types a header may count (SWIFT has 7; 16 leaves room, and bounds a
/// damaged header's claim).
const MAX_TYPES: usize = 16;

/// What `/Header` (and the code's unit and cosmology groups) say.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub code: Code,
    /// Particles of each type in the whole snapshot (every file): 6 types in Gadget's layout,
    /// 7 in current SWIFT's.
    pub total: Vec<u64>,
    pub mass_table: Vec<f64>,
    /// `Time`: the time, or the scale factor a of a cosmological run.
    pub time: f64,
    pub redshift: f64,
    pub box_size: [f64; 3],
    pub dimension: usize,
    /// The snapshot's files, in order.
    pub files: Vec<PathBuf>,
    /// The code's length and mass units in cgs, where the file states them.
    pub units: Option<(f64, f64)>,
    /// A cosmological run: coordinates are comoving (and in units of 1/h for all but SWIFT).
    pub cosmological: bool,
    /// The Hubble parameter h (H₀ / 100 km s⁻¹ Mpc⁻¹), where stated.
    pub hubble: Option<f64>,
    /// SWIFT's kernel ("Kernel function" of /HydroScheme), where stated.
    pub kernel: Option<String>,
    /// SWIFT's γ_K = H/h ("Kernel gamma" of /HydroScheme), where stated.
    pub kernel_gamma: Option<f64>,
    /// GIZMO's kernel ("Kernel_Function_ID" of /Header; 3 is the cubic spline), where stated.
    pub kernel_id: Option<i64>,
}

/// The particles of one type, gathered over the snapshot's files.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    pub pos: Vec<[f64; 3]>,
    pub vel: Option<Vec<[f64; 3]>>,
    pub m: Vec<f64>,
    /// The stored smoothing length (the code's own convention), if any.
    pub h: Option<Vec<f64>>,
    pub rho: Option<Vec<f64>>,
    pub u: Option<Vec<f64>>,
    pub id: Option<Vec<u64>>,
}

/// A snapshot: its header, and the files its particles are read from.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub path: PathBuf,
    pub header: Header,
}

/// True for an HDF5 file in the Gadget layout (a `/Header` with `NumPart_ThisFile`) that is not
/// one of Phasma's own snapshots.
pub fn is_gadget_hdf5(file: &hdf5::File) -> bool {
    !file.link_exists("Phasma")
        && file.group("Header").is_ok_and(|h| {
            h.attr_names()
                .is_ok_and(|a| a.iter().any(|n| n == "NumPart_ThisFile"))
        })
}

fn h5(path: &Path, what: &str) -> impl Fn(hdf5::Error) -> String {
    let at = format!("{}: {what}", path.display());
    move |e| format!("{at}: {e}")
}

/// A header attribute as reals (any numeric type; a scalar is one value).
fn reals(group: &hdf5::Group, name: &str) -> Option<Vec<f64>> {
    let a = group.attr(name).ok()?;
    a.read_raw::<f64>()
        .ok()
        .or_else(|| a.read_scalar::<f64>().ok().map(|v| vec![v]))
}

/// A header attribute as text: a string, or the first of an array of strings (pNbody and
/// older SWIFT versions write one-element arrays).
fn text(group: &hdf5::Group, name: &str) -> Option<String> {
    use hdf5::types::{FixedAscii, VarLenAscii, VarLenUnicode};
    let a = group.attr(name).ok()?;
    let first = |v: Vec<String>| v.into_iter().next();
    a.read_scalar::<VarLenUnicode>()
        .map(|s| s.as_str().to_string())
        .or_else(|_| {
            a.read_scalar::<VarLenAscii>()
                .map(|s| s.as_str().to_string())
        })
        // Fixed-length strings (SWIFT writes these).
        .or_else(|_| {
            a.read_scalar::<FixedAscii<1024>>()
                .map(|s| s.as_str().to_string())
        })
        .ok()
        .or_else(|| {
            a.read_raw::<FixedAscii<1024>>()
                .ok()
                .and_then(|v| first(v.iter().map(|s| s.as_str().to_string()).collect()))
        })
        .or_else(|| {
            a.read_raw::<VarLenUnicode>()
                .ok()
                .and_then(|v| first(v.iter().map(|s| s.as_str().to_string()).collect()))
        })
        .map(|s| s.trim_end_matches('\0').trim().to_string())
}

/// Whether this file holds every particle of its snapshot (its NumPart_ThisFile is the
/// NumPart_Total): then it is read alone whatever NumFilesPerSnapshot says, as files cut out of
/// a larger snapshot (pNbody's, say) keep the original's count of files.
fn holds_whole_snapshot(header: &hdf5::Group) -> bool {
    match (
        reals(header, "NumPart_ThisFile"),
        reals(header, "NumPart_Total"),
    ) {
        (Some(here), Some(total)) => {
            let high = reals(header, "NumPart_Total_HighWord").unwrap_or_default();
            here.len() == total.len()
                && here.iter().zip(&total).enumerate().all(|(t, (h, low))| {
                    *h == low + high.get(t).copied().unwrap_or(0.0) * 4294967296.0
                })
        }
        _ => false,
    }
}

/// Whether `path` is a SWIFT virtual file (`/Header/Virtual` = 1): HDF5 virtual datasets over a
/// distributed snapshot's per-rank files `NAME.k.hdf5`, read as one file.
pub fn is_virtual(path: &Path) -> bool {
    crate::output::snapshot::is_hdf5(path)
        && hdf5::File::open(path)
            .ok()
            .and_then(|f| f.group("Header").ok())
            .and_then(|h| reals(&h, "Virtual"))
            .is_some_and(|v| v.first() == Some(&1.0))
}

/// The key that groups the parts of one multi-file snapshot (`DIR/NAME` of `DIR/NAME.k.hdf5`),
/// so that `phasma render snap_010.*.hdf5` draws one frame, not one per part.
pub fn snapshot_key(path: &Path) -> Option<PathBuf> {
    if !crate::output::snapshot::is_hdf5(path) {
        return None;
    }
    let file = hdf5::File::open(path).ok()?;
    let header = file.group("Header").ok()?;
    let count = reals(&header, "NumFilesPerSnapshot")?.first().copied()?;
    if count <= 1.0 || holds_whole_snapshot(&header) {
        return None;
    }
    let first = super::multi_file_parts(path, count as usize)
        .ok()?
        .into_iter()
        .next()?;
    Some(first)
}

impl Header {
    /// The name of type `t` (`--type` takes these).
    pub fn type_name(&self, t: usize) -> String {
        let names: &[&str] = match self.code {
            Code::Swift => &SWIFT_TYPES,
            Code::Tipsy => &["gas", "dm", "stars"],
            _ => &GADGET_TYPES,
        };
        names
            .get(t)
            .map_or_else(|| format!("type{t}"), |n| n.to_string())
    }

    /// The types that have particles.
    pub fn present(&self) -> Vec<usize> {
        (0..self.total.len())
            .filter(|&t| self.total[t] > 0)
            .collect()
    }
}

impl Snapshot {
    /// Opens a snapshot (any one of its files) and reads its header.
    pub fn open(path: &Path) -> Result<Snapshot, String> {
        let file = hdf5::File::open(path).map_err(h5(path, "cannot open as HDF5"))?;
        let header_group = file
            .group("Header")
            .map_err(h5(path, "no /Header group: not a Gadget-style snapshot"))?;
        let attr = |name: &str| -> Result<Vec<f64>, String> {
            reals(&header_group, name)
                .ok_or_else(|| format!("{}: /Header has no attribute {name}", path.display()))
        };
        let per_type = |name: &str| -> Result<Vec<f64>, String> {
            let v = attr(name)?;
            if !(6..=MAX_TYPES).contains(&v.len()) {
                return Err(format!(
                    "{}: /Header/{name} has {} values, expected one per particle type (6 to \
                     {MAX_TYPES})",
                    path.display(),
                    v.len()
                ));
            }
            Ok(v)
        };
        let code = detect(&file, &header_group);
        let files_attr = reals(&header_group, "NumFilesPerSnapshot")
            .and_then(|v| v.first().copied())
            .unwrap_or(1.0);
        if !((1.0..=1e5).contains(&files_attr) && files_attr.fract() == 0.0) {
            return Err(format!(
                "{}: /Header/NumFilesPerSnapshot = {files_attr}: expected a count of files",
                path.display()
            ));
        }
        let files = if files_attr > 1.0 && holds_whole_snapshot(&header_group) {
            tracing::info!(
                "{}: this file holds all of its snapshot's particles: read alone (its \
                 NumFilesPerSnapshot = {files_attr} is not followed)",
                path.display()
            );
            vec![path.to_path_buf()]
        } else {
            super::multi_file_parts(path, files_attr as usize)?
        };
        let low = per_type("NumPart_Total")?;
        let types = low.len();
        let high = reals(&header_group, "NumPart_Total_HighWord")
            .filter(|v| v.len() == types)
            .unwrap_or_else(|| vec![0.0; types]);
        let mut total = vec![0u64; types];
        for t in 0..types {
            if !(low[t] >= 0.0 && high[t] >= 0.0 && low[t] < 1e19 && high[t] < 1e10) {
                return Err(format!(
                    "{}: /Header/NumPart_Total of type {t} is {}: expected a count",
                    path.display(),
                    low[t]
                ));
            }
            // Gadget-2 splits counts above 2³² into a high word; Gadget-4 and SWIFT store 64 bits.
            total[t] = (low[t] as u64).saturating_add((high[t] as u64) << 32);
        }
        let mut mass_table = per_type("MassTable")?;
        mass_table.resize(types, 0.0);
        let time = attr("Time")?[0];
        let redshift = reals(&header_group, "Redshift").map_or(0.0, |v| v[0]);
        let box_size = match reals(&header_group, "BoxSize").as_deref() {
            Some([b]) => [*b; 3],
            Some([a, b, c]) => [*a, *b, *c],
            _ => [0.0; 3],
        };
        let dimension = reals(&header_group, "Dimension")
            .or_else(|| {
                file.group("HydroScheme")
                    .ok()
                    .and_then(|g| reals(&g, "Dimension"))
            })
            .map_or(3, |v| v[0] as usize);
        if !(1..=3).contains(&dimension) {
            return Err(format!(
                "{}: the header's dimension is {dimension}",
                path.display()
            ));
        }
        let (units, cosmological, hubble) = units_and_cosmology(&file, &header_group, code);
        let scheme = file.group("HydroScheme").ok();
        let kernel = scheme.as_ref().and_then(|g| text(g, "Kernel function"));
        let kernel_gamma = scheme
            .as_ref()
            .and_then(|g| reals(g, "Kernel gamma"))
            .and_then(|v| v.first().copied())
            .filter(|g| *g >= 1.0 && *g < 4.0);
        let kernel_id = reals(&header_group, "Kernel_Function_ID").map(|v| v[0] as i64);
        Ok(Snapshot {
            path: path.to_path_buf(),
            header: Header {
                code,
                total,
                mass_table,
                time,
                redshift,
                box_size,
                dimension,
                files,
                units,
                cosmological,
                hubble,
                kernel,
                kernel_gamma,
                kernel_id,
            },
        })
    }

    /// The particles of type `t`, from every file. Each dataset's length is checked against the
    /// header's count before it is read.
    pub fn read_type(&self, t: usize) -> Result<Particles, String> {
        let mut out = Particles::default();
        let mut first = true;
        for path in &self.header.files {
            let file = hdf5::File::open(path).map_err(h5(path, "cannot open as HDF5"))?;
            let header = file.group("Header").map_err(h5(path, "no /Header"))?;
            let types = self.header.total.len();
            let here = reals(&header, "NumPart_ThisFile")
                .filter(|v| v.len() == types)
                .ok_or_else(|| {
                    format!(
                        "{}: /Header/NumPart_ThisFile must hold {types} counts, as \
                         NumPart_Total does",
                        path.display()
                    )
                })?[t];
            if !(here >= 0.0 && here.fract() == 0.0 && here <= self.header.total[t] as f64) {
                return Err(format!(
                    "{}: /Header/NumPart_ThisFile of type {t} is {here}, with {} in the whole \
                     snapshot",
                    path.display(),
                    self.header.total[t]
                ));
            }
            let n = here as usize;
            if n == 0 {
                continue;
            }
            let group = file
                .group(&format!("PartType{t}"))
                .map_err(h5(path, &format!("no /PartType{t} for its {n} particles")))?;
            let part = read_group(path, &group, t, n, self.header.mass_table[t])?;
            append(&mut out, part, first, path, t)?;
            first = false;
        }
        Ok(out)
    }
}

/// The code, from its marks: SWIFT's /Code group, GIZMO's and AREPO's header or config entries,
/// Gadget-4's /Config and /Parameters groups.
fn detect(file: &hdf5::File, header: &hdf5::Group) -> Code {
    let swift_group = file
        .group("Code")
        .ok()
        .and_then(|g| text(&g, "Code"))
        .is_some_and(|c| c.contains("SWIFT"));
    if swift_group || text(header, "Code").is_some_and(|c| c.contains("SWIFT")) {
        return Code::Swift;
    }
    let names = header.attr_names().unwrap_or_default();
    if names.iter().any(|n| n.starts_with("GIZMO")) {
        return Code::Gizmo;
    }
    let config = file.group("Config").ok();
    let config_names = config
        .as_ref()
        .map(|c| c.attr_names().unwrap_or_default())
        .unwrap_or_default();
    let gas_fields = file
        .group("PartType0")
        .and_then(|g| g.member_names())
        .unwrap_or_default();
    let has = |n: &str| gas_fields.iter().any(|f| f == n);
    // AREPO: cells (a Voronoi mesh) with no smoothing length; its config lists VORONOI, and its
    // galaxy-formation model (Illustris, Auriga) writes GFM_ fields.
    let gfm = gas_fields.iter().any(|f| f.starts_with("GFM_"));
    if config_names
        .iter()
        .any(|n| n.contains("VORONOI") || n == "AMR")
        || (!gas_fields.is_empty()
            && !has("SmoothingLength")
            && has("Density")
            && (config.is_some() || gfm))
    {
        return Code::Arepo;
    }
    if names
        .iter()
        .any(|n| n == "Git_commit" || n == "Compactify_Version")
        || (config.is_some() && file.link_exists("Parameters"))
    {
        return Code::Gadget4;
    }
    Code::Gadget
}

fn units_and_cosmology(
    file: &hdf5::File,
    header: &hdf5::Group,
    code: Code,
) -> (Option<(f64, f64)>, bool, Option<f64>) {
    let first = |g: &hdf5::Group, names: &[&str]| -> Option<f64> {
        names.iter().find_map(|n| reals(g, n).map(|v| v[0]))
    };
    let groups: Vec<hdf5::Group> = ["Units", "Parameters", "Header"]
        .iter()
        .filter_map(|g| file.group(g).ok())
        .collect();
    let find = |names: &[&str]| groups.iter().find_map(|g| first(g, names));
    let length = find(&[
        "Unit length in cgs (U_L)",
        "UnitLength_in_cm",
        "UnitLength_In_CGS",
    ]);
    let mass = find(&["Unit mass in cgs (U_M)", "UnitMass_in_g", "UnitMass_In_CGS"]);
    let units = length.zip(mass).filter(|(l, m)| *l > 0.0 && *m > 0.0);
    let hubble = file
        .group("Cosmology")
        .ok()
        .and_then(|g| first(&g, &["h"]))
        .or_else(|| find(&["HubbleParam"]))
        .filter(|h| *h > 0.0);
    let cosmological = match code {
        Code::Swift => file
            .group("Cosmology")
            .ok()
            .and_then(|g| first(&g, &["Cosmological run"]))
            .is_some_and(|v| v != 0.0),
        _ => find(&["ComovingIntegrationOn"]).map_or_else(
            // Gadget-2/3 headers do not say; a redshift and Ω₀ do.
            || {
                first(header, &["Redshift"]).is_some_and(|z| z > 0.0)
                    && first(header, &["Omega0"]).is_some_and(|o| o > 0.0)
            },
            |v| v != 0.0,
        ),
    };
    (units, cosmological, hubble)
}

/// The datasets of one type in one file (`n` particles).
fn read_group(
    path: &Path,
    g: &hdf5::Group,
    t: usize,
    n: usize,
    table_mass: f64,
) -> Result<Particles, String> {
    let at = |name: &str| format!("/PartType{t}/{name}");
    let dataset = |names: &[&str]| -> Option<(String, hdf5::Dataset)> {
        names
            .iter()
            .find_map(|&nm| g.dataset(nm).ok().map(|d| (nm.to_string(), d)))
    };
    let vectors = |names: &[&str]| -> Result<Option<Vec<[f64; 3]>>, String> {
        let Some((name, d)) = dataset(names) else {
            return Ok(None);
        };
        let shape = d.shape();
        let width = match shape.as_slice() {
            [rows, w] if *rows == n && (1..=3).contains(w) => *w,
            [rows] if *rows == n => 1,
            _ => {
                return Err(format!(
                    "{}: {} has shape {shape:?}, expected [{n}, 3]",
                    path.display(),
                    at(&name)
                ));
            }
        };
        let flat: Vec<f64> = d.read_raw().map_err(h5(path, &at(&name)))?;
        Ok(Some(
            flat.chunks_exact(width)
                .map(|c| std::array::from_fn(|k| c.get(k).copied().unwrap_or(0.0)))
                .collect(),
        ))
    };
    let scalars = |names: &[&str]| -> Result<Option<Vec<f64>>, String> {
        let Some((name, d)) = dataset(names) else {
            return Ok(None);
        };
        if d.shape() != [n] {
            return Err(format!(
                "{}: {} has shape {:?}, expected [{n}]",
                path.display(),
                at(&name),
                d.shape()
            ));
        }
        d.read_raw().map(Some).map_err(h5(path, &at(&name)))
    };
    let pos = vectors(&["Coordinates"])?
        .ok_or_else(|| format!("{}: {} is missing", path.display(), at("Coordinates")))?;
    let m = match scalars(&["Masses"])? {
        Some(m) => m,
        None if table_mass > 0.0 => vec![table_mass; n],
        None => {
            return Err(format!(
                "{}: {} is missing and the MassTable's entry for type {t} is 0",
                path.display(),
                at("Masses")
            ));
        }
    };
    let id = match dataset(&["ParticleIDs"]) {
        Some((name, d)) if d.shape() == [n] => {
            Some(d.read_raw::<u64>().map_err(h5(path, &at(&name)))?)
        }
        Some((name, d)) => {
            return Err(format!(
                "{}: {} has shape {:?}, expected [{n}]",
                path.display(),
                at(&name),
                d.shape()
            ));
        }
        None => None,
    };
    Ok(Particles {
        pos,
        vel: vectors(&["Velocities"])?,
        m,
        h: scalars(&["SmoothingLength", "SmoothingLengths"])?,
        rho: scalars(&["Density", "Densities"])?,
        u: scalars(&["InternalEnergy", "InternalEnergies"])?,
        id,
    })
}

/// Appends one file's particles to the snapshot's: a field must be in every file or in none.
fn append(
    out: &mut Particles,
    part: Particles,
    first: bool,
    path: &Path,
    t: usize,
) -> Result<(), String> {
    fn join<T>(a: &mut Option<Vec<T>>, b: Option<Vec<T>>, first: bool) -> bool {
        match (a.as_mut(), b) {
            (Some(a), Some(b)) => {
                a.extend(b);
                true
            }
            (None, Some(b)) if first => {
                *a = Some(b);
                true
            }
            (None, None) => true,
            _ => false,
        }
    }
    out.pos.extend(part.pos);
    out.m.extend(part.m);
    let consistent = join(&mut out.vel, part.vel, first)
        & join(&mut out.h, part.h, first)
        & join(&mut out.rho, part.rho, first)
        & join(&mut out.u, part.u, first)
        & join(&mut out.id, part.id, first);
    if !consistent {
        return Err(format!(
            "{}: /PartType{t} holds other fields than the snapshot's first file",
            path.display()
        ));
    }
    Ok(())
}
