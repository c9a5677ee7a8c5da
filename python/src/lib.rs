//! The compiled part of the `phasma` Python package (`phasma._phasma`): Phasma's SPH renderer
//! on NumPy arrays, the snapshot readers and runs. The package's `__init__.py` wraps the maps
//! in `phasma.Map` (an ndarray that knows its extent) and adds the matplotlib helper.

mod arrays;
mod errors;
mod files;
mod maps;
mod runs;

use maps::{Arrays, Extent, MapArgs, Sum};
use numpy::{PyArray2, PyArray3, PyReadonlyArray2};
use phasma_render::Weighting;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Warnings of runs and readers on standard error (RUST_LOG overrides), set up once.
fn init_logging() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let filter = tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
        let _ = tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .with_target(false)
            .without_time()
            .try_init();
    });
}

#[allow(clippy::too_many_arguments)]
fn map_args<'py>(
    extent: Option<Extent>,
    pixels: Option<Bound<'py, PyAny>>,
    kernel: String,
    exact: bool,
    plane: String,
    rotation: Option<Bound<'py, PyAny>>,
    slice_z: f64,
    threads: Option<usize>,
    backend: String,
) -> MapArgs<'py> {
    MapArgs {
        extent,
        pixels,
        kernel,
        exact,
        plane,
        rotation,
        slice_z,
        threads,
        backend,
    }
}

type MapResult<'py> = PyResult<(Bound<'py, PyArray2<f64>>, Extent)>;

/// column_density(x, y, z, m, h, *, extent=None, pixels=512, kernel="cubic", exact=False,
/// plane="xy", rotation=None, threads=None, backend="cpu")
///
/// Column density Σ m F(|R − R_b|/h_b)/h_b² of 3D particles (z given), or the surface density
/// Σ m W₂ of 2D ones (z=None), on a pixel grid. Each particle puts exactly its mass into the
/// image. Returns a phasma.Map: the image, rows from the bottom (imshow with origin="lower"),
/// with the extent drawn (the compiled function gives the pair (image, extent)).
#[pyfunction]
#[pyo3(signature = (x, y, z, m, h, *, extent=None, pixels=None, kernel="cubic".to_string(), exact=false, plane="xy".to_string(), rotation=None, threads=None, backend="cpu".to_string()))]
#[allow(clippy::too_many_arguments)]
fn column_density<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    y: &Bound<'py, PyAny>,
    z: Option<&Bound<'py, PyAny>>,
    m: &Bound<'py, PyAny>,
    h: &Bound<'py, PyAny>,
    extent: Option<Extent>,
    pixels: Option<Bound<'py, PyAny>>,
    kernel: String,
    exact: bool,
    plane: String,
    rotation: Option<Bound<'py, PyAny>>,
    threads: Option<usize>,
    backend: String,
) -> MapResult<'py> {
    let arrays = Arrays::read(x, y, z, m, h, None, None)?;
    let args = map_args(
        extent, pixels, kernel, exact, plane, rotation, 0.0, threads, backend,
    );
    maps::draw(py, &arrays, Sum::Column, &args)
}

fn weighting(name: &str) -> PyResult<Weighting> {
    phasma::output::render_spec::WEIGHTINGS
        .iter()
        .find(|w| w.0 == name)
        .map(|w| w.1)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "weighting '{name}': expected 'density-weighted', 'column' or 'normalised'"
            ))
        })
}

/// project(x, y, z, m, h, quantity, *, rho=None, weighting="density-weighted", extent=None,
/// pixels=512, kernel="cubic", exact=False, plane="xy", rotation=None, threads=None,
/// backend="cpu")
///
/// A quantity along the line of sight: "density-weighted" ∫ρA dz / ∫ρ dz (SPLASH's default),
/// "column" ∫A dz, or "normalised" Σ m/ρ A F / Σ m/ρ F; the last two need rho.
#[pyfunction]
#[pyo3(signature = (x, y, z, m, h, quantity, *, rho=None, weighting="density-weighted".to_string(), extent=None, pixels=None, kernel="cubic".to_string(), exact=false, plane="xy".to_string(), rotation=None, threads=None, backend="cpu".to_string()))]
#[allow(clippy::too_many_arguments)]
fn project<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    y: &Bound<'py, PyAny>,
    z: Option<&Bound<'py, PyAny>>,
    m: &Bound<'py, PyAny>,
    h: &Bound<'py, PyAny>,
    quantity: &Bound<'py, PyAny>,
    rho: Option<&Bound<'py, PyAny>>,
    weighting: String,
    extent: Option<Extent>,
    pixels: Option<Bound<'py, PyAny>>,
    kernel: String,
    exact: bool,
    plane: String,
    rotation: Option<Bound<'py, PyAny>>,
    threads: Option<usize>,
    backend: String,
) -> MapResult<'py> {
    let w = self::weighting(&weighting)?;
    let arrays = Arrays::read(x, y, z, m, h, rho, Some(quantity))?;
    let args = map_args(
        extent, pixels, kernel, exact, plane, rotation, 0.0, threads, backend,
    );
    maps::draw(py, &arrays, Sum::Project(w), &args)
}

/// slice(x, y, z, m, h, quantity=None, *, rho=None, normalise=False, z_slice=0.0, extent=None,
/// pixels=512, kernel="cubic", exact=False, plane="xy", rotation=None, threads=None,
/// backend="cpu")
///
/// A cross section through the plane at view depth z_slice: the density Σ m W (no quantity), or
/// Σ m/ρ A W of a quantity (rho needed), divided by Σ m/ρ W if normalise.
#[pyfunction]
#[pyo3(signature = (x, y, z, m, h, quantity=None, *, rho=None, normalise=false, z_slice=0.0, extent=None, pixels=None, kernel="cubic".to_string(), exact=false, plane="xy".to_string(), rotation=None, threads=None, backend="cpu".to_string()))]
#[allow(clippy::too_many_arguments)]
fn slice<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    y: &Bound<'py, PyAny>,
    z: &Bound<'py, PyAny>,
    m: &Bound<'py, PyAny>,
    h: &Bound<'py, PyAny>,
    quantity: Option<&Bound<'py, PyAny>>,
    rho: Option<&Bound<'py, PyAny>>,
    normalise: bool,
    z_slice: f64,
    extent: Option<Extent>,
    pixels: Option<Bound<'py, PyAny>>,
    kernel: String,
    exact: bool,
    plane: String,
    rotation: Option<Bound<'py, PyAny>>,
    threads: Option<usize>,
    backend: String,
) -> MapResult<'py> {
    if quantity.is_none_or(|q| q.is_none()) && normalise {
        return Err(PyValueError::new_err(
            "normalise needs a quantity (a density slice is not normalised)",
        ));
    }
    if rho.is_none_or(|r| r.is_none()) && quantity.is_some_and(|q| !q.is_none()) {
        return Err(PyValueError::new_err(
            "a slice of a quantity needs rho (the volume element m/ρ)",
        ));
    }
    let arrays = Arrays::read(x, y, Some(z), m, h, rho, quantity)?;
    let args = map_args(
        extent, pixels, kernel, exact, plane, rotation, z_slice, threads, backend,
    );
    maps::draw(py, &arrays, Sum::Slice { normalise }, &args)
}

/// figure(image, extent, *, cmap="inferno", log=False, limits=None, label="", x_label="x",
/// y_label="y", title="", time=None, width=800, style="publication", sinks=())
///
/// Phasma's publication figure of a map (frame, ticks, colour bar, time), or the bare map with
/// style="bare", as an (height, width, 3) uint8 RGB array; the same picture `phasma render`
/// writes. sinks: (x, y, radius) in view coordinates, drawn as dots.
#[pyfunction]
#[pyo3(signature = (image, extent, *, cmap="inferno".to_string(), log=false, limits=None, label="".to_string(), x_label="x".to_string(), y_label="y".to_string(), title="".to_string(), time=None, width=800, style="publication".to_string(), sinks=Vec::new()))]
#[allow(clippy::too_many_arguments)]
fn figure<'py>(
    py: Python<'py>,
    image: PyReadonlyArray2<'py, f64>,
    extent: Extent,
    cmap: String,
    log: bool,
    limits: Option<(f64, f64)>,
    label: String,
    x_label: String,
    y_label: String,
    title: String,
    time: Option<f64>,
    width: u32,
    style: String,
    sinks: Vec<(f64, f64, f64)>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    maps::figure(
        py, image, extent, &cmap, log, limits, &label, &x_label, &y_label, &title, time, width,
        &style, sinks,
    )
}

/// read(path, types=None)
///
/// A PHANTOM dump or a Phasma HDF5 snapshot as a dict: x, y, z, m, h, rho (float64 arrays, the
/// particles `phasma render` draws), the other quantities under their render names (u, vx, …),
/// id, time, dimension, kernel, sinks (n × 4: x, y, z, radius), units, header; PHANTOM dumps
/// also their raw arrays ("arrays") and code units. types: PHANTOM particle types to keep
/// (gas unless asked; "all" for every type).
#[pyfunction]
#[pyo3(signature = (path, types=None))]
fn read<'py>(
    py: Python<'py>,
    path: PathBuf,
    types: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    init_logging();
    files::read(py, &path, &types.unwrap_or_default())
}

/// Whether a map call reads this array in place (contiguous float64) rather than converting it.
#[pyfunction]
fn reads_in_place(a: &Bound<'_, PyAny>) -> PyResult<bool> {
    maps::reads_in_place(a)
}

/// The built-in scenes: (name, description) pairs.
#[pyfunction]
fn scenes() -> Vec<(&'static str, &'static str)> {
    phasma::scenes::BUILT_IN.to_vec()
}

#[pymodule]
fn _phasma(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(column_density, m)?)?;
    m.add_function(wrap_pyfunction!(project, m)?)?;
    m.add_function(wrap_pyfunction!(slice, m)?)?;
    m.add_function(wrap_pyfunction!(figure, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(runs::run, m)?)?;
    m.add_function(wrap_pyfunction!(reads_in_place, m)?)?;
    m.add_function(wrap_pyfunction!(scenes, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
