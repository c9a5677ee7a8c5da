//! The bodies of the fuzz targets: any input must give a value or an error, never a panic, a
//! hang or an allocation the input does not justify. `fuzz/` drives them with cargo-fuzz
//! (coverage-guided, for long runs); the test suite drives them with its own mutations of seed
//! inputs for a bounded time, so that every CI run fuzzes a little (`tests/pipeline/fuzzing.rs`).

use crate::output::snapshot;
use crate::scene_file::SceneFile;
use crate::with_simulation;
use hdf5_metno as hdf5;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The memory an input may claim (1 GiB): more is refused, as a run refuses what the machine
/// cannot hold.
const MEMORY: Option<f64> = Some(1024.0 * 1024.0 * 1024.0);

/// The scene-file reader: `data` holds `--set` lines, a NUL byte, then the file's text (without
/// a NUL, all of it is the file). Whatever it accepts must also read back from the complete file
/// it writes, to the same file: Err(description) where it does not (a bug, not bad input).
pub fn scene_file(data: &[u8]) -> Result<(), String> {
    let (sets, text) = match data.iter().position(|&b| b == 0) {
        Some(k) => (&data[..k], &data[k + 1..]),
        None => (&[][..], data),
    };
    let sets: Vec<String> = String::from_utf8_lossy(sets)
        .lines()
        .map(str::to_string)
        .collect();
    let text = String::from_utf8_lossy(text);
    let Ok(mut file) = SceneFile::from_text("fuzz.toml", &text, "fuzz", &sets) else {
        return Ok(());
    };
    // What a run checks before allocating (a size it cannot hold is an error, not an abort).
    let (particles, options) = file.scene.size();
    let _ = crate::memory::check_particles(particles, &options, MEMORY);
    let _ = file.scene.warnings();
    let written = file.to_toml();
    let mut again = SceneFile::from_text("written.toml", &written, "fuzz", &[])
        .map_err(|e| format!("the written file does not read back: {e}\n{written}"))?;
    let rewritten = again.to_toml();
    if rewritten != written {
        return Err(format!(
            "the written file reads back to another file:\n{written}\n---\n{rewritten}"
        ));
    }
    Ok(())
}

/// A valid snapshot of each kind the edits start from: a 1D tube with walls (particle kinds),
/// a 3D self-gravitating sphere (the gravity module's arrays) and a disc with a star and a planet
/// as sinks (the sinks' records and group, individual timesteps). Written once per process.
pub fn templates() -> &'static [PathBuf] {
    static TEMPLATES: OnceLock<Vec<PathBuf>> = OnceLock::new();
    TEMPLATES.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("phasma-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder for the fuzz templates");
        [
            ("sod", &["setup.nx_left=8", "time.t_end=0.01"][..]),
            ("freefall", &["setup.n=6", "time.t_end=0.01"][..]),
            ("planet-disc", &["setup.n=100", "time.t_end=0.01"][..]),
        ]
        .iter()
        .map(|(scene, sets)| {
            // A short run of the scene writes its snapshots as every run does.
            let out = dir.join(scene);
            let sets = sets
                .iter()
                .map(|s| s.to_string())
                .chain(
                    [
                        "output.dump_every=0.005",
                        "render=[]",
                        "output.energy_plot=false",
                    ]
                    .map(String::from),
                )
                .collect();
            let request = crate::pipeline::RunRequest {
                scene: scene.to_string(),
                sets,
                out: Some(out.clone()),
                threads: Some(1),
                ..Default::default()
            };
            let stop = std::sync::atomic::AtomicBool::new(false);
            crate::pipeline::run(&request, &stop).expect("the template run");
            out.join(format!("{scene}_00001.h5"))
        })
        .collect()
    })
}

/// Reads a snapshot as every reader does: the header, the particles in their dimension, the
/// render path, and the restart path (the stored scene file rebuilt and the state restored).
pub fn read_snapshot(path: &Path) -> Result<(), String> {
    let header = snapshot::read_header(path)?;
    let _ = crate::render_files::snapshot_frame(path);
    let mut file = SceneFile::from_text("stored", &header.scene_toml, &header.run_name, &[])
        .map_err(|e| e.to_string())?;
    let (particles, options) = file.scene.size();
    crate::memory::check_particles(particles, &options, MEMORY)?;
    let _ = file.to_toml();
    let mut sim = file.scene.build()?;
    if sim.dimension() != header.dimension {
        return Err("dimension".into());
    }
    with_simulation!(&mut sim, s => {
        let particles = snapshot::read_particles(path)?;
        s.restore(particles, header.state.clone())?;
    });
    Ok(())
}

/// The snapshot reader: `data` chooses a template (its first byte) and a list of edits to it —
/// datasets removed, shortened, retyped or given NaN, infinite, negative or huge values;
/// attributes removed or changed; groups removed; the stored scene file's text replaced — then
/// every reader reads the result. Ok whether the readers accept it or not; a panic is the bug.
/// (Edits of HDF5's own structures are not made: those exercise the HDF5 library, not ours.)
pub fn snapshot_edits(data: &[u8], scratch: &Path) -> Result<(), String> {
    let Some((&which, ops)) = data.split_first() else {
        return Ok(());
    };
    let templates = templates();
    let path = scratch.join("edited.h5");
    std::fs::copy(&templates[which as usize % templates.len()], &path)
        .map_err(|e| format!("cannot copy the template: {e}"))?;
    apply_edits(
        &path,
        &["PartType0", "Phasma", "Header", "PartType3", "Units"],
        ops,
    )?;
    let _ = read_snapshot(&path);
    Ok(())
}

/// Applies up to 16 of the input's edits (operation, then argument bytes) to `path`.
fn apply_edits(path: &Path, groups: &[&str], mut ops: &[u8]) -> Result<(), String> {
    let file = hdf5::File::append(path).map_err(|e| e.to_string())?;
    let mut edits = 0;
    while let Some((&op, rest)) = ops.split_first() {
        ops = rest;
        edits += 1;
        if edits > 16 {
            break;
        }
        let mut arg = || {
            let (&b, rest) = ops.split_first().unwrap_or((&0, &[]));
            ops = rest;
            b
        };
        // Failures of an edit itself (a dataset the template lacks) are not the reader's.
        let _ = edit(&file, groups, op, &mut arg);
    }
    Ok(())
}

/// A small Gadget-2-layout snapshot in two files (gas with every field, dark matter with its
/// mass in the MassTable), written once per process: the Gadget reader's template.
pub fn gadget_template() -> &'static Path {
    static TEMPLATE: OnceLock<PathBuf> = OnceLock::new();
    TEMPLATE.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("phasma-fuzz-gadget-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder for the fuzz template");
        for k in 0..2 {
            write_gadget_part(&dir.join(format!("snap.{k}.hdf5")), k)
                .expect("the Gadget template is written");
        }
        dir.join("snap.0.hdf5")
    })
}

fn write_gadget_part(path: &Path, k: usize) -> hdf5::Result<()> {
    let (gas, dm) = (40usize, 30usize);
    let f = hdf5::File::create(path)?;
    let header = f.create_group("Header")?;
    let ints = |name: &str, v: &[i32]| -> hdf5::Result<()> {
        header
            .new_attr::<i32>()
            .shape(v.len())
            .create(name)?
            .write_raw(v)
    };
    ints("NumPart_ThisFile", &[gas as i32, dm as i32, 0, 0, 0, 0])?;
    ints(
        "NumPart_Total",
        &[2 * gas as i32, 2 * dm as i32, 0, 0, 0, 0],
    )?;
    ints("NumPart_Total_HighWord", &[0; 6])?;
    ints("NumFilesPerSnapshot", &[2])?;
    header
        .new_attr::<f64>()
        .shape(6)
        .create("MassTable")?
        .write_raw(&[0.0, 0.01, 0.0, 0.0, 0.0, 0.0])?;
    for (name, v) in [
        ("Time", 0.5),
        ("Redshift", 1.0),
        ("BoxSize", 4.0),
        ("HubbleParam", 0.7),
    ] {
        header.new_attr::<f64>().create(name)?.write_scalar(&v)?;
    }
    let points = |n: usize, seed: usize| -> Vec<f64> {
        (0..3 * n)
            .map(|i| (((i + seed) * 7919 % 1000) as f64 / 250.0) - 2.0)
            .collect()
    };
    let g0 = f.create_group("PartType0")?;
    g0.new_dataset::<f64>()
        .shape([gas, 3])
        .create("Coordinates")?
        .write_raw(&points(gas, 17 * k))?;
    g0.new_dataset::<f64>()
        .shape([gas, 3])
        .create("Velocities")?
        .write_raw(&vec![0.1; 3 * gas])?;
    for (name, v) in [
        ("Masses", 0.02),
        ("SmoothingLength", 1.5),
        ("Density", 0.3),
        ("InternalEnergy", 2.0),
    ] {
        g0.new_dataset::<f64>()
            .shape(gas)
            .create(name)?
            .write_raw(&vec![v; gas])?;
    }
    let ids: Vec<u64> = (0..gas as u64).collect();
    g0.new_dataset::<u64>()
        .shape(gas)
        .create("ParticleIDs")?
        .write_raw(&ids)?;
    f.create_group("PartType1")?
        .new_dataset::<f64>()
        .shape([dm, 3])
        .create("Coordinates")?
        .write_raw(&points(dm, 5 + 3 * k))?;
    Ok(())
}

/// The Gadget-family reader: `data` edits the first file of the template (datasets removed, cut,
/// retyped, given special values; header counts and tables changed), then every reader path
/// reads it: the gas, every type (dark matter gets h from its neighbours), `--list`.
pub fn gadget_edits(data: &[u8], scratch: &Path) -> Result<(), String> {
    let template = gadget_template();
    let dir = template.parent().unwrap_or(Path::new("."));
    for k in 0..2 {
        std::fs::copy(
            dir.join(format!("snap.{k}.hdf5")),
            scratch.join(format!("snap.{k}.hdf5")),
        )
        .map_err(|e| format!("cannot copy the template: {e}"))?;
    }
    let path = scratch.join("snap.0.hdf5");
    apply_edits(&path, &["Header", "PartType0", "PartType1"], data)?;
    let _ = crate::render_files::load(&path, &[]);
    let _ = crate::render_files::load(&path, &["all".to_string()]);
    let _ = crate::render_files::list(&path);
    Ok(())
}

const SPECIAL: [f64; 8] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -1.0,
    0.0,
    1e308,
    -0.0,
    5e-324,
];

fn edit(
    file: &hdf5::File,
    groups: &[&str],
    op: u8,
    arg: &mut dyn FnMut() -> u8,
) -> hdf5::Result<()> {
    let group = file.group(groups[arg() as usize % groups.len()])?;
    let pick = |names: Vec<String>, b: u8| -> Option<String> {
        (!names.is_empty()).then(|| names[b as usize % names.len()].clone())
    };
    match op % 8 {
        // A dataset (or subgroup) removed.
        0 => {
            if let Some(name) = pick(group.member_names()?, arg()) {
                group.unlink(&name)?;
            }
        }
        // A dataset cut to a length (as f64).
        1 => {
            if let Some(name) = pick(group.member_names()?, arg()) {
                let d = group.dataset(&name)?;
                let values: Vec<f64> = d.read_raw().unwrap_or_default();
                let keep = (arg() as usize).min(values.len());
                group.unlink(&name)?;
                group
                    .new_dataset::<f64>()
                    .shape(keep)
                    .create(name.as_str())?
                    .write_raw(&values[..keep])?;
            }
        }
        // One value of a dataset made special.
        2 => {
            if let Some(name) = pick(group.member_names()?, arg()) {
                let d = group.dataset(&name)?;
                let mut values: Vec<f64> = d.read_raw()?;
                if !values.is_empty() {
                    let k = arg() as usize % values.len();
                    values[k] = SPECIAL[arg() as usize % SPECIAL.len()];
                    d.write_raw(&values)?;
                }
            }
        }
        // A dataset retyped: its values as u8 (ids and kinds out of range, reals truncated).
        3 => {
            if let Some(name) = pick(group.member_names()?, arg()) {
                let d = group.dataset(&name)?;
                let shape = d.shape();
                let values: Vec<f64> = d.read_raw()?;
                group.unlink(&name)?;
                let bytes: Vec<u8> = values.iter().map(|&v| v as u8).collect();
                group
                    .new_dataset::<u8>()
                    .shape(shape)
                    .create(name.as_str())?
                    .write_raw(&bytes)?;
            }
        }
        // An attribute removed.
        4 => {
            if let Some(name) = pick(group.attr_names()?, arg()) {
                group.delete_attr(&name)?;
            }
        }
        // An attribute replaced by a special real (where it was an integer, a text or a vector).
        5 => {
            if let Some(name) = pick(group.attr_names()?, arg()) {
                group.delete_attr(&name)?;
                group
                    .new_attr::<f64>()
                    .create(name.as_str())?
                    .write_scalar(&SPECIAL[arg() as usize % SPECIAL.len()])?;
            }
        }
        // An integer attribute given a large value (counts, indices, the dimension).
        6 => {
            if let Some(name) = pick(group.attr_names()?, arg()) {
                let a = group.attr(&name)?;
                if a.read_scalar::<u64>().is_ok() {
                    group.delete_attr(&name)?;
                    let v = [0, 1, 2, 3, 4, u64::MAX, 1 << 40, 255][arg() as usize % 8];
                    group
                        .new_attr::<u64>()
                        .create(name.as_str())?
                        .write_scalar(&v)?;
                }
            }
        }
        // The stored scene file with a line dropped or a value changed.
        _ if file.link_exists("Phasma") => {
            let phasma = file.group("Phasma")?;
            let text = phasma
                .attr("SceneFile")?
                .read_scalar::<hdf5::types::VarLenUnicode>()?
                .as_str()
                .to_string();
            let lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return Ok(());
            }
            let k = arg() as usize % lines.len();
            let replacement = [
                "",
                "threads = 0",
                "[setup]\nn = 1e30",
                "kernel = 7",
                "x = [1,",
            ][arg() as usize % 5];
            let mut changed: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            changed[k] = replacement.to_string();
            let changed = changed.join("\n");
            phasma.delete_attr("SceneFile")?;
            let value: hdf5::types::VarLenUnicode = changed
                .parse()
                .map_err(|e: hdf5::types::StringError| hdf5::Error::from(e.to_string()))?;
            phasma
                .new_attr::<hdf5::types::VarLenUnicode>()
                .create("SceneFile")?
                .write_scalar(&value)?;
        }
        // Elsewhere: an attribute given a negative count.
        _ => {
            if let Some(name) = pick(group.attr_names()?, arg()) {
                group.delete_attr(&name)?;
                group
                    .new_attr::<i64>()
                    .shape(6)
                    .create(name.as_str())?
                    .write_raw(&[-1i64, 1 << 40, 0, 3, -7, 2][..])?;
            }
        }
    }
    Ok(())
}

/// The readers of whole files (Gadget's binary formats, tipsy, PHANTOM's dumps, text tables,
/// `.npy` arrays and `.npz` archives): `data` is the file, detected and read as `phasma render` reads it (every
/// type), and listed.
pub fn binary_file(data: &[u8], scratch: &Path) -> Result<(), String> {
    let path = scratch.join("file.bin");
    std::fs::write(&path, data).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let _ = crate::render_files::load(&path, &["all".to_string()]);
    let _ = crate::render_files::list(&path);
    Ok(())
}
