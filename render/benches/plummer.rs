//! Renderer benchmark on a Plummer sphere (scale radius 1, mass 1, truncated at r < 5).
//!
//!     CARGO_TARGET_DIR=/work/target-render cargo bench -p phasma-render --bench plummer
//!     … -- --quick          (N = 1e5 only)
//!     … -- --n 1000000 --res 1024 --runs 5   (one size)
//!     … -- --lattice-only   (only the lattice case below)
//!     … -- --single-level   (fast mode without the multi-level deposit; `--h-min H` to set H_MIN)
//!
//! Set-up (not timed): N equal-mass particles from a fixed seed, ρ = 32 m / (4π/3 r₃₂³) with r₃₂
//! the distance to the 32nd nearest neighbour (kd-tree below), h = 1.2 (m/ρ)^(1/3).
//! Timed: one `column_density` (projection along z) or `slice_density` (z = 0) call over ±6.5 in
//! x and y, fast and exact modes, 1 and 2 threads; the median of several runs is reported.
//!
//! Last, a uniform cubic lattice of 36³ = 46 656 particles filling [0, 1]³ (h = 1.2 × spacing,
//! about 17 pixels), seen whole on 512² pixels: a projection along z and the slice z = 0.5.

use phasma_render::{Mode, Particles, RenderOptions, View, column_density, slice_density};
use std::time::Instant;

/// SplitMix64.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn plummer(n: usize, seed: u64) -> [Vec<f64>; 3] {
    let mut rng = Rng(seed);
    let (mut x, mut y, mut z) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    while x.len() < n {
        // Inverse of the enclosed mass M(r) = r³/(1 + r²)^(3/2), then reject r ≥ 5.
        let u: f64 = rng.uniform().max(1e-300);
        let r = 1.0 / (u.powf(-2.0 / 3.0) - 1.0).sqrt();
        if r >= 5.0 {
            continue;
        }
        let cth = 2.0 * rng.uniform() - 1.0;
        let phi = 2.0 * std::f64::consts::PI * rng.uniform();
        let sth = (1.0 - cth * cth).sqrt();
        x.push(r * sth * phi.cos());
        y.push(r * sth * phi.sin());
        z.push(r * cth);
    }
    [x, y, z]
}

/// A kd-tree over points for k-nearest-neighbour distances (set-up only).
struct KdTree<'a> {
    pts: &'a [[f64; 3]],
    idx: Vec<u32>,
    nodes: Vec<Node>,
}
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    start: u32,
    end: u32,
    left: u32, // 0 = leaf
    right: u32,
}

impl<'a> KdTree<'a> {
    fn new(pts: &'a [[f64; 3]]) -> Self {
        let mut t = KdTree {
            pts,
            idx: (0..pts.len() as u32).collect(),
            nodes: Vec::new(),
        };
        t.build(0, pts.len());
        t
    }
    fn build(&mut self, start: usize, end: usize) -> u32 {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &i in &self.idx[start..end] {
            for d in 0..3 {
                lo[d] = lo[d].min(self.pts[i as usize][d]);
                hi[d] = hi[d].max(self.pts[i as usize][d]);
            }
        }
        let id = self.nodes.len() as u32;
        self.nodes.push(Node {
            lo,
            hi,
            start: start as u32,
            end: end as u32,
            left: 0,
            right: 0,
        });
        if end - start > 16 {
            let d = (0..3)
                .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
                .unwrap();
            let mid = (start + end) / 2;
            let pts = self.pts;
            self.idx[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
                pts[a as usize][d].total_cmp(&pts[b as usize][d])
            });
            let l = self.build(start, mid);
            let r = self.build(mid, end);
            self.nodes[id as usize].left = l;
            self.nodes[id as usize].right = r;
        }
        id
    }
    /// Distance to the k-th nearest other point.
    fn kth_distance(&self, q: [f64; 3], self_index: u32, k: usize) -> f64 {
        let mut best: Vec<f64> = Vec::with_capacity(k + 1); // sorted squared distances
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            let d2 = self.box_distance2(n, q);
            if best.len() == k && d2 >= best[k - 1] {
                continue;
            }
            if node.left == 0 {
                for &i in &self.idx[node.start as usize..node.end as usize] {
                    if i == self_index {
                        continue;
                    }
                    let p = self.pts[i as usize];
                    let r2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                    if best.len() < k || r2 < best[k - 1] {
                        let at = best.partition_point(|&b| b < r2);
                        best.insert(at, r2);
                        best.truncate(k);
                    }
                }
            } else {
                // Nearer child last, so that it is searched first.
                let (l, r) = (node.left, node.right);
                let dl = self.box_distance2(l, q);
                let dr = self.box_distance2(r, q);
                if dl < dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        best[k - 1].sqrt()
    }
    fn box_distance2(&self, n: u32, q: [f64; 3]) -> f64 {
        let node = &self.nodes[n as usize];
        (0..3)
            .map(|d| (node.lo[d] - q[d]).max(0.0).max(q[d] - node.hi[d]).powi(2))
            .sum()
    }
}

struct Data {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    m: Vec<f64>,
    h: Vec<f64>,
}

fn setup(n: usize) -> Data {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let [x, y, z] = plummer(n, 20261212);
    let pts: Vec<[f64; 3]> = (0..n).map(|i| [x[i], y[i], z[i]]).collect();
    let tree = KdTree::new(&pts);
    let m = 1.0 / n as f64;
    let h: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            let r32 = tree.kth_distance(pts[i], i as u32, 32);
            let rho = 32.0 * m / (4.0 / 3.0 * std::f64::consts::PI * r32.powi(3));
            1.2 * (m / rho).cbrt()
        })
        .collect();
    eprintln!("set-up of N = {n}: {:.1} s", t0.elapsed().as_secs_f64());
    Data {
        x,
        y,
        z,
        m: vec![m; n],
        h,
    }
}

/// CPU time (user + system) of this process so far, from /proc/self/stat (10 ms ticks).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the ")" that closes the command name: utime and stime are the 12th and 13th.
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse::<usize>().ok())
    };
    let quick = args.iter().any(|a| a == "--quick");
    let sizes: Vec<usize> = match arg("--n") {
        Some(n) => vec![n],
        None if quick => vec![100_000],
        None => vec![100_000, 1_000_000],
    };
    let resolutions: Vec<usize> = arg("--res").map(|r| vec![r]).unwrap_or(vec![512, 1024]);
    let runs = arg("--runs").unwrap_or(5);
    let threads_list: Vec<usize> = arg("--threads").map(|t| vec![t]).unwrap_or(vec![1, 2]);
    let only_fast = args.iter().any(|a| a == "--fast-only");
    let lattice_only = args.iter().any(|a| a == "--lattice-only");
    let modes: &[Mode] = if only_fast {
        &[Mode::Fast]
    } else {
        &[Mode::Fast, Mode::Exact]
    };
    let tile = arg("--tile");
    // `--single-level`: every particle on the image (the fast mode before multi-level deposits);
    // `--h-min H`: multi-level with this H_MIN.
    let multilevel = if args.iter().any(|a| a == "--single-level") {
        None
    } else {
        let h = args
            .iter()
            .position(|a| a == "--h-min")
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse::<f64>().ok());
        Some(h.unwrap_or(phasma_render::H_MIN))
    };
    println!(
        "| N | pixels | mode | render | threads | median wall time [s] | fastest [s] | CPU time per run [s] | particles/s (median) | mass in image |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for &n in sizes.iter().filter(|_| !lattice_only) {
        let d = setup(n);
        let p = Particles::new_3d(&d.x, &d.y, &d.z, &d.m, &d.h);
        for &res in &resolutions {
            let view = View::square([0.0, 0.0], 6.5, res);
            let dx = 13.0 / res as f64;
            let touched: f64 =
                d.h.iter()
                    .map(|h| std::f64::consts::PI * (2.0 * h / dx).powi(2))
                    .sum();
            let rows: f64 = d.h.iter().map(|h| 4.0 * h / dx + 1.0).sum();
            eprintln!("{res}²: projected footprints cover {touched:.3e} pixels in {rows:.3e} rows");
            let case = Case {
                label: format!("{n:.0e}"),
                p: &p,
                view: &view,
                slice_z: 0.0,
                res,
            };
            case.time(modes, &threads_list, runs, tile, multilevel);
        }
    }
    // A uniform cubic lattice of 36³ = 46 656 particles in [0, 1]³, h = 1.2 × spacing, seen whole
    // on 512² pixels: h ≈ 17 pixels for every particle (the in-situ Sedov frames' regime).
    let d = lattice(36);
    let p = Particles::new_3d(&d.x, &d.y, &d.z, &d.m, &d.h);
    let res = 512;
    let view = View::new([0.0, 1.0], [0.0, 1.0], res, res);
    let case = Case {
        label: "4.7e4 lattice".into(),
        p: &p,
        view: &view,
        slice_z: 0.5,
        res,
    };
    case.time(modes, &threads_list, runs, tile, multilevel);
}

/// 36³-style cubic lattice in [0, 1]³: n³ particles at the cell centres, total mass 1.
fn lattice(n: usize) -> Data {
    let s = 1.0 / n as f64;
    let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                x.push((i as f64 + 0.5) * s);
                y.push((j as f64 + 0.5) * s);
                z.push((k as f64 + 0.5) * s);
            }
        }
    }
    let np = x.len();
    Data {
        x,
        y,
        z,
        m: vec![1.0 / np as f64; np],
        h: vec![1.2 * s; np],
    }
}

/// One data set and view, timed as a projection and a slice in each mode and thread count.
struct Case<'a> {
    label: String,
    p: &'a Particles<'a>,
    view: &'a View,
    slice_z: f64,
    res: usize,
}

impl Case<'_> {
    fn time(
        &self,
        modes: &[Mode],
        threads_list: &[usize],
        runs: usize,
        tile: Option<usize>,
        multilevel: Option<f64>,
    ) {
        let (n, res) = (self.p.len(), self.res);
        for &mode in modes {
            for kind in ["projection", "slice"] {
                for &threads in threads_list {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .unwrap();
                    let mut opts = RenderOptions::default()
                        .with_mode(mode)
                        .with_multilevel(multilevel);
                    if let Some(t) = tile {
                        opts.tile = t;
                    }
                    let mut times = Vec::new();
                    let cpu0 = cpu_seconds();
                    let mut mass = 0.0;
                    let cut = self.view.clone().with_slice(self.slice_z);
                    for _ in 0..runs {
                        let t = Instant::now();
                        let g = pool.install(|| {
                            if kind == "projection" {
                                column_density(self.p, self.view, &opts)
                            } else {
                                slice_density(self.p, &cut, &opts)
                            }
                        });
                        times.push(t.elapsed().as_secs_f64());
                        mass = g.unwrap().integral();
                    }
                    let cpu = (cpu_seconds() - cpu0) / runs as f64;
                    let fastest = times.iter().copied().fold(f64::INFINITY, f64::min);
                    let tm = median(times);
                    let (kind, mass_str) = if kind == "projection" {
                        (kind.to_string(), format!("{mass:.9}"))
                    } else {
                        (format!("slice z={}", self.slice_z), "–".into())
                    };
                    println!(
                        "| {} | {res}² | {mode:?} | {kind} | {threads} | {tm:.3} | {fastest:.3} | {cpu:.3} | {:.2e} | {mass_str} |",
                        self.label,
                        n as f64 / tm
                    );
                }
            }
        }
    }
}
