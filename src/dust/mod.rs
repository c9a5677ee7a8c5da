//! Dusty gas, as PHANTOM models it (Price et al. 2018 §2.13), switched on by a scene's `[dust]`
//! section. Without it no dust array exists and no pass looks at dust.
//!
//! - [`drag`]: stopping-time laws (constant drag coefficient K, constant t_s, Epstein);
//! - [`one_fluid`]: the mixture as one set of particles carrying √(ε ρ) per grain species, in the
//!   terminal-velocity approximation (Price & Laibe 2015; multigrain as Hutchison et al. 2018;
//!   the flux limiter of Ballabio et al. 2018);
//! - [`advice`]: each method's validity criterion checked on the live particles;
//! - [`plugin`]: dust's part in a run ([`plugin::DustRun`]).
//!
//! Both methods' ranges meet at one number, t_s c_s / h: one-fluid needs the stopping time
//! shorter than the sound-crossing time of a kernel, t_s < h/c_s (then the dust reaches its
//! terminal velocity within a timestep); two-fluid needs the stopping length resolved,
//! h < c_s t_s (Laibe & Price 2012a), or its drag over-damps.

pub mod advice;
pub mod drag;
pub mod one_fluid;
pub mod plugin;
pub mod two_fluid;

use crate::options::{Range, Visitor};

/// Most grain species a scene may have (PHANTOM's default build allows 11).
pub const MAX_SPECIES: usize = 16;

/// How the dust is represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DustMethod {
    /// One set of particles for the mixture, with the dust fraction of each species
    /// (terminal-velocity approximation): for small grains, t_s < h/c_s.
    #[default]
    OneFluid,
    /// Dust as its own particles, coupled to the gas by drag (Laibe & Price 2012a,b): for large
    /// grains, whose stopping length c_s t_s is resolved (h < c_s t_s).
    TwoFluid,
}

impl DustMethod {
    pub fn name(self) -> &'static str {
        match self {
            DustMethod::OneFluid => "one-fluid",
            DustMethod::TwoFluid => "two-fluid",
        }
    }
}

/// The law that gives each species' stopping time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DragLaw {
    /// A constant drag coefficient K per species: t_s = ρ_g ρ_d / (K ρ).
    #[default]
    ConstantK,
    /// A constant stopping time per species.
    ConstantTs,
    /// Epstein drag on grains of a given size and intrinsic density: t_s = ρ_grain s /
    /// (ρ v_th f), v_th = √(8/(πγ)) c_s, f = √(1 + 9π Δv²/(128 v_th²)).
    Epstein,
}

/// The `[dust]` options.
#[derive(Clone, Debug, PartialEq)]
pub struct DustOptions {
    pub method: DustMethod,
    pub drag: DragLaw,
    /// K per species (constant-k).
    pub k_drag: Vec<f64>,
    /// t_s per species (constant-ts).
    pub stopping_time: Vec<f64>,
    /// Grain radius per species (epstein), in code units.
    pub grain_size: Vec<f64>,
    /// Intrinsic grain density (epstein), in code units.
    pub grain_density: f64,
    /// One-fluid: limit each t_s to h/c_s where it enters the dust flux (Ballabio et al. 2018),
    /// so that grains too large for the method cannot empty a region in a few steps.
    pub flux_limiter: bool,
    /// One-fluid: factor C in the diffusion timestep dt < C h² / (c_s² Σ ε_k t_s,k).
    pub diffusion_courant: f64,
    /// Two-fluid: C in an optional drag timestep dt < C t_s (0: none; the analytic drag update is
    /// stable for any step, and this only buys accuracy where t_s is shorter than the step).
    pub drag_courant: f64,
}

impl Default for DustOptions {
    fn default() -> Self {
        DustOptions {
            method: DustMethod::OneFluid,
            drag: DragLaw::ConstantK,
            k_drag: vec![1000.0],
            stopping_time: vec![1e-3],
            grain_size: vec![1e-4],
            grain_density: 3.0,
            flux_limiter: false,
            diffusion_courant: 0.1,
            drag_courant: 0.0,
        }
    }
}

impl DustOptions {
    /// Number of grain species: the length of the list the drag law reads.
    pub fn species(&self) -> usize {
        match self.drag {
            DragLaw::ConstantK => self.k_drag.len(),
            DragLaw::ConstantTs => self.stopping_time.len(),
            DragLaw::Epstein => self.grain_size.len(),
        }
    }
}

impl crate::options::Section for DustOptions {
    fn name(&self) -> &'static str {
        "dust"
    }

    fn doc(&self) -> &'static str {
        "Dust: the method, the drag law and its parameters per grain species"
    }

    fn visit(&mut self, v: &mut Visitor) {
        v.choice(
            "method",
            &mut self.method,
            &[
                ("one-fluid", DustMethod::OneFluid),
                ("two-fluid", DustMethod::TwoFluid),
            ],
            "one-fluid: the mixture as one set of particles with a dust fraction per species \
             (terminal-velocity approximation; small grains, t_s < h/c_s); two-fluid: dust as its \
             own particles coupled by drag (large grains, h < c_s t_s; one species)",
        );
        v.choice(
            "drag",
            &mut self.drag,
            &[
                ("constant-k", DragLaw::ConstantK),
                ("constant-ts", DragLaw::ConstantTs),
                ("epstein", DragLaw::Epstein),
            ],
            "stopping-time law: constant K (t_s = ρ_g ρ_d/(K ρ)), constant t_s, or Epstein drag \
             on grains of size grain_size",
        );
        v.real_list(
            "k_drag",
            &mut self.k_drag,
            Range::POSITIVE,
            MAX_SPECIES,
            "constant-k: drag coefficient K of each species (one number per species)",
        );
        v.real_list(
            "stopping_time",
            &mut self.stopping_time,
            Range::POSITIVE,
            MAX_SPECIES,
            "constant-ts: stopping time of each species",
        );
        v.real_list(
            "grain_size",
            &mut self.grain_size,
            Range::POSITIVE,
            MAX_SPECIES,
            "epstein: grain radius of each species (code units)",
        );
        v.real(
            "grain_density",
            &mut self.grain_density,
            Range::POSITIVE,
            "epstein: intrinsic density of the grains (code units)",
        );
        v.flag(
            "flux_limiter",
            &mut self.flux_limiter,
            "one-fluid: limit t_s to h/c_s in the dust flux (Ballabio et al. 2018)",
        );
        v.real(
            "diffusion_courant",
            &mut self.diffusion_courant,
            Range::open_closed(0.0, 1.0),
            "one-fluid: C in the timestep dt < C h²/(c_s² Σ ε t_s)",
        );
        v.real(
            "drag_courant",
            &mut self.drag_courant,
            Range::closed(0.0, 1.0),
            "two-fluid: C in an optional drag timestep dt < C t_s (0: none, the drag update is \
             analytic and stable for any step)",
        );
    }
}

impl DustOptions {
    /// Checks what the ranges cannot: the message names the option and value.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.species();
        if n == 0 || n > MAX_SPECIES {
            return Err(format!(
                "dust: {n} species; the drag law's list must hold 1 to {MAX_SPECIES}"
            ));
        }
        let lists = [
            ("dust.k_drag", &self.k_drag),
            ("dust.stopping_time", &self.stopping_time),
            ("dust.grain_size", &self.grain_size),
        ];
        for (name, list) in lists {
            if let Some(x) = list.iter().find(|x| !(**x > 0.0 && x.is_finite())) {
                return Err(format!("{name} must hold numbers > 0, got {x}"));
            }
        }
        if !(self.grain_density > 0.0 && self.grain_density.is_finite()) {
            return Err(format!(
                "dust.grain_density must be > 0, got {}",
                self.grain_density
            ));
        }
        if self.method == DustMethod::TwoFluid && n != 1 {
            return Err(format!(
                "dust.method = \"two-fluid\" takes one grain species, got {n}: use \"one-fluid\" \
                 for several (multigrain)"
            ));
        }
        if !(self.drag_courant >= 0.0 && self.drag_courant <= 1.0) {
            return Err(format!(
                "dust.drag_courant must be in [0, 1], got {}",
                self.drag_courant
            ));
        }
        if !(self.diffusion_courant > 0.0 && self.diffusion_courant <= 1.0) {
            return Err(format!(
                "dust.diffusion_courant must be in (0, 1], got {}",
                self.diffusion_courant
            ));
        }
        Ok(())
    }
}
