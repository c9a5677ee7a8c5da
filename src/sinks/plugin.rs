//! The sinks' part in a run: their orbits inside the drift, accretion between the drift and the
//! forces, their pull on the gas and the gas's on them, the step they allow, and their share of
//! the totals.

use super::SinkRun;
use crate::diagnostics::Diagnostics;
use crate::dim::Vector;
use crate::eos::Eos;
use crate::external::{ExternalForces, ExternalRun};
use crate::physics::{Others, Physics, Stage};
use glam::DVec3;

impl SinkRun {
    /// Merges the particles that fell into a sink, keeping the energy the mergers dissipate.
    /// Returns whether any did.
    fn accrete_gas<V: Vector>(&mut self, run: &mut Stage<V>, half: f64) -> bool {
        let found = self.candidates(run.particles);
        if found.is_empty() {
            return false;
        }
        let external = central(&run.others);
        let before = self.energy(run.particles, external, half);
        let mut keep = vec![true; run.particles.len()];
        for &(i, k) in &found {
            self.merge(run.particles, i, k);
            keep[i] = false;
        }
        run.particles.retain(&keep);
        self.dissipated += before - self.energy(run.particles, external, half);
        true
    }
}

/// The central mass the sinks orbit in, if the run has one.
fn central<'a, V: Vector>(others: &Others<'a, V>) -> Option<&'a ExternalForces> {
    others.get::<ExternalRun>().map(|e| &e.forces)
}

impl<V: Vector> Physics<V> for SinkRun {
    fn name(&self) -> &'static str {
        "sinks"
    }

    /// Bodies moving in the external field.
    fn rank(&self) -> u32 {
        20
    }

    fn attach(&mut self, run: &mut Stage<V>) -> Result<(), String> {
        self.options.validate()?;
        if run.domain.any_periodic() {
            return Err("sink particles need an open domain (no periodic axis)".into());
        }
        let list = &self.list;
        if list.is_empty() {
            return Err("a [sinks] list needs at least one sink".into());
        }
        for (k, s) in list.iter().enumerate() {
            s.validate(k + 1)?;
            let outside_1d = V::DIM == 1 && (s.x.y != 0.0 || s.v.y != 0.0);
            if V::DIM < 3 && (s.x.z != 0.0 || s.v.z != 0.0 || outside_1d) {
                return Err(format!(
                    "sink {}: position and velocity must lie in the scene's {}D space",
                    k + 1,
                    V::DIM
                ));
            }
        }
        if self.options.softening == 0.0 {
            for (a, s) in list.iter().enumerate() {
                if let Some(b) = list[..a].iter().position(|t| t.x == s.x) {
                    return Err(format!(
                        "sinks {} and {} are at the same place {}: with [sinks] softening = 0 \
                         their pull is infinite",
                        b + 1,
                        a + 1,
                        s.x
                    ));
                }
            }
        }
        if let Eos::LocallyIsothermal { sink: Some(k), .. } = *run.eos
            && k >= list.len()
        {
            return Err(format!(
                "the locally isothermal EOS is centred on sink {}, but there are {} sinks",
                k + 1,
                list.len()
            ));
        }
        Ok(())
    }

    /// The opening kick by the gas, then the sinks' own orbits over the drift.
    fn drift(&mut self, run: &mut Stage<V>, half: f64, dt: f64) {
        self.open_and_drift(half, dt, central(&run.others));
    }

    fn accrete(&mut self, run: &mut Stage<V>, half: f64) -> bool {
        self.accrete_gas(run, half)
    }

    fn eos_centre(&self, eos: &Eos) -> Option<DVec3> {
        match *eos {
            Eos::LocallyIsothermal { sink: Some(k), .. } => {
                Some(self.list.get(k).map_or(DVec3::ZERO, |s| s.x))
            }
            _ => None,
        }
    }

    /// The sinks' pull added to the gas, the gas's pull on them kept for their kicks.
    fn after_forces(&mut self, run: &mut Stage<V>) -> f64 {
        let external = central(&run.others);
        self.gravity(run.particles, external)
    }

    /// The closing kick by the gas.
    fn close(&mut self, _run: &mut Stage<V>, half: f64) {
        SinkRun::close(self, half);
    }

    fn gas_moved(&mut self, run: &mut Stage<V>) {
        self.a_gas = self.gas_pull(run.particles);
        self.update_timestep(central(&run.others));
    }

    /// A block lasts at most `max_substeps` of the sinks' own step.
    fn begin_block(&mut self, run: &mut Stage<V>) -> f64 {
        self.update_timestep(central(&run.others));
        self.dt * self.options.max_substeps as f64
    }

    fn has_field(&self) -> bool {
        true
    }

    fn acceleration_at(&self, x: DVec3) -> DVec3 {
        self.pull_at(x).0
    }

    fn timestep_at(&self, x: DVec3) -> f64 {
        self.pull_at(x).1
    }

    fn potential_at(&self, x: DVec3) -> f64 {
        SinkRun::potential_at(self, x)
    }

    /// The sinks are part of the system: their mass, momenta (spin included) and energies.
    fn diagnostics(&self, d: &mut Diagnostics, others: &Others<V>) {
        for k in &self.list {
            d.mass += k.m;
            d.kinetic += 0.5 * k.m * k.v.length_squared();
            d.momentum += k.v * k.m;
            d.momentum_scale += k.m * k.v.length();
            d.angular_momentum += k.x.cross(k.v) * k.m + k.spin;
            d.dust_mass += k.accreted_dust_mass;
        }
        d.potential += self.own_potential(central(others));
    }

    /// The energy the mergers dissipated.
    fn kept_energy(&self) -> f64 {
        self.dissipated
    }
}
