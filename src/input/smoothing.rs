//! Smoothing lengths for data that has none (N-body particles, moving-mesh cells): h and ρ of
//! every particle from its neighbours, h = hfact (m/ρ)^(1/3) solved with the solver's own tree
//! and density pass, with the kernel the data will be drawn with.

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::hydro::HydroOptions;
use crate::integrate::Simulation;
use crate::particles::Particles;
use glam::DVec3;
use phasma_render::Kernel;

/// h and ρ (in the particles' order) of particles at `pos` with masses `m`, in 3D.
pub fn from_neighbours(
    pos: &[[f64; 3]],
    m: &[f64],
    kernel: Kernel,
    hfact: f64,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let n = pos.len();
    if n < 2 {
        return Err(format!(
            "{n} particle(s): too few to find smoothing lengths from neighbours"
        ));
    }
    if n > u32::MAX as usize {
        return Err(format!("{n} particles: more than the tree can index"));
    }
    let x: Vec<DVec3> = pos.iter().map(|p| DVec3::from_array(*p)).collect();
    // A placeholder: the first guess comes from each particle's tree leaf, and the density
    // pass's iterations (and its bisection where they stall) take it from there.
    let (lo, hi) = x.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let extent = (hi - lo).max(DVec3::splat(1e-300));
    let volume = extent.x * extent.y * extent.z;
    let h0 = hfact * (volume / n as f64).cbrt();
    let particles = Particles::new(x, m.to_vec(), vec![h0; n]);
    let mut hydro = HydroOptions::new(kernel);
    hydro.hfact = hfact;
    hydro.shock.switch = false;
    let mut sim = Simulation::new(
        particles,
        Domain::open(),
        hydro,
        Eos::Isothermal { cs: 1.0 },
    )?;
    sim.densities_from_leaves();
    // Back into the particles' own order.
    let p = &sim.particles;
    let (mut h, mut rho) = (vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        let i = p.id[k] as usize;
        h[i] = p.h[k];
        rho[i] = p.rho[k];
    }
    Ok((h, rho))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cubic_lattice_gets_its_spacing_times_hfact() {
        // 16³ points 0.1 apart: inside, ρ = m/dx³ and h = hfact dx (to the solver's tolerance).
        let (nx, dx, m) = (16, 0.1, 0.001);
        let pos: Vec<[f64; 3]> = (0..nx * nx * nx)
            .map(|k| {
                let (i, j, l) = (k % nx, (k / nx) % nx, k / (nx * nx));
                [i as f64 * dx, j as f64 * dx, l as f64 * dx]
            })
            .collect();
        let (h, rho) = from_neighbours(&pos, &vec![m; pos.len()], Kernel::CubicM4, 1.2).unwrap();
        let inside = |p: &[f64; 3]| p.iter().all(|&c| c > 0.45 && c < 1.05);
        let mut checked = 0;
        for (k, _) in pos.iter().enumerate().filter(|(_, p)| inside(p)) {
            assert!(
                (rho[k] * dx * dx * dx / m - 1.0).abs() < 2e-3,
                "ρ {}",
                rho[k]
            );
            assert!((h[k] / (1.2 * dx) - 1.0).abs() < 1e-3, "h {}", h[k]);
            checked += 1;
        }
        assert!(checked > 100);
    }
}
