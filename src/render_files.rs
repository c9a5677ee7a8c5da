//! `phasma render FILES…`: render PHANTOM dumps or Phasma's HDF5 snapshots without running
//! anything, with the same render options as scene files; one frame per file and render,
//! files drawn in parallel, then a movie of each render.

use crate::dim::Vector;
use crate::input::phantom::{self, Dump};
use crate::input::{columns, gadget_binary, gadget_hdf5, phantom_hdf5, tipsy};
use crate::options::{Options, Source, Visitor};
use crate::output::figures::FigureMaker;
use crate::output::folder;
use crate::output::frames::{self, FrameData, Units};
use crate::output::movie::{self, Movie};
use crate::output::render_spec::{FigureSpec, Quantity, RenderSpec};
use crate::output::snapshot;
use glam::DVec3;
use phasma_render::Kernel;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// What `phasma render` was asked for.
#[derive(Clone, Debug, Default)]
pub struct RenderRequest {
    pub files: Vec<PathBuf>,
    /// `key=value` options of a single render (the keys of a `[[render]]` table).
    pub sets: Vec<String>,
    /// A TOML file of `[[render]]` tables (instead of, or before, `sets`).
    pub render_file: Option<PathBuf>,
    pub out: PathBuf,
    /// Particle types to draw from PHANTOM dumps (names as `phantom::type_name`); gas if empty.
    pub types: Vec<String>,
    pub movie: bool,
    pub fps: usize,
    /// The renderer for every map, overriding each render's `backend`.
    pub backend: Option<phasma_render::Backend>,
    /// The files' format, where it is not to be detected from their content.
    pub format: Option<Format>,
}

/// The renders of a request: a `[[render]]` list (and `[[figure]]`s of them) from a file, or
/// one render from `--set`.
struct Renders {
    renders: Vec<RenderSpec>,
    figures: Vec<FigureSpec>,
    from_file: bool,
}

impl Options for Renders {
    fn visit(&mut self, v: &mut Visitor) {
        if self.from_file {
            v.list("render", "renders", &mut self.renders);
            v.list(
                "figure",
                "multi-panel figures of the renders",
                &mut self.figures,
            );
            if v.is_reading() {
                for f in &self.figures {
                    if let Err(e) = f.check(&self.renders) {
                        v.invalid("figure", &e);
                    }
                }
                let mut seen = std::collections::HashSet::new();
                if let Some(f) = self.figures.iter().find(|f| !seen.insert(&f.name)) {
                    v.invalid("figure", &format!("two figures are called '{}'", f.name));
                }
            }
        } else {
            self.renders[0].visit(v);
        }
    }
}

fn default_render() -> RenderSpec {
    let mut spec = RenderSpec::column("column");
    spec.log = true;
    spec
}

/// The render specs of a request, and its figures.
pub fn specs(req: &RenderRequest) -> Result<(Vec<RenderSpec>, Vec<FigureSpec>), String> {
    match &req.render_file {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let source = Source::parse(&path.display().to_string(), &text)
                .and_then(|s| s.with_overrides(&req.sets))
                .map_err(|e| e.to_string())?;
            let mut renders = Renders {
                renders: Vec::new(),
                figures: Vec::new(),
                from_file: true,
            };
            source.read(&mut renders).map_err(|e| e.to_string())?;
            if renders.renders.is_empty() {
                return Err(format!("{}: no [[render]] tables", path.display()));
            }
            Ok((renders.renders, renders.figures))
        }
        None => {
            let source = Source::parse("the command line", "")
                .and_then(|s| s.with_overrides(&req.sets))
                .map_err(|e| e.to_string())?;
            let mut renders = Renders {
                renders: vec![default_render()],
                figures: Vec::new(),
                from_file: false,
            };
            source.read(&mut renders).map_err(|e| e.to_string())?;
            Ok((renders.renders, renders.figures))
        }
    }
}

pub use crate::output::snapshot::is_hdf5;

/// The particles of a PHANTOM dump of the chosen types, as render data (in the dump's units,
/// column densities converted to g cm⁻²).
pub fn from_phantom(dump: &Dump, types: &[i64]) -> Result<FrameData, String> {
    let e = |err: phantom::DumpError| err.to_string();
    let itype = dump.itype().map_err(e)?;
    let keep: Vec<usize> = (0..itype.len())
        .filter(|&i| types.contains(&itype[i]))
        .collect();
    let h_all = dump.array("h").map_err(e)?;
    let (x_all, y_all, z_all) = (
        dump.array("x").map_err(e)?,
        dump.array("y").map_err(e)?,
        dump.array("z").map_err(e)?,
    );
    // A non-finite value is damage (h ≤ 0 is PHANTOM's mark of an accreted or dead particle),
    // named by the particle's place in the file, not in the selection.
    for (name, a) in [("h", &h_all), ("x", &x_all), ("y", &y_all), ("z", &z_all)] {
        if let Some(&i) = keep.iter().find(|&&i| !a[i].is_finite()) {
            return Err(format!(
                "{}: particle {} (counting from 1, type {}) has {name} = {}: the dump is damaged",
                dump.path.display(),
                i + 1,
                phantom::type_name(itype[i]),
                a[i]
            ));
        }
    }
    // Accreted or dead particles have h ≤ 0: they are not drawn.
    let chosen = keep.len();
    let keep: Vec<usize> = keep.into_iter().filter(|&i| h_all[i] > 0.0).collect();
    if keep.len() < chosen {
        tracing::info!(
            "{}: {} particles with h ≤ 0 (accreted or dead) are not drawn",
            dump.path.display(),
            chosen - keep.len()
        );
    }
    let pick = |v: &[f64]| -> Vec<f64> { keep.iter().map(|&i| v[i]).collect() };
    let (x, y, z) = (pick(&x_all), pick(&y_all), pick(&z_all));
    let m = pick(&dump.masses().map_err(e)?);
    let rho = pick(&dump.densities().map_err(e)?);
    let h = pick(&h_all);
    let optional = |tag: &str| dump.array(tag).ok().map(|v| pick(&v));
    let mut fields = Vec::new();
    if let Some(u) = optional("u") {
        let gamma = dump.real("gamma").unwrap_or(5.0 / 3.0);
        let p: Vec<f64> = u
            .iter()
            .zip(&rho)
            .map(|(u, r)| (gamma - 1.0) * r * u)
            .collect();
        let cs: Vec<f64> = u
            .iter()
            .map(|u| (gamma * (gamma - 1.0) * u).max(0.0).sqrt())
            .collect();
        fields.push((Quantity::Pressure, p));
        fields.push((Quantity::SoundSpeed, cs));
        fields.push((Quantity::ThermalEnergy, u));
    }
    if let (Some(vx), Some(vy), Some(vz)) = (optional("vx"), optional("vy"), optional("vz")) {
        let speed: Vec<f64> = (0..vx.len())
            .map(|i| DVec3::new(vx[i], vy[i], vz[i]).length())
            .collect();
        fields.push((Quantity::Speed, speed));
        fields.push((Quantity::Vx, vx));
        fields.push((Quantity::Vy, vy));
        fields.push((Quantity::Vz, vz));
    }
    for (tag, q) in [("alpha", Quantity::Alpha), ("divv", Quantity::DivV)] {
        if let Some(v) = optional(tag) {
            fields.push((q, v));
        }
    }
    // One-fluid dust dumps carry the dust fraction.
    if let Some(eps) = optional("dustfrac") {
        let dust: Vec<f64> = eps.iter().zip(&rho).map(|(e, r)| e * r).collect();
        let gas: Vec<f64> = eps.iter().zip(&rho).map(|(e, r)| (1.0 - e) * r).collect();
        fields.push((Quantity::DustFraction, eps));
        fields.push((Quantity::DustDensity, dust));
        fields.push((Quantity::GasDensity, gas));
    }
    fields.push((Quantity::SmoothingLength, h.clone()));
    let hfact = dump.real("hfact").unwrap_or(1.2);
    let (udist, umass, _) = dump.units();
    let n = x.len();
    Ok(FrameData {
        dim: 3,
        time: dump.time().map_err(e)?,
        time_name: "t",
        step: 0,
        kernel: kernel_for_hfact(hfact),
        x,
        y,
        z,
        m,
        h,
        rho,
        id: keep.iter().map(|&i| i as u32).collect(),
        real: n,
        periodic: [false; 3],
        box_min: DVec3::ZERO,
        box_max: DVec3::ZERO,
        reach: kernel_for_hfact(hfact).radius(),
        units: (udist != 1.0 || umass != 1.0).then(|| Units::from_cgs(udist, umass)),
        fields,
        // A dump's dust particles are drawn by choosing their type (itype 7).
        dust: None,
        is_dust: false,
        sinks: phantom_sinks(dump),
    })
}

/// SWIFT's kernels (the "Kernel function" of /HydroScheme), with γ_K = H/h in 3D (Dehnen & Aly
/// 2012, SWIFT's kernel_hydro.h) and the kernel we draw each with: the same where we have it,
/// else the nearest of the same support (the image is then approximate, and the log says so).
const SWIFT_KERNELS: [(&str, f64, Kernel, bool); 6] = [
    ("cubic", 1.825742, Kernel::CubicM4, true),
    ("quartic", 2.018932, Kernel::CubicM4, false),
    ("quintic", 2.195775, Kernel::QuinticM6, true),
    ("wendland c2", 1.936492, Kernel::WendlandC4, false),
    ("wendland c4", 2.207940, Kernel::WendlandC4, true),
    ("wendland c6", 2.449490, Kernel::WendlandC4, false),
];

/// The kernel a Gadget-family snapshot is drawn with, and SWIFT's γ_K (1 for the others, which
/// store the support radius itself).
fn gadget_kernel(path: &Path, h: &gadget_hdf5::Header) -> (Kernel, f64) {
    use gadget_hdf5::Code;
    match h.code {
        Code::Swift => {
            let name = h.kernel.clone().unwrap_or_default().to_lowercase();
            match SWIFT_KERNELS.iter().find(|(k, ..)| name.contains(k)) {
                Some(&(k, gamma, kernel, exact)) => {
                    if !exact {
                        tracing::warn!(
                            "{}: SWIFT's {k} kernel is drawn with the {} of the same support \
                             (Phasma has no {k} kernel): the maps are close, not exact",
                            path.display(),
                            kernel.name()
                        );
                    }
                    // The file's own γ where it states one.
                    (kernel, h.kernel_gamma.unwrap_or(gamma))
                }
                None => {
                    tracing::warn!(
                        "{}: SWIFT's kernel '{name}' is not known here: drawn as the cubic \
                         spline (γ = {})",
                        path.display(),
                        h.kernel_gamma.unwrap_or(1.825742)
                    );
                    (Kernel::CubicM4, h.kernel_gamma.unwrap_or(1.825742))
                }
            }
        }
        // Gadget's kernel is the cubic spline, its SmoothingLength the support radius; GIZMO
        // and AREPO's defaults are the same (GIZMO names other kernels by Kernel_Function_ID).
        _ => {
            if let Some(id) = h.kernel_id.filter(|&id| id != 3) {
                tracing::warn!(
                    "{}: GIZMO's kernel {id} (Kernel_Function_ID) is drawn as the cubic spline of \
                     the same support: the maps are close, not exact",
                    path.display()
                );
            }
            (Kernel::CubicM4, 1.0)
        }
    }
}

/// Parses `--type` names for a Gadget-family snapshot (each code's names: gas, dm, disk, bulge,
/// stars, bh; SWIFT's dm_background, sinks, neutrinos; or all).
pub fn gadget_types(names: &[String], header: &gadget_hdf5::Header) -> Result<Vec<usize>, String> {
    if names.is_empty() {
        // The gas, or every type there is in an N-body snapshot.
        if header.total[0] > 0 {
            return Ok(vec![0]);
        }
        return Ok(header.present());
    }
    let mut types = Vec::new();
    for n in names {
        if n == "all" {
            return Ok(header.present());
        }
        let known: Vec<String> = (0..header.total.len())
            .map(|t| header.type_name(t))
            .collect();
        let t = known
            .iter()
            .position(|name| name == n || (n == "star" && name == "stars"))
            .ok_or_else(|| {
                format!(
                    "--type {n}: unknown particle type of this {} snapshot ({}, or all)",
                    header.code.name(),
                    known.join(", ")
                )
            })?;
        types.push(t);
    }
    Ok(types)
}

/// The particles of the chosen types of a Gadget-family snapshot as render data. h is the
/// code's support radius over our kernel's (see [`gadget_hdf5`]); where a type has no smoothing
/// lengths or densities (dark matter, stars, AREPO's cells) both are found from the neighbours
/// of its own type, and the log says so.
pub fn from_gadget(snap: &gadget_hdf5::Snapshot, types: &[usize]) -> Result<FrameData, String> {
    gadget_frame(&snap.path, &snap.header, types, &|t| snap.read_type(t))
}

/// [`from_gadget`] for any reader of the Gadget family: `read(t)` gives the particles of type t.
pub fn gadget_frame(
    path: &Path,
    header: &gadget_hdf5::Header,
    types: &[usize],
    read: &dyn Fn(usize) -> Result<gadget_hdf5::Particles, String>,
) -> Result<FrameData, String> {
    let (kernel, gamma) = gadget_kernel(path, header);
    let chosen: u64 = types.iter().map(|&t| header.total[t]).sum();
    crate::memory::check_particles(
        chosen as f64,
        &format!("{}'s chosen particle types", path.display()),
        crate::memory::available_bytes(),
    )?;
    let (mut x, mut y, mut z, mut m, mut h, mut rho) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    let mut id: Vec<u32> = Vec::new();
    let (mut vel, mut u): (Vec<[f64; 3]>, Vec<f64>) = (Vec::new(), Vec::new());
    let (mut all_vel, mut all_u) = (true, true);
    for &t in types {
        if header.total[t] == 0 {
            continue;
        }
        let p = read(t)?;
        let n = p.pos.len();
        let named = |k: usize| format!("particle {k} of type {t} ({})", header.type_name(t));
        if let Some(k) = p.pos.iter().position(|r| r.iter().any(|c| !c.is_finite())) {
            return Err(format!(
                "{}: {} has a non-finite position: the file is damaged",
                path.display(),
                named(k)
            ));
        }
        if let Some(k) = p.m.iter().position(|&v| !(v > 0.0 && v.is_finite())) {
            return Err(format!(
                "{}: {} has mass {}: must be > 0",
                path.display(),
                named(k),
                p.m[k]
            ));
        }
        let (h_t, rho_t) = match (&p.h, &p.rho) {
            (Some(hs), Some(rs)) => {
                if let Some(k) = hs.iter().position(|&v| !(v > 0.0 && v.is_finite())) {
                    return Err(format!(
                        "{}: {} has smoothing length {}: must be > 0",
                        path.display(),
                        named(k),
                        hs[k]
                    ));
                }
                let support = gadget_hdf5::support_radius(header.code, hs, gamma);
                let r = kernel.radius();
                (support.iter().map(|s| s / r).collect(), rs.clone())
            }
            _ => {
                let t0 = std::time::Instant::now();
                let found = crate::input::smoothing::from_neighbours(
                    &p.pos,
                    &p.m,
                    kernel,
                    kernel.default_hfact(),
                )?;
                tracing::info!(
                    "{}: type {t} ({}) has no {}: h and ρ of its {n} particles found from their                      neighbours ({} kernel, hfact {}) in {:.2} s",
                    path.display(),
                    header.type_name(t),
                    if p.h.is_none() {
                        "smoothing lengths"
                    } else {
                        "densities"
                    },
                    kernel.name(),
                    kernel.default_hfact(),
                    t0.elapsed().as_secs_f64()
                );
                found
            }
        };
        x.extend(p.pos.iter().map(|r| r[0]));
        y.extend(p.pos.iter().map(|r| r[1]));
        z.extend(p.pos.iter().map(|r| r[2]));
        m.extend(&p.m);
        h.extend(h_t);
        rho.extend(rho_t);
        id.extend(match &p.id {
            Some(ids) => ids.iter().map(|&i| i as u32).collect::<Vec<_>>(),
            None => (0..n as u32).collect(),
        });
        match &p.vel {
            Some(v) => vel.extend(v),
            None => all_vel = false,
        }
        match &p.u {
            Some(v) if t == 0 => u.extend(v),
            _ => all_u = false,
        }
    }
    let n = x.len();
    let mut fields = Vec::new();
    if all_vel && vel.len() == n {
        fields.push((
            Quantity::Speed,
            vel.iter().map(|v| DVec3::from_array(*v).length()).collect(),
        ));
        fields.push((Quantity::Vx, vel.iter().map(|v| v[0]).collect()));
        fields.push((Quantity::Vy, vel.iter().map(|v| v[1]).collect()));
        fields.push((Quantity::Vz, vel.iter().map(|v| v[2]).collect()));
    }
    if all_u && u.len() == n {
        let gamma_gas = 5.0 / 3.0;
        fields.push((
            Quantity::Pressure,
            u.iter()
                .zip(&rho)
                .map(|(u, r)| (gamma_gas - 1.0) * r * u)
                .collect(),
        ));
        fields.push((
            Quantity::SoundSpeed,
            u.iter()
                .map(|u| (gamma_gas * (gamma_gas - 1.0) * u).max(0.0).sqrt())
                .collect(),
        ));
        fields.push((Quantity::ThermalEnergy, u));
    }
    fields.push((Quantity::SmoothingLength, h.clone()));
    let units = header
        .units
        .map(|(udist, umass)| gadget_units(header, udist, umass));
    let (time, time_name) = if header.cosmological {
        (header.redshift, "z")
    } else {
        (header.time, "t")
    };
    let dim = header.dimension;
    Ok(FrameData {
        dim,
        time,
        time_name,
        step: 0,
        kernel,
        x,
        y: if dim > 1 { y } else { Vec::new() },
        z: if dim > 2 { z } else { Vec::new() },
        m,
        h,
        rho,
        id,
        real: n,
        box_max: DVec3::from_array(header.box_size),
        reach: kernel.radius(),
        units,
        fields,
        ..FrameData::default()
    })
}

/// Particles given as named columns (text tables, `.npy`) as render data: x (y, z where given:
/// the dimension follows), m (or mass), h (or hsml, smoothing_length; found from the neighbours
/// in 3D where absent), rho (or density; m (hfact/h)^d with the cubic spline's hfact where
/// absent), and every other column by its name (`quantity = "temperature"` draws a column
/// called temperature; u, vx, vy, vz are the built-in quantities).
pub fn from_columns(
    path: &Path,
    cols: &crate::input::columns::Columns,
) -> Result<FrameData, String> {
    use crate::output::render_spec::{ArrayQuantity, QUANTITIES};
    let n = cols.rows();
    if n == 0 {
        return Err(format!("{}: no rows", path.display()));
    }
    let x = cols
        .get(&["x"])
        .ok_or_else(|| format!("{}: no column x", path.display()))?
        .to_vec();
    let (y, z) = (cols.get(&["y"]), cols.get(&["z"]));
    let dim = if z.is_some() {
        3
    } else if y.is_some() {
        2
    } else {
        1
    };
    let m = cols
        .get(&["m", "mass", "masses"])
        .ok_or_else(|| {
            format!(
                "{}: no column m (or mass): every particle needs its mass",
                path.display()
            )
        })?
        .to_vec();
    let named = |k: usize| format!("{}: row {} (counting from 1)", path.display(), k + 1);
    for (name, v) in [("x", Some(&x[..])), ("y", y), ("z", z), ("m", Some(&m[..]))] {
        if let Some(v) = v
            && let Some(k) = v
                .iter()
                .position(|c| !c.is_finite() || (name == "m" && *c <= 0.0))
        {
            return Err(format!("{} has {name} = {}", named(k), v[k]));
        }
    }
    let kernel = Kernel::CubicM4;
    let hfact = kernel.default_hfact();
    let (h, rho) = match cols.get(&["h", "hsml", "smoothing_length", "smoothinglength"]) {
        Some(h) => {
            if let Some(k) = h.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(format!("{} has h = {}: must be > 0", named(k), h[k]));
            }
            let rho = match cols.get(&["rho", "density"]) {
                Some(r) => r.to_vec(),
                None => h
                    .iter()
                    .zip(&m)
                    .map(|(h, m)| m * (hfact / h).powi(dim as i32))
                    .collect(),
            };
            (h.to_vec(), rho)
        }
        None if dim == 3 => {
            let pos: Vec<[f64; 3]> = (0..n)
                .map(|k| [x[k], y.expect("3D")[k], z.expect("3D")[k]])
                .collect();
            tracing::info!(
                "{}: no smoothing lengths: h and ρ of the {n} particles found from their \
                 neighbours (cubic spline, hfact {hfact})",
                path.display()
            );
            crate::input::smoothing::from_neighbours(&pos, &m, kernel, hfact)?
        }
        None => {
            return Err(format!(
                "{}: no column h: a {dim}D table needs its smoothing lengths (they are found from \
                 the neighbours in 3D only)",
                path.display()
            ));
        }
    };
    let known = [
        "x",
        "y",
        "z",
        "m",
        "mass",
        "masses",
        "h",
        "hsml",
        "smoothing_length",
        "smoothinglength",
        "rho",
        "density",
    ];
    let mut fields = Vec::new();
    for (name, v) in cols.names.iter().zip(&cols.values) {
        if known.iter().any(|k| name.eq_ignore_ascii_case(k)) {
            continue;
        }
        let q = QUANTITIES
            .iter()
            .find(|(q, _)| q == name)
            .map(|(_, q)| *q)
            .unwrap_or_else(|| Quantity::Array(ArrayQuantity::of(name, 1, 0)));
        fields.push((q, v.clone()));
    }
    if let (Some(vx), Some(vy), Some(vz)) =
        (cols.get(&["vx"]), cols.get(&["vy"]), cols.get(&["vz"]))
    {
        fields.push((
            Quantity::Speed,
            (0..n)
                .map(|k| DVec3::new(vx[k], vy[k], vz[k]).length())
                .collect(),
        ));
    }
    fields.push((Quantity::SmoothingLength, h.clone()));
    Ok(FrameData {
        dim,
        time: 0.0,
        time_name: "t",
        step: 0,
        kernel,
        x,
        y: y.map_or_else(Vec::new, <[f64]>::to_vec),
        z: z.map_or_else(Vec::new, <[f64]>::to_vec),
        m,
        h,
        rho,
        id: (0..n as u32).collect(),
        real: n,
        reach: kernel.radius(),
        fields,
        ..FrameData::default()
    })
}

/// A Gadget-family snapshot's units: axes in the code's length unit (comoving — "c" — and per
/// h in cosmological Gadget, GIZMO and AREPO runs; SWIFT uses no h), column densities in
/// physical g cm⁻² (Σ_phys = Σ_comoving / a²).
fn gadget_units(header: &gadget_hdf5::Header, udist: f64, umass: f64) -> Units {
    let mut units = Units::from_cgs(udist, umass);
    if header.cosmological {
        let a = header.time;
        let little_h = match header.code {
            gadget_hdf5::Code::Swift => None,
            _ => header.hubble,
        };
        units.length = match little_h {
            Some(_) => format!("c{}/h", units.length),
            None => format!("c{}", units.length),
        };
        // mass/h over (length a/h)²: × h / a².
        units.column_density_cgs *= little_h.unwrap_or(1.0) / (a * a);
    }
    units
}

/// The sink particles of a PHANTOM dump (its second array block: x, y, z and the accretion
/// radius `h`), for marking on maps; none when the block is empty or lacks them.
fn phantom_sinks(dump: &Dump) -> Vec<[f64; 4]> {
    let Some(block) = dump.blocks.get(1).filter(|b| b.length > 0) else {
        return Vec::new();
    };
    let get = |tag: &str| block.get(tag).map(|v| v.to_f64());
    match (get("x"), get("y"), get("z")) {
        (Some(x), Some(y), Some(z)) => {
            let h = get("h").unwrap_or_else(|| vec![0.0; x.len()]);
            (0..x.len().min(y.len()).min(z.len()).min(h.len()))
                .map(|k| [x[k], y[k], z[k], h[k]])
                .collect()
        }
        _ => Vec::new(),
    }
}

/// PHANTOM dumps do not name their kernel; its hfact tells the usual choice (1.2 with the cubic
/// spline, 1.0 with the quintic, 1.3–1.6 with Wendland C4), as SPLASH guesses too.
fn kernel_for_hfact(hfact: f64) -> Kernel {
    if hfact < 1.1 {
        Kernel::QuinticM6
    } else if hfact > 1.25 {
        Kernel::WendlandC4
    } else {
        Kernel::CubicM4
    }
}

/// A Phasma HDF5 snapshot as render data, through the pipeline's own capture (the gas: fixed
/// boundary particles are left out; periodic boxes get their images per view).
pub fn from_snapshot(path: &Path) -> Result<FrameData, String> {
    snapshot_frame(path).map(|(frame, _)| frame)
}

/// [`from_snapshot`] with the snapshot's header (read once for both).
pub fn snapshot_frame(path: &Path) -> Result<(FrameData, snapshot::SnapshotHeader), String> {
    use crate::boundary::Domain;
    use crate::output::render_spec::{ArrayQuantity, QUANTITIES};
    let ours = hdf5_metno::File::open(path)
        .map(|f| f.link_exists("Phasma"))
        .map_err(|e| format!("{}: cannot open as HDF5: {e}", path.display()))?;
    if !ours {
        return Err(format!(
            "{}: an HDF5 file without a /Phasma group, so not a Phasma snapshot",
            path.display()
        ));
    }
    let header = snapshot::read_header(path)?;
    let kernel: Kernel = header
        .kernel
        .parse()
        .map_err(|_| format!("{}: unknown kernel '{}'", path.display(), header.kernel))?;
    // α where the snapshot has no α array (switch off): the scene file's alpha_max.
    let mut scene = crate::scene_file::SceneFile::from_text(
        &format!("{} (its stored scene file)", path.display()),
        &header.scene_toml,
        &header.run_name,
        &[],
    )
    .map_err(|e| e.to_string())?;
    let alpha_max = scene.scene.physics().shock.alpha_max;
    let f = hdf5_metno::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let group = f
        .group("Phasma")
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let read = |name: &str| -> Result<Vec<f64>, String> {
        group
            .attr(name)
            .and_then(|a| a.read_raw())
            .map_err(|e| format!("{}: /Phasma/{name}: {e}", path.display()))
            .and_then(|v: Vec<f64>| {
                if v.len() == 3 {
                    Ok(v)
                } else {
                    Err(format!(
                        "{}: /Phasma/{name} must hold 3 values",
                        path.display()
                    ))
                }
            })
    };
    let (lo, hi) = (read("BoxMin")?, read("BoxMax")?);
    let periodic: Vec<i32> = group
        .attr("Periodic")
        .and_then(|a| a.read_raw())
        .map_err(|e| format!("{}: /Phasma/Periodic: {e}", path.display()))?;
    if periodic.len() != 3 {
        return Err(format!(
            "{}: /Phasma/Periodic must hold 3 values",
            path.display()
        ));
    }
    let flags = [periodic[0] != 0, periodic[1] != 0, periodic[2] != 0];
    let all: Vec<Quantity> = QUANTITIES.iter().map(|q| q.1).collect();
    let at = (header.time, header.state.steps);
    macro_rules! load {
        ($v:ty) => {{
            let p = snapshot::read_particles::<$v>(path)?;
            let corner = |c: &[f64]| {
                let mut v = <$v as Vector>::ZERO;
                for k in 0..<$v as Vector>::DIM {
                    v[k] = c[k];
                }
                v
            };
            let domain = Domain::mixed(corner(&lo), corner(&hi), flags);
            // The built-in quantities and every component of the modules' arrays.
            let mut all = all.clone();
            for a in p.arrays.iter() {
                all.extend(
                    (0..a.width).map(|k| Quantity::Array(ArrayQuantity::of(&a.name, a.width, k))),
                );
            }
            let mut frame = FrameData::from_particles(&p, &domain, kernel, alpha_max, at, &all);
            if let Some(r) = header.state.record("sinks") {
                let sinks = crate::sinks::SinkRun::from_record(r)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                frame.set_sinks(&sinks.list);
            }
            frame
        }};
    }
    let frame = match header.dimension {
        1 => load!(crate::dim::V1),
        2 => load!(glam::DVec2),
        3 => load!(glam::DVec3),
        d => return Err(format!("{}: dimension {d}", path.display())),
    };
    Ok((frame, header))
}

/// The formats `phasma render` reads, told apart by their content, not their names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Phasma's own HDF5 snapshots (a `/Phasma` group).
    Phasma,
    /// Gadget-style HDF5: Gadget-2/3/4, SWIFT, GIZMO, AREPO.
    GadgetHdf5,
    /// Gadget's binary snapshots (SnapFormat 1 and 2).
    GadgetBinary,
    /// Tipsy files (Gasoline, ChaNGa).
    Tipsy,
    /// Particles as named columns: CSV or whitespace text with a header line.
    Text,
    /// A NumPy `.npy` structured array (or N × 3–5 reals: x y z m h).
    Npy,
    /// A NumPy `.npz` archive of such arrays, or of one 1D array per column.
    Npz,
    /// PHANTOM's native dumps.
    Phantom,
    /// PHANTOM's HDF5 dumps (`/header`, `/particles/xyz`).
    PhantomHdf5,
}

/// The names `--format` takes, with their formats.
pub const FORMATS: &[(&str, Format)] = &[
    ("phasma", Format::Phasma),
    ("gadget-hdf5", Format::GadgetHdf5),
    ("gadget-binary", Format::GadgetBinary),
    ("tipsy", Format::Tipsy),
    ("text", Format::Text),
    ("npy", Format::Npy),
    ("npz", Format::Npz),
    ("phantom", Format::Phantom),
    ("phantom-hdf5", Format::PhantomHdf5),
];

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Format, String> {
        FORMATS
            .iter()
            .find(|(name, _)| *name == s)
            .map(|(_, f)| *f)
            .ok_or_else(|| {
                format!(
                    "--format {s}: not a format ({})",
                    FORMATS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
    }
}

/// The format of `path`, from its first bytes and (for HDF5) its groups.
pub fn detect(path: &Path) -> Result<Format, String> {
    if !is_hdf5(path) {
        // The first bytes (and the size) tell the others apart: read once for every check.
        let len = std::fs::metadata(path).map_or(0, |m| if m.is_file() { m.len() } else { 0 });
        let mut head = vec![0u8; 4096];
        let got = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .unwrap_or(0);
        head.truncate(got);
        return Ok(if gadget_binary::sniff(&head).is_some() {
            Format::GadgetBinary
        } else if tipsy::fits(&head, len) {
            Format::Tipsy
        } else if columns::is_npy(&head) {
            Format::Npy
        } else if columns::is_npz(&head) {
            Format::Npz
        } else if columns::is_text_table(&head) {
            Format::Text
        } else {
            Format::Phantom
        });
    }
    let file = hdf5_metno::File::open(path)
        .map_err(|e| format!("{}: cannot open as HDF5: {e}", path.display()))?;
    if file.link_exists("Phasma") {
        Ok(Format::Phasma)
    } else if phantom_hdf5::is_phantom_hdf5(&file) {
        Ok(Format::PhantomHdf5)
    } else if gadget_hdf5::is_gadget_hdf5(&file) {
        Ok(Format::GadgetHdf5)
    } else {
        Err(format!(
            "{}: an HDF5 file that is neither a Phasma snapshot (no /Phasma group) nor in the \
             Gadget layout (no /Header with NumPart_ThisFile) nor a PHANTOM HDF5 dump (no \
             /particles/xyz): phasma render reads those, and PHANTOM's native dumps",
            path.display()
        ))
    }
}

/// Reads any supported file as render data, keeping the particle types named in `types`
/// (`--type`; each format's default where empty).
pub fn load(path: &Path, types: &[String]) -> Result<FrameData, String> {
    load_as(path, types, None)
}

/// [`load`] as `format` (`--format`), or as detected where `None`.
pub fn load_as(path: &Path, types: &[String], format: Option<Format>) -> Result<FrameData, String> {
    let format = match format {
        Some(f) => f,
        None => detect(path)?,
    };
    match format {
        Format::Phasma => {
            if !types.is_empty() {
                tracing::warn!(
                    "{}: a Phasma snapshot's gas (and dust) are drawn; --type is for other formats",
                    path.display()
                );
            }
            from_snapshot(path)
        }
        Format::GadgetHdf5 => {
            let snap = gadget_hdf5::Snapshot::open(path)?;
            from_gadget(&snap, &gadget_types(types, &snap.header)?)
        }
        Format::GadgetBinary | Format::Tipsy => {
            let (header, parts) = if format == Format::Tipsy {
                tipsy::read(path)?
            } else {
                gadget_binary::read(path)?
            };
            let chosen = gadget_types(types, &header)?;
            // Each type is handed over once (not copied).
            let parts = std::cell::RefCell::new(parts);
            gadget_frame(path, &header, &chosen, &|t| {
                Ok(std::mem::take(&mut parts.borrow_mut()[t]))
            })
        }
        Format::Text => from_columns(path, &columns::read_text(path)?),
        Format::Npy => from_columns(path, &columns::read_npy(path)?),
        Format::Npz => from_columns(path, &columns::read_npz(path)?),
        Format::PhantomHdf5 => from_phantom(&phantom_hdf5::read(path)?, &parse_types(types)?),
        Format::Phantom => from_phantom(
            &Dump::read(path).map_err(|e| e.to_string())?,
            &parse_types(types)?,
        ),
    }
}

/// Parses particle type names ("gas", "dust", ..., or "all") into PHANTOM type numbers.
pub fn parse_types(names: &[String]) -> Result<Vec<i64>, String> {
    if names.is_empty() {
        return Ok(vec![1]);
    }
    let mut out = Vec::new();
    for n in names {
        if n == "all" {
            return Ok((1..=64).collect());
        }
        match (1..=7).find(|&t| phantom::type_name(t) == n.as_str()) {
            Some(t) => out.push(t),
            None => {
                return Err(format!(
                    "--type {n}: unknown particle type (gas, boundary, star, dark matter, bulge, dust, dead, or all)"
                ));
            }
        }
    }
    Ok(out)
}

/// What `phasma render` made.
pub struct Rendered {
    pub frames: Vec<PathBuf>,
    pub movies: Vec<Movie>,
}

/// The snapshots among `files`, in order: the parts of a multi-file snapshot (`NAME.0.hdf5`,
/// `NAME.1.hdf5`, …, as a shell's `NAME.*.hdf5` gives them) are one snapshot, read together;
/// and where SWIFT's virtual file `NAME.hdf5` is given with its parts, the parts are left out
/// (it holds the same particles).
fn distinct_snapshots(files: &[PathBuf]) -> Vec<PathBuf> {
    let virtual_stems: Vec<PathBuf> = files
        .iter()
        .filter(|f| gadget_hdf5::is_virtual(f))
        .map(|f| f.with_extension(""))
        .collect();
    let mut seen = std::collections::HashSet::new();
    files
        .iter()
        .filter(|f| {
            // NAME.k.hdf5 → NAME, to compare with the virtual files' NAME.
            let stem = f.with_extension("").with_extension("");
            let part = f.with_extension("").extension().is_some_and(|k| {
                !k.is_empty() && k.to_string_lossy().bytes().all(|b| b.is_ascii_digit())
            });
            let covered = part && virtual_stems.contains(&stem);
            if covered {
                tracing::info!(
                    "{}: drawn from its virtual file {}.hdf5",
                    f.display(),
                    stem.display()
                );
            }
            !covered
        })
        .map(|f| {
            gadget_hdf5::snapshot_key(f)
                .or_else(|| gadget_binary::snapshot_key(f))
                .unwrap_or_else(|| f.clone())
        })
        .filter(|f| seen.insert(f.clone()))
        .collect()
}

/// Renders every snapshot with every spec: frame k of render NAME is snapshot k (in the order
/// given).
pub fn run(req: &RenderRequest) -> Result<Rendered, String> {
    if req.files.is_empty() {
        return Err("no files to render".into());
    }
    let (mut specs, figure_specs) = specs(req)?;
    if let Some(b) = req.backend {
        specs.iter_mut().for_each(|s| s.backend = b);
    }
    let files = distinct_snapshots(&req.files);
    std::fs::create_dir_all(&req.out)
        .map_err(|e| format!("cannot create {}: {e}", req.out.display()))?;
    // The folder is ours while we draw (a run writing there would mix its frames with these).
    let _lock = folder::FolderLock::take(&req.out)?;
    folder::remove_temporaries(&req.out)?;
    let figures = std::sync::Mutex::new(FigureMaker::new(&figure_specs));
    let per_frame: Vec<String> = figures
        .lock()
        .expect("not poisoned")
        .per_frame()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let names: Vec<&str> = specs
        .iter()
        .map(|s| s.name.as_str())
        .chain(per_frame.iter().map(String::as_str))
        .collect();
    folder::remove_later_frames(&req.out, &names, files.len())?;
    let results: Vec<Result<Vec<PathBuf>, String>> = files
        .par_iter()
        .enumerate()
        .map(|(k, path)| {
            let data = load_as(path, &req.types, req.format)?;
            if data.is_empty() {
                return Err(format!(
                    "{}: no particles of the chosen types",
                    path.display()
                ));
            }
            let mut written = Vec::new();
            let mut drawn = Vec::new();
            for spec in &specs {
                frames::check_spec(spec, data.dim)?;
                let f = frames::draw(spec, &data, None, k, &req.out)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                written.push(f.path);
                if let Some(panel) = f.panel {
                    drawn.push((spec, panel));
                }
            }
            let drawn: Vec<_> = drawn.iter().map(|(s, p)| (*s, p)).collect();
            let composed = figures
                .lock()
                .expect("not poisoned")
                .frame(&drawn, data.time, k, &req.out);
            for c in composed {
                let (name, _) = c.map_err(|e| format!("{}: {e}", path.display()))?;
                written.push(req.out.join(format!("{name}_{k:05}.png")));
            }
            Ok(written)
        })
        .collect();
    let mut written = Vec::new();
    for r in results {
        written.extend(r?);
    }
    let mut figures = figures.into_inner().expect("not poisoned");
    // The frames are written: a time sequence that cannot be drawn is a warning, not a failure.
    match figures.finish(&specs, &req.out) {
        Ok(paths) => written.extend(paths),
        Err(e) => tracing::warn!("{e}"),
    }
    let mut movies = Vec::new();
    if req.movie && files.len() > 1 {
        for name in names {
            movies.push(movie::make(&req.out, name, req.fps, true, files.len())?);
        }
    }
    Ok(Rendered {
        frames: written,
        movies,
    })
}

/// `--list` of a Gadget-family snapshot: code, counts per type, header, units, each type's
/// datasets (of the first file).
fn list_gadget(path: &Path) -> Result<String, String> {
    use std::fmt::Write;
    let snap = gadget_hdf5::Snapshot::open(path)?;
    let h = &snap.header;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} snapshot (Gadget-style HDF5) in {} file{}",
        path.display(),
        h.code.name(),
        h.files.len(),
        if h.files.len() == 1 { "" } else { "s" }
    );
    let counts: Vec<String> = h
        .present()
        .into_iter()
        .map(|t| format!("{} {}", h.total[t], h.type_name(t)))
        .collect();
    let _ = writeln!(s, "particles: {}", counts.join(", "));
    let _ = writeln!(
        s,
        "time {}, redshift {}, box {:?}, dimension {}, mass table {:?}",
        h.time, h.redshift, h.box_size, h.dimension, h.mass_table
    );
    match h.units {
        Some((l, m)) => {
            let _ = writeln!(s, "units: length {l} cm, mass {m} g");
        }
        None => {
            let _ = writeln!(s, "units: not stated (code units)");
        }
    }
    if h.cosmological {
        let _ = writeln!(
            s,
            "cosmological: comoving coordinates, a = {}, h = {}",
            h.time,
            h.hubble.map_or("not stated".into(), |v| v.to_string())
        );
    }
    if let Some(k) = &h.kernel {
        let _ = writeln!(s, "kernel: {k}");
    }
    let f = hdf5_metno::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    for t in 0..h.total.len() {
        let Ok(g) = f.group(&format!("PartType{t}")) else {
            continue;
        };
        for name in g.member_names().unwrap_or_default() {
            if let Ok(d) = g.dataset(&name) {
                let _ = writeln!(s, "  PartType{t}/{name} {:?}", d.shape());
            }
        }
    }
    Ok(s)
}

/// `phasma render --list`: the header and the arrays of a file, as text.
pub fn list(path: &Path) -> Result<String, String> {
    list_as(path, None)
}

/// [`list`] as `format` (`--format`), or as detected where `None`.
pub fn list_as(path: &Path, format: Option<Format>) -> Result<String, String> {
    use std::fmt::Write;
    let mut s = String::new();
    let format = match format {
        Some(f) => f,
        None => detect(path)?,
    };
    match format {
        Format::GadgetHdf5 => return list_gadget(path),
        f @ (Format::GadgetBinary | Format::Tipsy) => {
            let (h, parts) = if f == Format::Tipsy {
                tipsy::read(path)?
            } else {
                gadget_binary::read(path)?
            };
            let counts: Vec<String> = h
                .present()
                .into_iter()
                .map(|t| format!("{} {}", h.total[t], h.type_name(t)))
                .collect();
            let fields = |p: &gadget_hdf5::Particles| {
                let mut f = vec!["POS", "MASS"];
                for (name, has) in [
                    ("VEL", p.vel.is_some()),
                    ("ID", p.id.is_some()),
                    ("U", p.u.is_some()),
                    ("RHO", p.rho.is_some()),
                    ("HSML", p.h.is_some()),
                ] {
                    if has {
                        f.push(name);
                    }
                }
                f.join(" ")
            };
            return Ok(format!(
                "{}: {} in {} file{}\nparticles: {}\ntime {}, redshift {}, box {}, mass table \
                 {:?}\ngas fields: {}\n",
                path.display(),
                if f == Format::Tipsy {
                    "tipsy file"
                } else {
                    "Gadget binary snapshot"
                },
                h.files.len(),
                if h.files.len() == 1 { "" } else { "s" },
                counts.join(", "),
                h.time,
                h.redshift,
                h.box_size[0],
                h.mass_table,
                fields(&parts[0])
            ));
        }
        f @ (Format::Text | Format::Npy | Format::Npz) => {
            let (cols, what) = match f {
                Format::Npy => (columns::read_npy(path)?, "NumPy array"),
                Format::Npz => (columns::read_npz(path)?, "NumPy archive"),
                _ => (columns::read_text(path)?, "text table"),
            };
            return Ok(format!(
                "{}: {what} of {} rows, columns: {}\n",
                path.display(),
                cols.rows(),
                cols.names.join(" ")
            ));
        }
        _ => {}
    }
    if format == Format::Phasma {
        let h = snapshot::read_header(path)?;
        let _ = writeln!(
            s,
            "{}: Phasma snapshot {} of scene {}",
            path.display(),
            h.dump_index,
            h.scene_name
        );
        let _ = writeln!(
            s,
            "dimension {}, time {}, step {}, kernel {}, hfact {}, gamma {}",
            h.dimension, h.time, h.state.steps, h.kernel, h.hfact, h.gamma
        );
        let f = hdf5_metno::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let gas = f
            .group("PartType0")
            .map_err(|e| format!("{}: {e}", path.display()))?;
        for name in gas.member_names().unwrap_or_default() {
            if let Ok(d) = gas.dataset(&name) {
                let _ = writeln!(s, "  PartType0/{name} {:?}", d.shape());
            }
        }
        return Ok(s);
    }
    let d = if format == Format::PhantomHdf5 {
        phantom_hdf5::read(path)?
    } else {
        Dump::read(path).map_err(|e| e.to_string())?
    };
    if format == Format::PhantomHdf5 {
        let _ = writeln!(s, "{}: PHANTOM HDF5 dump", path.display());
    } else {
        let _ = writeln!(
            s,
            "{}: PHANTOM {} dump, {}-endian, default real*{}",
            path.display(),
            if d.full { "full" } else { "small" },
            if d.big_endian { "big" } else { "little" },
            d.default_real
        );
    }
    let _ = writeln!(s, "file id: {}", d.file_id);
    let (ud, um, ut) = d.units();
    let _ = writeln!(s, "units: udist {ud} cm, umass {um} g, utime {ut} s");
    let counts: Vec<String> = d
        .npartoftype()
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(t, n)| format!("{n} {}", phantom::type_name(t as i64 + 1)))
        .collect();
    let _ = writeln!(s, "particles: {}", counts.join(", "));
    let _ = writeln!(s, "header:");
    for (tag, v) in &d.header {
        let _ = match v {
            phantom::HeaderValue::Int(i) => writeln!(s, "  {tag} = {i}"),
            phantom::HeaderValue::Real(x) => writeln!(s, "  {tag} = {x}"),
        };
    }
    for (b, block) in d.blocks.iter().enumerate() {
        let _ = writeln!(s, "block {} ({} entries):", b + 1, block.length);
        for a in &block.arrays {
            let _ = writeln!(
                s,
                "  {:16} {} × {}",
                a.tag,
                a.values.type_name(),
                a.values.len()
            );
        }
    }
    Ok(s)
}
