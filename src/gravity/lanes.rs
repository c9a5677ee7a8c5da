//! The gravity pass's inner loops, four at a time: the Newtonian pairs of a near leaf, the far
//! nodes at a leaf's particles and a particle's own accepted nodes. Each has an AVX2 form (used
//! where the processor has it: LLVM does not put these loops' square roots and divisions into
//! vector registers on its own) and a scalar form that does the same operations in the same
//! order, lane for lane (no fused multiply-adds), so both give the same bits.

use super::moments::Moments;
use glam::DVec3;

/// The width of the lanes (four f64 in an AVX2 register).
const LANES: usize = 4;

/// A node's acceleration and potential at offset `d` = x − com from it (per unit G): monopole
/// and quadrupole. Written out component by component in the vector forms' order.
#[inline(always)]
pub(super) fn node_field(mo: &Moments, d: DVec3) -> (DVec3, f64) {
    let (dx, dy, dz) = (d.x, d.y, d.z);
    let q = &mo.quad;
    let r2 = (dx * dx + dy * dy) + dz * dz;
    let rinv = 1.0 / r2.sqrt();
    let r3 = (rinv * rinv) * rinv;
    let r5 = (r3 * rinv) * rinv;
    let r7 = (r5 * rinv) * rinv;
    let qdx = (q[0] * dx + q[1] * dy) + q[2] * dz;
    let qdy = (q[1] * dx + q[3] * dy) + q[4] * dz;
    let qdz = (q[2] * dx + q[4] * dy) + q[5] * dz;
    let dqd = (dx * qdx + dy * qdy) + dz * qdz;
    let s1 = -mo.mass * r3;
    let s2 = (2.5 * dqd) * r7;
    (
        DVec3::new(
            (dx * s1 + qdx * r5) - dx * s2,
            (dy * s1 + qdy * r5) - dy * s2,
            (dz * s1 + qdz * r5) - dz * s2,
        ),
        -mo.mass * rinv - (0.5 * dqd) * r5,
    )
}

/// The field of node `mo` at four offsets: [`node_field`] in AVX2 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn node_field_avx2(
    mass: std::arch::x86_64::__m256d,
    q: [std::arch::x86_64::__m256d; 6],
    d: [std::arch::x86_64::__m256d; 3],
) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    let (add, sub, mul) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);
    let [dx, dy, dz] = d;
    let r2 = add(add(mul(dx, dx), mul(dy, dy)), mul(dz, dz));
    let rinv = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(r2));
    let r3 = mul(mul(rinv, rinv), rinv);
    let r5 = mul(mul(r3, rinv), rinv);
    let r7 = mul(mul(r5, rinv), rinv);
    let qdx = add(add(mul(q[0], dx), mul(q[1], dy)), mul(q[2], dz));
    let qdy = add(add(mul(q[1], dx), mul(q[3], dy)), mul(q[4], dz));
    let qdz = add(add(mul(q[2], dx), mul(q[4], dy)), mul(q[5], dz));
    let dqd = add(add(mul(dx, qdx), mul(dy, qdy)), mul(dz, qdz));
    let neg = _mm256_xor_pd(mass, _mm256_set1_pd(-0.0));
    let s1 = mul(neg, r3);
    let s2 = mul(mul(_mm256_set1_pd(2.5), dqd), r7);
    [
        sub(add(mul(dx, s1), mul(qdx, r5)), mul(dx, s2)),
        sub(add(mul(dy, s1), mul(qdy, r5)), mul(dy, s2)),
        sub(add(mul(dz, s1), mul(qdz, r5)), mul(dz, s2)),
        sub(mul(neg, rinv), mul(mul(_mm256_set1_pd(0.5), dqd), r5)),
    ]
}

/// Adds the field of each node of `list` at the particles `x` (x, y and z apart) to `out`
/// (acceleration x, y, z and potential, per particle): the nodes every particle of a leaf sees.
pub(super) fn nodes_at_particles(
    list: &[u32],
    moments: &[Moments],
    x: [&[f64]; 3],
    out: [&mut [f64]; 4],
) {
    let n = x[0].len();
    let whole = n - n % LANES;
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the feature was detected on this processor.
            let [ax, ay, az, phi] = out;
            unsafe {
                nodes_at_particles_avx2(
                    list,
                    moments,
                    x,
                    [&mut *ax, &mut *ay, &mut *az, &mut *phi],
                    whole,
                )
            };
            return nodes_at_particles_scalar(list, moments, x, [ax, ay, az, phi], whole);
        }
    }
    nodes_at_particles_scalar(list, moments, x, out, 0)
}

/// [`nodes_at_particles`] for the particles `from..`, one at a time.
fn nodes_at_particles_scalar(
    list: &[u32],
    moments: &[Moments],
    x: [&[f64]; 3],
    out: [&mut [f64]; 4],
    from: usize,
) {
    let [ax, ay, az, phi] = out;
    for &k in list {
        let mo = &moments[k as usize];
        for t in from..x[0].len() {
            let d = DVec3::new(x[0][t], x[1][t], x[2][t]) - mo.com;
            let (a, p) = node_field(mo, d);
            ax[t] += a.x;
            ay[t] += a.y;
            az[t] += a.z;
            phi[t] += p;
        }
    }
}

/// [`nodes_at_particles`] for the particles `..whole` (a multiple of four), four at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn nodes_at_particles_avx2(
    list: &[u32],
    moments: &[Moments],
    x: [&[f64]; 3],
    out: [&mut [f64]; 4],
    whole: usize,
) {
    use std::arch::x86_64::*;
    let [ax, ay, az, phi] = out;
    assert!(whole <= x[0].len() && x.iter().all(|c| c.len() == x[0].len()));
    assert!(ax.len() >= whole && ay.len() >= whole && az.len() >= whole && phi.len() >= whole);
    for &k in list {
        let mo = &moments[k as usize];
        let mass = _mm256_set1_pd(mo.mass);
        let q = mo.quad.map(|v| _mm256_set1_pd(v));
        let c = [
            _mm256_set1_pd(mo.com.x),
            _mm256_set1_pd(mo.com.y),
            _mm256_set1_pd(mo.com.z),
        ];
        let mut t = 0;
        while t < whole {
            // SAFETY: t + 4 ≤ whole, within every slice (asserted above).
            unsafe {
                let d = [
                    _mm256_sub_pd(_mm256_loadu_pd(x[0].as_ptr().add(t)), c[0]),
                    _mm256_sub_pd(_mm256_loadu_pd(x[1].as_ptr().add(t)), c[1]),
                    _mm256_sub_pd(_mm256_loadu_pd(x[2].as_ptr().add(t)), c[2]),
                ];
                let f = node_field_avx2(mass, q, d);
                for (o, v) in [&mut *ax, &mut *ay, &mut *az, &mut *phi].into_iter().zip(f) {
                    let p = o.as_mut_ptr().add(t);
                    _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), v));
                }
            }
            t += LANES;
        }
    }
}

/// The field at `xi` of the nodes `list` (each a multipole for this particle): four nodes at
/// a time, in lanes, summed as (lane 0 + lane 1) + (lane 2 + lane 3), then the rest in order.
pub(super) fn nodes_at_particle(xi: DVec3, moments: &[Moments], list: &[u32]) -> (DVec3, f64) {
    let whole = list.len() - list.len() % LANES;
    let (head, rest) = list.split_at(whole);
    #[cfg(target_arch = "x86_64")]
    let (a, p) = if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the feature was detected on this processor.
        unsafe { nodes_at_particle_avx2(xi, moments, head) }
    } else {
        nodes_at_particle_lanes(xi, moments, head)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let (a, p) = nodes_at_particle_lanes(xi, moments, head);
    let (mut a, mut p) = (a, p);
    for &k in rest {
        let mo = &moments[k as usize];
        let (fa, fp) = node_field(mo, xi - mo.com);
        a += fa;
        p += fp;
    }
    (a, p)
}

/// [`nodes_at_particle`]'s lanes, one node at a time (`list`: a multiple of four).
fn nodes_at_particle_lanes(xi: DVec3, moments: &[Moments], list: &[u32]) -> (DVec3, f64) {
    let mut lanes = [[0.0; 4]; LANES];
    for four in list.chunks_exact(LANES) {
        for (lane, &k) in lanes.iter_mut().zip(four) {
            let mo = &moments[k as usize];
            let (a, p) = node_field(mo, xi - mo.com);
            for (s, v) in lane.iter_mut().zip([a.x, a.y, a.z, p]) {
                *s += v;
            }
        }
    }
    let sum = |c: usize| (lanes[0][c] + lanes[1][c]) + (lanes[2][c] + lanes[3][c]);
    (DVec3::new(sum(0), sum(1), sum(2)), sum(3))
}

/// [`nodes_at_particle_lanes`] with the four nodes' moments gathered into AVX2 registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn nodes_at_particle_avx2(xi: DVec3, moments: &[Moments], list: &[u32]) -> (DVec3, f64) {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_pd();
    let mut acc = [zero; 4];
    let x = [
        _mm256_set1_pd(xi.x),
        _mm256_set1_pd(xi.y),
        _mm256_set1_pd(xi.z),
    ];
    for four in list.chunks_exact(LANES) {
        let m = [
            &moments[four[0] as usize],
            &moments[four[1] as usize],
            &moments[four[2] as usize],
            &moments[four[3] as usize],
        ];
        macro_rules! gather {
            ($($f:tt)+) => {
                _mm256_setr_pd(m[0].$($f)+, m[1].$($f)+, m[2].$($f)+, m[3].$($f)+)
            };
        }
        let mass = gather!(mass);
        let q = [
            gather!(quad[0]),
            gather!(quad[1]),
            gather!(quad[2]),
            gather!(quad[3]),
            gather!(quad[4]),
            gather!(quad[5]),
        ];
        let d = [
            _mm256_sub_pd(x[0], gather!(com.x)),
            _mm256_sub_pd(x[1], gather!(com.y)),
            _mm256_sub_pd(x[2], gather!(com.z)),
        ];
        // SAFETY: the features are enabled in this function.
        let f = unsafe { node_field_avx2(mass, q, d) };
        for (a, v) in acc.iter_mut().zip(f) {
            *a = _mm256_add_pd(*a, v);
        }
    }
    let sum = |v: __m256d| {
        let mut a = [0.0; LANES];
        // SAFETY: a holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
        (a[0] + a[1]) + (a[2] + a[3])
    };
    (
        DVec3::new(sum(acc[0]), sum(acc[1]), sum(acc[2])),
        sum(acc[3]),
    )
}

/// The Newtonian pull and potential (per unit G) at `xi` of the point masses `x`, `m` that lie
/// beyond both kernels (r ≥ R max(h_i, h_j), with `reach` = R h_i and R the kernel's radius),
/// and how many do not: those are left to the softened pair.
#[inline(always)]
pub(super) fn newtonian(
    xi: DVec3,
    reach: f64,
    radius: f64,
    x: [&[f64]; 3],
    m: &[f64],
    h: &[f64],
) -> (DVec3, f64, usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the feature was detected on this processor.
            return unsafe { newtonian_avx2(xi, reach, radius, x, m, h) };
        }
    }
    // The same sums as the AVX2 loop's: whole chunks of four, then the rest.
    let whole = m.len() - m.len() % LANES;
    let (a, p, inside) = newtonian_lanes(xi, reach, radius, x, &m[..whole], h, 0);
    let (rest, rest_phi, rest_inside) = newtonian_lanes(xi, reach, radius, x, m, h, whole);
    (a + rest, p + rest_phi, inside + rest_inside)
}

/// [`newtonian`] in scalar lanes over the particles `from..m.len()` (LLVM does not put the
/// square roots of this loop into vector registers on its own): the fallback, and the AVX2
/// loop's remainder.
#[inline(always)]
fn newtonian_lanes(
    xi: DVec3,
    reach: f64,
    radius: f64,
    x: [&[f64]; 3],
    m: &[f64],
    h: &[f64],
    from: usize,
) -> (DVec3, f64, usize) {
    let n = m.len();
    let (px, py, pz, h) = (&x[0][from..n], &x[1][from..n], &x[2][from..n], &h[from..n]);
    let m = &m[from..];
    let n = m.len();
    let mut ax = [0.0; LANES];
    let mut ay = [0.0; LANES];
    let mut az = [0.0; LANES];
    let mut phi = [0.0; LANES];
    let mut inside = [0.0; LANES];
    // Branch-free over fixed-width chunks, so that it runs in vector lanes: a pair within reach
    // adds nothing here (its mass is masked, its distance kept finite).
    let mut lane = |l: usize, x: f64, y: f64, z: f64, mass: f64, hk: f64| {
        let (dx, dy, dz) = (xi.x - x, xi.y - y, xi.z - z);
        let r2 = dx * dx + dy * dy + dz * dz;
        let reach = reach.max(radius * hk);
        let beyond = r2 >= reach * reach;
        let mk = if beyond { mass } else { 0.0 };
        inside[l] += if beyond { 0.0 } else { 1.0 };
        let rinv = 1.0 / r2.max(f64::MIN_POSITIVE).sqrt();
        let mr = mk * rinv;
        let mr3 = mr * rinv * rinv;
        ax[l] -= dx * mr3;
        ay[l] -= dy * mr3;
        az[l] -= dz * mr3;
        phi[l] -= mr;
    };
    let chunks = px
        .chunks_exact(LANES)
        .zip(py.chunks_exact(LANES))
        .zip(pz.chunks_exact(LANES))
        .zip(m.chunks_exact(LANES).zip(h.chunks_exact(LANES)));
    for (((cx, cy), cz), (cm, ch)) in chunks {
        let as_lanes = |c: &[f64]| -> [f64; LANES] { c.try_into().expect("a whole chunk") };
        let (cx, cy, cz, cm, ch) = (
            as_lanes(cx),
            as_lanes(cy),
            as_lanes(cz),
            as_lanes(cm),
            as_lanes(ch),
        );
        for l in 0..LANES {
            lane(l, cx[l], cy[l], cz[l], cm[l], ch[l]);
        }
    }
    for k in n - n % LANES..n {
        lane(0, px[k], py[k], pz[k], m[k], h[k]);
    }
    let add = |s: [f64; LANES]| (s[0] + s[1]) + (s[2] + s[3]);
    (
        DVec3::new(add(ax), add(ay), add(az)),
        add(phi),
        add(inside) as usize,
    )
}

/// [`newtonian`] four pairs at a time in AVX2 registers, with the scalar lanes' arithmetic
/// operation for operation (no fused multiply-adds), so both give the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn newtonian_avx2(
    xi: DVec3,
    reach: f64,
    radius: f64,
    x: [&[f64]; 3],
    m: &[f64],
    h: &[f64],
) -> (DVec3, f64, usize) {
    use std::arch::x86_64::*;
    let n = m.len();
    let (px, py, pz, h) = (&x[0][..n], &x[1][..n], &x[2][..n], &h[..n]);
    let (cx, cy, cz) = (
        _mm256_set1_pd(xi.x),
        _mm256_set1_pd(xi.y),
        _mm256_set1_pd(xi.z),
    );
    let (vreach, vradius) = (_mm256_set1_pd(reach), _mm256_set1_pd(radius));
    let (one, tiny) = (_mm256_set1_pd(1.0), _mm256_set1_pd(f64::MIN_POSITIVE));
    let zero = _mm256_setzero_pd();
    let (mut ax, mut ay, mut az, mut phi, mut inside) = (zero, zero, zero, zero, zero);
    let whole = n - n % LANES;
    let mut k = 0;
    while k < whole {
        // SAFETY: k + 4 ≤ whole ≤ n, the length of every slice.
        let (x, y, z, mk, hk) = unsafe {
            (
                _mm256_loadu_pd(px.as_ptr().add(k)),
                _mm256_loadu_pd(py.as_ptr().add(k)),
                _mm256_loadu_pd(pz.as_ptr().add(k)),
                _mm256_loadu_pd(m.as_ptr().add(k)),
                _mm256_loadu_pd(h.as_ptr().add(k)),
            )
        };
        let (dx, dy, dz) = (
            _mm256_sub_pd(cx, x),
            _mm256_sub_pd(cy, y),
            _mm256_sub_pd(cz, z),
        );
        let r2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
            _mm256_mul_pd(dz, dz),
        );
        let reach = _mm256_max_pd(_mm256_mul_pd(vradius, hk), vreach);
        let beyond = _mm256_cmp_pd::<_CMP_GE_OQ>(r2, _mm256_mul_pd(reach, reach));
        let mk = _mm256_and_pd(beyond, mk);
        inside = _mm256_add_pd(inside, _mm256_andnot_pd(beyond, one));
        let rinv = _mm256_div_pd(one, _mm256_sqrt_pd(_mm256_max_pd(r2, tiny)));
        let mr = _mm256_mul_pd(mk, rinv);
        let mr3 = _mm256_mul_pd(_mm256_mul_pd(mr, rinv), rinv);
        ax = _mm256_sub_pd(ax, _mm256_mul_pd(dx, mr3));
        ay = _mm256_sub_pd(ay, _mm256_mul_pd(dy, mr3));
        az = _mm256_sub_pd(az, _mm256_mul_pd(dz, mr3));
        phi = _mm256_sub_pd(phi, mr);
        k += LANES;
    }
    let lanes = |v: __m256d| {
        let mut a = [0.0; LANES];
        // SAFETY: a holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
        (a[0] + a[1]) + (a[2] + a[3])
    };
    let (rest, rest_phi, rest_inside) = newtonian_lanes(xi, reach, radius, x, m, h, whole);
    (
        DVec3::new(lanes(ax), lanes(ay), lanes(az)) + rest,
        lanes(phi) + rest_phi,
        lanes(inside) as usize + rest_inside,
    )
}

/// The most particles [`mutual_newtonian`] takes at once (its mask of the pairs within reach
/// has a bit each).
pub(super) const MUTUAL_MAX: usize = 64;

/// The Newtonian pairs between one particle (at `xi`, mass `mi`, `reach` = R h_i) and up to
/// [`MUTUAL_MAX`] particles `x`, `m`, `h` (x, y, z apart) that lie beyond both kernels, each pair
/// computed once for both: the pulls on the others (per unit G: acceleration x, y, z and
/// potential) are added to `them`; returned are the pull on the one and a mask of the pairs
/// within reach (bit k for particle k, left to the softened pair). The dual walk's near field
/// ([`super::dual`]). Four pairs at a time, the last four padded with massless lanes.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn mutual_newtonian(
    xi: DVec3,
    mi: f64,
    reach: f64,
    radius: f64,
    x: [&[f64]; 3],
    m: &[f64],
    h: &[f64],
    them: [&mut [f64]; 4],
) -> (DVec3, f64, u64) {
    let n = m.len();
    assert!(n <= MUTUAL_MAX && x.iter().all(|c| c.len() >= n) && h.len() >= n);
    assert!(them.iter().all(|c| c.len() >= n));
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the feature was detected on this processor; lengths asserted above.
            return unsafe { mutual_newtonian_avx2(xi, mi, reach, radius, x, m, h, them) };
        }
    }
    mutual_newtonian_lanes(xi, mi, reach, radius, x, m, h, them)
}

/// [`mutual_newtonian`] in scalar lanes (LLVM leaves this loop's square roots scalar anyway):
/// the AVX2 form's operations in its order, a padded lane as a massless particle at the origin.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn mutual_newtonian_lanes(
    xi: DVec3,
    mi: f64,
    reach: f64,
    radius: f64,
    x: [&[f64]; 3],
    m: &[f64],
    h: &[f64],
    them: [&mut [f64]; 4],
) -> (DVec3, f64, u64) {
    let n = m.len();
    let [tx, ty, tz, tp] = them;
    let mut ax = [0.0; LANES];
    let mut ay = [0.0; LANES];
    let mut az = [0.0; LANES];
    let mut phi = [0.0; LANES];
    let mut inside = 0u64;
    for k in 0..n.div_ceil(LANES) * LANES {
        let l = k % LANES;
        let real = k < n;
        let (px, py, pz, mk, hk) = if real {
            (x[0][k], x[1][k], x[2][k], m[k], h[k])
        } else {
            (0.0, 0.0, 0.0, 0.0, 0.0)
        };
        let (dx, dy, dz) = (xi.x - px, xi.y - py, xi.z - pz);
        let r2 = (dx * dx + dy * dy) + dz * dz;
        let reach = (radius * hk).max(reach);
        let beyond = r2 >= reach * reach;
        let (mk, mine) = if beyond { (mk, mi) } else { (0.0, 0.0) };
        if real && !beyond {
            inside |= 1 << k;
        }
        let rinv = 1.0 / r2.max(f64::MIN_POSITIVE).sqrt();
        let rinv2 = rinv * rinv;
        let (mr, nr) = (mk * rinv, mine * rinv);
        let (mr3, nr3) = (mr * rinv2, nr * rinv2);
        ax[l] -= dx * mr3;
        ay[l] -= dy * mr3;
        az[l] -= dz * mr3;
        phi[l] -= mr;
        if real {
            tx[k] += dx * nr3;
            ty[k] += dy * nr3;
            tz[k] += dz * nr3;
            tp[k] -= nr;
        }
    }
    let add = |s: [f64; LANES]| (s[0] + s[1]) + (s[2] + s[3]);
    (DVec3::new(add(ax), add(ay), add(az)), add(phi), inside)
}

/// [`mutual_newtonian`] four pairs at a time in AVX2 registers, operation for operation the
/// scalar lanes' arithmetic; the last four loaded and stored under a mask.
///
/// # Safety
/// The processor must have AVX2; `x`, `h` and `them` hold at least `m.len()` ≤ 64 values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn mutual_newtonian_avx2(
    xi: DVec3,
    mi: f64,
    reach: f64,
    radius: f64,
    x: [&[f64]; 3],
    m: &[f64],
    h: &[f64],
    them: [&mut [f64]; 4],
) -> (DVec3, f64, u64) {
    use std::arch::x86_64::*;
    let n = m.len();
    let [tx, ty, tz, tp] = them;
    let (cx, cy, cz) = (
        _mm256_set1_pd(xi.x),
        _mm256_set1_pd(xi.y),
        _mm256_set1_pd(xi.z),
    );
    let (vreach, vradius, vmi) = (
        _mm256_set1_pd(reach),
        _mm256_set1_pd(radius),
        _mm256_set1_pd(mi),
    );
    let (one, tiny) = (_mm256_set1_pd(1.0), _mm256_set1_pd(f64::MIN_POSITIVE));
    let zero = _mm256_setzero_pd();
    let (mut ax, mut ay, mut az, mut phi) = (zero, zero, zero, zero);
    let mut inside = 0u64;
    let mut k = 0;
    while k < n {
        // The lanes of this chunk that hold a particle.
        let left = (n - k).min(LANES) as i64;
        let valid = _mm256_set_epi64x(
            if left > 3 { -1 } else { 0 },
            if left > 2 { -1 } else { 0 },
            if left > 1 { -1 } else { 0 },
            -1,
        );
        let valid_pd = _mm256_castsi256_pd(valid);
        // SAFETY: masked lanes are neither read nor written; the others lie below n.
        unsafe {
            let load = |p: *const f64| _mm256_maskload_pd(p.add(k), valid);
            let (dx, dy, dz) = (
                _mm256_sub_pd(cx, load(x[0].as_ptr())),
                _mm256_sub_pd(cy, load(x[1].as_ptr())),
                _mm256_sub_pd(cz, load(x[2].as_ptr())),
            );
            let r2 = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                _mm256_mul_pd(dz, dz),
            );
            let reach = _mm256_max_pd(_mm256_mul_pd(vradius, load(h.as_ptr())), vreach);
            let beyond = _mm256_cmp_pd::<_CMP_GE_OQ>(r2, _mm256_mul_pd(reach, reach));
            let mk = _mm256_and_pd(beyond, load(m.as_ptr()));
            let mine = _mm256_and_pd(beyond, vmi);
            let near = _mm256_movemask_pd(_mm256_andnot_pd(beyond, valid_pd)) as u64;
            inside |= near << k;
            let rinv = _mm256_div_pd(one, _mm256_sqrt_pd(_mm256_max_pd(r2, tiny)));
            let rinv2 = _mm256_mul_pd(rinv, rinv);
            let (mr, nr) = (_mm256_mul_pd(mk, rinv), _mm256_mul_pd(mine, rinv));
            let (mr3, nr3) = (_mm256_mul_pd(mr, rinv2), _mm256_mul_pd(nr, rinv2));
            ax = _mm256_sub_pd(ax, _mm256_mul_pd(dx, mr3));
            ay = _mm256_sub_pd(ay, _mm256_mul_pd(dy, mr3));
            az = _mm256_sub_pd(az, _mm256_mul_pd(dz, mr3));
            phi = _mm256_sub_pd(phi, mr);
            let (ox, oy, oz, op) = (
                tx.as_mut_ptr().add(k),
                ty.as_mut_ptr().add(k),
                tz.as_mut_ptr().add(k),
                tp.as_mut_ptr().add(k),
            );
            let (px, py, pz) = (
                _mm256_mul_pd(dx, nr3),
                _mm256_mul_pd(dy, nr3),
                _mm256_mul_pd(dz, nr3),
            );
            if left == LANES as i64 {
                _mm256_storeu_pd(ox, _mm256_add_pd(_mm256_loadu_pd(ox), px));
                _mm256_storeu_pd(oy, _mm256_add_pd(_mm256_loadu_pd(oy), py));
                _mm256_storeu_pd(oz, _mm256_add_pd(_mm256_loadu_pd(oz), pz));
                _mm256_storeu_pd(op, _mm256_sub_pd(_mm256_loadu_pd(op), nr));
            } else {
                // (Masked stores are slow on some processors: the last lanes one by one.)
                let mut parts = [[0.0; LANES]; 4];
                for (part, v) in parts.iter_mut().zip([px, py, pz, nr]) {
                    _mm256_storeu_pd(part.as_mut_ptr(), v);
                }
                let [qx, qy, qz, qp] = parts;
                for (l, (((x, y), z), p)) in qx.iter().zip(qy).zip(qz).zip(qp).enumerate() {
                    if l < left as usize {
                        *ox.add(l) += x;
                        *oy.add(l) += y;
                        *oz.add(l) += z;
                        *op.add(l) -= p;
                    }
                }
            }
        }
        k += LANES;
    }
    let lanes = |v: __m256d| {
        let mut a = [0.0; LANES];
        // SAFETY: a holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
        (a[0] + a[1]) + (a[2] + a[3])
    };
    (
        DVec3::new(lanes(ax), lanes(ay), lanes(az)),
        lanes(phi),
        inside,
    )
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A deterministic scatter of values in [−1, 1).
    pub(in crate::gravity) fn scatter(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    fn some_moments(n: usize) -> Vec<Moments> {
        let v = scatter(11 * n, 3);
        (0..n)
            .map(|k| {
                let w = &v[11 * k..11 * k + 11];
                Moments {
                    mass: 1.5 + w[0],
                    com: DVec3::new(w[1], w[2], w[3]) * 3.0 + DVec3::splat(8.0),
                    quad: [w[4], w[5], w[6], w[7], w[8], w[9]].map(|q| 0.1 * q),
                    size: 0.5 + 0.2 * w[10],
                    ..Moments::default()
                }
            })
            .collect()
    }

    /// The monopole and quadrupole against the field of the particles they stand for, far away.
    #[test]
    fn a_nodes_field_is_its_particles_to_third_order() {
        let v = scatter(4 * 20, 9);
        let (x, m): (Vec<DVec3>, Vec<f64>) = (0..20)
            .map(|k| {
                (
                    DVec3::new(v[4 * k], v[4 * k + 1], v[4 * k + 2]),
                    1.0 + 0.5 * v[4 * k + 3],
                )
            })
            .unzip();
        let mass: f64 = m.iter().sum();
        let com = x.iter().zip(&m).map(|(x, m)| *x * *m).sum::<DVec3>() / mass;
        let mut quad = [0.0; 6];
        for (x, m) in x.iter().zip(&m) {
            let d = *x - com;
            let r2 = d.length_squared();
            let c = [d.x, d.y, d.z];
            for (slot, (i, j)) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
                .iter()
                .enumerate()
            {
                quad[slot] += m * (3.0 * c[*i] * c[*j] - if i == j { r2 } else { 0.0 });
            }
        }
        let mo = Moments {
            mass,
            com,
            quad,
            size: 2.0,
            ..Moments::default()
        };
        for distance in [20.0, 40.0] {
            let at = com + DVec3::new(0.6, -0.3, 0.74).normalize() * distance;
            let (mut a, mut p) = (DVec3::ZERO, 0.0);
            for (x, m) in x.iter().zip(&m) {
                let d = at - *x;
                a -= d * (m / d.length().powi(3));
                p -= m / d.length();
            }
            let (ta, tp) = node_field(&mo, at - com);
            let rel = (ta - a).length() / a.length();
            // The octupole is the first term left out: (size / distance)³ relative at most.
            assert!(rel < (2.0 / distance).powi(3), "{distance}: {rel:e}");
            assert!(((tp - p) / p).abs() < (2.0 / distance).powi(3));
        }
    }

    /// The AVX2 loops and the scalar lanes give the same bits.
    #[test]
    fn the_vector_and_scalar_loops_agree_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::is_x86_feature_detected!("avx2") {
                return;
            }
            let moments = some_moments(23);
            let list: Vec<u32> = (0..23).collect();
            let (x, y, z) = (scatter(14, 5), scatter(14, 6), scatter(14, 7));
            let at = [&x[..], &y[..], &z[..]];
            let fresh = || [vec![0.0; 14], vec![0.0; 14], vec![0.0; 14], vec![0.0; 14]];
            let (mut vector, mut scalar) = (fresh(), fresh());
            {
                let [a, b, c, d] = &mut vector;
                nodes_at_particles(&list, &moments, at, [a, b, c, d]);
                let [a, b, c, d] = &mut scalar;
                nodes_at_particles_scalar(&list, &moments, at, [a, b, c, d], 0);
            }
            assert_eq!(vector, scalar);

            let xi = DVec3::new(0.1, -0.2, 0.3);
            let whole = &list[..20];
            // SAFETY: avx2 was detected above.
            let v = unsafe { nodes_at_particle_avx2(xi, &moments, whole) };
            assert_eq!(v, nodes_at_particle_lanes(xi, &moments, whole));

            let (m, h) = (
                scatter(14, 8).iter().map(|v| 1.0 + v).collect::<Vec<_>>(),
                scatter(14, 9),
            );
            let h: Vec<f64> = h.iter().map(|v| 0.05 + 0.05 * v).collect();
            let xi = DVec3::new(0.05, 0.0, -0.02);
            // SAFETY: avx2 was detected above.
            let v = unsafe { newtonian_avx2(xi, 0.9, 2.0, at, &m, &h) };
            let whole = m.len() - m.len() % LANES;
            let (a, p, inside) = newtonian_lanes(xi, 0.9, 2.0, at, &m[..whole], &h, 0);
            let (ra, rp, rinside) = newtonian_lanes(xi, 0.9, 2.0, at, &m, &h, whole);
            assert_eq!(v, (a + ra, p + rp, inside + rinside));
            assert!(
                v.2 > 0 && v.2 < m.len(),
                "some pairs within reach, some beyond"
            );

            // The mutual pairs, at every length up to a few chunks (whole and padded).
            for len in 0..=m.len() {
                let x = [&at[0][..len], &at[1][..len], &at[2][..len]];
                let (mut vector, mut scalar) = (fresh(), fresh());
                let [a, b, c, d] = &mut vector;
                // SAFETY: avx2 was detected above; every slice holds `len` values.
                let v = unsafe {
                    mutual_newtonian_avx2(xi, 0.7, 0.9, 2.0, x, &m[..len], &h, [a, b, c, d])
                };
                let [a, b, c, d] = &mut scalar;
                let s = mutual_newtonian_lanes(xi, 0.7, 0.9, 2.0, x, &m[..len], &h, [a, b, c, d]);
                assert_eq!(v, s, "{len}");
                assert_eq!(vector, scalar, "{len}");
                assert!(v.2.count_ones() as usize <= len);
            }
            let full = [at[0], at[1], at[2]];
            let [a, b, c, d] = &mut fresh();
            let (_, _, inside) =
                mutual_newtonian_lanes(xi, 0.7, 0.9, 2.0, full, &m, &h, [a, b, c, d]);
            assert!(
                inside != 0 && inside.count_ones() < 14,
                "some within reach, some beyond"
            );
        }
    }
}
