//! Particle storage: structure of arrays, with optional arrays that only enabled physics allocates.
//!
//! The arrays are kept in tree order (the tree build permutes them), so a leaf's particles are a
//! contiguous slice and neighbour loops walk memory mostly forwards.

use crate::dim::Vector;
use rayon::prelude::*;

/// One-fluid dust fractions are kept below this, so that the gas never vanishes from a particle.
pub const MAX_DUST_FRACTION: f64 = 1.0 - 1e-9;

/// Total dust fraction ε = Σ s_k²/ρ of one particle's one-fluid dust values s_k = √(ε_k ρ), kept
/// below 1.
#[inline(always)]
pub fn dust_fraction_of(s: &[f64], rho: f64) -> f64 {
    let e: f64 = s.iter().map(|x| x * x).sum();
    (e / rho).min(MAX_DUST_FRACTION)
}

/// What a particle is. Stored only when a scene has more than one kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum ParticleKind {
    /// Evolved gas.
    Gas = 1,
    /// Gas that takes part in density and forces as a neighbour but never moves (PHANTOM's
    /// `iboundary`): walls at the ends of a shock tube.
    Boundary = 3,
    /// Two-fluid dust (PHANTOM's `idust`): pressureless, coupled to the gas by drag only.
    Dust = 7,
    /// Dust that never moves (PHANTOM's `idustbound`): the dust's share of a wall.
    DustBoundary = 8,
}

/// Kinds for `n` particles along a 1D tube whose first and last `layers` are fixed walls
/// (none when `layers` is 0).
pub fn tube_walls(n: usize, layers: usize) -> Option<Vec<ParticleKind>> {
    (layers > 0).then(|| {
        (0..n)
            .map(|i| {
                if i < layers || i + layers >= n {
                    ParticleKind::Boundary
                } else {
                    ParticleKind::Gas
                }
            })
            .collect()
    })
}

impl ParticleKind {
    /// Never moved.
    #[inline(always)]
    pub fn is_fixed(self) -> bool {
        matches!(self, ParticleKind::Boundary | ParticleKind::DustBoundary)
    }

    /// A dust particle (two-fluid), fixed or not.
    #[inline(always)]
    pub fn is_dust(self) -> bool {
        matches!(self, ParticleKind::Dust | ParticleKind::DustBoundary)
    }

    /// The kind stored under PHANTOM's type number, if it is one of ours.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(ParticleKind::Gas),
            3 => Some(ParticleKind::Boundary),
            7 => Some(ParticleKind::Dust),
            8 => Some(ParticleKind::DustBoundary),
            _ => None,
        }
    }
}

/// All particle state. Mandatory arrays first; `Option`s exist only when a scene needs them.
#[derive(Clone, Debug, Default)]
pub struct Particles<V: Vector> {
    /// Position.
    pub x: Vec<V>,
    /// Velocity (at the force evaluation: the predicted velocity during a step).
    pub v: Vec<V>,
    /// Acceleration from the last force evaluation.
    pub a: Vec<V>,
    /// Mass.
    pub m: Vec<f64>,
    /// Smoothing length.
    pub h: Vec<f64>,
    /// Density from the kernel sum.
    pub rho: Vec<f64>,
    /// The grad-h term Ω = 1 − (∂h/∂ρ) Σ m ∂W/∂h.
    pub omega: Vec<f64>,
    /// ∇·v from the SPH velocity gradient.
    pub divv: Vec<f64>,
    /// |∇×v|.
    pub curlv: Vec<f64>,
    /// Pressure (from the equation of state, after the density pass).
    pub p: Vec<f64>,
    /// Sound speed.
    pub cs: Vec<f64>,
    /// Signal speed for the Courant condition, max over neighbours (from the force pass).
    pub vsig: Vec<f64>,
    /// Specific thermal energy: only with an adiabatic equation of state.
    pub u: Option<Vec<f64>>,
    /// du/dt: only with an adiabatic equation of state.
    pub du: Option<Vec<f64>>,
    /// Artificial viscosity α per particle: only with the shock switch (a fixed α needs no array).
    pub alpha: Option<Vec<f64>>,
    /// ∇·v at the previous step, for the switch's d(∇·v)/dt from successive steps.
    pub divv_prev: Option<Vec<f64>>,
    /// d(∇·v)/dt from the accelerations, for the switch's `DivvRate::FromAcceleration`.
    pub divv_rate: Option<Vec<f64>>,
    /// With individual timesteps: the step each particle may take next (its Courant and force
    /// criteria, at most twice its last step, and the limiter's bound from its neighbours).
    pub dt_next: Option<Vec<f64>>,
    /// Particle kind: only when a scene mixes kinds (absent means all gas).
    pub kind: Option<Vec<ParticleKind>>,
    /// The arrays physics modules own (registered when they attach): reordered with the rest,
    /// written to snapshots and read back by name, and shown by renders by name.
    pub arrays: ModuleArrays,
    /// One-fluid dust's s_k = √(ε_k ρ), among `arrays`: the core needs it for the gas's share
    /// 1 − ε of a particle's mass (thermal energy, pressure, what a sink accretes).
    pub dust: Option<ArrayId>,
    /// Index of the particle at set-up, kept through the tree reordering.
    pub id: Vec<u32>,
}

/// Reusable buffers for [`Particles::permute`], one per element type, so that reordering
/// allocates nothing once the run is warm.
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch<V: Vector> {
    vectors: Vec<V>,
    reals: Vec<f64>,
    ids: Vec<u32>,
    kinds: Vec<ParticleKind>,
}

/// Like [`gather`] for `stride` values per particle.
fn gather_strided(arr: &mut Vec<f64>, order: &[u32], stride: usize, scratch: &mut Vec<f64>) {
    if stride == 1 {
        return gather(arr, order, scratch);
    }
    scratch.resize(order.len() * stride, 0.0);
    scratch
        .par_chunks_mut(stride)
        .zip(order.par_iter())
        .for_each(|(out, &i)| {
            let i = i as usize;
            out.copy_from_slice(&arr[i * stride..(i + 1) * stride]);
        });
    std::mem::swap(arr, scratch);
}

/// `new[i] = old[order[i]]`, gathered in parallel into `scratch`, which then swaps places with `arr`.
fn gather<T: Copy + Send + Sync>(arr: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
    order
        .par_iter()
        .map(|&i| arr[i as usize])
        .collect_into_vec(scratch);
    std::mem::swap(arr, scratch);
}

impl<V: Vector> Particles<V> {
    /// Particles at positions `x` with masses `m` and initial smoothing lengths `h`; velocities
    /// zero; all derived arrays allocated (they are needed by every hydro run).
    pub fn new(x: Vec<V>, m: Vec<f64>, h: Vec<f64>) -> Self {
        let n = x.len();
        assert_eq!(m.len(), n, "mass array length");
        assert_eq!(h.len(), n, "smoothing-length array length");
        Particles {
            x,
            v: vec![V::ZERO; n],
            a: vec![V::ZERO; n],
            m,
            h,
            rho: vec![0.0; n],
            omega: vec![1.0; n],
            divv: vec![0.0; n],
            curlv: vec![0.0; n],
            p: vec![0.0; n],
            cs: vec![0.0; n],
            vsig: vec![0.0; n],
            u: None,
            du: None,
            alpha: None,
            divv_prev: None,
            divv_rate: None,
            dt_next: None,
            kind: None,
            arrays: ModuleArrays::default(),
            dust: None,
            id: (0..n as u32).collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// True for particles that are never moved (boundaries).
    #[inline(always)]
    pub fn is_fixed(&self, i: usize) -> bool {
        match &self.kind {
            Some(k) => k[i].is_fixed(),
            None => false,
        }
    }

    /// True for evolved gas (neither a boundary nor dust).
    pub fn is_gas(&self, i: usize) -> bool {
        match &self.kind {
            Some(k) => k[i] == ParticleKind::Gas,
            None => true,
        }
    }

    /// True for two-fluid dust particles (fixed or not).
    #[inline(always)]
    pub fn is_dust(&self, i: usize) -> bool {
        match &self.kind {
            Some(k) => k[i].is_dust(),
            None => false,
        }
    }

    /// One-fluid dust's total dust fraction ε at particle `i` (0 without one-fluid dust): the
    /// particle's gas is a fraction 1 − ε of its mass, and only the gas holds thermal energy.
    #[inline(always)]
    pub fn dust_fraction(&self, i: usize) -> f64 {
        match self.dust {
            Some(id) => dust_fraction_of(self.arrays.row(id, i), self.rho[i]),
            None => 0.0,
        }
    }

    /// Grain species of one-fluid dust (0 without it).
    pub fn dust_species(&self) -> usize {
        self.dust.map_or(0, |id| self.arrays.width(id))
    }

    /// One-fluid dust's s_k, particle-major (species k of particle i at i · species + k).
    pub fn dust_s(&self) -> Option<&[f64]> {
        self.dust.map(|id| self.arrays.get(id))
    }

    /// Reorders every array, present or optional, so that `new[i] = old[order[i]]`.
    /// `order` must be a permutation of 0..len.
    pub fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch<V>) {
        debug_assert_eq!(order.len(), self.len());
        self.select(order, scratch);
    }

    /// Keeps only the particles for which `keep` is true (accreted ones go), in their order.
    pub fn retain(&mut self, keep: &[bool]) {
        let order: Vec<u32> = (0..self.len() as u32)
            .filter(|&i| keep[i as usize])
            .collect();
        self.select(&order, &mut PermuteScratch::default());
    }

    /// `new[i] = old[order[i]]` for every array: a permutation, or a subset.
    fn select(&mut self, order: &[u32], scratch: &mut PermuteScratch<V>) {
        let s = scratch;
        for arr in [&mut self.x, &mut self.v, &mut self.a] {
            gather(arr, order, &mut s.vectors);
        }
        for arr in [
            &mut self.m,
            &mut self.h,
            &mut self.rho,
            &mut self.omega,
            &mut self.divv,
            &mut self.curlv,
            &mut self.p,
            &mut self.cs,
            &mut self.vsig,
        ] {
            gather(arr, order, &mut s.reals);
        }
        for arr in [
            &mut self.u,
            &mut self.du,
            &mut self.alpha,
            &mut self.divv_prev,
            &mut self.divv_rate,
            &mut self.dt_next,
        ]
        .into_iter()
        .flatten()
        {
            gather(arr, order, &mut s.reals);
        }
        for arr in &mut self.arrays.list {
            gather_strided(&mut arr.values, order, arr.width, &mut s.reals);
        }
        if let Some(k) = self.kind.as_mut() {
            gather(k, order, &mut s.kinds);
        }
        gather(&mut self.id, order, &mut s.ids);
    }

    /// Bytes of particle state per particle, counting only the arrays this run allocated.
    pub fn bytes_per_particle(&self) -> usize {
        let n = self.len().max(1);
        let mut bytes = 0usize;
        let mut count = |len: usize, size: usize| bytes += len * size;
        let vs = std::mem::size_of::<V>();
        count(self.x.len(), vs);
        count(self.v.len(), vs);
        count(self.a.len(), vs);
        for arr in [
            &self.m,
            &self.h,
            &self.rho,
            &self.omega,
            &self.divv,
            &self.curlv,
            &self.p,
            &self.cs,
            &self.vsig,
        ] {
            count(arr.len(), 8);
        }
        for arr in [
            &self.u,
            &self.du,
            &self.alpha,
            &self.divv_prev,
            &self.divv_rate,
            &self.dt_next,
        ]
        .into_iter()
        .flatten()
        {
            count(arr.len(), 8);
        }
        for arr in &self.arrays.list {
            count(arr.values.len(), 8);
        }
        if let Some(k) = &self.kind {
            count(k.len(), 1);
        }
        count(self.id.len(), 4);
        bytes / n
    }
}

/// One array a physics module owns: `width` reals per particle, particle-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ModuleArray {
    /// Its name in snapshots (`/PartType0/NAME`) and renders.
    pub name: String,
    pub width: usize,
    pub values: Vec<f64>,
}

/// Where a module's array is among [`ModuleArrays`]: fixed once registered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ArrayId(usize);

/// The registry of the modules' per-particle arrays: only the physics a run enables allocates
/// any, and the core reorders, stores and restores them without knowing what they mean.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModuleArrays {
    list: Vec<ModuleArray>,
}

impl ModuleArrays {
    /// Registers `name` with `width` zeros per particle for `n` particles. Names are unique: a
    /// second registration of one is an error (two modules would share state by accident).
    pub fn add(&mut self, name: &str, width: usize, n: usize) -> Result<ArrayId, String> {
        if self.find(name).is_some() {
            return Err(format!("two physics modules register the array {name}"));
        }
        if width == 0 {
            return Err(format!(
                "the array {name} needs at least one value per particle"
            ));
        }
        self.list.push(ModuleArray {
            name: name.to_string(),
            width,
            values: vec![0.0; n * width],
        });
        Ok(ArrayId(self.list.len() - 1))
    }

    /// Adds an array read back from storage (a snapshot), whole.
    pub fn push(&mut self, array: ModuleArray) -> ArrayId {
        self.list.push(array);
        ArrayId(self.list.len() - 1)
    }

    pub fn find(&self, name: &str) -> Option<ArrayId> {
        self.list.iter().position(|a| a.name == name).map(ArrayId)
    }

    #[inline(always)]
    pub fn get(&self, id: ArrayId) -> &[f64] {
        &self.list[id.0].values
    }

    #[inline(always)]
    pub fn get_mut(&mut self, id: ArrayId) -> &mut [f64] {
        &mut self.list[id.0].values
    }

    /// Two different arrays, the first mutable.
    pub fn get_mut_and(&mut self, id: ArrayId, other: ArrayId) -> (&mut [f64], &[f64]) {
        assert_ne!(id, other, "an array cannot be lent twice");
        if id.0 < other.0 {
            let (a, b) = self.list.split_at_mut(other.0);
            (&mut a[id.0].values, &b[0].values)
        } else {
            let (a, b) = self.list.split_at_mut(id.0);
            (&mut b[0].values, &a[other.0].values)
        }
    }

    /// The `width` values of particle `i`.
    #[inline(always)]
    pub fn row(&self, id: ArrayId, i: usize) -> &[f64] {
        let a = &self.list[id.0];
        &a.values[i * a.width..(i + 1) * a.width]
    }

    pub fn width(&self, id: ArrayId) -> usize {
        self.list[id.0].width
    }

    /// Lends an array's values out (to be written while the particles are read elsewhere);
    /// [`ModuleArrays::put_back`] returns them.
    pub fn take(&mut self, id: ArrayId) -> Vec<f64> {
        std::mem::take(&mut self.list[id.0].values)
    }

    pub fn put_back(&mut self, id: ArrayId, values: Vec<f64>) {
        self.list[id.0].values = values;
    }

    pub fn iter(&self) -> impl Iterator<Item = &ModuleArray> {
        self.list.iter()
    }

    /// `stored`'s arrays in this registry's order (so that its ids stay valid), checked to be the
    /// same set with the same widths and `n` particles each.
    pub fn matched(&self, stored: ModuleArrays, n: usize) -> Result<ModuleArrays, String> {
        let mut stored = stored.list;
        if let Some(extra) = stored.iter().find(|s| self.find(&s.name).is_none()) {
            return Err(format!(
                "the stored state has the array {} but the scene's physics do not use it",
                extra.name
            ));
        }
        let mut list = Vec::with_capacity(self.list.len());
        for want in &self.list {
            let k = stored
                .iter()
                .position(|s| s.name == want.name)
                .ok_or_else(|| {
                    format!(
                        "the scene's physics need the array {}, which the stored state lacks",
                        want.name
                    )
                })?;
            let have = stored.swap_remove(k);
            if have.width != want.width || have.values.len() != n * have.width {
                return Err(format!(
                    "the stored array {} has {} values per particle ({} in all for {n} \
                     particles); the scene's physics use {}",
                    have.name,
                    have.width,
                    have.values.len(),
                    want.width
                ));
            }
            list.push(have);
        }
        Ok(ModuleArrays { list })
    }
}
