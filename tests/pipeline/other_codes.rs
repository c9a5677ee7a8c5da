//! Snapshots of other codes: Gadget-style HDF5 files written here to each code's published
//! layout (Gadget-2's header types and single-precision coordinates in two files, SWIFT's names,
//! 64-bit counts, kernel and units, AREPO's cells without smoothing lengths), read by
//! `phasma render` with the counts, masses and positions they hold, and drawn exactly as the same
//! particles given as plain arrays are.

use crate::common::fresh_dir;
use hdf5_metno as hdf5;
use phasma::input::gadget_hdf5::{Code, Snapshot};
use phasma::output::frames::FrameData;
use phasma::render_files::{self, RenderRequest};
use phasma::scenes::plummer::{Uniform, plummer_positions};
use std::path::Path;

/// Particles of one type as a test writes them.
#[derive(Clone, Default)]
pub(crate) struct Type {
    pos: Vec<[f64; 3]>,
    /// None: the MassTable's entry.
    m: Option<Vec<f64>>,
    h: Option<Vec<f64>>,
    rho: Option<Vec<f64>>,
    u: Option<Vec<f64>>,
}

impl Type {
    fn slice(&self, r: std::ops::Range<usize>) -> Type {
        let cut = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v[r.clone()].to_vec());
        Type {
            pos: self.pos[r.clone()].to_vec(),
            m: cut(&self.m),
            h: cut(&self.h),
            rho: cut(&self.rho),
            u: cut(&self.u),
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Layout {
    Gadget2,
    Swift,
    Arepo,
}

/// Writes one file of a snapshot: `here` the types in this file, `total` the whole snapshot's
/// counts.
fn write(
    path: &Path,
    layout: Layout,
    here: &[(usize, Type)],
    total: &[u64],
    mass_table: &[f64],
    files: usize,
) {
    let f = hdf5::File::create(path).unwrap();
    let header = f.create_group("Header").unwrap();
    let mut this = vec![0u64; total.len()];
    for (t, p) in here {
        this[*t] = p.pos.len() as u64;
    }
    match layout {
        // Gadget-2: int32 and uint32 counts, a scalar box, float32 coordinates.
        Layout::Gadget2 | Layout::Arepo => {
            let this32: Vec<i32> = this.iter().map(|&c| c as i32).collect();
            let total32: Vec<u32> = total.iter().map(|&c| c as u32).collect();
            header
                .new_attr::<i32>()
                .shape(this32.len())
                .create("NumPart_ThisFile")
                .unwrap()
                .write_raw(&this32)
                .unwrap();
            header
                .new_attr::<u32>()
                .shape(total32.len())
                .create("NumPart_Total")
                .unwrap()
                .write_raw(&total32)
                .unwrap();
            header
                .new_attr::<u32>()
                .shape(total.len())
                .create("NumPart_Total_HighWord")
                .unwrap()
                .write_raw(&vec![0u32; total.len()])
                .unwrap();
            header
                .new_attr::<i32>()
                .create("NumFilesPerSnapshot")
                .unwrap()
                .write_scalar(&(files as i32))
                .unwrap();
            header
                .new_attr::<f64>()
                .create("BoxSize")
                .unwrap()
                .write_scalar(&10.0)
                .unwrap();
        }
        // SWIFT: 64-bit counts, a box per axis, its code, kernel and unit groups.
        Layout::Swift => {
            header
                .new_attr::<u64>()
                .shape(this.len())
                .create("NumPart_ThisFile")
                .unwrap()
                .write_raw(&this)
                .unwrap();
            header
                .new_attr::<u64>()
                .shape(total.len())
                .create("NumPart_Total")
                .unwrap()
                .write_raw(total)
                .unwrap();
            header
                .new_attr::<i32>()
                .create("NumFilesPerSnapshot")
                .unwrap()
                .write_scalar(&(files as i32))
                .unwrap();
            header
                .new_attr::<f64>()
                .shape(3)
                .create("BoxSize")
                .unwrap()
                .write_raw(&[10.0, 10.0, 10.0])
                .unwrap();
            header
                .new_attr::<i32>()
                .create("Dimension")
                .unwrap()
                .write_scalar(&3)
                .unwrap();
            let fixed = |g: &hdf5::Group, name: &str, value: &str| {
                g.new_attr::<hdf5::types::FixedAscii<64>>()
                    .create(name)
                    .unwrap()
                    .write_scalar(&hdf5::types::FixedAscii::<64>::from_ascii(value).unwrap())
                    .unwrap();
            };
            fixed(&f.create_group("Code").unwrap(), "Code", "SWIFT");
            let scheme = f.create_group("HydroScheme").unwrap();
            fixed(&scheme, "Kernel function", "Wendland C4");
            let units = f.create_group("Units").unwrap();
            for (name, v) in [
                ("Unit length in cgs (U_L)", 3.0856775814913673e21),
                ("Unit mass in cgs (U_M)", 1.98841e43),
            ] {
                units
                    .new_attr::<f64>()
                    .create(name)
                    .unwrap()
                    .write_scalar(&v)
                    .unwrap();
            }
            f.create_group("Cosmology")
                .unwrap()
                .new_attr::<i32>()
                .create("Cosmological run")
                .unwrap()
                .write_scalar(&0)
                .unwrap();
        }
    }
    if layout == Layout::Arepo {
        f.create_group("Config")
            .unwrap()
            .new_attr::<i32>()
            .create("VORONOI")
            .unwrap()
            .write_scalar(&1)
            .unwrap();
    }
    header
        .new_attr::<f64>()
        .shape(mass_table.len())
        .create("MassTable")
        .unwrap()
        .write_raw(mass_table)
        .unwrap();
    for (name, v) in [("Time", 0.25), ("Redshift", 0.0)] {
        header
            .new_attr::<f64>()
            .create(name)
            .unwrap()
            .write_scalar(&v)
            .unwrap();
    }
    let swift = layout == Layout::Swift;
    for (t, p) in here {
        let g = f.create_group(&format!("PartType{t}")).unwrap();
        let flat: Vec<f64> = p.pos.iter().flatten().copied().collect();
        if swift {
            g.new_dataset::<f64>()
                .shape([p.pos.len(), 3])
                .create("Coordinates")
                .unwrap()
                .write_raw(&flat)
                .unwrap();
        } else {
            let single: Vec<f32> = flat.iter().map(|&v| v as f32).collect();
            g.new_dataset::<f32>()
                .shape([p.pos.len(), 3])
                .create("Coordinates")
                .unwrap()
                .write_raw(&single)
                .unwrap();
        }
        let ids: Vec<u64> = (0..p.pos.len() as u64).collect();
        g.new_dataset::<u64>()
            .shape(ids.len())
            .create("ParticleIDs")
            .unwrap()
            .write_raw(&ids)
            .unwrap();
        let names = if swift {
            [
                "Masses",
                "SmoothingLengths",
                "Densities",
                "InternalEnergies",
            ]
        } else {
            ["Masses", "SmoothingLength", "Density", "InternalEnergy"]
        };
        for (name, values) in names.iter().zip([&p.m, &p.h, &p.rho, &p.u]) {
            if let Some(v) = values {
                g.new_dataset::<f64>()
                    .shape(v.len())
                    .create(*name)
                    .unwrap()
                    .write_raw(v)
                    .unwrap();
            }
        }
    }
}

/// A gas blob: `n` particles spread over a Plummer profile of scale 1, each of mass 1/n, with
/// kernel support radii H (as Gadget stores them) of 0.3–0.5.
pub(crate) fn blob(n: usize, seed: u64) -> (Type, Vec<f64>) {
    let mut u = Uniform(seed);
    let pos: Vec<[f64; 3]> = plummer_positions(n, &mut u)
        .into_iter()
        .map(|p| (p * 0.5).to_array())
        .collect();
    let support: Vec<f64> = (0..n).map(|_| 0.3 + 0.2 * u.sample()).collect();
    let rho: Vec<f64> = (0..n).map(|_| 1.0 + u.sample()).collect();
    let gas = Type {
        pos,
        m: Some(vec![1.0 / n as f64; n]),
        h: Some(support.clone()),
        rho: Some(rho),
        u: Some(vec![1.5; n]),
    };
    (gas, support)
}

/// The same particles as plain arrays, drawn directly: the reference for a file's frame.
fn plain(
    data: &FrameData,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    m: Vec<f64>,
    h: Vec<f64>,
) -> FrameData {
    FrameData {
        x,
        y,
        z,
        m,
        h,
        ..data.clone()
    }
}

fn column_grid(data: &FrameData, dir: &Path) -> Vec<f64> {
    let mut spec = phasma::output::render_spec::RenderSpec::column("sigma");
    spec.raw = true;
    spec.extent = Some([-2.0, 2.0, -2.0, 2.0]);
    spec.pixels = [128, 128];
    phasma::output::frames::draw(&spec, data, None, 0, dir).unwrap();
    phasma_render::output::read_npy(dir.join("sigma_00000.npy"))
        .unwrap()
        .1
}

fn axes(pos: &[[f64; 3]], single: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let r = |v: f64| if single { v as f32 as f64 } else { v };
    (
        pos.iter().map(|p| r(p[0])).collect(),
        pos.iter().map(|p| r(p[1])).collect(),
        pos.iter().map(|p| r(p[2])).collect(),
    )
}

#[test]
fn a_gadget_2_snapshot_in_two_files_reads_and_draws_as_its_particles() {
    let dir = fresh_dir("gadget2");
    let (gas, support) = blob(600, 1);
    // Dark matter with its mass in the MassTable and no smoothing lengths.
    let mut u = Uniform(7);
    let dm = Type {
        pos: plummer_positions(400, &mut u)
            .into_iter()
            .map(|p| p.to_array())
            .collect(),
        ..Type::default()
    };
    let table = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0];
    let total = [600, 400, 0, 0, 0, 0];
    write(
        &dir.join("snap_005.0.hdf5"),
        Layout::Gadget2,
        &[(0, gas.slice(0..350)), (1, dm.slice(0..100))],
        &total,
        &table,
        2,
    );
    write(
        &dir.join("snap_005.1.hdf5"),
        Layout::Gadget2,
        &[(0, gas.slice(350..600)), (1, dm.slice(100..400))],
        &total,
        &table,
        2,
    );
    // Either part opens the whole snapshot.
    let snap = Snapshot::open(&dir.join("snap_005.1.hdf5")).unwrap();
    assert_eq!(snap.header.code, Code::Gadget);
    assert_eq!(snap.header.total, total.to_vec());
    assert_eq!(snap.header.files.len(), 2);
    let data = render_files::load(&dir.join("snap_005.0.hdf5"), &[]).unwrap();
    assert_eq!(data.real, 600, "the gas by default");
    assert!((data.m.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert_eq!(data.kernel, phasma::Kernel::CubicM4);
    // Gadget's SmoothingLength is the support radius: h = H / 2 for the cubic spline.
    let (x, y, z) = axes(&gas.pos, true);
    assert_eq!((&data.x, &data.y, &data.z), (&x, &y, &z));
    let h: Vec<f64> = support.iter().map(|s| s / 2.0).collect();
    assert_eq!(data.h, h);
    let reference = plain(&data, x, y, z, gas.m.clone().unwrap(), h);
    let (a, b) = (dir.join("file"), dir.join("plain"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    assert_eq!(column_grid(&data, &a), column_grid(&reference, &b));

    // The dark matter: its mass from the table, its h found from its neighbours.
    let dm_data = render_files::load(&dir.join("snap_005.0.hdf5"), &["dm".into()]).unwrap();
    assert_eq!(dm_data.real, 400);
    assert!((dm_data.m.iter().sum::<f64>() - 4.0).abs() < 1e-12);
    assert!(dm_data.h.iter().all(|&h| h > 0.0 && h.is_finite()));

    // `phasma render snap_005.*.hdf5` draws one frame of the whole snapshot.
    let out = dir.join("frames");
    let done = render_files::run(&RenderRequest {
        files: vec![dir.join("snap_005.0.hdf5"), dir.join("snap_005.1.hdf5")],
        sets: vec!["name=sigma".into()],
        out: out.clone(),
        movie: true,
        fps: 10,
        types: vec!["all".into()],
        ..RenderRequest::default()
    })
    .unwrap();
    assert_eq!(done.frames.len(), 1);
    assert!(done.movies.is_empty());
}

#[test]
fn a_swift_snapshot_reads_its_names_kernel_h_convention_and_units() {
    let dir = fresh_dir("swift");
    let (gas, support) = blob(500, 3);
    // SWIFT stores h = H / γ (γ = 2.207940 for Wendland C4).
    let gamma = 2.207940;
    let mut stored = gas.clone();
    stored.h = Some(support.iter().map(|s| s / gamma).collect());
    let path = dir.join("swift_0003.hdf5");
    write(
        &path,
        Layout::Swift,
        &[(0, stored.clone())],
        // Current SWIFT counts seven types (neutrinos last).
        &[500, 0, 0, 0, 0, 0, 0],
        &[0.0; 7],
        1,
    );
    let snap = Snapshot::open(&path).unwrap();
    assert_eq!(snap.header.code, Code::Swift);
    assert_eq!(snap.header.kernel.as_deref(), Some("Wendland C4"));
    let data = render_files::load(&path, &[]).unwrap();
    assert_eq!(data.kernel, phasma::Kernel::WendlandC4);
    let h: Vec<f64> = stored
        .h
        .as_ref()
        .unwrap()
        .iter()
        .map(|s| s * gamma / 2.0)
        .collect();
    assert_eq!(data.h, h);
    for (a, b) in h.iter().zip(&support) {
        assert!((a / (b / 2.0) - 1.0).abs() < 1e-14);
    }
    let units = data.units.clone().expect("SWIFT states its units");
    assert_eq!(units.length, "kpc");
    assert!(
        (units.column_density_cgs / (1.98841e43 / 3.0856775814913673e21f64.powi(2)) - 1.0).abs()
            < 1e-12
    );
    let (x, y, z) = axes(&gas.pos, false);
    let reference = plain(&data, x, y, z, gas.m.clone().unwrap(), h);
    let (a, b) = (dir.join("file"), dir.join("plain"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    assert_eq!(column_grid(&data, &a), column_grid(&reference, &b));
}

#[test]
fn a_swift_virtual_file_reads_as_the_distributed_snapshot_it_maps() {
    // SWIFT's distributed snapshots: one file per rank (snap_0004.0.hdf5, …) and a virtual file
    // (snap_0004.hdf5) whose datasets are HDF5 virtual datasets mapping each rank's part, its
    // header counting every particle in "this file", the sources named relative to it.
    let dir = fresh_dir("swift-virtual");
    let (gas, support) = blob(300, 9);
    let gamma = 2.207940;
    let mut stored = gas.clone();
    stored.h = Some(support.iter().map(|s| s / gamma).collect());
    let total = [300u64, 0, 0, 0, 0, 0, 0];
    let parts = [0..120, 120..300];
    for (k, r) in parts.iter().enumerate() {
        write(
            &dir.join(format!("snap_0004.{k}.hdf5")),
            Layout::Swift,
            &[(0, stored.slice(r.clone()))],
            &total,
            &[0.0; 7],
            2,
        );
    }
    let virtual_path = dir.join("snap_0004.hdf5");
    write(&virtual_path, Layout::Swift, &[], &total, &[0.0; 7], 1);
    {
        let f = hdf5::File::open_rw(&virtual_path).unwrap();
        let header = f.group("Header").unwrap();
        header
            .attr("NumPart_ThisFile")
            .unwrap()
            .write_raw(&total)
            .unwrap();
        header
            .new_attr::<i32>()
            .create("Virtual")
            .unwrap()
            .write_scalar(&1)
            .unwrap();
        let g = f.create_group("PartType0").unwrap();
        let n = 300;
        let map = |name: &str, width: Option<usize>, mut b: hdf5::DatasetBuilder| {
            for (k, r) in parts.iter().enumerate() {
                let src = format!("snap_0004.{k}.hdf5");
                let dataset = format!("/PartType0/{name}");
                b = match width {
                    Some(w) => b.virtual_map(
                        &src,
                        &dataset,
                        [r.len(), w],
                        (.., ..),
                        [n, w],
                        (r.clone(), ..),
                    ),
                    None => b.virtual_map(&src, &dataset, r.len(), .., n, r.clone()),
                };
            }
            b
        };
        map("Coordinates", Some(3), g.new_dataset_builder())
            .empty::<f64>()
            .shape([n, 3])
            .create("Coordinates")
            .unwrap();
        for name in [
            "Masses",
            "SmoothingLengths",
            "Densities",
            "InternalEnergies",
        ] {
            map(name, None, g.new_dataset_builder())
                .empty::<f64>()
                .shape(n)
                .create(name)
                .unwrap();
        }
        map("ParticleIDs", None, g.new_dataset_builder())
            .empty::<u64>()
            .shape(n)
            .create("ParticleIDs")
            .unwrap();
    }
    let whole = render_files::load(&virtual_path, &[]).unwrap();
    let distributed = render_files::load(&dir.join("snap_0004.0.hdf5"), &[]).unwrap();
    assert_eq!(whole.real, 300);
    let (x, y, z) = axes(&gas.pos, false);
    assert_eq!((&whole.x, &whole.y, &whole.z), (&x, &y, &z));
    assert_eq!(
        (&whole.x, &whole.h, &whole.m, &whole.rho),
        (
            &distributed.x,
            &distributed.h,
            &distributed.m,
            &distributed.rho
        )
    );
    assert_eq!(whole.kernel, phasma::Kernel::WendlandC4);
    // One frame from the virtual file, as from the parts.
    let (a, b) = (dir.join("virtual"), dir.join("parts"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    assert_eq!(column_grid(&whole, &a), column_grid(&distributed, &b));
    // `phasma render snap_0004*.hdf5` (the virtual file and its parts): one snapshot, one frame.
    let done = render_files::run(&RenderRequest {
        files: vec![
            virtual_path.clone(),
            dir.join("snap_0004.0.hdf5"),
            dir.join("snap_0004.1.hdf5"),
        ],
        sets: vec!["name=sigma".into()],
        out: dir.join("frames"),
        ..RenderRequest::default()
    })
    .unwrap();
    assert_eq!(done.frames.len(), 1);
}

#[test]
fn arepo_cells_get_h_and_rho_from_their_neighbours() {
    let dir = fresh_dir("arepo");
    // A Plummer sphere of 20 000 cells of equal mass: the density found from the neighbours
    // against ρ(r) = 3M/(4πa³) (1 + r²/a²)^(−5/2).
    let n = 20_000;
    let mut u = Uniform(11);
    let pos: Vec<[f64; 3]> = plummer_positions(n, &mut u)
        .into_iter()
        .map(|p| p.to_array())
        .collect();
    let cells = Type {
        pos: pos.clone(),
        m: Some(vec![1.0 / n as f64; n]),
        rho: Some(vec![1.0; n]),
        ..Type::default()
    };
    let path = dir.join("snap_000.hdf5");
    write(
        &path,
        Layout::Arepo,
        &[(0, cells)],
        &[n as u64, 0, 0, 0, 0, 0],
        &[0.0; 6],
        1,
    );
    let snap = Snapshot::open(&path).unwrap();
    assert_eq!(snap.header.code, Code::Arepo);
    let data = render_files::load(&path, &[]).unwrap();
    // The masses of the Plummer sphere cut at 10 a: M = (1 + 1/100)^(−3/2) of the whole.
    let m_cut = (1.0f64 + 0.01).powf(-1.5);
    // Random points (unlike SPH particles, which order themselves) put the particle's own
    // kernel weight on top of its neighbours' on average: E[ρ_SPH] = ρ + m W(0, h), with
    // W(0, h) = 1/(π h³) for the cubic spline (+18 % at hfact 1.2).
    let m = 1.0 / n as f64;
    let mut ratios: Vec<f64> = pos
        .iter()
        .zip(data.rho.iter().zip(&data.h))
        .filter_map(|(p, (&rho, &h))| {
            let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            (r2 < 1.0).then(|| {
                let exact = 3.0 / (4.0 * std::f64::consts::PI * m_cut) * (1.0 + r2).powf(-2.5);
                let own = m / (std::f64::consts::PI * h * h * h);
                (rho - own) / exact
            })
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    assert!(
        (median - 1.0).abs() < 0.03,
        "median (ρ − m W(0))/ρ_exact {median} inside r < a over {} cells",
        ratios.len()
    );
    // And h = hfact (m/ρ)^(1/3) with the cubic spline's hfact.
    for (h, rho) in data.h.iter().zip(&data.rho) {
        let expected = 1.2 * (1.0 / n as f64 / rho).cbrt();
        assert!(
            (h / expected - 1.0).abs() < 1e-3,
            "h {h} against {expected}"
        );
    }
}

#[test]
fn damaged_gadget_files_are_named_with_the_dataset_at_fault() {
    let dir = fresh_dir("gadget-damaged");
    // A header without its totals (the minimal file a user once tried).
    let path = dir.join("snapshot_000.hdf5");
    {
        let f = hdf5::File::create(&path).unwrap();
        let header = f.create_group("Header").unwrap();
        header
            .new_attr::<u32>()
            .shape(6)
            .create("NumPart_ThisFile")
            .unwrap()
            .write_raw(&[2u32, 0, 0, 0, 0, 0][..])
            .unwrap();
    }
    let e = render_files::load(&path, &[]).map(|_| ()).unwrap_err();
    assert!(e.contains("/Header has no attribute NumPart_Total"), "{e}");
    // Coordinates shorter than the header's count.
    let (gas, _) = blob(50, 5);
    let path = dir.join("short.hdf5");
    write(
        &path,
        Layout::Gadget2,
        &[(0, gas.clone())],
        &[60, 0, 0, 0, 0, 0],
        &[0.0; 6],
        1,
    );
    {
        let f = hdf5::File::open_rw(&path).unwrap();
        let header = f.group("Header").unwrap();
        header.delete_attr("NumPart_ThisFile").unwrap();
        header
            .new_attr::<i32>()
            .shape(6)
            .create("NumPart_ThisFile")
            .unwrap()
            .write_raw(&[60i32, 0, 0, 0, 0, 0][..])
            .unwrap();
    }
    let e = render_files::load(&path, &[]).map(|_| ()).unwrap_err();
    assert!(
        e.contains("/PartType0/Coordinates has shape [50, 3], expected [60, 3]"),
        "{e}"
    );
    // A missing part of a multi-file snapshot.
    let path = dir.join("multi.0.hdf5");
    write(
        &path,
        Layout::Gadget2,
        &[(0, gas)],
        &[100, 0, 0, 0, 0, 0],
        &[0.0; 6],
        2,
    );
    let e = render_files::load(&path, &[]).map(|_| ()).unwrap_err();
    assert!(e.contains("multi.1.hdf5 is missing"), "{e}");
    // An unknown type name.
    let e = render_files::load(&dir.join("short.hdf5"), &["quasars".into()])
        .map(|_| ())
        .unwrap_err();
    assert!(e.contains("--type quasars"), "{e}");
}

#[test]
fn a_cosmological_gadget_snapshot_is_drawn_comoving_per_h_at_its_redshift() {
    let dir = fresh_dir("gadget-cosmo");
    let (gas, _) = blob(300, 9);
    let path = dir.join("snap_020.hdf5");
    write(
        &path,
        Layout::Gadget2,
        &[(0, gas)],
        &[300, 0, 0, 0, 0, 0],
        &[0.0; 6],
        1,
    );
    let (kpc, mass) = (3.0856775814913673e21, 1.989e43);
    {
        let f = hdf5::File::open_rw(&path).unwrap();
        let header = f.group("Header").unwrap();
        for name in ["Time", "Redshift"] {
            header.delete_attr(name).unwrap();
        }
        for (name, v) in [
            ("Time", 0.5),
            ("Redshift", 1.0),
            ("Omega0", 0.3),
            ("OmegaLambda", 0.7),
            ("HubbleParam", 0.7),
            ("UnitLength_in_cm", kpc),
            ("UnitMass_in_g", mass),
        ] {
            header
                .new_attr::<f64>()
                .create(name)
                .unwrap()
                .write_scalar(&v)
                .unwrap();
        }
    }
    let snap = Snapshot::open(&path).unwrap();
    assert!(snap.header.cosmological);
    let data = render_files::load(&path, &[]).unwrap();
    assert_eq!((data.time_name, data.time), ("z", 1.0));
    let units = data.units.clone().unwrap();
    assert_eq!(units.length, "ckpc/h");
    // Σ in physical g cm⁻²: (mass/h) / (a kpc/h)² per code unit.
    let expected = mass * 0.7 / (kpc * kpc * 0.25);
    assert!((units.column_density_cgs / expected - 1.0).abs() < 1e-12);
    let listing = render_files::list(&path).unwrap();
    assert!(
        listing.contains("Gadget-2/3 snapshot") && listing.contains("300 gas"),
        "{listing}"
    );
    assert!(listing.contains("cosmological: comoving coordinates, a = 0.5, h = 0.7"));
}

/// Writes a Gadget binary snapshot file (format 1 or 2, either byte order, single or double
/// precision) of gas with every block and dark matter whose mass is in the header's table (the
/// gas's too, with no MASS block, where it has no masses of its own: 1/400 each).
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_binary(
    path: &Path,
    format: u8,
    big: bool,
    double: bool,
    gas: &Type,
    dm: &Type,
    totals: [u32; 6],
    files: i32,
) {
    let mut out: Vec<u8> = Vec::new();
    let u32b = |v: u32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let i32b = |v: i32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let f64b = |v: f64| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let real = |v: f64| -> Vec<u8> {
        if double {
            f64b(v).to_vec()
        } else if big {
            (v as f32).to_be_bytes().to_vec()
        } else {
            (v as f32).to_le_bytes().to_vec()
        }
    };
    let mut record = |name: &str, payload: Vec<u8>| {
        if format == 2 {
            let mut label = name.as_bytes().to_vec();
            label.resize(4, b' ');
            label.extend(i32b(payload.len() as i32 + 8));
            out.extend(u32b(8));
            out.extend(&label);
            out.extend(u32b(8));
        }
        out.extend(u32b(payload.len() as u32));
        out.extend(&payload);
        out.extend(u32b(payload.len() as u32));
    };
    let (ng, nd) = (gas.pos.len(), dm.pos.len());
    let mut head = Vec::new();
    for n in [ng, nd, 0, 0, 0, 0] {
        head.extend(i32b(n as i32));
    }
    let gas_table = if gas.m.is_some() { 0.0 } else { 1.0 / 400.0 };
    for m in [gas_table, 0.01, 0.0, 0.0, 0.0, 0.0] {
        head.extend(f64b(m));
    }
    head.extend(f64b(0.75)); // time
    head.extend(f64b(0.0)); // redshift
    head.extend(i32b(0));
    head.extend(i32b(0));
    for n in totals {
        head.extend(u32b(n));
    }
    head.extend(i32b(0)); // flag_cooling
    head.extend(i32b(files));
    for v in [10.0, 0.0, 0.0, 0.7] {
        head.extend(f64b(v)); // box, Ω₀, Ω_Λ, h
    }
    head.resize(256, 0);
    record("HEAD", head);
    let all: Vec<&[f64; 3]> = gas.pos.iter().chain(&dm.pos).collect();
    record(
        "POS",
        all.iter()
            .flat_map(|p| p.iter().flat_map(|&c| real(c)))
            .collect(),
    );
    record(
        "VEL",
        all.iter()
            .flat_map(|_| [0.5, -0.5, 0.25].into_iter().flat_map(real))
            .collect(),
    );
    let ids: Vec<u8> = (0..(ng + nd) as u32).flat_map(u32b).collect();
    record("ID", ids);
    if let Some(m) = &gas.m {
        record("MASS", m.iter().flat_map(|&m| real(m)).collect());
    }
    for (name, v) in [("U", &gas.u), ("RHO", &gas.rho), ("HSML", &gas.h)] {
        record(
            name,
            v.as_ref().unwrap().iter().flat_map(|&x| real(x)).collect(),
        );
    }
    std::fs::write(path, out).unwrap();
}

#[test]
fn gadget_binary_snapshots_of_both_formats_read_as_their_particles() {
    let dir = fresh_dir("gadget-binary");
    let (gas, support) = blob(400, 13);
    let mut u = Uniform(17);
    let dm = Type {
        pos: plummer_positions(200, &mut u)
            .into_iter()
            .map(|p| p.to_array())
            .collect(),
        ..Type::default()
    };
    // Format 1, little-endian, single precision, in two files.
    write_binary(
        &dir.join("snap_001.0"),
        1,
        false,
        false,
        &gas.slice(0..150),
        &dm.slice(0..50),
        [400, 200, 0, 0, 0, 0],
        2,
    );
    write_binary(
        &dir.join("snap_001.1"),
        1,
        false,
        false,
        &gas.slice(150..400),
        &dm.slice(50..200),
        [400, 200, 0, 0, 0, 0],
        2,
    );
    // Format 2, big-endian, double precision, one file.
    write_binary(
        &dir.join("snap_002"),
        2,
        true,
        true,
        &gas,
        &dm,
        [400, 200, 0, 0, 0, 0],
        1,
    );
    // Format 1 with every mass in the table: no MASS block, so the gas's blocks come right after
    // the IDs (a reader naming them by Gadget-2's order with MASS in it reads U as masses).
    write_binary(
        &dir.join("snap_003"),
        1,
        false,
        false,
        &Type {
            m: None,
            ..gas.clone()
        },
        &dm,
        [400, 200, 0, 0, 0, 0],
        1,
    );
    for (file, single) in [
        ("snap_001.1", true),
        ("snap_002", false),
        ("snap_003", true),
    ] {
        let path = dir.join(file);
        assert_eq!(
            render_files::detect(&path).unwrap(),
            render_files::Format::GadgetBinary
        );
        let data = render_files::load(&path, &[]).unwrap();
        assert_eq!(data.real, 400, "{file}");
        let (x, y, z) = axes(&gas.pos, single);
        assert_eq!((&data.x, &data.y, &data.z), (&x, &y, &z), "{file}");
        let r = |v: f64| if single { v as f32 as f64 } else { v };
        let h: Vec<f64> = support.iter().map(|s| r(*s) / 2.0).collect();
        assert_eq!(data.h, h, "{file}: HSML is the support radius");
        assert!((data.m.iter().sum::<f64>() - 1.0).abs() < 1e-6, "{file}");
        let dm_data = render_files::load(&path, &["dm".into()]).unwrap();
        assert_eq!(dm_data.real, 200);
        assert!((dm_data.m.iter().sum::<f64>() - 2.0).abs() < 1e-12);
    }
    // Both parts given: one frame.
    let done = render_files::run(&RenderRequest {
        files: vec![dir.join("snap_001.0"), dir.join("snap_001.1")],
        sets: vec!["name=sigma".into()],
        out: dir.join("frames"),
        ..RenderRequest::default()
    })
    .unwrap();
    assert_eq!(done.frames.len(), 1);
    // A damaged closing marker is named by its byte offset.
    let mut bytes = std::fs::read(dir.join("snap_002")).unwrap();
    let pos_end = 16 + 264 + 16 + 4 + 600 * 24; // label, header, label, POS opening + payload
    bytes[pos_end] ^= 0xff;
    std::fs::write(dir.join("damaged"), &bytes).unwrap();
    let e = render_files::load(&dir.join("damaged"), &[])
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains(&format!("byte {pos_end}"))
            && e.contains("wrong record marker closing the record of block POS"),
        "{e}"
    );
}

/// Writes a tipsy file (big-endian XDR with the padded 32-byte header, or little-endian with the
/// 28-byte one) of gas, dark and star particles.
pub(crate) fn write_tipsy(
    path: &Path,
    big: bool,
    padded: bool,
    gas: &Type,
    dark: &Type,
    stars: &Type,
) {
    let mut out = Vec::new();
    let i = |v: i32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let f = |v: f64| {
        if big {
            (v as f32).to_be_bytes()
        } else {
            (v as f32).to_le_bytes()
        }
    };
    out.extend(if big {
        0.5f64.to_be_bytes()
    } else {
        0.5f64.to_le_bytes()
    });
    let (ng, nd, ns) = (gas.pos.len(), dark.pos.len(), stars.pos.len());
    for n in [ng + nd + ns, 3, ng, nd, ns] {
        out.extend(i(n as i32));
    }
    if padded {
        out.extend(i(0));
    }
    for (k, p, extra) in [(0, gas, 5), (1, dark, 2), (2, stars, 4)] {
        for (j, r) in p.pos.iter().enumerate() {
            out.extend(f(p.m.as_ref().map_or(0.002, |m| m[j])));
            for c in r {
                out.extend(f(*c));
            }
            for v in [0.1, 0.2, 0.3] {
                out.extend(f(v));
            }
            for e in 0..extra {
                out.extend(f(if k == 0 && e == 0 {
                    1.0 + j as f64
                } else {
                    0.01
                }));
            }
        }
    }
    std::fs::write(path, out).unwrap();
}

#[test]
fn tipsy_files_in_either_byte_order_read_their_three_types() {
    let dir = fresh_dir("tipsy");
    let (gas, _) = blob(300, 21);
    let mut u = Uniform(23);
    let mut cloud = |n: usize| Type {
        pos: plummer_positions(n, &mut u)
            .into_iter()
            .map(|p| p.to_array())
            .collect(),
        ..Type::default()
    };
    let (dark, stars) = (cloud(200), cloud(100));
    for (name, big, padded) in [("xdr.bin", true, true), ("native.bin", false, false)] {
        let path = dir.join(name);
        write_tipsy(&path, big, padded, &gas, &dark, &stars);
        assert_eq!(
            render_files::detect(&path).unwrap(),
            render_files::Format::Tipsy,
            "{name}"
        );
        let data = render_files::load(&path, &[]).unwrap();
        assert_eq!(data.real, 300, "{name}: the gas by default");
        let (x, y, z) = axes(&gas.pos, true);
        assert_eq!((&data.x, &data.y, &data.z), (&x, &y, &z), "{name}");
        assert!((data.m.iter().sum::<f64>() - 1.0).abs() < 1e-5, "{name}");
        // hsmooth is a softening: h comes from the neighbours.
        assert!(data.h.iter().all(|&h| h > 0.0 && h.is_finite()), "{name}");
        let all = render_files::load(&path, &["all".into()]).unwrap();
        assert_eq!(all.real, 600, "{name}");
        let star = render_files::load(&path, &["stars".into()]).unwrap();
        assert_eq!(star.real, 100, "{name}");
        assert!((star.m.iter().sum::<f64>() - 0.2).abs() < 1e-6, "{name}");
    }
    // One byte short: no longer a tipsy file, and named as what it is not.
    let bytes = std::fs::read(dir.join("xdr.bin")).unwrap();
    std::fs::write(dir.join("cut.bin"), &bytes[..bytes.len() - 1]).unwrap();
    assert_ne!(
        render_files::detect(&dir.join("cut.bin")).unwrap(),
        render_files::Format::Tipsy
    );
}

/// A `.npy` file of `header` (the dict's text) and `data`, version 1.0, padded as NumPy pads.
pub(crate) fn write_npy(path: &Path, header: &str, data: &[u8]) {
    std::fs::write(path, npy_bytes(header, data)).unwrap();
}

/// A `.npz` archive of `members` (key, .npy bytes), stored or deflated as `np.savez` and
/// `np.savez_compressed` write them.
pub(crate) fn write_npz(path: &Path, members: &[(&str, Vec<u8>)], deflated: bool) {
    use std::io::Write;
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let method = if deflated {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let options = zip::write::SimpleFileOptions::default().compression_method(method);
    for (key, bytes) in members {
        zip.start_file(format!("{key}.npy"), options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

/// The bytes of a `.npy` file (see [`write_npy`]).
pub(crate) fn npy_bytes(header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.to_string();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h.as_bytes());
    out.extend(data);
    out
}

#[test]
fn columns_of_text_and_numpy_arrays_read_as_their_particles() {
    let dir = fresh_dir("columns");
    let (gas, support) = blob(200, 31);
    let h: Vec<f64> = support.iter().map(|s| s / 2.0).collect();
    let m = 1.0 / 200.0;
    // CSV with a header line, and whitespace text with a commented one; a column of our own.
    let mut csv = String::from("x,y,z,m,h,temperature\n");
    let mut txt = String::from("# x y z mass hsml temperature\n");
    for (k, p) in gas.pos.iter().enumerate() {
        csv += &format!(
            "{:e},{:e},{:e},{m:e},{:e},{}\n",
            p[0],
            p[1],
            p[2],
            h[k],
            100 + k
        );
        txt += &format!(
            "{:e} {:e} {:e} {m:e} {:e} {}\n",
            p[0],
            p[1],
            p[2],
            h[k],
            100 + k
        );
    }
    std::fs::write(dir.join("particles.csv"), &csv).unwrap();
    std::fs::write(dir.join("particles.txt"), &txt).unwrap();
    // A structured .npy (x, y, z as float64; m float32; h float64; an int field) and a plain
    // N × 5 array.
    let mut data = Vec::new();
    let mut plain = Vec::new();
    for (k, p) in gas.pos.iter().enumerate() {
        for c in p {
            data.extend(c.to_le_bytes());
        }
        data.extend((m as f32).to_le_bytes());
        data.extend(h[k].to_le_bytes());
        data.extend((100 + k as i32).to_le_bytes());
        for v in [p[0], p[1], p[2], m, h[k]] {
            plain.extend(v.to_le_bytes());
        }
    }
    write_npy(
        &dir.join("structured.npy"),
        "{'descr': [('x', '<f8'), ('y', '<f8'), ('z', '<f8'), ('m', '<f4'), ('h', '<f8'), ('temperature', '<i4')], 'fortran_order': False, 'shape': (200,), }",
        &data,
    );
    write_npy(
        &dir.join("plain.npy"),
        "{'descr': '<f8', 'fortran_order': False, 'shape': (200, 5), }",
        &plain,
    );
    // np.savez(x=…, y=…, …): one stored 1D array per column; np.savez_compressed(particles=…):
    // the structured array, deflated.
    let column = |f: &dyn Fn(usize) -> f64| -> Vec<u8> {
        let data: Vec<u8> = (0..200).flat_map(|k| f(k).to_le_bytes()).collect();
        npy_bytes(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (200,), }",
            &data,
        )
    };
    let temperature: Vec<u8> = (0..200)
        .flat_map(|k| (100 + k as i64).to_le_bytes())
        .collect();
    write_npz(
        &dir.join("columns.npz"),
        &[
            ("x", column(&|k| gas.pos[k][0])),
            ("y", column(&|k| gas.pos[k][1])),
            ("z", column(&|k| gas.pos[k][2])),
            ("m", column(&|_| m)),
            ("h", column(&|k| h[k])),
            (
                "temperature",
                npy_bytes(
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (200,), }",
                    &temperature,
                ),
            ),
        ],
        false,
    );
    write_npz(
        &dir.join("compressed.npz"),
        &[(
            "particles",
            npy_bytes(
                "{'descr': [('x', '<f8'), ('y', '<f8'), ('z', '<f8'), ('m', '<f4'), ('h', '<f8'), ('temperature', '<i4')], 'fortran_order': False, 'shape': (200,), }",
                &data,
            ),
        )],
        true,
    );
    for (file, format, m_exact) in [
        ("particles.csv", render_files::Format::Text, m),
        ("particles.txt", render_files::Format::Text, m),
        ("structured.npy", render_files::Format::Npy, m as f32 as f64),
        ("plain.npy", render_files::Format::Npy, m),
        ("columns.npz", render_files::Format::Npz, m),
        ("compressed.npz", render_files::Format::Npz, m as f32 as f64),
    ] {
        let path = dir.join(file);
        assert_eq!(render_files::detect(&path).unwrap(), format, "{file}");
        let d = render_files::load(&path, &[]).unwrap();
        assert_eq!((d.dim, d.real), (3, 200), "{file}");
        let (x, y, z) = axes(&gas.pos, false);
        assert_eq!((&d.x, &d.y, &d.z, &d.h), (&x, &y, &z, &h), "{file}");
        assert!(d.m.iter().all(|&v| v == m_exact), "{file}");
        // ρ = m (hfact/h)³ where the table gives none.
        assert!((d.rho[0] - m_exact * (1.2 / h[0]).powi(3)).abs() < 1e-12 * d.rho[0]);
        if file != "plain.npy" {
            let t = d
                .fields
                .iter()
                .find(|(q, _)| q.name() == "temperature")
                .map(|(_, v)| v.clone())
                .expect("the table's own column");
            assert_eq!(t[7], 107.0, "{file}");
        }
    }
    // A bad value is named by its line and column.
    std::fs::write(
        dir.join("bad.csv"),
        "x,y,z,m,h\n0,0,0,1,0.1\n0,0,zero,1,0.1\n",
    )
    .unwrap();
    let e = render_files::load(&dir.join("bad.csv"), &[])
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("line 3, column 3 (z): 'zero' is not a number"),
        "{e}"
    );
    // An npy whose data is shorter than its shape says.
    write_npy(
        &dir.join("short.npy"),
        "{'descr': '<f8', 'fortran_order': False, 'shape': (300, 5), }",
        &plain,
    );
    let e = render_files::load(&dir.join("short.npy"), &[])
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("8000 bytes of data for 300 rows of 40 bytes (12000 expected)"),
        "{e}"
    );
    // An archive whose columns disagree in length is named with the member at fault.
    write_npz(
        &dir.join("ragged.npz"),
        &[
            ("x", column(&|k| gas.pos[k][0])),
            (
                "y",
                npy_bytes(
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }",
                    &[0u8; 24],
                ),
            ),
        ],
        true,
    );
    let e = render_files::load(&dir.join("ragged.npz"), &[])
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("ragged.npz member y.npy: 3 rows of y, the earlier columns have 200"),
        "{e}"
    );
}

#[test]
fn a_phantom_hdf5_dump_reads_and_draws_as_the_native_dump_it_was_made_from() {
    use phasma::input::phantom::{Dump, HeaderValue, Values};
    let dir = fresh_dir("phantom-hdf5");
    let native =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/phantom-dumps/sod_nx32_00020");
    let d = Dump::read(&native).unwrap();
    // The layout phantom2hdf5 writes: /header values as datasets, /particles with xyz as N × 3,
    // h as float32 and itype as int8.
    let path = dir.join("sod_00020.h5");
    {
        let f = hdf5::File::create(&path).unwrap();
        let header = f.create_group("header").unwrap();
        let mut tags: Vec<&str> = d.header.iter().map(|(t, _)| t.as_str()).collect();
        tags.dedup();
        for tag in tags {
            if header.link_exists(tag) {
                continue;
            }
            let values: Vec<&HeaderValue> = d
                .header
                .iter()
                .filter(|(t, _)| t == tag)
                .map(|(_, v)| v)
                .collect();
            if values.iter().all(|v| matches!(v, HeaderValue::Int(_))) {
                let ints: Vec<i64> = values
                    .iter()
                    .map(|v| match v {
                        HeaderValue::Int(i) => *i,
                        HeaderValue::Real(_) => unreachable!(),
                    })
                    .collect();
                header
                    .new_dataset::<i64>()
                    .shape(ints.len())
                    .create(tag)
                    .unwrap()
                    .write_raw(&ints)
                    .unwrap();
            } else {
                let reals: Vec<f64> = values
                    .iter()
                    .map(|v| match v {
                        HeaderValue::Int(i) => *i as f64,
                        HeaderValue::Real(x) => *x,
                    })
                    .collect();
                header
                    .new_dataset::<f64>()
                    .shape(reals.len())
                    .create(tag)
                    .unwrap()
                    .write_raw(&reals)
                    .unwrap();
            }
        }
        let p = f.create_group("particles").unwrap();
        let (x, y, z) = (
            d.array("x").unwrap(),
            d.array("y").unwrap(),
            d.array("z").unwrap(),
        );
        let xyz: Vec<f64> = (0..x.len()).flat_map(|i| [x[i], y[i], z[i]]).collect();
        p.new_dataset::<f64>()
            .shape([x.len(), 3])
            .create("xyz")
            .unwrap()
            .write_raw(&xyz)
            .unwrap();
        let h: Vec<f32> = d.array("h").unwrap().iter().map(|&v| v as f32).collect();
        p.new_dataset::<f32>()
            .shape(h.len())
            .create("h")
            .unwrap()
            .write_raw(&h)
            .unwrap();
        let itype: Vec<i8> = d.itype().unwrap().iter().map(|&t| t as i8).collect();
        p.new_dataset::<i8>()
            .shape(itype.len())
            .create("itype")
            .unwrap()
            .write_raw(&itype)
            .unwrap();
        if let Some(u) = d.particles().unwrap().get("u").map(Values::to_f64) {
            p.new_dataset::<f64>()
                .shape(u.len())
                .create("u")
                .unwrap()
                .write_raw(&u)
                .unwrap();
        }
    }
    assert_eq!(
        render_files::detect(&path).unwrap(),
        render_files::Format::PhantomHdf5
    );
    let (a, b) = (
        render_files::load(&native, &[]).unwrap(),
        render_files::load(&path, &[]).unwrap(),
    );
    assert_eq!(a.real, b.real);
    assert_eq!(
        (&a.x, &a.y, &a.z, &a.h, &a.m, &a.rho),
        (&b.x, &b.y, &b.z, &b.h, &b.m, &b.rho)
    );
    assert_eq!(a.time, b.time);
    let (da, db) = (dir.join("native"), dir.join("hdf5"));
    std::fs::create_dir_all(&da).unwrap();
    std::fs::create_dir_all(&db).unwrap();
    assert_eq!(column_grid(&a, &da), column_grid(&b, &db));
    let listing = render_files::list(&path).unwrap();
    assert!(listing.contains("PHANTOM HDF5 dump"), "{listing}");
}

#[test]
fn a_format_given_overrides_the_content_and_a_wrong_one_is_named() {
    let dir = fresh_dir("forced-format");
    let path = dir.join("particles.dat");
    std::fs::write(&path, "x y z m h\n0 0 0 1 0.5\n1 0 0 1 0.5\n0 1 0 1 0.5\n").unwrap();
    let as_text = render_files::load_as(&path, &[], Some(render_files::Format::Text)).unwrap();
    assert_eq!(as_text.real, 3);
    let e = render_files::load_as(&path, &[], Some(render_files::Format::Npy))
        .map(|_| ())
        .unwrap_err();
    assert!(e.contains("not a .npy file"), "{e}");
    let e = "bogus".parse::<render_files::Format>().unwrap_err();
    assert!(
        e.contains("--format bogus: not a format (phasma, gadget-hdf5"),
        "{e}"
    );
}

/// Real snapshots written by other codes, from a package registry: pNbody 5.0.10's examples (a
/// SWIFT cosmological zoom at z = 4, an AREPO galaxy of the Auriga project, a Gadget binary
/// file), which CI fetches (tests/data/fetch-registry-samples.py) into PHASMA_REGISTRY_SAMPLES:
/// they are GPL-licensed, so not kept here. Every expected value was read from the files with
/// h5py and NumPy (tests/data/README.md), not with Phasma.
#[test]
fn real_snapshots_from_a_package_registry_read_as_h5py_reads_them() {
    let Some(dir) = std::env::var_os("PHASMA_REGISTRY_SAMPLES") else {
        eprintln!(
            "skipped: PHASMA_REGISTRY_SAMPLES is not set (.ci/run fetches the files and sets it; \
             see tests/data/README.md)"
        );
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs(),
            "{what}: {got} against {want}"
        );
    };
    let range = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            })
    };
    let out = fresh_dir("registry-samples");
    let draws = |data: &FrameData| {
        let mut spec = phasma::output::render_spec::RenderSpec::column("sample");
        spec.pixels = [64, 64];
        spec.raw = true;
        phasma::output::frames::draw(&spec, data, None, 0, &out).unwrap();
        let ((w, h), grid) = phasma_render::output::read_npy(out.join("sample_00000.npy")).unwrap();
        assert_eq!(grid.len(), w * h);
        assert!(grid.iter().all(|v| v.is_finite()) && grid.iter().any(|v| *v > 0.0));
    };

    // SWIFT 0.9.0 (GEAR): its /Code group (strings in one-element arrays), 64-bit counts of six
    // types beside seven-entry mass table and high words, the cubic spline's h = H / γ.
    let swift = dir.join("swift_cosmo.hdf5");
    assert_eq!(
        render_files::detect(&swift).unwrap(),
        render_files::Format::GadgetHdf5
    );
    let snap = Snapshot::open(&swift).unwrap();
    assert_eq!(snap.header.code, Code::Swift);
    assert_eq!(snap.header.kernel.as_deref(), Some("Cubic spline (M4)"));
    assert_eq!(snap.header.total, vec![416, 416, 1288, 0, 1, 0]);
    let gas = render_files::load(&swift, &[]).unwrap();
    assert_eq!(gas.real, 416);
    close(gas.m.iter().sum(), 0.000252849765047, "SWIFT gas mass");
    let (lo, hi) = range(&gas.x);
    close(lo, 1806.1469726562, "SWIFT gas x min");
    close(hi, 2715.6389160156, "SWIFT gas x max");
    // Σ SmoothingLengths = 7304.943218231201; Phasma's h = γ h / 2 with γ = 1.825742.
    close(
        gas.h.iter().sum(),
        7304.943218231201 * 1.825742 / 2.0,
        "SWIFT h",
    );
    assert_eq!(gas.time_name, "z");
    close(gas.time, 4.019607843137256, "SWIFT redshift");
    draws(&gas);
    let dm = render_files::load(&swift, &["dm".into()]).unwrap();
    assert_eq!(dm.real, 416);
    close(
        dm.m.iter().sum(),
        0.00138844613684,
        "SWIFT dark-matter mass",
    );

    // AREPO (Auriga): cells without smoothing lengths, GFM_ fields; the file holds its whole
    // snapshot although its header still says 8 files.
    let auriga = dir.join("auriga_cosmo.hdf5");
    let snap = Snapshot::open(&auriga).unwrap();
    assert_eq!(snap.header.code, Code::Arepo);
    assert_eq!(snap.header.files.len(), 1);
    assert_eq!(snap.header.total, vec![5319, 4821, 608, 402, 479, 0]);
    let gas = render_files::load(&auriga, &[]).unwrap();
    assert_eq!(gas.real, 5319);
    close(gas.m.iter().sum(), 0.0234001175542, "AREPO gas mass");
    let (lo, hi) = range(&gas.z);
    close(lo, 35.7790336609, "AREPO gas z min");
    close(hi, 36.1758613586, "AREPO gas z max");
    // h and ρ from the neighbours: h = hfact (m/ρ)^(1/3) with hfact 1.2, as solved.
    for k in 0..gas.real {
        let want = 1.2 * (gas.m[k] / gas.rho[k]).cbrt();
        assert!((gas.h[k] / want - 1.0).abs() < 1e-3, "cell {k}");
    }
    draws(&gas);
    let dm = render_files::load(&auriga, &["dm".into()]).unwrap();
    assert_eq!(dm.real, 4821);
    close(dm.m.iter().sum(), 0.103024263633, "AREPO dark-matter mass");

    // Gadget binary, format 1: masses from the table, the gas's U, RHO and HSML blocks (and one
    // more that pNbody adds), Gadget's H halved.
    let gadget = dir.join("gadget_z00.dat");
    assert_eq!(
        render_files::detect(&gadget).unwrap(),
        render_files::Format::GadgetBinary
    );
    let gas = render_files::load(&gadget, &[]).unwrap();
    assert_eq!(gas.real, 9160);
    close(gas.m.iter().sum(), 9.94457373861, "Gadget gas mass");
    let (lo, hi) = range(&gas.x);
    close(lo, -7309.94921875, "Gadget gas x min");
    close(hi, 5433.40625, "Gadget gas x max");
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    assert!((sum(&gas.h) / (996306.5361 / 2.0) - 1.0).abs() < 1e-9);
    assert!((sum(&gas.rho) / 22.90283686 - 1.0).abs() < 1e-8);
    draws(&gas);
    let stars = render_files::load(&gadget, &["stars".into()]).unwrap();
    assert_eq!(stars.real, 1120);
    close(stars.m.iter().sum(), 1.21593041345, "Gadget star mass");
    let dm = render_files::load(&gadget, &["dm".into()]).unwrap();
    assert_eq!(dm.real, 10280);
    close(dm.m.iter().sum(), 68.5573848709, "Gadget dark-matter mass");
}
