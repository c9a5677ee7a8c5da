//! Frames: a copy of the arrays the renders need (taken between steps, so the solver can go on),
//! and the drawing of one configured render of that copy into a PNG (and optionally its grid).

use crate::boundary::Domain;
use crate::dim::Vector;
use crate::integrate::Simulation;
use crate::output::render_spec::{
    Contours, FigureSpec, Follow, FrameStyle, Plane, ProfileAxis, Quantity, RenderKind, RenderSpec,
    SpinAxis, VectorStyle, Vectors,
};
use crate::particles::{ParticleKind, Particles as SphParticles};
use glam::DVec3;
use phasma_render::streamlines::VectorField;
use phasma_render::{
    Annotation, ColourScale, Kernel, Limits, LinePlot, Particles, RenderOptions, Style1D, View,
};
use std::path::{Path, PathBuf};

/// An analytic profile q(x, t), made once per run and shared with the render thread.
pub type ExactProfile = std::sync::Arc<dyn Fn(f64, f64) -> f64 + Send + Sync>;

/// The gas particles' arrays at one time, copied out of the simulation.
#[derive(Clone, Debug, Default)]
pub struct FrameData {
    pub dim: usize,
    pub time: f64,
    /// What `time` is, for the legend: "t", or "z" (the redshift) for a cosmological snapshot.
    pub time_name: &'static str,
    pub step: u64,
    pub kernel: Kernel,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub m: Vec<f64>,
    pub h: Vec<f64>,
    pub rho: Vec<f64>,
    /// Particle IDs of the first `real` entries (for a stable subset in the rerun log).
    pub id: Vec<u32>,
    /// How many entries are particles; the rest are periodic images of them.
    pub real: usize,
    /// Which axes are periodic, and the box.
    pub periodic: [bool; 3],
    pub box_min: DVec3,
    pub box_max: DVec3,
    /// The kernel's support radius in units of h.
    pub reach: f64,
    /// Physical units of the data, where known (PHANTOM dumps carry them).
    pub units: Option<Units>,
    /// The other quantities the renders asked for.
    pub fields: Vec<(Quantity, Vec<f64>)>,
    /// Two-fluid dust: the dust particles' own frame (ρ is the dust density), which renders of
    /// the dust density draw.
    pub dust: Option<Box<FrameData>>,
    /// This is such a frame of dust particles.
    pub is_dust: bool,
    /// Sink particles, marked on maps as dots: (x, y, z, accretion radius).
    pub sinks: Vec<[f64; 4]>,
}

/// Physical units of a data set: how axes are labelled and how column densities are converted.
#[derive(Clone, Debug, PartialEq)]
pub struct Units {
    /// The length unit's name for axis labels ("au", "pc", "cm"...).
    pub length: String,
    /// Column density in g cm⁻² per code unit (umass / udist²).
    pub column_density_cgs: f64,
}

impl Units {
    /// Names the length unit `udist` (cm) when it is a familiar one (to 1e-4), else in cm.
    pub fn from_cgs(udist: f64, umass: f64) -> Units {
        const KNOWN: &[(&str, f64)] = &[
            ("cm", 1.0),
            ("m", 1e2),
            ("km", 1e5),
            ("R_⊙", 6.957e10),
            ("au", 1.495978707e13),
            ("ly", 9.4607304725808e17),
            ("pc", 3.0856775814913673e18),
            ("kpc", 3.0856775814913673e21),
            ("Mpc", 3.085_677_581_491_367e24),
        ];
        let length = KNOWN
            .iter()
            .find(|(_, v)| (udist / v - 1.0).abs() < 1e-4)
            .map_or_else(|| format!("{udist:.4e} cm"), |(n, _)| n.to_string());
        Units {
            length,
            column_density_cgs: umass / (udist * udist),
        }
    }
}

/// The value of `q` for particle `i`.
fn value<V: Vector>(p: &SphParticles<V>, alpha_max: f64, q: Quantity, i: usize) -> f64 {
    match q {
        Quantity::Density => p.rho[i],
        Quantity::Pressure => p.p[i],
        Quantity::ThermalEnergy => p.u.as_ref().map_or(0.0, |u| u[i]),
        Quantity::Speed => p.v[i].length(),
        Quantity::Vx => p.v[i][0],
        Quantity::Vy if V::DIM >= 2 => p.v[i][1],
        Quantity::Vz if V::DIM >= 3 => p.v[i][2],
        Quantity::Vy | Quantity::Vz => 0.0,
        Quantity::SmoothingLength => p.h[i],
        Quantity::Alpha => p.alpha.as_ref().map_or(alpha_max, |a| a[i]),
        Quantity::DivV => p.divv[i],
        Quantity::SoundSpeed => p.cs[i],
        Quantity::DustFraction => p.dust_fraction(i),
        Quantity::DustDensity => p.dust_fraction(i) * p.rho[i],
        Quantity::GasDensity => (1.0 - p.dust_fraction(i)) * p.rho[i],
        Quantity::Array(_) => unreachable!("module arrays are captured whole"),
    }
}

/// Checks that the particles hold every module array `specs` show (a misspelt name is reported
/// before the run starts, with the arrays there are).
pub fn check_arrays<V: Vector>(specs: &[RenderSpec], p: &SphParticles<V>) -> Result<(), String> {
    for spec in specs {
        let Quantity::Array(a) = spec.quantity else {
            continue;
        };
        let found = p.arrays.find(a.array).map(|id| p.arrays.width(id));
        if found.is_none_or(|w| a.component >= w) {
            let have: Vec<String> = p
                .arrays
                .iter()
                .map(|a| format!("{} ({} components)", a.name, a.width))
                .collect();
            return Err(format!(
                "render '{}': quantity {} is no built-in quantity, and the run's physics have {}",
                spec.name,
                a.text,
                if have.is_empty() {
                    "no arrays".to_string()
                } else {
                    format!("the arrays {}", have.join(", "))
                }
            ));
        }
    }
    Ok(())
}

impl FrameData {
    /// Copies positions, masses, h, ρ and `quantities` of the gas particles (boundary particles
    /// are left out, as SPLASH leaves out PHANTOM's boundary type).
    pub fn capture<V: Vector>(sim: &Simulation<V>, quantities: &[Quantity]) -> FrameData {
        let mut frame = FrameData::from_particles(
            &sim.particles,
            &sim.domain,
            sim.hydro.kernel,
            sim.hydro.shock.alpha_max,
            (sim.time, sim.steps),
            quantities,
        );
        frame.set_sinks(sim.sinks().map_or(&[][..], |s| &s.list[..]));
        frame
    }

    /// Marks `sinks` on this frame's maps (and its dust frame's).
    pub fn set_sinks(&mut self, sinks: &[crate::sinks::Sink]) {
        self.sinks = sinks
            .iter()
            .map(|s| [s.x.x, s.x.y, s.x.z, s.accretion_radius])
            .collect();
        if let Some(d) = self.dust.as_mut() {
            d.sinks = self.sinks.clone();
        }
    }

    /// The same from particles and their domain (a running simulation's, or a snapshot's);
    /// `alpha_max` is α where the particles carry none (switch off); `at` is (time, step).
    pub fn from_particles<V: Vector>(
        p: &SphParticles<V>,
        domain: &Domain<V>,
        kernel: Kernel,
        alpha_max: f64,
        at: (f64, u64),
        quantities: &[Quantity],
    ) -> FrameData {
        let gas: Vec<usize> = match &p.kind {
            Some(k) => (0..p.len())
                .filter(|&i| k[i] == ParticleKind::Gas)
                .collect(),
            None => (0..p.len()).collect(),
        };
        let dust: Vec<usize> = match &p.kind {
            Some(k) => (0..p.len())
                .filter(|&i| k[i] == ParticleKind::Dust)
                .collect(),
            None => Vec::new(),
        };
        let mut frame = Self::from_selection(p, &gas, domain, kernel, alpha_max, at, quantities);
        if !dust.is_empty() {
            let mut d = Self::from_selection(p, &dust, domain, kernel, alpha_max, at, quantities);
            d.is_dust = true;
            frame.dust = Some(Box::new(d));
        }
        frame
    }

    /// The frame of the particles `gas` (indices into `p`).
    fn from_selection<V: Vector>(
        p: &SphParticles<V>,
        gas: &[usize],
        domain: &Domain<V>,
        kernel: Kernel,
        alpha_max: f64,
        at: (f64, u64),
        quantities: &[Quantity],
    ) -> FrameData {
        let axis = |k: usize| -> Vec<f64> {
            if k < V::DIM {
                gas.iter().map(|&i| p.x[i][k]).collect()
            } else {
                Vec::new()
            }
        };
        let pick = |v: &[f64]| -> Vec<f64> { gas.iter().map(|&i| v[i]).collect() };
        let mut fields = Vec::new();
        for &q in quantities {
            if q == Quantity::Density || fields.iter().any(|(f, _)| *f == q) {
                continue;
            }
            if let Quantity::Array(a) = q {
                // A module's array: captured when the particles have it (else the render says so).
                if let Some(id) = p.arrays.find(a.array)
                    && a.component < p.arrays.width(id)
                {
                    let k = a.component;
                    fields.push((q, gas.iter().map(|&i| p.arrays.row(id, i)[k]).collect()));
                }
                continue;
            }
            fields.push((q, gas.iter().map(|&i| value(p, alpha_max, q, i)).collect()));
        }
        let corner = |c: V| {
            DVec3::new(
                c[0],
                if V::DIM > 1 { c[1] } else { 0.0 },
                if V::DIM > 2 { c[2] } else { 0.0 },
            )
        };
        FrameData {
            dim: V::DIM,
            time: at.0,
            time_name: "t",
            step: at.1,
            kernel,
            x: axis(0),
            y: axis(1),
            z: axis(2),
            m: pick(&p.m),
            h: pick(&p.h),
            rho: pick(&p.rho),
            id: gas.iter().map(|&i| p.id[i]).collect(),
            real: gas.len(),
            periodic: std::array::from_fn(|k| k < V::DIM && domain.is_periodic(k)),
            box_min: corner(domain.min),
            box_max: corner(domain.max),
            reach: kernel.radius(),
            units: None,
            fields,
            dust: None,
            is_dust: false,
            sinks: Vec::new(),
        }
    }

    /// The box (lower, upper corner) when every axis is periodic: the natural extent of a map.
    fn box_extent(&self) -> Option<(DVec3, DVec3)> {
        (0..self.dim)
            .all(|k| self.periodic[k])
            .then_some((self.box_min, self.box_max))
    }

    /// A copy with the periodic images, in the periodic axes flagged in `axes`, of the particles
    /// within a kernel support of a face: maps of a periodic box are then complete up to its
    /// edges. Projections ask for the two in-plane axes only (images along the line of sight
    /// would count mass twice); slices for all.
    pub fn with_periodic_images(&self, axes: [bool; 3]) -> Option<FrameData> {
        let axes: [bool; 3] = std::array::from_fn(|k| axes[k] && self.periodic[k]);
        if !axes.iter().any(|&a| a) {
            return None;
        }
        let size = self.box_max - self.box_min;
        let mut out = self.clone();
        let coords = |d: &FrameData, i: usize| {
            [
                d.x[i],
                d.y.get(i).copied().unwrap_or(0.0),
                d.z.get(i).copied().unwrap_or(0.0),
            ]
        };
        for i in 0..self.real {
            let (x, r) = (coords(self, i), self.reach * self.h[i]);
            // Per axis the shifts this particle needs: +L near the lower face, −L near the upper
            // one (both when its kernel spans more than half the box); every combination of
            // them but no shift at all is an image.
            let shifts: [[f64; 3]; 3] = std::array::from_fn(|k| {
                let near_lower = axes[k] && x[k] - self.box_min[k] < r;
                let near_upper = axes[k] && self.box_max[k] - x[k] < r;
                [
                    0.0,
                    if near_lower { size[k] } else { f64::NAN },
                    if near_upper { -size[k] } else { f64::NAN },
                ]
            });
            for combo in 1..27usize {
                let pick = [combo % 3, (combo / 3) % 3, combo / 9];
                let s: [f64; 3] = std::array::from_fn(|k| shifts[k][pick[k]]);
                if s.iter().any(|v| v.is_nan()) {
                    continue;
                }
                out.x.push(x[0] + s[0]);
                if self.dim >= 2 {
                    out.y.push(x[1] + s[1]);
                }
                if self.dim >= 3 {
                    out.z.push(x[2] + s[2]);
                }
                out.m.push(self.m[i]);
                out.h.push(self.h[i]);
                out.rho.push(self.rho[i]);
                for (f, (_, src)) in out.fields.iter_mut().zip(&self.fields) {
                    f.1.push(src[i]);
                }
            }
        }
        Some(out)
    }

    /// The particles themselves, without their periodic images.
    pub fn real(&self) -> usize {
        self.real
    }

    pub fn len(&self) -> usize {
        self.m.len()
    }

    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }

    pub fn quantity(&self, q: Quantity) -> Option<&[f64]> {
        if q == Quantity::Density || (q == Quantity::DustDensity && self.is_dust) {
            return Some(&self.rho);
        }
        self.fields
            .iter()
            .find(|(f, _)| *f == q)
            .map(|(_, v)| v.as_slice())
    }

    /// The values `spec` shows, or an error naming what the data does hold.
    fn required(&self, spec: &RenderSpec) -> Result<&[f64], String> {
        self.quantity(spec.quantity).ok_or_else(|| {
            let held: Vec<&str> = std::iter::once("density")
                .chain(self.fields.iter().map(|(q, _)| q.name()))
                .collect();
            format!(
                "render '{}': the particles have no quantity {} (they have {})",
                spec.name,
                spec.quantity.name(),
                held.join(", ")
            )
        })
    }

    fn position(&self, i: usize) -> DVec3 {
        DVec3::new(
            self.x[i],
            if self.dim >= 2 { self.y[i] } else { 0.0 },
            if self.dim >= 3 { self.z[i] } else { 0.0 },
        )
    }

    fn particles(&self) -> Particles<'_> {
        let p = match self.dim {
            3 => Particles::new_3d(&self.x, &self.y, &self.z, &self.m, &self.h),
            _ => Particles::new_2d(&self.x, &self.y, &self.m, &self.h),
        };
        p.with_density(&self.rho)
    }
}

/// What drawing one frame produced.
pub struct RenderedFrame {
    pub path: PathBuf,
    /// The image as written (for the rerun log).
    pub image: image::RgbImage,
    /// L1 error against the analytic profile, where one was drawn.
    pub l1: Option<f64>,
    /// The map and what was drawn over it (maps only), for figures made of several.
    pub panel: Option<MapPanel>,
}

/// Checks that `spec` can be drawn for data of dimension `dim` (before the run starts).
pub fn check_spec(spec: &RenderSpec, dim: usize) -> Result<(), String> {
    let fail = |why: &str| Err(format!("render '{}': {why}", spec.name));
    if spec.vectors != Vectors::None && spec.kind == RenderKind::Profile {
        return fail("vectors are drawn over maps, not profiles");
    }
    if spec.contours != Contours::None && spec.kind == RenderKind::Profile {
        return fail("contours are drawn over maps, not profiles");
    }
    if spec.camera.moves() && spec.kind == RenderKind::Profile {
        return fail("camera paths (spin_axis, zoom, follow) move maps, not profiles");
    }
    if spec.camera.spin_axis != SpinAxis::None && dim != 3 {
        return fail("a camera spin turns 3D data (2D data are drawn in their own plane)");
    }
    match spec.kind {
        RenderKind::Profile => Ok(()),
        _ if dim == 1 => fail("1D data can only be drawn as a profile (type = \"profile\")"),
        RenderKind::Slice if dim == 2 => fail(
            "a cross section needs 3D data (2D data are drawn directly: type = \"column\" or \"projection\")",
        ),
        _ => Ok(()),
    }
}

/// The view of a map render at the frame's time: plane, extra rotation, the camera's spin, and
/// the extent (given, or the particles' bounding box in view coordinates, widened to the pixel
/// aspect ratio so pixels stay square), centred on the camera's target and zoomed.
fn view_for(spec: &RenderSpec, data: &FrameData) -> Result<View, String> {
    let [w, h] = spec.pixels;
    let camera = &spec.camera;
    let rotation = spec.plane.rotation(spec.rotation) * camera.spin(data.time);
    let view = match (spec.extent, data.box_extent()) {
        (Some([x0, x1, y0, y1]), _) => View::new([x0, x1], [y0, y1], w, h).with_rotation(rotation),
        // A periodic box: its corners.
        (None, Some((a, b))) => View::framing(
            rotation,
            (0..8).map(|k| {
                DVec3::new(
                    if k & 1 == 0 { a.x } else { b.x },
                    if k & 2 == 0 { a.y } else { b.y },
                    if k & 4 == 0 { a.z } else { b.z },
                )
            }),
            w,
            h,
        ),
        (None, None) => View::framing(rotation, (0..data.real()).map(|i| data.position(i)), w, h),
    };
    let mut view = view.with_slice(spec.slice_z);
    if !camera.moves() {
        return Ok(view);
    }
    let target = match camera.follow {
        Follow::None => None,
        Follow::DensityMax => (0..data.real())
            .max_by(|&a, &b| data.rho[a].total_cmp(&data.rho[b]))
            .map(|i| data.position(i)),
        Follow::Sink(k) => match data.sinks.get(k - 1) {
            Some(s) => Some(DVec3::new(s[0], s[1], s[2])),
            None => {
                return Err(format!(
                    "render '{}': follow = \"sink:{k}\", but the data have {} sink{}",
                    spec.name,
                    data.sinks.len(),
                    if data.sinks.len() == 1 { "" } else { "s" }
                ));
            }
        },
    };
    // 2D data are drawn in their own plane.
    let target = target.map(|r| if data.dim == 3 { view.to_view(r) } else { r });
    let [x0, x1] = view.x_range;
    let [y0, y1] = view.y_range;
    let (cx, cy) = target.map_or((0.5 * (x0 + x1), 0.5 * (y0 + y1)), |t| (t.x, t.y));
    let half = 0.5 / camera.magnification(data.time);
    view.x_range = [cx - half * (x1 - x0), cx + half * (x1 - x0)];
    view.y_range = [cy - half * (y1 - y0), cy + half * (y1 - y0)];
    if let Some(t) = target.filter(|_| data.dim == 3) {
        view.slice_z += t.z;
    }
    Ok(view)
}

fn axis_names(spec: &RenderSpec, units: Option<&Units>) -> (String, String) {
    let (x, y) = if spec.rotation != [0.0; 3] || spec.camera.spin_axis != SpinAxis::None {
        ("x'", "y'")
    } else {
        match spec.plane {
            Plane::Xy => ("x", "y"),
            Plane::Xz => ("x", "z"),
            Plane::Yz => ("y", "z"),
        }
    };
    match units {
        Some(u) => (format!("{x} [{}]", u.length), format!("{y} [{}]", u.length)),
        None => (x.into(), y.into()),
    }
}

/// Decades shown on a log colour scale whose limits are automatic.
pub const MAX_DECADES: i32 = 4;

/// The colours of a map: the named colour map, linear or log, between fixed limits or (where
/// none are given) percentiles of the map's pixels. A log scale from percentiles would reach
/// down into the kernel tails at the edge of the matter: it shows at most [`MAX_DECADES`]
/// below the top.
pub fn colour_scale(
    map: &str,
    log: bool,
    limits: Option<[f64; 2]>,
    grid: &phasma_render::Grid,
) -> Result<ColourScale, phasma_render::RenderError> {
    let mut colours = ColourScale::named(map)?;
    if log {
        colours = colours.log();
    }
    Ok(match limits {
        Some([lo, hi]) => colours.with_limits(Limits::Fixed(lo, hi)),
        None if log => {
            let (lo, hi) = colours.resolve(grid)?;
            colours.with_limits(Limits::Fixed(lo.max(hi * 10f64.powi(-MAX_DECADES)), hi))
        }
        None => colours,
    })
}

/// A map drawn for a frame, with what goes over it, before it becomes a picture: alone
/// ([`draw`]) or as a panel of a multi-panel figure ([`compose`]).
#[derive(Clone, Debug)]
pub struct MapPanel {
    pub grid: phasma_render::Grid,
    /// The render's own colours (its limits resolved where they are automatic).
    pub colours: ColourScale,
    /// Axis and colour-bar labels, and the time.
    pub annotation: Annotation,
    markers: Vec<phasma_render::plot::Marker>,
    vectors: Option<(VectorField, VectorStyle, usize)>,
    contours: Option<(phasma_render::Grid, Vec<f64>)>,
}

impl MapPanel {
    /// Sinks, contours and vectors over the map drawn in pixel rectangle `rect` of `img`.
    pub fn decorate(&self, img: &mut image::RgbImage, rect: [u32; 4]) {
        phasma_render::plot::mark(img, rect, &self.grid, &self.markers);
        if let Some((field, levels)) = &self.contours {
            phasma_render::plot::contours(img, rect, field, levels);
        }
        if let Some((field, style, cells)) = &self.vectors {
            let cell = f64::from(rect[2] - rect[0]) / *cells as f64;
            match style {
                // The longest arrow spans 90 % of a cell.
                VectorStyle::Arrows => phasma_render::plot::arrows(
                    img,
                    rect,
                    &self.grid,
                    &arrows_of(field),
                    0.9 * cell,
                ),
                // Lines a cell apart.
                VectorStyle::Streamlines => {
                    phasma_render::streamlines::streamlines(img, rect, field, cell);
                }
            }
        }
    }
}

/// Draws `spec` from `data` into `dir/NAME_{index:05}.png` (and .npy if asked), atomically.
pub fn draw(
    spec: &RenderSpec,
    data: &FrameData,
    exact: Option<&ExactProfile>,
    index: usize,
    dir: &Path,
) -> Result<RenderedFrame, String> {
    let path = dir.join(format!("{}_{index:05}.png", spec.name));
    let fail = |e: phasma_render::RenderError| format!("render '{}': {e}", spec.name);
    if spec.kind == RenderKind::Profile {
        return draw_profile(spec, dust_or(spec, data), exact, path);
    }
    let t0 = std::time::Instant::now();
    let panel = map_panel(spec, data)?;
    let t_grid = t0.elapsed();
    let (mut image, rect) = match spec.style {
        FrameStyle::Publication => {
            let (image, layout) = phasma_render::figure(
                &panel.grid,
                &panel.colours,
                &panel.annotation,
                spec.figure_width as u32,
            )
            .map_err(fail)?;
            (image, layout.map)
        }
        FrameStyle::Bare => {
            let image = phasma_render::plot::bare(&panel.grid, &panel.colours).map_err(fail)?;
            let rect = [0, 0, image.width(), image.height()];
            (image, rect)
        }
    };
    panel.decorate(&mut image, rect);
    let t_image = t0.elapsed();
    phasma_render::output::write_png(&path, &image).map_err(fail)?;
    tracing::trace!(
        "{}: map {:.1} ms, picture {:.1} ms, PNG {:.1} ms",
        spec.name,
        1e3 * t_grid.as_secs_f64(),
        1e3 * (t_image - t_grid).as_secs_f64(),
        1e3 * (t0.elapsed() - t_image).as_secs_f64()
    );
    if spec.raw {
        phasma_render::output::write_npy(path.with_extension("npy"), &panel.grid).map_err(fail)?;
    }
    Ok(RenderedFrame {
        path,
        image,
        l1: None,
        panel: Some(panel),
    })
}

/// Two-fluid dust: the dust density is the dust particles' own.
fn dust_or<'a>(spec: &RenderSpec, data: &'a FrameData) -> &'a FrameData {
    match (&data.dust, spec.quantity) {
        (Some(dust), Quantity::DustDensity) => dust,
        _ => data,
    }
}

/// The map of `spec` (a column, projection or cross section) from `data`, with its colours,
/// labels and what goes over it.
pub fn map_panel(spec: &RenderSpec, data: &FrameData) -> Result<MapPanel, String> {
    let fail = |e: phasma_render::RenderError| format!("render '{}': {e}", spec.name);
    let data = dust_or(spec, data);
    let opts = RenderOptions::default()
        .with_kernel(data.kernel)
        .with_backend(spec.backend);
    let view = view_for(spec, data)?;
    // Periodic images for axis-aligned views: in-plane axes for projections, all for slices.
    let axis_aligned = spec.rotation == [0.0; 3] && spec.camera.spin_axis == SpinAxis::None;
    let in_plane = match spec.plane {
        Plane::Xy => [true, true, false],
        Plane::Xz => [true, false, true],
        Plane::Yz => [false, true, true],
    };
    let images = match spec.kind {
        _ if !axis_aligned && spec.kind != RenderKind::Slice => None,
        RenderKind::Slice => data.with_periodic_images([true; 3]),
        _ => data.with_periodic_images(in_plane),
    };
    let data = images.as_ref().unwrap_or(data);
    let particles = data.particles();
    let quantity = || data.required(spec);
    let (grid, bar) = match spec.kind {
        RenderKind::Column => {
            let mut g = phasma_render::column_density(&particles, &view, &opts).map_err(fail)?;
            if let Some(u) = &data.units {
                g.data.iter_mut().for_each(|v| *v *= u.column_density_cgs);
            }
            // In 2D the map is the simulation's own (per-area) density.
            let what = if data.dim == 3 {
                "column density"
            } else {
                "density"
            };
            match &data.units {
                Some(_) => (g, format!("{what} [g cm⁻²]")),
                None => (g, what.to_string()),
            }
        }
        RenderKind::Projection => {
            let g = phasma_render::project(&particles, quantity()?, spec.weighting, &view, &opts)
                .map_err(fail)?;
            let what = match spec.weighting {
                phasma_render::Weighting::ColumnIntegral => {
                    format!("∫ {} dz", spec.quantity.label())
                }
                phasma_render::Weighting::DensityWeighted => {
                    format!("⟨{}⟩ (density-weighted)", spec.quantity.label())
                }
                phasma_render::Weighting::Normalised => spec.quantity.label().to_string(),
            };
            (g, what)
        }
        RenderKind::Slice => {
            let g = if spec.quantity == Quantity::Density && !spec.normalised {
                phasma_render::slice_density(&particles, &view, &opts)
            } else {
                phasma_render::slice(&particles, quantity()?, spec.normalised, &view, &opts)
            }
            .map_err(fail)?;
            (g, format!("{} (slice)", spec.quantity.label()))
        }
        RenderKind::Profile => {
            return Err(format!(
                "render '{}': a profile is not a map (it cannot be a figure's panel)",
                spec.name
            ));
        }
    };
    let colours = colour_scale(&spec.colour_map, spec.log, spec.limits, &grid).map_err(fail)?;
    // Sinks as dots, at their place in the view (2D data: the plane itself).
    let markers: Vec<phasma_render::plot::Marker> = data
        .sinks
        .iter()
        .map(|s| {
            let r = if data.dim == 3 {
                view.to_view(DVec3::new(s[0], s[1], s[2]))
            } else {
                DVec3::new(s[0], s[1], 0.0)
            };
            phasma_render::plot::Marker {
                x: r.x,
                y: r.y,
                radius: s[3],
            }
        })
        .collect();
    let vectors = match spec.vectors {
        Vectors::None => None,
        Vectors::Velocity => Some((
            velocity_cells(spec, data, &particles, &view, &opts)?,
            spec.vector_style,
            spec.vector_cells,
        )),
    };
    let contours = contour_lines(spec, data, &particles, &view, &opts, &grid)?;
    let (xl, yl) = axis_names(spec, data.units.as_ref());
    let mut annotation = Annotation::new(&xl, &yl, &bar).with_time(data.time);
    annotation.time_name = data.time_name;
    Ok(MapPanel {
        grid,
        colours,
        annotation,
        markers,
        vectors,
        contours,
    })
}

/// Composes `panels` (each with the render it came from) into one figure at `path`: tiled
/// `figure.columns` across, one colour bar for all — the first panel's colour map, scale and
/// label, between its fixed limits or, where they are automatic, limits spanning every panel's.
/// Panels are titled with their render's name where `titles`; the time is shown on every panel
/// of a time sequence, on the first only where all show one time.
pub fn compose(
    figure: &FigureSpec,
    panels: &[(&RenderSpec, &MapPanel)],
    path: &Path,
) -> Result<image::RgbImage, String> {
    let fail = |e: phasma_render::RenderError| format!("figure '{}': {e}", figure.name);
    let (first_spec, first) = *panels
        .first()
        .ok_or_else(|| format!("figure '{}': no panels", figure.name))?;
    let colours = match first_spec.limits {
        Some(_) => first.colours.clone(),
        None => {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (_, p) in panels {
                let (a, b) = p.colours.resolve(&p.grid).map_err(fail)?;
                (lo, hi) = (lo.min(a), hi.max(b));
            }
            if first.colours.scale == phasma_render::Scale::Log {
                lo = lo.max(hi * 10f64.powi(-MAX_DECADES));
            }
            first.colours.clone().with_limits(Limits::Fixed(lo, hi))
        }
    };
    let one_time = panels
        .iter()
        .all(|(_, p)| p.annotation.time == first.annotation.time);
    let annotations: Vec<Annotation> = panels
        .iter()
        .enumerate()
        .map(|(k, (spec, p))| {
            let mut a = p.annotation.clone();
            if figure.titles {
                a.title = spec.name.clone();
            }
            if one_time && k > 0 {
                a.time = None;
            }
            a
        })
        .collect();
    let list: Vec<phasma_render::panels::Panel> = panels
        .iter()
        .zip(&annotations)
        .map(|((_, p), a)| phasma_render::panels::Panel {
            grid: &p.grid,
            annotation: a,
        })
        .collect();
    let columns = figure.columns_for(panels.len());
    let (mut image, layout) =
        phasma_render::panels::panels(&list, &colours, columns, figure.width as u32)
            .map_err(fail)?;
    for ((_, p), rect) in panels.iter().zip(&layout.maps) {
        p.decorate(&mut image, *rect);
    }
    phasma_render::output::write_png(path, &image).map_err(fail)?;
    Ok(image)
}

/// The field contours are drawn of (the map, or another quantity mapped as this render maps
/// its own) and the levels: given, or `contour_count` spread over the field's colour range
/// (log-spaced on a log scale), the range's ends left out.
fn contour_lines(
    spec: &RenderSpec,
    data: &FrameData,
    particles: &phasma_render::Particles,
    view: &View,
    opts: &RenderOptions,
    map: &phasma_render::Grid,
) -> Result<Option<(phasma_render::Grid, Vec<f64>)>, String> {
    let fail = |e: phasma_render::RenderError| format!("render '{}': contours: {e}", spec.name);
    let (field, limits) = match spec.contours {
        Contours::None => return Ok(None),
        Contours::Map => (map.clone(), spec.limits),
        Contours::Of(q) => {
            let values = data.quantity(q).ok_or_else(|| {
                format!(
                    "render '{}': contours of {}: the particles have no such quantity",
                    spec.name,
                    q.name()
                )
            })?;
            let grid = match spec.kind {
                RenderKind::Slice => {
                    phasma_render::slice(particles, values, spec.normalised, view, opts)
                }
                RenderKind::Projection => {
                    phasma_render::project(particles, values, spec.weighting, view, opts)
                }
                _ => phasma_render::project(
                    particles,
                    values,
                    phasma_render::Weighting::DensityWeighted,
                    view,
                    opts,
                ),
            }
            .map_err(fail)?;
            (grid, None)
        }
    };
    let levels = match &spec.contour_levels {
        Some(levels) => levels.clone(),
        None => {
            let (lo, hi) = colour_scale(&spec.colour_map, spec.log, limits, &field)
                .and_then(|c| c.resolve(&field))
                .map_err(fail)?;
            let n = spec.contour_count;
            (1..=n)
                .map(|k| {
                    let f = k as f64 / (n + 1) as f64;
                    if spec.log && lo > 0.0 {
                        lo * (hi / lo).powf(f)
                    } else {
                        lo + f * (hi - lo)
                    }
                })
                .collect()
        }
    };
    Ok(Some((field, levels)))
}

/// The velocity's image-plane components averaged (density-weighted, as SPLASH's vector plots)
/// over `vector_cells` cells across the view; cells with next to no mass hold none.
fn velocity_cells(
    spec: &RenderSpec,
    data: &FrameData,
    particles: &phasma_render::Particles,
    view: &View,
    opts: &RenderOptions,
) -> Result<VectorField, String> {
    let fail = |e: phasma_render::RenderError| format!("render '{}': vectors: {e}", spec.name);
    let component = |q: Quantity| -> Result<&[f64], String> {
        data.quantity(q).ok_or_else(|| {
            format!(
                "render '{}': vectors = \"velocity\" needs the particles' velocities ({} is missing)",
                spec.name,
                q.name()
            )
        })
    };
    let (vx, vy) = (component(Quantity::Vx)?, component(Quantity::Vy)?);
    let vz = data.quantity(Quantity::Vz).filter(|v| v.len() == vx.len());
    // Into the view's axes (2D data are drawn as they are).
    let (mut a, mut b) = (Vec::with_capacity(vx.len()), Vec::with_capacity(vx.len()));
    for i in 0..vx.len() {
        let v = DVec3::new(vx[i], vy[i], vz.map_or(0.0, |z| z[i]));
        let w = if data.dim == 3 { view.rotation * v } else { v };
        a.push(w.x);
        b.push(w.y);
    }
    let cells_x = spec.vector_cells;
    let cells_y = ((cells_x * view.height) as f64 / view.width as f64)
        .round()
        .max(1.0) as usize;
    let coarse = View {
        width: cells_x,
        height: cells_y,
        ..view.clone()
    };
    let weighted = phasma_render::Weighting::DensityWeighted;
    let gx = phasma_render::project(particles, &a, weighted, &coarse, opts).map_err(fail)?;
    let gy = phasma_render::project(particles, &b, weighted, &coarse, opts).map_err(fail)?;
    let mass = phasma_render::column_density(particles, &coarse, opts).map_err(fail)?;
    let most = mass.data.iter().copied().fold(0.0, f64::max);
    Ok(VectorField {
        x_range: coarse.x_range,
        y_range: coarse.y_range,
        nx: cells_x,
        ny: cells_y,
        vx: gx.data,
        vy: gy.data,
        valid: mass.data.iter().map(|&m| m > 1e-3 * most).collect(),
    })
}

/// One arrow per cell of `field` that holds data, at the cell's centre.
fn arrows_of(field: &VectorField) -> Vec<phasma_render::plot::Arrow> {
    let (dx, dy) = (
        (field.x_range[1] - field.x_range[0]) / field.nx as f64,
        (field.y_range[1] - field.y_range[0]) / field.ny as f64,
    );
    let mut arrows = Vec::new();
    for j in 0..field.ny {
        for i in 0..field.nx {
            let k = j * field.nx + i;
            if field.valid[k] {
                arrows.push(phasma_render::plot::Arrow {
                    x: field.x_range[0] + (i as f64 + 0.5) * dx,
                    y: field.y_range[0] + (j as f64 + 0.5) * dy,
                    dx: field.vx[k],
                    dy: field.vy[k],
                });
            }
        }
    }
    arrows
}

fn draw_profile(
    spec: &RenderSpec,
    data: &FrameData,
    exact: Option<&ExactProfile>,
    path: PathBuf,
) -> Result<RenderedFrame, String> {
    let fail = |e: phasma_render::RenderError| format!("render '{}': {e}", spec.name);
    let y = data.required(spec)?;
    let n = data.real();
    let y = &y[..n];
    let (x, x_label): (Vec<f64>, &str) = match spec.profile_axis {
        ProfileAxis::X => (data.x[..n].to_vec(), "x"),
        ProfileAxis::Radius => ((0..n).map(|i| data.position(i).length()).collect(), "r"),
    };
    let exact_fn = exact.filter(|_| spec.exact);
    let t = data.time;
    let f = exact_fn.map(|f| {
        let f = f.clone();
        move |x: f64| f(x, t)
    });
    let plot = LinePlot {
        x: &x,
        y,
        style: Style1D::Points,
        exact: f.as_ref().map(|f| f as &dyn Fn(f64) -> f64),
        annotation: Annotation::new(x_label, spec.quantity.label(), "").with_time(data.time),
    };
    let (image, l1) =
        phasma_render::line_plot(&plot, spec.pixels[0].clamp(200, 8000) as u32).map_err(fail)?;
    phasma_render::output::write_png(&path, &image).map_err(fail)?;
    Ok(RenderedFrame {
        path,
        image,
        l1,
        panel: None,
    })
}

#[cfg(test)]
mod tests {
    use super::Units;

    #[test]
    fn familiar_length_units_are_named_and_column_densities_converted() {
        let au = Units::from_cgs(1.495978707e13, 1.98847e33);
        assert_eq!(au.length, "au");
        assert!((au.column_density_cgs - 1.98847e33 / 1.495978707e13f64.powi(2)).abs() < 1e-6);
        assert_eq!(Units::from_cgs(3.0856775814913673e18, 1.0).length, "pc");
        assert_eq!(Units::from_cgs(2.0e10, 1.0).length, "2.0000e10 cm");
    }
}
