//! From grid values to colours: scaling (linear or log), limits (fixed or percentiles), the
//! colour map and what is drawn where there is nothing to show.

use crate::error::{RenderError, Result};
use crate::grid::Grid;
use image::{Rgb, RgbImage};
use phasma_colormaps::Colormap;

/// How values map onto [0, 1] between the limits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scale {
    #[default]
    Linear,
    /// log10; pixels ≤ 0 are drawn in the background colour.
    Log,
}

/// Colour-map limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limits {
    /// Exactly these values (data units, not logs).
    Fixed(f64, f64),
    /// Percentiles of the shown pixels (those > 0 in log scale), e.g. (0.5, 99.5).
    Percentile(f64, f64),
}

impl Default for Limits {
    fn default() -> Self {
        Limits::Percentile(0.5, 99.9)
    }
}

/// Everything that decides a pixel's colour.
#[derive(Clone, Debug)]
pub struct ColourScale {
    pub map: &'static Colormap,
    pub reversed: bool,
    pub scale: Scale,
    pub limits: Limits,
    /// Colour of non-positive (log) or non-finite pixels.
    pub background: [u8; 3],
}

impl Default for ColourScale {
    fn default() -> Self {
        ColourScale {
            map: Colormap::by_name("viridis").expect("viridis is built in"),
            reversed: false,
            scale: Scale::Linear,
            limits: Limits::default(),
            background: [0, 0, 0],
        }
    }
}

impl ColourScale {
    /// A scale using the map called `name` (see `phasma_colormaps::NAMES`).
    pub fn named(name: &str) -> Result<ColourScale> {
        let map = Colormap::by_name(name).ok_or_else(|| {
            RenderError::BadOption(format!(
                "unknown colour map '{name}' (expected one of: {})",
                phasma_colormaps::NAMES.join(", ")
            ))
        })?;
        Ok(ColourScale {
            map,
            ..ColourScale::default()
        })
    }
    pub fn log(mut self) -> Self {
        self.scale = Scale::Log;
        self
    }
    pub fn reversed(mut self, yes: bool) -> Self {
        self.reversed = yes;
        self
    }
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }

    fn shown(&self, v: f64) -> bool {
        v.is_finite() && (self.scale == Scale::Linear || v > 0.0)
    }

    /// The limits in data units for this grid (lo < hi guaranteed).
    pub fn resolve(&self, grid: &Grid) -> Result<(f64, f64)> {
        let (lo, hi) = match self.limits {
            Limits::Fixed(lo, hi) => (lo, hi),
            Limits::Percentile(plo, phi) => {
                if !(0.0..=100.0).contains(&plo) || !(0.0..=100.0).contains(&phi) || plo >= phi {
                    return Err(RenderError::BadOption(format!(
                        "percentile limits ({plo}, {phi}) must satisfy 0 ≤ lo < hi ≤ 100"
                    )));
                }
                let mut v: Vec<f64> = grid
                    .data
                    .iter()
                    .copied()
                    .filter(|&v| self.shown(v))
                    .collect();
                if v.is_empty() {
                    return Ok(match self.scale {
                        Scale::Linear => (0.0, 1.0),
                        Scale::Log => (0.1, 1.0),
                    });
                }
                // Two order statistics: selection, not a full sort.
                let rank = |p: f64| ((p / 100.0) * (v.len() - 1) as f64).round() as usize;
                let (klo, khi) = (rank(plo), rank(phi));
                let hi = *v.select_nth_unstable_by(khi, f64::total_cmp).1;
                let lo = *v[..=khi].select_nth_unstable_by(klo, f64::total_cmp).1;
                (lo, hi)
            }
        };
        if !(lo.is_finite() && hi.is_finite()) || (self.scale == Scale::Log && lo <= 0.0) {
            return Err(RenderError::BadOption(format!(
                "colour limits ({lo}, {hi}) must be finite (and positive in log scale)"
            )));
        }
        // A flat image still gets a usable range.
        if hi > lo {
            Ok((lo, hi))
        } else if self.scale == Scale::Log {
            Ok((lo / 10.0, lo * 10.0))
        } else {
            let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            Ok((lo - d, lo + d))
        }
    }

    /// Position in [0, 1] of `v` between the limits (None: background).
    pub fn position(&self, v: f64, lo: f64, hi: f64) -> Option<f64> {
        if !self.shown(v) {
            return None;
        }
        let t = match self.scale {
            Scale::Linear => (v - lo) / (hi - lo),
            Scale::Log => (v.log10() - lo.log10()) / (hi.log10() - lo.log10()),
        };
        Some(t.clamp(0.0, 1.0))
    }

    /// A function from value to colour for the limits (lo, hi), with the scale's constants
    /// computed once: the same colours as [`ColourScale::colour`], for per-pixel loops.
    pub fn colourer(&self, lo: f64, hi: f64) -> impl Fn(f64) -> [u8; 3] + Sync + '_ {
        let (a, b) = match self.scale {
            Scale::Linear => (lo, hi - lo),
            Scale::Log => (lo.log10(), hi.log10() - lo.log10()),
        };
        move |v: f64| {
            if !self.shown(v) {
                return self.background;
            }
            let x = match self.scale {
                Scale::Linear => v,
                Scale::Log => v.log10(),
            };
            self.colour_at(((x - a) / b).clamp(0.0, 1.0))
        }
    }

    /// The colour at position t ∈ [0, 1] of the map.
    pub fn colour_at(&self, t: f64) -> [u8; 3] {
        self.map.rgb8(t, self.reversed)
    }

    /// The colour of a value.
    pub fn colour(&self, v: f64, lo: f64, hi: f64) -> [u8; 3] {
        match self.position(v, lo, hi) {
            Some(t) => self.colour_at(t),
            None => self.background,
        }
    }

    /// The grid as an RGB image, one pixel per grid cell, top row = largest y.
    pub fn to_image(&self, grid: &Grid) -> Result<(RgbImage, (f64, f64))> {
        let (lo, hi) = self.resolve(grid)?;
        let (w, h) = (grid.width as u32, grid.height as u32);
        let colour = self.colourer(lo, hi);
        let img = RgbImage::from_fn(w, h, |x, y| {
            let j = grid.height - 1 - y as usize;
            Rgb(colour(grid.at(x as usize, j)))
        });
        Ok((img, (lo, hi)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(data: Vec<f64>) -> Grid {
        Grid {
            width: data.len(),
            height: 1,
            x_range: [0.0, 1.0],
            y_range: [0.0, 1.0],
            data,
        }
    }

    #[test]
    fn limits_and_log_background() {
        let g = grid((0..101).map(|i| i as f64).collect());
        let c = ColourScale::default().with_limits(Limits::Percentile(10.0, 90.0));
        assert_eq!(c.resolve(&g).unwrap(), (10.0, 90.0));
        let c = ColourScale::default()
            .log()
            .with_limits(Limits::Fixed(1.0, 100.0));
        assert_eq!(c.position(10.0, 1.0, 100.0), Some(0.5));
        assert_eq!(c.colour(0.0, 1.0, 100.0), c.background);
        assert_eq!(c.colour(-3.0, 1.0, 100.0), c.background);
        assert!(
            ColourScale::default()
                .log()
                .with_limits(Limits::Fixed(0.0, 1.0))
                .resolve(&g)
                .is_err()
        );
        assert!(ColourScale::named("nope").is_err());
    }
}
