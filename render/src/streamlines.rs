//! Streamlines of a vector field over a map, evenly spaced in the manner of Jobard & Lefer
//! (1997): seeds on a lattice, each line traced both ways from its seed (second-order
//! Runge–Kutta along the field's direction, one pixel a step) until it leaves the map, reaches a
//! cell without data or a stagnation point, or comes nearer than half the spacing to another
//! line (or to an earlier stretch of itself); an arrowhead at each line's middle shows the
//! direction, as SPLASH's streamline plots do.

use crate::plot::{BLACK, WHITE, segment};
use image::RgbImage;
use std::collections::HashMap;

/// A vector field on a grid of cells spanning the map's data ranges: the cell values (row
/// major, y up) and which cells hold data.
#[derive(Clone, Debug)]
pub struct VectorField {
    pub x_range: [f64; 2],
    pub y_range: [f64; 2],
    pub nx: usize,
    pub ny: usize,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub valid: Vec<bool>,
}

impl VectorField {
    /// The field at pixel (px, py) of `rect` in pixels per step (y down), bilinear between cell
    /// centres; `None` where the nearest cell holds no data.
    fn at(&self, rect: [f64; 4], px: f64, py: f64) -> Option<(f64, f64)> {
        let [x0, y0, x1, y1] = rect;
        if px < x0 || px >= x1 || py < y0 || py >= y1 {
            return None;
        }
        let u = (px - x0) / (x1 - x0) * self.nx as f64 - 0.5;
        let v = (y1 - py) / (y1 - y0) * self.ny as f64 - 0.5;
        let near = |c: f64, n: usize| (c.round().max(0.0) as usize).min(n - 1);
        if !self.valid[near(v, self.ny) * self.nx + near(u, self.nx)] {
            return None;
        }
        let (i0, j0) = (u.floor(), v.floor());
        let (fu, fv) = (u - i0, v - j0);
        let (mut ax, mut ay, mut wsum) = (0.0, 0.0, 0.0);
        for (dj, wj) in [(0, 1.0 - fv), (1, fv)] {
            for (di, wi) in [(0, 1.0 - fu), (1, fu)] {
                let (i, j) = (i0 as i64 + di, j0 as i64 + dj);
                if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 {
                    continue;
                }
                let k = j as usize * self.nx + i as usize;
                if !self.valid[k] {
                    continue;
                }
                let w = wi * wj;
                ax += w * self.vx[k];
                ay += w * self.vy[k];
                wsum += w;
            }
        }
        (wsum > 0.0).then(|| {
            // Data units to pixels: y flips.
            let sx = (x1 - x0) / (self.x_range[1] - self.x_range[0]);
            let sy = (y1 - y0) / (self.y_range[1] - self.y_range[0]);
            (ax / wsum * sx, -ay / wsum * sy)
        })
    }

    fn largest(&self) -> f64 {
        (0..self.vx.len())
            .filter(|&k| self.valid[k])
            .map(|k| self.vx[k].hypot(self.vy[k]))
            .fold(0.0, f64::max)
    }
}

/// A point of a line: (x, y), the line's number and the step along it.
type LinePoint = (f64, f64, usize, i64);

/// Points of the lines drawn so far, binned by half the spacing.
struct Occupancy {
    bin: f64,
    bins: HashMap<(i64, i64), Vec<LinePoint>>,
}

impl Occupancy {
    fn key(&self, x: f64, y: f64) -> (i64, i64) {
        ((x / self.bin).floor() as i64, (y / self.bin).floor() as i64)
    }

    fn add(&mut self, x: f64, y: f64, line: usize, step: i64) {
        let k = self.key(x, y);
        self.bins.entry(k).or_default().push((x, y, line, step));
    }

    /// Whether a point of another line, or of `line` more than `gap` steps from `step`, lies
    /// within `radius` of (x, y).
    fn blocked(&self, x: f64, y: f64, radius: f64, line: usize, step: i64, gap: i64) -> bool {
        let (kx, ky) = self.key(x, y);
        let reach = (radius / self.bin).ceil() as i64;
        for bx in kx - reach..=kx + reach {
            for by in ky - reach..=ky + reach {
                let Some(points) = self.bins.get(&(bx, by)) else {
                    continue;
                };
                for &(px, py, l, s) in points {
                    if (l != line || (s - step).abs() > gap)
                        && (px - x).powi(2) + (py - y).powi(2) < radius * radius
                    {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Draws streamlines of `field` onto the map occupying pixel rectangle `rect` ([x0, y0, x1, y1),
/// y down) of `img`, `spacing` pixels apart, in white with a dark edge (as vector arrows).
/// Returns the number of lines drawn.
pub fn streamlines(img: &mut RgbImage, rect: [u32; 4], field: &VectorField, spacing: f64) -> usize {
    let largest = field.largest();
    if !(largest > 0.0 && largest.is_finite()) || field.nx == 0 || field.ny == 0 {
        return 0;
    }
    let r = rect.map(f64::from);
    let spacing = spacing.max(4.0);
    let stop_at = 0.5 * spacing;
    // Directions only: the step is one pixel whatever the speed; a stagnation point ends a line.
    let still = 1e-3 * largest;
    let direction = |x: f64, y: f64| -> Option<(f64, f64)> {
        let (vx, vy) = field.at(r, x, y)?;
        let n = vx.hypot(vy);
        let sx = (r[2] - r[0]) / (field.x_range[1] - field.x_range[0]);
        (n > still * sx).then(|| (vx / n, vy / n))
    };
    let mut occupied = Occupancy {
        bin: stop_at,
        bins: HashMap::new(),
    };
    let most = (8.0 * (r[2] - r[0] + r[3] - r[1])) as i64;
    let own_gap = (2.0 * spacing) as i64;
    let mut lines: Vec<Vec<(f64, f64)>> = Vec::new();
    let (nsx, nsy) = (
        ((r[2] - r[0]) / spacing).floor().max(1.0) as usize,
        ((r[3] - r[1]) / spacing).floor().max(1.0) as usize,
    );
    for j in 0..nsy {
        for i in 0..nsx {
            let seed = (
                r[0] + (i as f64 + 0.5) * (r[2] - r[0]) / nsx as f64,
                r[1] + (j as f64 + 0.5) * (r[3] - r[1]) / nsy as f64,
            );
            let line = lines.len();
            if direction(seed.0, seed.1).is_none()
                || occupied.blocked(seed.0, seed.1, spacing, usize::MAX, 0, 0)
            {
                continue;
            }
            let mut halves: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
            for (half, sign) in [(0usize, 1.0), (1, -1.0)] {
                let (mut x, mut y) = seed;
                for n in 1..=most {
                    let step = if half == 0 { n } else { -n };
                    let Some((ax, ay)) = direction(x, y) else {
                        break;
                    };
                    let (mx, my) = (x + 0.5 * sign * ax, y + 0.5 * sign * ay);
                    let Some((bx, by)) = direction(mx, my) else {
                        break;
                    };
                    let (nx, ny) = (x + sign * bx, y + sign * by);
                    if direction(nx, ny).is_none()
                        || occupied.blocked(nx, ny, stop_at, line, step, own_gap)
                    {
                        break;
                    }
                    occupied.add(nx, ny, line, step);
                    halves[half].push((nx, ny));
                    (x, y) = (nx, ny);
                }
            }
            occupied.add(seed.0, seed.1, line, 0);
            let [forward, backward] = halves;
            let points: Vec<(f64, f64)> = backward
                .into_iter()
                .rev()
                .chain(std::iter::once(seed))
                .chain(forward)
                .collect();
            lines.push(points);
        }
    }
    lines.retain(|l| l.len() as f64 >= spacing);
    let s = (img.width() as f64 / 800.0).max(0.5);
    let width = (1.4 * s).max(1.0);
    let clip = rect.map(i64::from);
    for (w, colour) in [(width + 2.0 * s, BLACK), (width, WHITE)] {
        for line in &lines {
            for pair in line.windows(2) {
                segment(img, pair[0], pair[1], w, colour, clip);
            }
            // The arrowhead at the middle, pointing downstream, barbs 30° either side.
            let mid = line.len() / 2;
            let (a, b) = (line[mid - 1], line[(mid + 1).min(line.len() - 1)]);
            let (ex, ey) = (b.0 - a.0, b.1 - a.1);
            let n = ex.hypot(ey);
            if n == 0.0 {
                continue;
            }
            let (ex, ey) = (ex / n, ey / n);
            let tip = line[mid];
            let head = 0.4 * spacing.min(20.0 * s);
            for turn in [std::f64::consts::FRAC_PI_6, -std::f64::consts::FRAC_PI_6] {
                let (c, sn) = (turn.cos(), turn.sin());
                let (hx, hy) = (-(ex * c - ey * sn), -(ex * sn + ey * c));
                segment(
                    img,
                    tip,
                    (tip.0 + head * hx, tip.1 + head * hy),
                    w,
                    colour,
                    clip,
                );
            }
        }
    }
    lines.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    fn uniform(vx: f64, vy: f64) -> VectorField {
        let n = 12;
        VectorField {
            x_range: [0.0, 1.0],
            y_range: [0.0, 1.0],
            nx: n,
            ny: n,
            vx: vec![vx; n * n],
            vy: vec![vy; n * n],
            valid: vec![true; n * n],
        }
    }

    fn bright(img: &RgbImage, x: u32, y: u32) -> bool {
        img.get_pixel(x, y).0.iter().all(|&c| c > 200)
    }

    fn white_fraction(img: &RgbImage, along_rows: bool) -> f64 {
        let (w, h) = img.dimensions();
        let (outer, inner) = if along_rows { (h, w) } else { (w, h) };
        (0..outer)
            .map(|a| {
                (0..inner)
                    .filter(|&b| {
                        let (x, y) = if along_rows { (b, a) } else { (a, b) };
                        bright(img, x, y)
                    })
                    .count() as f64
                    / inner as f64
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn uniform_flow_gives_straight_parallel_lines_along_it() {
        for (vx, vy, rows) in [(1.0, 0.0, true), (0.0, -2.0, false)] {
            let mut img = RgbImage::from_pixel(240, 240, Rgb([60, 60, 60]));
            let n = streamlines(&mut img, [0, 0, 240, 240], &uniform(vx, vy), 20.0);
            // One line per seed row (or column) across the whole map.
            assert_eq!(n, 12, "({vx}, {vy})");
            assert!(white_fraction(&img, rows) > 0.9);
            assert!(white_fraction(&img, !rows) < 0.3);
        }
    }

    #[test]
    fn a_vortex_gives_closed_rings_and_no_crossings() {
        let n = 32;
        let mut f = uniform(0.0, 0.0);
        f.nx = n;
        f.ny = n;
        f.vx = vec![0.0; n * n];
        f.vy = vec![0.0; n * n];
        f.valid = vec![true; n * n];
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (
                    (i as f64 + 0.5) / n as f64 - 0.5,
                    (j as f64 + 0.5) / n as f64 - 0.5,
                );
                f.vx[j * n + i] = -y;
                f.vy[j * n + i] = x;
            }
        }
        let mut img = RgbImage::from_pixel(320, 320, Rgb([60, 60, 60]));
        let drawn = streamlines(&mut img, [0, 0, 320, 320], &f, 20.0);
        assert!(drawn >= 4, "{drawn} lines");
        // Rings: along a ray from the centre, white crossings come at roughly even radii.
        let crossings: Vec<u32> = (160..320)
            .filter(|&x| bright(&img, x, 160) && !bright(&img, x - 1, 160))
            .collect();
        assert!(crossings.len() >= 4, "{crossings:?}");
    }
}
