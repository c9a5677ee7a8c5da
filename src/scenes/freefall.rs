//! Free fall of a cold uniform sphere of radius R and mass M under its own gravity.
//!
//! Without pressure every shell falls on the same curve: r = r₀ cos²β with
//! t = (2 t_ff/π)(β + sin β cos β), so the sphere stays uniform, of radius R cos²β and density
//! ρ₀/cos⁶β, and reaches the centre at the free-fall time t_ff = (π/2) √(R³/(2GM)). The gas is
//! isothermal with a sound speed far below the free-fall speed (its pressure is a part in 10⁶
//! of the gravity) and without artificial viscosity, which would resist the uniform
//! compression. The set-up is a close-packed lattice cut to the sphere; the radius the
//! solution is compared with is the lattice's, from ⟨r²⟩ = (3/5) R² of its particles.

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::gravity::{GravityOptions, GravityRun};
use crate::hydro::{HydroOptions, ShockCapturing};
use crate::integrate::Simulation;
use crate::lattice;
use crate::options::{Range, Section, Visitor};
use crate::output::render_spec::{Quantity, RenderSpec};
use crate::particles::Particles;
use crate::scenes::{AnySimulation, ExactProfile};
use glam::DVec3;
use phasma_render::Kernel;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct Freefall {
    /// Lattice spacings across the sphere's diameter.
    pub n: usize,
    pub radius: f64,
    pub mass: f64,
    /// c_s in units of the escape-speed scale √(GM/R).
    pub sound_speed: f64,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub shock: ShockCapturing,
    /// The end time (by default 0.9 t_ff, for the default R, M and G).
    pub t_end: f64,
    pub gravity: GravityOptions,
}

impl Default for Freefall {
    fn default() -> Self {
        let gravity = GravityOptions::default();
        Freefall {
            n: 30,
            radius: 1.0,
            mass: 1.0,
            sound_speed: 1e-3,
            kernel: Kernel::CubicM4,
            hfact: None,
            gamma: 5.0 / 3.0,
            shock: ShockCapturing {
                switch: false,
                alpha_max: 0.0,
                beta: 0.0,
                alpha_u: 0.0,
                ..ShockCapturing::default()
            },
            t_end: 0.9 * free_fall_time(1.0, 1.0, gravity.g),
            gravity,
        }
    }
}

/// t_ff = (π/2) √(R³/(2GM)).
pub fn free_fall_time(radius: f64, mass: f64, g: f64) -> f64 {
    0.5 * PI * (radius.powi(3) / (2.0 * g * mass)).sqrt()
}

/// r/r₀ = cos²β of every shell at time t (0 from t_ff on).
pub fn shell_factor(t: f64, t_ff: f64) -> f64 {
    let target = 0.5 * PI * t / t_ff;
    if target >= 0.5 * PI {
        return 0.0;
    }
    // β + sin β cos β rises from 0 to π/2 on [0, π/2]: bisection.
    let (mut lo, mut hi) = (0.0, 0.5 * PI);
    for _ in 0..100 {
        let b = 0.5 * (lo + hi);
        if b + b.sin() * b.cos() < target {
            lo = b;
        } else {
            hi = b;
        }
    }
    let b = 0.5 * (lo + hi);
    b.cos() * b.cos()
}

/// Mass fractions whose shell radii the summary compares with the solution.
const SHELLS: [f64; 3] = [0.1, 0.5, 0.9];

impl Freefall {
    fn positions(&self) -> Vec<DVec3> {
        lattice::sphere(self.n, self.radius)
    }

    /// The sphere's radius as its particles have it: √(5⟨r²⟩/3).
    fn lattice_radius(x: &[DVec3]) -> f64 {
        let r2 = x.iter().map(|x| x.length_squared()).sum::<f64>() / x.len() as f64;
        (5.0 / 3.0 * r2).sqrt()
    }

    pub fn t_ff(&self) -> f64 {
        free_fall_time(self.radius, self.mass, self.gravity.g)
    }

    fn validate(&self) -> Result<(), String> {
        self.gravity.validate()?;
        if self.n < 6 {
            return Err(format!("setup.n must be at least 6, got {}", self.n));
        }
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_3d().map(AnySimulation::Three)
    }

    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        self.validate()?;
        let x = self.positions();
        let n = x.len();
        let hydro: HydroOptions = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let volume = 4.0 / 3.0 * PI * self.radius.powi(3);
        let h0 = hydro.hfact * (volume / n as f64).cbrt();
        let cs = self.sound_speed * (self.gravity.g * self.mass / self.radius).sqrt();
        let p = Particles::new(x, vec![self.mass / n as f64; n], vec![h0; n]);
        let mut sim = Simulation::new(p, Domain::open(), hydro, Eos::Isothermal { cs })?;
        sim.add_physics(Box::new(GravityRun::new(self.gravity)))?;
        Ok(sim)
    }

    /// Radii holding the fractions `SHELLS` of the mass (equal masses: by rank).
    fn shell_radii(x: impl Iterator<Item = DVec3>) -> [f64; 3] {
        let mut r: Vec<f64> = x.map(|x| x.length()).collect();
        r.sort_by(f64::total_cmp);
        SHELLS.map(|f| r[((f * r.len() as f64) as usize).min(r.len() - 1)])
    }
}

impl crate::scenes::Scene for Freefall {
    fn name(&self) -> &'static str {
        "freefall"
    }
    fn size(&self) -> (f64, String) {
        // A close-packed sphere n spacings across: under n³.
        ((self.n as f64).powi(3), format!("setup.n = {}", self.n))
    }
    fn dimension(&self) -> usize {
        3
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count(
            "n",
            &mut self.n,
            6,
            400,
            "lattice spacings across the diameter",
        );
        v.real("radius", &mut self.radius, Range::POSITIVE, "radius R");
        v.real("mass", &mut self.mass, Range::POSITIVE, "mass M");
        v.real(
            "sound_speed",
            &mut self.sound_speed,
            Range::POSITIVE,
            "isothermal c_s over √(GM/R) (the solution has none: keep it small)",
        );
    }
    fn sections(&mut self) -> Vec<&mut dyn Section> {
        vec![&mut self.gravity]
    }
    crate::scenes::scene_physics!();

    fn energy_plot(&self) -> bool {
        true
    }

    fn default_renders(&self) -> Vec<RenderSpec> {
        crate::scenes::sphere_renders(true)
    }

    /// Uniform density ρ₀/cos⁶β inside R cos²β (with the lattice's R).
    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        if quantity != Quantity::Density {
            return None;
        }
        let radius = Self::lattice_radius(&self.positions());
        let rho0 = self.mass / (4.0 / 3.0 * PI * radius.powi(3));
        let t_ff = self.t_ff();
        Some(std::sync::Arc::new(move |r, t| {
            let c = shell_factor(t, t_ff);
            if r < radius * c {
                rho0 / (c * c * c)
            } else {
                0.0
            }
        }))
    }

    /// The radii holding 10%, 50% and 90% of the mass against r₀ cos²β.
    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let AnySimulation::Three(s) = sim else {
            return Vec::new();
        };
        let start = Self::shell_radii(self.positions().into_iter());
        let now = Self::shell_radii(s.particles.x.iter().copied());
        let c = shell_factor(s.time, self.t_ff());
        let mut out = vec![("t_over_t_ff".to_string(), s.time / self.t_ff())];
        for ((f, r0), r) in SHELLS.iter().zip(start).zip(now) {
            let pct = (100.0 * f).round();
            out.push((format!("shell_radius_{pct}pct"), r));
            out.push((format!("shell_radius_{pct}pct_exact"), r0 * c));
            out.push((
                format!("shell_radius_{pct}pct_relative_error"),
                r / (r0 * c) - 1.0,
            ));
        }
        out
    }
}
