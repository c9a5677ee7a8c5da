//! Equations of state: pressure and sound speed from density and (when adiabatic) thermal energy.

/// The equation of state of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Eos {
    /// Ideal gas P = (γ − 1) ρ u; the thermal energy u is evolved.
    Adiabatic { gamma: f64 },
    /// P = c_s² ρ with a fixed sound speed; no thermal energy is stored or evolved.
    Isothermal { cs: f64 },
    /// P = c_s(r)² ρ with c_s = c_s0 (r/R_0)^(−q), r the distance from the origin (spherical, as
    /// PHANTOM's `ieos = 3`, so that a tilted disc has the same profile in its own plane), or
    /// from sink `sink` (0-based) when the star is a sink that moves: the temperature of a disc
    /// fixed by its star (no thermal energy evolved).
    LocallyIsothermal {
        cs0: f64,
        r0: f64,
        q: f64,
        sink: Option<usize>,
    },
}

impl Eos {
    /// True when the thermal energy must be stored and integrated.
    pub fn evolves_energy(&self) -> bool {
        matches!(self, Eos::Adiabatic { .. })
    }

    /// γ for an adiabatic gas, 1 for an isothermal one.
    pub fn gamma(&self) -> f64 {
        match *self {
            Eos::Adiabatic { gamma } => gamma,
            Eos::Isothermal { .. } | Eos::LocallyIsothermal { .. } => 1.0,
        }
    }

    /// (P, c_s) from ρ and u (u is ignored when isothermal) at position `x` from the centre (the
    /// origin, or the sink a locally isothermal EOS names).
    #[inline(always)]
    pub fn pressure_sound_speed(&self, rho: f64, u: f64, x: glam::DVec3) -> (f64, f64) {
        match *self {
            Eos::Adiabatic { gamma } => {
                let p = (gamma - 1.0) * rho * u.max(0.0);
                (p, (gamma * p / rho).sqrt())
            }
            Eos::Isothermal { cs } => (cs * cs * rho, cs),
            Eos::LocallyIsothermal { cs0, r0, q, .. } => {
                let cs = cs0 * (x.length() / r0).powf(-q);
                (cs * cs * rho, cs)
            }
        }
    }

    /// Specific thermal energy that gives pressure `p` at density `rho` (for set-ups).
    pub fn u_from_pressure(&self, rho: f64, p: f64) -> f64 {
        match *self {
            Eos::Adiabatic { gamma } => p / ((gamma - 1.0) * rho),
            Eos::Isothermal { .. } | Eos::LocallyIsothermal { .. } => 0.0,
        }
    }

    /// Checks the parameters; the message names the bad value.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Eos::Adiabatic { gamma } if !(gamma > 1.0 && gamma.is_finite()) => {
                Err(format!("eos.gamma must be > 1, got {gamma}"))
            }
            Eos::Isothermal { cs } if !(cs > 0.0 && cs.is_finite()) => {
                Err(format!("eos.cs must be > 0, got {cs}"))
            }
            Eos::LocallyIsothermal { cs0, r0, q, .. }
                if !(cs0 > 0.0
                    && cs0.is_finite()
                    && r0 > 0.0
                    && r0.is_finite()
                    && q.is_finite()) =>
            {
                Err(format!(
                    "a locally isothermal EOS needs c_s0 > 0, R_0 > 0 and a finite q, got \
                     c_s0 = {cs0}, R_0 = {r0}, q = {q}"
                ))
            }
            _ => Ok(()),
        }
    }
}

/// P and c_s of every particle from its gas density `rho_gas(p, i)` (ρ for pure gas; a dusty
/// mixture's gas share) and u, with the distance measured from `centre`. Two-fluid dust particles
/// are pressureless.
pub fn apply<V: crate::dim::Vector>(
    eos: &Eos,
    p: &mut crate::particles::Particles<V>,
    centre: glam::DVec3,
    rho_gas: impl Fn(&crate::particles::Particles<V>, usize) -> f64 + Sync,
) {
    use rayon::prelude::*;
    let mut pressure = std::mem::take(&mut p.p);
    let mut cs = std::mem::take(&mut p.cs);
    {
        let p = &*p;
        let u = p.u.as_deref();
        let kinds = p.kind.as_deref();
        pressure
            .par_iter_mut()
            .zip(cs.par_iter_mut())
            .enumerate()
            .for_each(|(i, (pi, ci))| {
                if kinds.is_some_and(|k| k[i].is_dust()) {
                    (*pi, *ci) = (0.0, 0.0);
                    return;
                }
                (*pi, *ci) = eos.pressure_sound_speed(
                    rho_gas(p, i),
                    u.map_or(0.0, |u| u[i]),
                    p.x[i].to_dvec3() - centre,
                );
            });
    }
    p.p = pressure;
    p.cs = cs;
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_locally_isothermal_gas_has_the_sound_speed_of_its_distance_from_the_star() {
        let eos = Eos::LocallyIsothermal {
            cs0: 0.05,
            r0: 1.0,
            q: 0.25,
            sink: None,
        };
        let (p, c) = eos.pressure_sound_speed(2.0, 0.0, DVec3::new(0.6, 0.0, 0.8));
        assert!((c - 0.05).abs() < 1e-16 && (p - 2.0 * 0.05 * 0.05).abs() < 1e-16);
        // r = 4 in any direction (a tilted disc sees the same): c_s0 4^(−1/4).
        let want = 0.05 * 4f64.powf(-0.25);
        for x in [DVec3::new(0.0, 4.0, 0.0), DVec3::new(2.4, 0.0, -3.2)] {
            let (_, c) = eos.pressure_sound_speed(1.0, 0.0, x);
            assert!((c - want).abs() < 1e-16, "{c} against {want}");
        }
        assert!(!eos.evolves_energy() && eos.gamma() == 1.0);
        assert!(
            Eos::LocallyIsothermal {
                cs0: 0.0,
                r0: 1.0,
                q: 0.0,
                sink: None
            }
            .validate()
            .is_err()
        );
    }
}
