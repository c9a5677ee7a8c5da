//! The dual walk's Newtonian pairs between two leaves a tile at a time: every particle of one
//! leaf against up to [`TILE`] of the other, whose positions, masses and pulls stay in AVX-512
//! registers while the first leaf's particles pass by, and 1/r from the processor's reciprocal
//! square root refined by one third-order step (to 10⁻¹², far below the tree's own error;
//! one value serves both particles of a pair, so momentum is still conserved to rounding). This is
//! the walk's hottest loop: against the particle-by-particle loop ([`super::lanes`], kept for
//! processors without AVX-512 and for a leaf's own pairs) it loads and stores the other leaf's
//! sums once per tile instead of once per particle, and needs no division or square root.
//!
//! The pairs within a kernel the tile leaves out and lists ([`Near`]); [`soften`] then gives
//! their softened terms eight at a time, from the kernel's polynomials on unit intervals of q
//! (no table to gather from), so that the walk only adds them up.

use super::softening::{PIECES, Pieces, Softening};

/// The most particles of the second leaf one tile holds (two registers of eight).
pub(super) const TILE: usize = 16;

/// One leaf's side of a tile: positions (x, y, z apart), masses and smoothing lengths, and the
/// sums its pulls are added to (per unit G: pull x, y, z and ψ's share, −m/r per pair).
pub(super) struct Side<'a> {
    pub x: [&'a [f64]; 3],
    pub m: &'a [f64],
    pub h: &'a [f64],
    pub sums: [&'a mut [f64]; 4],
}

/// The most pairs within a kernel one tile finds.
pub(super) const NEAR: usize = TILE * TILE;

/// The pairs within a kernel (r < R max(h_i, h_j)) that a tile left out, in the order of the
/// first side's particles, and then ([`soften`]) their softened terms. The arrays run past
/// [`NEAR`] because the tile stores whole registers.
pub(super) struct Near {
    pub len: usize,
    /// Each pair's particle on the first side and on the second (places in the sides' arrays).
    pub i: [u32; NEAR + 16],
    pub j: [u32; NEAR + 16],
    /// r and 1/r of each pair (at r = 0, 1/r = 1).
    pub r: [f64; NEAR + 8],
    pub rinv: [f64; NEAR + 8],
    /// After [`soften`]: the pair's terms per unit G and per unit mass of the other particle,
    /// as [`super::walk::softened_terms`] gives them (the pull on i is −m_j k (x_i − x_j), its
    /// potential m_j p).
    pub k: [f64; NEAR + 8],
    pub p: [f64; NEAR + 8],
}

impl Near {
    pub fn new() -> Box<Near> {
        Box::new(Near {
            len: 0,
            i: [0; NEAR + 16],
            j: [0; NEAR + 16],
            r: [0.0; NEAR + 8],
            rinv: [0.0; NEAR + 8],
            k: [0.0; NEAR + 8],
            p: [0.0; NEAR + 8],
        })
    }
}

/// One side's smoothing lengths as the softened pair reads them: 1/h and ζ/Ω.
pub(super) struct Kernels<'a> {
    pub hinv: &'a [f64],
    pub zeta: &'a [f64],
}

impl Side<'_> {
    fn check(&self) {
        let n = self.m.len();
        assert!(self.x.iter().all(|c| c.len() == n) && self.h.len() == n);
        assert!(self.sums.iter().all(|c| c.len() == n));
    }
}

/// Whether this processor runs [`mutual_tile`].
#[inline]
pub(super) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The Newtonian pairs between every particle of `a` and those of `b` (at most [`TILE`] each),
/// or among `a`'s own when `b` is None, each pair once for both. With `near`, the pairs within
/// a kernel (r < `radius` · max(h_i, h_j)) are left out and listed there ([`Near`], emptied
/// first) for the softened pair; without it the caller knows that no pair is within a kernel.
/// A particle's own kernel (its potential at its centre) is the caller's.
///
/// Panics where [`available`] is false, where the sides' arrays differ in length, or where
/// `a`'s own pairs are asked for without `near`.
pub(super) fn mutual_tile(a: Side, b: Option<Side>, radius: f64, near: Option<&mut Near>) {
    a.check();
    let nb = b.as_ref().map_or(a.m.len(), |b| {
        b.check();
        b.m.len()
    });
    assert!(a.m.len() <= TILE && nb <= TILE);
    assert!(
        b.is_some() || near.is_some(),
        "a leaf's own pairs are all near"
    );
    assert!(available(), "the tile loop needs AVX-512");
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the features were detected above and the lengths asserted.
    unsafe {
        match (nb > 8, near.is_some(), b.is_some()) {
            (true, true, true) => tile_avx512::<2, true, false>(a, b, radius, near),
            (false, true, true) => tile_avx512::<1, true, false>(a, b, radius, near),
            (true, false, _) => tile_avx512::<2, false, false>(a, b, radius, None),
            (false, false, _) => tile_avx512::<1, false, false>(a, b, radius, None),
            (true, true, false) => tile_avx512::<2, true, true>(a, None, radius, near),
            (false, true, false) => tile_avx512::<1, true, true>(a, None, radius, near),
        }
    }
}

/// [`mutual_tile`] with `C` registers of eight for `b`, the kernel test where `CHECK` (then
/// `near` is given), and `a`'s own pairs where `OWN` (then `b` is None).
///
/// # Safety
/// The processor must have AVX-512F, AVX2 and FMA; the sides' arrays as [`mutual_tile`] asserts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn tile_avx512<const C: usize, const CHECK: bool, const OWN: bool>(
    a: Side,
    b: Option<Side>,
    radius: f64,
    mut near: Option<&mut Near>,
) {
    use std::arch::x86_64::*;
    // The second side's arrays (a's again for its own pairs). Sums go through pointers, as a's
    // and b's are then the same: a's are written particle by particle, b's once at the end.
    let [sx, sy, sz, sp] = a.sums.map(|s| s.as_mut_ptr());
    let (b_x, b_m, b_h, b_sums) = match b {
        Some(b) => (b.x, b.m, b.h, b.sums.map(|s| s.as_mut_ptr())),
        None => (a.x, a.m, a.h, [sx, sy, sz, sp]),
    };
    let nb = b_m.len();
    let lanes = |n: usize| ((1u32 << n.min(8)) - 1) as __mmask8;
    let masks: [__mmask8; C] = std::array::from_fn(|c| lanes(nb.saturating_sub(8 * c)));
    // SAFETY (for every load and store of b's arrays below): masked lanes are not accessed, the
    // others lie below nb.
    let load = |p: &[f64], c: usize| unsafe {
        _mm512_maskz_loadu_pd(masks[c], p.as_ptr().wrapping_add(8 * c))
    };
    let zero = _mm512_setzero_pd();
    let (one, half, three_eighths) = (
        _mm512_set1_pd(1.0),
        _mm512_set1_pd(0.5),
        _mm512_set1_pd(0.375),
    );
    let bx: [[__m512d; 3]; C] = std::array::from_fn(|c| std::array::from_fn(|d| load(b_x[d], c)));
    let bm: [__m512d; C] = std::array::from_fn(|c| load(b_m, c));
    let radius2 = _mm512_set1_pd(radius * radius);
    let bh2: [__m512d; C] = std::array::from_fn(|c| {
        let h = load(b_h, c);
        _mm512_mul_pd(radius2, _mm512_mul_pd(h, h))
    });
    let mut acc = [[zero; 4]; C];
    // The places of b's particles, for the list of pairs within a kernel.
    let places: [__m512i; C] = std::array::from_fn(|c| {
        _mm512_add_epi32(
            _mm512_set1_epi32(8 * c as i32),
            _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 0, 0, 0, 0, 0, 0, 0, 0),
        )
    });
    if let Some(near) = near.as_mut() {
        near.len = 0;
    }
    for i in 0..a.m.len() {
        let (xi, yi, zi) = (
            _mm512_set1_pd(a.x[0][i]),
            _mm512_set1_pd(a.x[1][i]),
            _mm512_set1_pd(a.x[2][i]),
        );
        let mi = _mm512_set1_pd(a.m[i]);
        let hi2 = _mm512_set1_pd(radius * radius * a.h[i] * a.h[i]);
        let mut own = [zero; 4];
        for c in 0..C {
            let dx = _mm512_sub_pd(xi, bx[c][0]);
            let dy = _mm512_sub_pd(yi, bx[c][1]);
            let dz = _mm512_sub_pd(zi, bx[c][2]);
            let r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
            // k: the lanes of Newtonian pairs; keep: those whose 1/r is computed (the pairs
            // within a kernel too, for the softened pair, unless at r = 0). Among a's own
            // particles, each pair once: the lanes past i.
            let mut lanes_here = masks[c];
            if OWN {
                let below = (i + 1).saturating_sub(8 * c).min(8);
                lanes_here &= !(((1u32 << below) - 1) as __mmask8);
            }
            let (mut k, mut keep, mut within) = (lanes_here, lanes_here, 0);
            if CHECK {
                let reach2 = _mm512_max_pd(hi2, bh2[c]);
                let beyond = _mm512_mask_cmp_pd_mask::<_CMP_GE_OQ>(k, r2, reach2);
                within = k & !beyond;
                keep = _mm512_mask_cmp_pd_mask::<_CMP_NEQ_UQ>(k, r2, zero);
                k = beyond;
            }
            // Lanes left out get r² = 1 and no mass (no infinities from coincident points).
            let r2_kept = _mm512_mask_blend_pd(keep, one, r2);
            // 1/r = y (1 − e)^(−½) with y the 14-bit estimate and e = 1 − r² y² (|e| < 2⁻¹³):
            // the series to e² leaves 5e³/16 < 10⁻¹² (one step of third order in place of two
            // Newton steps, two operations fewer).
            let y = _mm512_rsqrt14_pd(r2_kept);
            let e = _mm512_fnmadd_pd(r2_kept, _mm512_mul_pd(y, y), one);
            let series = _mm512_mul_pd(e, _mm512_fmadd_pd(e, three_eighths, half));
            let rinv = _mm512_fmadd_pd(y, series, y);
            if CHECK
                && within != 0
                && let Some(near) = near.as_mut()
            {
                // The pairs within a kernel packed to the list's end (r = 0 where the points
                // coincide), whole registers stored (the arrays' slack takes the rest):
                // compressing in registers, as storing compressed is slow on some processors.
                let n = near.len;
                let r = _mm512_mul_pd(r2, rinv);
                // SAFETY: n ≤ NEAR − popcount(within), and the arrays hold 16 (or 8) more.
                unsafe {
                    let pack = |v| _mm512_maskz_compress_pd(within, v);
                    _mm512_storeu_pd(near.r.as_mut_ptr().add(n), pack(r));
                    _mm512_storeu_pd(near.rinv.as_mut_ptr().add(n), pack(rinv));
                    let j = _mm512_maskz_compress_epi32(within as u16, places[c]);
                    _mm512_storeu_si512(near.j.as_mut_ptr().add(n).cast(), j);
                    let me = _mm512_set1_epi32(i as i32);
                    _mm512_storeu_si512(near.i.as_mut_ptr().add(n).cast(), me);
                }
                near.len = n + within.count_ones() as usize;
            }
            let rinv2 = _mm512_mul_pd(rinv, rinv);
            let mr = _mm512_maskz_mul_pd(k, bm[c], rinv);
            let nr = _mm512_maskz_mul_pd(k, mi, rinv);
            let (mr3, nr3) = (_mm512_mul_pd(mr, rinv2), _mm512_mul_pd(nr, rinv2));
            own[0] = _mm512_fnmadd_pd(dx, mr3, own[0]);
            own[1] = _mm512_fnmadd_pd(dy, mr3, own[1]);
            own[2] = _mm512_fnmadd_pd(dz, mr3, own[2]);
            own[3] = _mm512_sub_pd(own[3], mr);
            let t = &mut acc[c];
            t[0] = _mm512_fmadd_pd(dx, nr3, t[0]);
            t[1] = _mm512_fmadd_pd(dy, nr3, t[1]);
            t[2] = _mm512_fmadd_pd(dz, nr3, t[2]);
            t[3] = _mm512_sub_pd(t[3], nr);
        }
        // The four sums of eight lanes at once: halves, pairs, then the two 128-bit halves.
        let half_sum =
            |v: __m512d| _mm256_add_pd(_mm512_castpd512_pd256(v), _mm512_extractf64x4_pd::<1>(v));
        let (x4, y4, z4, p4) = (
            half_sum(own[0]),
            half_sum(own[1]),
            half_sum(own[2]),
            half_sum(own[3]),
        );
        let (u, v) = (_mm256_hadd_pd(x4, y4), _mm256_hadd_pd(z4, p4));
        let total = _mm256_add_pd(
            _mm256_permute2f128_pd::<0x20>(u, v),
            _mm256_permute2f128_pd::<0x31>(u, v),
        );
        let mut s = [0.0; 4];
        // SAFETY: s holds four f64.
        unsafe { _mm256_storeu_pd(s.as_mut_ptr(), total) };
        // SAFETY: i < a's length; nothing else refers to a's sums while the pointers are used.
        unsafe {
            *sx.add(i) += s[0];
            *sy.add(i) += s[1];
            *sz.add(i) += s[2];
            *sp.add(i) += s[3];
        }
    }
    for (c, t) in acc.iter().enumerate() {
        for (&sum, v) in b_sums.iter().zip(t) {
            let p = sum.wrapping_add(8 * c);
            // SAFETY: as the loads above; b's sums (or a's) are exclusive borrows.
            unsafe {
                let old = _mm512_maskz_loadu_pd(masks[c], p);
                _mm512_mask_storeu_pd(p, masks[c], _mm512_add_pd(old, *v));
            }
        }
    }
}

/// The softened terms of the pairs in `near` ([`Near::k`], [`Near::p`]), eight at a time: m, ψ
/// and the kernel's slope f' of both particles' kernels from the kernel's polynomials on unit
/// intervals of q ([`Pieces`], each lane's interval picked by permuting registers), Newtonian
/// beyond each support, with the grad-h terms. `norm`: the kernel's σ in 3D.
///
/// Panics where [`available`] is false or a pair's place lies outside its side's arrays.
pub(super) fn soften(near: &mut Near, a: Kernels, b: Kernels, table: &Softening, norm: f64) {
    assert!(near.len <= NEAR && a.hinv.len() == a.zeta.len() && b.hinv.len() == b.zeta.len());
    let n = near.len;
    assert!(near.i[..n].iter().all(|&i| (i as usize) < a.hinv.len()));
    assert!(near.j[..n].iter().all(|&j| (j as usize) < b.hinv.len()));
    assert!(available(), "the tile loop needs AVX-512");
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the features were detected above and the places checked.
    unsafe {
        soften_avx512(near, a, b, table.pieces(), norm)
    }
}

/// [`soften`] in AVX-512 lanes.
///
/// # Safety
/// The processor must have AVX-512F, AVX2 and FMA; the places as [`soften`] asserts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn soften_avx512(near: &mut Near, a: Kernels, b: Kernels, pieces: &Pieces, norm: f64) {
    use std::arch::x86_64::*;
    let (one, half) = (_mm512_set1_pd(1.0), _mm512_set1_pd(0.5));
    let norm = _mm512_set1_pd(norm);
    for from in (0..near.len).step_by(8) {
        let lanes = ((1u32 << (near.len - from).min(8)) - 1) as __mmask8;
        // SAFETY: the lists hold 8 (16) values past `from`; the places were checked, and lanes
        // past the list's end read nothing (r = 0 there).
        unsafe {
            let ia = _mm256_loadu_si256(near.i.as_ptr().add(from).cast());
            let jb = _mm256_loadu_si256(near.j.as_ptr().add(from).cast());
            // Lanes past the list's end: h = 1, away from any place.
            let gather =
                |idx, p: &[f64]| _mm512_mask_i32gather_pd::<8>(one, lanes, idx, p.as_ptr());
            let r = _mm512_maskz_loadu_pd(lanes, near.r.as_ptr().add(from));
            let rinv = _mm512_mask_loadu_pd(one, lanes, near.rinv.as_ptr().add(from));
            let (hia, hib) = (gather(ia, a.hinv), gather(jb, b.hinv));
            let (za, zb) = (gather(ia, a.zeta), gather(jb, b.zeta));
            let (wa, wb) = (_mm512_mul_pd(norm, za), _mm512_mul_pd(norm, zb));
            let (ma, pa, fa) = kernel_side(pieces, _mm512_mul_pd(r, hia), hia, wa, rinv);
            let (mb, pb, fb) = kernel_side(pieces, _mm512_mul_pd(r, hib), hib, wb, rinv);
            // radial = ½(m_a + m_b)/r² + ½(ζ_a F_a + ζ_b F_b); k = radial/r.
            let newton = _mm512_mul_pd(_mm512_add_pd(ma, mb), _mm512_mul_pd(rinv, rinv));
            let radial = _mm512_mul_pd(half, _mm512_add_pd(newton, _mm512_add_pd(fa, fb)));
            let k = _mm512_mul_pd(radial, rinv);
            let p = _mm512_mul_pd(_mm512_set1_pd(-0.5), _mm512_add_pd(pa, pb));
            _mm512_storeu_pd(near.k.as_mut_ptr().add(from), k);
            _mm512_storeu_pd(near.p.as_mut_ptr().add(from), p);
        }
    }
}

/// One side of a softened pair in lanes: m, ψ/h and σζ f'/h⁴ at q = r/h (`weight` = σζ).
///
/// # Safety
/// The processor must have AVX-512F, AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
#[inline]
unsafe fn kernel_side(
    pieces: &Pieces,
    q: std::arch::x86_64::__m512d,
    hinv: std::arch::x86_64::__m512d,
    weight: std::arch::x86_64::__m512d,
    rinv: std::arch::x86_64::__m512d,
) -> (
    std::arch::x86_64::__m512d,
    std::arch::x86_64::__m512d,
    std::arch::x86_64::__m512d,
) {
    use std::arch::x86_64::*;
    let one = _mm512_set1_pd(1.0);
    let whole = _mm512_min_pd(
        _mm512_roundscale_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(q),
        _mm512_set1_pd(pieces.last as f64),
    );
    let piece = _mm512_cvtepi32_epi64(_mm512_cvttpd_epi32(whole));
    let u = _mm512_fmsub_pd(_mm512_set1_pd(2.0), _mm512_sub_pd(q, whole), one);
    // Σ c_n uⁿ with each lane's interval's coefficients.
    let poly = |c: &[[f64; PIECES]]| {
        // SAFETY: each row holds PIECES = 8 values.
        let at = |n: usize| unsafe { _mm512_permutexvar_pd(piece, _mm512_loadu_pd(c[n].as_ptr())) };
        let mut acc = at(c.len() - 1);
        for n in (0..c.len() - 1).rev() {
            acc = _mm512_fmadd_pd(acc, u, at(n));
        }
        acc
    };
    let first = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(q, one);
    let q3 = _mm512_mul_pd(_mm512_mul_pd(q, q), q);
    let m = _mm512_mul_pd(poly(&pieces.mass), _mm512_mask_blend_pd(first, one, q3));
    // ψ/h: B/h on the first interval, (qψ)/r beyond it.
    let psi = _mm512_mul_pd(
        poly(&pieces.potential),
        _mm512_mask_blend_pd(first, rinv, hinv),
    );
    let h2 = _mm512_mul_pd(hinv, hinv);
    let scale = _mm512_mul_pd(weight, _mm512_mul_pd(h2, h2));
    let slope = _mm512_mul_pd(
        _mm512_mul_pd(poly(&pieces.slope), scale),
        _mm512_mask_blend_pd(first, one, q),
    );
    (m, psi, slope)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity::lanes::mutual_newtonian;
    use crate::gravity::lanes::tests::scatter;
    use crate::gravity::walk::{Body, softened_terms};
    use glam::DVec3;
    use phasma_render::{CubicM4, KernelShape, QuinticM6, WendlandC4};

    /// The tile against the particle-by-particle loop (exact square roots and divisions) for
    /// every size of the second leaf, with and without the kernel test: the same pairs left
    /// out, sums to the tile's 1/r.
    #[test]
    fn a_tile_gives_the_particle_loops_sums() {
        if !available() {
            return;
        }
        let (na, nb) = (TILE - 3, TILE);
        let n = na + nb;
        let (x, y, z) = (scatter(n, 5), scatter(n, 6), scatter(n, 7));
        let m: Vec<f64> = scatter(n, 8).iter().map(|v| 1.0 + 0.5 * v).collect();
        let h: Vec<f64> = scatter(n, 9).iter().map(|v| 0.08 + 0.05 * v).collect();
        let radius = 2.0;
        for len in 1..=nb {
            for check in [true, false] {
                let b = na..na + len;
                let mut tile = vec![vec![0.0; n]; 4];
                let mut near = Near::new();
                {
                    let [tx, ty, tz, tp] = &mut tile[..] else {
                        unreachable!()
                    };
                    let (ax, bx) = tx.split_at_mut(na);
                    let (ay, by) = ty.split_at_mut(na);
                    let (az, bz) = tz.split_at_mut(na);
                    let (ap, bp) = tp.split_at_mut(na);
                    mutual_tile(
                        Side {
                            x: [&x[..na], &y[..na], &z[..na]],
                            m: &m[..na],
                            h: &h[..na],
                            sums: [ax, ay, az, ap],
                        },
                        Some(Side {
                            x: [&x[b.clone()], &y[b.clone()], &z[b.clone()]],
                            m: &m[b.clone()],
                            h: &h[b.clone()],
                            sums: [
                                &mut bx[..len],
                                &mut by[..len],
                                &mut bz[..len],
                                &mut bp[..len],
                            ],
                        }),
                        radius,
                        check.then_some(&mut *near),
                    );
                }
                let mut want = vec![vec![0.0; n]; 4];
                let mut marked = 0;
                let mut listed = 0..0;
                for i in 0..na {
                    let [wx, wy, wz, wp] = &mut want[..] else {
                        unreachable!()
                    };
                    // With no kernel test, no pair is within reach (h → 0).
                    let hb = if check {
                        h[b.clone()].to_vec()
                    } else {
                        vec![0.0; len]
                    };
                    let reach = if check { radius * h[i] } else { 0.0 };
                    let (a, p, mask) = mutual_newtonian(
                        DVec3::new(x[i], y[i], z[i]),
                        m[i],
                        reach,
                        radius,
                        [&x[b.clone()], &y[b.clone()], &z[b.clone()]],
                        &m[b.clone()],
                        &hb,
                        [
                            &mut wx[b.clone()],
                            &mut wy[b.clone()],
                            &mut wz[b.clone()],
                            &mut wp[b.clone()],
                        ],
                    );
                    wx[i] += a.x;
                    wy[i] += a.y;
                    wz[i] += a.z;
                    wp[i] += p;
                    if check {
                        // The list holds i's pairs within a kernel next, in b's order.
                        listed = listed.end..listed.end + mask.count_ones() as usize;
                        let js = (0..len).filter(|j| mask >> j & 1 == 1);
                        for (l, j) in listed.clone().zip(js) {
                            assert_eq!((near.i[l], near.j[l]), (i as u32, j as u32), "{len}");
                            let d = [x[i] - x[na + j], y[i] - y[na + j], z[i] - z[na + j]];
                            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                            assert!((near.r[l] / r - 1.0).abs() < 1e-12, "{i} {j}");
                            assert!((near.rinv[l] * r - 1.0).abs() < 1e-12, "{i} {j}");
                        }
                        marked += mask.count_ones();
                    }
                }
                // The tile's 1/r (within 10⁻¹²) and rounding apart: 3·10⁻¹² of the component's
                // largest sum.
                for (t, w) in tile.iter().zip(&want) {
                    let scale = w.iter().fold(0.0f64, |s, w| s.max(w.abs()));
                    for (t, w) in t.iter().zip(w) {
                        assert!((t - w).abs() <= 3e-12 * scale, "{len} {check}: {t} {w}");
                    }
                }
                if check {
                    assert_eq!(near.len, listed.end, "{len}");
                }
                if check && len == nb {
                    assert!(marked > 0 && marked < (na * nb) as u32, "{marked}");
                }
            }
        }
    }

    /// A leaf's own tile against the particle-by-particle loop over the pairs j > i, for every
    /// size of leaf: each pair once, the same pairs listed as within a kernel, sums as
    /// [`a_tile_gives_the_particle_loops_sums`] has them.
    #[test]
    fn a_leafs_own_tile_gives_the_particle_loops_sums() {
        if !available() {
            return;
        }
        let n = TILE;
        let (x, y, z) = (scatter(n, 15), scatter(n, 16), scatter(n, 17));
        let m: Vec<f64> = scatter(n, 18).iter().map(|v| 1.0 + 0.5 * v).collect();
        let h: Vec<f64> = scatter(n, 19).iter().map(|v| 0.08 + 0.05 * v).collect();
        let radius = 2.0;
        let mut near = Near::new();
        for len in 1..=n {
            let mut tile = vec![vec![0.0; len]; 4];
            {
                let [tx, ty, tz, tp] = &mut tile[..] else {
                    unreachable!()
                };
                let a = Side {
                    x: [&x[..len], &y[..len], &z[..len]],
                    m: &m[..len],
                    h: &h[..len],
                    sums: [tx, ty, tz, tp],
                };
                mutual_tile(a, None, radius, Some(&mut near));
            }
            let mut want = vec![vec![0.0; len]; 4];
            let mut listed = 0;
            for i in 0..len {
                let theirs = i + 1..len;
                let [wx, wy, wz, wp] = &mut want[..] else {
                    unreachable!()
                };
                let (a, p, mask) = mutual_newtonian(
                    DVec3::new(x[i], y[i], z[i]),
                    m[i],
                    radius * h[i],
                    radius,
                    [&x[theirs.clone()], &y[theirs.clone()], &z[theirs.clone()]],
                    &m[theirs.clone()],
                    &h[theirs.clone()],
                    [
                        &mut wx[theirs.clone()],
                        &mut wy[theirs.clone()],
                        &mut wz[theirs.clone()],
                        &mut wp[theirs.clone()],
                    ],
                );
                wx[i] += a.x;
                wy[i] += a.y;
                wz[i] += a.z;
                wp[i] += p;
                for j in theirs.filter(|j| mask >> (j - i - 1) & 1 == 1) {
                    assert_eq!((near.i[listed], near.j[listed]), (i as u32, j as u32));
                    listed += 1;
                }
            }
            assert_eq!(near.len, listed, "{len}");
            if len == n {
                assert!(listed > 0 && listed < n * (n - 1) / 2, "{listed}");
            }
            for (t, w) in tile.iter().zip(&want) {
                let scale = w.iter().fold(1e-300f64, |s, w| s.max(w.abs()));
                for (t, w) in t.iter().zip(w) {
                    assert!((t - w).abs() <= 3e-12 * scale, "{len}: {t} {w}");
                }
            }
        }
    }

    /// The softened terms in lanes against the particle-by-particle ones
    /// ([`softened_terms`]), for pairs inside both kernels, inside one, beyond both (as when
    /// the larger kernel decides), at r = 0, and for each kernel shape: the same to 10⁻⁹ of
    /// 1/r³ + 1/h³ and of 1/r + |p| (the pair's table of m and ψ is within 10⁻¹⁰ of the exact
    /// values, the lanes' polynomials are exact to rounding).
    fn lanes_soften_as_the_pair_does<K: KernelShape>() {
        let tolerance = 1e-9;
        let table = Softening::of::<K>();
        let n = 11;
        let h: Vec<f64> = scatter(n, 3).iter().map(|v| 0.05 + 0.1 * v.abs()).collect();
        let zeta: Vec<f64> = scatter(n, 4).iter().map(|v| 0.3 * v).collect();
        let hinv: Vec<f64> = h.iter().map(|h| 1.0 / h).collect();
        let mut near = Near::new();
        let mut want = vec![];
        for i in 0..n {
            for j in 0..n {
                // r from 0 to 1.2 R max(h): every case of the two supports.
                let r = 1.2 * K::RADIUS * h[i].max(h[j]) * ((i * n + j) % 17) as f64 / 16.0;
                let body = |k: usize, x: f64| Body {
                    x: DVec3::new(x, 0.0, 0.0),
                    h: h[k],
                    hinv: hinv[k],
                    zeta: zeta[k],
                };
                want.push((softened_terms::<K>(&table, &body(i, r), &body(j, 0.0)), r));
                let l = near.len;
                near.i[l] = i as u32;
                near.j[l] = j as u32;
                near.r[l] = r;
                near.rinv[l] = if r > 0.0 { 1.0 / r } else { 1.0 };
                near.len += 1;
            }
        }
        let kernels = || Kernels {
            hinv: &hinv,
            zeta: &zeta,
        };
        soften(&mut near, kernels(), kernels(), &table, K::NORM[2]);
        for (l, &((k, p), r)) in want.iter().enumerate() {
            let (sk, sp) = if r > 0.0 {
                (r.powi(-3), 1.0 / r)
            } else {
                (0.0, 1.0)
            };
            let tol = tolerance * (sk + hinv[near.i[l] as usize].powi(3));
            assert!(
                (near.k[l] - k).abs() <= tol,
                "{l}: k {} against {k}",
                near.k[l]
            );
            assert!(
                (near.p[l] - p).abs() <= tolerance * (sp + p.abs()),
                "{l}: p"
            );
        }
    }

    #[test]
    fn lanes_soften_pairs_as_the_pair_loop_does() {
        if !available() {
            return;
        }
        lanes_soften_as_the_pair_does::<CubicM4>();
        lanes_soften_as_the_pair_does::<QuinticM6>();
        lanes_soften_as_the_pair_does::<WendlandC4>();
    }
}
