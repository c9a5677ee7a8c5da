//! The central point mass's part in a run: its pull on the gas and the timestep it sets, the
//! Lense–Thirring precession, and accretion of the particles that come inside its accretion
//! radius.

use super::ExternalForces;
use crate::diagnostics::{Diagnostics, Law, Laws};
use crate::dim::{Vector, from_dvec3};
use crate::physics::{Others, Physics, Record, Stage, Value};
use glam::DVec3;
use rayon::prelude::*;

/// Mass, momentum, angular momentum and energy (kinetic, thermal and potential) that particles
/// carried into the central mass's accretion radius: the diagnostics add them back, so that
/// the totals are still conserved.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accreted {
    pub mass: f64,
    pub momentum: DVec3,
    pub angular_momentum: DVec3,
    pub energy: f64,
    /// The part of `mass` that was dust.
    pub dust_mass: f64,
    pub count: u64,
}

/// External forces in a run, and what the central mass has accreted.
#[derive(Clone, Debug)]
pub struct ExternalRun {
    pub forces: ExternalForces,
    pub accreted: Accreted,
}

/// Where snapshots keep what the central mass accreted.
pub const GROUP: &str = "Phasma/ExternalForces";

impl Accreted {
    /// Mass, momentum, angular momentum, energy, count and dust mass, as snapshots store them.
    pub fn to_array(&self) -> [f64; 10] {
        [
            self.mass,
            self.momentum.x,
            self.momentum.y,
            self.momentum.z,
            self.angular_momentum.x,
            self.angular_momentum.y,
            self.angular_momentum.z,
            self.energy,
            self.count as f64,
            self.dust_mass,
        ]
    }

    pub fn from_array(v: &[f64]) -> Accreted {
        Accreted {
            mass: v[0],
            momentum: DVec3::new(v[1], v[2], v[3]),
            angular_momentum: DVec3::new(v[4], v[5], v[6]),
            energy: v[7],
            count: v[8] as u64,
            dust_mass: v[9],
        }
    }
}

impl ExternalRun {
    pub fn new(forces: ExternalForces) -> Self {
        ExternalRun {
            forces,
            accreted: Accreted::default(),
        }
    }

    /// Removes the free particles inside the accretion radius, adding what they carried to
    /// [`ExternalRun::accreted`]. Returns whether any went.
    fn accrete<V: Vector>(&mut self, run: &mut Stage<V>) -> bool {
        let ext = self.forces;
        if ext.accretion_radius <= 0.0 {
            return false;
        }
        let r2 = ext.accretion_radius * ext.accretion_radius;
        let p = &*run.particles;
        let outside =
            |i: usize| p.is_fixed(i) || (p.x[i].to_dvec3() - ext.centre).length_squared() >= r2;
        // Most steps accrete nothing: look before allocating.
        if (0..p.len()).into_par_iter().all(outside) {
            return false;
        }
        let keep: Vec<bool> = (0..p.len()).into_par_iter().map(outside).collect();
        let a = &mut self.accreted;
        for i in (0..p.len()).filter(|&i| !keep[i]) {
            let (m, x, v) = (p.m[i], p.x[i].to_dvec3(), p.v[i].to_dvec3());
            let eps = p.dust_fraction(i);
            let u = p.u.as_ref().map_or(0.0, |u| u[i]) * (1.0 - eps);
            a.mass += m;
            a.momentum += v * m;
            a.angular_momentum += x.cross(v) * m;
            let phi_others = run.others.potential_at(x);
            a.energy += m * (0.5 * v.length_squared() + u + ext.gravity(x).1 + phi_others);
            a.dust_mass += if p.is_dust(i) { m } else { m * eps };
            a.count += 1;
        }
        run.particles.retain(&keep);
        true
    }
}

impl<V: Vector> Physics<V> for ExternalRun {
    fn name(&self) -> &'static str {
        "external forces"
    }

    /// A field the sinks move in.
    fn rank(&self) -> u32 {
        10
    }

    fn attach(&mut self, _run: &mut Stage<V>) -> Result<(), String> {
        self.forces.validate(V::DIM)
    }

    /// The point mass's pull on every free particle; its timestep.
    fn after_forces(&mut self, run: &mut Stage<V>) -> f64 {
        let ext = self.forces;
        let p = &mut *run.particles;
        let kinds = p.kind.as_deref();
        let x = &p.x;
        p.a.par_iter_mut()
            .enumerate()
            .map(|(i, a)| {
                if kinds.is_some_and(|k| k[i].is_fixed()) {
                    return f64::INFINITY;
                }
                let xi = x[i].to_dvec3();
                let (g, _) = ext.gravity(xi);
                *a += from_dvec3::<V>(g);
                ext.timestep(xi, g)
            })
            .reduce(|| f64::INFINITY, f64::min)
    }

    fn end_step(&mut self, run: &mut Stage<V>) -> bool {
        self.accrete(run)
    }

    fn has_field(&self) -> bool {
        true
    }

    fn acceleration_at(&self, x: DVec3) -> DVec3 {
        self.forces.gravity(x).0
    }

    fn timestep_at(&self, x: DVec3) -> f64 {
        self.forces.timestep(x, self.forces.gravity(x).0)
    }

    fn potential_at(&self, x: DVec3) -> f64 {
        self.forces.gravity(x).1
    }

    fn precesses(&self) -> bool {
        self.forces.spin.is_some()
    }

    fn precession_at(&self, x: DVec3) -> DVec3 {
        self.forces.precession(x)
    }

    fn diagnostics(
        &self,
        d: &mut Diagnostics,
        _p: &crate::particles::Particles<V>,
        _others: &Others<V>,
    ) {
        // What the central mass accreted still counts.
        let acc = &self.accreted;
        d.mass += acc.mass;
        d.dust_mass += acc.dust_mass;
        d.momentum += acc.momentum;
        d.angular_momentum += acc.angular_momentum;
        d.angular_momentum_scale += acc.angular_momentum.length();
    }

    /// The central mass is held in place: its pull has no reaction, so the gas's momentum is
    /// not kept; about the origin the angular momentum is, unless the mass sits elsewhere or
    /// spins (Lense–Thirring precession torques the gas).
    fn laws(&self, laws: &mut Laws) {
        laws.breaks(
            Law::Momentum,
            "the external point mass is held fixed: its pull on the gas has no reaction",
        );
        if self.forces.centre != DVec3::ZERO {
            laws.breaks(
                Law::AngularMomentum,
                "the external point mass sits off the origin, about which angular momentum is measured",
            );
        }
        if self.forces.spin.is_some() {
            laws.breaks(
                Law::AngularMomentum,
                "the external mass's spin (Lense–Thirring precession) torques the gas",
            );
        }
    }

    fn kept_energy(&self) -> f64 {
        self.accreted.energy
    }

    fn save(&self) -> Option<Record> {
        let mut r = Record::new("external forces", GROUP);
        r.put(
            "Accreted",
            Value::Attribute(self.accreted.to_array().to_vec()),
        );
        Some(r)
    }

    /// A snapshot without a record accreted nothing.
    fn load(&mut self, record: Option<&Record>) -> Result<(), String> {
        self.accreted = match record {
            Some(r) => Accreted::from_array(r.attribute("Accreted", 10)?),
            None => Accreted::default(),
        };
        Ok(())
    }
}
