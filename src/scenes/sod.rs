//! The Sod shock tube (Sod 1978) in 1D or 3D, set up as PHANTOM's shock-tube setup does it.
//!
//! Equal-mass particles: the lattice spacing jumps by (ρ_L/ρ_R)^(1/d) across x = 0. In 3D the
//! lattice is close-packed, the tube periodic in y and z and a fixed number of left-hand spacings
//! wide (24 × 24 rows and layers, as PHANTOM's), with fixed boundary particles filling the last
//! `boundary_layers` spacings at each end. In 1D the ends are the same fixed walls.

use crate::boundary::Domain;
use crate::dim::V1;
use crate::eos::Eos;
use crate::exact::riemann::{PrimitiveState, RiemannProblem, RiemannSolution, Wave};
use crate::hydro::{HydroOptions, ShockCapturing};
use crate::integrate::Simulation;
use crate::lattice::{self, CLOSE_PACKED_DY, CLOSE_PACKED_DZ};
use crate::options::{Range, Visitor};
use crate::output::render_spec::{Quantity, RenderSpec};
use crate::particles::{ParticleKind, Particles};
use crate::scenes::{AnySimulation, ExactProfile};
use glam::DVec3;
use phasma_render::Kernel;

#[derive(Clone, Debug, PartialEq)]
pub struct Sod {
    /// 1 or 3.
    pub dim: usize,
    /// Particles across the left half (x < 0) along x.
    pub nx_left: usize,
    pub kernel: Kernel,
    /// h/(m/ρ)^(1/d); the kernel's default when `None`.
    pub hfact: Option<f64>,
    pub gamma: f64,
    /// (ρ, P) on the left and right.
    pub left: (f64, f64),
    pub right: (f64, f64),
    pub t_end: f64,
    pub shock: ShockCapturing,
    /// Fixed boundary particles at each end, in lattice spacings of that side.
    pub boundary_layers: usize,
    /// Rows (y) and layers (z) of the left-hand lattice across the 3D tube; must be even.
    pub cross_section: [usize; 2],
}

impl Default for Sod {
    fn default() -> Self {
        Sod {
            dim: 1,
            nx_left: 256,
            kernel: Kernel::QuinticM6,
            hfact: None,
            gamma: 5.0 / 3.0,
            left: (1.0, 1.0),
            right: (0.125, 0.1),
            t_end: 0.2,
            shock: ShockCapturing::default(),
            boundary_layers: 6,
            cross_section: [24, 24],
        }
    }
}

impl Sod {
    /// PHANTOM's 3D tube at `nx_left` particles across the left half.
    pub fn phantom_3d(nx_left: usize) -> Self {
        Sod {
            dim: 3,
            nx_left,
            ..Sod::default()
        }
    }

    pub fn eos(&self) -> Eos {
        Eos::Adiabatic { gamma: self.gamma }
    }

    fn hydro(&self) -> HydroOptions {
        crate::scenes::hydro_options(self.kernel, self.hfact, self.shock)
    }

    /// The exact solution (interface at x = 0).
    pub fn exact(&self) -> RiemannSolution {
        RiemannProblem {
            left: PrimitiveState {
                rho: self.left.0,
                v: 0.0,
                p: self.left.1,
            },
            right: PrimitiveState {
                rho: self.right.0,
                v: 0.0,
                p: self.right.1,
            },
            gamma: self.gamma,
            x0: 0.0,
        }
        .solve()
        .expect("the Sod problem has no vacuum")
    }

    fn validate(&self) -> Result<(), String> {
        if self.dim != 1 && self.dim != 3 {
            return Err(format!("setup.dimension must be 1 or 3, got {}", self.dim));
        }
        if self.nx_left < 8 {
            return Err(format!(
                "setup.nx_left must be at least 8, got {}",
                self.nx_left
            ));
        }
        for (name, (rho, p)) in [("left", self.left), ("right", self.right)] {
            if !(rho > 0.0 && p > 0.0) {
                return Err(format!(
                    "setup.{name}_density and setup.{name}_pressure need ρ > 0 and P > 0, got ({rho}, {p})"
                ));
            }
        }
        crate::scenes::check_t_end(self.t_end)?;
        Ok(())
    }

    /// The lattice spacings of the left and right states along the tube.
    fn spacings(&self) -> (f64, f64) {
        let dx_l = 0.5 / self.nx_left as f64;
        let ratio = self.left.0 / self.right.0;
        let dx_r = match self.dim {
            1 => dx_l * ratio,
            _ => dx_l * ratio.cbrt().round().max(1.0),
        };
        (dx_l, dx_r)
    }

    /// Where the gas ends at each side: the fixed walls' inner faces (the tube's free ends
    /// without walls).
    pub fn gas_ends(&self) -> (f64, f64) {
        let (dx_l, dx_r) = self.spacings();
        let layers = self.boundary_layers as f64;
        (-0.5 + layers * dx_l, 0.5 - layers * dx_r)
    }

    /// The tube's cross-section (1 in 1D; the periodic y–z extent in 3D).
    pub fn cross_section_area(&self) -> f64 {
        match self.dim {
            1 => 1.0,
            _ => {
                let dx_l = 0.5 / self.nx_left as f64;
                let [ny, nz] = self.cross_section;
                (ny as f64 * dx_l * CLOSE_PACKED_DY) * (nz as f64 * dx_l * CLOSE_PACKED_DZ)
            }
        }
    }

    /// When the exact solution's outermost waves reach the ends of the gas: (left, right), from
    /// the rarefaction heads' and shocks' speeds (infinite for a wave that moves away).
    pub fn wave_arrivals(&self) -> (f64, f64) {
        let exact = self.exact();
        let front = |w: Wave| match w {
            Wave::Shock { speed } => speed,
            Wave::Rarefaction { head, .. } => head,
        };
        let (left_speed, right_speed) = (front(exact.left_wave()), front(exact.right_wave()));
        let (xl, xr) = self.gas_ends();
        (
            crate::scenes::arrival(xl, left_speed),
            crate::scenes::arrival(xr, right_speed),
        )
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.validate()?;
        match self.dim {
            1 => self.build_1d().map(AnySimulation::One),
            _ => self.build_3d().map(AnySimulation::Three),
        }
    }

    /// The 1D tube on x ∈ [−0.5, 0.5].
    pub fn build_1d(&self) -> Result<Simulation<V1>, String> {
        let hydro = self.hydro();
        let eos = self.eos();
        let dx_l = 0.5 / self.nx_left as f64;
        let mass = self.left.0 * dx_l;
        let dx_r = mass / self.right.0;
        let nx_right = (0.5 / dx_r).round() as usize;
        let mut x = lattice::line(-0.5, self.nx_left, dx_l);
        x.extend(lattice::line(0.0, nx_right, dx_r));
        let nb = self.boundary_layers;
        let n = x.len();
        let left_count = self.nx_left;
        let side = |i: usize| {
            if i < left_count {
                self.left
            } else {
                self.right
            }
        };
        let h: Vec<f64> = (0..n).map(|i| hydro.hfact * mass / side(i).0).collect();
        let mut p = Particles::new(x, vec![mass; n], h);
        p.u = Some(
            (0..n)
                .map(|i| eos.u_from_pressure(side(i).0, side(i).1))
                .collect(),
        );
        p.kind = crate::particles::tube_walls(n, nb);
        Simulation::new(p, Domain::open(), hydro, eos)
    }

    /// The 3D tube: x ∈ [−0.5, 0.5], periodic in y and z.
    pub fn build_3d(&self) -> Result<Simulation<DVec3>, String> {
        let hydro = self.hydro();
        let eos = self.eos();
        let ratio = (self.left.0 / self.right.0).cbrt();
        let ratio_int = ratio.round() as usize;
        let [ny, nz] = self.cross_section;
        if (ratio - ratio_int as f64).abs() > 1e-9
            || ratio_int == 0
            || ny % (2 * ratio_int) != 0
            || nz % (2 * ratio_int) != 0
            || !self.nx_left.is_multiple_of(ratio_int)
        {
            return Err(format!(
                "sod: in 3D the density ratio must be a cube of an integer k that divides the cross \
                 section into even rows (ρ_L/ρ_R = {}, cross_section = {:?})",
                self.left.0 / self.right.0,
                self.cross_section
            ));
        }
        let dx_l = 0.5 / self.nx_left as f64;
        let dx_r = dx_l * ratio_int as f64;
        let (width_y, width_z) = (
            ny as f64 * dx_l * CLOSE_PACKED_DY,
            nz as f64 * dx_l * CLOSE_PACKED_DZ,
        );
        let min = DVec3::new(-0.5, -0.5 * width_y, -0.5 * width_z);
        let max = DVec3::new(0.5, 0.5 * width_y, 0.5 * width_z);
        let mut x = lattice::close_packed(min, [self.nx_left, ny, nz], dx_l);
        let n_left = x.len();
        x.extend(lattice::close_packed(
            DVec3::new(0.0, min.y, min.z),
            [self.nx_left / ratio_int, ny / ratio_int, nz / ratio_int],
            dx_r,
        ));
        let n = x.len();
        let mass = self.left.0 / lattice::close_packed_number_density(dx_l);
        let side = |i: usize| if i < n_left { self.left } else { self.right };
        let h: Vec<f64> = (0..n)
            .map(|i| hydro.hfact * (mass / side(i).0).cbrt())
            .collect();
        let x_wall_left = -0.5 + self.boundary_layers as f64 * dx_l;
        let x_wall_right = 0.5 - self.boundary_layers as f64 * dx_r;
        let kinds: Vec<ParticleKind> = x
            .iter()
            .map(|p| {
                if p.x < x_wall_left || p.x > x_wall_right {
                    ParticleKind::Boundary
                } else {
                    ParticleKind::Gas
                }
            })
            .collect();
        let mut p = Particles::new(x, vec![mass; n], h);
        p.u = Some(
            (0..n)
                .map(|i| eos.u_from_pressure(side(i).0, side(i).1))
                .collect(),
        );
        if self.boundary_layers > 0 {
            p.kind = Some(kinds);
        }
        let domain = Domain::mixed(min, max, [false, true, true]);
        Simulation::new(p, domain, hydro, eos)
    }
}

/// L1 errors of density, velocity and thermal energy against the exact solution, over the gas
/// particles: L1(q) = Σ |q_i − q_exact(x_i)| / (N max |q_exact|), the maximum over the particles
/// (for v, at least the star region's |v*|, which the particles may not sample early on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SodErrors {
    pub rho: f64,
    pub v: f64,
    pub u: f64,
    pub gas_particles: usize,
}

/// L1 errors of a tube at time `t`, from any dimension's particles (x along the tube).
pub fn l1_errors<V: crate::dim::Vector>(sim: &Simulation<V>, exact: &RiemannSolution) -> SodErrors {
    let p = &sim.particles;
    let gamma = sim.eos.gamma();
    let t = sim.time;
    let u = p.u.as_ref().expect("Sod is adiabatic");
    let (mut er, mut ev, mut eu) = (0.0, 0.0, 0.0);
    let (mut mr, mut mv, mut mu) = (0.0f64, 0.0f64, 0.0f64);
    let mut n = 0usize;
    for (i, &ui) in u.iter().enumerate() {
        if p.is_fixed(i) {
            continue;
        }
        let s = exact.sample(p.x[i][0], t);
        let ue = s.u(gamma);
        er += (p.rho[i] - s.rho).abs();
        ev += (p.v[i][0] - s.v).abs();
        eu += (ui - ue).abs();
        mr = mr.max(s.rho.abs());
        mv = mv.max(s.v.abs());
        mu = mu.max(ue.abs());
        n += 1;
    }
    let nf = n.max(1) as f64;
    SodErrors {
        rho: er / (nf * mr),
        // The largest |v| of the solution is the star region's (the particles may not sample
        // it yet, early on).
        v: ev / (nf * mv.max(exact.v_star().abs()).max(f64::MIN_POSITIVE)),
        u: eu / (nf * mu),
        gas_particles: n,
    }
}

impl crate::scenes::Scene for Sod {
    fn name(&self) -> &'static str {
        "sod"
    }
    fn size(&self) -> (f64, String) {
        // The right half holds ρ_R/ρ_L as many particles as the left (equal masses).
        let per_half = match self.dim {
            1 => self.nx_left as f64,
            _ => {
                let [ny, nz] = self.cross_section;
                self.nx_left as f64 * ny as f64 * nz as f64
            }
        };
        (
            per_half * (1.0 + self.right.0 / self.left.0),
            format!(
                "setup.nx_left = {}{}, setup.left_density = {:e} and setup.right_density = {:e}",
                self.nx_left,
                if self.dim == 3 {
                    format!(", setup.cross_section = {:?}", self.cross_section)
                } else {
                    String::new()
                },
                self.left.0,
                self.right.0
            ),
        )
    }
    fn dimension(&self) -> usize {
        self.dim
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        v.count("dimension", &mut self.dim, 1, 3, "1 or 3");
        crate::scenes::check_dimension(v, "sod", self.dim, &[1, 3]);
        v.count(
            "nx_left",
            &mut self.nx_left,
            8,
            100_000,
            "particles across the left half (x < 0) along the tube",
        );
        v.real(
            "left_density",
            &mut self.left.0,
            Range::POSITIVE,
            "ρ for x < 0",
        );
        v.real(
            "left_pressure",
            &mut self.left.1,
            Range::POSITIVE,
            "P for x < 0",
        );
        v.real(
            "right_density",
            &mut self.right.0,
            Range::POSITIVE,
            "ρ for x > 0",
        );
        v.real(
            "right_pressure",
            &mut self.right.1,
            Range::POSITIVE,
            "P for x > 0",
        );
        v.count(
            "boundary_layers",
            &mut self.boundary_layers,
            0,
            20,
            "fixed boundary particles at each end, in lattice spacings",
        );
        v.counts(
            "cross_section",
            &mut self.cross_section,
            2,
            4096,
            "3D: rows (y) and layers (z) of the left lattice across the periodic tube (even)",
        );
    }
    crate::scenes::scene_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        let mut renders = vec![
            RenderSpec::profile("density", Quantity::Density),
            RenderSpec::profile("velocity", Quantity::Vx),
            RenderSpec::profile("pressure", Quantity::Pressure),
        ];
        if self.dim == 3 {
            let mut column = RenderSpec::column("column");
            column.plane = crate::output::render_spec::Plane::Xy;
            column.pixels = [800, 100];
            renders.push(column);
        }
        renders
    }

    fn exact_profile(&self, quantity: Quantity) -> Option<ExactProfile> {
        let exact = self.exact();
        let gamma = self.gamma;
        let f: ExactProfile = match quantity {
            Quantity::Density => std::sync::Arc::new(move |x, t| exact.sample(x, t).rho),
            Quantity::Vx => std::sync::Arc::new(move |x, t| exact.sample(x, t).v),
            Quantity::Pressure => std::sync::Arc::new(move |x, t| exact.sample(x, t).p),
            Quantity::ThermalEnergy => std::sync::Arc::new(move |x, t| {
                let s = exact.sample(x, t);
                s.p / ((gamma - 1.0) * s.rho)
            }),
            _ => return None,
        };
        Some(f)
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        let exact = self.exact();
        let e = crate::with_simulation!(sim, s => l1_errors(s, &exact));
        // The walls' push: the gas's momentum along the tube, against (P_L − P_R) A t, which
        // holds while no wave has reached a wall (the pressure at each wall is still the
        // initial one).
        let impulse = crate::with_simulation!(sim, s => {
            let p = &s.particles;
            (0..p.len())
                .filter(|&i| !p.is_fixed(i))
                .map(|i| p.m[i] * p.v[i][0])
                .sum::<f64>()
        });
        let t = crate::with_simulation!(sim, s => s.time);
        vec![
            ("L1_density".into(), e.rho),
            ("L1_velocity".into(), e.v),
            ("L1_thermal_energy".into(), e.u),
            ("wall_impulse".into(), impulse),
            (
                "wall_impulse_exact".into(),
                (self.left.1 - self.right.1) * self.cross_section_area() * t,
            ),
        ]
    }

    fn warnings(&self) -> Vec<String> {
        crate::scenes::tube_warnings(
            "sod",
            self.gas_ends(),
            self.wave_arrivals(),
            self.t_end,
            self.boundary_layers > 0,
        )
    }
}
