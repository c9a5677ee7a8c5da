//! `phasma render`: PHANTOM dumps and Phasma snapshots rendered without running anything.

use crate::common::{SMALL_SOD, fresh_dir, run};
use phasma::input::phantom::Dump;
use phasma::render_files::{RenderRequest, run as render};
use std::path::{Path, PathBuf};

fn dump(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/phantom-dumps")
        .join(name)
}

fn request(files: Vec<PathBuf>, sets: &[&str], out: &Path) -> RenderRequest {
    RenderRequest {
        files,
        sets: sets.iter().map(|s| s.to_string()).collect(),
        out: out.to_path_buf(),
        movie: true,
        fps: 10,
        ..RenderRequest::default()
    }
}

#[test]
fn a_column_density_of_a_dump_holds_the_mass_in_the_view() {
    let out = fresh_dir("render-sedov-dump");
    let half = 0.75;
    let n = 300;
    render(&request(
        vec![dump("sedov_n10560_00000")],
        &[
            "name=sigma",
            "raw=true",
            "extent=[-0.75, 0.75, -0.75, 0.75]",
            "pixels=[300, 300]",
        ],
        &out,
    ))
    .unwrap();
    let ((w, h), grid) = phasma_render::output::read_npy(out.join("sigma_00000.npy")).unwrap();
    assert_eq!((w, h), (n, n));
    let area = (2.0 * half / n as f64).powi(2);
    let in_map: f64 = grid.iter().sum::<f64>() * area;
    // Every particle and its kernel lie inside the view: the map holds the total mass.
    let d = Dump::read(&dump("sedov_n10560_00000")).unwrap();
    let total: f64 = d.masses().unwrap().iter().sum();
    assert!((total - 0.9758073580374358).abs() < 1e-12);
    assert!(
        (in_map / total - 1.0).abs() < 1e-5,
        "map {in_map}, dump {total}"
    );
}

#[test]
fn several_dumps_make_one_frame_each_and_a_movie_and_types_can_be_chosen() {
    let out = fresh_dir("render-dusty");
    let files = vec![dump("dustywave_00005_small"), dump("dustywave_00010")];
    let mut req = request(
        files,
        &["name=dust", "raw=true", "extent=[-0.6, 0.6, -0.6, 0.6]"],
        &out,
    );
    req.types = vec!["dust".into()];
    let done = render(&req).unwrap();
    assert_eq!(done.frames.len(), 2);
    assert_eq!(done.movies.len(), 1);
    assert_eq!(done.movies[0].frames, 2);
    // The dust alone: half the mass (the dust-to-gas ratio of this wave is 1).
    let ((w, _), grid) = phasma_render::output::read_npy(out.join("dust_00001.npy")).unwrap();
    let area = (1.2 / w as f64).powi(2);
    let in_map: f64 = grid.iter().sum::<f64>() * area;
    let d = Dump::read(&dump("dustywave_00010")).unwrap();
    let m = d.masses().unwrap();
    let dust: f64 = d
        .itype()
        .unwrap()
        .iter()
        .zip(&m)
        .filter(|(t, _)| **t == 7)
        .map(|(_, m)| m)
        .sum();
    assert!(
        (in_map / dust - 1.0).abs() < 1e-5,
        "map {in_map}, dust {dust}"
    );
    let e = phasma::render_files::parse_types(&["gaz".into()]).unwrap_err();
    assert!(e.starts_with("--type gaz: unknown particle type"), "{e}");
}

#[test]
fn our_snapshots_render_the_same_way() {
    let dir = fresh_dir("render-snapshot");
    run("sod", SMALL_SOD, &dir);
    let out = dir.join("frames");
    let done = render(&request(
        vec![dir.join("sod_00000.h5"), dir.join("sod_00002.h5")],
        &["type=profile", "quantity=density", "name=rho"],
        &out,
    ))
    .unwrap();
    assert_eq!(done.frames.len(), 2);
    let img = image::open(out.join("rho_00001.png")).unwrap();
    assert!(img.width() >= 200);
    // A map of 1D data is refused with a reason.
    let e = render(&request(vec![dir.join("sod_00000.h5")], &[], &out))
        .map(|_| ())
        .unwrap_err();
    assert_eq!(
        e,
        "render 'column': 1D data can only be drawn as a profile (type = \"profile\")"
    );
}

#[test]
fn bad_render_options_and_bad_files_are_named() {
    let out = fresh_dir("render-bad");
    let e = render(&request(
        vec![dump("sod_nx32_00020")],
        &["quantty=density"],
        &out,
    ))
    .map(|_| ())
    .unwrap_err();
    assert!(
        e.starts_with("--set quantty=density: unknown key 'quantty' (did you mean 'quantity'?"),
        "{e}"
    );
    let bad = out.join("truncated");
    let bytes = std::fs::read(dump("sedov_n10560_00000")).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    let e = render(&request(vec![bad.clone()], &[], &out))
        .map(|_| ())
        .unwrap_err();
    assert!(e.starts_with(&format!("{}: byte ", bad.display())), "{e}");
    assert!(e.contains("the file is truncated"), "{e}");
}

#[test]
fn an_hdf5_file_of_no_known_layout_is_named_as_such() {
    let out = fresh_dir("render-unknown-hdf5");
    // HDF5, but neither Phasma's (/Phasma) nor Gadget's (/Header with NumPart_ThisFile).
    let path = out.join("mesh.h5");
    {
        let f = hdf5_metno::File::create(&path).unwrap();
        f.create_group("Grid").unwrap();
    }
    let e = render(&request(vec![path.clone()], &[], &out.join("frames")))
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("neither a Phasma snapshot") && e.contains("nor in the Gadget layout"),
        "{e}"
    );
}
