//! The exact linear dusty wave (`exact::dusty::DustyWave`) against an independent code: PHANTOM's
//! own two-fluid run of its `dustywave` test (../shared/phantom-dumps/dustywave_00010, t = 0.1;
//! 9216 gas and 9216 dust particles, K = 1000, c_s = 1, ρ_g = ρ_d = 1, amplitude 1e-4, the
//! seed sin k(x − x_min) = −sin kx on x in [−0.5, 0.5]). The velocities' sin and cos parts agree to
//! 2e-3 of the amplitude (PHANTOM's own numerical error at its resolution), and a drag ten times
//! weaker is clearly told apart.

use phasma::exact::dusty::{DustyWave, WaveGas, WaveState};
use phasma::input::phantom::Dump;
use std::f64::consts::PI;

/// The (sin kx, cos kx) parts of f over one period (uniformly spaced samples).
fn parts(x: &[f64], f: &[f64], k: f64) -> (f64, f64) {
    let n = x.len() as f64;
    let s: f64 = x.iter().zip(f).map(|(x, f)| f * (k * x).sin()).sum();
    let c: f64 = x.iter().zip(f).map(|(x, f)| f * (k * x).cos()).sum();
    (2.0 * s / n, 2.0 * c / n)
}

#[test]
fn the_exact_dusty_wave_matches_phantoms_two_fluid_run() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/phantom-dumps/dustywave_00010");
    let d = Dump::read(&path).unwrap();
    let t = d.time().unwrap();
    let (x, vx, itype) = (
        d.array("x").unwrap(),
        d.array("vx").unwrap(),
        d.itype().unwrap(),
    );
    let k = 2.0 * PI;
    let of = |ty: i64| {
        let pick: Vec<usize> = (0..x.len()).filter(|&i| itype[i] == ty).collect();
        let xs: Vec<f64> = pick.iter().map(|&i| x[i]).collect();
        let vs: Vec<f64> = pick.iter().map(|&i| vx[i]).collect();
        parts(&xs, &vs, k)
    };
    let (gas, dust) = (of(1), of(7));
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
        let f = |g: fn(&WaveState) -> f64| parts(&xs, &s.iter().map(g).collect::<Vec<_>>(), k);
        (f(|s| s.v_gas), f(|s| s.v_dust))
    };
    let off = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs().max((a.1 - b.1).abs());
    let (eg, ed) = exact(1000.0);
    eprintln!("PHANTOM gas {gas:?} dust {dust:?}; exact gas {eg:?} dust {ed:?}");
    assert!(off(gas, eg) < 2e-7, "gas: {gas:?} against {eg:?}");
    assert!(off(dust, ed) < 2e-7, "dust: {dust:?} against {ed:?}");
    let (wg, wd) = exact(100.0);
    assert!(
        off(dust, wd).max(off(gas, wg)) > 1e-6,
        "K = 100 fits as well"
    );
}
