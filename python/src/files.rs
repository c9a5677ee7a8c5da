//! `phasma.read`: every file `phasma render` reads, as a dict of NumPy arrays and the header,
//! through the same readers (so the arrays are exactly those the CLI draws).

use crate::errors::must_exist;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use phasma::input::{
    self,
    phantom::{Dump, HeaderValue},
};
use phasma::output::frames::FrameData;
use phasma::render_files;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::Path;

fn floats<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}

/// The arrays every format gives, under the names the map functions take (x, y, z, m, h, rho),
/// and the quantities `phasma render` can draw under their render names.
fn frame_dict<'py>(py: Python<'py>, f: FrameData) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dimension", f.dim)?;
    d.set_item("time", f.time)?;
    d.set_item("time_name", f.time_name)?;
    d.set_item("kernel", f.kernel.name())?;
    d.set_item("x", floats(py, f.x))?;
    if f.dim >= 2 {
        d.set_item("y", floats(py, f.y))?;
    }
    if f.dim == 3 {
        d.set_item("z", floats(py, f.z))?;
    }
    d.set_item("m", floats(py, f.m))?;
    d.set_item("h", floats(py, f.h))?;
    d.set_item("rho", floats(py, f.rho))?;
    let ids: Vec<i64> = f.id.iter().map(|&i| i64::from(i)).collect();
    d.set_item("id", ids.into_pyarray(py))?;
    for (q, v) in f.fields {
        // h is under its own name already.
        if q.name() != "h" {
            d.set_item(q.name(), floats(py, v))?;
        }
    }
    let sinks: Vec<f64> = f.sinks.iter().flatten().copied().collect();
    let sinks = Array2::from_shape_vec((f.sinks.len(), 4), sinks)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    d.set_item("sinks", sinks.into_pyarray(py))?;
    d.set_item("periodic", f.periodic.to_vec())?;
    if f.periodic.iter().any(|&p| p) {
        d.set_item(
            "box",
            (f.box_min.to_array().to_vec(), f.box_max.to_array().to_vec()),
        )?;
    }
    match &f.units {
        Some(u) => {
            let units = PyDict::new(py);
            units.set_item("length", &u.length)?;
            units.set_item("column_density_cgs", u.column_density_cgs)?;
            d.set_item("units", units)?;
        }
        None => d.set_item("units", py.None())?,
    }
    if let Some(dust) = f.dust {
        d.set_item("dust", frame_dict(py, *dust)?)?;
    }
    Ok(d)
}

/// A PHANTOM dump's header (repeated tags as lists), units and raw particle arrays of the
/// particles kept (by their index in the dump, `id`).
fn phantom_extras<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    dump: &Dump,
    ids: &[usize],
) -> PyResult<()> {
    let header = PyDict::new(py);
    for (tag, value) in &dump.header {
        let v = match value {
            HeaderValue::Int(i) => i.into_pyobject(py)?.into_any(),
            HeaderValue::Real(x) => x.into_pyobject(py)?.into_any(),
        };
        match header.get_item(tag)? {
            None => header.set_item(tag, v)?,
            Some(old) => match old.cast::<PyList>() {
                Ok(list) => list.append(v)?,
                Err(_) => header.set_item(tag, PyList::new(py, [old, v])?)?,
            },
        }
    }
    header.set_item("file_id", &dump.file_id)?;
    header.set_item("full_dump", dump.full)?;
    d.set_item("header", header)?;
    let (udist, umass, utime) = dump.units();
    let code_units = PyDict::new(py);
    code_units.set_item("udist_cm", udist)?;
    code_units.set_item("umass_g", umass)?;
    code_units.set_item("utime_s", utime)?;
    d.set_item("code_units", code_units)?;
    let arrays = PyDict::new(py);
    if let Some(block) = dump.blocks.first() {
        for a in &block.arrays {
            if a.values.len() != block.length {
                continue;
            }
            match a.values.to_i64() {
                Some(ints) => {
                    let kept: Vec<i64> = ids.iter().map(|&i| ints[i]).collect();
                    arrays.set_item(&a.tag, kept.into_pyarray(py))?;
                }
                None => {
                    let reals = a.values.to_f64();
                    let kept: Vec<f64> = ids.iter().map(|&i| reals[i]).collect();
                    arrays.set_item(&a.tag, kept.into_pyarray(py))?;
                }
            }
        }
    }
    d.set_item("arrays", arrays)?;
    Ok(())
}

/// Reads `path` (a PHANTOM dump, a Phasma snapshot, a Gadget-style HDF5 or binary snapshot),
/// keeping the particle types in `types` (names as `phasma render --type`: gas unless asked).
pub fn read<'py>(py: Python<'py>, path: &Path, types: &[String]) -> PyResult<Bound<'py, PyDict>> {
    must_exist(path, "file")?;
    let owned = path.to_path_buf();
    let format = render_files::detect(path).map_err(PyOSError::new_err)?;
    if matches!(
        format,
        render_files::Format::GadgetBinary
            | render_files::Format::Tipsy
            | render_files::Format::Text
            | render_files::Format::Npy
            | render_files::Format::Npz
    ) {
        let frame = py
            .detach(|| render_files::load_as(&owned, types, Some(format)))
            .map_err(PyOSError::new_err)?;
        let d = frame_dict(py, frame)?;
        let name = render_files::FORMATS
            .iter()
            .find(|(_, f)| *f == format)
            .map_or("?", |(n, _)| *n);
        d.set_item("format", name)?;
        d.set_item("path", path)?;
        return Ok(d);
    }
    if format == render_files::Format::GadgetHdf5 {
        let (frame, code) = py
            .detach(|| {
                let snap = input::gadget_hdf5::Snapshot::open(&owned)?;
                let chosen = render_files::gadget_types(types, &snap.header)?;
                Ok::<_, String>((render_files::from_gadget(&snap, &chosen)?, snap.header.code))
            })
            .map_err(PyOSError::new_err)?;
        let d = frame_dict(py, frame)?;
        d.set_item("format", "gadget-hdf5")?;
        d.set_item("code", code.name())?;
        d.set_item("path", path)?;
        return Ok(d);
    }
    let itypes = render_files::parse_types(types).map_err(PyValueError::new_err)?;
    if format == render_files::Format::Phasma {
        let (frame, header) = py
            .detach(|| render_files::snapshot_frame(&owned))
            .map_err(PyOSError::new_err)?;
        let d = frame_dict(py, frame)?;
        d.set_item("format", "phasma")?;
        let h = PyDict::new(py);
        h.set_item("scene", &header.scene_name)?;
        h.set_item("run_name", &header.run_name)?;
        h.set_item("step", header.state.steps)?;
        h.set_item("dt_next", header.state.dt_next)?;
        h.set_item("dump_index", header.dump_index)?;
        h.set_item("hfact", header.hfact)?;
        h.set_item("gamma", header.gamma)?;
        h.set_item("code_version", &header.code_version)?;
        h.set_item("scene_file", &header.scene_toml)?;
        d.set_item("header", h)?;
        d.set_item("path", path)?;
        return Ok(d);
    }
    let dump = if format == render_files::Format::PhantomHdf5 {
        py.detach(|| input::phantom_hdf5::read(&owned))
            .map_err(PyOSError::new_err)?
    } else {
        py.detach(|| Dump::read(&owned))
            .map_err(|e| PyOSError::new_err(e.to_string()))?
    };
    let frame = render_files::from_phantom(&dump, &itypes).map_err(PyOSError::new_err)?;
    let ids: Vec<usize> = frame.id.iter().map(|&i| i as usize).collect();
    let d = frame_dict(py, frame)?;
    let name = if format == render_files::Format::PhantomHdf5 {
        "phantom-hdf5"
    } else {
        "phantom"
    };
    d.set_item("format", name)?;
    phantom_extras(py, &d, &dump, &ids)?;
    d.set_item("path", path)?;
    Ok(d)
}
