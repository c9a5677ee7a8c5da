//! The Kelvin–Helmholtz instability in 2D with the smoothed initial conditions of Robertson et
//! al. (2010): a dense strip (ρ = 2) moving at −0.5 between layers of ρ = 1 moving at +0.5, with
//! exponentially smoothed interfaces of width Δ = 0.025 and a single-mode seed vy = 0.01 sin 4πx.
//! Because the initial state is smooth it converges with resolution, so the growth of the mode
//! can be compared between resolutions and with linear theory.
//!
//! Particles sit on a square lattice with masses m = ρ(y) dx², so the smoothing length is uniform.

use crate::boundary::Domain;
use crate::eos::Eos;
use crate::exact::kelvin_helmholtz as kh;
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::lattice;
use crate::options::Visitor;
use crate::output::render_spec::RenderSpec;
use crate::particles::Particles;
use crate::scenes::AnySimulation;
use glam::DVec2;
use phasma_render::Kernel;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct KelvinHelmholtz {
    /// Particles per side of the unit box.
    pub n: usize,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub t_end: f64,
    pub shock: ShockCapturing,
}

impl Default for KelvinHelmholtz {
    fn default() -> Self {
        KelvinHelmholtz {
            n: 128,
            kernel: Kernel::QuinticM6,
            hfact: None,
            gamma: 5.0 / 3.0,
            t_end: 2.0,
            shock: ShockCapturing::default(),
        }
    }
}

impl KelvinHelmholtz {
    pub fn eos(&self) -> Eos {
        Eos::Adiabatic { gamma: self.gamma }
    }

    /// The growth rate of the seeded mode (k = 4π) from compressible linear theory for this
    /// profile, in the periodic box with both interfaces.
    pub fn linear_growth_rate(&self) -> f64 {
        kh::KelvinHelmholtz {
            gamma: self.gamma,
            ..kh::KelvinHelmholtz::robertson()
        }
        .compressible_growth_rate(4.0 * PI)
        .map_or(f64::NAN, |m| m.growth_rate)
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_2d().map(AnySimulation::Two)
    }

    pub fn build_2d(&self) -> Result<Simulation<DVec2>, String> {
        if self.n < 16 {
            return Err(format!(
                "kelvin-helmholtz.n must be at least 16, got {}",
                self.n
            ));
        }
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let eos = self.eos();
        let dx = 1.0 / self.n as f64;
        let x = lattice::square(DVec2::ZERO, self.n, self.n, dx);
        let n = x.len();
        let ic = kh::KelvinHelmholtz::robertson();
        let m: Vec<f64> = x.iter().map(|p| ic.density(p.y) * dx * dx).collect();
        let h = vec![hydro.hfact * dx; n];
        let mut p = Particles::new(x, m, h);
        for i in 0..n {
            let (px, py) = (p.x[i].x, p.x[i].y);
            p.v[i] = DVec2::new(ic.velocity_x(py), ic.velocity_y(px, py));
        }
        p.u = Some(
            p.x.iter()
                .map(|q| eos.u_from_pressure(ic.density(q.y), ic.pressure(q.y)))
                .collect(),
        );
        Simulation::new(p, Domain::periodic(DVec2::ZERO, DVec2::ONE), hydro, eos)
    }
}

/// The amplitude of the seeded mode (McNally, Lyra & Passy 2012, eqs. 10–13): the sine and cosine
/// projections of vy onto sin/cos(4πx), weighted by exp(−4π |y − y_interface|) around the nearer
/// interface, with particle volumes m/ρ as quadrature weights.
pub fn mode_amplitude(p: &Particles<DVec2>) -> f64 {
    let k = 4.0 * PI;
    let (mut s, mut c, mut d) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        let (x, y) = (p.x[i].x, p.x[i].y);
        let vol = p.m[i] / p.rho[i];
        let dist = if y < 0.5 {
            (y - 0.25).abs()
        } else {
            (1.0 - y - 0.25).abs()
        };
        let w = (-k * dist).exp() * vol;
        s += p.v[i].y * (k * x).sin() * w;
        c += p.v[i].y * (k * x).cos() * w;
        d += w;
    }
    2.0 * ((s / d).powi(2) + (c / d).powi(2)).sqrt()
}

impl crate::scenes::Scene for KelvinHelmholtz {
    fn name(&self) -> &'static str {
        "kelvin-helmholtz"
    }
    fn dimension(&self) -> usize {
        2
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        let mut dim = 2;
        v.count("dimension", &mut dim, 2, 2, "2 only");
        v.count(
            "n",
            &mut self.n,
            16,
            20_000,
            "particles per side of the unit box",
        );
    }
    crate::scenes::scene_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        let mut density = RenderSpec::column("density");
        density.colour_map = "viridis".into();
        density.extent = Some([0.0, 1.0, 0.0, 1.0]);
        density.limits = Some([0.9, 2.1]);
        vec![density]
    }

    fn default_cadence(&self) -> (f64, f64) {
        (self.t_end / 4.0, self.t_end / 50.0)
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        match sim {
            AnySimulation::Two(s) => vec![
                ("mode_amplitude".into(), mode_amplitude(&s.particles)),
                ("linear_growth_rate".into(), self.linear_growth_rate()),
            ],
            _ => Vec::new(),
        }
    }
}
