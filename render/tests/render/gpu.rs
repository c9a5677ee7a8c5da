//! The GPU backend against the CPU renderer on the same data: fast-mode pixels above 1e-3 of the
//! maximum within 1e-4 relative and the mass within 1e-5 (the CPU's single-level fast mode is the
//! same sum, computed in f64), for projections, slices, rotated views, 2D data and chunked
//! uploads; exact mode within its own accuracy; and the fallback when no adapter exists.
//!
//! These run wherever wgpu finds an adapter (in CI: Mesa's lavapipe, a CPU Vulkan). Without one
//! they say so and pass, unless PHASMA_REQUIRE_GPU=1 (set by .ci/run), which makes that a failure.

use super::common::Rng;
use phasma_render::gpu::{GpuConfig, GpuRenderer};
use phasma_render::{
    Backend, Grid, Kernel, Mode, Particles, RenderError, RenderOptions, View, Weighting,
};
use std::sync::MutexGuard;

fn gpu() -> Option<MutexGuard<'static, GpuRenderer>> {
    match phasma_render::gpu::shared(true) {
        Ok(g) => Some(g),
        Err(e) => {
            let required = std::env::var("PHASMA_REQUIRE_GPU").is_ok_and(|v| v == "1");
            assert!(!required, "PHASMA_REQUIRE_GPU=1 but: {e}");
            eprintln!("skipped: no GPU adapter ({e}); install mesa-vulkan-drivers for lavapipe");
            None
        }
    }
}

struct Data {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    h: Vec<f64>,
    m: Vec<f64>,
    rho: Vec<f64>,
    /// A smooth field to render: 1 + x + y² − z/2.
    a: Vec<f64>,
}

impl Data {
    fn plummer(n: usize) -> Data {
        let (x, y, z, h, m) = phasma_render::plummer::plummer(n);
        let rho: Vec<f64> = h.iter().map(|h| m * (1.2 / h).powi(3)).collect();
        let a = (0..n)
            .map(|k| 1.0 + x[k] + y[k] * y[k] - 0.5 * z[k])
            .collect();
        Data {
            m: vec![m; n],
            x,
            y,
            z,
            h,
            rho,
            a,
        }
    }
    fn p(&self) -> Particles<'_> {
        Particles::new_3d(&self.x, &self.y, &self.z, &self.m, &self.h).with_density(&self.rho)
    }
}

/// (largest relative difference over pixels above 1e-3 of the CPU's maximum, relative mass
/// difference).
fn compare(cpu: &Grid, gpu: &Grid) -> (f64, f64) {
    assert_eq!(cpu.data.len(), gpu.data.len());
    let peak = cpu.data.iter().fold(0f64, |m, v| m.max(v.abs()));
    let worst = cpu
        .data
        .iter()
        .zip(&gpu.data)
        .filter(|(c, _)| c.abs() > 1e-3 * peak)
        .map(|(c, g)| ((g - c) / c).abs())
        .fold(0.0, f64::max);
    let mass = (gpu.integral() - cpu.integral()).abs() / cpu.integral().abs();
    (worst, mass)
}

fn fast() -> RenderOptions {
    RenderOptions::default().with_multilevel(None)
}

fn check(what: &str, cpu: &Grid, gpu: &Grid, pixel: f64, mass: f64) {
    let (w, m) = compare(cpu, gpu);
    eprintln!("{what}: pixels {w:.2e}, mass {m:.2e}");
    assert!(w <= pixel, "{what}: pixels differ by {w:.3e} > {pixel:e}");
    assert!(m <= mass, "{what}: mass differs by {m:.3e} > {mass:e}");
}

#[test]
fn column_density_agrees_for_every_kernel() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(30_000);
    // ±3 so that particles cross the image's edges.
    let view = View::square([0.2, -0.1], 3.0, 256);
    for k in Kernel::ALL {
        let opts = fast().with_kernel(k);
        let cpu = phasma_render::column_density(&d.p(), &view, &opts).unwrap();
        let gpu = g.column_density(&d.p(), &view, &opts).unwrap();
        check(&format!("column {k:?}"), &cpu, &gpu, 1e-4, 1e-5);
    }
}

#[test]
fn projections_and_slices_agree() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(30_000);
    let view = View::square([0.0, 0.0], 2.5, 200).with_slice(0.15);
    let o = fast();
    let p = d.p();
    for w in [
        Weighting::ColumnIntegral,
        Weighting::DensityWeighted,
        Weighting::Normalised,
    ] {
        let cpu = phasma_render::project(&p, &d.a, w, &view, &o).unwrap();
        let gpu = g.project(&p, &d.a, w, &view, &o).unwrap();
        check(&format!("projection {w:?}"), &cpu, &gpu, 1e-4, 1e-5);
    }
    let cpu = phasma_render::slice_density(&p, &view, &o).unwrap();
    let gpu = g.slice_density(&p, &view, &o).unwrap();
    check("slice density", &cpu, &gpu, 1e-4, 1e-5);
    for normalise in [false, true] {
        let cpu = phasma_render::slice(&p, &d.a, normalise, &view, &o).unwrap();
        let gpu = g.slice(&p, &d.a, normalise, &view, &o).unwrap();
        check(
            &format!("slice normalised={normalise}"),
            &cpu,
            &gpu,
            1e-4,
            1e-5,
        );
    }
}

#[test]
fn rotated_views_agree() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(30_000);
    let view = View::new([-2.0, 3.0], [-1.5, 2.0], 200, 140)
        .with_euler(0.4, -0.7, 1.1)
        .with_origin([0.3, -0.2, 0.1])
        .with_slice(-0.2);
    let o = fast().with_kernel(Kernel::QuinticM6);
    let p = d.p();
    let cpu = phasma_render::column_density(&p, &view, &o).unwrap();
    let gpu = g.column_density(&p, &view, &o).unwrap();
    check("rotated column", &cpu, &gpu, 1e-4, 1e-5);
    let cpu = phasma_render::slice(&p, &d.a, true, &view, &o).unwrap();
    let gpu = g.slice(&p, &d.a, true, &view, &o).unwrap();
    check("rotated slice", &cpu, &gpu, 1e-4, 1e-5);
}

#[test]
fn two_dimensional_data_agree() {
    let Some(mut g) = gpu() else { return };
    let mut rng = Rng(7);
    let n = 40_000;
    let x: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
    let y: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
    let m = vec![1.0 / n as f64; n];
    let h: Vec<f64> = (0..n).map(|_| 0.006 + 0.01 * rng.uniform()).collect();
    let p = Particles::new_2d(&x, &y, &m, &h);
    let view = View::new([0.1, 0.9], [0.0, 1.0], 256, 320);
    let o = fast();
    let cpu = phasma_render::column_density(&p, &view, &o).unwrap();
    let gpu = g.column_density(&p, &view, &o).unwrap();
    check("2D density", &cpu, &gpu, 1e-4, 1e-5);
}

#[test]
fn chunked_upload_gives_the_same_image_bit_for_bit() {
    if gpu().is_none() {
        return;
    }
    let d = Data::plummer(40_000);
    let view = View::square([0.0, 0.0], 3.0, 160).with_euler(0.2, 0.3, 0.4);
    let o = fast();
    let mut one = GpuRenderer::new(&GpuConfig::default()).unwrap();
    let mut many = GpuRenderer::new(&GpuConfig {
        max_chunk: Some(7_777),
        ..GpuConfig::default()
    })
    .unwrap();
    let a = one.column_density(&d.p(), &view, &o).unwrap();
    let b = many.column_density(&d.p(), &view, &o).unwrap();
    assert_eq!(one.stats().last_chunks, 1);
    assert_eq!(many.stats().last_chunks, 6);
    assert_eq!(a, b, "the image depends on the chunking");
    // And it matches the CPU as the unchunked one does.
    let cpu = phasma_render::column_density(&d.p(), &view, &o).unwrap();
    check("chunked column", &cpu, &b, 1e-4, 1e-5);
    let s1 = one.slice(&d.p(), &d.a, true, &view, &o).unwrap();
    let s2 = many.slice(&d.p(), &d.a, true, &view, &o).unwrap();
    assert_eq!(s1, s2);
}

#[test]
fn only_changed_arrays_are_uploaded() {
    if gpu().is_none() {
        return;
    }
    let mut g = GpuRenderer::new(&GpuConfig::default()).unwrap();
    let mut d = Data::plummer(20_000);
    let n = d.x.len() as u64;
    let o = fast();
    let up = |g: &GpuRenderer| g.stats().uploaded_bytes;
    g.column_density(&d.p(), &View::square([0.0, 0.0], 2.0, 128), &o)
        .unwrap();
    // x, y, z as (hi, lo) pairs, h and m.
    assert_eq!(up(&g), n * (3 * 8 + 4 + 4));
    let before = up(&g);
    let rotated = View::square([0.0, 0.0], 2.0, 128).with_euler(0.5, 0.1, 0.0);
    g.column_density(&d.p(), &rotated, &o).unwrap();
    assert_eq!(up(&g), before, "a new view uploaded particle data");
    g.project(&d.p(), &d.a, Weighting::DensityWeighted, &rotated, &o)
        .unwrap();
    assert_eq!(up(&g) - before, 4 * n, "a quantity is one f32 segment");
    let before = up(&g);
    d.x[123] += 1e-3;
    g.column_density(&d.p(), &rotated, &o).unwrap();
    assert_eq!(
        up(&g) - before,
        8 * n,
        "a moved particle re-uploads its coordinate only"
    );
}

#[test]
fn images_are_reproducible_bit_for_bit() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(30_000);
    let view = View::square([0.0, 0.0], 2.0, 200);
    let a = g.column_density(&d.p(), &view, &fast()).unwrap();
    let b = g.column_density(&d.p(), &view, &fast()).unwrap();
    assert_eq!(a, b);
}

#[test]
fn exact_mode_agrees_within_its_accuracy() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(30_000);
    // Pixels both larger and smaller than h.
    let view = View::square([0.0, 0.0], 4.0, 300).with_slice(0.1);
    let o = RenderOptions::default().with_mode(Mode::Exact);
    let cpu = phasma_render::column_density(&d.p(), &view, &o).unwrap();
    let gpu = g.column_density(&d.p(), &view, &o).unwrap();
    check("exact column", &cpu, &gpu, 1e-3, 1e-5);
    let cpu = phasma_render::slice_density(&d.p(), &view, &o).unwrap();
    let gpu = g.slice_density(&d.p(), &view, &o).unwrap();
    check("exact slice", &cpu, &gpu, 1e-3, 1e-5);
}

#[test]
fn million_particles_keep_their_mass_at_1024() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(1_000_000);
    // The whole sphere (r < 5) is in view: the image holds the total mass, 1.
    let view = View::square([0.0, 0.0], 8.0, 1024);
    let img = g.column_density(&d.p(), &view, &fast()).unwrap();
    let mass = img.integral();
    eprintln!(
        "1e6 particles at 1024²: mass {mass:.12} ({:.2e})",
        mass - 1.0
    );
    assert!((mass - 1.0).abs() < 1e-5, "mass {mass}");
}

#[test]
fn auto_falls_back_and_gpu_without_adapter_is_an_error() {
    let hidden = GpuConfig {
        hide_adapters: true,
        ..GpuConfig::default()
    };
    match GpuRenderer::new(&hidden) {
        Err(RenderError::NoGpu(why)) => assert!(why.contains("hidden"), "{why}"),
        other => panic!("expected NoGpu, got {:?}", other.err()),
    }
    // The library's default is the CPU; its choice resolves without a device.
    assert_eq!(RenderOptions::default().backend, Backend::Cpu);
    assert_eq!(
        phasma_render::resolve(Backend::Cpu).unwrap(),
        phasma_render::Resolved::Cpu { reason: None }
    );
}

#[test]
fn signed_quantities_and_non_square_pixels_agree() {
    let Some(mut g) = gpu() else { return };
    let d = Data::plummer(20_000);
    // A velocity-like field of both signs, and pixels three times taller than wide.
    let vx: Vec<f64> = d.x.iter().zip(&d.y).map(|(x, y)| y - 0.5 * x).collect();
    let view = View::new([-2.0, 2.0], [-3.0, 3.0], 240, 120);
    let o = fast();
    let p = d.p();
    for w in [Weighting::ColumnIntegral, Weighting::DensityWeighted] {
        let cpu = phasma_render::project(&p, &vx, w, &view, &o).unwrap();
        let gpu = g.project(&p, &vx, w, &view, &o).unwrap();
        // Relative to the largest |value|: a signed field crosses zero, where relative errors
        // of single pixels mean nothing.
        let peak = cpu.data.iter().fold(0f64, |m, v| m.max(v.abs()));
        let worst = cpu
            .data
            .iter()
            .zip(&gpu.data)
            .map(|(c, g)| (g - c).abs() / peak)
            .fold(0.0, f64::max);
        eprintln!("signed {w:?}: {worst:.2e} of the peak");
        assert!(worst < 1e-5, "{w:?}: {worst:e}");
    }
    let cpu = phasma_render::column_density(&p, &view, &o).unwrap();
    let gpu = g.column_density(&p, &view, &o).unwrap();
    check("non-square pixels", &cpu, &gpu, 1e-4, 1e-5);
}

#[test]
fn single_particles_of_every_size_agree() {
    let Some(mut g) = gpu() else { return };
    // From a fraction of a pixel to footprints of millions of pixels (the per-thread, the
    // per-workgroup and the tiled paths, and the analytic normalisation of huge ones).
    let n = 512;
    let view = View::square([0.0, 0.0], 0.5, n);
    for hpx in [0.3, 2.0, 10.0, 60.0, 200.0, 600.0, 1500.0] {
        let h = vec![hpx / n as f64];
        let (x, y, z, m) = (vec![0.1], vec![-0.05], vec![0.02], vec![1.0]);
        let p = Particles::new_3d(&x, &y, &z, &m, &h);
        for mode in [Mode::Fast, Mode::Exact] {
            let o = fast().with_mode(mode);
            let cpu = phasma_render::column_density(&p, &view, &o).unwrap();
            let gpu = g.column_density(&p, &view, &o).unwrap();
            let peak = cpu.data.iter().fold(0f64, |a, &b| a.max(b));
            let worst = cpu
                .data
                .iter()
                .zip(&gpu.data)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                / peak;
            let mass = (gpu.integral() - cpu.integral()).abs() / cpu.integral();
            eprintln!("h = {hpx} px, {mode:?}: {worst:.2e} of the peak, mass {mass:.2e}");
            let bound = if mode == Mode::Fast { 1e-5 } else { 1e-3 };
            assert!(
                worst < bound && mass < 1e-5,
                "h = {hpx} px {mode:?}: {worst:e}, {mass:e}"
            );
        }
    }
}

#[test]
fn one_renderer_serves_2d_and_3d_data_in_turn() {
    if gpu().is_none() {
        return;
    }
    let mut g = GpuRenderer::new(&GpuConfig::default()).unwrap();
    let d = Data::plummer(10_000);
    let view = View::square([0.0, 0.0], 2.0, 128).with_euler(0.3, 0.2, 0.1);
    let o = fast();
    let three = d.p();
    let two = Particles::new_2d(&d.x, &d.y, &d.m, &d.h);
    for p in [&three, &two, &three, &two] {
        let cpu = phasma_render::column_density(p, &view, &o).unwrap();
        let gpu = g.column_density(p, &view, &o).unwrap();
        check(&format!("{}D in turn", p.dim), &cpu, &gpu, 1e-4, 1e-5);
    }
    // A bad quantity is an error naming the particle, and the renderer goes on afterwards.
    let mut bad = d.a.clone();
    bad[17] = f64::NAN;
    let e = g
        .project(&three, &bad, Weighting::DensityWeighted, &view, &o)
        .unwrap_err();
    assert!(e.to_string().contains("particle 17"), "{e}");
    let cpu = phasma_render::column_density(&three, &view, &o).unwrap();
    let gpu = g.column_density(&three, &view, &o).unwrap();
    check("after an error", &cpu, &gpu, 1e-4, 1e-5);
}

#[test]
fn images_beyond_the_devices_limit_are_an_error_that_says_so() {
    let Some(mut g) = gpu() else { return };
    let (x, y, z, m, h) = (vec![0.0], vec![0.0], vec![0.0], vec![1.0], vec![0.001]);
    let p = Particles::new_3d(&x, &y, &z, &m, &h);
    // 2 channels × 8 bytes × 2^28 pixels = 4 GiB: more than a storage binding holds on lavapipe
    // (and on most devices); where it fits, the image must be right.
    let view = View::new([-1.0, 1.0], [-1.0, 1.0], 1 << 14, 1 << 14);
    let a = vec![1.0];
    match g.project(&p, &a, Weighting::DensityWeighted, &view, &fast()) {
        Err(RenderError::Gpu(why)) => assert!(why.contains("largest storage binding"), "{why}"),
        // A density-weighted 1 is 1 wherever the particle reaches.
        Ok(img) => {
            let top = img.data.iter().copied().fold(0.0, f64::max);
            assert!((top - 1.0).abs() < 1e-6, "{top}");
        }
        Err(other) => panic!("unexpected error {other}"),
    }
    // And the renderer goes on.
    let small = View::square([0.0, 0.0], 0.01, 64);
    let img = g.column_density(&p, &small, &fast()).unwrap();
    assert!((img.integral() - 1.0).abs() < 1e-5);
}
