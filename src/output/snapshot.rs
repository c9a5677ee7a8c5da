//! HDF5 snapshots in the Gadget/SWIFT layout, so h5py, yt and SPLASH's gadget-HDF5 reader open
//! them: `/Header` attributes (`NumPart_ThisFile`, `BoxSize`, `Time`, ...), the gas in
//! `/PartType0` (`Coordinates`, `Velocities`, `Masses`, `SmoothingLength`, `Density`,
//! `InternalEnergy`, `ParticleIDs`, plus our own fields), unit attributes in `/Units` as SWIFT
//! writes them, and everything a restart needs in `/Phasma` (the scene file as TOML text, the step,
//! the next timestep, the index of the modules' records), and each physics module's own state in
//! a group of its choosing (the sinks in `/PartType3`, SWIFT's sink group). Every array is stored in full (f64) precision, in the particles' current
//! order, so a restart continues bit for bit. Files are written to a temporary name and renamed.

use crate::boundary::Domain;
use crate::diagnostics::Diagnostics;
use crate::dim::Vector;
use crate::dust::plugin::{DUST_VARIABLE, DUST_VARIABLE_RATE};
use crate::integrate::{Simulation, StepState};
use crate::particles::{ModuleArray, ParticleKind, Particles};
use crate::physics::{Record, Value};
use hdf5::types::VarLenUnicode;
use hdf5_metno as hdf5;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// What a snapshot holds besides the particles.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotHeader {
    pub dimension: usize,
    pub time: f64,
    pub state: StepState,
    pub scene_name: String,
    /// The run's name (output files are NAME_00003.h5): the scene file's stem or the scene.
    pub run_name: String,
    /// The full scene file the run was started with.
    pub scene_toml: String,
    pub kernel: String,
    pub hfact: f64,
    pub gamma: f64,
    /// Index of this snapshot in the run (NAME_00003.h5 has 3).
    pub dump_index: usize,
    /// Frames written so far (the next frame's index).
    pub frame_index: usize,
    pub code_version: String,
    /// The conserved sums at the run's start (t = 0, however often it was restarted since); None
    /// in snapshots written before they were kept.
    pub run_start: Option<Diagnostics>,
}

/// A copy of the full state, taken between steps, to be written by the output thread.
pub struct SnapshotData<V: Vector> {
    pub header: SnapshotHeader,
    pub particles: Particles<V>,
    /// Per-particle fields the modules show readers (not read back: derived from the state).
    pub fields: Vec<ModuleArray>,
    pub domain: Domain<V>,
}

impl<V: Vector> SnapshotData<V> {
    pub fn capture(
        sim: &Simulation<V>,
        scene_name: &str,
        run_name: &str,
        scene_toml: &str,
        dump_index: usize,
        frame_index: usize,
        run_start: &Diagnostics,
    ) -> Self {
        SnapshotData {
            header: SnapshotHeader {
                dimension: V::DIM,
                time: sim.time,
                state: sim.step_state(),
                scene_name: scene_name.into(),
                run_name: run_name.into(),
                scene_toml: scene_toml.into(),
                kernel: sim.hydro.kernel.name().into(),
                hfact: sim.hydro.hfact,
                gamma: sim.eos.gamma(),
                dump_index,
                frame_index,
                code_version: env!("CARGO_PKG_VERSION").into(),
                run_start: Some(run_start.clone()),
            },
            particles: sim.particles.clone(),
            fields: sim.snapshot_fields(),
            domain: sim.domain,
        }
    }
}

/// True when `path` starts with HDF5's signature (a snapshot, rather than a PHANTOM dump).
pub fn is_hdf5(path: &Path) -> bool {
    use std::io::Read;
    let mut sig = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut sig))
        .is_ok_and(|()| sig == *b"\x89HDF\r\n\x1a\n")
}

fn h5err(path: &Path, what: &str) -> impl Fn(hdf5::Error) -> String + use<> {
    let p = path.display().to_string();
    let what = what.to_string();
    move |e| format!("{p}: {what}: {e}")
}

/// Vectors as an N × 3 array (zeros beyond the dimension), row-major.
fn flatten3<V: Vector>(v: &[V]) -> Vec<f64> {
    let mut out = Vec::with_capacity(3 * v.len());
    for x in v {
        for k in 0..3 {
            out.push(if k < V::DIM { x[k] } else { 0.0 });
        }
    }
    out
}

fn unflatten3<V: Vector>(flat: &[f64]) -> Vec<V> {
    flat.chunks_exact(3)
        .map(|c| {
            let mut v = V::ZERO;
            for k in 0..V::DIM {
                v[k] = c[k];
            }
            v
        })
        .collect()
}

fn text(s: &str) -> Result<VarLenUnicode, String> {
    VarLenUnicode::from_str(s).map_err(|e| format!("cannot store text in HDF5: {e}"))
}

/// Writes `data` to `path` atomically (a temporary file in the same folder, then a rename).
pub fn write<V: Vector>(path: &Path, data: &SnapshotData<V>) -> Result<(), String> {
    let tmp = temporary_name(path);
    let _in_flight = phasma_render::output::InFlight::new(&tmp);
    let result = write_file(&tmp, data);
    match result {
        Ok(()) => std::fs::rename(&tmp, path)
            .map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display())),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or("snapshot".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.tmp"))
}

fn write_file<V: Vector>(path: &Path, data: &SnapshotData<V>) -> Result<(), String> {
    let e = |what: &str| h5err(path, what);
    let p = &data.particles;
    let h = &data.header;
    let n = p.len();
    let file = hdf5::File::create(path).map_err(e("cannot create the file"))?;

    let header = file.create_group("Header").map_err(e("Header"))?;
    // Gas in PartType0; a module's bodies stored as PartType1..5 (the sinks: 3) count there.
    let mut counts = [n as u32, 0, 0, 0, 0, 0];
    for r in &h.state.records {
        let part = r
            .group
            .strip_prefix("PartType")
            .and_then(|k| k.parse::<usize>().ok());
        if let Some(k) = part.filter(|&k| (1..6).contains(&k)) {
            counts[k] = r.items.keys().find_map(|name| r.rows(name)).unwrap_or(0) as u32;
        }
    }
    for name in ["NumPart_ThisFile", "NumPart_Total"] {
        header
            .new_attr::<u32>()
            .shape(6)
            .create(name)
            .and_then(|a| a.write_raw(&counts[..]))
            .map_err(e(name))?;
    }
    let high = [(n as u64 >> 32) as u32, 0, 0, 0, 0, 0];
    header
        .new_attr::<u32>()
        .shape(6)
        .create("NumPart_Total_HighWord")
        .and_then(|a| a.write_raw(&high[..]))
        .map_err(e("NumPart_Total_HighWord"))?;
    header
        .new_attr::<f64>()
        .shape(6)
        .create("MassTable")
        .and_then(|a| a.write_raw(&[0.0f64; 6][..]))
        .map_err(e("MassTable"))?;
    let size = data.domain.size();
    let box_size = (0..V::DIM)
        .map(|k| size[k])
        .filter(|s| s.is_finite())
        .fold(0.0, f64::max);
    let scalars_f64 = [
        ("Time", h.time),
        ("Redshift", 0.0),
        ("BoxSize", box_size),
        ("Omega0", 0.0),
        ("OmegaLambda", 0.0),
        ("HubbleParam", 1.0),
    ];
    for (name, value) in scalars_f64 {
        header
            .new_attr::<f64>()
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(e(name))?;
    }
    let scalars_i32 = [
        ("NumFilesPerSnapshot", 1),
        ("Flag_DoublePrecision", 1),
        ("Flag_Entropy_ICs", 0),
        ("Flag_Sfr", 0),
        ("Flag_Cooling", 0),
        ("Flag_Feedback", 0),
        ("Dimension", V::DIM as i32),
    ];
    for (name, value) in scalars_i32 {
        header
            .new_attr::<i32>()
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(e(name))?;
    }

    // Code units (dimensionless scenes): SWIFT's attribute names, all 1 in cgs.
    let units = file.create_group("Units").map_err(e("Units"))?;
    for name in [
        "Unit length in cgs (U_L)",
        "Unit mass in cgs (U_M)",
        "Unit time in cgs (U_t)",
        "Unit current in cgs (U_I)",
        "Unit temperature in cgs (U_T)",
    ] {
        units
            .new_attr::<f64>()
            .create(name)
            .and_then(|a| a.write_scalar(&1.0))
            .map_err(e(name))?;
    }

    let ours = file.create_group("Phasma").map_err(e("Phasma"))?;
    let texts = [
        ("Code", "Phasma".to_string()),
        ("CodeVersion", h.code_version.clone()),
        ("Scene", h.scene_name.clone()),
        ("RunName", h.run_name.clone()),
        ("SceneFile", h.scene_toml.clone()),
        ("Kernel", h.kernel.clone()),
    ];
    for (name, value) in &texts {
        ours.new_attr::<VarLenUnicode>()
            .create(*name)
            .and_then(|a| a.write_scalar(&text(value).map_err(hdf5::Error::from)?))
            .map_err(e(name))?;
    }
    let reals = [
        ("Time", h.time),
        ("DtNext", h.state.dt_next),
        ("DtSwitch", h.state.dt_switch.unwrap_or(f64::NAN)),
        ("Hfact", h.hfact),
        ("Gamma", h.gamma),
    ];
    for (name, value) in reals {
        ours.new_attr::<f64>()
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(e(name))?;
    }
    let integers = [
        ("Step", h.state.steps),
        ("Dimension", V::DIM as u64),
        ("DumpIndex", h.dump_index as u64),
        ("FrameIndex", h.frame_index as u64),
    ];
    for (name, value) in integers {
        ours.new_attr::<u64>()
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(e(name))?;
    }
    if let Some(start) = &h.run_start {
        let values = start.conserved();
        ours.new_attr::<f64>()
            .shape(values.len())
            .create("RunStart")
            .and_then(|a| a.write_raw(&values[..]))
            .map_err(e("RunStart"))?;
        ours.new_attr::<VarLenUnicode>()
            .create("RunStartFields")
            .and_then(|a| a.write_scalar(&text(Diagnostics::CONSERVED).map_err(hdf5::Error::from)?))
            .map_err(e("RunStartFields"))?;
    }
    let corner =
        |c: V| -> [f64; 3] { std::array::from_fn(|k| if k < V::DIM { c[k] } else { 0.0 }) };
    for (name, value) in [
        ("BoxMin", corner(data.domain.min)),
        ("BoxMax", corner(data.domain.max)),
    ] {
        ours.new_attr::<f64>()
            .shape(3)
            .create(name)
            .and_then(|a| a.write_raw(&value[..]))
            .map_err(e(name))?;
    }
    let periodic = data.domain.periodic.map(i32::from);
    ours.new_attr::<i32>()
        .shape(3)
        .create("Periodic")
        .and_then(|a| a.write_raw(&periodic[..]))
        .map_err(e("Periodic"))?;

    let gas = file.create_group("PartType0").map_err(e("PartType0"))?;
    let vectors = [
        ("Coordinates", &p.x),
        ("Velocities", &p.v),
        ("Accelerations", &p.a),
    ];
    for (name, v) in vectors {
        gas.new_dataset::<f64>()
            .shape([n, 3])
            .create(name)
            .and_then(|d| d.write_raw(&flatten3(v)[..]))
            .map_err(e(name))?;
    }
    for (name, values) in real_fields(p) {
        if let Some(values) = values {
            gas.new_dataset::<f64>()
                .shape(n)
                .create(name)
                .and_then(|d| d.write_raw(values))
                .map_err(e(name))?;
        }
    }
    // The modules' arrays (read back on a restart) and the fields they show readers (not read
    // back), one column per component; the index of the arrays goes in /Phasma.
    for a in p.arrays.iter().chain(&data.fields) {
        let d = if a.width == 1 {
            gas.new_dataset::<f64>().shape(n).create(a.name.as_str())
        } else {
            gas.new_dataset::<f64>()
                .shape([n, a.width])
                .create(a.name.as_str())
        };
        d.and_then(|d| d.write_raw(&a.values[..]))
            .map_err(e(&a.name))?;
    }
    let arrays: String = p.arrays.iter().map(|a| format!("{}\n", a.name)).collect();
    ours.new_attr::<VarLenUnicode>()
        .create("Arrays")
        .and_then(|a| a.write_scalar(&text(&arrays).map_err(hdf5::Error::from)?))
        .map_err(e("Arrays"))?;
    let ids: Vec<u64> = p.id.iter().map(|&i| i as u64).collect();
    gas.new_dataset::<u64>()
        .shape(n)
        .create("ParticleIDs")
        .and_then(|d| d.write_raw(&ids[..]))
        .map_err(e("ParticleIDs"))?;
    if let Some(kind) = &p.kind {
        let kinds: Vec<u8> = kind.iter().map(|&k| k as u8).collect();
        gas.new_dataset::<u8>()
            .shape(n)
            .create("ParticleKind")
            .and_then(|d| d.write_raw(&kinds[..]))
            .map_err(e("ParticleKind"))?;
    }
    // The modules' records, and where they are (for the reader).
    let index: String = h
        .state
        .records
        .iter()
        .map(|r| format!("{}\t{}\n", r.module, r.group))
        .collect();
    ours.new_attr::<VarLenUnicode>()
        .create("Records")
        .and_then(|a| a.write_scalar(&text(&index).map_err(hdf5::Error::from)?))
        .map_err(e("Records"))?;
    for r in &h.state.records {
        write_record(&file, r).map_err(e(&format!("{} ({})", r.group, r.module)))?;
    }
    file.flush().map_err(e("flush"))?;
    Ok(())
}

/// A module's record: its datasets and attributes in its group.
fn write_record(file: &hdf5::File, r: &Record) -> hdf5::Result<()> {
    let g = file.create_group(&r.group)?;
    for (name, value) in &r.items {
        match value {
            Value::Reals { width, values } => {
                let rows = values.len() / width.max(&1);
                let d = if *width == 1 {
                    g.new_dataset::<f64>().shape(rows).create(name.as_str())?
                } else {
                    g.new_dataset::<f64>()
                        .shape([rows, *width])
                        .create(name.as_str())?
                };
                d.write_raw(&values[..])?;
            }
            Value::Counts(c) => g
                .new_dataset::<u64>()
                .shape(c.len())
                .create(name.as_str())?
                .write_raw(&c[..])?,
            Value::Attribute(v) if v.len() == 1 => g
                .new_attr::<f64>()
                .create(name.as_str())?
                .write_scalar(&v[0])?,
            Value::Attribute(v) => g
                .new_attr::<f64>()
                .shape(v.len())
                .create(name.as_str())?
                .write_raw(&v[..])?,
            Value::Count(c) => g.new_attr::<u32>().create(name.as_str())?.write_scalar(c)?,
        }
    }
    Ok(())
}

/// Reads back a record written by [`write_record`]: every dataset and attribute of its group.
fn read_record(
    file: &hdf5::File,
    path: &Path,
    module: &str,
    group: &str,
) -> Result<Record, String> {
    use hdf5::types::{FloatSize, IntSize, TypeDescriptor};
    let e = |what: &str| h5err(path, &format!("{group}/{what}"));
    let g = file.group(group).map_err(e("(the group)"))?;
    let mut r = Record::new(module, group);
    for name in g.member_names().map_err(e("(its members)"))? {
        let d = g.dataset(&name).map_err(e(&name))?;
        let kind = d
            .dtype()
            .and_then(|t| t.to_descriptor())
            .map_err(e(&name))?;
        let shape = d.shape();
        let value = match (kind, shape.len()) {
            (TypeDescriptor::Float(FloatSize::U8), 1 | 2) => Value::Reals {
                width: if shape.len() == 2 { shape[1] } else { 1 },
                values: d.read_raw().map_err(e(&name))?,
            },
            (TypeDescriptor::Unsigned(IntSize::U8), 1) => {
                Value::Counts(d.read_raw().map_err(e(&name))?)
            }
            (kind, _) => {
                return Err(format!(
                    "{}: {group}/{name} holds {kind:?} of shape {shape:?}: not a record's dataset",
                    path.display()
                ));
            }
        };
        r.put(&name, value);
    }
    for name in g.attr_names().map_err(e("(its attributes)"))? {
        let a = g.attr(&name).map_err(e(&name))?;
        let kind = a
            .dtype()
            .and_then(|t| t.to_descriptor())
            .map_err(e(&name))?;
        let value = match kind {
            TypeDescriptor::Float(FloatSize::U8) => {
                Value::Attribute(a.read_raw().map_err(e(&name))?)
            }
            TypeDescriptor::Unsigned(IntSize::U4) => {
                Value::Count(a.read_scalar().map_err(e(&name))?)
            }
            kind => {
                return Err(format!(
                    "{}: attribute {group}/{name} holds {kind:?}: not a record's",
                    path.display()
                ));
            }
        };
        r.put(&name, value);
    }
    Ok(r)
}

/// The modules' records of a snapshot. Snapshots written before records existed hold the sinks
/// in `/PartType3` and what the central mass accreted in the attribute `/Phasma/Accreted`.
fn read_records(file: &hdf5::File, ours: &hdf5::Group, path: &Path) -> Result<Vec<Record>, String> {
    if let Ok(a) = ours.attr("Records") {
        let index = a
            .read_scalar::<VarLenUnicode>()
            .map_err(h5err(path, "attribute /Phasma/Records"))?;
        return index
            .as_str()
            .lines()
            .map(|line| {
                let (module, group) = line.split_once('\t').ok_or_else(|| {
                    format!("{}: /Phasma/Records has the line {line:?}", path.display())
                })?;
                read_record(file, path, module, group)
            })
            .collect();
    }
    let mut records = Vec::new();
    if file.link_exists(crate::sinks::plugin::GROUP) {
        records.push(read_record(
            file,
            path,
            "sinks",
            crate::sinks::plugin::GROUP,
        )?);
    }
    if let Ok(a) = ours.attr("Accreted") {
        let v: Vec<f64> = a
            .read_raw()
            .map_err(h5err(path, "attribute /Phasma/Accreted"))?;
        if v.iter().any(|&x| x != 0.0) {
            let mut r = Record::new("external forces", crate::external::plugin::GROUP);
            r.put("Accreted", Value::Attribute(v));
            records.push(r);
        }
    }
    Ok(records)
}

/// The per-particle reals and their dataset names (absent optional arrays are `None`).
fn real_fields<V: Vector>(p: &Particles<V>) -> [(&'static str, Option<&[f64]>); 15] {
    [
        ("Masses", Some(p.m.as_slice())),
        ("SmoothingLength", Some(p.h.as_slice())),
        ("Density", Some(p.rho.as_slice())),
        ("Pressure", Some(p.p.as_slice())),
        ("SoundSpeed", Some(p.cs.as_slice())),
        ("GradHTerm", Some(p.omega.as_slice())),
        ("VelocityDivergence", Some(p.divv.as_slice())),
        ("VelocityCurl", Some(p.curlv.as_slice())),
        ("SignalSpeed", Some(p.vsig.as_slice())),
        ("InternalEnergy", p.u.as_deref()),
        ("InternalEnergyRate", p.du.as_deref()),
        ("ViscosityAlpha", p.alpha.as_deref()),
        ("VelocityDivergencePrevious", p.divv_prev.as_deref()),
        ("VelocityDivergenceRate", p.divv_rate.as_deref()),
        ("TimestepNext", p.dt_next.as_deref()),
    ]
}

/// The header of a snapshot, without reading the particles.
pub fn read_header(path: &Path) -> Result<SnapshotHeader, String> {
    let e = |what: &str| h5err(path, what);
    let file = hdf5::File::open(path).map_err(e("cannot open as HDF5"))?;
    let ours = file.group("Phasma").map_err(e(
        "no /Phasma group: not a Phasma snapshot (a restart needs one written by phasma run)",
    ))?;
    let text = |name: &str| -> Result<String, String> {
        ours.attr(name)
            .and_then(|a| a.read_scalar::<VarLenUnicode>())
            .map(|s| s.as_str().to_string())
            .map_err(e(&format!("attribute /Phasma/{name}")))
    };
    let real = |name: &str| -> Result<f64, String> {
        ours.attr(name)
            .and_then(|a| a.read_scalar::<f64>())
            .map_err(e(&format!("attribute /Phasma/{name}")))
    };
    let int = |name: &str| -> Result<u64, String> {
        ours.attr(name)
            .and_then(|a| a.read_scalar::<u64>())
            .map_err(e(&format!("attribute /Phasma/{name}")))
    };
    let dt_switch = real("DtSwitch")?;
    Ok(SnapshotHeader {
        dimension: int("Dimension")? as usize,
        time: real("Time")?,
        state: StepState {
            time: real("Time")?,
            steps: int("Step")?,
            dt_next: real("DtNext")?,
            dt_switch: if dt_switch.is_nan() {
                None
            } else {
                Some(dt_switch)
            },
            records: read_records(&file, &ours, path)?,
        },
        scene_name: text("Scene")?,
        run_name: text("RunName")?,
        scene_toml: text("SceneFile")?,
        kernel: text("Kernel")?,
        hfact: real("Hfact")?,
        gamma: real("Gamma")?,
        dump_index: usize::try_from(int("DumpIndex")?)
            .ok()
            .filter(|&d| d < 1 << 40)
            .ok_or_else(|| format!("{}: absurd /Phasma/DumpIndex", path.display()))?,
        frame_index: usize::try_from(int("FrameIndex")?)
            .ok()
            .filter(|&f| f < 1 << 40)
            .ok_or_else(|| format!("{}: absurd /Phasma/FrameIndex", path.display()))?,
        code_version: text("CodeVersion")?,
        run_start: read_run_start(&ours, path)?,
    })
}

/// The run's start, if the snapshot keeps it (under the names it was written with).
fn read_run_start(ours: &hdf5::Group, path: &Path) -> Result<Option<Diagnostics>, String> {
    if !ours
        .attr_names()
        .is_ok_and(|n| n.iter().any(|a| a == "RunStart"))
    {
        return Ok(None);
    }
    let e = |what: &str| h5err(path, what);
    let fields = ours
        .attr("RunStartFields")
        .and_then(|a| a.read_scalar::<VarLenUnicode>())
        .map_err(e("attribute /Phasma/RunStartFields"))?;
    let values: Vec<f64> = ours
        .attr("RunStart")
        .and_then(|a| a.read_raw())
        .map_err(e("attribute /Phasma/RunStart"))?;
    let values: [f64; 16] = values
        .try_into()
        .ok()
        .filter(|_| fields.as_str() == Diagnostics::CONSERVED)
        .ok_or_else(|| {
            format!(
                "{}: /Phasma/RunStart holds '{}', expected '{}'",
                path.display(),
                fields.as_str(),
                Diagnostics::CONSERVED
            )
        })?;
    if values.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{}: /Phasma/RunStart holds a non-finite value",
            path.display()
        ));
    }
    Ok(Some(Diagnostics::from_conserved(&values)))
}

/// Reads the particles of a snapshot written by [`write`], in their stored order.
pub fn read_particles<V: Vector>(path: &Path) -> Result<Particles<V>, String> {
    let e = |what: &str| h5err(path, what);
    let file = hdf5::File::open(path).map_err(e("cannot open as HDF5"))?;
    let gas = file.group("PartType0").map_err(e("no /PartType0 group"))?;
    let n = gas
        .dataset("Masses")
        .map_err(e("PartType0/Masses"))?
        .shape()
        .first()
        .copied()
        .unwrap_or(0);
    let vector = |name: &str| -> Result<Vec<V>, String> {
        let d = gas.dataset(name).map_err(e(&format!("PartType0/{name}")))?;
        if d.shape() != [n, 3] {
            return Err(format!(
                "{}: PartType0/{name} has shape {:?}, expected [{n}, 3]",
                path.display(),
                d.shape()
            ));
        }
        let flat: Vec<f64> = d.read_raw().map_err(e(&format!("PartType0/{name}")))?;
        Ok(unflatten3(&flat))
    };
    let optional = |name: &str| -> Result<Option<Vec<f64>>, String> {
        if !gas.link_exists(name) {
            return Ok(None);
        }
        let d = gas.dataset(name).map_err(e(&format!("PartType0/{name}")))?;
        let values: Vec<f64> = d.read_raw().map_err(e(&format!("PartType0/{name}")))?;
        if values.len() != n {
            return Err(format!(
                "{}: PartType0/{name} has {} values for {n} particles",
                path.display(),
                values.len()
            ));
        }
        Ok(Some(values))
    };
    let required = |name: &str| -> Result<Vec<f64>, String> {
        optional(name)?.ok_or_else(|| format!("{}: PartType0/{name} is missing", path.display()))
    };
    let ids: Vec<u64> = gas
        .dataset("ParticleIDs")
        .and_then(|d| d.read_raw())
        .map_err(e("PartType0/ParticleIDs"))?;
    if ids.len() != n {
        return Err(format!(
            "{}: PartType0/ParticleIDs has {} values for {n} particles",
            path.display(),
            ids.len()
        ));
    }
    let kind = if gas.link_exists("ParticleKind") {
        let raw: Vec<u8> = gas
            .dataset("ParticleKind")
            .and_then(|d| d.read_raw())
            .map_err(e("PartType0/ParticleKind"))?;
        if raw.len() != n {
            return Err(format!(
                "{}: PartType0/ParticleKind has {} values for {n} particles",
                path.display(),
                raw.len()
            ));
        }
        let kinds: Result<Vec<ParticleKind>, String> = raw
            .iter()
            .map(|&k| {
                ParticleKind::from_code(k).ok_or_else(|| {
                    format!(
                        "{}: PartType0/ParticleKind holds {k}, expected 1 (gas), 3 (boundary), \
                         7 (dust) or 8 (dust boundary)",
                        path.display()
                    )
                })
            })
            .collect();
        Some(kinds?)
    } else {
        None
    };
    let mut p = Particles::new(
        vector("Coordinates")?,
        required("Masses")?,
        required("SmoothingLength")?,
    );
    p.v = vector("Velocities")?;
    p.a = vector("Accelerations")?;
    p.rho = required("Density")?;
    p.p = required("Pressure")?;
    p.cs = required("SoundSpeed")?;
    p.omega = required("GradHTerm")?;
    p.divv = required("VelocityDivergence")?;
    p.curlv = required("VelocityCurl")?;
    p.vsig = required("SignalSpeed")?;
    p.u = optional("InternalEnergy")?;
    p.du = optional("InternalEnergyRate")?;
    p.alpha = optional("ViscosityAlpha")?;
    p.divv_prev = optional("VelocityDivergencePrevious")?;
    p.divv_rate = optional("VelocityDivergenceRate")?;
    p.dt_next = optional("TimestepNext")?;
    p.kind = kind;
    // The modules' arrays: those the index names (snapshots before it had one-fluid dust's two).
    let listed: Vec<String> = match file.group("Phasma").and_then(|g| g.attr("Arrays")) {
        Ok(a) => a
            .read_scalar::<VarLenUnicode>()
            .map_err(e("attribute /Phasma/Arrays"))?
            .as_str()
            .lines()
            .map(str::to_string)
            .collect(),
        Err(_) => [DUST_VARIABLE, DUST_VARIABLE_RATE]
            .into_iter()
            .filter(|name| gas.link_exists(name))
            .map(str::to_string)
            .collect(),
    };
    for name in listed {
        let what = format!("PartType0/{name}");
        let d = gas.dataset(&name).map_err(e(&what))?;
        let width = match d.shape()[..] {
            [rows] if rows == n => 1,
            [rows, w] if rows == n && w > 0 => w,
            ref shape => {
                return Err(format!(
                    "{}: {what} has shape {shape:?}, expected [{n}] or [{n}, components]",
                    path.display()
                ));
            }
        };
        let values: Vec<f64> = d.read_raw().map_err(e(&what))?;
        p.arrays.push(ModuleArray {
            name,
            width,
            values,
        });
    }
    p.dust = p.arrays.find(DUST_VARIABLE);
    p.id = ids
        .iter()
        .map(|&i| {
            u32::try_from(i)
                .map_err(|_| format!("{}: particle ID {i} is too large", path.display()))
        })
        .collect::<Result<_, _>>()?;
    check_state(path, &p)?;
    Ok(p)
}

/// Refuses a stored state no run could continue from or draw: a non-finite position or
/// velocity, a mass or h that is not positive and finite, a non-finite or negative u. Names the
/// dataset, the particle (its place in the file and its ID) and the value.
fn check_state<V: Vector>(path: &Path, p: &Particles<V>) -> Result<(), String> {
    let bad = |name: &str, i: usize, value: String, need: &str| {
        Err(format!(
            "{}: PartType0/{name} of particle {i} of the file (ID {}) is {value}: {need}",
            path.display(),
            p.id[i]
        ))
    };
    for i in 0..p.len() {
        if !p.x[i].to_dvec3().is_finite() {
            return bad(
                "Coordinates",
                i,
                format!("{:?}", p.x[i].to_dvec3()),
                "must be finite",
            );
        }
        if !p.v[i].to_dvec3().is_finite() {
            return bad(
                "Velocities",
                i,
                format!("{:?}", p.v[i].to_dvec3()),
                "must be finite",
            );
        }
        if !(p.m[i] > 0.0 && p.m[i].is_finite()) {
            return bad("Masses", i, p.m[i].to_string(), "must be > 0 and finite");
        }
        if !(p.h[i] > 0.0 && p.h[i].is_finite()) {
            return bad(
                "SmoothingLength",
                i,
                p.h[i].to_string(),
                "must be > 0 and finite",
            );
        }
        if let Some(u) = &p.u
            && !(u[i] >= 0.0 && u[i].is_finite())
        {
            return bad(
                "InternalEnergy",
                i,
                u[i].to_string(),
                "must be ≥ 0 and finite",
            );
        }
    }
    Ok(())
}
