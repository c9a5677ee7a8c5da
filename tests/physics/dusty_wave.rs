//! The exact linear dusty wave (`exact::dusty::DustyWave`) against an independent code: PHANTOM's
//! own two-fluid run of its `dustywave` test (tests/data/phantom-dumps/dustywave_00010, t = 0.1;
//! 9216 gas and 9216 dust particles, K = 1000, c_s = 1, ρ_g = ρ_d = 1, amplitude 1e-4, the
//! seed sin k(x − x_min) = −sin kx on x in [−0.5, 0.5]). The sin and cos parts of both phases'
//! velocities and densities agree to 2e-3 of the amplitude (PHANTOM's own numerical error at its
//! resolution: 1.8e-3 for the velocities, 7e-4 for the densities), and a drag ten times weaker is
//! clearly told apart.

use phasma::exact::dusty::{DustyWave, WaveGas, WaveState};
use phasma::input::phantom::Dump;
use std::f64::consts::PI;

/// The (sin kx, cos kx) parts of f over one period, each sample weighted by the volume it
/// stands for (`w`: m/ρ for particles, whose spacing carries the density perturbation; without
/// it the density's parts come out twice too large).
fn parts(x: &[f64], f: &[f64], w: &[f64], k: f64) -> (f64, f64) {
    let n: f64 = w.iter().sum();
    let s: f64 = (0..x.len()).map(|i| w[i] * f[i] * (k * x[i]).sin()).sum();
    let c: f64 = (0..x.len()).map(|i| w[i] * f[i] * (k * x[i]).cos()).sum();
    (2.0 * s / n, 2.0 * c / n)
}

#[test]
fn the_exact_dusty_wave_matches_phantoms_two_fluid_run() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/phantom-dumps/dustywave_00010");
    let d = Dump::read(&path).unwrap();
    let t = d.time().unwrap();
    let (x, vx, itype) = (
        d.array("x").unwrap(),
        d.array("vx").unwrap(),
        d.itype().unwrap(),
    );
    let rho = d.densities().unwrap();
    let k = 2.0 * PI;
    let of = |ty: i64| {
        let pick: Vec<usize> = (0..x.len()).filter(|&i| itype[i] == ty).collect();
        let xs: Vec<f64> = pick.iter().map(|&i| x[i]).collect();
        let vs: Vec<f64> = pick.iter().map(|&i| vx[i]).collect();
        let rs: Vec<f64> = pick.iter().map(|&i| rho[i]).collect();
        let w: Vec<f64> = rs.iter().map(|r| 1.0 / r).collect();
        (parts(&xs, &vs, &w, k), parts(&xs, &rs, &w, k))
    };
    let ((gas, gas_rho), (dust, dust_rho)) = (of(1), of(7));
    // Adiabatic γ = 5/3 with P₀ = 0.6 (u = 0.9 in the dump): c_s = 1.
    let exact = |k_drag: f64| {
        let w = DustyWave {
            rho_gas: 1.0,
            rho_dust: 1.0,
            k_drag,
            gas: WaveGas::Adiabatic {
                gamma: 5.0 / 3.0,
                p0: 0.6,
            },
            wavenumber: k,
            amplitude: -1e-4,
        };
        let xs: Vec<f64> = (0..1000)
            .map(|i| -0.5 + (i as f64 + 0.5) / 1000.0)
            .collect();
        let s = w.states(&xs, t);
        let ones = vec![1.0; xs.len()];
        let f =
            |g: fn(&WaveState) -> f64| parts(&xs, &s.iter().map(g).collect::<Vec<_>>(), &ones, k);
        (
            f(|s| s.v_gas),
            f(|s| s.v_dust),
            f(|s| s.rho_gas),
            f(|s| s.rho_dust),
        )
    };
    let off = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs().max((a.1 - b.1).abs());
    let (eg, ed, egr, edr) = exact(1000.0);
    eprintln!("PHANTOM v_g {gas:?} v_d {dust:?} ρ_g {gas_rho:?} ρ_d {dust_rho:?}");
    eprintln!("exact   v_g {eg:?} v_d {ed:?} ρ_g {egr:?} ρ_d {edr:?}");
    assert!(off(gas, eg) < 2e-7, "gas: {gas:?} against {eg:?}");
    assert!(off(dust, ed) < 2e-7, "dust: {dust:?} against {ed:?}");
    assert!(
        off(gas_rho, egr) < 2e-7,
        "gas density: {gas_rho:?} against {egr:?}"
    );
    assert!(
        off(dust_rho, edr) < 2e-7,
        "dust density: {dust_rho:?} against {edr:?}"
    );
    let (wg, wd, _, _) = exact(100.0);
    assert!(
        off(dust, wd).max(off(gas, wg)) > 1e-6,
        "K = 100 fits as well"
    );
}
