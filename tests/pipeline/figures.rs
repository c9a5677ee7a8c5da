//! SPLASH's figure kinds beyond the plain map, each checked in the decoded PNG for what would be
//! missing without it.

use crate::common::fresh_dir;
use phasma::render_files::{self, RenderRequest};
use std::path::Path;

/// A 16³ lattice filling the unit cube, moving uniformly with velocity `v`, as a CSV table.
fn moving_lattice(path: &Path, v: [f64; 3]) {
    let n = 16;
    let mut csv = String::from("x,y,z,m,h,vx,vy,vz\n");
    for k in 0..n * n * n {
        let (i, j, l) = (k % n, (k / n) % n, k / (n * n));
        let c = |a: usize| (a as f64 + 0.5) / n as f64;
        csv += &format!(
            "{},{},{},{},{},{},{},{}\n",
            c(i),
            c(j),
            c(l),
            1.0 / (n * n * n) as f64,
            1.2 / n as f64,
            v[0],
            v[1],
            v[2]
        );
    }
    std::fs::write(path, csv).unwrap();
}

fn render_bare(file: &Path, out: &Path, extra: &[&str]) -> image::RgbImage {
    let mut sets: Vec<String> = [
        "name=map",
        "style=bare",
        "pixels=[256, 256]",
        "extent=[0, 1, 0, 1]",
        "limits=[0.5, 1.5]",
    ]
    .iter()
    .chain(extra)
    .map(|s| s.to_string())
    .collect();
    sets.push("colour_map=viridis".into());
    render_files::run(&RenderRequest {
        files: vec![file.to_path_buf()],
        sets,
        out: out.to_path_buf(),
        ..RenderRequest::default()
    })
    .unwrap();
    image::open(out.join("map_00000.png")).unwrap().to_rgb8()
}

/// The pixels of cell (i, j) (of 8 × 8, j from the bottom) that the arrows changed: their
/// x and y extents, and the y extent of the cell's left and right thirds.
fn arrow_in_cell(with: &image::RgbImage, without: &image::RgbImage, i: u32, j: u32) -> [u32; 4] {
    let size = with.width() / 8;
    let (x0, y0) = (i * size, with.height() - (j + 1) * size);
    let changed: Vec<(u32, u32)> = (x0..x0 + size)
        .flat_map(|x| (y0..y0 + size).map(move |y| (x, y)))
        .filter(|&(x, y)| with.get_pixel(x, y) != without.get_pixel(x, y))
        .collect();
    assert!(!changed.is_empty(), "no arrow in cell ({i}, {j})");
    let extent = |pts: &mut dyn Iterator<Item = u32>| {
        let v: Vec<u32> = pts.collect();
        v.iter().max().unwrap_or(&0) - v.iter().min().unwrap_or(&0)
    };
    let third = size / 3;
    [
        extent(&mut changed.iter().map(|p| p.0)),
        extent(&mut changed.iter().map(|p| p.1)),
        extent(&mut changed.iter().filter(|p| p.0 < x0 + third).map(|p| p.1)),
        extent(
            &mut changed
                .iter()
                .filter(|p| p.0 >= x0 + 2 * third)
                .map(|p| p.1),
        ),
    ]
}

#[test]
fn velocity_arrows_lie_along_the_flow_with_their_heads_downstream() {
    let dir = fresh_dir("figures-vectors");
    let plain_file = dir.join("still.csv");
    moving_lattice(&plain_file, [1.0, 0.0, 0.0]);
    let without = render_bare(&plain_file, &dir.join("plain"), &[]);
    let with = render_bare(
        &plain_file,
        &dir.join("arrows"),
        &["vectors=velocity", "vector_cells=8"],
    );
    // Along +x: long in x, short in y, the head (the wider end) on the right.
    let [wx, wy, left, right] = arrow_in_cell(&with, &without, 3, 3);
    assert!(wx > 2 * wy, "x extent {wx}, y extent {wy}");
    assert!(
        wx > 20,
        "the longest arrow spans most of its 32-pixel cell ({wx})"
    );
    assert!(
        right > left,
        "head at the right: y extents {left} (left) and {right} (right)"
    );
    // Along −y (the same lattice moving down): long in y.
    let down = dir.join("down.csv");
    moving_lattice(&down, [0.0, -1.0, 0.0]);
    let with_down = render_bare(
        &down,
        &dir.join("arrows-down"),
        &["vectors=velocity", "vector_cells=8"],
    );
    let [dx, dy, ..] = arrow_in_cell(&with_down, &without, 3, 3);
    assert!(dy > 2 * dx, "x extent {dx}, y extent {dy}");
    // Vectors over a profile are refused, naming the render.
    let e = render_files::run(&RenderRequest {
        files: vec![plain_file.clone()],
        sets: vec!["type=profile".into(), "vectors=velocity".into()],
        out: dir.join("profile"),
        ..RenderRequest::default()
    })
    .map(|_| ())
    .unwrap_err();
    assert!(e.contains("vectors are drawn over maps"), "{e}");
}

#[test]
fn contour_lines_lie_where_the_map_crosses_their_level() {
    let dir = fresh_dir("figures-contours");
    // A Gaussian cloud: a 24³ lattice over [−1, 1]³ whose masses fall off as exp(−r²/2σ²).
    let (n, sigma) = (24, 0.3);
    let mut csv = String::from("x,y,z,m,h\n");
    for k in 0..n * n * n {
        let (i, j, l) = (k % n, (k / n) % n, k / (n * n));
        let c = |a: usize| -1.0 + 2.0 * (a as f64 + 0.5) / n as f64;
        let r2 = c(i) * c(i) + c(j) * c(j) + c(l) * c(l);
        let m = (-r2 / (2.0 * sigma * sigma)).exp() / (n * n * n) as f64;
        csv += &format!("{},{},{},{m},{}\n", c(i), c(j), c(l), 2.4 / n as f64);
    }
    let file = dir.join("cloud.csv");
    std::fs::write(&file, csv).unwrap();
    let plain = render_bare(
        &file,
        &dir.join("plain"),
        &["raw=true", "extent=[-1, 1, -1, 1]"],
    );
    let ((w, h), grid) = phasma_render::output::read_npy(dir.join("plain/map_00000.npy")).unwrap();
    let peak = grid.iter().copied().fold(0.0, f64::max);
    let level = 0.5 * peak;
    let with = render_bare(
        &file,
        &dir.join("contoured"),
        &[
            "extent=[-1, 1, -1, 1]",
            "contours=map",
            &format!("contour_levels=[{level}]"),
        ],
    );
    // Image pixel (x, y down) is grid cell (x, h − 1 − y).
    let value = |x: i64, y: i64| -> Option<f64> {
        (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h)
            .then(|| grid[(h - 1 - y as usize) * w + x as usize])
    };
    let mut changed = 0;
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            if with.get_pixel(x as u32, y as u32) == plain.get_pixel(x as u32, y as u32) {
                continue;
            }
            changed += 1;
            // Within the line's half-width of the crossing: the level lies between the values
            // around the pixel.
            let near: Vec<f64> = (-3..=3)
                .flat_map(|dy| (-3..=3).map(move |dx| (dx, dy)))
                .filter_map(|(dx, dy)| value(x + dx, y + dy))
                .collect();
            let (lo, hi) = near
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            assert!(
                lo <= level && level <= hi,
                "pixel ({x}, {y}) changed, but the map there is {lo:.3e} to {hi:.3e} and the level {level:.3e}"
            );
        }
    }
    // The line goes round the cloud: more pixels than the circle's circumference.
    let radius_px = {
        // Where the map falls to half its peak along the middle row.
        let row = h / 2;
        let above = (0..w).filter(|&i| grid[row * w + i] >= level).count();
        above as f64 / 2.0
    };
    assert!(
        changed as f64 > 2.0 * std::f64::consts::PI * radius_px,
        "{changed} pixels for a circle of radius {radius_px} px"
    );
}
