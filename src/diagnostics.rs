//! Global diagnostics of a state: mass, energies, momenta, the timestep and the largest α.
//!
//! Sums run sequentially in particle order so that they are identical for any thread count.

use crate::dim::Vector;
use crate::dust::one_fluid;
use crate::hydro::switch;
use crate::integrate::Simulation;
use glam::DVec3;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Diagnostics {
    pub time: f64,
    pub step: u64,
    pub mass: f64,
    /// Dust mass Σ m ε (one-fluid dust; 0 without dust).
    pub dust_mass: f64,
    pub kinetic: f64,
    pub thermal: f64,
    /// Potential energy in the external point mass's field and the sinks' (0 without them).
    pub potential: f64,
    pub total_energy: f64,
    /// Linear momentum Σ m v (embedded in 3D).
    pub momentum: DVec3,
    /// Σ m |v|: the scale against which momentum conservation is judged.
    pub momentum_scale: f64,
    /// Angular momentum Σ m x × v about the origin.
    pub angular_momentum: DVec3,
    /// The timestep the next step will take.
    pub dt: f64,
    pub max_alpha: f64,
    /// Mean h iterations per particle in the last density pass.
    pub mean_h_iterations: f64,
    /// Mean neighbours inside R·h in the last density pass.
    pub mean_neighbours: f64,
}

impl Diagnostics {
    pub fn measure<V: Vector>(sim: &Simulation<V>) -> Diagnostics {
        let p = &sim.particles;
        let mut d = Diagnostics {
            time: sim.time,
            step: sim.steps,
            dt: sim.dt_next,
            max_alpha: switch::max_alpha(&sim.hydro.shock, p.alpha.as_deref()),
            mean_h_iterations: sim.last.density.mean_iterations(),
            mean_neighbours: sim.last.density.mean_neighbours(),
            ..Default::default()
        };
        let external = sim.external();
        let sinks = sim.sinks();
        for i in 0..p.len() {
            let m = p.m[i];
            let v = p.v[i];
            if !p.is_fixed(i) {
                let x = p.x[i].to_dvec3();
                if let Some(ext) = external {
                    d.potential += m * ext.gravity(x).1;
                }
                if let Some(s) = sinks {
                    d.potential += m * s.potential_at(x);
                }
            }
            d.mass += m;
            d.kinetic += 0.5 * m * v.length_squared();
            // Only the gas holds thermal energy: a fraction 1 − ε of a one-fluid particle.
            let eps = one_fluid::total_fraction(p, i);
            // One-fluid: the particle's dust share; two-fluid: a dust particle is all dust.
            d.dust_mass += if p.is_dust(i) { m } else { m * eps };
            if let Some(u) = &p.u {
                d.thermal += m * (1.0 - eps) * u[i];
            }
            d.momentum += v.to_dvec3() * m;
            d.momentum_scale += m * v.length();
            d.angular_momentum += p.x[i].cross3(v) * m;
        }
        // What the central mass accreted still counts.
        let acc = sim.accreted;
        d.mass += acc.mass;
        d.dust_mass += acc.dust_mass;
        d.momentum += acc.momentum;
        d.angular_momentum += acc.angular_momentum;
        // The sinks are part of the system: their mass, momenta (spin included) and energies, and
        // the energy their mergers dissipated.
        let mut dissipated = 0.0;
        if let Some(s) = sinks {
            for k in &s.list {
                d.mass += k.m;
                d.kinetic += 0.5 * k.m * k.v.length_squared();
                d.momentum += k.v * k.m;
                d.momentum_scale += k.m * k.v.length();
                d.angular_momentum += k.x.cross(k.v) * k.m + k.spin;
                d.dust_mass += k.accreted_dust_mass;
            }
            d.potential += s.own_potential(external);
            dissipated = s.dissipated;
        }
        d.total_energy = d.kinetic + d.thermal + d.potential + acc.energy + dissipated;
        d
    }

    /// Column names for [`Diagnostics::row`].
    pub const HEADER: &'static str = "time step dt mass ekin etherm etot px py pz lx ly lz alpha_max h_iter neighbours dust_mass epot";

    /// One whitespace-separated row of the time series.
    pub fn row(&self) -> String {
        format!(
            "{:.10e} {} {:.6e} {:.12e} {:.12e} {:.12e} {:.12e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {:.6e} {:.4} {:.3} {:.2} {:.12e} {:.12e}",
            self.time,
            self.step,
            self.dt,
            self.mass,
            self.kinetic,
            self.thermal,
            self.total_energy,
            self.momentum.x,
            self.momentum.y,
            self.momentum.z,
            self.angular_momentum.x,
            self.angular_momentum.y,
            self.angular_momentum.z,
            self.max_alpha,
            self.mean_h_iterations,
            self.mean_neighbours,
            self.dust_mass,
            self.potential
        )
    }
}
