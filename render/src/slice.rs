//! Cross sections through the plane z' = `view.slice_z` (3D data): Σ m/ρ A W(|r − r_b|, h_b),
//! optionally normalised by Σ m/ρ W. For 2D data the plane is the data's own (the same sums with
//! the 2D kernel).

use crate::backend::{Target, on_gpu};
use crate::error::{RenderError, Result};
use crate::grid::Grid;
use crate::job::Job;
use crate::levels::deposit;
use crate::particles::{Particles, RenderOptions, make_splats};
use crate::project::{grid_for, ratio};
use crate::tables::{Profile, ProfileKind};
use crate::view::View;

fn profile_for(p: &Particles, opts: &RenderOptions) -> Result<&'static Profile> {
    match p.dim {
        3 => Ok(Profile::get(opts.kernel, ProfileKind::Kernel3D)),
        2 => Ok(Profile::get(opts.kernel, ProfileKind::Kernel2D)),
        1 => Err(RenderError::BadOption(
            "1D data has no cross section: draw it with plot::line_plot".into(),
        )),
        d => Err(RenderError::BadDimension(d)),
    }
}

/// Density in the plane: Σ m W (no ρ needed).
pub fn slice_density(p: &Particles, view: &View, opts: &RenderOptions) -> Result<Grid> {
    slice_density_on(Target::Options, p, view, opts)
}

pub(crate) fn slice_density_on(
    target: Target,
    p: &Particles,
    view: &View,
    opts: &RenderOptions,
) -> Result<Grid> {
    p.validate(false)?;
    view.validate()?;
    opts.validate()?;
    let prof = profile_for(p, opts)?;
    let job = Job {
        slice: true,
        volume: false,
        quantity: false,
        two: false,
    };
    if let Some(img) = on_gpu(target, p, None, job, view, opts, prof)? {
        return Ok(grid_for(view, img));
    }
    // The plane integral of m W(√(R² + dz²), h) is m/h · ∫ g(q² + q0²) d²q (2D: m).
    let dim = p.dim;
    let s = make_splats::<1>(p, view, prof, true, |b, plane| {
        [if dim == 3 {
            p.mass[b] / p.h[b] * plane
        } else {
            p.mass[b]
        }]
    });
    let img = deposit(
        &s,
        prof,
        &view.geom(),
        opts.mode,
        opts.tile,
        opts.multilevel,
    );
    Ok(grid_for(view, img.into_iter().map(|[v]| v).collect()))
}

/// Any quantity `a` in the plane: Σ m/ρ A W, divided by Σ m/ρ W if `normalise`.
pub fn slice(
    p: &Particles,
    a: &[f64],
    normalise: bool,
    view: &View,
    opts: &RenderOptions,
) -> Result<Grid> {
    slice_on(Target::Options, p, a, normalise, view, opts)
}

pub(crate) fn slice_on(
    target: Target,
    p: &Particles,
    a: &[f64],
    normalise: bool,
    view: &View,
    opts: &RenderOptions,
) -> Result<Grid> {
    p.validate(true)?;
    view.validate()?;
    opts.validate()?;
    p.check_quantity(a)?;
    let prof = profile_for(p, opts)?;
    let job = Job {
        slice: true,
        volume: true,
        quantity: true,
        two: normalise,
    };
    if let Some(img) = on_gpu(target, p, Some(a), job, view, opts, prof)? {
        return Ok(grid_for(view, img));
    }
    let dim = p.dim;
    let vol = |b: usize, plane: f64| {
        let v = p.mass[b] / p.rho[b];
        if dim == 3 { v / p.h[b] * plane } else { v }
    };
    let g = view.geom();
    let data = if normalise {
        let s = make_splats::<2>(p, view, prof, true, |b, plane| {
            let v = vol(b, plane);
            [v * a[b], v]
        });
        ratio(deposit(&s, prof, &g, opts.mode, opts.tile, opts.multilevel))
    } else {
        let s = make_splats::<1>(p, view, prof, true, |b, plane| [vol(b, plane) * a[b]]);
        deposit(&s, prof, &g, opts.mode, opts.tile, opts.multilevel)
            .into_iter()
            .map(|[v]| v)
            .collect()
    };
    Ok(grid_for(view, data))
}

/// The cross sections on a given GPU renderer (whatever `opts.backend` says).
#[cfg(feature = "gpu")]
impl crate::gpu::GpuRenderer {
    /// [`slice_density`](crate::slice_density) on this renderer.
    pub fn slice_density(
        &mut self,
        p: &Particles,
        view: &View,
        opts: &RenderOptions,
    ) -> Result<Grid> {
        slice_density_on(Target::Renderer(self), p, view, opts)
    }

    /// [`slice`](crate::slice()) on this renderer.
    pub fn slice(
        &mut self,
        p: &Particles,
        a: &[f64],
        normalise: bool,
        view: &View,
        opts: &RenderOptions,
    ) -> Result<Grid> {
        slice_on(Target::Renderer(self), p, a, normalise, view, opts)
    }
}
