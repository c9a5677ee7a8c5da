//! SPLASH's figure kinds beyond the plain map, each checked in the decoded PNG for what would be
//! missing without it.

use crate::common::fresh_dir;
use phasma::render_files::{self, RenderRequest};
use std::path::Path;

/// An n³ lattice filling the unit cube (mass 1 in all, h = 1.2 spacings) as a CSV table, with
/// `extra` columns of the same value for every particle.
fn lattice_csv(n: usize, extra: &[(&str, f64)]) -> String {
    let names: Vec<&str> = extra.iter().map(|e| e.0).collect();
    let mut csv = format!(
        "x,y,z,m,h{}\n",
        names.iter().map(|n| format!(",{n}")).collect::<String>()
    );
    let values: String = extra.iter().map(|e| format!(",{}", e.1)).collect();
    for k in 0..n * n * n {
        let (i, j, l) = (k % n, (k / n) % n, k / (n * n));
        let c = |a: usize| (a as f64 + 0.5) / n as f64;
        csv += &format!(
            "{},{},{},{},{}{values}\n",
            c(i),
            c(j),
            c(l),
            1.0 / (n * n * n) as f64,
            1.2 / n as f64
        );
    }
    csv
}

/// A 16³ lattice filling the unit cube, moving uniformly with velocity `v`, as a CSV table.
fn moving_lattice(path: &Path, v: [f64; 3]) {
    let csv = lattice_csv(16, &[("vx", v[0]), ("vy", v[1]), ("vz", v[2])]);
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

/// The largest fraction of changed pixels along any row (`rows`) or column of the map.
fn changed_fraction(with: &image::RgbImage, without: &image::RgbImage, rows: bool) -> f64 {
    let (w, h) = with.dimensions();
    let (outer, inner) = if rows { (h, w) } else { (w, h) };
    (0..outer)
        .map(|a| {
            let n = (0..inner)
                .filter(|&b| {
                    let (x, y) = if rows { (b, a) } else { (a, b) };
                    with.get_pixel(x, y) != without.get_pixel(x, y)
                })
                .count();
            n as f64 / inner as f64
        })
        .fold(0.0, f64::max)
}

#[test]
fn streamlines_run_along_the_flow_across_the_map() {
    let dir = fresh_dir("figures-streamlines");
    let without = {
        let f = dir.join("still.csv");
        moving_lattice(&f, [1.0, 0.0, 0.0]);
        render_bare(&f, &dir.join("plain"), &[])
    };
    let lines = |v: [f64; 3], name: &str| {
        let f = dir.join(format!("{name}.csv"));
        moving_lattice(&f, v);
        render_bare(
            &f,
            &dir.join(name),
            &[
                "vectors=velocity",
                "vector_style=streamlines",
                "vector_cells=8",
            ],
        )
    };
    // Along x: lines run the whole width of the map (a row almost all changed), and no column is.
    let along_x = lines([2.0, 0.0, 0.0], "along-x");
    assert!(changed_fraction(&along_x, &without, true) > 0.9);
    assert!(changed_fraction(&along_x, &without, false) < 0.4);
    // Along −y: the other way round.
    let along_y = lines([0.0, -0.5, 0.0], "along-y");
    assert!(changed_fraction(&along_y, &without, false) > 0.9);
    assert!(changed_fraction(&along_y, &without, true) < 0.4);
}

/// A unit-cube lattice of 12³ light particles and one heavy, dense particle at `blob`.
fn lattice_with_blob(path: &Path, blob: [f64; 3]) {
    let mut csv = lattice_csv(12, &[("rho", 1.0)]);
    csv += &format!("{},{},{},0.3,0.04,100\n", blob[0], blob[1], blob[2]);
    std::fs::write(path, csv).unwrap();
}

/// Where viridis is yellowest (the map's maximum): the centre of the pixels (x, y down) of the
/// top colour, which a map's automatic limits saturate over a patch.
fn brightest(img: &image::RgbImage) -> (f64, f64) {
    let score = |p: &image::Rgb<u8>| i32::from(p[0]) + i32::from(p[1]) - 2 * i32::from(p[2]);
    let best = img.pixels().map(score).max().unwrap();
    let top: Vec<(u32, u32)> = img
        .enumerate_pixels()
        .filter(|(_, _, p)| score(p) == best)
        .map(|(x, y, _)| (x, y))
        .collect();
    let n = top.len() as f64;
    (
        top.iter().map(|p| f64::from(p.0) + 0.5).sum::<f64>() / n,
        top.iter().map(|p| f64::from(p.1) + 0.5).sum::<f64>() / n,
    )
}

/// Draws `sets` of a bare 128² viridis column map from `data` at time `t`.
fn draw_at(
    data: &phasma::output::frames::FrameData,
    t: f64,
    sets: &[&str],
    dir: &Path,
) -> Result<image::RgbImage, String> {
    use phasma::options::Source;
    let mut spec = phasma::output::render_spec::RenderSpec::column("camera");
    let overrides: Vec<String> = ["style=bare", "pixels=[128, 128]", "colour_map=viridis"]
        .iter()
        .chain(sets)
        .map(|s| s.to_string())
        .collect();
    Source::parse("test", "")
        .and_then(|s| s.with_overrides(&overrides))
        .and_then(|s| s.read(&mut spec))
        .map_err(|e| e.to_string())?;
    let mut at = data.clone();
    at.time = t;
    std::fs::create_dir_all(dir).unwrap();
    let frame = phasma::output::frames::draw(&spec, &at, None, 0, dir)?;
    Ok(frame.image)
}

fn assert_near(got: (f64, f64), want: (f64, f64), what: &str) {
    let d = (got.0 - want.0).hypot(got.1 - want.1);
    assert!(d < 2.5, "{what}: the blob at {got:?}, expected {want:?}");
}

#[test]
fn camera_paths_spin_zoom_and_follow() {
    let dir = fresh_dir("figures-camera");
    let file = dir.join("blob.csv");
    lattice_with_blob(&file, [0.6, 0.4, 0.5]);
    let data = render_files::load(&file, &[]).unwrap();
    let px = |x: f64, y: f64, [x0, x1, y0, y1]: [f64; 4]| {
        ((x - x0) / (x1 - x0) * 128.0, (y1 - y) / (y1 - y0) * 128.0)
    };
    let wide = [-1.0, 1.0, -1.0, 1.0];
    // A quarter turn about z at t = P/4 takes (x, y) to (−y, x), right-handed.
    let spin = ["extent=[-1, 1, -1, 1]", "spin_axis=z", "spin_period=4"];
    let still = draw_at(&data, 0.0, &spin, &dir).unwrap();
    assert_near(brightest(&still), px(0.6, 0.4, wide), "spin at t = 0");
    let turned = draw_at(&data, 1.0, &spin, &dir).unwrap();
    assert_near(brightest(&turned), px(-0.4, 0.6, wide), "spin at t = P/4");
    // Zoom 2 per unit time: at t = 1 the extent is half as wide about its centre.
    let zoomed = draw_at(&data, 1.0, &["extent=[0, 1, 0, 1]", "zoom=2"], &dir).unwrap();
    assert_near(
        brightest(&zoomed),
        px(0.6, 0.4, [0.25, 0.75, 0.25, 0.75]),
        "zoom",
    );
    // Following the densest particle puts the blob at the centre, whatever the extent's centre.
    let followed = draw_at(
        &data,
        0.0,
        &["extent=[0, 1, 0, 1]", "follow=density-max"],
        &dir,
    )
    .unwrap();
    assert_near(brightest(&followed), (64.0, 64.0), "follow density-max");
    // Following a sink centres on the sink (marked with a black dot there).
    let mut with_sink = data.clone();
    with_sink.sinks = vec![[0.3, 0.6, 0.5, 0.01]];
    let sink = draw_at(
        &with_sink,
        0.0,
        &["extent=[0, 1, 0, 1]", "follow=sink"],
        &dir,
    )
    .unwrap();
    assert_near(
        brightest(&sink),
        px(0.6, 0.4, [-0.2, 0.8, 0.1, 1.1]),
        "follow sink",
    );
    assert_eq!(
        sink.get_pixel(64, 64).0,
        [0, 0, 0],
        "the sink's dot at the centre"
    );
    let e = draw_at(&with_sink, 0.0, &["follow=sink:2"], &dir).unwrap_err();
    assert!(e.contains("'camera'") && e.contains("1 sink"), "{e}");
    // A spin period alone moves nothing: a profile with one is not refused as a camera path.
    let mut profile = phasma::output::render_spec::RenderSpec::profile(
        "p",
        phasma::output::render_spec::Quantity::Density,
    );
    profile.camera.spin_period = 2.0;
    assert!(phasma::output::frames::check_spec(&profile, 3).is_ok());
    profile.camera.zoom = 2.0;
    assert!(phasma::output::frames::check_spec(&profile, 3).is_err());
}

/// The pixels of `colour` in `img` outside the legend (the top left corner): the leftmost
/// column's mean row and the rightmost's.
fn curve_ends(img: &image::RgbImage, colour: [u8; 3]) -> Option<(f64, f64)> {
    let (w, h) = img.dimensions();
    let px: Vec<(u32, u32)> = img
        .enumerate_pixels()
        .filter(|(x, y, p)| p.0 == colour && !(*x < w / 4 && *y < h / 8))
        .map(|(x, y, _)| (x, y))
        .collect();
    let (lo, hi) = (px.iter().map(|p| p.0).min()?, px.iter().map(|p| p.0).max()?);
    let mean_row = |c: u32| {
        let rows: Vec<f64> = px
            .iter()
            .filter(|p| p.0 == c)
            .map(|p| f64::from(p.1))
            .collect();
        rows.iter().sum::<f64>() / rows.len() as f64
    };
    Some((mean_row(lo), mean_row(hi)))
}

#[test]
fn timeseries_plots_draw_ev_columns_at_the_end_of_a_run() {
    let dir = fresh_dir("figures-timeseries");
    let scene = dir.join("tube.toml");
    let plots = "scene = \"sod\"\n[setup]\nnx_left = 128\n[time]\nt_end = 0.05\n\
                 [output]\nmovie = false\nrender_every = 0.05\n\
                 [[timeseries]]\nname = \"kinetic\"\ncolumns = [\"ekin\"]\n\
                 [[timeseries]]\nname = \"drift\"\ncolumns = [\"etot\", \"mass\"]\nchange = \"relative\"\n";
    std::fs::write(&scene, plots).unwrap();
    let out = dir.join("run");
    crate::common::run(scene.to_str().unwrap(), &[], &out);
    // The tube's kinetic energy grows from nothing: the curve (matplotlib's first colour) rises
    // from left to right (rows count down).
    let kinetic = image::open(out.join("kinetic.png")).unwrap().to_rgb8();
    let (left, right) = curve_ends(&kinetic, [31, 119, 180]).expect("the ekin curve");
    assert!(
        right < left - 100.0,
        "ekin drawn from row {left} to row {right}"
    );
    // Two curves, two colours.
    let drift = image::open(out.join("drift.png")).unwrap().to_rgb8();
    assert!(curve_ends(&drift, [31, 119, 180]).is_some());
    assert!(curve_ends(&drift, [255, 127, 14]).is_some());
    // From a finished run's file too (`phasma plot`).
    let png = dir.join("again.png");
    phasma::commands::plot(
        &out.join("tube.ev"),
        vec!["ekin".into()],
        "time".into(),
        false,
        "none",
        Some(png.clone()),
    )
    .unwrap();
    let again = image::open(&png).unwrap().to_rgb8();
    assert_eq!(again, kinetic, "the same plot from the same file");
    // A misspelt column is refused before the run, naming the plot and the column.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, plots.replace("[\"ekin\"]", "[\"ekn\"]")).unwrap();
    let e = crate::common::try_run(bad.to_str().unwrap(), &[], &dir.join("bad")).unwrap_err();
    assert!(
        e.contains("timeseries 'kinetic'") && e.contains("'ekn'"),
        "{e}"
    );
    assert!(
        !dir.join("bad/bad.ev").exists()
            || std::fs::read_to_string(dir.join("bad/bad.ev"))
                .unwrap()
                .lines()
                .count()
                <= 1
    );
}

/// The vertical black lines (frames of panels and of the colour bar) crossing the middle row of a
/// figure: groups of adjacent columns whose pixels are pure black over most of the map's height.
fn frame_lines(img: &image::RgbImage) -> usize {
    frame_line_spans(img).len()
}

/// The same lines' column spans [first, last].
fn frame_line_spans(img: &image::RgbImage) -> Vec<(u32, u32)> {
    let (w, h) = img.dimensions();
    let black = |x: u32, y: u32| img.get_pixel(x, y).0 == [0, 0, 0];
    // The maps' band: the rows where the middle column of the first panel is not white.
    let mid = h / 2;
    let tall = |x: u32| {
        let n = (h / 4..3 * h / 4).filter(|&y| black(x, y)).count() as u32;
        n > (h / 2) * 7 / 10 && black(x, mid)
    };
    let mut groups: Vec<(u32, u32)> = Vec::new();
    let mut inside = false;
    for x in 0..w {
        let t = tall(x);
        match (t, inside) {
            (true, false) => groups.push((x, x)),
            (true, true) => groups.last_mut().expect("open").1 = x,
            _ => {}
        }
        inside = t;
    }
    groups
}

#[test]
fn figures_tile_renders_with_one_colour_bar() {
    let dir = fresh_dir("figures-panels");
    let file = dir.join("blob.csv");
    lattice_with_blob(&file, [0.6, 0.4, 0.5]);
    let renders = dir.join("renders.toml");
    let table = |name: &str, limits: &str| {
        format!(
            "[[render]]\nname = \"{name}\"\nextent = [0, 1, 0, 1]\npixels = [128, 128]\n\
             colour_map = \"viridis\"\nlimits = {limits}\nstyle = \"bare\"\n"
        )
    };
    std::fs::write(
        &renders,
        table("own", "[0.5, 20]")
            + &table("other", "[1, 2]")
            + "[[figure]]\nname = \"pair\"\npanels = [\"own\", \"other\"]\nwidth = 1000\n",
    )
    .unwrap();
    let out = dir.join("out");
    render_files::run(&RenderRequest {
        files: vec![file.clone()],
        render_file: Some(renders.clone()),
        out: out.clone(),
        ..RenderRequest::default()
    })
    .unwrap();
    let own = image::open(out.join("own_00000.png")).unwrap().to_rgb8();
    let other = image::open(out.join("other_00000.png")).unwrap().to_rgb8();
    let pair = image::open(out.join("pair_00000.png")).unwrap().to_rgb8();
    // Their own limits colour the same map differently …
    assert_ne!(own.get_pixel(30, 100), other.get_pixel(30, 100));
    // … but in the figure both panels take the first's (one colour bar): two panels touching,
    // three frame lines, and the bar's two.
    assert_eq!(frame_lines(&pair), 5);
    // The same place in each panel has the same colour.
    let lines = frame_line_spans(&pair);
    let row = pair.height() / 2 + 7;
    let panel = |k: usize, f: f64| {
        let (a, b) = (lines[k].1 + 1, lines[k + 1].0);
        pair.get_pixel(a + (f * f64::from(b - a)) as u32, row)
    };
    for f in [0.2, 0.5, 0.8] {
        assert_eq!(panel(0, f), panel(1, f), "at {f} of each panel's width");
    }
    // Through the blob (y = 0.4), a pixel of the first panel between the bar's ends (on the
    // second's own limits, [1, 2], it would be saturated) has the same colour in the second.
    let divider = lines[1].0;
    let rows: Vec<u32> = (0..pair.height())
        .filter(|&y| pair.get_pixel(divider, y).0 == [0, 0, 0])
        .collect();
    let (top, bottom) = (rows[0], *rows.last().unwrap());
    let y = top + (0.6 * f64::from(bottom - top)) as u32;
    let (a0, b0) = (lines[0].1 + 1, lines[1].0);
    // Tiles touch: the second starts at the middle of the line between them.
    let a1 = (lines[1].0 + lines[1].1).div_ceil(2);
    let teal = (a0..b0)
        .find(|&x| (100..200).contains(&pair.get_pixel(x, y).0[1]))
        .expect("a mid-scale pixel at the blob's edge");
    assert_eq!(pair.get_pixel(teal, y), pair.get_pixel(a1 + (teal - a0), y));
    // A figure of a render that does not exist is refused, naming both.
    std::fs::write(
        &renders,
        table("own", "[0.5, 20]") + "[[figure]]\nname = \"pair\"\npanels = [\"own\", \"gone\"]\n",
    )
    .unwrap();
    let e = render_files::run(&RenderRequest {
        files: vec![file],
        render_file: Some(renders),
        out: dir.join("bad"),
        ..RenderRequest::default()
    })
    .map(|_| ())
    .unwrap_err();
    assert!(e.contains("figure 'pair'") && e.contains("'gone'"), "{e}");
}

#[test]
fn a_time_sequence_shows_one_render_at_the_times_asked() {
    let dir = fresh_dir("figures-sequence");
    let scene = dir.join("fall.toml");
    std::fs::write(
        &scene,
        "scene = \"freefall\"\n[setup]\nn = 10\n[time]\nt_end = 0.3\n\
         [output]\nrender_every = 0.1\nmovie = false\n\
         [[render]]\nname = \"column\"\nlog = true\n\
         [[render]]\nname = \"edge\"\nplane = \"xz\"\nlog = true\n\
         [[figure]]\nname = \"collapse\"\npanels = [\"column\"]\ntimes = [0, 0.1, 0.3]\n\
         [[figure]]\nname = \"both\"\npanels = [\"column\", \"edge\"]\n",
    )
    .unwrap();
    let out = dir.join("run");
    let summary = crate::common::run(scene.to_str().unwrap(), &[], &out);
    let sequence = image::open(out.join("collapse.png")).unwrap().to_rgb8();
    assert_eq!(frame_lines(&sequence), 3 + 1 + 2, "three panels and a bar");
    // The side-by-side figure at every frame.
    let both = phasma::output::movie::frames(&out, "both").unwrap();
    assert_eq!(both.len(), summary.frames);
    let first = image::open(&both[0]).unwrap().to_rgb8();
    assert_eq!(frame_lines(&first), 2 + 1 + 2);
    // A column density and a cross section cannot share one bar: refused before the run.
    let mixed = dir.join("mixed.toml");
    std::fs::write(
        &mixed,
        std::fs::read_to_string(&scene)
            .unwrap()
            .replace("plane = \"xz\"", "type = \"slice\""),
    )
    .unwrap();
    let e = crate::common::try_run(mixed.to_str().unwrap(), &[], &dir.join("mixed")).unwrap_err();
    assert!(
        e.contains("figure 'both'") && e.contains("a cross section of density"),
        "{e}"
    );
    // A time sequence and a time-series plot of one name would both write NAME.png.
    let clash = dir.join("clash.toml");
    let text = std::fs::read_to_string(&scene).unwrap()
        + "[[timeseries]]\nname = \"collapse\"\ncolumns = [\"etot\"]\n";
    std::fs::write(&clash, text).unwrap();
    let e = crate::common::try_run(clash.to_str().unwrap(), &[], &dir.join("clash")).unwrap_err();
    assert!(e.contains("would both write collapse.png"), "{e}");
}
