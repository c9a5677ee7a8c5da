//! The sinks' part in a run: their orbits inside the drift, accretion between the drift and the
//! forces, their pull on the gas and the gas's on them, the step they allow, and their share of
//! the totals.

use super::{Sink, SinkOptions, SinkRun};
use crate::diagnostics::Diagnostics;

use crate::dim::Vector;
use crate::eos::Eos;
use crate::external::{ExternalForces, ExternalRun};
use crate::gravity::GravityRun;
use crate::physics::{Others, Physics, Record, SeriesRow, Stage, Value};
use glam::DVec3;

/// The columns of a sink's own time series (`NAME_sink01.ev`, as PHANTOM's per-sink files).
pub const SINK_SERIES: &str =
    "time x y z vx vy vz m spinx spiny spinz accreted_mass accreted_count";

/// Where snapshots keep the sinks: SWIFT's group for them.
pub const GROUP: &str = "PartType3";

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

    /// Turns the gas that collapses into sinks ([`super::creation`]), densest candidates first.
    /// Returns whether any formed.
    fn create_sinks<V: Vector>(&mut self, run: &mut Stage<V>, half: f64) -> bool {
        use super::creation::{self, Context};
        let options = self.options.creation;
        if !options.create {
            return false;
        }
        let p = &*run.particles;
        let (Some(gravity), Some(id)) = (
            run.others.get::<GravityRun>(),
            p.arrays.find(crate::gravity::plugin::POTENTIAL),
        ) else {
            return false;
        };
        let Some(softening) = gravity.softening() else {
            return false;
        };
        let free = |i: usize| !p.is_fixed(i) && !p.is_dust(i);
        let mut candidates: Vec<usize> = (0..p.len())
            .filter(|&i| free(i) && p.rho[i] > options.rho_crit)
            .collect();
        if candidates.is_empty() {
            return false;
        }
        candidates.sort_by(|&a, &b| p.rho[b].total_cmp(&p.rho[a]));
        let external = central(&run.others);
        let own = p.arrays.get(id);
        let potential: Vec<f64> = (0..p.len())
            .map(|j| {
                let x = p.x[j].to_dvec3();
                own[j] + self.potential_at(x) + external.map_or(0.0, |e| e.gravity(x).1)
            })
            .collect();
        let velocity =
            move |p: &crate::particles::Particles<V>, j: usize| (p.v[j] + p.a[j] * half).to_dvec3();
        let cells = creation::Cells::new(p, options.accretion_radius);
        let mut taken = vec![false; p.len()];
        let mut formed = false;
        for i in candidates {
            if taken[i] {
                continue;
            }
            let c = Context {
                options: &options,
                sinks: &self.list,
                potential: &potential,
                softening,
                g: gravity.options.g,
                eos: run.eos,
                velocity: &velocity,
                cells: &cells,
            };
            let Ok(members) = creation::test(p, i, &taken, &c) else {
                continue;
            };
            // The neighbourhood's own energy leaves the gas (its thermal energy only where the
            // run counts one).
            let e = creation::energies(p, &members, &c);
            let thermal = if run.eos.evolves_energy() {
                e.thermal
            } else {
                0.0
            };
            self.dissipated += e.kinetic + thermal + e.gravitational;
            let (sink, a) = creation::form(p, &members, options.accretion_radius, run.time);
            tracing::info!(
                "sink {} formed at t = {}: x = ({:.4e}, {:.4e}, {:.4e}), m = {:.4e}, from {} \
                 particles (ρ = {:.3e})",
                self.list.len() + 1,
                run.time,
                sink.x.x,
                sink.x.y,
                sink.x.z,
                sink.m,
                members.len(),
                p.rho[i]
            );
            for &j in &members {
                taken[j] = true;
            }
            self.list.push(sink);
            self.a_gas.push(a);
            formed = true;
        }
        if formed {
            let keep: Vec<bool> = taken.iter().map(|t| !t).collect();
            run.particles.retain(&keep);
            self.update_timestep(external);
        }
        formed
    }
}

impl SinkRun {
    /// The sinks and their integrator state as a snapshot stores them (`/PartType3`).
    pub fn record(&self) -> Record {
        let mut r = Record::new("sinks", GROUP);
        let s = &self.list;
        r.put_vectors("Coordinates", s.iter().map(|s| s.x));
        r.put_vectors("Velocities", s.iter().map(|s| s.v));
        r.put_vectors("Spin", s.iter().map(|s| s.spin));
        r.put_vectors("GasAcceleration", self.a_gas.iter().copied());
        r.put_reals("Masses", s.iter().map(|s| s.m));
        r.put_reals("AccretionRadius", s.iter().map(|s| s.accretion_radius));
        r.put_reals("Softening", s.iter().map(|s| s.softening));
        r.put_reals("AccretedMass", s.iter().map(|s| s.accreted_mass));
        r.put_reals("AccretedDustMass", s.iter().map(|s| s.accreted_dust_mass));
        // −∞ for the sinks there from the start.
        r.put_reals(
            "FormationTime",
            s.iter().map(|s| s.formed_at.unwrap_or(f64::NEG_INFINITY)),
        );
        r.put(
            "AccretedCount",
            Value::Counts(s.iter().map(|s| s.accreted_count).collect()),
        );
        r.put("DissipatedEnergy", Value::Attribute(vec![self.dissipated]));
        r.put("Timestep", Value::Attribute(vec![self.dt]));
        r.put("Substeps", Value::Count(self.substeps));
        r
    }

    /// The sinks of a stored record (options are the scene's: the caller sets them).
    pub fn from_record(r: &Record) -> Result<SinkRun, String> {
        let n = r
            .rows("Masses")
            .ok_or_else(|| format!("{GROUP}/Masses is missing"))?;
        let (x, v, spin) = (
            r.vectors("Coordinates", n)?,
            r.vectors("Velocities", n)?,
            r.vectors("Spin", n)?,
        );
        let reals = |name| r.reals(name, 1, n);
        let (m, r_acc, soft, acc_m, acc_d) = (
            reals("Masses")?,
            reals("AccretionRadius")?,
            reals("Softening")?,
            reals("AccretedMass")?,
            reals("AccretedDustMass")?,
        );
        let counts = r.counts("AccretedCount", n)?;
        // Snapshots written before sinks formed from the gas have no formation times.
        let formed: Vec<Option<f64>> = match r.reals("FormationTime", 1, n) {
            Ok(t) => t.iter().map(|&t| t.is_finite().then_some(t)).collect(),
            Err(_) if r.rows("FormationTime").is_none() => vec![None; n],
            Err(e) => return Err(e),
        };
        let list: Vec<Sink> = (0..n)
            .map(|k| Sink {
                m: m[k],
                x: x[k],
                v: v[k],
                accretion_radius: r_acc[k],
                softening: soft[k],
                spin: spin[k],
                accreted_mass: acc_m[k],
                accreted_dust_mass: acc_d[k],
                accreted_count: counts[k],
                formed_at: formed[k],
            })
            .collect();
        for (k, s) in list.iter().enumerate() {
            s.validate(k + 1)?;
        }
        let mut run = SinkRun::new(list, SinkOptions::default());
        run.a_gas = r.vectors("GasAcceleration", n)?;
        run.dissipated = r.attribute("DissipatedEnergy", 1)?[0];
        run.dt = r.attribute("Timestep", 1)?[0];
        run.substeps = r.count("Substeps")?;
        Ok(run)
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
        let creates = self.options.creation.create;
        if list.is_empty() && !creates {
            return Err("a [sinks] list needs at least one sink".into());
        }
        if creates && run.others.get::<GravityRun>().is_none() {
            return Err(
                "sinks.create: sinks form where the gas collapses under its own gravity; the \
                 scene needs a [gravity] section"
                    .into(),
            );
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
        let accreted = self.accrete_gas(run, half);
        let created = self.create_sinks(run, half);
        accreted || created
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
    fn diagnostics(
        &self,
        d: &mut Diagnostics,
        _p: &crate::particles::Particles<V>,
        others: &Others<V>,
    ) {
        for k in &self.list {
            d.mass += k.m;
            d.kinetic += 0.5 * k.m * k.v.length_squared();
            d.momentum += k.v * k.m;
            d.momentum_scale += k.m * k.v.length();
            d.angular_momentum += k.x.cross(k.v) * k.m + k.spin;
            d.angular_momentum_scale += (k.x.cross(k.v) * k.m).length() + k.spin.length();
            d.dust_mass += k.accreted_dust_mass;
        }
        d.potential += self.own_potential(central(others));
    }

    /// One file per sink: position, velocity, mass, spin and what it accreted.
    fn series(&self, time: f64) -> Vec<SeriesRow> {
        self.list
            .iter()
            .enumerate()
            .map(|(k, s)| SeriesRow {
                file: format!("sink{:02}", k + 1),
                header: SINK_SERIES,
                row: format!(
                    "{time:.10e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.6e} \
                     {:.6e} {:.6e} {:.12e} {}",
                    s.x.x,
                    s.x.y,
                    s.x.z,
                    s.v.x,
                    s.v.y,
                    s.v.z,
                    s.m,
                    s.spin.x,
                    s.spin.y,
                    s.spin.z,
                    s.accreted_mass,
                    s.accreted_count
                ),
            })
            .collect()
    }

    /// The energy the mergers dissipated.
    fn kept_energy(&self) -> f64 {
        self.dissipated
    }

    fn save(&self) -> Option<Record> {
        Some(self.record())
    }

    fn load(&mut self, record: Option<&Record>) -> Result<(), String> {
        let stored = SinkRun::from_record(
            record.ok_or("the scene has sinks, which the stored state lacks")?,
        )?;
        if stored.list.len() != self.list.len() {
            return Err(format!(
                "the stored state has {} sinks but the scene {}",
                stored.list.len(),
                self.list.len()
            ));
        }
        *self = SinkRun {
            options: self.options,
            ..stored
        };
        Ok(())
    }
}
