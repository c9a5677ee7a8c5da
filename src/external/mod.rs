//! External forces: a central point mass, and the Lense–Thirring precession of orbits around a
//! spinning one (as in Nealon, Price & Nixon 2015):
//!
//! a = −G M r/|r|³ + v × Ω_p,   Ω_p = 2S/|r|³ − 6 (S·r) r/|r|⁵   (G = c = 1 for the spin term),
//!
//! with r measured from the mass and S its spin angular momentum. The velocity-dependent term
//! does no work; the leapfrog takes it implicitly in the closing kick (as PHANTOM does):
//! v = v_half + ½dt (a_rest + v × Ω_p) is solved for v exactly, which keeps the step
//! time-reversible and the energy unchanged by the spin term. The opening kick uses the
//! previous step's v × Ω_p, which the closing kick leaves in the acceleration.
//!
//! [`plugin`] is its part in a run ([`ExternalRun`]): the pull on the gas, the timestep, the
//! precession, and accretion onto the mass.

pub mod plugin;

use glam::DVec3;
pub use plugin::{Accreted, ExternalRun};

/// The external forces of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalForces {
    /// G M of the central mass.
    pub gm: f64,
    /// Where it sits (fixed).
    pub centre: DVec3,
    /// Spin angular momentum S of the mass, for Lense–Thirring precession (3D only).
    pub spin: Option<DVec3>,
    /// C in the timestep dt < C √(|r|/|a_ext|) = C/Ω (the orbital frequency at the particle).
    pub timestep_factor: f64,
    /// Particles closer than this to the mass are accreted: removed at the end of the step,
    /// their mass, momentum and angular momentum counted as the mass's (0: none).
    pub accretion_radius: f64,
}

impl Default for ExternalForces {
    fn default() -> Self {
        ExternalForces {
            gm: 1.0,
            centre: DVec3::ZERO,
            spin: None,
            timestep_factor: 0.25,
            accretion_radius: 0.0,
        }
    }
}

impl ExternalForces {
    pub fn validate(&self, dim: usize) -> Result<(), String> {
        if !(self.gm > 0.0 && self.gm.is_finite()) {
            return Err(format!("external.gm must be > 0, got {}", self.gm));
        }
        if !(self.timestep_factor > 0.0 && self.timestep_factor <= 1.0) {
            return Err(format!(
                "external.timestep_factor must be in (0, 1], got {}",
                self.timestep_factor
            ));
        }
        if !(self.accretion_radius >= 0.0 && self.accretion_radius.is_finite()) {
            return Err(format!(
                "external.accretion_radius must be ≥ 0, got {}",
                self.accretion_radius
            ));
        }
        if self.spin.is_some() && dim != 3 {
            return Err(format!(
                "Lense–Thirring precession needs 3D; the scene is {dim}D"
            ));
        }
        Ok(())
    }

    /// The point mass's acceleration and potential per unit mass at `x`.
    #[inline]
    pub fn gravity(&self, x: DVec3) -> (DVec3, f64) {
        let r = x - self.centre;
        let r2 = r.length_squared();
        let inv_r = 1.0 / r2.sqrt();
        (-r * (self.gm * inv_r * inv_r * inv_r), -self.gm * inv_r)
    }

    /// Ω_p at `x` (zero without spin).
    #[inline]
    pub fn precession(&self, x: DVec3) -> DVec3 {
        let Some(s) = self.spin else {
            return DVec3::ZERO;
        };
        let r = x - self.centre;
        let r2 = r.length_squared();
        let inv_r = 1.0 / r2.sqrt();
        let inv_r3 = inv_r * inv_r * inv_r;
        s * (2.0 * inv_r3) - r * (6.0 * s.dot(r) * inv_r3 * inv_r * inv_r)
    }

    /// The stable step at `x` for acceleration `a_ext`.
    #[inline]
    pub fn timestep(&self, x: DVec3, a_ext: DVec3) -> f64 {
        let r = (x - self.centre).length();
        let a = a_ext.length();
        if a > 0.0 {
            self.timestep_factor * (r / a).sqrt()
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precession_vector_is_the_lense_thirring_field() {
        let e = ExternalForces {
            spin: Some(DVec3::new(0.0, 0.0, 0.5)),
            ..ExternalForces::default()
        };
        // In the equatorial plane S·r = 0: Ω_p = 2S/r³.
        let om = e.precession(DVec3::new(2.0, 0.0, 0.0));
        assert!((om - DVec3::new(0.0, 0.0, 2.0 * 0.5 / 8.0)).length() < 1e-16);
        // On the axis: 2S/r³ − 6 S r²/r⁵ = −4S/r³.
        let om = e.precession(DVec3::new(0.0, 0.0, 2.0));
        assert!((om - DVec3::new(0.0, 0.0, -4.0 * 0.5 / 8.0)).length() < 1e-16);
        let (g, phi) = e.gravity(DVec3::new(3.0, 4.0, 0.0));
        assert!((g.length() - 1.0 / 25.0).abs() < 1e-16 && (phi + 0.2).abs() < 1e-16);
    }
}
