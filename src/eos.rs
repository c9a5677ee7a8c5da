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
    /// PHANTOM's barotropic law (`ieos = 8`), the thermal physics of a collapsing cloud without
    /// radiative transfer: isothermal at c_s below ρ₁, where the gas is optically thin and cools
    /// freely; P ∝ ρ^γ₁ above it (the first core traps its heat); P ∝ ρ^γ₂ above ρ₂ (`rho2`
    /// infinite: no second break). P is continuous at each break, and c_s² = γ P/ρ with the
    /// local γ. No thermal energy is stored or evolved.
    Barotropic {
        cs: f64,
        rho1: f64,
        gamma1: f64,
        rho2: f64,
        gamma2: f64,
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
            Eos::Isothermal { .. } | Eos::LocallyIsothermal { .. } | Eos::Barotropic { .. } => 1.0,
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
            Eos::Barotropic {
                cs,
                rho1,
                gamma1,
                rho2,
                gamma2,
            } => {
                let (p, gamma) = if rho < rho1 {
                    (cs * cs * rho, 1.0)
                } else if rho < rho2 {
                    (cs * cs * rho1 * (rho / rho1).powf(gamma1), gamma1)
                } else {
                    let p2 = cs * cs * rho1 * (rho2 / rho1).powf(gamma1);
                    (p2 * (rho / rho2).powf(gamma2), gamma2)
                };
                (p, (gamma * p / rho).sqrt())
            }
        }
    }

    /// Specific thermal energy that gives pressure `p` at density `rho` (for set-ups).
    pub fn u_from_pressure(&self, rho: f64, p: f64) -> f64 {
        match *self {
            Eos::Adiabatic { gamma } => p / ((gamma - 1.0) * rho),
            Eos::Isothermal { .. } | Eos::LocallyIsothermal { .. } | Eos::Barotropic { .. } => 0.0,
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
            Eos::Barotropic {
                cs,
                rho1,
                gamma1,
                rho2,
                gamma2,
            } => {
                let positive = |x: f64| x > 0.0 && x.is_finite();
                if !positive(cs) {
                    return Err(format!("eos.cs must be > 0, got {cs}"));
                }
                if !positive(rho1) {
                    return Err(format!("eos.rho_crit must be > 0, got {rho1}"));
                }
                // P must rise with ρ on every piece (a falling pressure has no sound speed).
                if !positive(gamma1) {
                    return Err(format!(
                        "eos.gamma1 must be > 0 (the pressure must rise with density), got \
                         {gamma1}"
                    ));
                }
                if rho2.is_nan() || rho2 <= rho1 {
                    return Err(format!(
                        "eos.rho_crit2 must lie above eos.rho_crit = {rho1}, got {rho2}"
                    ));
                }
                if !positive(gamma2) {
                    return Err(format!(
                        "eos.gamma2 must be > 0 (the pressure must rise with density), got \
                         {gamma2}"
                    ));
                }
                Ok(())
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

    /// The barotropic law against its pieces written out: isothermal below ρ₁, P continuous
    /// at both breaks, c_s² = γ P/ρ on each piece (a finite difference of P), and the bad
    /// parameters refused by name.
    #[test]
    fn the_barotropic_law_is_continuous_and_its_sound_speed_is_dp_drho() {
        let eos = Eos::Barotropic {
            cs: 0.2,
            rho1: 1e-2,
            gamma1: 1.4,
            rho2: 1e2,
            gamma2: 1.1,
        };
        let at = |rho: f64| eos.pressure_sound_speed(rho, 0.0, DVec3::ZERO);
        let (p, c) = at(1e-3);
        assert!((p - 0.04e-3).abs() < 1e-18 && (c - 0.2).abs() < 1e-15);
        for rho_break in [1e-2, 1e2] {
            let (below, above) = (at(rho_break * (1.0 - 1e-12)).0, at(rho_break).0);
            assert!((above / below - 1.0).abs() < 1e-11, "jump at {rho_break}");
        }
        // Between the breaks P = c_s² ρ₁ (ρ/ρ₁)^1.4.
        let (p, _) = at(1.0);
        assert!((p - 0.04e-2 * 100f64.powf(1.4)).abs() < 1e-12 * p);
        for rho in [1e-4, 0.5, 3e3] {
            let d = 1e-6 * rho;
            let slope = (at(rho + d).0 - at(rho - d).0) / (2.0 * d);
            let (_, c) = at(rho);
            assert!((c * c / slope - 1.0).abs() < 1e-6, "ρ = {rho}");
        }
        assert!(!eos.evolves_energy() && eos.validate().is_ok());
        let bad = |eos: Eos, key: &str| {
            let err = eos.validate().unwrap_err();
            assert!(err.contains(key), "{err}");
        };
        let Eos::Barotropic {
            cs,
            rho1,
            gamma1,
            rho2,
            gamma2,
        } = eos
        else {
            unreachable!()
        };
        let with = |gamma1: f64, rho2: f64, gamma2: f64| Eos::Barotropic {
            cs,
            rho1,
            gamma1,
            rho2,
            gamma2,
        };
        bad(with(-0.5, rho2, gamma2), "eos.gamma1");
        bad(with(gamma1, 0.5 * rho1, gamma2), "eos.rho_crit2");
        bad(with(gamma1, rho2, 0.0), "eos.gamma2");
        // One break: ρ₂ infinite.
        assert!(with(gamma1, f64::INFINITY, 1.0).validate().is_ok());
    }
}
