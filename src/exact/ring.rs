//! The viscous spreading of a ring (Lynden-Bell & Pringle 1974; Pringle 1981 eq. 2.13): with a
//! constant kinematic viscosity ν, a ring of mass M released at R_0 has
//!
//! Σ(x, τ) = M / (π R_0²) · τ⁻¹ x^(−1/4) exp(−(1 + x²)/τ) I_{1/4}(2x/τ),
//!
//! x = R/R_0, τ = 12 ν t / R_0² (t from a ring of zero width). A disc whose c_s² ∝ R^(−3/2)
//! (q = 3/4) and constant α_SS has ν = α_SS c_s H = α_SS c_s²/Ω constant.

/// e^(−z) I_ν(z), the exponentially scaled modified Bessel function of the first kind, for
/// ν ≥ 0, z ≥ 0: the power series below z = 40, the asymptotic expansion above (both to ~1e-14
/// relative).
pub fn bessel_i_scaled(nu: f64, z: f64) -> f64 {
    if z == 0.0 {
        return if nu == 0.0 { 1.0 } else { 0.0 };
    }
    if z < 40.0 {
        // Σ (z/2)^(2k+ν) / (k! Γ(k + ν + 1)), each term from the last.
        let half = 0.5 * z;
        let mut term = half.powf(nu) / gamma(nu + 1.0);
        let mut sum = term;
        let q = half * half;
        for k in 1..500 {
            let kf = k as f64;
            term *= q / (kf * (kf + nu));
            sum += term;
            if term < 1e-17 * sum {
                break;
            }
        }
        sum * (-z).exp()
    } else {
        // e^z/√(2πz) Σ (−1)^k a_k(ν)/z^k, a_k = Π_{j=1..k} (4ν² − (2j − 1)²) / (k! 8^k).
        let mu = 4.0 * nu * nu;
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..30 {
            let kf = k as f64;
            let next = -term * (mu - (2.0 * kf - 1.0).powi(2)) / (kf * 8.0 * z);
            if next.abs() > term.abs() {
                break;
            }
            term = next;
            sum += term;
            if term.abs() < 1e-17 {
                break;
            }
        }
        sum / (2.0 * std::f64::consts::PI * z).sqrt()
    }
}

/// Γ(x) for x > 0 (Lanczos, g = 7, nine terms: ~1e-15 relative).
pub fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// Σ of the spreading ring of unit mass at R_0 = 1, at x = R/R_0 and τ = 12 ν t/R_0².
pub fn ring_sigma(x: f64, tau: f64) -> f64 {
    if x <= 0.0 || tau <= 0.0 {
        return 0.0;
    }
    let z = 2.0 * x / tau;
    // exp(−(1 + x²)/τ) I(z) = exp(−(1 − x)²/τ) e^(−z) I(z): no overflow for narrow rings.
    (-(1.0 - x).powi(2) / tau).exp() * bessel_i_scaled(0.25, z) * x.powf(-0.25)
        / (std::f64::consts::PI * tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_and_bessel_match_known_values() {
        assert!((gamma(1.25) - 0.906_402_477_055_477).abs() < 1e-14);
        assert!((gamma(5.0) - 24.0).abs() < 1e-12);
        // I_0(1) = 1.2660658777520082, I_{1/2}(z) = √(2/(πz)) sinh z.
        assert!((bessel_i_scaled(0.0, 1.0) * 1f64.exp() - 1.266_065_877_752_008_2).abs() < 1e-14);
        for z in [0.3, 5.0, 39.0, 41.0, 200.0] {
            let want = (2.0 / (std::f64::consts::PI * z)).sqrt() * 0.5 * (1.0 - (-2.0 * z).exp());
            let got = bessel_i_scaled(0.5, z);
            assert!(
                (got / want - 1.0).abs() < 1e-12,
                "z = {z}: {got} against {want}"
            );
        }
        // ν = 1/4 on both sides of the switch from series to asymptotic (mpmath's values).
        for (z, want) in [
            (5.0, 0.182_237_622_039_043),
            (39.999_999_999, 0.063_228_228_296_656_8),
            (40.0, 0.063_228_228_295_862_6),
            (100.0, 0.039_931_835_556_842_9),
        ] {
            let got = bessel_i_scaled(0.25, z);
            assert!(
                (got / want - 1.0).abs() < 1e-12,
                "z = {z}: {got} against {want}"
            );
        }
    }

    #[test]
    fn the_ring_holds_its_mass_and_spreads() {
        // ∫ 2πR Σ dR = 1 at any τ (the viscous torque at the origin lets a little mass through
        // only at late times).
        for tau in [0.01, 0.05, 0.2] {
            let n = 40_000;
            let dx = 4.0 / n as f64;
            let m: f64 = (0..n)
                .map(|i| {
                    let x = (i as f64 + 0.5) * dx;
                    2.0 * std::f64::consts::PI * x * ring_sigma(x, tau) * dx
                })
                .sum();
            assert!(
                (m - 1.0).abs() < 1e-3 * (1.0 + 10.0 * tau),
                "τ = {tau}: mass {m}"
            );
        }
        // Narrow: a Gaussian of variance τ/2 about x = 1.
        let tau = 0.004;
        let peak = ring_sigma(1.0, tau);
        let at = ring_sigma(1.0 + (tau / 2.0f64).sqrt(), tau);
        assert!((at / peak - (-0.5f64).exp()).abs() < 0.03, "{}", at / peak);
    }
}
