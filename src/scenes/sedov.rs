//! The Sedov–Taylor point blast in a uniform periodic box, in 2D or 3D.
//!
//! A close-packed lattice (triangular in 2D) of uniform density; the blast energy E is deposited
//! as thermal energy with kernel weights over the particles within one kernel support of the
//! centre, as PHANTOM's setup does. The background has a small pressure so that its sound speed,
//! and hence its timestep, is finite.

use crate::boundary::Domain;
use crate::dim::Vector;
use crate::eos::Eos;
use crate::exact::sedov::Sedov as SedovSolution;
use crate::hydro::{HydroOptions, ShockCapturing};
use crate::integrate::Simulation;
use crate::lattice::{self, CLOSE_PACKED_DY, CLOSE_PACKED_DZ};
use crate::options::{Range, Visitor};
use crate::output::render_spec::{ProfileAxis, Quantity, RenderSpec};
use crate::particles::Particles;
use crate::scenes::{AnySimulation, ExactProfile};
use glam::{DVec2, DVec3};
use phasma_render::Kernel;

#[derive(Clone, Debug, PartialEq)]
pub struct Sedov {
    /// 2 or 3.
    pub dim: usize,
    /// Particles along x across the box.
    pub nx: usize,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub energy: f64,
    pub rho: f64,
    /// Background pressure (the similarity solution assumes zero; keep it small).
    pub p_background: f64,
    pub t_end: f64,
    pub shock: ShockCapturing,
    /// Particle lattice: close-packed (triangular in 2D) or cubic (square in 2D).
    pub lattice: SedovLattice,
    /// How the blast energy is spread.
    pub deposit: Deposit,
}

/// Lattice of the Sedov set-up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SedovLattice {
    ClosePacked,
    Cubic,
}

/// How the blast energy is laid down at t = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Deposit {
    /// Weighted by the kernel W(r, h) of the lattice h (one kernel support).
    Kernel,
    /// Uniform within r < 2 hfact Δx (PHANTOM's test_sedov).
    TopHat,
}

impl Default for Sedov {
    fn default() -> Self {
        Sedov {
            dim: 3,
            nx: 32,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            energy: 1.0,
            rho: 1.0,
            p_background: 1e-5,
            t_end: 0.05,
            shock: ShockCapturing::default(),
            lattice: SedovLattice::ClosePacked,
            deposit: Deposit::Kernel,
        }
    }
}

impl Sedov {
    pub fn eos(&self) -> Eos {
        Eos::Adiabatic { gamma: self.gamma }
    }

    fn hydro(&self) -> HydroOptions {
        crate::scenes::hydro_options(self.kernel, self.hfact, self.shock)
    }

    /// The similarity solution for this blast.
    pub fn exact(&self) -> SedovSolution {
        SedovSolution::new(self.gamma, self.dim as u32, self.energy, self.rho)
            .expect("valid Sedov parameters")
    }

    fn validate(&self) -> Result<(), String> {
        if self.dim != 2 && self.dim != 3 {
            return Err(format!("setup.dimension must be 2 or 3, got {}", self.dim));
        }
        if self.nx < 8 {
            return Err(format!("setup.nx must be at least 8, got {}", self.nx));
        }
        if !(self.energy > 0.0 && self.rho > 0.0 && self.p_background > 0.0) {
            return Err(format!(
                "sedov needs energy, rho and p_background > 0 (got {}, {}, {})",
                self.energy, self.rho, self.p_background
            ));
        }
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.validate()?;
        match self.dim {
            2 => self.build_2d().map(AnySimulation::Two),
            _ => self.build_3d().map(AnySimulation::Three),
        }
    }

    pub fn build_2d(&self) -> Result<Simulation<DVec2>, String> {
        let dx = 1.0 / self.nx as f64;
        let (x, size) = match self.lattice {
            SedovLattice::ClosePacked => {
                // Even number of rows so the triangular lattice tiles the periodic box.
                let ny = 2 * ((1.0 / (dx * CLOSE_PACKED_DY) / 2.0).round() as usize).max(1);
                let size = DVec2::new(1.0, ny as f64 * dx * CLOSE_PACKED_DY);
                (lattice::triangular(-size * 0.5, self.nx, ny, dx), size)
            }
            SedovLattice::Cubic => (
                lattice::square(DVec2::splat(-0.5), self.nx, self.nx, dx),
                DVec2::ONE,
            ),
        };
        let min = -size * 0.5;
        let area_per_particle = size.x * size.y / x.len() as f64;
        self.finish(x, area_per_particle, dx, Domain::periodic(min, -min))
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        let dx = 1.0 / self.nx as f64;
        let (x, size) = match self.lattice {
            SedovLattice::ClosePacked => {
                let even = |n: f64| 2 * ((n / 2.0).round() as usize).max(1);
                let ny = even(1.0 / (dx * CLOSE_PACKED_DY));
                let nz = even(1.0 / (dx * CLOSE_PACKED_DZ));
                let size = DVec3::new(
                    1.0,
                    ny as f64 * dx * CLOSE_PACKED_DY,
                    nz as f64 * dx * CLOSE_PACKED_DZ,
                );
                (
                    lattice::close_packed(-size * 0.5, [self.nx, ny, nz], dx),
                    size,
                )
            }
            SedovLattice::Cubic => (
                lattice::cubic(DVec3::splat(-0.5), [self.nx; 3], dx),
                DVec3::ONE,
            ),
        };
        let min = -size * 0.5;
        let volume_per_particle = size.x * size.y * size.z / x.len() as f64;
        self.finish(x, volume_per_particle, dx, Domain::periodic(min, -min))
    }

    fn finish<V: Vector>(
        &self,
        x: Vec<V>,
        volume_per_particle: f64,
        dx: f64,
        domain: Domain<V>,
    ) -> Result<Simulation<V>, String> {
        let hydro = self.hydro();
        let eos = self.eos();
        let n = x.len();
        let mass = self.rho * volume_per_particle;
        let h0 = hydro.hfact * volume_per_particle.powf(1.0 / V::DIM as f64);
        let kernel = hydro.kernel;
        let r_top_hat = 2.0 * hydro.hfact * dx;
        let weights: Vec<f64> = x
            .iter()
            .map(|p| match self.deposit {
                Deposit::Kernel => kernel.f(p.length() / h0),
                Deposit::TopHat => f64::from(u8::from(p.length() < r_top_hat)),
            })
            .collect();
        if weights.iter().all(|&w| w == 0.0) {
            return Err("sedov: no particle inside the blast region".into());
        }
        let wsum: f64 = weights.iter().map(|w| w * mass).sum();
        let u0 = eos.u_from_pressure(self.rho, self.p_background);
        let u: Vec<f64> = weights
            .iter()
            .map(|w| u0 + self.energy * w / wsum)
            .collect();
        let mut p = Particles::new(x, vec![mass; n], vec![h0; n]);
        p.u = Some(u);
        Simulation::new(p, domain, hydro, eos)
    }
}

/// The shock radius of a blast measured from its particles: the radius of the density peak,
/// from mass-weighted radial bins of width `bin` around `centre` (the origin), refined by a
/// parabola through the peak bin and its neighbours.
pub fn measured_shock_radius<V: Vector>(p: &Particles<V>, bin: f64, r_max: f64) -> f64 {
    let nbins = (r_max / bin).ceil() as usize;
    let mut sum = vec![0.0; nbins];
    let mut count = vec![0.0; nbins];
    for i in 0..p.len() {
        let r = p.x[i].length();
        let b = (r / bin) as usize;
        if b < nbins {
            sum[b] += p.rho[i];
            count[b] += 1.0;
        }
    }
    let mean: Vec<f64> = sum
        .iter()
        .zip(&count)
        .map(|(s, c)| if *c > 0.0 { s / c } else { 0.0 })
        .collect();
    let (k, _) = mean.iter().enumerate().fold(
        (0, f64::MIN),
        |acc, (k, &m)| if m > acc.1 { (k, m) } else { acc },
    );
    let centre = (k as f64 + 0.5) * bin;
    if k == 0 || k + 1 >= nbins {
        return centre;
    }
    let (a, b, c) = (mean[k - 1], mean[k], mean[k + 1]);
    let denom = a - 2.0 * b + c;
    if denom.abs() < f64::MIN_POSITIVE {
        return centre;
    }
    centre + 0.5 * bin * (a - c) / denom
}

impl crate::scenes::Scene for Sedov {
    fn name(&self) -> &'static str {
        "sedov"
    }
    fn size(&self) -> (f64, String) {
        // A close-packed lattice nx across the box (at most √2 more particles than cubic).
        (
            1.5 * (self.nx as f64).powi(self.dim as i32),
            format!("setup.nx = {} in {}D", self.nx, self.dim),
        )
    }
    fn dimension(&self) -> usize {
        self.dim
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count("dimension", &mut self.dim, 2, 3, "2 or 3");
        v.count(
            "nx",
            &mut self.nx,
            8,
            10_000,
            "particles along x across the unit box",
        );
        v.real(
            "energy",
            &mut self.energy,
            Range::POSITIVE,
            "blast energy E",
        );
        v.real("density", &mut self.rho, Range::POSITIVE, "ambient density");
        v.real(
            "p_background",
            &mut self.p_background,
            Range::POSITIVE,
            "ambient pressure (the similarity solution assumes 0: keep it small)",
        );
        v.choice(
            "lattice",
            &mut self.lattice,
            &[
                ("close-packed", SedovLattice::ClosePacked),
                ("cubic", SedovLattice::Cubic),
            ],
            "particle lattice (triangular/square in 2D)",
        );
        v.choice(
            "deposit",
            &mut self.deposit,
            &[("kernel", Deposit::Kernel), ("top-hat", Deposit::TopHat)],
            "how E is spread: kernel-weighted over one support, or uniform within 2 hfact Δx",
        );
    }
    crate::scenes::scene_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        let mut column = RenderSpec::column("column");
        column.log = true;
        let mut profile = RenderSpec::profile("density", Quantity::Density);
        profile.profile_axis = ProfileAxis::Radius;
        if self.dim == 3 {
            let slice = RenderSpec::slice("slice", Quantity::Density);
            vec![column, slice, profile]
        } else {
            vec![column, profile]
        }
    }

    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        let exact = self.exact();
        let f: ExactProfile = match quantity {
            Quantity::Density => std::sync::Arc::new(move |r, t| exact.profile(r, t).rho),
            Quantity::Speed => std::sync::Arc::new(move |r, t| exact.profile(r, t).v),
            Quantity::Pressure => std::sync::Arc::new(move |r, t| exact.profile(r, t).p),
            _ => return None,
        };
        Some(f)
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let exact = self.exact();
        crate::with_simulation!(sim, s => {
            let r_exact = exact.shock_radius(s.time);
            let h = s.particles.h.iter().sum::<f64>() / s.particles.len() as f64;
            let r = measured_shock_radius(&s.particles, 0.25 * h, 0.5);
            vec![
                ("shock_radius".into(), r),
                ("shock_radius_exact".into(), r_exact),
                ("shock_radius_relative_error".into(), r / r_exact - 1.0),
            ]
        })
    }
}
