//! `phasma bench render`: time per frame of the renderer's backends side by side on the same
//! data (a Plummer sphere, column density, fast mode, the matrix's ±3 view).
//!
//! Columns: the CPU renderer as the pipeline runs it (multi-level fast mode), the CPU's
//! single-level fast mode (the sum the GPU computes), and the GPU twice: with new particle data
//! every frame (as during a run: fingerprints, f32 conversion and upload included) and with the
//! same data seen from a new view (nothing uploaded). Each is the median of `runs` frames after
//! one warm-up frame; GPU runs on a software adapter (lavapipe) use one frame, for time. The
//! GPU's image is checked against the single-level CPU image (largest relative difference over
//! pixels above 1e-3 of the peak).

use super::median;
#[cfg(feature = "gpu")]
use phasma_render::gpu::GpuRenderer;
use phasma_render::{Grid, Particles, RenderOptions, View};
use std::time::Instant;

fn timed<T>(f: impl FnOnce() -> Result<T, String>) -> Result<(T, f64), String> {
    let t0 = Instant::now();
    let r = f()?;
    Ok((r, t0.elapsed().as_secs_f64()))
}

#[cfg(feature = "gpu")]
fn worst_difference(cpu: &Grid, gpu: &Grid) -> f64 {
    let peak = cpu.data.iter().fold(0f64, |m, v| m.max(v.abs()));
    cpu.data
        .iter()
        .zip(&gpu.data)
        .filter(|(c, _)| c.abs() > 1e-3 * peak)
        .map(|(c, g)| ((g - c) / c).abs())
        .fold(0.0, f64::max)
}

/// Runs the table and prints it (markdown) with the adapter's name.
pub fn render_backends(quick: bool, runs: usize, threads: usize) -> Result<(), String> {
    let (counts, sizes): (&[usize], &[usize]) = if quick {
        (&[20_000], &[128, 256])
    } else {
        (&[1_000_000, 10_000_000], &[1024, 2048])
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    #[cfg(feature = "gpu")]
    let mut gpu = phasma_render::gpu::shared(true).ok();
    #[cfg(feature = "gpu")]
    let adapter = gpu.as_ref().map(|g| g.adapter().to_string());
    #[cfg(not(feature = "gpu"))]
    let adapter: Option<String> = None;
    match &adapter {
        Some(a) => println!("GPU adapter: {a}"),
        None => println!("no GPU adapter (or built without the gpu feature): CPU columns only"),
    }
    println!("CPU: {threads} threads; medians of {runs} frames after a warm-up frame\n");
    println!(
        "| particles | image | CPU multi-level (s) | CPU single-level (s) | GPU, new data (s) | GPU, same data (s) | CPU / GPU (new data) | GPU vs CPU single-level |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for &n in counts {
        let (x, y, z, h, mass) = phasma_render::plummer::plummer(n);
        let m = vec![mass; n];
        // A copy shifted by a rounding's worth: different bits (a full upload), the same image.
        let x2: Vec<f64> = x.iter().map(|v| v + 1e-12).collect();
        let sets = [
            Particles::new_3d(&x, &y, &z, &m, &h),
            Particles::new_3d(&x2, &y, &z, &m, &h),
        ];
        for &size in sizes {
            let view = View::new([-3.0, 3.0], [-3.0, 3.0], size, size);
            let cpu_frames = |opts: RenderOptions| -> Result<(Grid, f64), String> {
                let mut times = Vec::new();
                let mut img = None;
                for k in 0..=runs {
                    let (g, t) = timed(|| {
                        pool.install(|| phasma_render::column_density(&sets[0], &view, &opts))
                            .map_err(|e| e.to_string())
                    })?;
                    if k > 0 {
                        times.push(t);
                    }
                    img = Some(g);
                }
                Ok((img.expect("frames"), median(times)))
            };
            let (_, t_multi) = cpu_frames(RenderOptions::default())?;
            let (single, t_single) = cpu_frames(RenderOptions::default().with_multilevel(None))?;
            let mut cells = vec![format!("{t_multi:.3}"), format!("{t_single:.3}")];
            #[cfg(feature = "gpu")]
            if let Some(g) = gpu.as_mut() {
                let turned = view.clone().with_euler(0.0, 0.0, 1e-9);
                let frame = Frame {
                    sets: &sets,
                    view: &view,
                    turned: &turned,
                    large: n * size * size > 1_000_000 * 1024 * 1024,
                };
                cells.extend(gpu_columns(g, &frame, runs, t_multi, &single)?);
            }
            #[cfg(not(feature = "gpu"))]
            let _ = &single;
            cells.resize(6, String::new());
            println!("| {n} | {size}² | {} |", cells.join(" | "));
        }
    }
    Ok(())
}

/// One case's data and views for the GPU columns.
#[cfg(feature = "gpu")]
struct Frame<'a> {
    /// The same particles twice, with different bits (so that each frame uploads).
    sets: &'a [Particles<'a>; 2],
    view: &'a View,
    /// The view turned by a hair (a new view of the same data).
    turned: &'a View,
    /// Too costly on a software adapter for a same-data frame as well.
    large: bool,
}

/// The GPU's four columns: new data, same data, the CPU's speed over it, the difference from
/// the single-level CPU image.
#[cfg(feature = "gpu")]
fn gpu_columns(
    g: &mut GpuRenderer,
    f: &Frame,
    runs: usize,
    t_multi: f64,
    single: &Grid,
) -> Result<Vec<String>, String> {
    let opts = RenderOptions::default();
    let draw = |g: &mut GpuRenderer, p: &Particles, v: &View| {
        timed(|| g.column_density(p, v, &opts).map_err(|e| e.to_string()))
    };
    let (first, t_first) = draw(g, &f.sets[1], f.view)?;
    let (mut fresh, mut same) = (Vec::new(), Vec::new());
    if g.adapter().software {
        // Minutes per frame: the first frame (new data) once, and the same data from a new view
        // where that is affordable.
        fresh.push(t_first);
        if !f.large {
            same.push(draw(g, &f.sets[1], f.turned)?.1);
        }
    } else {
        for k in 0..runs {
            fresh.push(draw(g, &f.sets[k % 2], f.view)?.1);
            let v = if k % 2 == 0 { f.turned } else { f.view };
            same.push(draw(g, &f.sets[k % 2], v)?.1);
        }
    }
    let tf = median(fresh);
    Ok(vec![
        format!("{tf:.3}"),
        if same.is_empty() {
            "–".into()
        } else {
            format!("{:.3}", median(same))
        },
        format!("{:.2}", t_multi / tf),
        format!("{:.1e}", worst_difference(single, &first)),
    ])
}
