//! HDF5 snapshots: the Gadget/SWIFT layout, a reload into the same arrays, and restarts that
//! reach the same end state as an uninterrupted run, bit for bit.

use crate::common::{SMALL_SOD, fresh_dir, run};
use phasma::dim::Vector;
use phasma::output::snapshot::{self, SnapshotData};
use phasma::particles::Particles;
use phasma::pipeline::RunRequest;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// Every array of two particle sets is identical, bit for bit.
fn assert_same<V: Vector>(a: &Particles<V>, b: &Particles<V>, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: particle count");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let vbits = |v: &[V]| {
        v.iter()
            .flat_map(|x| (0..V::DIM).map(move |k| x[k].to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(vbits(&a.x), vbits(&b.x), "{what}: positions");
    assert_eq!(vbits(&a.v), vbits(&b.v), "{what}: velocities");
    assert_eq!(vbits(&a.a), vbits(&b.a), "{what}: accelerations");
    for (name, x, y) in [
        ("m", &a.m, &b.m),
        ("h", &a.h, &b.h),
        ("rho", &a.rho, &b.rho),
        ("p", &a.p, &b.p),
        ("cs", &a.cs, &b.cs),
        ("omega", &a.omega, &b.omega),
        ("divv", &a.divv, &b.divv),
        ("curlv", &a.curlv, &b.curlv),
        ("vsig", &a.vsig, &b.vsig),
    ] {
        assert_eq!(bits(x), bits(y), "{what}: {name}");
    }
    for (name, x, y) in [
        ("u", &a.u, &b.u),
        ("du", &a.du, &b.du),
        ("alpha", &a.alpha, &b.alpha),
        ("divv_prev", &a.divv_prev, &b.divv_prev),
        ("divv_rate", &a.divv_rate, &b.divv_rate),
    ] {
        assert_eq!(
            x.as_deref().map(bits),
            y.as_deref().map(bits),
            "{what}: {name}"
        );
    }
    let names = |p: &Particles<_>| p.arrays.iter().map(|a| a.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}: the modules' arrays");
    for (x, y) in a.arrays.iter().zip(b.arrays.iter()) {
        assert_eq!(x.width, y.width, "{what}: {} width", x.name);
        assert_eq!(bits(&x.values), bits(&y.values), "{what}: {}", x.name);
    }
    assert_eq!(a.id, b.id, "{what}: ids");
    assert_eq!(a.kind, b.kind, "{what}: kinds");
}

#[test]
fn a_snapshot_reloads_into_the_same_arrays_in_the_gadget_layout() {
    let dir = fresh_dir("reload");
    let mut file = phasma::scene_file::SceneFile::load(
        "sod",
        &["setup.dimension=3".into(), "setup.nx_left=16".into()],
    )
    .unwrap();
    let toml = file.to_toml();
    let phasma::scenes::AnySimulation::Three(mut sim) = file.scene.build().unwrap() else {
        panic!("3D");
    };
    for _ in 0..3 {
        sim.step(1.0);
    }
    let path = dir.join("snap.h5");
    let start = phasma::diagnostics::Diagnostics {
        time: 0.0,
        mass: 2.5,
        total_energy: -1.25,
        ..Default::default()
    };
    snapshot::write(
        &path,
        &SnapshotData::capture(&sim, "sod", "sod", &toml, 7, 11, &start),
    )
    .unwrap();
    let back = snapshot::read_particles::<glam::DVec3>(&path).unwrap();
    assert_same(&sim.particles, &back, "reload");
    let header = snapshot::read_header(&path).unwrap();
    assert_eq!(header.state, sim.step_state());
    assert_eq!((header.dump_index, header.frame_index), (7, 11));
    assert_eq!(header.scene_toml, toml);
    assert_eq!(header.dimension, 3);
    assert_eq!(header.run_start, Some(start));

    // The Gadget/SWIFT names and shapes that h5py, yt and SPLASH look for.
    let f = hdf5_metno::File::open(&path).unwrap();
    let h = f.group("Header").unwrap();
    let n = sim.particles.len();
    let counts: Vec<u32> = h.attr("NumPart_ThisFile").unwrap().read_raw().unwrap();
    assert_eq!(counts, vec![n as u32, 0, 0, 0, 0, 0]);
    let time: f64 = h.attr("Time").unwrap().read_scalar().unwrap();
    assert_eq!(time, sim.time);
    let dim: i32 = h.attr("Dimension").unwrap().read_scalar().unwrap();
    assert_eq!(dim, 3);
    let box_size: f64 = h.attr("BoxSize").unwrap().read_scalar().unwrap();
    assert!(box_size > 0.0);
    for (name, shape) in [
        ("Coordinates", vec![n, 3]),
        ("Velocities", vec![n, 3]),
        ("Masses", vec![n]),
        ("SmoothingLength", vec![n]),
        ("Density", vec![n]),
        ("InternalEnergy", vec![n]),
        ("ParticleIDs", vec![n]),
    ] {
        let d = f.dataset(&format!("PartType0/{name}")).unwrap();
        assert_eq!(d.shape(), shape, "{name}");
    }
    // Unit attributes as SWIFT writes them.
    let units = f.group("Units").unwrap();
    let ul: f64 = units
        .attr("Unit length in cgs (U_L)")
        .unwrap()
        .read_scalar()
        .unwrap();
    assert_eq!(ul, 1.0);
}

/// Runs `scene` to the end, then again from its snapshot `k`, and compares the final states.
fn restart_matches(label: &str, scene: &str, sets: &[&str], k: usize) {
    let full = fresh_dir(&format!("{label}-full"));
    let summary = run(scene, sets, &full);
    let final_snapshot = summary.last_snapshot.clone().expect("a final snapshot");
    let name = summary.json["name"].as_str().unwrap().to_string();
    let resumed = fresh_dir(&format!("{label}-resumed"));
    let from = full.join(format!("{name}_{k:05}.h5"));
    let stop = AtomicBool::new(false);
    let again = phasma::pipeline::run(
        &RunRequest {
            restart: Some(from.clone()),
            out: Some(resumed.clone()),
            threads: Some(2),
            ..RunRequest::default()
        },
        &stop,
    )
    .unwrap_or_else(|e| panic!("restart from {}: {e}", from.display()));
    let resumed_final = again.last_snapshot.clone().unwrap();
    assert_eq!(
        final_snapshot.file_name(),
        resumed_final.file_name(),
        "the restart numbers its snapshots on from the one it started at"
    );
    let (a, b) = (
        snapshot::read_header(&final_snapshot).unwrap(),
        snapshot::read_header(&resumed_final).unwrap(),
    );
    assert_eq!(a.state, b.state, "{label}: step state");
    compare_final(&final_snapshot, &resumed_final, a.dimension, label);
    // The restarted run made the frames after the snapshot, with the same numbers.
    assert_eq!(
        summary.frames,
        again.frames + snapshot::read_header(&from).unwrap().frame_index,
        "{label}: frames"
    );
    // Its conservation is measured from t = 0 (the snapshot keeps the run's start): the same
    // figures as the uninterrupted run's.
    assert_eq!(again.json["conservation_from_time"], 0.0, "{label}");
    for key in ["conservation", "not_conserved", "energy"] {
        let (a, b) = (&summary.json[key], &again.json[key]);
        let (mut a, mut b) = (a.clone(), b.clone());
        // The energy plot's figures come from each run's own .ev (the restart's is partial).
        for v in [&mut a, &mut b] {
            if let Some(o) = v.as_object_mut() {
                o.retain(|k, _| !k.starts_with("largest") && k != "plot");
            }
        }
        assert_eq!(a, b, "{label}: {key}");
    }
}

fn compare_final(a: &Path, b: &Path, dim: usize, label: &str) {
    match dim {
        1 => assert_same(
            &snapshot::read_particles::<phasma::dim::V1>(a).unwrap(),
            &snapshot::read_particles::<phasma::dim::V1>(b).unwrap(),
            label,
        ),
        2 => assert_same(
            &snapshot::read_particles::<glam::DVec2>(a).unwrap(),
            &snapshot::read_particles::<glam::DVec2>(b).unwrap(),
            label,
        ),
        _ => assert_same(
            &snapshot::read_particles::<glam::DVec3>(a).unwrap(),
            &snapshot::read_particles::<glam::DVec3>(b).unwrap(),
            label,
        ),
    }
}

#[test]
fn a_restart_with_self_gravity_reaches_the_same_state_with_global_and_individual_steps() {
    // The potential, the gravitational acceleration and ζ/Ω travel in the snapshot as the
    // module's arrays; with individual steps the inactive particles' ζ/Ω are read back.
    for (label, stepping) in [
        ("restart-freefall", "time.timestepping=global"),
        (
            "restart-freefall-individual",
            "time.timestepping=individual",
        ),
    ] {
        restart_matches(
            label,
            "freefall",
            &[
                "setup.n=10",
                "time.t_end=0.5",
                "output.dump_every=0.2",
                "output.render_every=0.1",
                "output.movie=false",
                stepping,
            ],
            1,
        );
    }
}

#[test]
fn a_restart_reaches_the_same_state_as_an_uninterrupted_run_sod_1d() {
    restart_matches("restart-sod", "sod", SMALL_SOD, 1);
}

#[test]
fn a_restart_reaches_the_same_state_as_an_uninterrupted_run_sedov_2d() {
    // Periodic, with the switch, conductivity and the tree reordering in play.
    restart_matches(
        "restart-sedov",
        "sedov",
        &[
            "setup.dimension=2",
            "setup.nx=24",
            "time.t_end=0.006",
            "output.dump_every=0.002",
            "output.render_every=0.001",
            "output.movie=false",
        ],
        2,
    );
}

#[test]
fn a_restart_with_dust_reaches_the_same_state_as_an_uninterrupted_run() {
    // One-fluid, two species, adiabatic: s = √(ε ρ) and ds/dt come back from the snapshot.
    restart_matches(
        "restart-dustywave",
        "dustywave",
        &[
            "setup.nx=64",
            "setup.dust_to_gas=[0.4, 0.6]",
            "dust.k_drag=[1000, 300]",
            "time.t_end=0.06",
            "output.dump_every=0.02",
            "output.render_every=0.02",
            "output.movie=false",
        ],
        1,
    );
    // Two-fluid with walls of both kinds, isothermal.
    restart_matches(
        "restart-dustyshock",
        "dustyshock",
        &[
            "setup.nx_left=64",
            "dust.method=\"two-fluid\"",
            "time.t_end=0.03",
            "output.dump_every=0.01",
            "output.render_every=0.01",
            "output.movie=false",
        ],
        1,
    );
}

#[test]
fn a_restart_with_a_central_mass_keeps_what_it_has_accreted() {
    // The fixed star accretes the inner edge: what it took (its record in
    // /Phasma/ExternalForces) comes back, and the run goes on to the same state.
    restart_matches(
        "restart-disc",
        "disc",
        &[
            "setup.n=1500",
            "time.t_end=2.0",
            "output.dump_every=0.5",
            "output.render_every=0.5",
            "output.movie=false",
        ],
        2,
    );
    let dir =
        std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pipeline/restart-disc-full");
    let header = snapshot::read_header(&dir.join("disc_00002.h5")).unwrap();
    let accreted = header.state.record("external forces").expect("a record");
    let count = accreted.attribute("Accreted", 10).unwrap()[8];
    assert!(count > 0.0, "the star accreted nothing by t = 1 ({count})");
}

#[test]
fn a_restart_with_sinks_reaches_the_same_state_as_an_uninterrupted_run() {
    // The star and the planet are sinks: their state (and the gas's pull on them) comes back
    // from /PartType3, and the star accretes the inner edge. The scene's individual timesteps,
    // and the global step.
    for (label, timestepping) in [
        ("restart-planet-disc", "individual"),
        ("restart-planet-disc-global", "global"),
    ] {
        restart_matches(
            label,
            "planet-disc",
            &[
                "setup.n=1500",
                "setup.accretion_radius=0.39",
                &format!("time.timestepping=\"{timestepping}\""),
                "time.t_end=0.6",
                "output.dump_every=0.2",
                "output.render_every=0.2",
                "output.movie=false",
            ],
            1,
        );
    }
}

#[test]
fn a_non_finite_value_stops_the_run_naming_the_particle_quantity_and_step() {
    // A snapshot whose particle 20 has a huge (finite, so readable) thermal energy: the first
    // step from it overflows. (A NaN itself is refused when the snapshot is read.)
    let dir = fresh_dir("nan");
    let summary = run("sod", SMALL_SOD, &dir);
    let first = dir.join("sod_00001.h5");
    let header = snapshot::read_header(&first).unwrap();
    let mut p = snapshot::read_particles::<phasma::dim::V1>(&first).unwrap();
    let i = p.id.iter().position(|&id| id == 20).unwrap();
    p.u.as_mut().unwrap()[i] = 1e300;
    let file =
        phasma::scene_file::SceneFile::from_text("s", &header.scene_toml, "sod", &[]).unwrap();
    let phasma::scenes::AnySimulation::One(sim) = file.scene.build().unwrap() else {
        panic!("1D")
    };
    let bad = dir.join("bad.h5");
    let mut data = SnapshotData::capture(
        &sim,
        "sod",
        "sod",
        &header.scene_toml,
        1,
        header.frame_index,
        &header.run_start.clone().unwrap(),
    );
    data.header.state = header.state.clone();
    data.header.time = header.time;
    data.particles = p;
    snapshot::write(&bad, &data).unwrap();
    let out = fresh_dir("nan-out");
    let stop = AtomicBool::new(false);
    let e = phasma::pipeline::run(
        &RunRequest {
            restart: Some(bad),
            out: Some(out.clone()),
            threads: Some(1),
            ..RunRequest::default()
        },
        &stop,
    )
    .map(|_| ())
    .unwrap_err();
    // The overflow reaches the neighbours of particle 20 within the step; the lowest such ID is
    // named, with the quantity that went wrong.
    assert!(e.starts_with("non-finite "), "{e}");
    let after = e.split(" of particle ").nth(1).expect("names the particle");
    let id: u32 = after.split(' ').next().unwrap().parse().unwrap();
    assert!((16..=20).contains(&id), "{e}");
    assert!(
        e.contains(&format!(" at step {} (t = ", header.state.steps + 1)),
        "{e}"
    );
    // The bad state was saved to inspect.
    assert!(e.contains("the state is in"), "{e}");
    let saved = out.join("sod_00002.h5");
    assert!(snapshot::read_header(&saved).is_ok());
    drop(summary);
}

#[test]
fn a_restart_keeps_the_run_name_and_numbers_on_from_snapshot_zero() {
    let dir = fresh_dir("restart-name");
    let file = dir.join("my_tube.toml");
    std::fs::write(&file, "scene = \"sod\"\n").unwrap();
    let first = dir.join("first");
    let sets: Vec<&str> = SMALL_SOD.to_vec();
    run(file.to_str().unwrap(), &sets, &first);
    assert!(first.join("my_tube_00000.h5").exists());
    // From snapshot 0 into another folder: the name, the snapshot and frame numbers go on.
    let second = dir.join("second");
    std::fs::create_dir_all(&second).unwrap();
    // A stale .ev row from "later" must not survive the restart.
    std::fs::copy(first.join("my_tube.ev"), second.join("my_tube.ev")).unwrap();
    let stop = AtomicBool::new(false);
    let again = phasma::pipeline::run(
        &RunRequest {
            restart: Some(first.join("my_tube_00000.h5")),
            out: Some(second.clone()),
            threads: Some(2),
            ..RunRequest::default()
        },
        &stop,
    )
    .unwrap();
    assert_eq!(again.json["name"], "my_tube");
    assert!(second.join("my_tube_00001.h5").exists());
    assert!(
        !second.join("density_00000.png").exists(),
        "frame 0 is the original run's"
    );
    assert!(second.join("density_00001.png").exists());
    let (_, rows) = phasma::output::timeseries::read(&second.join("my_tube.ev")).unwrap();
    let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert!(
        times.windows(2).all(|w| w[1] > w[0]),
        "times go forwards only"
    );
    assert_eq!(times[0], 0.0);
}

#[test]
fn a_restart_with_individual_timesteps_reaches_the_same_state_as_an_uninterrupted_run() {
    // Blocks end at snapshot and frame times; a snapshot holds each particle's next step.
    restart_matches(
        "restart-sedov-individual",
        "sedov",
        &[
            "setup.dimension=2",
            "setup.nx=24",
            "time.t_end=0.006",
            "time.timestepping=individual",
            "output.dump_every=0.002",
            "output.render_every=0.001",
            "output.movie=false",
        ],
        2,
    );
}

/// A stored state no run could continue from (a NaN h, a negative mass) is refused on reading,
/// naming the dataset, the particle and the value: a restart from it used to run.
#[test]
fn a_snapshot_with_a_nan_h_or_a_negative_mass_is_refused_naming_the_particle() {
    let dir = fresh_dir("corrupt-state");
    run("sod", SMALL_SOD, &dir);
    for (name, value, says) in [
        (
            "SmoothingLength",
            f64::NAN,
            "PartType0/SmoothingLength of particle 3 of the file",
        ),
        ("Masses", -1.0, "PartType0/Masses of particle 3 of the file"),
    ] {
        let path = dir.join(format!("bad-{name}.h5"));
        std::fs::copy(dir.join("sod_00001.h5"), &path).unwrap();
        {
            let f = hdf5_metno::File::append(&path).unwrap();
            let d = f.dataset(&format!("PartType0/{name}")).unwrap();
            let mut values: Vec<f64> = d.read_raw().unwrap();
            values[3] = value;
            d.write_raw(&values).unwrap();
        }
        let e = snapshot::read_particles::<phasma::dim::V1>(&path).unwrap_err();
        assert!(e.contains(says) && e.contains("must be > 0"), "{e}");
        // And a restart from it stops with the same message.
        let stop = AtomicBool::new(false);
        let e = phasma::pipeline::run(
            &RunRequest {
                restart: Some(path.clone()),
                out: Some(dir.join(format!("restart-{name}"))),
                threads: Some(1),
                ..RunRequest::default()
            },
            &stop,
        )
        .map(|_| ())
        .expect_err("the restart is refused");
        assert!(e.contains(says), "{e}");
    }
}

/// A restart request that would silently ignore part of itself is refused before anything is
/// written: a scene named beside the snapshot, `--set setup.…` (the particles exist already), a
/// snapshot already at or past t_end (zero steps, and "finished").
#[test]
fn restarts_that_would_ignore_the_request_are_refused() {
    let dir = fresh_dir("restart-refusals");
    let summary = run("sod", SMALL_SOD, &dir);
    let last = summary.last_snapshot.clone().expect("a final snapshot");
    let stop = AtomicBool::new(false);
    let attempt = |scene: &str, sets: &[&str]| {
        let out = dir.join("again");
        let e = phasma::pipeline::run(
            &RunRequest {
                scene: scene.into(),
                sets: sets.iter().map(|s| s.to_string()).collect(),
                restart: Some(last.clone()),
                out: Some(out.clone()),
                threads: Some(1),
                ..RunRequest::default()
            },
            &stop,
        )
        .map(|_| ())
        .unwrap_err();
        assert!(
            !out.exists(),
            "{e}: the refused restart wrote {}",
            out.display()
        );
        e
    };
    let e = attempt("sedov", &[]);
    assert!(e.contains("leave out the scene 'sedov'"), "{e}");
    let e = attempt("", &["setup.nx_left=64"]);
    assert!(
        e.contains("--set setup.nx_left=64: the set-up cannot change on a restart"),
        "{e}"
    );
    let e = attempt("", &[]);
    assert!(
        e.contains("at or past time.t_end") && e.contains("--set time.t_end="),
        "{e}"
    );
    // A PHANTOM dump is drawn, not continued (it used to say "file signature not found").
    let dump =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/phantom-dumps/sod_nx32_00020");
    let e = phasma::pipeline::run(
        &RunRequest {
            restart: Some(dump.clone()),
            out: Some(dir.join("from-dump")),
            ..RunRequest::default()
        },
        &stop,
    )
    .map(|_| ())
    .unwrap_err();
    assert!(
        e.contains("not a Phasma snapshot (not an HDF5 file)"),
        "{e}"
    );
    // Raising t_end is the way on: it runs.
    let t_end = summary.json["time"].as_f64().unwrap() * 2.0;
    let out = dir.join("further");
    let again = phasma::pipeline::run(
        &RunRequest {
            sets: vec![format!("time.t_end={t_end}")],
            restart: Some(last.clone()),
            out: Some(out),
            threads: Some(1),
            ..RunRequest::default()
        },
        &stop,
    )
    .unwrap();
    assert!(again.json["steps"].as_u64().unwrap() > 0);
    assert!((again.json["time"].as_f64().unwrap() - t_end).abs() < 1e-12 * t_end);
}

/// A snapshot without its particles' kinds (boundary or dust) cannot be continued: its walls
/// would become gas. The restart used to run.
#[test]
fn a_snapshot_without_the_particle_kinds_its_scene_needs_is_refused() {
    let dir = fresh_dir("restart-no-kinds");
    run("sod", SMALL_SOD, &dir);
    let path = dir.join("no-kinds.h5");
    std::fs::copy(dir.join("sod_00001.h5"), &path).unwrap();
    {
        let f = hdf5_metno::File::append(&path).unwrap();
        f.group("PartType0")
            .unwrap()
            .unlink("ParticleKind")
            .unwrap();
    }
    let stop = AtomicBool::new(false);
    let e = phasma::pipeline::run(
        &RunRequest {
            restart: Some(path.clone()),
            out: Some(dir.join("again")),
            threads: Some(1),
            ..RunRequest::default()
        },
        &stop,
    )
    .map(|_| ())
    .unwrap_err();
    assert!(
        e.contains("PartType0/ParticleKind") && e.contains("no-kinds.h5"),
        "{e}"
    );
}
