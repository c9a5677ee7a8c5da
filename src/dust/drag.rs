//! Stopping times: how fast the drag brings a grain species to the gas's velocity.
//!
//! The stopping time here is that of the relative velocity in a mixture (Laibe & Price 2012a):
//! for a drag coefficient K between gas of density ρ_g and dust of density ρ_d,
//! d(Δv)/dt = −Δv/t_s with t_s = ρ_g ρ_d / (K (ρ_g + ρ_d)). A grain's own stopping time
//! against the gas is t_s (ρ_g + ρ_d)/ρ_g.

use crate::dust::{DragLaw, DustOptions};
use std::f64::consts::PI;

/// The local state a stopping time depends on.
#[derive(Clone, Copy, Debug)]
pub struct DragState {
    /// Gas density.
    pub rho_gas: f64,
    /// Density of this species.
    pub rho_dust: f64,
    /// Density of the mixture the relative velocity is shared by (gas plus this species for a
    /// pair of fluids; gas plus all dust for the one-fluid mixture).
    pub rho_total: f64,
    /// Gas sound speed.
    pub cs: f64,
    /// Adiabatic index (1 for isothermal gas).
    pub gamma: f64,
    /// |Δv|² between dust and gas (0 in the terminal-velocity approximation).
    pub dv2: f64,
}

impl DustOptions {
    /// Stopping time of species `l`.
    #[inline]
    pub fn stopping_time(&self, l: usize, s: &DragState) -> f64 {
        match self.drag {
            DragLaw::ConstantK => s.rho_gas * s.rho_dust / (self.k_drag[l] * s.rho_total),
            DragLaw::ConstantTs => self.stopping_time[l],
            DragLaw::Epstein => {
                // Mean thermal speed of the gas molecules: √(8 k T/(π μ)) = √(8/(π γ)) c_s.
                let v_th = (8.0 / (PI * s.gamma)).sqrt() * s.cs;
                // Kwok (1975): the correction for a supersonic drift.
                let f = (1.0 + 9.0 * PI / 128.0 * s.dv2 / (v_th * v_th)).sqrt();
                self.grain_density * self.grain_size[l] / (s.rho_total * v_th * f)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> DragState {
        DragState {
            rho_gas: 1.0,
            rho_dust: 0.5,
            rho_total: 1.5,
            cs: 2.0,
            gamma: 1.4,
            dv2: 0.0,
        }
    }

    #[test]
    fn constant_k_is_the_mixture_relaxation_time() {
        let o = DustOptions {
            k_drag: vec![10.0],
            ..DustOptions::default()
        };
        // t_s = ρ_g ρ_d / (K (ρ_g + ρ_d)) = 0.5 / 15.
        assert!((o.stopping_time(0, &state()) - 0.5 / 15.0).abs() < 1e-15);
    }

    #[test]
    fn epstein_scales_with_size_and_inverse_density_and_slows_when_supersonic() {
        let o = DustOptions {
            drag: DragLaw::Epstein,
            grain_size: vec![1e-3, 2e-3],
            grain_density: 3.0,
            ..DustOptions::default()
        };
        let s = state();
        let t0 = o.stopping_time(0, &s);
        let v_th = (8.0 / (PI * 1.4)).sqrt() * 2.0;
        assert!((t0 - 3.0e-3 / (1.5 * v_th)).abs() < 1e-15 * t0.max(1.0));
        assert!((o.stopping_time(1, &s) / t0 - 2.0).abs() < 1e-14);
        let dense = DragState {
            rho_total: 3.0,
            ..s
        };
        assert!((o.stopping_time(0, &dense) / t0 - 0.5).abs() < 1e-14);
        // A drift of v_th shortens t_s by √(1 + 9π/128).
        let fast = DragState {
            dv2: v_th * v_th,
            ..s
        };
        let ratio = t0 / o.stopping_time(0, &fast);
        assert!((ratio - (1.0 + 9.0 * PI / 128.0).sqrt()).abs() < 1e-14);
    }
}
