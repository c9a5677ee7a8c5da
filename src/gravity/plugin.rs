//! Self-gravity's part in a run: its arrays (the potential, the gravitational acceleration,
//! ζ/Ω), the grad-h term it adds to the density pass, the tree pass right after the hydro's
//! forces (so the force criterion sees the whole acceleration), and the potential energy.

use super::dual::{self, DualScratch};
use super::moments::{self, Moments};
use super::softening::Softening;
use super::walk::{self, GravityScratch, GravityStats, Outputs, Sources};
use super::{FarField, GravityOptions};
use crate::diagnostics::Diagnostics;
use crate::dim::Vector;
use crate::hydro::Active;
use crate::hydro::terms::{DensityPair, DensityTerms};
use crate::parallel::{DisjointSlice, PerThread};
use crate::particles::{ArrayId, Particles};
use crate::physics::{Others, Physics, Stage};
use phasma_render::with_kernel;

/// Snapshot names of gravity's arrays (SWIFT's `Potential`).
pub const POTENTIAL: &str = "Potential";
pub const GRAVITATIONAL_ACCELERATION: &str = "GravitationalAcceleration";
pub const GRAD_H_TERM: &str = "GravityGradHTerm";

/// Where gravity keeps its arrays among the particles' module arrays.
#[derive(Clone, Copy, Debug)]
struct GravityArrays {
    potential: ArrayId,
    acceleration: ArrayId,
    zeta: ArrayId,
}

/// Self-gravity in a run.
pub struct GravityRun {
    pub options: GravityOptions,
    softening: Option<Softening>,
    arrays: Option<GravityArrays>,
    moments: Vec<Moments>,
    /// The positions as x, y and z apart (refilled each pass, kept to reuse the memory).
    apart: [Vec<f64>; 3],
    /// 1/h per particle (refilled each pass).
    hinv: Vec<f64>,
    scratch: PerThread<GravityScratch>,
    dual: DualScratch,
    /// The work of the last pass.
    pub last: GravityStats,
}

impl GravityRun {
    pub fn new(options: GravityOptions) -> Self {
        GravityRun {
            options,
            softening: None,
            arrays: None,
            moments: Vec::new(),
            apart: Default::default(),
            hinv: Vec::new(),
            scratch: PerThread::new(),
            dual: DualScratch::default(),
            last: GravityStats::default(),
        }
    }

    /// The kernel's softened force and potential (once attached).
    pub fn softening(&self) -> Option<&Softening> {
        self.softening.as_ref()
    }

    /// The array the density pass writes ζ/Ω into (once attached).
    pub fn grad_h_array(&self) -> Option<ArrayId> {
        self.arrays.map(|a| a.zeta)
    }

    /// The density pass's terms: ζ/Ω of each particle into `zeta`.
    pub fn density_terms<'a>(&'a self, zeta: &'a mut [f64]) -> GradHTerm<'a> {
        GradHTerm {
            softening: self.softening.as_ref().expect("attached"),
            out: DisjointSlice::new(zeta),
        }
    }
}

/// Self-gravity's part of the force pass: no sums of its own, but the conductivity's signal
/// speed becomes |v_ab·r̂_ab| (the governing equations' choice when the gas self-gravitates:
/// √(|ΔP|/ρ̄) would smooth the pressure gradients that balance gravity).
pub struct SelfGravitySignal;

impl crate::hydro::terms::PairTerms for SelfGravitySignal {
    const CONDUCTIVITY_FROM_VELOCITY: bool = true;
    type Sums = ();

    #[inline(always)]
    fn start(&self) {}

    #[inline(always)]
    fn add<V: Vector>(&self, _: &mut (), _: &crate::hydro::terms::Pair<'_, V>) {}

    #[inline(always)]
    unsafe fn finish<V: Vector>(
        &self,
        _: &(),
        _: usize,
        _: &crate::hydro::force::Neighbour<V>,
        _: &[f64],
        _: &mut V,
        _: &mut f64,
    ) {
    }

    #[inline(always)]
    unsafe fn fixed(&self, _: usize) {}
}

/// ζ_a/Ω_a with ζ_a = (∂h_a/∂ρ_a) Σ_b m_b ∂φ(r_ab, h_a)/∂h_a and ∂h/∂ρ = −h/(3ρ), summed over the
/// density pass's neighbours (the particle itself included).
pub struct GradHTerm<'a> {
    softening: &'a Softening,
    out: DisjointSlice<'a, f64>,
}

impl DensityTerms for GradHTerm<'_> {
    type Sums = f64;

    #[inline(always)]
    fn add<V: Vector>(&self, sums: &mut f64, pair: &DensityPair<V>) {
        *sums += pair.m * self.softening.dphi_dh(pair.q);
    }

    #[inline(always)]
    unsafe fn finish(&self, sums: &f64, i: usize, h: f64, rho: f64, omega: f64) {
        // ∂φ/∂h = dphi_dh/h², so ζ = −(h/3ρ) Σ m dphi_dh/h².
        let zeta = -sums / (3.0 * rho * h);
        // SAFETY: passed on from the caller.
        unsafe { self.out.write(i, zeta / omega) };
    }
}

impl<V: Vector> Physics<V> for GravityRun {
    fn name(&self) -> &'static str {
        "gravity"
    }

    /// 16 for the dual walk: against 32, its near pairs fall from about 3000 to 1200 per
    /// particle and the pass takes ~0.7 of the time (Evrard, 10⁵ particles), while the hydro's
    /// passes cost the same; 8 is slower again (more node pairs, dearer hydro).
    fn leaf_size(&self) -> Option<usize> {
        (self.options.far_field == FarField::NodeNode).then_some(16)
    }

    fn attach(&mut self, run: &mut Stage<V>) -> Result<(), String> {
        self.options.validate()?;
        if V::DIM != 3 {
            return Err(format!(
                "self-gravity ([gravity]) needs 3D; the scene is {}D",
                V::DIM
            ));
        }
        if let Some(axis) = (0..3).find(|&k| run.domain.is_periodic(k)) {
            return Err(format!(
                "self-gravity ([gravity]) needs an open domain: the scene's box is periodic along \
                 {} (periodic gravity by Ewald summation is not implemented)",
                ["x", "y", "z"][axis]
            ));
        }
        self.softening = Some(with_kernel!(run.hydro.kernel, K => Softening::of::<K>()));
        let p = &mut *run.particles;
        let n = p.len();
        self.arrays = Some(GravityArrays {
            potential: p.arrays.add(POTENTIAL, 1, n)?,
            acceleration: p.arrays.add(GRAVITATIONAL_ACCELERATION, 3, n)?,
            zeta: p.arrays.add(GRAD_H_TERM, 1, n)?,
        });
        self.scratch.ensure();
        Ok(())
    }

    fn add_forces(&mut self, run: &mut Stage<V>, active: Option<&Active>) {
        let (Some(ids), Some(softening)) = (self.arrays, self.softening.as_ref()) else {
            return;
        };
        self.scratch.ensure();
        let p = &mut *run.particles;
        moments::refit(run.tree, &p.x, &p.m, &mut self.moments);
        for (axis, c) in self.apart.iter_mut().enumerate() {
            c.clear();
            c.extend(p.x.iter().map(|x| x.to_dvec3()[axis]));
        }
        self.hinv.clear();
        self.hinv.extend(p.h.iter().map(|h| 1.0 / h));
        let mut potential = p.arrays.take(ids.potential);
        let mut acceleration = p.arrays.take(ids.acceleration);
        let Particles {
            x, m, h, a, arrays, ..
        } = p;
        let src = Sources {
            x,
            m,
            h,
            hinv: &self.hinv,
            zeta: arrays.get(ids.zeta),
            apart: &self.apart,
        };
        let out = Outputs {
            a: DisjointSlice::new(a),
            gravity: DisjointSlice::new(&mut acceleration),
            potential: DisjointSlice::new(&mut potential),
        };
        let (tree, moments, options) = (run.tree, &self.moments, &self.options);
        self.last = if options.far_field == FarField::NodeNode {
            let (g, theta, scratch) = (options.g, options.opening_angle, &mut self.dual);
            with_kernel!(run.hydro.kernel, K => dual::evaluate::<V, K>(
                tree, moments, softening, g, theta, &src, &out, active, scratch,
            ))
        } else {
            let scratch = &self.scratch;
            with_kernel!(run.hydro.kernel, K => walk::evaluate::<V, K>(
                tree, moments, softening, options, &src, &out, active, scratch,
            ))
        };
        p.arrays.put_back(ids.potential, potential);
        p.arrays.put_back(ids.acceleration, acceleration);
    }

    /// The potential energy ½ Σ m Φ (summed in particle order: the same for any thread count).
    fn diagnostics(&self, d: &mut Diagnostics, p: &Particles<V>, _others: &Others<V>) {
        if let Some(ids) = self.arrays {
            let phi = p.arrays.get(ids.potential);
            d.potential += 0.5 * p.m.iter().zip(phi).map(|(m, f)| m * f).sum::<f64>();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::Domain;
    use crate::eos::Eos;
    use crate::hydro::HydroOptions;
    use crate::integrate::Simulation;
    use crate::scenes::plummer::{Uniform, plummer_positions};
    use glam::DVec3;
    use phasma_render::{CubicM4, Kernel};

    /// With individual timesteps the dual walk computes only the active particles: their pulls
    /// and potentials must be the full pass's to the bit (the walk only skips pairs of nodes
    /// that hold none of them, and sums the rest in the same order).
    #[test]
    fn an_active_subset_gets_the_full_passs_bits() {
        let x = plummer_positions(3000, &mut Uniform(17));
        let n = x.len();
        let p = Particles::new(x, vec![1.0 / n as f64; n], vec![0.1; n]);
        let hydro = HydroOptions::new(Kernel::CubicM4);
        let mut sim =
            Simulation::new(p, Domain::open(), hydro, Eos::Isothermal { cs: 1e-3 }).unwrap();
        sim.add_physics(Box::new(GravityRun::new(GravityOptions::default())))
            .unwrap();
        sim.initialise();
        let run = sim.module::<GravityRun>().unwrap();
        let ids = run.arrays.unwrap();
        let p = &sim.particles;
        let (full_g, full_phi) = (
            p.arrays.get(ids.acceleration).to_vec(),
            p.arrays.get(ids.potential).to_vec(),
        );
        let tree = sim.tree();
        let leaves: Vec<u32> = tree.leaves.iter().copied().step_by(3).collect();
        let mut flag = vec![false; n];
        for &leaf in &leaves {
            let node = &tree.nodes[leaf as usize];
            for f in &mut flag[node.start as usize..node.end as usize] {
                *f = true;
            }
        }
        let active = Active {
            leaves: &leaves,
            flag: &flag,
        };
        let (mut a, mut g, mut phi) = (vec![DVec3::ZERO; n], vec![0.0; 3 * n], vec![0.0; n]);
        let src = Sources {
            x: &p.x,
            m: &p.m,
            h: &p.h,
            hinv: &run.hinv,
            zeta: p.arrays.get(ids.zeta),
            apart: &run.apart,
        };
        let out = Outputs {
            a: DisjointSlice::new(&mut a),
            gravity: DisjointSlice::new(&mut g),
            potential: DisjointSlice::new(&mut phi),
        };
        let stats = dual::evaluate::<DVec3, CubicM4>(
            tree,
            &run.moments,
            run.softening.as_ref().unwrap(),
            1.0,
            0.5,
            &src,
            &out,
            Some(&active),
            &mut DualScratch::default(),
        );
        let computed = flag.iter().filter(|&&f| f).count();
        assert!(computed > n / 5 && computed < n / 2, "{computed} of {n}");
        assert_eq!(stats.particles as usize, computed);
        for i in (0..n).filter(|&i| flag[i]) {
            assert_eq!(phi[i].to_bits(), full_phi[i].to_bits(), "potential of {i}");
            for c in 0..3 {
                assert_eq!(g[3 * i + c].to_bits(), full_g[3 * i + c].to_bits(), "{i}");
            }
        }
    }
}
