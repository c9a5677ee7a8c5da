//! Hydrodynamics in the grad-h formulation of PHANTOM (Price et al. 2018, PASA 35, e031).
//!
//! - [`density`]: ρ and h solved together, Ω, and the SPH velocity gradient (∇·v, |∇×v|);
//! - [`switch`]: the Cullen & Dehnen (2010) shock switch for the viscosity parameter α;
//! - [`force`]: the momentum and energy equations with artificial viscosity and conductivity;
//! - [`terms`]: what physics modules add to the force pass's pair loop.

pub mod density;
pub mod force;
pub mod switch;
pub mod terms;

use phasma_render::Kernel;

/// The particles a density or force pass computes when not all of them are due: with individual
/// timesteps, those whose step ends now. The others are read as neighbours only.
#[derive(Clone, Copy)]
pub struct Active<'a> {
    /// Leaves holding at least one active particle.
    pub leaves: &'a [u32],
    /// Per particle: computed in this pass.
    pub flag: &'a [bool],
}

impl Active<'_> {
    #[inline(always)]
    pub fn has(active: Option<&Active>, i: usize) -> bool {
        active.is_none_or(|a| a.flag[i])
    }
}

/// How the switch gets d(∇·v)/dt.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DivvRate {
    /// The difference of ∇·v between successive steps over the step (the default).
    #[default]
    SuccessiveSteps,
    /// ∇·a − tr[(∇v)²] from the last accelerations (Cullen & Dehnen 2010, eq. 10): the rate at
    /// the current time rather than half a step back, as PHANTOM computes it. About 15% dearer
    /// per step (a velocity-gradient tensor and ∇·a in the density pass) and no more accurate on
    /// the 3D Sod tube (L1(ρ) 7.464e-3 against 7.467e-3 at 64 across the left half).
    FromAcceleration,
}

/// Shock capturing: artificial viscosity (with or without the switch) and conductivity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShockCapturing {
    /// Largest α (the value used everywhere when the switch is off).
    pub alpha_max: f64,
    /// Use the Cullen & Dehnen switch; when off, α = alpha_max everywhere, with no array.
    pub switch: bool,
    /// β in v_sig = α c_s + β |v_ab · r̂_ab|.
    pub beta: f64,
    /// Artificial conductivity coefficient α_u (0 turns it off).
    pub alpha_u: f64,
    /// Decay constant σ in τ = h / (σ c_s).
    pub decay: f64,
    /// Where the switch's d(∇·v)/dt comes from.
    pub divv_rate: DivvRate,
    /// The viscosity of discs (Lodato & Price 2010; PHANTOM's `DISC_VISCOSITY`): applied to
    /// receding pairs as well as approaching ones, with the q term scaled by h/r, so that it acts
    /// as a shear viscosity ν = α_AV c_s h/10 — an α-disc with α_SS = α_AV ⟨h⟩/(10 H).
    pub disc_viscosity: bool,
}

impl Default for ShockCapturing {
    fn default() -> Self {
        ShockCapturing {
            alpha_max: 1.0,
            switch: true,
            beta: 2.0,
            alpha_u: 1.0,
            decay: 0.1,
            divv_rate: DivvRate::SuccessiveSteps,
            disc_viscosity: false,
        }
    }
}

/// Options of the hydro solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydroOptions {
    pub kernel: Kernel,
    /// h = hfact (m/ρ)^(1/d).
    pub hfact: f64,
    /// Relative tolerance on h in the density iterations.
    pub h_tolerance: f64,
    pub shock: ShockCapturing,
}

impl HydroOptions {
    pub fn new(kernel: Kernel) -> Self {
        HydroOptions {
            kernel,
            hfact: kernel.default_hfact(),
            h_tolerance: 1e-4,
            shock: ShockCapturing::default(),
        }
    }

    /// Checks the ranges; the message names the option and the value.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.hfact > 0.5 && self.hfact < 5.0) {
            return Err(format!(
                "hydro.hfact must be in (0.5, 5), got {}",
                self.hfact
            ));
        }
        if !(self.h_tolerance > 0.0 && self.h_tolerance < 0.1) {
            return Err(format!(
                "hydro.h_tolerance must be in (0, 0.1), got {}",
                self.h_tolerance
            ));
        }
        let s = &self.shock;
        if !(s.alpha_max >= 0.0 && s.alpha_max <= 10.0) {
            return Err(format!(
                "hydro.alpha_max must be in [0, 10], got {}",
                s.alpha_max
            ));
        }
        if !(s.beta >= 0.0 && s.beta <= 10.0) {
            return Err(format!("hydro.beta must be in [0, 10], got {}", s.beta));
        }
        if !(s.alpha_u >= 0.0 && s.alpha_u <= 10.0) {
            return Err(format!(
                "hydro.alpha_u must be in [0, 10], got {}",
                s.alpha_u
            ));
        }
        if !(s.decay > 0.0 && s.decay <= 1.0) {
            return Err(format!("hydro.decay must be in (0, 1], got {}", s.decay));
        }
        Ok(())
    }
}
