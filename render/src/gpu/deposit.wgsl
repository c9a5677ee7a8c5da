// SPH deposit on the GPU: the same sums as the CPU's fast and exact modes (see splat.rs), with
// pixel values accumulated as 64-bit fixed-point integers (two 32-bit atomic words with a carry),
// so that the image does not depend on the order in which threads add to it.
//
// `real` is f64 where the device has SHADER_F64 (positions to pixel coordinates exactly), f32
// otherwise; the loader replaces REAL_TYPE before compiling.
alias real = REAL_TYPE;

struct Params {
    // u = Σ A_k x_k + u0 in pixels, each coefficient as an f32 pair (hi + lo): (A0, A1, A2, u0).
    tu: vec4<f32>,
    tu_lo: vec4<f32>,
    tv: vec4<f32>,
    tv_lo: vec4<f32>,
    // Depth from the slice plane in units of the stored h: (B0, B1, B2, z0).
    tz: vec4<f32>,
    tz_lo: vec4<f32>,
    // (dx, dy in units of the stored h, support radius², longest Gauss–Legendre piece / h)
    geo: vec4<f32>,
    // (fast table index per q², last fast index, fine table index per q², last fine index)
    tabs: vec4<f32>,
    // per channel: mantissa of the scale to fixed point (2^60 / Σ|channel mass|)
    chan: vec4<f32>,
    // per channel: its binary exponent
    chan_e: vec4<i32>,
    // (nx, ny, particles in this chunk, flags)
    dims: vec4<u32>,
    // (segment stride, offset of the fine table, offset of the plane-integral table, 0)
    offs: vec4<u32>,
    // (first particle of this range, particles in it, capacity of the tile task list, 0)
    range: vec4<u32>,
}

const SLICE3D: u32 = 1u;
const VOLUME: u32 = 2u;
const QUANTITY: u32 = 4u;
const TWO: u32 = 8u;
const EXACT: u32 = 16u;
const HAS_Z: u32 = 32u;

// Every invocation stays within a few thousand loop iterations: lavapipe (Mesa's CPU Vulkan)
// ends loops after ~16k iterations per invocation. Footprints of more pixel work (pixels ×
// evaluations per pixel) than SMALL_WORK therefore go to the passes for large particles: a
// workgroup per particle sums S and deposits (at most 1024 pixels per thread); footprints beyond
// HUGE_AREA pixels or HUGE_WORK, up to the whole image, are deposited by a workgroup per 64 × 64
// tile of their visible part.
const SMALL_WORK: f32 = 2048.0;
// Footprints of more pixels than this are normalised by the kernel's plane integral: with h of
// more than ~85 pixels (quintic; 128 for the cubic) the pixel sum equals it to better than 1e-8.
const HUGE_AREA: f32 = 262144.0;
// ... or whose pixel work (area × evaluations per pixel) exceeds this.
const HUGE_WORK: f32 = 1048576.0;
const TILE: i32 = 64;
// Particles further than this (pixels) from the image origin are not drawn.
const FAR: f32 = 268435456.0;
const G: f32 = 0.28867513459481287;

@group(0) @binding(0) var<uniform> P: Params;
// Segments of `offs.x` values each: x hi, x lo, y hi, y lo, z hi, z lo, h, m, rho, a.
@group(0) @binding(1) var<storage, read> parts: array<f32>;
// Fast table as (value, slope) pairs, then the fine table, then the plane integral.
@group(0) @binding(2) var<storage, read> tab: array<f32>;
// Pixel p, channel c: words 2 (p C + c) (low) and + 1 (high, two's complement).
@group(0) @binding(3) var<storage, read_write> img: array<atomic<u32>>;
// [count, particle indices ...] of the footprints too large for one thread.
@group(0) @binding(4) var<storage, read_write> bigl: array<atomic<u32>>;
// S of each large particle (by its place in `bigl`).
@group(0) @binding(5) var<storage, read_write> sums: array<f32>;
// [count, overflow flag, then (large particle, tile) pairs]: the deposit's work items.
@group(0) @binding(6) var<storage, read_write> tasks: array<atomic<u32>>;
// Indirect dispatch sizes: the sum pass (0..3) and the deposit pass (3..6).
// (A group of its own: a buffer cannot be storage and indirect in one dispatch.)
@group(1) @binding(0) var<storage, read_write> args: array<u32>;

struct Splat {
    ui: i32,
    vi: i32,
    uf: f32,
    vf: f32,
    kx: f32,
    ky: f32,
    q0sq: f32,
    rx: f32,
    ry: f32,
    c0: f32,
    c1: f32,
    ok: bool,
}

fn seg(s: u32, i: u32) -> f32 {
    return parts[s * P.offs.x + i];
}

fn coord(s: u32, i: u32) -> real {
    return real(seg(s, i)) + real(seg(s + 1u, i));
}

fn pair(hi: f32, lo: f32) -> real {
    return real(hi) + real(lo);
}

fn fast_g(q2: f32) -> f32 {
    let x = min(q2 * P.tabs.x, P.tabs.y);
    let k = u32(x);
    let t = x - f32(k);
    return tab[2u * k] + t * tab[2u * k + 1u];
}

// Linear interpolation in a table on the fine q² nodes starting at `offset` (clamped to them).
fn on_fine_nodes(offset: u32, q2: f32) -> f32 {
    let x = clamp(q2 * P.tabs.z, 0.0, P.tabs.w);
    let k = u32(x);
    let t = x - f32(k);
    let a = tab[offset + k];
    return a + t * (tab[offset + k + 1u] - a);
}

fn fine_g(q2: f32) -> f32 {
    return on_fine_nodes(P.offs.y, q2);
}

fn plane_integral(s: f32) -> f32 {
    return on_fine_nodes(P.offs.z, s);
}

fn make_splat(i: u32) -> Splat {
    var s: Splat;
    let flags = P.dims.w;
    let x = coord(0u, i);
    let y = coord(2u, i);
    var z = real(0.0);
    if ((flags & HAS_Z) != 0u) {
        z = coord(4u, i);
    }
    let u = pair(P.tu.x, P.tu_lo.x) * x + pair(P.tu.y, P.tu_lo.y) * y + pair(P.tu.z, P.tu_lo.z) * z
        + pair(P.tu.w, P.tu_lo.w);
    let v = pair(P.tv.x, P.tv_lo.x) * x + pair(P.tv.y, P.tv_lo.y) * y + pair(P.tv.z, P.tv_lo.z) * z
        + pair(P.tv.w, P.tv_lo.w);
    let h = seg(6u, i);
    s.kx = P.geo.x / h;
    s.ky = P.geo.y / h;
    s.q0sq = 0.0;
    var plane = 1.0;
    let r2 = P.geo.z;
    if ((flags & SLICE3D) != 0u) {
        let d = pair(P.tz.x, P.tz_lo.x) * x + pair(P.tz.y, P.tz_lo.y) * y
            + pair(P.tz.z, P.tz_lo.z) * z + pair(P.tz.w, P.tz_lo.w);
        let q0 = f32(d) / h;
        s.q0sq = min(q0 * q0, r2);
        plane = select(plane_integral(s.q0sq), 0.0, q0 * q0 >= r2);
    }
    let reach = sqrt(max(r2 - s.q0sq, 0.0));
    s.rx = reach / s.kx;
    s.ry = reach / s.ky;
    var w = seg(7u, i);
    if ((flags & VOLUME) != 0u) {
        w = w / seg(8u, i);
    }
    if ((flags & SLICE3D) != 0u) {
        w = w * plane / h;
    }
    s.c1 = w;
    s.c0 = select(w, w * seg(9u, i), (flags & QUANTITY) != 0u);
    let uf = floor(u);
    let vf = floor(v);
    s.uf = f32(u - uf);
    s.vf = f32(v - vf);
    let fu = f32(uf);
    let fv = f32(vf);
    s.ok = abs(fu) < FAR && abs(fv) < FAR && s.rx < FAR && s.ry < FAR
        && (s.c0 != 0.0 || s.c1 != 0.0);
    s.ui = i32(clamp(fu, -FAR, FAR));
    s.vi = i32(clamp(fv, -FAR, FAR));
    return s;
}

struct Box {
    i0: i32,
    i1: i32,
    j0: i32,
    j1: i32,
}

fn bbox(s: Splat) -> Box {
    var b: Box;
    b.i0 = s.ui + i32(floor(s.uf - s.rx));
    b.i1 = s.ui + i32(floor(s.uf + s.rx)) + 1;
    b.j0 = s.vi + i32(floor(s.vf - s.ry));
    b.j1 = s.vi + i32(floor(s.vf + s.ry)) + 1;
    return b;
}

// Loop iterations per pixel: 1 in fast mode; in exact mode the Gauss–Legendre pieces (at most
// h/4 long, at most 8R per axis: the support is 2R h wide), n_y (1 + n_x).
fn pixel_work(s: Splat) -> f32 {
    if ((P.dims.w & EXACT) == 0u) {
        return 1.0;
    }
    let cap = 8.0 * sqrt(P.geo.z);
    let nx = clamp(ceil(s.kx / P.geo.w), 1.0, cap);
    let ny = clamp(ceil(s.ky / P.geo.w), 1.0, cap);
    return ny * (1.0 + nx);
}

fn area(b: Box) -> f32 {
    return f32(b.i1 - b.i0) * f32(b.j1 - b.j0);
}

fn on_image(b: Box) -> Box {
    var c: Box;
    c.i0 = max(b.i0, 0);
    c.i1 = min(b.i1, i32(P.dims.x));
    c.j0 = max(b.j0, 0);
    c.j1 = min(b.j1, i32(P.dims.y));
    return c;
}

// The part of pixel `l` (relative to the particle's pixel) inside [f − r, f + r], in pieces of
// at most `piece`: returns (first point, piece length, number of pieces), length 0 if none.
fn axis_pieces(l: i32, f: f32, r: f32, piece: f32) -> vec3<f32> {
    let a = max(f32(l), f - r);
    let b = min(f32(l + 1), f + r);
    if (b <= a) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    let n = max(ceil((b - a) / piece), 1.0);
    return vec3<f32>(a, (b - a) / n, n);
}

// The raw weight of pixel (i, j): the profile at its centre (fast) or averaged over it (exact).
fn raw(s: Splat, i: i32, j: i32) -> f32 {
    let li = i - s.ui;
    let lj = j - s.vi;
    if ((P.dims.w & EXACT) == 0u) {
        let dx = (f32(li) + 0.5 - s.uf) * s.kx;
        let dy = (f32(lj) + 0.5 - s.vf) * s.ky;
        return fast_g(dx * dx + dy * dy + s.q0sq);
    }
    let px = axis_pieces(li, s.uf, s.rx, min(P.geo.w / s.kx, 1.0));
    let py = axis_pieces(lj, s.vf, s.ry, min(P.geo.w / s.ky, 1.0));
    if (px.y == 0.0 || py.y == 0.0) {
        return 0.0;
    }
    var acc = 0.0;
    for (var ky = 0u; ky < u32(py.z); ky++) {
        let mid_y = py.x + (f32(ky) + 0.5) * py.y;
        let ya = (mid_y - G * py.y - s.vf) * s.ky;
        let yb = (mid_y + G * py.y - s.vf) * s.ky;
        let qa = ya * ya + s.q0sq;
        let qb = yb * yb + s.q0sq;
        var row = 0.0;
        for (var kx = 0u; kx < u32(px.z); kx++) {
            let mid_x = px.x + (f32(kx) + 0.5) * px.y;
            let xa = (mid_x - G * px.y - s.uf) * s.kx;
            let xb = (mid_x + G * px.y - s.uf) * s.kx;
            let xa2 = xa * xa;
            let xb2 = xb * xb;
            row += fine_g(xa2 + qa) + fine_g(xb2 + qa) + fine_g(xa2 + qb) + fine_g(xb2 + qb);
        }
        acc += row;
    }
    acc *= 0.25 * px.y * py.y;
    return acc;
}

fn add_fixed(word: u32, val: f32) {
    let a = abs(val);
    let hi_f = floor(a * 2.3283064365386963e-10);
    var lo = u32(clamp(a - hi_f * 4294967296.0, 0.0, 4294967040.0));
    var hi = u32(hi_f);
    if (val < 0.0) {
        lo = ~lo + 1u;
        hi = ~hi + select(0u, 1u, lo == 0u);
    }
    if (lo == 0u && hi == 0u) {
        return;
    }
    let old = atomicAdd(&img[word], lo);
    let carry = select(0u, 1u, old + lo < old);
    let top = hi + carry;
    if (top != 0u) {
        atomicAdd(&img[word + 1u], top);
    }
}

// x · 2^e in two steps (WGSL leaves ldexp undefined for e > 127; e reaches ~190).
fn scaled(x: f32, e: i32) -> f32 {
    return ldexp(ldexp(x, e / 2), e - e / 2);
}

// Adds the particle's share w/S of each channel to pixel (i, j).
fn deposit(s: Splat, i: i32, j: i32, share: f32) {
    let p = u32(j) * P.dims.x + u32(i);
    if ((P.dims.w & TWO) != 0u) {
        add_fixed(4u * p, scaled(share * s.c0 * P.chan.x, P.chan_e.x));
        add_fixed(4u * p + 2u, scaled(share * s.c1 * P.chan.y, P.chan_e.y));
    } else {
        add_fixed(2u * p, scaled(share * s.c0 * P.chan.x, P.chan_e.x));
    }
}

// No sample inside the support (S = 0): the whole mass goes to the pixel under the centre.
fn deposit_centre(s: Splat) {
    if (s.ui >= 0 && s.vi >= 0 && s.ui < i32(P.dims.x) && s.vi < i32(P.dims.y)) {
        deposit(s, s.ui, s.vi, 1.0);
    }
}

fn huge_sum(s: Splat) -> f32 {
    return plane_integral(s.q0sq) / (s.kx * s.ky);
}

@compute @workgroup_size(256)
fn small(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let r = gid.x + gid.y * nwg.x * 256u;
    if (r >= P.range.y) {
        return;
    }
    let i = P.range.x + r;
    let s = make_splat(i);
    if (!s.ok) {
        return;
    }
    let b = bbox(s);
    let c = on_image(b);
    if (c.i0 >= c.i1 || c.j0 >= c.j1) {
        return;
    }
    if (area(b) * pixel_work(s) > SMALL_WORK) {
        let k = atomicAdd(&bigl[0], 1u);
        atomicStore(&bigl[1u + k], i);
        return;
    }
    // S over the whole footprint, off-image pixels included (Kahan: f32 sums of ~1000 terms).
    var sum = 0.0;
    var comp = 0.0;
    for (var j = b.j0; j < b.j1; j++) {
        for (var ii = b.i0; ii < b.i1; ii++) {
            let y = raw(s, ii, j) - comp;
            let t = sum + y;
            comp = (t - sum) - y;
            sum = t;
        }
    }
    if (sum <= 0.0) {
        deposit_centre(s);
        return;
    }
    let inv = 1.0 / sum;
    for (var j = c.j0; j < c.j1; j++) {
        for (var ii = c.i0; ii < c.i1; ii++) {
            let w = raw(s, ii, j);
            if (w > 0.0) {
                deposit(s, ii, j, w * inv);
            }
        }
    }
}

// A grid of workgroups for n items: at most 65535 per dimension.
fn grid_for(n: u32, at: u32) {
    let x = min(max(n, 1u), 65535u);
    args[at] = x;
    args[at + 1u] = select(0u, (n + x - 1u) / x, n > 0u);
    args[at + 2u] = 1u;
}

@compute @workgroup_size(1)
fn size_sums() {
    grid_for(atomicLoad(&bigl[0]), 0u);
}

@compute @workgroup_size(1)
fn size_tasks() {
    grid_for(min(atomicLoad(&tasks[0]), P.range.z), 3u);
}

fn tiles_x(c: Box) -> u32 {
    return u32((c.i1 - c.i0 + TILE - 1) / TILE);
}

var<workgroup> red: array<f32, 256>;
var<workgroup> first_task: u32;

// One large particle: its S and its deposit, or for a huge one its tiles appended to the task
// list.
@compute @workgroup_size(256)
fn big_sum(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
           @builtin(local_invocation_index) lid: u32) {
    let k = wid.x + wid.y * nwg.x;
    let n = atomicLoad(&bigl[0]);
    let live = k < n;
    var s: Splat;
    var b: Box;
    var huge = true;
    if (live) {
        s = make_splat(atomicLoad(&bigl[1u + k]));
        b = bbox(s);
        huge = area(b) > HUGE_AREA || area(b) * pixel_work(s) > HUGE_WORK;
    }
    var sum = 0.0;
    var comp = 0.0;
    if (live && !huge) {
        // Pixel by pixel over the flattened footprint: at most 1024 per thread, whatever its
        // shape.
        let bw = u32(b.i1 - b.i0);
        let na = bw * u32(b.j1 - b.j0);
        for (var q = lid; q < na; q += 256u) {
            let y = raw(s, b.i0 + i32(q % bw), b.j0 + i32(q / bw)) - comp;
            let t = sum + y;
            comp = (t - sum) - y;
            sum = t;
        }
    }
    red[lid] = sum;
    workgroupBarrier();
    for (var st = 128u; st > 0u; st >>= 1u) {
        if (lid < st) {
            red[lid] += red[lid + st];
        }
        workgroupBarrier();
    }
    let total = select(red[0], huge_sum(s), huge);
    if (live && !huge) {
        // Deposited here too (fewer, fuller workgroups than tiles).
        if (total <= 0.0) {
            if (lid == 0u) {
                deposit_centre(s);
            }
        } else {
            let inv = 1.0 / total;
            let c = on_image(b);
            let cw = u32(c.i1 - c.i0);
            let nc = cw * u32(c.j1 - c.j0);
            for (var q = lid; q < nc; q += 256u) {
                let i = c.i0 + i32(q % cw);
                let j = c.j0 + i32(q / cw);
                let w = raw(s, i, j);
                if (w > 0.0) {
                    deposit(s, i, j, w * inv);
                }
            }
        }
    }
    // Huge footprints (up to the whole image) are deposited by tiles.
    if (live && huge && lid == 0u) {
        sums[k] = total;
        let c = on_image(b);
        let nt = tiles_x(c) * u32((c.j1 - c.j0 + TILE - 1) / TILE);
        let old = atomicAdd(&tasks[0], nt);
        // Past the capacity (and so before the count could wrap): flag it, the host retries
        // with fewer particles at a time.
        if (old > P.range.z || nt > P.range.z - old) {
            atomicStore(&tasks[1], 1u);
        }
        first_task = old;
    }
    let base = workgroupUniformLoad(&first_task);
    if (live && huge) {
        let c = on_image(b);
        let nt = tiles_x(c) * u32((c.j1 - c.j0 + TILE - 1) / TILE);
        for (var t = lid; t < nt; t += 256u) {
            let at = base + t;
            if (at < P.range.z) {
                atomicStore(&tasks[2u + 2u * at], k);
                atomicStore(&tasks[3u + 2u * at], t);
            }
        }
    }
}

// One 64 × 64 tile of one large particle's visible footprint: 16 pixels per thread.
@compute @workgroup_size(256)
fn big_deposit(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
               @builtin(local_invocation_index) lid: u32) {
    let task = wid.x + wid.y * nwg.x;
    if (task >= min(atomicLoad(&tasks[0]), P.range.z)) {
        return;
    }
    let k = atomicLoad(&tasks[2u + 2u * task]);
    let t = atomicLoad(&tasks[3u + 2u * task]);
    let s = make_splat(atomicLoad(&bigl[1u + k]));
    let total = sums[k];
    if (total <= 0.0) {
        if (t == 0u && lid == 0u) {
            deposit_centre(s);
        }
        return;
    }
    let c = on_image(bbox(s));
    let nx = tiles_x(c);
    let i0 = c.i0 + TILE * i32(t % nx);
    let j0 = c.j0 + TILE * i32(t / nx);
    let i = i0 + i32(lid % 64u);
    let inv = 1.0 / total;
    if (i >= c.i1) {
        return;
    }
    for (var j = j0 + i32(lid / 64u); j < min(j0 + TILE, c.j1); j += 4) {
        let w = raw(s, i, j);
        if (w > 0.0) {
            deposit(s, i, j, w * inv);
        }
    }
}
