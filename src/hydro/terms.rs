//! What a physics module adds to the density pass's and the force pass's pair loops, compiled
//! into them.
//!
//! The force pass is generic over a [`PairTerms`] type: for every particle it starts the terms'
//! sums, adds each interacting neighbour to them with the pair's kernel gradients and separation
//! already at hand, and finishes them (writing the module's own rates, adding to the
//! acceleration and du/dt). [`NoTerms`] is the hydro alone: its methods are empty and inlined,
//! so the hydro-only loop compiles to what it was before modules existed. One-fluid dust
//! implements it (`dust::one_fluid::OneFluidPass`); two modules' terms combine as a pair
//! `(A, B)`, each summed over the same neighbours. Which terms a run uses is chosen once per pass
//! (`integrate/evaluate.rs`, `forces`), so there is no dynamic dispatch inside the loop.
//!
//! The density pass is generic over a [`DensityTerms`] type in the same way: once a particle's h
//! has converged, each neighbour within its kernel support is added to the terms' sums with the
//! kernel at that h, and the terms finish the particle (the gradients a module needs of its own
//! fields, ∇·B for MHD, the softening's grad-h term ζ for self-gravity). [`NoTerms`] skips the
//! loop entirely (`DensityTerms::ACTIVE` is false), so the hydro-only pass is unchanged.

use crate::dim::Vector;
use crate::hydro::force::Neighbour;

/// One interacting pair as the force loop sees it: particle `i` and neighbour `j`.
pub struct Pair<'a, V: Vector> {
    pub i: usize,
    pub j: usize,
    /// x_i − x_j (the periodic image applied) and its length's inverse.
    pub dx: V,
    pub rinv: f64,
    /// The kernel gradients F_ij(h_i) and F_ij(h_j) (∂W/∂r, ≤ 0).
    pub fa: f64,
    pub fb: f64,
    /// (v_i − v_j)·r̂_ij.
    pub proj: f64,
    /// The records of both particles.
    pub me: &'a Neighbour<V>,
    pub nb: &'a Neighbour<V>,
}

/// A module's terms in the force pass's pair loop.
pub trait PairTerms: Sync {
    /// The conductivity's signal speed is |v_ab·r̂_ab| instead of √(|ΔP|/ρ̄) (self-gravity's
    /// terms ask for it); a constant, so the loop is compiled with one or the other.
    const CONDUCTIVITY_FROM_VELOCITY: bool = false;

    /// One particle's running sums over its neighbours.
    type Sums;

    /// Empty sums for a new particle.
    fn start(&self) -> Self::Sums;

    /// Adds one interacting neighbour.
    fn add<V: Vector>(&self, sums: &mut Self::Sums, pair: &Pair<'_, V>);

    /// After the neighbours: writes the module's rates of particle `i` and adds its part of the
    /// acceleration `acc` and of du/dt `dudt`. `divv` is ∇·v of the density pass (every
    /// particle's: a term that needs none reads nothing).
    ///
    /// # Safety
    /// The caller owns particle `i` in this pass (no other thread writes its entries).
    unsafe fn finish<V: Vector>(
        &self,
        sums: &Self::Sums,
        i: usize,
        me: &Neighbour<V>,
        divv: &[f64],
        acc: &mut V,
        dudt: &mut f64,
    );

    /// Particle `i` is fixed (a wall): its rates are zero.
    ///
    /// # Safety
    /// As for [`PairTerms::finish`].
    unsafe fn fixed(&self, i: usize);
}

/// The hydro alone.
pub struct NoTerms;

impl PairTerms for NoTerms {
    type Sums = ();

    #[inline(always)]
    fn start(&self) {}

    #[inline(always)]
    fn add<V: Vector>(&self, _: &mut (), _: &Pair<'_, V>) {}

    #[inline(always)]
    unsafe fn finish<V: Vector>(
        &self,
        _: &(),
        _: usize,
        _: &Neighbour<V>,
        _: &[f64],
        _: &mut V,
        _: &mut f64,
    ) {
    }

    #[inline(always)]
    unsafe fn fixed(&self, _: usize) {}
}

/// Two modules' terms over the same neighbours (finished in order: `A`, then `B`).
impl<A: PairTerms, B: PairTerms> PairTerms for (A, B) {
    const CONDUCTIVITY_FROM_VELOCITY: bool =
        A::CONDUCTIVITY_FROM_VELOCITY || B::CONDUCTIVITY_FROM_VELOCITY;
    type Sums = (A::Sums, B::Sums);

    #[inline(always)]
    fn start(&self) -> Self::Sums {
        (self.0.start(), self.1.start())
    }

    #[inline(always)]
    fn add<V: Vector>(&self, sums: &mut Self::Sums, pair: &Pair<'_, V>) {
        self.0.add(&mut sums.0, pair);
        self.1.add(&mut sums.1, pair);
    }

    #[inline(always)]
    unsafe fn finish<V: Vector>(
        &self,
        sums: &Self::Sums,
        i: usize,
        me: &Neighbour<V>,
        divv: &[f64],
        acc: &mut V,
        dudt: &mut f64,
    ) {
        // SAFETY: passed on from the caller.
        unsafe {
            self.0.finish(&sums.0, i, me, divv, acc, dudt);
            self.1.finish(&sums.1, i, me, divv, acc, dudt);
        }
    }

    #[inline(always)]
    unsafe fn fixed(&self, i: usize) {
        // SAFETY: passed on from the caller.
        unsafe {
            self.0.fixed(i);
            self.1.fixed(i);
        }
    }
}

/// One neighbour of the density pass: particle `i` at its converged smoothing length `h`, and
/// neighbour `j` within its support (`i` itself included, at r = 0).
pub struct DensityPair<V: Vector> {
    pub i: usize,
    pub j: usize,
    /// x_i − x_j (the periodic image applied) and its length.
    pub dx: V,
    pub r: f64,
    /// q = r/h.
    pub q: f64,
    pub h: f64,
    /// m_j.
    pub m: f64,
    /// The kernel W(r, h) and its gradient F = ∂W/∂r (≤ 0), normalised.
    pub w: f64,
    pub f: f64,
}

/// A module's terms in the density pass, added over the neighbours at the converged h.
pub trait DensityTerms: Sync {
    /// False only for [`NoTerms`]: the pass then has no loop for them at all.
    const ACTIVE: bool = true;

    /// One particle's running sums.
    type Sums: Default;

    /// Adds one neighbour.
    fn add<V: Vector>(&self, sums: &mut Self::Sums, pair: &DensityPair<V>);

    /// After the neighbours: writes the module's values of particle `i`, given its h, ρ and Ω.
    /// A particle alone in the domain (no neighbours at any h) is finished with empty sums.
    ///
    /// # Safety
    /// The caller owns particle `i` in this pass (no other thread writes its entries).
    unsafe fn finish(&self, sums: &Self::Sums, i: usize, h: f64, rho: f64, omega: f64);
}

impl DensityTerms for NoTerms {
    const ACTIVE: bool = false;
    type Sums = ();

    #[inline(always)]
    fn add<V: Vector>(&self, _: &mut (), _: &DensityPair<V>) {}

    #[inline(always)]
    unsafe fn finish(&self, _: &(), _: usize, _: f64, _: f64, _: f64) {}
}

/// Two modules' density terms over the same neighbours.
impl<A: DensityTerms, B: DensityTerms> DensityTerms for (A, B) {
    const ACTIVE: bool = A::ACTIVE || B::ACTIVE;
    type Sums = (A::Sums, B::Sums);

    #[inline(always)]
    fn add<V: Vector>(&self, sums: &mut Self::Sums, pair: &DensityPair<V>) {
        self.0.add(&mut sums.0, pair);
        self.1.add(&mut sums.1, pair);
    }

    #[inline(always)]
    unsafe fn finish(&self, sums: &Self::Sums, i: usize, h: f64, rho: f64, omega: f64) {
        // SAFETY: passed on from the caller.
        unsafe {
            self.0.finish(&sums.0, i, h, rho, omega);
            self.1.finish(&sums.1, i, h, rho, omega);
        }
    }
}
