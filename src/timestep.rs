//! Timestep criteria: Courant, dt_C = C_cour h / v_sig, and force, dt_f = C_force sqrt(h / |a|).

use crate::dim::Vector;
use crate::particles::Particles;
use rayon::prelude::*;

/// One step for all particles, or each on its own power-of-two bin.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Timestepping {
    /// Every particle on the smallest stable step (the reference).
    #[default]
    Global,
    /// Each particle on the largest power-of-two fraction of the block that its criteria allow
    /// (see [`crate::integrate::individual`]).
    Individual,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimestepOptions {
    pub timestepping: Timestepping,
    /// With individual timesteps: no particle's step may exceed twice a neighbour's, and a
    /// particle whose neighbour's step drops is woken to the shorter step at once (Saitoh &
    /// Makino 2009). Off only to show what it prevents.
    pub limiter: bool,
    /// Courant number C_cour.
    pub courant: f64,
    /// Force-criterion factor C_force.
    pub force: f64,
    /// Upper bound on the step.
    pub dt_max: f64,
    /// Largest change of velocity from the predicted one (max |Δv| over the rms velocity, as in
    /// PHANTOM) accepted without evaluating the forces again. Off (infinite) by default: for
    /// hydrodynamics the only velocity-dependent force is the viscosity, and iterating it changed
    /// neither the shock-tube errors nor the blast's energy error (it flips the sign of the O(dt²)
    /// error rather than shrinking it) while costing up to 6 force evaluations a step in a blast.
    /// Velocity-dependent physics (drag, Lense–Thirring) should set it, e.g. to 1e-2.
    pub velocity_tolerance: f64,
    /// Force evaluations per step at most.
    pub max_velocity_iterations: u32,
}

impl Default for TimestepOptions {
    fn default() -> Self {
        TimestepOptions {
            timestepping: Timestepping::Global,
            limiter: true,
            courant: 0.3,
            force: 0.25,
            dt_max: f64::INFINITY,
            velocity_tolerance: f64::INFINITY,
            max_velocity_iterations: 10,
        }
    }
}

impl TimestepOptions {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.courant > 0.0 && self.courant <= 1.0) {
            return Err(format!(
                "timestep.courant must be in (0, 1], got {}",
                self.courant
            ));
        }
        if !(self.force > 0.0 && self.force <= 1.0) {
            return Err(format!(
                "timestep.force must be in (0, 1], got {}",
                self.force
            ));
        }
        if self.dt_max.is_nan() || self.dt_max <= 0.0 {
            return Err(format!("timestep.dt_max must be > 0, got {}", self.dt_max));
        }
        Ok(())
    }
}

/// The stable timestep of one particle.
#[inline]
pub fn particle_dt<V: Vector>(h: f64, vsig: f64, a: V, opts: &TimestepOptions) -> f64 {
    let dt_c = if vsig > 0.0 {
        opts.courant * h / vsig
    } else {
        f64::INFINITY
    };
    let a2 = a.length_squared();
    let dt_f = if a2 > 0.0 {
        opts.force * (h / a2.sqrt()).sqrt()
    } else {
        f64::INFINITY
    };
    dt_c.min(dt_f)
}

/// The global timestep: the minimum over the free particles.
pub fn global_dt<V: Vector>(p: &Particles<V>, opts: &TimestepOptions) -> f64 {
    let dt = (0..p.len())
        .into_par_iter()
        .filter(|&i| !p.is_fixed(i))
        .map(|i| particle_dt(p.h[i], p.vsig[i], p.a[i], opts))
        .reduce(|| f64::INFINITY, f64::min);
    dt.min(opts.dt_max)
}
