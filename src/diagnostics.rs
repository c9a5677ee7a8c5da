//! Global diagnostics of a state: mass, energies, momenta, the timestep and the largest α.
//!
//! Sums run sequentially in particle order so that they are identical for any thread count. The
//! simulation fills the header fields, adds the particles here, then what each physics module
//! holds beyond them (`Simulation::diagnostics`).

use crate::dim::Vector;
use crate::particles::Particles;
use glam::DVec3;

#[derive(Clone, Debug, Default, PartialEq)]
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
    /// Σ m |x × v| (and the sinks' spins): the scale against which angular momentum
    /// conservation is judged.
    pub angular_momentum_scale: f64,
    /// The timestep the next step will take.
    pub dt: f64,
    pub max_alpha: f64,
    /// Mean h iterations per particle in the last density pass.
    pub mean_h_iterations: f64,
    /// Mean neighbours inside R·h in the last density pass.
    pub mean_neighbours: f64,
    /// The physics modules' own columns, after the fixed ones (each module pushes its own in
    /// its `diagnostics` hook, the same names at every step).
    pub columns: Vec<Column>,
}

/// One column a physics module adds to the time series.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    pub name: &'static str,
    pub value: f64,
}

impl Diagnostics {
    /// The names of [`Diagnostics::conserved`]'s values, in order (stored with them).
    pub const CONSERVED: &'static str = "time step mass dust_mass kinetic thermal potential \
         total_energy px py pz momentum_scale Lx Ly Lz angular_momentum_scale";

    /// The sums conservation is judged by, with the time and step: what a snapshot keeps of its
    /// run's start, so that a restarted run still measures its conservation from t = 0.
    pub fn conserved(&self) -> [f64; 16] {
        let (p, l) = (self.momentum, self.angular_momentum);
        [
            self.time,
            self.step as f64,
            self.mass,
            self.dust_mass,
            self.kinetic,
            self.thermal,
            self.potential,
            self.total_energy,
            p.x,
            p.y,
            p.z,
            self.momentum_scale,
            l.x,
            l.y,
            l.z,
            self.angular_momentum_scale,
        ]
    }

    /// The diagnostics [`Diagnostics::conserved`] gave (the rest zero).
    pub fn from_conserved(v: &[f64; 16]) -> Diagnostics {
        Diagnostics {
            time: v[0],
            step: v[1] as u64,
            mass: v[2],
            dust_mass: v[3],
            kinetic: v[4],
            thermal: v[5],
            potential: v[6],
            total_energy: v[7],
            momentum: DVec3::new(v[8], v[9], v[10]),
            momentum_scale: v[11],
            angular_momentum: DVec3::new(v[12], v[13], v[14]),
            angular_momentum_scale: v[15],
            ..Diagnostics::default()
        }
    }

    /// Adds the particles' mass, energies and momenta. `potential(x, k)` is the potential per
    /// unit mass at `x` of the k-th field of point masses (None past the last): each is summed
    /// on its own, in order.
    pub fn add_particles<V: Vector>(
        &mut self,
        p: &Particles<V>,
        potential: impl Fn(DVec3, usize) -> Option<f64>,
    ) {
        let d = self;
        for i in 0..p.len() {
            let m = p.m[i];
            let v = p.v[i];
            if !p.is_fixed(i) {
                let x = p.x[i].to_dvec3();
                let mut k = 0;
                while let Some(phi) = potential(x, k) {
                    d.potential += m * phi;
                    k += 1;
                }
            }
            d.mass += m;
            d.kinetic += 0.5 * m * v.length_squared();
            // Only the gas holds thermal energy: a fraction 1 − ε of a one-fluid particle.
            let eps = p.dust_fraction(i);
            // One-fluid: the particle's dust share; two-fluid: a dust particle is all dust.
            d.dust_mass += if p.is_dust(i) { m } else { m * eps };
            if let Some(u) = &p.u {
                d.thermal += m * (1.0 - eps) * u[i];
            }
            d.momentum += v.to_dvec3() * m;
            d.momentum_scale += m * v.length();
            let l = p.x[i].cross3(v) * m;
            d.angular_momentum += l;
            d.angular_momentum_scale += l.length();
        }
    }

    /// Names of the fixed columns of [`Diagnostics::row`].
    pub const HEADER: &'static str = "time step dt mass ekin etherm etot px py pz lx ly lz alpha_max h_iter neighbours dust_mass epot";

    /// Names of every column of [`Diagnostics::row`]: the fixed ones, then the modules'.
    pub fn header(&self) -> String {
        let mut h = Self::HEADER.to_string();
        for c in &self.columns {
            h.push(' ');
            h.push_str(c.name);
        }
        h
    }

    /// One whitespace-separated row of the time series.
    pub fn row(&self) -> String {
        let mut row = self.fixed_row();
        for c in &self.columns {
            row.push_str(&format!(" {:.12e}", c.value));
        }
        row
    }

    fn fixed_row(&self) -> String {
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

/// A conservation law whose error a run's summary can report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    Mass,
    Energy,
    Momentum,
    AngularMomentum,
}

impl Law {
    pub const ALL: [Law; 4] = [Law::Mass, Law::Energy, Law::Momentum, Law::AngularMomentum];

    /// The name in summary.json.
    pub fn name(self) -> &'static str {
        match self {
            Law::Mass => "mass",
            Law::Energy => "energy",
            Law::Momentum => "momentum",
            Law::AngularMomentum => "angular_momentum",
        }
    }
}

/// Which conservation laws a run's equations keep: every law holds unless something in the run
/// breaks it, and each broken one carries the reason (the equation of state, the boundaries, a
/// module's fixed external field), so that a change the physics makes is never reported as a
/// conservation error.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Laws {
    broken: Vec<(Law, String)>,
}

impl Laws {
    /// Records that `law` does not hold, and why (the first reason given is kept).
    pub fn breaks(&mut self, law: Law, why: impl Into<String>) {
        if self.why_not(law).is_none() {
            self.broken.push((law, why.into()));
        }
    }

    /// Why `law` does not hold in this run; `None` when the equations keep it.
    pub fn why_not(&self, law: Law) -> Option<&str> {
        self.broken
            .iter()
            .find(|(l, _)| *l == law)
            .map(|(_, why)| why.as_str())
    }
}
