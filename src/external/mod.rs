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

use crate::dim::Vector;
use glam::DVec3;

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

/// A Vector from the first components of a DVec3.
#[inline(always)]
pub fn from_dvec3<V: Vector>(d: DVec3) -> V {
    let mut v = V::ZERO;
    for k in 0..V::DIM {
        v[k] = d[k];
    }
    v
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

    /// The closing kick with the spin term implicit: the v that solves v = b + v × w, with
    /// b = v_half + ½dt a_rest and w = ½dt Ω_p: v = (b + b × w + (b·w) w) / (1 + |w|²).
    #[inline]
    pub fn implicit_kick(b: DVec3, w: DVec3) -> DVec3 {
        (b + b.cross(w) + w * b.dot(w)) / (1.0 + w.length_squared())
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
    fn the_implicit_kick_solves_its_equation_and_keeps_the_speed_of_a_pure_rotation() {
        let b = DVec3::new(0.3, -1.2, 0.7);
        let w = DVec3::new(0.05, 0.4, -0.2);
        let v = ExternalForces::implicit_kick(b, w);
        assert!((v - (b + v.cross(w))).length() < 1e-15);
        // With v = b + (v + v_old) × w/2... a pure rotation: from v0, b = v0 + v0 × w, the kick
        // gives the Crank–Nicolson rotation, which keeps |v|.
        let v0 = DVec3::new(1.0, 2.0, -0.5);
        let v1 = ExternalForces::implicit_kick(v0 + v0.cross(w), w);
        assert!((v1.length() - v0.length()).abs() < 1e-14);
    }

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
