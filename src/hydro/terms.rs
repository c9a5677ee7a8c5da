//! What a physics module adds to the force pass's pair loop, compiled into it.
//!
//! The force pass is generic over a [`PairTerms`] type: for every particle it starts the terms'
//! sums, adds each interacting neighbour to them with the pair's kernel gradients and separation
//! already at hand, and finishes them (writing the module's own rates, adding to the
//! acceleration and du/dt). [`NoTerms`] is the hydro alone: its methods are empty and inlined,
//! so the hydro-only loop compiles to what it was before modules existed. One-fluid dust
//! implements it (`dust::one_fluid::OneFluidPass`); two modules' terms combine as a pair
//! `(A, B)`, each summed over the same neighbours. Which terms a run uses is chosen once per pass
//! (`integrate/evaluate.rs`, `forces`), so there is no dynamic dispatch inside the loop.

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
