//! Built-in scenes: initial conditions, their parameters and (where one exists) the analytic
//! solution they are compared with. One file per scene.

pub mod cloud_collapse;
pub mod cooling_box;
pub mod disc;
pub mod dusty;
pub mod evrard;
pub mod freefall;
pub mod kelvin_helmholtz;
pub mod plummer;
pub mod polytrope;
pub mod sedov;
pub mod sod;

use crate::dim::V1;
use crate::hydro::{DivvRate, HydroOptions, ShockCapturing};
use crate::integrate::Simulation;
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::{Quantity, RenderSpec};
use glam::{DVec2, DVec3};
use phasma_render::Kernel;

/// The choices every scene shares, borrowed from the scene (each scene struct has these fields).
pub struct Physics<'a> {
    pub kernel: &'a mut Kernel,
    pub hfact: &'a mut Option<f64>,
    pub gamma: &'a mut f64,
    pub shock: &'a mut ShockCapturing,
    pub t_end: &'a mut f64,
    /// A scene whose gas is barotropic shows these in `[eos]` instead of γ.
    pub barotropic: Option<&'a mut Barotropic>,
}

/// The `[eos]` keys of a barotropic gas (PHANTOM's `ieos = 8`, [`crate::eos::Eos::Barotropic`]);
/// its isothermal sound speed is the scene's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Barotropic {
    pub rho_crit: f64,
    pub gamma1: f64,
    /// `None`: no second break.
    pub rho_crit2: Option<f64>,
    pub gamma2: f64,
}

impl Barotropic {
    /// The equation of state with isothermal sound speed `cs`.
    pub fn eos(&self, cs: f64) -> crate::eos::Eos {
        crate::eos::Eos::Barotropic {
            cs,
            rho1: self.rho_crit,
            gamma1: self.gamma1,
            rho2: self.rho_crit2.unwrap_or(f64::INFINITY),
            gamma2: self.gamma2,
        }
    }
}

/// A built-in scene: its own `[setup]` options, the shared physics choices, a build, and what
/// it offers the outputs (default renders, analytic solutions, error measures).
pub trait Scene: Send + Sync {
    /// The built-in name (`phasma scenes`).
    fn name(&self) -> &'static str;
    fn dimension(&self) -> usize;
    /// About how many particles the set-up makes (an upper estimate, from its resolution
    /// options before anything is allocated), and the options that set it: checked against the
    /// machine's memory before the build.
    fn size(&self) -> (f64, String);
    /// The `[setup]` options: initial conditions and resolution.
    fn visit_setup(&mut self, v: &mut Visitor);
    fn physics(&mut self) -> Physics<'_>;
    /// The options sections of the physics modules the scene uses (`[dust]`, `[sinks]`), in the
    /// order a written scene file shows them.
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        Vec::new()
    }
    /// The `[time] timestepping` a scene file of this scene starts with.
    fn default_timestepping(&self) -> crate::integrate::Timestepping {
        crate::integrate::Timestepping::Global
    }
    fn t_end(&self) -> f64;
    fn build(&self) -> Result<AnySimulation, String>;
    /// The renders a scene file of this scene starts with.
    fn default_renders(&self) -> Vec<RenderSpec>;
    /// Simulation time between snapshots and between renders, by default: 5 snapshots and
    /// 21 frames over the run.
    fn default_cadence(&self) -> (f64, f64) {
        (self.t_end() / 4.0, self.t_end() / 20.0)
    }
    /// Whether a scene file of this scene starts with `[output] energy_plot` on: the kinetic,
    /// thermal, potential and total energy against time, drawn from the `.ev` file at the end.
    fn energy_plot(&self) -> bool {
        false
    }
    /// The analytic solution of `quantity` as a function of (x or r, t), for profiles.
    fn exact_profile(&self, _quantity: Quantity) -> Option<ExactProfile> {
        None
    }
    /// Measures against the analytic solution (name, value: L1 errors, a shock radius and its
    /// exact value, a mode amplitude and the linear growth rate), for `summary.json`.
    fn errors(&self, _sim: &AnySimulation) -> Vec<(String, f64)> {
        Vec::new()
    }
    /// What the set-up makes of the comparison before it starts (a wave that will reach a fixed
    /// wall before `t_end`): logged at the start of the run and kept in `summary.json`.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
}

pub use crate::output::frames::ExactProfile;

/// When a wave leaving x = 0 at `speed` reaches the end of the gas at `end` (infinite for one
/// that moves away from it).
pub fn arrival(end: f64, speed: f64) -> f64 {
    if speed * end > 0.0 {
        end / speed
    } else {
        f64::INFINITY
    }
}

/// A shock tube's warnings: each end of the gas (`ends`, reached at `arrivals`, from the exact
/// solution's outermost waves) that a wave reaches before `t_end`; `walls` says whether the ends
/// are fixed walls or the tube's free ends.
pub fn tube_warnings(
    scene: &str,
    ends: (f64, f64),
    arrivals: (f64, f64),
    t_end: f64,
    walls: bool,
) -> Vec<String> {
    let end = if walls {
        "fixed wall"
    } else {
        "free end of the tube"
    };
    [("left", ends.0, arrivals.0), ("right", ends.1, arrivals.1)]
        .into_iter()
        .filter(|&(_, _, t)| t < t_end)
        .map(|(side, x, t)| {
            format!(
                "{scene}: the exact solution's {side}-moving wave reaches the {side} {end} \
                 (x = {x:.4}) at t = {t:.4}, before t_end = {}: the figures after that \
                 include its reflection, which the exact solution does not have",
                crate::options::show(t_end)
            )
        })
        .collect()
}

/// `time.t_end` must be a positive time.
pub fn check_t_end(t_end: f64) -> Result<(), String> {
    if t_end.is_nan() || t_end <= 0.0 {
        return Err(format!("time.t_end must be > 0, got {t_end}"));
    }
    Ok(())
}

/// The choices of a dimension allowed by a scene, as a visitor check.
pub(crate) fn check_dimension(v: &mut Visitor, scene: &str, dim: usize, allowed: &[usize]) {
    if !allowed.contains(&dim) {
        let list: Vec<String> = allowed.iter().map(|d| format!("{d}D")).collect();
        v.invalid(
            "dimension",
            &format!("{scene} runs in {} only, not {dim}D", list.join(" or ")),
        );
    }
}

/// Implements [`Scene::physics`] for a scene struct with fields `kernel`, `hfact`, `gamma`,
/// `shock` and `t_end`.
macro_rules! scene_physics {
    () => {
        fn physics(&mut self) -> $crate::scenes::Physics<'_> {
            $crate::scenes::Physics {
                kernel: &mut self.kernel,
                hfact: &mut self.hfact,
                gamma: &mut self.gamma,
                shock: &mut self.shock,
                t_end: &mut self.t_end,
                barotropic: None,
            }
        }
        fn t_end(&self) -> f64 {
            self.t_end
        }
        fn build(&self) -> Result<$crate::scenes::AnySimulation, String> {
            Self::build(self)
        }
    };
}
pub(crate) use scene_physics;

/// The `[hydro]`, `[shock]` and `[eos]` options shared by every hydro scene.
pub fn visit_physics(p: Physics<'_>, v: &mut Visitor) {
    v.section("hydro", "Hydrodynamics (grad-h SPH)", |v| {
        v.choice(
            "kernel",
            p.kernel,
            &[
                ("cubic", Kernel::CubicM4),
                ("quintic", Kernel::QuinticM6),
                ("wendland-c4", Kernel::WendlandC4),
            ],
            "smoothing kernel: M4 cubic, M6 quintic or Wendland C4",
        );
        v.optional_real(
            "hfact",
            p.hfact,
            Range::open(0.5, 5.0),
            "h = hfact (m/ρ)^(1/d); \"default\" takes the kernel's (cubic 1.2, quintic 1.0, Wendland C4 1.5)",
        );
    });
    v.section(
        "shock",
        "Shock capturing: artificial viscosity with the Cullen & Dehnen (2010) switch, and conductivity",
        |v| {
            let s = p.shock;
            v.flag(
                "switch",
                &mut s.switch,
                "Cullen & Dehnen switch on α (off: α = alpha_max everywhere)",
            );
            v.real(
                "alpha_max",
                &mut s.alpha_max,
                Range::closed(0.0, 10.0),
                "largest viscosity parameter α",
            );
            v.real(
                "beta",
                &mut s.beta,
                Range::closed(0.0, 10.0),
                "β in v_sig = α c_s + β |v·r̂|",
            );
            v.real(
                "alpha_u",
                &mut s.alpha_u,
                Range::closed(0.0, 10.0),
                "artificial conductivity coefficient (0 turns it off)",
            );
            v.real(
                "decay",
                &mut s.decay,
                Range::open_closed(0.0, 1.0),
                "decay constant σ of α: τ = h/(σ c_s)",
            );
            v.choice(
                "divv_rate",
                &mut s.divv_rate,
                &[
                    ("successive-steps", DivvRate::SuccessiveSteps),
                    ("from-acceleration", DivvRate::FromAcceleration),
                ],
                "the switch's d(∇·v)/dt: from successive steps, or from ∇·a (9% dearer, more accurate)",
            );
            v.flag(
                "disc_viscosity",
                &mut s.disc_viscosity,
                "discs: viscosity on receding pairs too, scaled by h/r (a shear viscosity with \
                 α_SS = α ⟨h⟩/(10 H), Lodato & Price 2010)",
            );
        },
    );
    if let Some(b) = p.barotropic {
        v.section(
            "eos",
            "Equation of state: barotropic (PHANTOM's ieos = 8), isothermal below rho_crit, \
             P ∝ ρ^gamma1 above it, P ∝ ρ^gamma2 above rho_crit2",
            |v| {
                v.real(
                    "rho_crit",
                    &mut b.rho_crit,
                    Range::POSITIVE,
                    "the density above which the gas stops being isothermal",
                );
                v.real(
                    "gamma1",
                    &mut b.gamma1,
                    Range::POSITIVE,
                    "P ∝ ρ^gamma1 above rho_crit",
                );
                v.optional_real(
                    "rho_crit2",
                    &mut b.rho_crit2,
                    Range::POSITIVE,
                    "a second break (\"default\": none)",
                );
                v.real(
                    "gamma2",
                    &mut b.gamma2,
                    Range::POSITIVE,
                    "P ∝ ρ^gamma2 above rho_crit2",
                );
            },
        );
        return;
    }
    v.section(
        "eos",
        "Equation of state: adiabatic ideal gas, P = (γ − 1) ρ u",
        |v| {
            v.real("gamma", p.gamma, Range::above(1.0), "adiabatic index γ");
        },
    );
}

/// The renders of a self-gravitating sphere: the log column density and the density against r.
pub fn sphere_renders(log_profile: bool) -> Vec<RenderSpec> {
    let mut column = RenderSpec::column("column");
    column.log = true;
    let mut profile = RenderSpec::profile("density", Quantity::Density);
    profile.profile_axis = crate::output::render_spec::ProfileAxis::Radius;
    profile.log = log_profile;
    vec![column, profile]
}

/// Hydro options for a scene's kernel, with the kernel's default hfact unless the scene set one.
pub fn hydro_options(kernel: Kernel, hfact: Option<f64>, shock: ShockCapturing) -> HydroOptions {
    let mut h = HydroOptions::new(kernel);
    if let Some(hf) = hfact {
        h.hfact = hf;
    }
    h.shock = shock;
    h
}

/// A simulation of whichever dimension the scene chose.
pub enum AnySimulation {
    One(Simulation<V1>),
    Two(Simulation<DVec2>),
    Three(Simulation<DVec3>),
}

/// Runs `$body` with `$sim` bound to the simulation inside an [`AnySimulation`], whatever its
/// dimension (the body is compiled once per dimension).
#[macro_export]
macro_rules! with_simulation {
    ($any:expr, $sim:ident => $body:expr) => {
        match $any {
            $crate::scenes::AnySimulation::One($sim) => $body,
            $crate::scenes::AnySimulation::Two($sim) => $body,
            $crate::scenes::AnySimulation::Three($sim) => $body,
        }
    };
}

impl AnySimulation {
    pub fn dimension(&self) -> usize {
        match self {
            AnySimulation::One(_) => 1,
            AnySimulation::Two(_) => 2,
            AnySimulation::Three(_) => 3,
        }
    }

    pub fn len(&self) -> usize {
        with_simulation!(self, s => s.particles.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The built-in scenes' names, comma-separated (for messages and comments).
pub fn built_in_names() -> String {
    BUILT_IN
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The names and one-line descriptions of the built-in scenes.
pub const BUILT_IN: &[(&str, &str)] = &[
    (
        "sod",
        "Sod shock tube, (ρ,P) = (1,1)|(0.125,0.1), γ = 5/3, to t = 0.2, in 1D (default) or 3D",
    ),
    (
        "sedov",
        "Sedov–Taylor blast, E = 1 in a uniform periodic box, γ = 5/3, in 2D or 3D (default)",
    ),
    (
        "kelvin-helmholtz",
        "Kelvin–Helmholtz instability, 2D periodic, Robertson et al. (2010) smoothed interfaces",
    ),
    (
        "disc",
        "accretion disc around a star: Σ ∝ R^(−p), locally isothermal, α_SS disc viscosity, 3D",
    ),
    (
        "planet-disc",
        "a Jupiter-mass planet (a sink) opening a gap in a disc around a star that is a sink, 3D",
    ),
    (
        "dusty-disc",
        "the planet in a disc with one-fluid dust (Epstein drag): dust rings and gaps, 3D",
    ),
    (
        "warp",
        "a disc tilted by 10° around a spinning black hole: Lense–Thirring precession, 3D",
    ),
    (
        "dustybox",
        "dusty box: uniform gas + dust with a velocity difference decaying as exp(−t/t_s), 1/2/3D",
    ),
    (
        "dustywave",
        "dusty wave: linear sound wave in a gas–dust mixture (Laibe & Price 2011), 1/2/3D",
    ),
    (
        "freefall",
        "a cold uniform sphere collapsing under its own gravity in the free-fall time, 3D",
    ),
    (
        "polytrope",
        "a polytropic star (n = 1 by default, or 3/2) in equilibrium under its own gravity, 3D",
    ),
    (
        "evrard",
        "the adiabatic collapse of a cold gas sphere, ρ ∝ 1/r (Evrard 1988): energies and bounce, 3D",
    ),
    (
        "plummer",
        "a Plummer sphere in virial equilibrium, collisionless (no pressure): Lagrangian radii, 3D",
    ),
    (
        "cloud-collapse",
        "a uniform rotating cloud with an m = 2 perturbation (Boss & Bodenheimer 1979) collapsing into sinks, barotropic, 3D",
    ),
    (
        "cooling-box",
        "a uniform periodic box of gas at rest that only cools (β-cooling at a fixed Ω): u ∝ exp(−Ω t/β), 3D",
    ),
    (
        "dustyshock",
        "dusty shock tube: isothermal, ρ_d = ρ_g, strong drag (Laibe & Price 2012b), 1D",
    ),
];
