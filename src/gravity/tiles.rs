//! The dual walk's Newtonian pairs between two leaves a tile at a time: every particle of one
//! leaf against up to [`TILE`] of the other, whose positions, masses and pulls stay in AVX-512
//! registers while the first leaf's particles pass by, and 1/r from the processor's reciprocal
//! square root refined by two Newton steps (to within a few units in the last place; one
//! value serves both particles of a pair, so momentum is still conserved to rounding). This is
//! the walk's hottest loop: against the particle-by-particle loop ([`super::lanes`], kept for
//! processors without AVX-512 and for a leaf's own pairs) it loads and stores the other leaf's
//! sums once per tile instead of once per particle, and needs no division or square root.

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

/// What a tile marks of the pairs within a kernel, for the softened pair: bit j of `inside[i]`,
/// and 1/r of those pairs at `rinv[i][j]` (other entries are left as they were; r = 0 gives
/// no useful 1/r).
pub(super) struct Marks<'a> {
    pub inside: &'a mut [u16],
    pub rinv: &'a mut [[f64; TILE]],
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

/// The Newtonian pairs between every particle of `a` and those of `b` (at most [`TILE`]), each
/// pair once for both. With `marks` (one entry per particle of `a`), the pairs within a kernel
/// (r < `radius` · max(h_i, h_j)) are left out and marked ([`Marks`]) for the softened pair;
/// without it the caller knows that no pair is within a kernel.
///
/// Panics where [`available`] is false, or where the sides' arrays differ in length.
pub(super) fn mutual_tile(a: Side, b: Side, radius: f64, marks: Option<Marks>) {
    a.check();
    b.check();
    let n = a.m.len();
    assert!(
        b.m.len() <= TILE
            && marks
                .as_ref()
                .is_none_or(|s| s.inside.len() >= n && s.rinv.len() >= n)
    );
    assert!(available(), "the tile loop needs AVX-512");
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the features were detected above and the lengths asserted.
    unsafe {
        let none = || Marks {
            inside: &mut [],
            rinv: &mut [],
        };
        match (b.m.len() > 8, marks) {
            (true, Some(s)) => tile_avx512::<2, true>(a, b, radius, s),
            (true, None) => tile_avx512::<2, false>(a, b, radius, none()),
            (false, Some(s)) => tile_avx512::<1, true>(a, b, radius, s),
            (false, None) => tile_avx512::<1, false>(a, b, radius, none()),
        }
    }
}

/// [`mutual_tile`] with `C` registers of eight for `b` and the kernel test where `CHECK`.
///
/// # Safety
/// The processor must have AVX-512F, AVX2 and FMA; the sides' arrays as [`mutual_tile`] asserts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn tile_avx512<const C: usize, const CHECK: bool>(
    a: Side,
    mut b: Side,
    radius: f64,
    marks: Marks,
) {
    use std::arch::x86_64::*;
    let nb = b.m.len();
    let lanes = |n: usize| ((1u32 << n.min(8)) - 1) as __mmask8;
    let masks: [__mmask8; C] = std::array::from_fn(|c| lanes(nb.saturating_sub(8 * c)));
    // SAFETY (for every load and store of b's arrays below): masked lanes are not accessed, the
    // others lie below nb.
    let load = |p: &[f64], c: usize| unsafe {
        _mm512_maskz_loadu_pd(masks[c], p.as_ptr().wrapping_add(8 * c))
    };
    let zero = _mm512_setzero_pd();
    let (one, three_halves, half) = (
        _mm512_set1_pd(1.0),
        _mm512_set1_pd(1.5),
        _mm512_set1_pd(0.5),
    );
    let bx: [[__m512d; 3]; C] = std::array::from_fn(|c| std::array::from_fn(|d| load(b.x[d], c)));
    let bm: [__m512d; C] = std::array::from_fn(|c| load(b.m, c));
    let radius2 = _mm512_set1_pd(radius * radius);
    let bh2: [__m512d; C] = std::array::from_fn(|c| {
        let h = load(b.h, c);
        _mm512_mul_pd(radius2, _mm512_mul_pd(h, h))
    });
    let mut acc = [[zero; 4]; C];
    let [sx, sy, sz, sp] = a.sums;
    for i in 0..a.m.len() {
        let (xi, yi, zi) = (
            _mm512_set1_pd(a.x[0][i]),
            _mm512_set1_pd(a.x[1][i]),
            _mm512_set1_pd(a.x[2][i]),
        );
        let mi = _mm512_set1_pd(a.m[i]);
        let hi2 = _mm512_set1_pd(radius * radius * a.h[i] * a.h[i]);
        let mut own = [zero; 4];
        let mut near = 0u16;
        for c in 0..C {
            let dx = _mm512_sub_pd(xi, bx[c][0]);
            let dy = _mm512_sub_pd(yi, bx[c][1]);
            let dz = _mm512_sub_pd(zi, bx[c][2]);
            let r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
            // k: the lanes of Newtonian pairs; keep: those whose 1/r is computed (the pairs
            // within a kernel too, for the softened pair, unless at r = 0).
            let (mut k, mut keep, mut within) = (masks[c], masks[c], 0);
            if CHECK {
                let reach2 = _mm512_max_pd(hi2, bh2[c]);
                let beyond = _mm512_mask_cmp_pd_mask::<_CMP_GE_OQ>(k, r2, reach2);
                within = k & !beyond;
                near |= (within as u16) << (8 * c);
                keep = _mm512_mask_cmp_pd_mask::<_CMP_NEQ_UQ>(k, r2, zero);
                k = beyond;
            }
            // Lanes left out get r² = 1 and no mass (no infinities from coincident points).
            let r2 = _mm512_mask_blend_pd(keep, one, r2);
            let hr2 = _mm512_mul_pd(half, r2);
            let mut rinv = _mm512_rsqrt14_pd(r2);
            for _ in 0..2 {
                let yy = _mm512_mul_pd(rinv, rinv);
                rinv = _mm512_mul_pd(rinv, _mm512_fnmadd_pd(hr2, yy, three_halves));
            }
            if CHECK && within != 0 {
                // SAFETY: rinv[i] holds TILE = 8 C values.
                unsafe { _mm512_storeu_pd(marks.rinv[i].as_mut_ptr().add(8 * c), rinv) };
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
        sx[i] += s[0];
        sy[i] += s[1];
        sz[i] += s[2];
        sp[i] += s[3];
        if CHECK {
            marks.inside[i] = near;
        }
    }
    for (c, t) in acc.iter().enumerate() {
        for (sum, v) in b.sums.iter_mut().zip(t) {
            let p = sum.as_mut_ptr().wrapping_add(8 * c);
            // SAFETY: as the loads above; `b.sums` are exclusive borrows.
            unsafe {
                let old = _mm512_maskz_loadu_pd(masks[c], p);
                _mm512_mask_storeu_pd(p, masks[c], _mm512_add_pd(old, *v));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity::lanes::mutual_newtonian;
    use crate::gravity::lanes::tests::scatter;
    use glam::DVec3;

    /// The tile against the particle-by-particle loop (exact square roots and divisions) for
    /// every size of the second leaf, with and without the kernel test: the same pairs left
    /// out, sums to rounding.
    #[test]
    fn a_tile_gives_the_particle_loops_sums() {
        if !available() {
            return;
        }
        let (na, nb) = (13, TILE);
        let n = na + nb;
        let (x, y, z) = (scatter(n, 5), scatter(n, 6), scatter(n, 7));
        let m: Vec<f64> = scatter(n, 8).iter().map(|v| 1.0 + 0.5 * v).collect();
        let h: Vec<f64> = scatter(n, 9).iter().map(|v| 0.08 + 0.05 * v).collect();
        let radius = 2.0;
        for len in 1..=nb {
            for check in [true, false] {
                let b = na..na + len;
                let mut tile = vec![vec![0.0; n]; 4];
                let mut inside = vec![0u16; na];
                let mut rinv = vec![[0.0; TILE]; na];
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
                        Side {
                            x: [&x[b.clone()], &y[b.clone()], &z[b.clone()]],
                            m: &m[b.clone()],
                            h: &h[b.clone()],
                            sums: [
                                &mut bx[..len],
                                &mut by[..len],
                                &mut bz[..len],
                                &mut bp[..len],
                            ],
                        },
                        radius,
                        check.then_some(Marks {
                            inside: &mut inside[..],
                            rinv: &mut rinv[..],
                        }),
                    );
                }
                let mut want = vec![vec![0.0; n]; 4];
                let mut marked = 0;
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
                        assert_eq!(inside[i] as u64, mask, "{len}, particle {i}");
                        marked += mask.count_ones();
                        for j in (0..len).filter(|j| mask >> j & 1 == 1) {
                            let d = [x[i] - x[na + j], y[i] - y[na + j], z[i] - z[na + j]];
                            let want = 1.0 / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                            assert!((rinv[i][j] / want - 1.0).abs() < 1e-14, "{i} {j}");
                        }
                    }
                }
                // Rounding apart (fused multiply-adds, the order of the sums): 10⁻¹³ of the
                // component's largest sum.
                for (t, w) in tile.iter().zip(&want) {
                    let scale = w.iter().fold(0.0f64, |s, w| s.max(w.abs()));
                    for (t, w) in t.iter().zip(w) {
                        assert!((t - w).abs() <= 1e-13 * scale, "{len} {check}: {t} {w}");
                    }
                }
                if check && len == nb {
                    assert!(marked > 0 && marked < (na * nb) as u32, "{marked}");
                }
            }
        }
    }
}
