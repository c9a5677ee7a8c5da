//! Particle lattices for initial conditions.
//!
//! The close-packed (hexagonal close-packed, ABAB stacking) lattice follows PHANTOM's
//! `set_unifdis` 'closepacked' layout, offsets included, so that our shock tubes start from the
//! same particle positions as PHANTOM's: rows spaced dx √3/2 with alternate rows shifted dx/2,
//! layers spaced dx √6/3 with alternate layers shifted (dx/2, dy/3). Every particle's twelve
//! nearest neighbours then sit at exactly dx.

use crate::dim::V1;
use glam::{DVec2, DVec3};

/// Row spacing of the close-packed lattice per unit dx.
pub const CLOSE_PACKED_DY: f64 = 0.866_025_403_784_438_6; // √3/2
/// Layer spacing of the close-packed lattice per unit dx.
pub const CLOSE_PACKED_DZ: f64 = 0.816_496_580_927_726; // √6/3

/// Number density of a close-packed lattice of spacing dx: √2 / dx³.
pub fn close_packed_number_density(dx: f64) -> f64 {
    std::f64::consts::SQRT_2 / (dx * dx * dx)
}

/// Evenly spaced points x = xmin + (i + ½) dx, i < n.
pub fn line(xmin: f64, n: usize, dx: f64) -> Vec<V1> {
    (0..n).map(|i| V1(xmin + (i as f64 + 0.5) * dx)).collect()
}

/// A square lattice of nx × ny points starting at `min` (cell-centred).
pub fn square(min: DVec2, nx: usize, ny: usize, dx: f64) -> Vec<DVec2> {
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            out.push(min + DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
        }
    }
    out
}

/// A triangular (2D close-packed) lattice: rows dx √3/2 apart, alternate rows shifted by dx/2.
/// `ny` must be even for the lattice to tile a periodic box of height ny dx √3/2.
pub fn triangular(min: DVec2, nx: usize, ny: usize, dx: f64) -> Vec<DVec2> {
    let dy = dx * CLOSE_PACKED_DY;
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        let shift = if j % 2 == 0 { 0.25 } else { 0.75 };
        for i in 0..nx {
            out.push(min + DVec2::new((i as f64 + shift) * dx, (j as f64 + 0.5) * dy));
        }
    }
    out
}

/// A simple cubic lattice of nx × ny × nz points starting at `min` (cell-centred).
pub fn cubic(min: DVec3, n: [usize; 3], dx: f64) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                out.push(
                    min + DVec3::new(
                        (i as f64 + 0.5) * dx,
                        (j as f64 + 0.5) * dx,
                        (k as f64 + 0.5) * dx,
                    ),
                );
            }
        }
    }
    out
}

/// A close-packed lattice of `n[0]` particles per row, `n[1]` rows, `n[2]` layers, in the box
/// starting at `min` of size (`n[0]` dx, `n[1]` dx √3/2, `n[2]` dx √6/3). `n[1]` and `n[2]` must be
/// even to tile a periodic box.
pub fn close_packed(min: DVec3, n: [usize; 3], dx: f64) -> Vec<DVec3> {
    let dy = dx * CLOSE_PACKED_DY;
    let dz = dx * CLOSE_PACKED_DZ;
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for k in 0..n[2] {
        let layer_odd = k % 2 == 1;
        for j in 0..n[1] {
            // Alternate rows shift by dx/2; odd layers shift a further dx/2 in x and dy/3 in y.
            let row_shift = if (j % 2 == 1) != layer_odd { 0.5 } else { 0.0 };
            let y = min.y + (j as f64 + 1.0 / 6.0 + if layer_odd { 1.0 / 3.0 } else { 0.0 }) * dy;
            let z = min.z + (k as f64 + 0.5) * dz;
            for i in 0..n[0] {
                let x = min.x + (i as f64 + 0.25 + row_shift) * dx;
                out.push(DVec3::new(x, y, z));
            }
        }
    }
    out
}

/// A close-packed lattice of spacing 2 radius / `across` centred on the origin (by its mean: the
/// rows are staggered) and cut to the sphere of `radius`: the set-up of self-gravitating spheres.
pub fn sphere(across: usize, radius: f64) -> Vec<DVec3> {
    let dx = 2.0 * radius / across as f64;
    // Rows and layers are closer than dx: more of them to span the diameter.
    let cells = across + 2;
    let count = |spacing: f64| (cells as f64 / spacing).ceil() as usize;
    let counts = [cells, count(CLOSE_PACKED_DY), count(CLOSE_PACKED_DZ)];
    let x = close_packed(DVec3::splat(-0.5 * cells as f64 * dx), counts, dx);
    let centre = x.iter().copied().sum::<DVec3>() / x.len() as f64;
    x.into_iter()
        .map(|x| x - centre)
        .filter(|x| x.length() < radius)
        .collect()
}

/// A `sphere` lattice stretched radially (PHANTOM's stretch map) so that the particle with a
/// fraction f of the particles inside it sits at `radius_of(f)`, the radius that holds a fraction
/// f of the wanted profile's mass: equal-mass particles then follow the profile.
pub fn stretched_sphere(across: usize, radius_of: impl Fn(f64) -> f64) -> Vec<DVec3> {
    let mut x = sphere(across, 1.0);
    // Rank by radius: the k-th particle's share of the mass is (k + ½)/N.
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].length().total_cmp(&x[b].length()));
    let n = x.len() as f64;
    for (rank, &i) in order.iter().enumerate() {
        let r0 = x[i].length();
        if r0 > 0.0 {
            x[i] *= radius_of((rank as f64 + 0.5) / n) / r0;
        }
    }
    x
}
