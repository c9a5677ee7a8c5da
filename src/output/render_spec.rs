//! What one configured render draws: the `[[render]]` entries of a scene file (and the options of
//! `phasma render`). Each spec reads and writes its own options with range checks.

use crate::options::{Options, Range, Visitor};
use phasma_render::backend::BACKENDS;
use phasma_render::{Backend, Weighting};

/// What kind of picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderKind {
    /// Column density Σ m F/h² along the line of sight (3D), or the density map of 2D data.
    Column,
    /// Line-of-sight projection of a quantity (weighting chosen by `weighting`); for 2D data
    /// the quantity's interpolated map.
    Projection,
    /// Cross section through the plane z' = `slice_z` of the view (3D).
    Slice,
    /// The quantity of every particle against x (or r), with the analytic solution where the
    /// scene has one: the plot of 1D runs.
    Profile,
}

/// A vector field drawn as arrows over a map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vectors {
    None,
    /// The velocity's components in the image plane.
    Velocity,
}

pub const VECTORS: &[(&str, Vectors)] = &[("none", Vectors::None), ("velocity", Vectors::Velocity)];

pub const RENDER_KINDS: &[(&str, RenderKind)] = &[
    ("column", RenderKind::Column),
    ("projection", RenderKind::Projection),
    ("slice", RenderKind::Slice),
    ("profile", RenderKind::Profile),
];

/// A per-particle quantity a render can show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Density,
    Pressure,
    ThermalEnergy,
    /// |v|.
    Speed,
    Vx,
    Vy,
    Vz,
    SmoothingLength,
    /// The viscosity parameter α (1 where the switch is off).
    Alpha,
    DivV,
    SoundSpeed,
    /// One-fluid dust: the total dust fraction ε.
    DustFraction,
    /// One-fluid dust: ε ρ.
    DustDensity,
    /// (1 − ε) ρ (ρ without dust).
    GasDensity,
    /// A component of a physics module's per-particle array, by its snapshot name: `NAME` (the
    /// first component) or `NAME[k]`.
    Array(ArrayQuantity),
}

/// A module array's component as a render quantity; its names are interned (a run names a few).
/// Two are the same quantity when they name the same component, however spelt (`potential` is
/// `Potential`).
#[derive(Clone, Copy, Debug, Eq)]
pub struct ArrayQuantity {
    /// As written: `NAME` or `NAME[k]`.
    pub text: &'static str,
    /// The array's name.
    pub array: &'static str,
    pub component: usize,
}

/// The one `&'static` copy of `s` (each distinct name is leaked once, so memory stays bounded
/// by the names a run uses).
fn intern(s: &str) -> &'static str {
    static NAMES: std::sync::Mutex<Vec<&'static str>> = std::sync::Mutex::new(Vec::new());
    let mut names = NAMES.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(&n) = names.iter().find(|&&n| n == s) {
        return n;
    }
    let n: &'static str = Box::leak(s.to_string().into_boxed_str());
    names.push(n);
    n
}

impl PartialEq for ArrayQuantity {
    fn eq(&self, other: &Self) -> bool {
        self.array == other.array && self.component == other.component
    }
}

impl ArrayQuantity {
    /// `NAME` or `NAME[k]`, NAME of letters, digits and _ (k < 64).
    pub fn parse(text: &str) -> Option<ArrayQuantity> {
        let (array, component) = match text.strip_suffix(']').and_then(|t| t.split_once('[')) {
            Some((a, k)) => (a, k.parse::<usize>().ok().filter(|&k| k < 64)?),
            None => (text, 0),
        };
        let word = !array.is_empty()
            && array.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !array.starts_with(|c: char| c.is_ascii_digit());
        word.then(|| ArrayQuantity {
            text: intern(text),
            array: intern(array),
            component,
        })
    }

    /// The component `k` of `array`, spelled `NAME[k]` (`NAME` alone for a one-component array).
    pub fn of(array: &str, width: usize, component: usize) -> ArrayQuantity {
        let text = if width == 1 {
            array.to_string()
        } else {
            format!("{array}[{component}]")
        };
        ArrayQuantity {
            text: intern(&text),
            array: intern(array),
            component,
        }
    }
}

pub const QUANTITIES: &[(&str, Quantity)] = &[
    ("density", Quantity::Density),
    ("pressure", Quantity::Pressure),
    ("u", Quantity::ThermalEnergy),
    ("speed", Quantity::Speed),
    ("vx", Quantity::Vx),
    ("vy", Quantity::Vy),
    ("vz", Quantity::Vz),
    ("h", Quantity::SmoothingLength),
    ("alpha", Quantity::Alpha),
    ("divv", Quantity::DivV),
    ("cs", Quantity::SoundSpeed),
    ("dust_fraction", Quantity::DustFraction),
    ("dust_density", Quantity::DustDensity),
    ("gas_density", Quantity::GasDensity),
];

impl Quantity {
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Array(a) => a.text,
            _ => QUANTITIES.iter().find(|q| q.1 == self).map_or("?", |q| q.0),
        }
    }

    /// A built-in quantity's name, or a module array's `NAME` / `NAME[k]`; `potential` is
    /// self-gravity's `Potential` array (per unit mass).
    pub fn parse(text: &str) -> Option<Quantity> {
        if text == "potential" {
            return Some(Quantity::Array(ArrayQuantity {
                text: "potential",
                array: "Potential",
                component: 0,
            }));
        }
        QUANTITIES
            .iter()
            .find(|q| q.0 == text)
            .map(|q| q.1)
            .or_else(|| ArrayQuantity::parse(text).map(Quantity::Array))
    }

    /// Axis or colour-bar label.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Density => "density",
            Quantity::Pressure => "pressure",
            Quantity::ThermalEnergy => "thermal energy u",
            Quantity::Speed => "|v|",
            Quantity::Vx => "v_x",
            Quantity::Vy => "v_y",
            Quantity::Vz => "v_z",
            Quantity::SmoothingLength => "h",
            Quantity::Alpha => "α",
            Quantity::DivV => "∇·v",
            Quantity::SoundSpeed => "c_s",
            Quantity::DustFraction => "dust fraction ε",
            Quantity::DustDensity => "dust density ρ_d",
            Quantity::GasDensity => "gas density ρ_g",
            Quantity::Array(a) if a.text == "potential" => "gravitational potential Φ",
            Quantity::Array(a) => a.text,
        }
    }
}

/// The axes the image shows (the line of sight is the third).
pub use phasma_render::view::Plane;

pub const PLANES: &[(&str, Plane)] = &[("xy", Plane::Xy), ("xz", Plane::Xz), ("yz", Plane::Yz)];

/// Publication figure (axes, colour bar, time) or the bare map (one pixel per cell).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameStyle {
    Publication,
    Bare,
}

/// What profiles are drawn against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfileAxis {
    X,
    /// Distance from the origin.
    Radius,
}

pub const WEIGHTINGS: &[(&str, Weighting)] = &[
    ("density-weighted", Weighting::DensityWeighted),
    ("column", Weighting::ColumnIntegral),
    ("normalised", Weighting::Normalised),
];

/// One configured render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSpec {
    /// Frames are written as NAME_00042.png.
    pub name: String,
    pub kind: RenderKind,
    pub quantity: Quantity,
    pub weighting: Weighting,
    /// Normalise cross sections by Σ m/ρ W.
    pub normalised: bool,
    pub plane: Plane,
    /// Extra rotation of the view, Euler angles in degrees about z, then y, then x.
    pub rotation: [f64; 3],
    /// [xmin, xmax, ymin, ymax] of the image plane, or `None` for the extent of the particles.
    pub extent: Option<[f64; 4]>,
    /// Pixels across and up (for profiles: the figure width and height of the plot).
    pub pixels: [usize; 2],
    /// Position of the cross-section plane along the line of sight.
    pub slice_z: f64,
    pub colour_map: String,
    pub log: bool,
    /// Fixed colour limits, or `None` for percentiles of each frame.
    pub limits: Option<[f64; 2]>,
    pub style: FrameStyle,
    /// Figure width in pixels for the publication style.
    pub figure_width: usize,
    /// Also write the raw grid as NAME_00042.npy.
    pub raw: bool,
    pub profile_axis: ProfileAxis,
    /// Draw the scene's analytic solution over profiles (where it has one).
    pub exact: bool,
    /// Which renderer draws the maps.
    pub backend: Backend,
    /// A vector field drawn as arrows over the map.
    pub vectors: Vectors,
    /// Vector plots: arrows across the map.
    pub vector_cells: usize,
    /// Contour lines drawn over the map: of the map itself, or of another quantity's map.
    pub contours: Contours,
    /// The contour levels, or `None` for `contour_count` levels spread over the contoured map's
    /// colour range (log-spaced on a log scale).
    pub contour_levels: Option<Vec<f64>>,
    pub contour_count: usize,
    /// How vectors are drawn: arrows, or streamlines of the same cell-averaged field.
    pub vector_style: VectorStyle,
    /// Camera paths for movies: a spin about a data axis, a zoom, and a target followed.
    pub camera: Camera,
}

/// How a vector field is drawn over a map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VectorStyle {
    Arrows,
    Streamlines,
}

/// The data axis a camera spins about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpinAxis {
    None,
    X,
    Y,
    Z,
}

/// What a camera keeps at the centre of its view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Follow {
    None,
    /// The densest particle.
    DensityMax,
    /// Sink number k (1-based, as listed in the snapshot).
    Sink(usize),
}

/// A camera that moves with the frames' time t: it turns 360° · t / `spin_period` about
/// `spin_axis` (through the origin), magnifies by `zoom`^t about the view's centre, and keeps
/// `follow`'s target at that centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub spin_axis: SpinAxis,
    pub spin_period: f64,
    pub zoom: f64,
    pub follow: Follow,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            spin_axis: SpinAxis::None,
            spin_period: 1.0,
            zoom: 1.0,
            follow: Follow::None,
        }
    }
}

impl Camera {
    /// Whether the camera moves at all.
    pub fn moves(&self) -> bool {
        self.spin_axis != SpinAxis::None || self.zoom != 1.0 || self.follow != Follow::None
    }

    /// The spin's rotation at time `t` (applied to the data before the view's own rotation).
    pub fn spin(&self, t: f64) -> glam::DQuat {
        let axis = match self.spin_axis {
            SpinAxis::None => return glam::DQuat::IDENTITY,
            SpinAxis::X => glam::DVec3::X,
            SpinAxis::Y => glam::DVec3::Y,
            SpinAxis::Z => glam::DVec3::Z,
        };
        glam::DQuat::from_axis_angle(axis, std::f64::consts::TAU * t / self.spin_period)
    }

    /// The factor the view's extent shrinks by at time `t`.
    pub fn magnification(&self, t: f64) -> f64 {
        self.zoom.powf(t)
    }
}

impl Follow {
    fn text(self) -> String {
        match self {
            Follow::None => "none".into(),
            Follow::DensityMax => "density-max".into(),
            Follow::Sink(k) => format!("sink:{k}"),
        }
    }

    fn parse(text: &str) -> Option<Follow> {
        match text {
            "none" => Some(Follow::None),
            "density-max" => Some(Follow::DensityMax),
            "sink" => Some(Follow::Sink(1)),
            _ => text
                .strip_prefix("sink:")
                .and_then(|k| k.parse().ok())
                .filter(|&k| k >= 1)
                .map(Follow::Sink),
        }
    }
}

/// What contour lines are drawn of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Contours {
    None,
    /// The map's own values.
    Map,
    /// Another quantity, mapped as the render maps its own (projection or cross section).
    Of(Quantity),
}

impl Default for RenderSpec {
    fn default() -> Self {
        RenderSpec {
            name: "density".into(),
            kind: RenderKind::Column,
            quantity: Quantity::Density,
            weighting: Weighting::DensityWeighted,
            normalised: false,
            plane: Plane::Xy,
            rotation: [0.0; 3],
            extent: None,
            pixels: [512, 512],
            slice_z: 0.0,
            colour_map: "inferno".into(),
            log: false,
            limits: None,
            style: FrameStyle::Publication,
            figure_width: 800,
            raw: false,
            profile_axis: ProfileAxis::X,
            exact: true,
            backend: Backend::Auto,
            vectors: Vectors::None,
            vector_cells: 24,
            contours: Contours::None,
            contour_levels: None,
            contour_count: 5,
            vector_style: VectorStyle::Arrows,
            camera: Camera::default(),
        }
    }
}

impl RenderSpec {
    /// The quantities this render needs of the particles besides positions, masses, h and ρ.
    pub fn quantities(&self) -> Vec<Quantity> {
        let mut q = vec![self.quantity];
        if self.vectors == Vectors::Velocity {
            q.extend([Quantity::Vx, Quantity::Vy, Quantity::Vz]);
        }
        if let Contours::Of(c) = self.contours {
            q.push(c);
        }
        q
    }

    /// What the map's values are, for telling whether maps can share a colour bar: column
    /// densities (of gas or dust) with each other, a projection or cross section of a quantity
    /// with the same kind of map of the same quantity.
    pub fn shown(&self) -> String {
        match self.kind {
            RenderKind::Column => "column density".into(),
            RenderKind::Projection => {
                let how = WEIGHTINGS
                    .iter()
                    .find(|(_, w)| *w == self.weighting)
                    .map_or("", |(n, _)| *n);
                format!("a {how} projection of {}", self.quantity.name())
            }
            RenderKind::Slice => format!("a cross section of {}", self.quantity.name()),
            RenderKind::Profile => format!("a profile of {}", self.quantity.name()),
        }
    }

    pub fn column(name: &str) -> Self {
        RenderSpec {
            name: name.into(),
            ..RenderSpec::default()
        }
    }

    pub fn profile(name: &str, quantity: Quantity) -> Self {
        RenderSpec {
            name: name.into(),
            kind: RenderKind::Profile,
            quantity,
            pixels: [800, 600],
            ..RenderSpec::default()
        }
    }

    pub fn slice(name: &str, quantity: Quantity) -> Self {
        RenderSpec {
            name: name.into(),
            kind: RenderKind::Slice,
            quantity,
            ..RenderSpec::default()
        }
    }
}

impl Options for RenderSpec {
    fn visit(&mut self, v: &mut Visitor) {
        v.file_name(
            "name",
            &mut self.name,
            "frames are written as NAME_00042.png",
        );
        v.choice(
            "type",
            &mut self.kind,
            RENDER_KINDS,
            "column density, projection of a quantity, cross section, or profile against x",
        );
        let mut quantity = self.quantity.name().to_string();
        let names: Vec<&str> = QUANTITIES
            .iter()
            .map(|q| q.0)
            .chain(["potential"])
            .collect();
        v.text(
            "quantity",
            &mut quantity,
            &format!(
                "what is shown [{}, or a physics module's array by its snapshot name: NAME or \
                 NAME[component]]",
                names.join(", ")
            ),
        );
        if v.is_reading() {
            match Quantity::parse(&quantity) {
                Some(q) => self.quantity = q,
                None => v.invalid(
                    "quantity",
                    &format!(
                        "unknown quantity '{quantity}': must be one of {}, or a module array's \
                         NAME or NAME[k]",
                        names.join(", ")
                    ),
                ),
            }
        }
        v.choice(
            "backend",
            &mut self.backend,
            BACKENDS,
            "maps drawn on the GPU (wgpu) where a hardware adapter exists, else the CPU (auto); or always on one (gpu: an error without an adapter)",
        );
        v.choice(
            "weighting",
            &mut self.weighting,
            WEIGHTINGS,
            "projections: ∫ρA dz/∫ρ dz (SPLASH's default), ∫A dz, or normalised interpolation",
        );
        v.flag(
            "normalised",
            &mut self.normalised,
            "cross sections: divide by Σ m/ρ W (better near free surfaces, worse elsewhere)",
        );
        v.choice(
            "plane",
            &mut self.plane,
            PLANES,
            "the axes shown; the third is the line of sight",
        );
        v.reals(
            "rotation",
            &mut self.rotation,
            Range::closed(-360.0, 360.0),
            "extra rotation of the view: Euler angles in degrees about z, y, x",
        );
        v.optional_reals(
            "extent",
            &mut self.extent,
            "auto",
            "[xmin, xmax, ymin, ymax] of the image plane in code units, or \"auto\" (the periodic box, else the particles' extent)",
        );
        v.counts(
            "pixels",
            &mut self.pixels,
            16,
            8192,
            "map pixels across and up (profiles: the plot's width; its height is 3/4 of it)",
        );
        v.real(
            "slice_z",
            &mut self.slice_z,
            Range::ANY,
            "cross sections: the plane's position along the line of sight",
        );
        v.text(
            "colour_map",
            &mut self.colour_map,
            "colour map name (see colormaps/: viridis, inferno, magma, plasma, cividis, ...)",
        );
        v.flag("log", &mut self.log, "logarithmic colour scale");
        v.optional_reals(
            "limits",
            &mut self.limits,
            "auto",
            "colour limits [min, max], or \"auto\" (percentiles of each frame)",
        );
        v.choice(
            "style",
            &mut self.style,
            &[
                ("publication", FrameStyle::Publication),
                ("bare", FrameStyle::Bare),
            ],
            "figure with axes and colour bar, or the bare map",
        );
        v.count(
            "figure_width",
            &mut self.figure_width,
            200,
            8000,
            "publication figures: width in pixels",
        );
        v.flag(
            "raw",
            &mut self.raw,
            "also write the pixel grid as NAME_00042.npy",
        );
        v.choice(
            "profile_axis",
            &mut self.profile_axis,
            &[("x", ProfileAxis::X), ("r", ProfileAxis::Radius)],
            "profiles: against x or the distance r from the origin",
        );
        v.flag(
            "exact",
            &mut self.exact,
            "profiles: draw the scene's analytic solution and its L1 error, where it has one",
        );
        v.choice(
            "vectors",
            &mut self.vectors,
            VECTORS,
            "maps: arrows of a vector field over the map, as SPLASH draws them (none, or velocity: its image-plane components, density-weighted over cells)",
        );
        v.count(
            "vector_cells",
            &mut self.vector_cells,
            4,
            200,
            "vector plots: arrows across the map",
        );
        v.choice(
            "vector_style",
            &mut self.vector_style,
            &[
                ("arrows", VectorStyle::Arrows),
                ("streamlines", VectorStyle::Streamlines),
            ],
            "vector plots: arrows, one per cell, or streamlines of the cell-averaged field (evenly spaced, with arrowheads)",
        );
        let mut contours = match self.contours {
            Contours::None => "none".to_string(),
            Contours::Map => "map".to_string(),
            Contours::Of(q) => q.name().to_string(),
        };
        v.text(
            "contours",
            &mut contours,
            "maps: contour lines over the map, of the map itself (map), of another quantity's map (its name), or none",
        );
        if v.is_reading() {
            match contours.as_str() {
                "none" => self.contours = Contours::None,
                "map" => self.contours = Contours::Map,
                name => match Quantity::parse(name) {
                    Some(q) => self.contours = Contours::Of(q),
                    None => v.invalid(
                        "contours",
                        &format!("'{name}' is not none, map or a quantity"),
                    ),
                },
            }
        }
        v.optional_real_list(
            "contour_levels",
            &mut self.contour_levels,
            "auto",
            64,
            "contours: the levels, in the contoured map's units, or \"auto\" (contour_count levels over its colour range)",
        );
        v.count(
            "contour_count",
            &mut self.contour_count,
            1,
            64,
            "contours: how many automatic levels",
        );
        v.choice(
            "spin_axis",
            &mut self.camera.spin_axis,
            &[
                ("none", SpinAxis::None),
                ("x", SpinAxis::X),
                ("y", SpinAxis::Y),
                ("z", SpinAxis::Z),
            ],
            "camera: the data axis (through the origin) the view turns about as time goes on, or none",
        );
        v.real(
            "spin_period",
            &mut self.camera.spin_period,
            Range::POSITIVE,
            "camera: the time of one full turn about spin_axis",
        );
        v.real(
            "zoom",
            &mut self.camera.zoom,
            Range::POSITIVE,
            "camera: magnification per unit time (the extent at time t is extent / zoom^t, about the view's centre; 1 is none)",
        );
        let mut follow = self.camera.follow.text();
        v.text(
            "follow",
            &mut follow,
            "camera: what the view is centred on at each frame (none, density-max: the densest particle, sink or sink:K: the K-th sink); a cross section goes through it",
        );
        if v.is_reading() {
            match Follow::parse(&follow) {
                Some(f) => self.camera.follow = f,
                None => v.invalid(
                    "follow",
                    &format!("'{follow}' is not none, density-max, sink or sink:K (K ≥ 1)"),
                ),
            }
        }
        if v.is_reading() {
            if phasma_render::ColourScale::named(&self.colour_map).is_err() {
                v.invalid(
                    "colour_map",
                    &format!(
                        "unknown colour map '{}' (known: {})",
                        self.colour_map,
                        phasma_colormaps::NAMES.join(", ")
                    ),
                );
            }
            if let Some([x0, x1, y0, y1]) = self.extent
                && !(x1 > x0 && y1 > y0)
            {
                v.invalid(
                    "extent",
                    "must be [xmin, xmax, ymin, ymax] with xmax > xmin and ymax > ymin",
                );
            }
            if let Some([lo, hi]) = self.limits
                && !(hi > lo && (!self.log || lo > 0.0))
            {
                v.invalid(
                    "limits",
                    "must be [min, max] with max > min (and min > 0 on a log scale)",
                );
            }
        }
    }
}

/// One `[[figure]]`: several renders' maps on one page with a shared colour bar (SPLASH's
/// multiplot) — side by side at every frame, or one render at several times drawn once at the
/// end (`times`).
#[derive(Clone, Debug, PartialEq)]
pub struct FigureSpec {
    /// Frames NAME_00042.png (or NAME.png for a time sequence).
    pub name: String,
    /// The renders shown, by name, in order (across, then down).
    pub panels: Vec<String>,
    /// Panels across (0: all in one row up to 4, else as square as can be).
    pub columns: usize,
    /// A time sequence of the one render in `panels`: its frames at the first frame at or after
    /// each of these times; `None` for a figure at every frame.
    pub times: Option<Vec<f64>>,
    /// Each panel titled with its render's name.
    pub titles: bool,
    pub width: usize,
}

impl Default for FigureSpec {
    fn default() -> Self {
        FigureSpec {
            name: "panels".into(),
            panels: Vec::new(),
            columns: 0,
            times: None,
            titles: true,
            width: 1400,
        }
    }
}

impl FigureSpec {
    /// Panels across for `n` panels.
    pub fn columns_for(&self, n: usize) -> usize {
        match self.columns {
            0 if n <= 4 => n,
            0 => (n as f64).sqrt().ceil() as usize,
            c => c.min(n),
        }
    }

    /// How many panels the figure has.
    pub fn panel_count(&self) -> usize {
        self.times.as_ref().map_or(self.panels.len(), Vec::len)
    }

    /// Checks the figure against the run's renders: each panel one of them, and a map.
    pub fn check(&self, renders: &[RenderSpec]) -> Result<(), String> {
        let fail = |why: String| Err(format!("figure '{}': {why}", self.name));
        if renders.iter().any(|r| r.name == self.name) {
            return fail("a render has the same name (their frames would mix)".into());
        }
        for p in &self.panels {
            match renders.iter().find(|r| &r.name == p) {
                None => {
                    let names: Vec<&str> = renders.iter().map(|r| r.name.as_str()).collect();
                    return fail(format!(
                        "no render called '{p}' (the renders: {})",
                        names.join(", ")
                    ));
                }
                Some(r) if r.kind == RenderKind::Profile => {
                    return fail(format!("'{p}' is a profile, not a map"));
                }
                Some(_) => {}
            }
        }
        // One colour bar for all: the panels must show one quantity.
        let shown: Vec<(&str, String)> = self
            .panels
            .iter()
            .filter_map(|p| renders.iter().find(|r| &r.name == p))
            .map(|r| (r.name.as_str(), r.shown()))
            .collect();
        if let Some((name, what)) = shown.iter().find(|(_, w)| *w != shown[0].1) {
            return fail(format!(
                "its panels share one colour bar, but '{}' shows {} and '{name}' {what}: make one \
                 figure of each",
                shown[0].0, shown[0].1
            ));
        }
        if self.times.is_some() && self.panels.len() != 1 {
            return fail(format!(
                "a time sequence shows one render at several times: panels = [\"NAME\"], not {} renders",
                self.panels.len()
            ));
        }
        Ok(())
    }
}

impl Options for FigureSpec {
    fn visit(&mut self, v: &mut Visitor) {
        v.file_name(
            "name",
            &mut self.name,
            "frames are written as NAME_00042.png (a time sequence: NAME.png)",
        );
        v.texts(
            "panels",
            &mut self.panels,
            16,
            "the renders shown, by their names, across then down (a time sequence: one render)",
        );
        v.count(
            "columns",
            &mut self.columns,
            0,
            16,
            "panels across (0: one row up to 4 panels, else as square as can be)",
        );
        v.optional_real_list(
            "times",
            &mut self.times,
            "every",
            16,
            "a time sequence: the render at the first frame at or after each time, drawn once at the end; or \"every\" (all the panels at every frame)",
        );
        v.flag(
            "titles",
            &mut self.titles,
            "each panel titled with its render's name",
        );
        v.count(
            "width",
            &mut self.width,
            200,
            8000,
            "figure width in pixels",
        );
        if v.is_reading() {
            if self.panels.is_empty() {
                v.invalid("panels", "a figure needs at least one render");
            }
            if let Some(t) = &self.times
                && t.windows(2).any(|w| w[1] <= w[0])
            {
                v.invalid("times", "must increase");
            }
        }
    }
}
