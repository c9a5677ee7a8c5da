//! The artificial-viscosity switch of Cullen & Dehnen (2010) in PHANTOM's form (Price et al. 2018
//! §2.2.9): α rises at once to α_loc where the flow is being compressed, and otherwise decays
//! towards it on a time h/(σ c_s).
//!
//! α_loc = min(10 h² ξ max(−d(∇·v)/dt, 0) / c_s², α_max), ξ = |∇·v|² / (|∇·v|² + |∇×v|²) in
//! compressed gas (see [`shear_limiter`]), with d(∇·v)/dt from the values at successive steps. ξ
//! removes the switch's response to shear.

use crate::hydro::ShockCapturing;
use rayon::prelude::*;

/// Where d(∇·v)/dt comes from (see [`crate::hydro::DivvRate`]).
pub enum Rate<'a> {
    /// From ∇·v at the previous evaluation, which is then replaced by the current one.
    Successive(&'a mut [f64]),
    /// Computed by the density pass.
    Given(&'a [f64]),
}

/// Updates α after a density pass; `dt` is the time since the previous evaluation, or `None` on
/// the first one (no time derivative yet: only the decay acts). With individual timesteps,
/// `individual` gives each particle's step (its time since its previous evaluation) and which
/// particles were evaluated: only those are updated.
#[allow(clippy::too_many_arguments)]
pub fn update(
    shock: &ShockCapturing,
    alpha: &mut [f64],
    mut rate: Rate,
    divv: &[f64],
    curlv: &[f64],
    h: &[f64],
    cs: &[f64],
    dt: Option<f64>,
    individual: Option<(&[f64], &[bool])>,
) {
    let amax = shock.alpha_max;
    let decay = shock.decay;
    let (prev, given) = match &mut rate {
        Rate::Successive(p) => (Some(crate::parallel::DisjointSlice::new(p)), None),
        Rate::Given(g) => (None, Some(*g)),
    };
    alpha.par_iter_mut().enumerate().for_each(|(i, a)| {
        let dt = match individual {
            Some((_, active)) if !active[i] => return,
            Some((step, _)) => Some(step[i]),
            None => dt,
        };
        let (dv, c, hi) = (divv[i], cs[i], h[i]);
        // SAFETY: each i is visited by one task only.
        let dprev = prev.as_ref().map(|p| unsafe { p.get(i) });
        let alpha_loc = match dt {
            Some(dt) if dt > 0.0 && c > 0.0 => {
                let ddivv_dt = match (given, dprev) {
                    (Some(g), _) => g[i],
                    (None, Some(dp)) => (dv - dp) / dt,
                    (None, None) => 0.0,
                };
                let xi = shear_limiter(dv, curlv[i]);
                (10.0 * hi * hi * xi * (-ddivv_dt).max(0.0) / (c * c)).min(amax)
            }
            _ => 0.0,
        };
        if *a < alpha_loc {
            *a = alpha_loc;
        } else if let Some(dt) = dt.filter(|_| c > 0.0) {
            let tau = hi / (decay * c);
            *a = alpha_loc + (*a - alpha_loc) * (-dt / tau).exp();
        }
        if let Some(p) = &prev {
            unsafe { p.write(i, dv) };
        }
    });
}

/// ξ, the limiter that keeps the switch off in shear flows, in PHANTOM's form: the compression
/// max(−∇·v, 0)² against |∇×v|², so that expanding gas with any vorticity gets ξ = 0; ξ = 1 when
/// both vanish (nothing to tell a shock from: a 1D flow). Where the gas is compressed this is
/// Cullen & Dehnen's |∇·v|² / (|∇·v|² + |∇×v|²). On the 3D Sod tube the compressive form is
/// what brings the errors to PHANTOM's (L1(ρ) 1.560e-2 at 32 across the left half against the
/// 1.578e-2 of the symmetric form, and PHANTOM's dump 1.561e-2): the symmetric form also fires
/// in the decelerating tail of the rarefaction.
#[inline]
pub fn shear_limiter(divv: f64, curlv: f64) -> f64 {
    let compression = (-divv).max(0.0).powi(2);
    let shear = curlv * curlv;
    if compression + shear > 0.0 {
        compression / (compression + shear)
    } else {
        1.0
    }
}

/// Largest α over the particles (or α_max when the switch is off).
pub fn max_alpha(shock: &ShockCapturing, alpha: Option<&[f64]>) -> f64 {
    match alpha {
        Some(a) => a.iter().copied().fold(0.0, f64::max),
        None => shock.alpha_max,
    }
}

#[cfg(test)]
mod tests {
    use super::shear_limiter;

    #[test]
    fn the_limiter_sees_compression_against_shear() {
        // Compressed gas: Cullen & Dehnen's ratio.
        assert!((shear_limiter(-3.0, 4.0) - 9.0 / 25.0).abs() < 1e-15);
        assert_eq!(shear_limiter(-2.0, 0.0), 1.0);
        // Expanding gas with vorticity: off; with none (1D): no shear to discount.
        assert_eq!(shear_limiter(3.0, 1e-9), 0.0);
        assert_eq!(shear_limiter(3.0, 0.0), 1.0);
        assert_eq!(shear_limiter(0.0, 0.0), 1.0);
    }
}
