//! Projections: column density and line-of-sight averages of any quantity (3D data), or direct
//! renders of 2D data (the same sums with the 2D kernel in place of the projected one).

use crate::backend::{Target, on_gpu};
use crate::error::{RenderError, Result};
use crate::grid::Grid;
use crate::job::Job;
use crate::levels::deposit;
use crate::particles::{Particles, RenderOptions, make_splats};
use crate::tables::{Profile, ProfileKind};
use crate::view::View;

/// How a projected quantity A is weighted along the line of sight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Weighting {
    /// ∫ A dz = Σ m/ρ A F/h².
    ColumnIntegral,
    /// ∫ ρ A dz / ∫ ρ dz = Σ m A F / Σ m F (SPLASH's default for quantities other than density).
    #[default]
    DensityWeighted,
    /// Normalised interpolation: Σ m/ρ A F / Σ m/ρ F (off by default, as in SPLASH).
    Normalised,
}

fn profile_for(p: &Particles, opts: &RenderOptions) -> Result<&'static Profile> {
    match p.dim {
        3 => Ok(Profile::get(opts.kernel, ProfileKind::Projected)),
        2 => Ok(Profile::get(opts.kernel, ProfileKind::Kernel2D)),
        1 => Err(RenderError::BadOption(
            "1D data has no image: draw it with plot::line_plot".into(),
        )),
        d => Err(RenderError::BadDimension(d)),
    }
}

fn grid(view: &View, data: Vec<f64>) -> Grid {
    Grid {
        width: view.width,
        height: view.height,
        x_range: view.x_range,
        y_range: view.y_range,
        data,
    }
}

/// Column density Σ m F(|R − R_b|/h_b)/h_b² (3D data) or surface density Σ m W₂ (2D data).
/// Each particle puts exactly its mass into the plane (Σ pixel × area).
pub fn column_density(p: &Particles, view: &View, opts: &RenderOptions) -> Result<Grid> {
    column_density_on(Target::Options, p, view, opts)
}

pub(crate) fn column_density_on(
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
        slice: false,
        volume: false,
        quantity: false,
        two: false,
    };
    if let Some(img) = on_gpu(target, p, None, job, view, opts, prof)? {
        return Ok(grid(view, img));
    }
    let splats = make_splats::<1>(p, view, prof, false, |b, _| [p.mass[b]]);
    let img = deposit(
        &splats,
        prof,
        &view.geom(),
        opts.mode,
        opts.tile,
        opts.multilevel,
    );
    Ok(grid(view, img.into_iter().map(|[v]| v).collect()))
}

/// Projection of any quantity `a` (one value per particle) with the given weighting.
pub fn project(
    p: &Particles,
    a: &[f64],
    weighting: Weighting,
    view: &View,
    opts: &RenderOptions,
) -> Result<Grid> {
    project_on(Target::Options, p, a, weighting, view, opts)
}

pub(crate) fn project_on(
    target: Target,
    p: &Particles,
    a: &[f64],
    weighting: Weighting,
    view: &View,
    opts: &RenderOptions,
) -> Result<Grid> {
    let need_rho = weighting != Weighting::DensityWeighted;
    p.validate(need_rho)?;
    view.validate()?;
    opts.validate()?;
    p.check_quantity(a)?;
    let prof = profile_for(p, opts)?;
    let job = Job {
        slice: false,
        volume: weighting != Weighting::DensityWeighted,
        quantity: true,
        two: weighting != Weighting::ColumnIntegral,
    };
    if let Some(img) = on_gpu(target, p, Some(a), job, view, opts, prof)? {
        return Ok(grid(view, img));
    }
    let g = view.geom();
    let data = match weighting {
        Weighting::ColumnIntegral => {
            let s = make_splats::<1>(p, view, prof, false, |b, _| [p.mass[b] / p.rho[b] * a[b]]);
            deposit(&s, prof, &g, opts.mode, opts.tile, opts.multilevel)
                .into_iter()
                .map(|[v]| v)
                .collect()
        }
        Weighting::DensityWeighted | Weighting::Normalised => {
            let s = make_splats::<2>(p, view, prof, false, |b, _| {
                let w = if weighting == Weighting::Normalised {
                    p.mass[b] / p.rho[b]
                } else {
                    p.mass[b]
                };
                [w * a[b], w]
            });
            ratio(deposit(&s, prof, &g, opts.mode, opts.tile, opts.multilevel))
        }
    };
    Ok(grid(view, data))
}

/// Numerator over denominator, 0 where nothing was deposited.
pub(crate) fn ratio(img: Vec<[f64; 2]>) -> Vec<f64> {
    img.into_iter()
        .map(|[n, d]| if d > 0.0 { n / d } else { 0.0 })
        .collect()
}

pub(crate) fn grid_for(view: &View, data: Vec<f64>) -> Grid {
    grid(view, data)
}

/// The projections on a given GPU renderer (whatever `opts.backend` says).
#[cfg(feature = "gpu")]
impl crate::gpu::GpuRenderer {
    /// [`column_density`](crate::column_density) on this renderer (whatever `opts.backend`).
    pub fn column_density(
        &mut self,
        p: &Particles,
        view: &View,
        opts: &RenderOptions,
    ) -> Result<Grid> {
        column_density_on(Target::Renderer(self), p, view, opts)
    }

    /// [`project`](crate::project()) on this renderer.
    pub fn project(
        &mut self,
        p: &Particles,
        a: &[f64],
        weighting: Weighting,
        view: &View,
        opts: &RenderOptions,
    ) -> Result<Grid> {
        project_on(Target::Renderer(self), p, a, weighting, view, opts)
    }
}
