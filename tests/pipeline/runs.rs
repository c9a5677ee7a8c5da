//! A short run writes what it should: frames that decode, snapshots, .ev rows, movies and the
//! summary; a non-finite state stops the run with an error naming the particle.

use crate::common::{SMALL_SOD, fresh_dir, run};
use phasma::output::{movie, snapshot, timeseries};

#[test]
fn a_short_run_writes_the_expected_frames_snapshots_and_rows() {
    let dir = fresh_dir("short-sod");
    let summary = run("sod", SMALL_SOD, &dir);
    // Frames at t = 0, 0.01, ..., 0.05: six per render, three renders (ρ, v, P profiles).
    assert_eq!(summary.frames, 6);
    for name in ["density", "velocity", "pressure"] {
        let frames = movie::frames(&dir, name).unwrap();
        assert_eq!(frames.len(), 6, "{name}: {frames:?}");
        for f in &frames {
            let img = image::open(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(img.width() >= 200 && img.height() >= 150);
        }
        // No ffmpeg on the test machines: the movie is an animated PNG with every frame.
        let m = summary
            .movies
            .iter()
            .find(|m| {
                m.path.ends_with(format!("{name}.mp4")) || m.path.ends_with(format!("{name}.apng"))
            })
            .expect("a movie per render");
        assert_eq!(m.frames, 6);
        if m.format == "mp4 (ffmpeg)" {
            // Where ffmpeg made it, ffprobe counts its frames.
            let probe = std::process::Command::new("ffprobe")
                .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
                .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
                .arg(&m.path)
                .output()
                .expect("ffprobe comes with ffmpeg");
            assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "6");
        }
        if m.format == "animated PNG" {
            let decoder = png::Decoder::new(std::io::BufReader::new(
                std::fs::File::open(&m.path).unwrap(),
            ));
            let reader = decoder.read_info().unwrap();
            let anim = reader.info().animation_control().expect("an APNG has acTL");
            assert_eq!(anim.num_frames, 6);
        }
    }
    // Snapshots at t = 0, 0.025 and the end.
    let snaps: Vec<_> = (0..3).map(|k| dir.join(format!("sod_{k:05}.h5"))).collect();
    let times: Vec<f64> = snaps
        .iter()
        .map(|p| snapshot::read_header(p).unwrap().time)
        .collect();
    assert_eq!(times[0], 0.0);
    assert!((times[1] - 0.025).abs() < 1e-12, "{times:?}");
    assert!((times[2] - 0.05).abs() < 1e-12, "{times:?}");
    assert!(!dir.join("sod_00003.h5").exists());
    // One .ev row for the initial state and one per step.
    let (names, rows) = timeseries::read(&dir.join("sod.ev")).unwrap();
    assert_eq!(names[0], "time");
    let steps = summary.json["steps"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), steps + 1);
    assert!((rows.last().unwrap()[0] - 0.05).abs() < 1e-12);
    // Energy: the .ev's total agrees with the summary's conservation figure.
    let etot = names.iter().position(|n| n == "etot").unwrap();
    let drift = (rows.last().unwrap()[etot] / rows[0][etot] - 1.0).abs();
    let reported = summary.json["conservation"]["energy_change_over_abs_initial"]
        .as_f64()
        .unwrap();
    assert!(
        (drift - reported).abs() < 1e-9 * drift.max(1e-12) + 1e-12,
        "{drift} vs {reported}"
    );
    assert!(reported < 1e-3, "energy drift {reported}");
    // The summary holds the L1 errors against the exact solution, and they are small.
    let l1 = summary.json["against_analytic"]["L1_density"]
        .as_f64()
        .unwrap();
    assert!(l1 > 0.0 && l1 < 0.05, "L1 {l1}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["particles"], summary.json["particles"]);
    assert_eq!(json["outputs"]["frames"], 6);
    // Each render says which renderer drew it (a 1D tube: profiles, line plots on the CPU).
    let renders = json["outputs"]["renders"].as_array().unwrap();
    assert!(!renders.is_empty());
    for r in renders {
        assert_eq!(r["backend"], "auto", "{r}");
        assert!(r["drawn_on"].as_str().unwrap().starts_with("CPU"), "{r}");
    }
    assert!(dir.join("sod.toml").exists());
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn renders_every_n_steps_and_raw_grids() {
    let dir = fresh_dir("steps-sedov");
    let summary = run(
        "sedov",
        &[
            "setup.dimension=2",
            "setup.nx=16",
            "time.t_end=0.004",
            "output.render_every=0",
            "output.render_every_steps=5",
            "output.movie=false",
        ],
        &dir,
    );
    let steps = summary.json["steps"].as_u64().unwrap() as usize;
    // Frame 0, one every 5 steps, and the final state if it did not fall on a multiple of 5.
    let expected = 1 + steps / 5 + usize::from(!steps.is_multiple_of(5));
    assert_eq!(summary.frames, expected, "{steps} steps");
    assert!(summary.movies.is_empty());
}

#[test]
fn the_column_density_frame_holds_the_mass_in_its_raw_grid() {
    let dir = fresh_dir("raw-kh");
    let path = dir.join("kh.toml");
    std::fs::write(
        &path,
        "scene = \"kelvin-helmholtz\"\n[setup]\nn = 32\n[time]\nt_end = 0.01\n[output]\nmovie = false\n\
         [[render]]\nname = \"sigma\"\ntype = \"column\"\nextent = [0.0, 1.0, 0.0, 1.0]\npixels = [64, 64]\nraw = true\nstyle = \"bare\"\n",
    )
    .unwrap();
    let summary = run(path.to_str().unwrap(), &[], &dir.join("out"));
    assert!(summary.frames >= 2);
    let ((w, h), data) =
        phasma_render::output::read_npy(dir.join("out").join("sigma_00000.npy")).unwrap();
    assert_eq!((w, h), (64, 64));
    // The map is the periodic box, drawn with the periodic images of the particles near its
    // faces: what spills out of one face comes back in at the other, so the map holds exactly
    // the particles' mass (Σ pixel × area), which the snapshot of the same moment gives.
    let area = (1.0 / 64.0) * (1.0 / 64.0);
    let in_map: f64 = data.iter().sum::<f64>() * area;
    let particles =
        snapshot::read_particles::<glam::DVec2>(&dir.join("out").join("kh_00000.h5")).unwrap();
    let total: f64 = particles.m.iter().sum();
    assert!(
        (in_map / total - 1.0).abs() < 1e-9,
        "map {in_map} against particles {total}"
    );
    assert!((total - 1.5).abs() < 1e-3, "mass {total}");
    let img = image::open(dir.join("out").join("sigma_00000.png")).unwrap();
    assert_eq!((img.width(), img.height()), (64, 64));
}

#[test]
fn a_render_that_cannot_be_drawn_stops_the_run_before_it_starts() {
    let dir = fresh_dir("bad-render");
    let e = crate::common::try_run("sod", &["render.0.type=slice"], &dir)
        .map(|_| ())
        .unwrap_err();
    assert_eq!(
        e,
        "render 'density': 1D data can only be drawn as a profile (type = \"profile\")"
    );
    assert!(!dir.join("sod.ev").exists());
}

#[test]
fn a_column_density_of_a_periodic_box_counts_every_particle_once() {
    // Images in the image plane complete the map at the box edges; none along the line of sight.
    let dir = fresh_dir("column-3d");
    let path = dir.join("box.toml");
    std::fs::write(
        &path,
        "scene = \"sedov\"\n[setup]\nnx = 16\n[time]\nt_end = 1e-4\n[output]\nmovie = false\n\
         [[render]]\nname = \"sigma\"\ntype = \"column\"\npixels = [96, 96]\nraw = true\n",
    )
    .unwrap();
    run(path.to_str().unwrap(), &[], &dir.join("out"));
    let out = dir.join("out");
    let ((w, h), data) = phasma_render::output::read_npy(out.join("sigma_00000.npy")).unwrap();
    let f = hdf5_metno::File::open(out.join("box_00000.h5")).unwrap();
    let lo: Vec<f64> = f
        .group("Phasma")
        .unwrap()
        .attr("BoxMin")
        .unwrap()
        .read_raw()
        .unwrap();
    let hi: Vec<f64> = f
        .group("Phasma")
        .unwrap()
        .attr("BoxMax")
        .unwrap()
        .read_raw()
        .unwrap();
    let (lx, ly, lz) = (hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    // The auto extent is the box, widened to square pixels.
    let side = lx.max(ly);
    let area = (side / w as f64) * (side / h as f64);
    let particles = snapshot::read_particles::<glam::DVec3>(&out.join("box_00000.h5")).unwrap();
    let total: f64 = particles.m.iter().sum();
    if (lx - ly).abs() < 1e-12 {
        let in_map: f64 = data.iter().sum::<f64>() * area;
        assert!(
            (in_map / total - 1.0).abs() < 1e-9,
            "map {in_map}, particles {total}"
        );
    }
    // Far from the blast the column is ρ L_z (ρ = 1): a particle and its line-of-sight image
    // would make it larger near the faces.
    let corner = data[2 * w + 2];
    assert!(
        (corner / lz - 1.0).abs() < 0.01,
        "column {corner} against L_z = {lz}"
    );
}

#[test]
fn an_output_that_cannot_be_written_stops_the_run_with_its_error() {
    let dir = fresh_dir("unwritable");
    // A folder where the second snapshot should go: its rename fails.
    std::fs::create_dir_all(dir.join("sod_00001.h5")).unwrap();
    let e = crate::common::try_run("sod", SMALL_SOD, &dir)
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("cannot rename") && e.contains("sod_00001.h5"),
        "{e}"
    );
    // The run stops at the first step after the output thread met the fault; how far it got
    // depends on how far drawing lags (this 1D run may even finish first), so only the end is
    // checked: no summary of a run whose outputs failed.
    let (_, rows) = timeseries::read(&dir.join("sod.ev")).unwrap();
    assert!(rows.last().unwrap()[0] > 0.025);
    assert!(!dir.join("summary.json").exists());
}

#[test]
fn a_restart_keeps_the_row_written_at_the_snapshot_even_when_its_printed_time_rounds_up() {
    use phasma::output::timeseries::{ModuleSeries, truncate_after};
    use phasma::physics::SeriesRow;
    let dir = fresh_dir("series-restart");
    // 0.123456789049 prints as 1.2345678905e-1, above itself: the row at the snapshot's time
    // must stay, the later one go.
    let t_snap = 0.123456789049_f64;
    assert!(format!("{t_snap:.10e}").parse::<f64>().unwrap() > t_snap);
    let row = |t: f64| SeriesRow {
        file: "probe".into(),
        header: "time value",
        row: format!("{t:.10e} {}", t * 2.0),
    };
    let mut first = ModuleSeries::new(&dir, "run", None);
    for t in [0.1, t_snap, 0.2] {
        first.rows(&[row(t)]).unwrap();
    }
    first.flush().unwrap();
    drop(first);
    let path = dir.join("run_probe.ev");
    truncate_after(&path, t_snap).unwrap();
    let (names, rows) = timeseries::read(&path).unwrap();
    assert_eq!(names, ["time", "value"]);
    assert_eq!(rows.len(), 2, "{rows:?}");
    // A restarted run's module series continues the file after the snapshot's row.
    let mut resumed = ModuleSeries::new(&dir, "run", Some(t_snap));
    resumed.open(&[row(t_snap)]).unwrap();
    resumed.rows(&[row(0.15)]).unwrap();
    resumed.flush().unwrap();
    let (_, rows) = timeseries::read(&path).unwrap();
    let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(times, [0.1, 1.2345678905e-1, 0.15]);
}

#[test]
fn a_restart_refuses_to_continue_an_ev_file_whose_columns_differ() {
    use phasma::output::timeseries::EvFile;
    let dir = fresh_dir("ev-columns");
    let path = dir.join("run.ev");
    std::fs::write(&path, "# time step dt mass\n0 0 1e-3 1\n").unwrap();
    let err = EvFile::open_with(&path, true, "time step dt mass ekin")
        .err()
        .expect("the columns differ");
    assert!(err.contains("its columns are 'time step dt mass'"), "{err}");
    assert!(EvFile::open_with(&path, true, "time step dt mass").is_ok());
}

#[test]
fn a_self_gravitating_run_renders_its_potential_and_reports_its_energies() {
    let dir = fresh_dir("freefall-potential");
    let summary = run(
        "freefall",
        &[
            "setup.n=10",
            "time.t_end=0.3",
            "output.render_every=0.1",
            "output.movie=false",
            "render.1.name=potential",
            "render.1.quantity=potential",
            "render.1.log=false",
        ],
        &dir,
    );
    assert_eq!(
        movie::frames(&dir, "potential").unwrap().len(),
        summary.frames
    );
    // The summary's potential energy is the .ev's last epot, and the sphere's −(3/5) GM²/R to
    // within its lattice edge and softening at the start.
    let (names, rows) = timeseries::read(&dir.join("freefall.ev")).unwrap();
    let col = |name: &str| names.iter().position(|n| n == name).unwrap();
    let energy = &summary.json["energy"];
    let start = energy["start"]["potential"].as_f64().unwrap();
    let end = energy["end"]["potential"].as_f64().unwrap();
    // (The .ev prints 13 significant digits.)
    assert!((start - rows[0][col("epot")]).abs() <= 1e-11 * start.abs());
    assert!((end - rows.last().unwrap()[col("epot")]).abs() <= 1e-11 * end.abs());
    assert!((start / -0.6 - 1.0).abs() < 0.1, "E_pot(0) = {start}");
    assert!(end < start, "the sphere did not fall: {start} → {end}");
    // The energy plot (on by default for gravity scenes), and the largest change of the total
    // as the .ev's rows have it.
    assert!(dir.join("energy.png").exists());
    let total: Vec<f64> = rows.iter().map(|r| r[col("etot")]).collect();
    let largest = total
        .iter()
        .map(|e| (e - total[0]).abs())
        .fold(0.0, f64::max);
    let reported = energy["largest_total_change"].as_f64().unwrap();
    assert!(
        (reported - largest).abs() <= 1e-12 + 1e-9 * largest,
        "{reported} against {largest}"
    );
    let relative = energy["largest_total_change_over_abs_initial_potential"]
        .as_f64()
        .unwrap();
    assert!((relative - largest / rows[0][col("epot")].abs()).abs() <= 1e-9 * relative.max(1e-30));
    // The snapshot has the module's arrays by name.
    let last = summary.last_snapshot.clone().unwrap();
    let p = snapshot::read_particles::<glam::DVec3>(&last).unwrap();
    for name in ["Potential", "GravitationalAcceleration", "GravityGradHTerm"] {
        assert!(
            p.arrays.find(name).is_some(),
            "no {name} in {}",
            last.display()
        );
    }
}

#[test]
fn a_scene_file_inside_the_output_folder_is_not_overwritten() {
    // The user's own file, with its comments, in the folder the run writes to.
    let dir = fresh_dir("own-scene-file");
    let mine = dir.join("mine.toml");
    let text =
        "# my notes\nscene = \"sod\"\n[setup]\nnx_left = 32 # coarse\n[time]\nt_end = 0.01\n";
    std::fs::write(&mine, text).unwrap();
    run(mine.to_str().unwrap(), &["output.movie=false"], &dir);
    assert_eq!(
        std::fs::read_to_string(&mine).unwrap(),
        text,
        "the user's file changed"
    );
    let full = std::fs::read_to_string(dir.join("mine.run.toml")).unwrap();
    assert!(
        full.contains("nx_left = 32") && full.contains("[hydro]"),
        "{full}"
    );
}
