//! The particle data a render reads: plain slices, structure of arrays, as the solver stores them
//! and as PHANTOM dumps give them. Nothing is copied until a render prepares its splats.

use crate::error::{RenderError, Result};
use crate::kernel::Kernel;
use crate::splat::Mode;
use crate::tiles::DEFAULT_TILE;

/// Borrowed particle arrays. Positions are separate x, y, z slices; for 2D data pass `z` empty,
/// for 1D data `y` and `z` empty. `rho` is only needed for quantities other than density (the
/// volume element m/ρ) and may be empty otherwise.
#[derive(Clone, Copy, Debug)]
pub struct Particles<'a> {
    pub dim: usize,
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub mass: &'a [f64],
    pub h: &'a [f64],
    pub rho: &'a [f64],
}

impl<'a> Particles<'a> {
    /// 3D particles without densities.
    pub fn new_3d(x: &'a [f64], y: &'a [f64], z: &'a [f64], mass: &'a [f64], h: &'a [f64]) -> Self {
        Particles {
            dim: 3,
            x,
            y,
            z,
            mass,
            h,
            rho: &[],
        }
    }

    /// 2D particles (x, y) without densities.
    pub fn new_2d(x: &'a [f64], y: &'a [f64], mass: &'a [f64], h: &'a [f64]) -> Self {
        Particles {
            dim: 2,
            x,
            y,
            z: &[],
            mass,
            h,
            rho: &[],
        }
    }

    /// Add densities (needed to render quantities other than density).
    pub fn with_density(mut self, rho: &'a [f64]) -> Self {
        self.rho = rho;
        self
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Check lengths, h > 0 and (if `need_rho`) ρ > 0. Cheap next to a render.
    /// Checks that a per-particle quantity has one value per particle.
    pub fn check_quantity(&self, a: &[f64]) -> Result<()> {
        if a.len() != self.len() {
            return Err(RenderError::LengthMismatch {
                name: "quantity",
                got: a.len(),
                expected: self.len(),
            });
        }
        Ok(())
    }

    pub fn validate(&self, need_rho: bool) -> Result<()> {
        if !(1..=3).contains(&self.dim) {
            return Err(RenderError::BadDimension(self.dim));
        }
        let n = self.x.len();
        let check = |name: &'static str, a: &[f64], needed: bool| {
            if needed && a.len() != n {
                Err(RenderError::LengthMismatch {
                    name,
                    got: a.len(),
                    expected: n,
                })
            } else {
                Ok(())
            }
        };
        check("y", self.y, self.dim >= 2)?;
        check("z", self.z, self.dim == 3)?;
        check("mass", self.mass, true)?;
        check("h", self.h, true)?;
        check("rho", self.rho, need_rho)?;
        for (name, a, used) in [
            ("x", self.x, true),
            ("y", self.y, self.dim >= 2),
            ("z", self.z, self.dim == 3),
            ("mass", self.mass, true),
        ] {
            if used
                && let Some((index, &value)) = a.iter().enumerate().find(|(_, v)| !v.is_finite())
            {
                return Err(RenderError::NotFinite { name, index, value });
            }
        }
        if let Some((index, &value)) = self
            .h
            .iter()
            .enumerate()
            .find(|(_, h)| !(h.is_finite() && **h > 0.0))
        {
            return Err(RenderError::BadSmoothingLength { index, value });
        }
        if need_rho
            && let Some((index, &value)) = self
                .rho
                .iter()
                .enumerate()
                .find(|(_, r)| !(r.is_finite() && **r > 0.0))
        {
            return Err(RenderError::BadDensity { index, value });
        }
        Ok(())
    }

    /// Particle b's position (zeros for the axes the data lack).
    #[inline]
    pub fn pos(&self, b: usize) -> glam::DVec3 {
        glam::DVec3::new(
            self.x[b],
            if self.dim >= 2 { self.y[b] } else { 0.0 },
            if self.dim == 3 { self.z[b] } else { 0.0 },
        )
    }
}

/// Options common to every interpolation.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    pub kernel: Kernel,
    pub mode: Mode,
    /// Tile side in pixels for the parallel deposit (speed only; results do not depend on it
    /// beyond rounding).
    pub tile: usize,
    /// Fast mode only: `Some(H)` draws each particle whose smoothing length spans at least 2H
    /// pixels on a coarser grid, with pixels 2^L times larger such that h spans H to 2H of them,
    /// and interpolates the coarse grids back onto the image (six-point Lagrange, mass-conserving,
    /// non-negative). The work per large particle becomes ~H² instead of ~h², at a relative cost
    /// in accuracy of ~(1/H)⁴ (figures at [`H_MIN`](crate::H_MIN), the default). `None`: every particle is
    /// sampled at every pixel centre of the image. Must be at least 1.
    pub multilevel: Option<f64>,
    /// Which renderer draws ([`Backend::Cpu`](crate::Backend) unless asked). The GPU draws the
    /// same sums; its fast mode always samples the image itself (`multilevel` is a CPU option).
    pub backend: crate::Backend,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            kernel: Kernel::CubicM4,
            mode: Mode::Fast,
            tile: DEFAULT_TILE,
            multilevel: Some(crate::levels::H_MIN),
            backend: crate::Backend::Cpu,
        }
    }
}

impl RenderOptions {
    /// The kernel; a `multilevel` still at the old kernel's default moves to the new one's
    /// ([`default_h_min`](crate::default_h_min)).
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        if self.multilevel == Some(crate::levels::default_h_min(self.kernel)) {
            self.multilevel = Some(crate::levels::default_h_min(kernel));
        }
        self.kernel = kernel;
        self
    }
    pub fn with_backend(mut self, backend: crate::Backend) -> Self {
        self.backend = backend;
        self
    }
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }
    /// See [`RenderOptions::multilevel`]; `None` gives the single-level fast mode.
    pub fn with_multilevel(mut self, h_min: Option<f64>) -> Self {
        self.multilevel = h_min;
        self
    }

    pub(crate) fn validate(&self) -> Result<()> {
        if let Some(h) = self.multilevel
            && !(h.is_finite() && h >= 1.0)
        {
            return Err(RenderError::BadOption(format!(
                "multilevel = {h}: the smoothing length must span at least 1 coarse pixel"
            )));
        }
        Ok(())
    }
}

/// Turn particles into splats for `view`: position in pixel units, h, the slice offset (if
/// `slice`), and C channel masses from `mass_of(b, h, plane_integral)`.
pub(crate) fn make_splats<const C: usize>(
    p: &Particles,
    view: &crate::view::View,
    prof: &crate::tables::Profile,
    slice: bool,
    mass_of: impl Fn(usize, f64) -> [f64; C] + Sync,
) -> Vec<crate::splat::Splat<C>> {
    use rayon::prelude::*;
    let g = view.geom();
    let r2 = prof.radius2;
    (0..p.len())
        .into_par_iter()
        .map(|b| {
            let r = view.to_view(p.pos(b));
            let h = p.h[b];
            let q0sq = if slice && p.dim == 3 {
                let dz = (r.z - view.slice_z) / h;
                dz * dz
            } else {
                0.0
            };
            // Off the slice: nothing to deposit (a zero mass is skipped by the deposit).
            let plane = if q0sq >= r2 {
                0.0
            } else {
                prof.plane_integral(q0sq)
            };
            crate::splat::Splat {
                u: (r.x - g.xmin) / g.dx,
                v: (r.y - g.ymin) / g.dy,
                h,
                q0sq: q0sq.min(r2),
                mass: mass_of(b, plane),
            }
        })
        .collect()
}
