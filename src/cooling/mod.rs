//! Cooling: the energy equation's −Λ_cool/ρ term, on only with a scene's `[cooling]` section.
//!
//! **β-cooling** (Gammie 2001): du/dt = −u Ω/β, a cooling time t_cool = β/Ω that is a fixed
//! multiple of the local dynamical time, the law with which a self-gravitating disc either
//! fragments (β ≲ 3) or settles into gravito-turbulence. Ω is Keplerian about the star (the
//! central point mass, or sink 0), Ω = √(GM/r³) with r the spherical distance (as the locally
//! isothermal EOS measures it, so that a tilted disc cools alike in its own plane); a local box
//! (Gammie's shearing sheet) gives Ω as a number.
//!
//! The rate is added to du/dt right after the force pass (so that both kicks of the step take
//! it), and each particle's step is at most C_cool t_cool (PHANTOM's C_cool = 0.05): an
//! explicit kick then multiplies u by at least 1 − C_cool/2 per half step, so u stays positive.

pub mod plugin;

pub use plugin::CoolingRun;

use crate::options::{Range, Section, Visitor};

/// Which cooling law a run follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoolingLaw {
    /// No cooling (the default: the module is not added).
    Off,
    /// du/dt = −u Ω/β.
    Beta,
}

/// The `[cooling]` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoolingOptions {
    pub law: CoolingLaw,
    /// β = t_cool Ω.
    pub beta: f64,
    /// Ω of a local box; `None`: Keplerian about the star.
    pub omega: Option<f64>,
    /// C_cool: each particle's step is at most C_cool t_cool.
    pub timestep_factor: f64,
}

impl Default for CoolingOptions {
    fn default() -> Self {
        CoolingOptions {
            law: CoolingLaw::Off,
            beta: 10.0,
            omega: None,
            timestep_factor: 0.05,
        }
    }
}

impl CoolingOptions {
    /// Whether the run cools at all.
    pub fn is_on(&self) -> bool {
        self.law != CoolingLaw::Off
    }

    pub fn validate(&self) -> Result<(), String> {
        if !(self.beta > 0.0 && self.beta.is_finite()) {
            return Err(format!("cooling.beta must be > 0, got {}", self.beta));
        }
        if let Some(omega) = self.omega
            && !(omega > 0.0 && omega.is_finite())
        {
            return Err(format!("cooling.omega must be > 0, got {omega}"));
        }
        if !(self.timestep_factor > 0.0 && self.timestep_factor <= 1.0) {
            return Err(format!(
                "cooling.timestep_factor must be in (0, 1], got {}",
                self.timestep_factor
            ));
        }
        Ok(())
    }
}

impl Section for CoolingOptions {
    fn name(&self) -> &'static str {
        "cooling"
    }

    fn doc(&self) -> &'static str {
        "Cooling: the energy equation's -Λ/ρ term (off unless a law is chosen)"
    }

    fn visit(&mut self, v: &mut Visitor) {
        v.choice(
            "law",
            &mut self.law,
            &[("none", CoolingLaw::Off), ("beta", CoolingLaw::Beta)],
            "none, or beta: du/dt = -u Ω/β (Gammie 2001), the cooling time β/Ω",
        );
        v.real(
            "beta",
            &mut self.beta,
            Range::POSITIVE,
            "β = t_cool Ω (a self-gravitating disc fragments below about 3)",
        );
        v.optional_real(
            "omega",
            &mut self.omega,
            Range::POSITIVE,
            "Ω of a local box; \"default\" takes Ω = √(GM/r³) about the star (the central \
             mass, or sink 0)",
        );
        v.real(
            "timestep_factor",
            &mut self.timestep_factor,
            Range::open_closed(0.0, 1.0),
            "C_cool: each particle's step is at most C_cool t_cool (PHANTOM's 0.05)",
        );
    }
}

/// β-cooling's du/dt at thermal energy `u` where the angular frequency is `omega`.
#[inline]
pub fn beta_rate(u: f64, omega: f64, beta: f64) -> f64 {
    -u * omega / beta
}
