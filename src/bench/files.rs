//! `phasma bench files`: `phasma render` on a large multi-file Gadget-style HDF5 snapshot — the
//! time to read it, to find h for particles that have none, and to draw it.
//!
//! The snapshot is written once into the folder given (kept for later runs): a Plummer sphere
//! of N gas particles (float32 coordinates, Gadget's smoothing length H = 2h of the cubic
//! spline, density, internal energy, 64-bit IDs, masses in the mass table) and N dark-matter
//! particles (coordinates and IDs only), split over `files` files as Gadget writes them. Timed,
//! each as the median of `runs`:
//! - reading the gas into render data (`render_files::load`: every file, h converted);
//! - reading the dark matter, and finding its h and ρ from the neighbours (the solver's tree and
//!   density pass, `input::smoothing::from_neighbours`);
//! - the column-density map at pixels² (fast mode) and the whole frame (publication figure,
//!   PNG written).

use super::median;
use crate::input::gadget_hdf5::Snapshot;
use crate::input::smoothing::from_neighbours;
use crate::output::frames;
use crate::output::render_spec::RenderSpec;
use hdf5_metno as hdf5;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn h5(path: &Path) -> impl Fn(hdf5::Error) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

/// A header attribute of one value per type.
fn attr<T: hdf5::H5Type>(g: &hdf5::Group, name: &str, v: &[T]) -> hdf5::Result<()> {
    g.new_attr::<T>().shape(v.len()).create(name)?.write_raw(v)
}

/// Writes the snapshot `dir/plummer_N.k.hdf5`, k < `files`, unless its last file exists.
fn write_snapshot(dir: &Path, n: usize, files: usize) -> Result<PathBuf, String> {
    let name = |k: usize| dir.join(format!("plummer_{n}.{k}.hdf5"));
    if name(0).exists() {
        // Written by an earlier run: with this many files, or it is another snapshot.
        let kept = hdf5::File::open(name(0))
            .and_then(|f| f.group("Header"))
            .and_then(|h| h.attr("NumFilesPerSnapshot"))
            .and_then(|a| a.read_raw::<i64>())
            .ok()
            .and_then(|v| v.first().copied());
        if kept != Some(files as i64) || !name(files - 1).exists() {
            return Err(format!(
                "{} holds a snapshot in {} files, not {files}: use another --dir",
                dir.display(),
                kept.map_or("?".into(), |k| k.to_string())
            ));
        }
        return Ok(name(0));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let t0 = Instant::now();
    let (x, y, z, h, m) = phasma_render::plummer::plummer(n);
    let rho: Vec<f32> = h.iter().map(|h| (m * (1.2 / h).powi(3)) as f32).collect();
    // The dark matter: the same sphere turned by 90° about z, so the two differ.
    for k in 0..files {
        let (a, b) = (k * n / files, (k + 1) * n / files);
        let here = (b - a) as u64;
        let path = name(k);
        let tmp = path.with_extension("tmp");
        let f = hdf5::File::create(&tmp).map_err(h5(&tmp))?;
        let header = f.create_group("Header").map_err(h5(&tmp))?;
        let per_type = |name: &str, v: &[u64]| attr(&header, name, v).map_err(h5(&tmp));
        per_type("NumPart_ThisFile", &[here, here, 0, 0, 0, 0])?;
        per_type("NumPart_Total", &[n as u64, n as u64, 0, 0, 0, 0])?;
        per_type("NumPart_Total_HighWord", &[0; 6])?;
        attr(&header, "MassTable", &[m, m, 0.0, 0.0, 0.0, 0.0]).map_err(h5(&tmp))?;
        header
            .new_attr::<i32>()
            .create("NumFilesPerSnapshot")
            .and_then(|a| a.write_scalar(&(files as i32)))
            .map_err(h5(&tmp))?;
        for (key, v) in [("Time", 0.0), ("Redshift", 0.0), ("BoxSize", 0.0)] {
            header
                .new_attr::<f64>()
                .create(key)
                .and_then(|a| a.write_scalar(&v))
                .map_err(h5(&tmp))?;
        }
        for (t, turned) in [(0usize, false), (1, true)] {
            let g = f.create_group(&format!("PartType{t}")).map_err(h5(&tmp))?;
            let pos: Vec<f32> = (a..b)
                .flat_map(|i| {
                    let (px, py) = if turned { (-y[i], x[i]) } else { (x[i], y[i]) };
                    [px as f32, py as f32, z[i] as f32]
                })
                .collect();
            g.new_dataset::<f32>()
                .shape([b - a, 3])
                .create("Coordinates")
                .and_then(|d| d.write_raw(&pos))
                .map_err(h5(&tmp))?;
            let ids: Vec<u64> = (a..b).map(|i| (t * n + i) as u64 + 1).collect();
            g.new_dataset::<u64>()
                .shape(b - a)
                .create("ParticleIDs")
                .and_then(|d| d.write_raw(&ids))
                .map_err(h5(&tmp))?;
            if t == 0 {
                for (key, v) in [
                    (
                        "SmoothingLength",
                        (a..b).map(|i| (2.0 * h[i]) as f32).collect::<Vec<f32>>(),
                    ),
                    ("Density", rho[a..b].to_vec()),
                    ("InternalEnergy", vec![1.0f32; b - a]),
                ] {
                    g.new_dataset::<f32>()
                        .shape(b - a)
                        .create(key)
                        .and_then(|d| d.write_raw(&v))
                        .map_err(h5(&tmp))?;
                }
            }
        }
        drop(f);
        std::fs::rename(&tmp, &path)
            .map_err(|e| format!("cannot rename {}: {e}", tmp.display()))?;
    }
    println!(
        "wrote {files} files of {n} gas and {n} dark-matter particles in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    Ok(name(0))
}

/// Runs the benchmark and prints its table (markdown).
pub fn gadget_files(
    n: usize,
    files: usize,
    pixels: usize,
    runs: usize,
    dir: &Path,
) -> Result<(), String> {
    if n < 1000 || files == 0 || files > 4096 || runs == 0 {
        return Err("--n ≥ 1000, --files 1 to 4096 and --runs ≥ 1".into());
    }
    let first = write_snapshot(dir, n, files)?;
    let bytes: u64 = (0..files)
        .filter_map(|k| std::fs::metadata(dir.join(format!("plummer_{n}.{k}.hdf5"))).ok())
        .map(|m| m.len())
        .sum();
    let mut spec = RenderSpec::column("bench");
    spec.log = true;
    spec.pixels = [pixels, pixels];
    spec.extent = Some([-3.0, 3.0, -3.0, 3.0]);
    spec.backend = phasma_render::Backend::Cpu;
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .map_err(|e| format!("cannot create {}: {e}", frames_dir.display()))?;
    let (mut read, mut map, mut frame, mut read_dm, mut find_h) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut mass = 0.0;
    for _ in 0..runs {
        let t0 = Instant::now();
        let data = crate::render_files::load(&first, &["gas".into()])?;
        read.push(t0.elapsed().as_secs_f64());
        if data.real != n {
            return Err(format!("read {} gas particles of {n}", data.real));
        }
        let t0 = Instant::now();
        let panel = frames::map_panel(&spec, &data)?;
        map.push(t0.elapsed().as_secs_f64());
        let (dx, dy) = panel.grid.pixel_size();
        mass = panel.grid.data.iter().sum::<f64>() * dx * dy;
        drop(panel);
        let t0 = Instant::now();
        frames::draw(&spec, &data, None, 0, &frames_dir)?;
        frame.push(t0.elapsed().as_secs_f64());
        drop(data);
        let t0 = Instant::now();
        let dm = Snapshot::open(&first)?.read_type(1)?;
        read_dm.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let (h, _) = from_neighbours(&dm.pos, &dm.m, phasma_render::Kernel::CubicM4, 1.2)?;
        find_h.push(t0.elapsed().as_secs_f64());
        if h.len() != n {
            return Err(format!("h for {} of {n} dark-matter particles", h.len()));
        }
    }
    println!(
        "\n{n} gas + {n} dark-matter particles in {files} files ({:.2} GB), {pixels}² column \
         density (fast mode, CPU, {} threads); medians of {runs}\n",
        bytes as f64 / 1e9,
        rayon::current_num_threads()
    );
    println!("| step | median [s] | all runs [s] |");
    println!("|---|---|---|");
    let row = |what: &str, v: &[f64]| {
        let all: Vec<String> = v.iter().map(|t| format!("{t:.2}")).collect();
        println!(
            "| {what} | {:.2} | {} |",
            median(v.to_vec()),
            all.join(", ")
        );
    };
    row("read the gas (all files, h converted)", &read);
    row("column-density map", &map);
    row("whole frame (map, figure, PNG)", &frame);
    row("read the dark matter", &read_dm);
    row("h and ρ of the dark matter from neighbours", &find_h);
    let render_total: Vec<f64> = read.iter().zip(&frame).map(|(a, b)| a + b).collect();
    row("`phasma render` of the gas (read + frame)", &render_total);
    println!("\nmass in the map (of 1 inside r < 5; the view is ±3): {mass:.6}");
    Ok(())
}
