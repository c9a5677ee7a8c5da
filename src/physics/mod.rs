//! How a physics module plugs into a run.
//!
//! A module (dust, external forces, sinks, self-gravity, cooling; later MHD) is one folder under
//! `src/` with its options, its state and a type implementing [`Physics`]. A scene adds it to the
//! [`Simulation`](crate::integrate::Simulation) with `add_physics`; the integrators then call its
//! hooks at fixed points of every step. Modules run in the order of their [`Physics::rank`] (the
//! point-mass fields before the bodies that orbit in them, then the rest), so that the sums they
//! add to are formed in the same order whatever order a scene added them in; a run holds at most
//! one module of each type. Every hook has a no-op default, so a module implements only what it
//! does, and a run without a module pays nothing for it: no array (the module allocates its own
//! in [`Physics::attach`]), no pass, no branch in the pair loops.
//!
//! The step's hooks are called once per pass (dynamic dispatch there costs nothing); the field
//! and rotation hooks once per particle and pass, and only in runs with such a module (a dynamic
//! call per particle is a few ns beside the ~3 µs of its update). What a module adds to the force
//! pass's pair loop is static: see [`crate::hydro::terms`]. A module
//! that reads another's state (the sinks orbit in the central mass's field) finds it through
//! [`Others::get`].
//!
//! The step, with the hooks where they are called (global step; individual timesteps call the
//! same hooks per substep or at the block's ends, see `integrate/individual.rs`):
//!
//! ```text
//! open(½dt)                       two-fluid drag: half a step before the hydro (Strang)
//! opening kick, drift  ── kick_drift(½dt, dt)   one-fluid dust: s ← s + ½dt ds/dt
//! drift(½dt, dt)                  sinks: their kick by the gas and their own orbits
//! accrete(½dt)                    sinks: bound gas merged (between drift and forces)
//! tree rebuilt; predict ── predict(½dt)        one-fluid dust: s_half kept, s predicted
//! density ── after_density        one-fluid dust: s = √(ε ρ) at the first pass
//! EOS ── equation_of_state, eos_centre          one-fluid dust: P(ρ_g); sinks: centre of c_s(r)
//! switch; before_forces           dust: the records its pair terms read, the validity advice
//! force pass (pair terms)         one-fluid dust: ds/dt and the dust heating
//! add_forces                      self-gravity: the tree pass; cooling: its du/dt
//! after_forces → dt bound         external mass and sinks: their pull on the gas; cooling's limit
//! closing kick ── closing_kick(½dt), precession_at  dust: s; Lense–Thirring taken implicitly
//! close(½dt)                      sinks: closing kick by the gas; two-fluid drag's second half
//! end_step → removed?             the central mass accretes (then gas_moved for the others)
//! ```

use crate::boundary::Domain;
use crate::diagnostics::{Diagnostics, Laws};
use crate::dim::Vector;
use crate::eos::Eos;
use crate::hydro::{Active, HydroOptions};
use crate::particles::{ModuleArray, Particles};
use crate::tree::Tree;
use glam::DVec3;
use std::any::Any;

/// A physics module's part in a run. Every hook has a no-op default.
pub trait Physics<V: Vector>: Any + Send + Sync {
    /// The module's name in messages ("dust", "sinks").
    fn name(&self) -> &'static str;

    /// Where its hooks run among the others' (lower first; equal ranks in the order added).
    /// External fields take 10, bodies moving in them 20, the rest 50.
    fn rank(&self) -> u32 {
        50
    }

    // ---- Set-up -------------------------------------------------------------------------

    /// Checks the module against the run it joins (dimension, domain, EOS, the others) and
    /// allocates the particle arrays it owns. Called once, when the module is added.
    fn attach(&mut self, run: &mut Stage<V>) -> Result<(), String> {
        let _ = run;
        Ok(())
    }

    /// The tree's leaf size this module's passes are fastest with, if not the hydro's default
    /// (self-gravity's dual walk: its near field shrinks with the leaves).
    fn leaf_size(&self) -> Option<usize> {
        None
    }

    /// `Err(what)` if individual timesteps do not evolve this module (the message names it).
    fn individual_timesteps(&self) -> Result<(), &'static str> {
        Ok(())
    }

    /// Density and force pairs only between particles of the same kind (two-fluid dust: gas and
    /// dust meet only through the drag).
    fn separates_kinds(&self) -> bool {
        false
    }

    /// Checks a stored state before a restart continues from it.
    fn check_stored(&self, stored: &Particles<V>) -> Result<(), String> {
        let _ = stored;
        Ok(())
    }

    /// A restart continues from a stored state (every module has checked it): forget what only
    /// a fresh start needs.
    fn restored(&mut self) {}

    /// Its first hook of a step ([`Physics::open`]) reads the tree, so a restart builds it.
    fn opens_with_tree(&self) -> bool {
        false
    }

    // ---- The step -----------------------------------------------------------------------

    /// Before the opening kick of the particles.
    fn open(&mut self, run: &mut Stage<V>, half: f64) {
        let _ = (run, half);
    }

    /// The opening kick (and drift) of the module's own particle arrays, with the particles'.
    fn kick_drift(&mut self, run: &mut Stage<V>, half: f64, dt: f64) {
        let _ = (run, half, dt);
    }

    /// After the particles drift: the module's own bodies move over `dt` (opening kick `half`).
    fn drift(&mut self, run: &mut Stage<V>, half: f64, dt: f64) {
        let _ = (run, half, dt);
    }

    /// Between the drift and the force evaluation: may remove particles (accretion), so that
    /// the pair forces act on both sides of a pair or on neither. `half` predicts velocities to
    /// the step's end (0 at a synchronised time). Returns whether it removed any.
    fn accrete(&mut self, run: &mut Stage<V>, half: f64) -> bool {
        let _ = (run, half);
        false
    }

    /// After the tree is rebuilt: keeps the half-step values of its arrays and predicts their
    /// end-of-step values for the force evaluation.
    fn predict(&mut self, run: &mut Stage<V>, half: f64) {
        let _ = (run, half);
    }

    /// After the density pass, before the equation of state.
    fn after_density(&mut self, run: &mut Stage<V>) {
        let _ = run;
    }

    /// Computes the pressures and sound speeds itself (a mixture whose gas density is not ρ).
    /// At most one module of a run may (`add_physics` refuses a second).
    fn has_own_eos(&self) -> bool {
        false
    }

    /// The pressures and sound speeds, for a module that [`Physics::has_own_eos`], measured from
    /// `centre`.
    fn equation_of_state(&self, run: &mut Stage<V>, centre: DVec3) {
        let _ = (run, centre);
    }

    /// The point a locally isothermal EOS measures its distance from, if this module has it
    /// (the sink that is the star).
    fn eos_centre(&self, eos: &Eos) -> Option<DVec3> {
        let _ = eos;
        None
    }

    /// Before the force pass: the records its pair terms read.
    fn before_forces(&mut self, run: &mut Stage<V>) {
        let _ = run;
    }

    /// Right after the hydro's force pass, over the same particles (every one, or the `active`
    /// ones of individual timesteps): adds the module's forces to their accelerations before the
    /// timestep's force criterion reads them (self-gravity).
    fn add_forces(&mut self, run: &mut Stage<V>, active: Option<&Active>) {
        let _ = (run, active);
    }

    /// After a force pass over every particle (each global step; the evaluations before the
    /// first block of individual timesteps): adds its forces to every free particle's
    /// acceleration. Returns the bound it puts on the next step.
    fn after_forces(&mut self, run: &mut Stage<V>) -> f64 {
        let _ = run;
        f64::INFINITY
    }

    /// The closing kick of the module's own arrays (from the values `predict` kept).
    fn closing_kick(&mut self, run: &mut Stage<V>, half: f64) {
        let _ = (run, half);
    }

    /// After the closing kick.
    fn close(&mut self, run: &mut Stage<V>, half: f64) {
        let _ = (run, half);
    }

    /// At the end of a step (global) or a block (individual), when every particle is
    /// synchronised: may remove particles. Returns whether it removed any.
    fn end_step(&mut self, run: &mut Stage<V>) -> bool {
        let _ = run;
        false
    }

    /// The particles moved or were removed without a full force evaluation: refresh what the
    /// module keeps of them (the gas's pull on the sinks, and the sinks' own step).
    fn gas_moved(&mut self, run: &mut Stage<V>) {
        let _ = run;
    }

    /// At the start of a block of individual timesteps: returns the bound it puts on the
    /// block's length.
    fn begin_block(&mut self, run: &mut Stage<V>) -> f64 {
        let _ = run;
        f64::INFINITY
    }

    // ---- A gravitational field of point masses -------------------------------------------

    /// Bounds each particle's step by a criterion of its own ([`Physics::step_limit`]; cooling:
    /// a fraction of the cooling time). Individual timesteps ask it per particle and
    /// evaluation, only in runs with such a module; global steps take the bound
    /// [`Physics::after_forces`] returns.
    fn limits_steps(&self) -> bool {
        false
    }

    /// The longest step particle `i` may take by the module's criterion.
    fn step_limit(&self, p: &Particles<V>, i: usize) -> f64 {
        let _ = (p, i);
        f64::INFINITY
    }

    /// Exerts a field on the particles (individual timesteps add it to each active particle
    /// at its evaluation; the diagnostics sum its potential energy).
    fn has_field(&self) -> bool {
        false
    }

    /// The field's acceleration at `x`.
    fn acceleration_at(&self, x: DVec3) -> DVec3 {
        let _ = x;
        DVec3::ZERO
    }

    /// The step a particle at `x` may take in the field (C √(r/|a|)).
    fn timestep_at(&self, x: DVec3) -> f64 {
        let _ = x;
        f64::INFINITY
    }

    /// The field's potential per unit mass at `x`.
    fn potential_at(&self, x: DVec3) -> f64 {
        let _ = x;
        0.0
    }

    /// Adds a rotation v × Ω(x) to the accelerations (Lense–Thirring precession), which the
    /// closing kick takes implicitly so that it does no work.
    fn precesses(&self) -> bool {
        false
    }

    /// Ω at `x`.
    fn precession_at(&self, x: DVec3) -> DVec3 {
        let _ = x;
        DVec3::ZERO
    }

    // ---- Snapshots and restarts ---------------------------------------------------------

    /// Its state beyond the particle arrays (the sinks, what the central mass accreted), for a
    /// snapshot: what a restart needs to continue bit for bit, and what readers may want.
    fn save(&self) -> Option<Record> {
        None
    }

    /// Takes its state back from a stored snapshot's record (`None`: the snapshot has none for
    /// it), for a restart.
    fn load(&mut self, record: Option<&Record>) -> Result<(), String> {
        let _ = record;
        Ok(())
    }

    /// Per-particle fields a snapshot shows its readers beyond the module's arrays (derived
    /// quantities: one-fluid dust's ε from s), written but never read back.
    fn snapshot_fields(&self, p: &Particles<V>) -> Vec<ModuleArray> {
        let _ = p;
        Vec::new()
    }

    // ---- Diagnostics --------------------------------------------------------------------

    /// Adds what the module holds beyond the particles (the sinks' mass and momenta, what the
    /// central mass accreted) to the run's totals.
    fn diagnostics(&self, d: &mut Diagnostics, p: &Particles<V>, others: &Others<V>) {
        let _ = (d, p, others);
    }

    /// Rows of the module's own time series at the end of a step, one per file: the sinks write
    /// one file per sink (`NAME_sink01.ev`). A file opens with its first row, so a module may
    /// add files during a run (a sink born from the gas).
    fn series(&self, time: f64) -> Vec<SeriesRow> {
        let _ = time;
        Vec::new()
    }

    /// Energy that left the particles but still counts in the total (accreted, dissipated by
    /// mergers).
    fn kept_energy(&self) -> f64 {
        0.0
    }

    /// Marks the conservation laws the module's terms break, with the reason (a fixed external
    /// field breaks momentum conservation). Most modules keep every law.
    fn laws(&self, laws: &mut Laws) {
        let _ = laws;
    }
}

/// One row of a module's own time series: the file `NAME_{file}.ev`, its column names, the row.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesRow {
    pub file: String,
    pub header: &'static str,
    pub row: String,
}

/// A module's state as a snapshot stores it: datasets and attributes in one HDF5 group of the
/// module's choosing ("PartType3", SWIFT's group for sinks). The snapshot writes and reads a
/// record without knowing the module; the module builds it and reads it back.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Record {
    /// The module's name ([`Physics::name`]).
    pub module: String,
    /// The HDF5 group, from the file's root.
    pub group: String,
    pub items: std::collections::BTreeMap<String, Value>,
}

/// One item of a [`Record`].
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A dataset of rows of `width` reals (`width` 1: one column).
    Reals { width: usize, values: Vec<f64> },
    /// A dataset of counts.
    Counts(Vec<u64>),
    /// An attribute of reals (one value: a scalar).
    Attribute(Vec<f64>),
    /// An attribute holding one count.
    Count(u32),
}

impl Record {
    pub fn new(module: &str, group: &str) -> Self {
        Record {
            module: module.into(),
            group: group.into(),
            items: Default::default(),
        }
    }

    pub fn put(&mut self, name: &str, value: Value) {
        self.items.insert(name.into(), value);
    }

    /// Rows of vectors, embedded in 3D.
    pub fn put_vectors(&mut self, name: &str, v: impl Iterator<Item = DVec3>) {
        let values = v.flat_map(|d| d.to_array()).collect();
        self.put(name, Value::Reals { width: 3, values });
    }

    /// One real per row.
    pub fn put_reals(&mut self, name: &str, values: impl Iterator<Item = f64>) {
        let values = values.collect();
        self.put(name, Value::Reals { width: 1, values });
    }

    fn missing(&self, name: &str, what: &str) -> String {
        format!("{}/{name}: missing or not {what}", self.group)
    }

    /// The dataset `name` of `rows` rows of `width` reals.
    pub fn reals(&self, name: &str, width: usize, rows: usize) -> Result<&[f64], String> {
        match self.items.get(name) {
            Some(Value::Reals { width: w, values }) if *w == width => {
                if values.len() == rows * width {
                    Ok(values)
                } else {
                    Err(format!(
                        "{}/{name} has {} rows, expected {rows}",
                        self.group,
                        values.len() / width
                    ))
                }
            }
            _ => Err(self.missing(name, &format!("rows of {width} reals"))),
        }
    }

    /// The dataset `name` of `rows` vectors.
    pub fn vectors(&self, name: &str, rows: usize) -> Result<Vec<DVec3>, String> {
        Ok(self
            .reals(name, 3, rows)?
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect())
    }

    /// Rows of the first dataset of reals (the bodies a record describes).
    pub fn rows(&self, name: &str) -> Option<usize> {
        match self.items.get(name) {
            Some(Value::Reals { width, values }) => Some(values.len() / width),
            _ => None,
        }
    }

    pub fn counts(&self, name: &str, rows: usize) -> Result<&[u64], String> {
        match self.items.get(name) {
            Some(Value::Counts(c)) if c.len() == rows => Ok(c),
            Some(Value::Counts(c)) => Err(format!(
                "{}/{name} has {} values, expected {rows}",
                self.group,
                c.len()
            )),
            _ => Err(self.missing(name, "counts")),
        }
    }

    /// The attribute `name` of `len` reals.
    pub fn attribute(&self, name: &str, len: usize) -> Result<&[f64], String> {
        match self.items.get(name) {
            Some(Value::Attribute(v)) if v.len() == len => Ok(v),
            Some(Value::Attribute(v)) => Err(format!(
                "{}/{name} has {} values, expected {len}",
                self.group,
                v.len()
            )),
            _ => Err(self.missing(name, "an attribute of reals")),
        }
    }

    pub fn count(&self, name: &str) -> Result<u32, String> {
        match self.items.get(name) {
            Some(Value::Count(c)) => Ok(*c),
            _ => Err(self.missing(name, "a count")),
        }
    }
}

/// The run as a hook sees it.
pub struct Stage<'a, V: Vector> {
    pub particles: &'a mut Particles<V>,
    /// The tree of the last rebuild or refit.
    pub tree: &'a Tree<V>,
    pub domain: &'a Domain<V>,
    pub hydro: &'a HydroOptions,
    pub eos: &'a Eos,
    pub time: f64,
    /// The step the next step will take: a hook may shorten it.
    pub dt_next: &'a mut f64,
    /// False until the first evaluation has been done.
    pub initialised: bool,
    /// The run's other modules.
    pub others: Others<'a, V>,
}

/// The modules of a run other than the one whose hook is running.
pub struct Others<'a, V: Vector> {
    before: &'a [Box<dyn Physics<V>>],
    after: &'a [Box<dyn Physics<V>>],
}

impl<'a, V: Vector> Others<'a, V> {
    /// The other module of type `T`, if the run has one.
    pub fn get<T: Physics<V>>(&self) -> Option<&'a T> {
        self.before
            .iter()
            .chain(self.after)
            .find_map(|m| (m.as_ref() as &dyn Any).downcast_ref::<T>())
    }

    /// The others' potential per unit mass at `x`.
    pub fn potential_at(&self, x: DVec3) -> f64 {
        self.before
            .iter()
            .chain(self.after)
            .filter(|m| m.has_field())
            .map(|m| m.potential_at(x))
            .sum()
    }
}

/// The modules of a run, in the order they were added.
pub struct Modules<V: Vector> {
    list: Vec<Box<dyn Physics<V>>>,
}

impl<V: Vector> Default for Modules<V> {
    fn default() -> Self {
        Modules { list: Vec::new() }
    }
}

impl<V: Vector> Modules<V> {
    /// Whether `module` may join: not a second module of a type the run has, nor a second with
    /// its own EOS.
    pub fn admits(&self, module: &dyn Physics<V>) -> Result<(), String> {
        let id = (module as &dyn Any).type_id();
        if let Some(m) = self
            .list
            .iter()
            .find(|m| (m.as_ref() as &dyn Any).type_id() == id)
        {
            return Err(format!("the run already has {}", m.name()));
        }
        if module.has_own_eos()
            && let Some(m) = self.list.iter().find(|m| m.has_own_eos())
        {
            return Err(format!(
                "{} and {} both set the equation of state",
                m.name(),
                module.name()
            ));
        }
        Ok(())
    }

    /// Adds a module after those of lower or equal rank.
    pub fn insert(&mut self, module: Box<dyn Physics<V>>) {
        let at = self.list.partition_point(|m| m.rank() <= module.rank());
        self.list.insert(at, module);
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    pub fn iter(&self) -> impl Iterator<Item = &dyn Physics<V>> {
        self.list.iter().map(|m| m.as_ref())
    }

    /// The module of type `T`, if the run has one.
    pub fn get<T: Physics<V>>(&self) -> Option<&T> {
        self.list
            .iter()
            .find_map(|m| (m.as_ref() as &dyn Any).downcast_ref::<T>())
    }

    pub fn get_mut<T: Physics<V>>(&mut self) -> Option<&mut T> {
        self.list
            .iter_mut()
            .find_map(|m| (m.as_mut() as &mut dyn Any).downcast_mut::<T>())
    }

    /// Every module with the others beside it: `f(module, others)`.
    pub fn each_mut(&mut self, mut f: impl FnMut(&mut dyn Physics<V>, Others<'_, V>)) {
        for k in 0..self.list.len() {
            let (before, rest) = self.list.split_at_mut(k);
            let (me, after) = rest.split_first_mut().expect("k < len");
            f(me.as_mut(), Others { before, after });
        }
    }

    /// Every module with the others beside it, read only.
    pub fn each(&self, mut f: impl FnMut(&dyn Physics<V>, Others<'_, V>)) {
        for k in 0..self.list.len() {
            let (before, rest) = self.list.split_at(k);
            let (me, after) = rest.split_first().expect("k < len");
            f(me.as_ref(), Others { before, after });
        }
    }

    /// All of them, as the others of a module about to be added.
    pub fn all(&self) -> Others<'_, V> {
        Others {
            before: &self.list,
            after: &[],
        }
    }

    /// Whether any module exerts a field of point masses.
    pub fn any_field(&self) -> bool {
        self.iter().any(|m| m.has_field())
    }

    /// The summed field's acceleration at `x` (None without a field), in the modules' order.
    pub fn acceleration_at(&self, x: DVec3) -> Option<DVec3> {
        self.iter()
            .filter(|m| m.has_field())
            .map(|m| m.acceleration_at(x))
            .reduce(|a, b| a + b)
    }

    /// The shortest step the fields allow at `x`.
    pub fn timestep_at(&self, x: DVec3) -> f64 {
        self.iter()
            .filter(|m| m.has_field())
            .map(|m| m.timestep_at(x))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether any module bounds the particles' steps by a criterion of its own.
    pub fn any_step_limit(&self) -> bool {
        self.iter().any(|m| m.limits_steps())
    }

    /// The shortest step the modules' fields and own criteria allow particle `i` (where it is).
    pub fn particle_step_limit(&self, p: &Particles<V>, i: usize) -> f64 {
        let field = self.timestep_at(p.x[i].to_dvec3());
        self.iter()
            .filter(|m| m.limits_steps())
            .map(|m| m.step_limit(p, i))
            .fold(field, f64::min)
    }

    /// Whether any module adds a rotation v × Ω.
    pub fn any_precession(&self) -> bool {
        self.iter().any(|m| m.precesses())
    }

    /// The summed Ω at `x` (None without a rotation).
    pub fn precession_at(&self, x: DVec3) -> Option<DVec3> {
        self.iter()
            .filter(|m| m.precesses())
            .map(|m| m.precession_at(x))
            .reduce(|a, b| a + b)
    }

    /// Whether the density and force pairs keep to one kind.
    pub fn separate_kinds(&self) -> bool {
        self.iter().any(|m| m.separates_kinds())
    }
}

/// The closing kick with a rotation taken implicitly: the v that solves v = b + v × w, with
/// b = v_half + ½dt a_rest and w = ½dt Ω: v = (b + b × w + (b·w) w) / (1 + |w|²). It keeps the
/// speed of a pure rotation and the step time-reversible.
#[inline]
pub fn implicit_rotation(b: DVec3, w: DVec3) -> DVec3 {
    (b + b.cross(w) + w * b.dot(w)) / (1.0 + w.length_squared())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_implicit_kick_solves_its_equation_and_keeps_the_speed_of_a_pure_rotation() {
        let b = DVec3::new(0.3, -1.2, 0.7);
        let w = DVec3::new(0.05, 0.4, -0.2);
        let v = implicit_rotation(b, w);
        assert!((v - (b + v.cross(w))).length() < 1e-15);
        // With v = b + (v + v_old) × w/2... a pure rotation: from v0, b = v0 + v0 × w, the kick
        // gives the Crank–Nicolson rotation, which keeps |v|.
        let v0 = DVec3::new(1.0, 2.0, -0.5);
        let v1 = implicit_rotation(v0 + v0.cross(w), w);
        assert!((v1.length() - v0.length()).abs() < 1e-14);
    }
}
