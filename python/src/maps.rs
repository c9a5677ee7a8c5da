//! Maps of particle arrays: column density, projections and cross sections, with the same views
//! and sums as `phasma render` (the same library calls), and publication figures of them.

use crate::arrays::{Column, check_finite, column, optional};
use crate::errors::render_error;
use glam::{DMat3, DQuat};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyUntypedArrayMethods};
use phasma_render::view::Plane;
use phasma_render::{Backend, Grid, Kernel, Mode, Particles, RenderOptions, View, Weighting};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// (xmin, xmax, ymin, ymax) of the image plane, in view coordinates.
pub type Extent = (f64, f64, f64, f64);

/// Pixels across and up: `n` is n × n.
fn pixels(obj: Option<&Bound<'_, PyAny>>) -> PyResult<(usize, usize)> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok((512, 512));
    };
    let (w, h) = if let Ok(n) = obj.extract::<i64>() {
        (n, n)
    } else {
        obj.extract::<(i64, i64)>().map_err(|_| {
            PyTypeError::new_err("pixels: expected an integer n (n × n) or a pair (nx, ny)")
        })?
    };
    if !(1..=1 << 16).contains(&w) || !(1..=1 << 16).contains(&h) {
        return Err(PyValueError::new_err(format!(
            "pixels = ({w}, {h}): each side must be 1 to 65536"
        )));
    }
    let (w, h) = (w as usize, h as usize);
    // The image, the deposit's two channels and the tiles' copies: about 40 bytes a pixel. Only
    // large images read /proc/meminfo (small renders in a loop should not pay for it).
    let need = 40.0 * w as f64 * h as f64;
    if need > 256e6
        && let Some(free) = phasma::memory::available_bytes()
        && need > 0.5 * free
    {
        return Err(PyValueError::new_err(format!(
            "pixels = ({w}, {h}): the image needs about {:.1} GB, more than half the free memory ({:.1} GB)",
            need / 1e9,
            free / 1e9
        )));
    }
    Ok((w, h))
}

/// The rotation from data to view: `plane` then Euler angles in degrees (about z, y, x), as
/// scene files' `plane` and `rotation`; or a 3 × 3 rotation matrix R (view = R · r).
fn rotation(plane: &str, rotation: Option<&Bound<'_, PyAny>>) -> PyResult<DQuat> {
    let plane = match plane {
        "xy" => Plane::Xy,
        "xz" => Plane::Xz,
        "yz" => Plane::Yz,
        other => {
            return Err(PyValueError::new_err(format!(
                "plane '{other}': expected 'xy', 'xz' or 'yz'"
            )));
        }
    };
    let Some(r) = rotation.filter(|o| !o.is_none()) else {
        return Ok(plane.rotation([0.0; 3]));
    };
    if let Ok(angles) = r.extract::<[f64; 3]>() {
        if angles.iter().any(|a| !a.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "rotation = {angles:?}: the angles must be finite"
            )));
        }
        return Ok(plane.rotation(angles));
    }
    let rows: [[f64; 3]; 3] = r.extract().map_err(|_| {
        PyTypeError::new_err(
            "rotation: expected three Euler angles in degrees (about z, y, x) or a 3 × 3 matrix",
        )
    })?;
    if plane != Plane::Xy {
        return Err(PyValueError::new_err(
            "a rotation matrix is the whole view: leave plane at 'xy'",
        ));
    }
    let m = DMat3::from_cols_array_2d(&rows).transpose();
    let off = (m.transpose() * m - DMat3::IDENTITY).to_cols_array();
    if off.iter().any(|v| !v.is_finite() || v.abs() >= 1e-9) || m.determinant() < 0.0 {
        return Err(PyValueError::new_err(format!(
            "rotation = {rows:?} is not a rotation matrix (orthonormal with determinant +1)"
        )));
    }
    Ok(DQuat::from_mat3(&m).normalize())
}

/// The render's thread pool: the global one, or one of `n` threads (kept for later calls, so a
/// loop of small renders does not start threads each time).
fn pool(threads: Option<usize>) -> PyResult<Option<Arc<rayon::ThreadPool>>> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let Some(n) = threads else { return Ok(None) };
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    if n == 0 || n > 4 * cores {
        return Err(PyValueError::new_err(format!(
            "threads = {n}: must be 1 to {} (four per core)",
            4 * cores
        )));
    }
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = pools.iter().find(|(k, _)| *k == n) {
        return Ok(Some(p.clone()));
    }
    let p = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|i| format!("phasma-python-{i}"))
            .build()
            .map_err(|e| PyValueError::new_err(format!("cannot start {n} threads: {e}")))?,
    );
    pools.push((n, p.clone()));
    Ok(Some(p))
}

/// Everything a map call takes besides the arrays.
pub struct MapArgs<'py> {
    pub extent: Option<Extent>,
    pub pixels: Option<Bound<'py, PyAny>>,
    pub kernel: String,
    pub exact: bool,
    pub plane: String,
    pub rotation: Option<Bound<'py, PyAny>>,
    pub slice_z: f64,
    pub threads: Option<usize>,
    pub backend: String,
}

/// What a map draws.
pub enum Sum {
    Column,
    Project(Weighting),
    /// A cross section of the density (no quantity) or of a quantity, normalised or not.
    Slice {
        normalise: bool,
    },
}

/// The particle arrays of a call, converted once.
pub struct Arrays<'py> {
    pub x: Column<'py>,
    pub y: Column<'py>,
    pub z: Option<Column<'py>>,
    pub m: Column<'py>,
    pub h: Column<'py>,
    pub rho: Option<Column<'py>>,
    pub quantity: Option<Column<'py>>,
}

impl<'py> Arrays<'py> {
    #[allow(clippy::too_many_arguments)]
    pub fn read(
        x: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        z: Option<&Bound<'py, PyAny>>,
        m: &Bound<'py, PyAny>,
        h: &Bound<'py, PyAny>,
        rho: Option<&Bound<'py, PyAny>>,
        quantity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Arrays<'py>> {
        let a = Arrays {
            x: column("x", x)?,
            y: column("y", y)?,
            z: optional("z", z)?,
            m: column("m", m)?,
            h: column("h", h)?,
            rho: optional("rho", rho)?,
            quantity: optional("quantity", quantity)?,
        };
        if let Some(q) = &a.quantity {
            check_finite("quantity", q.as_slice())?;
        }
        Ok(a)
    }

    fn particles(&self) -> Particles<'_> {
        let p = match &self.z {
            Some(z) => Particles::new_3d(
                self.x.as_slice(),
                self.y.as_slice(),
                z.as_slice(),
                self.m.as_slice(),
                self.h.as_slice(),
            ),
            None => Particles::new_2d(
                self.x.as_slice(),
                self.y.as_slice(),
                self.m.as_slice(),
                self.h.as_slice(),
            ),
        };
        match &self.rho {
            Some(r) => p.with_density(r.as_slice()),
            None => p,
        }
    }
}

/// Draws one map; returns the pixels (rows from the bottom, as `imshow(origin="lower")` shows
/// them) and the extent drawn.
pub fn draw<'py>(
    py: Python<'py>,
    arrays: &Arrays<'py>,
    sum: Sum,
    args: &MapArgs<'py>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Extent)> {
    let kernel: Kernel = args
        .kernel
        .parse()
        .map_err(|e: phasma_render::kernel::UnknownKernel| PyValueError::new_err(e.to_string()))?;
    let backend: Backend = args.backend.parse().map_err(render_error)?;
    let opts = RenderOptions::default()
        .with_kernel(kernel)
        .with_backend(backend)
        .with_mode(if args.exact { Mode::Exact } else { Mode::Fast });
    let (w, h) = pixels(args.pixels.as_ref())?;
    let rotation = rotation(&args.plane, args.rotation.as_ref())?;
    let p = arrays.particles();
    let quantity = arrays.quantity.as_ref().map(Column::as_slice);
    if matches!(sum, Sum::Project(_)) && quantity.is_none() {
        return Err(PyValueError::new_err(
            "project needs a quantity (one value per particle)",
        ));
    }
    let pool = pool(args.threads)?;
    let extent = args.extent;
    let slice_z = args.slice_z;
    if !slice_z.is_finite() {
        return Err(PyValueError::new_err(format!(
            "z_slice = {slice_z}: must be finite"
        )));
    }
    // The GIL is released while the threads draw.
    let grid = py
        .detach(|| {
            let work = || -> phasma_render::Result<Grid> {
                let view = match extent {
                    Some((x0, x1, y0, y1)) => {
                        View::new([x0, x1], [y0, y1], w, h).with_rotation(rotation)
                    }
                    None => {
                        // The render checks the lengths; frame what every array covers.
                        let n = p.x.len().min(p.y.len());
                        let n = if p.dim == 3 { n.min(p.z.len()) } else { n };
                        View::framing(rotation, (0..n).map(|b| p.pos(b)), w, h)
                    }
                }
                .with_slice(slice_z);
                match (sum, quantity) {
                    (Sum::Column, _) => phasma_render::column_density(&p, &view, &opts),
                    (Sum::Project(wt), Some(a)) => phasma_render::project(&p, a, wt, &view, &opts),
                    (Sum::Slice { .. }, None) => phasma_render::slice_density(&p, &view, &opts),
                    (Sum::Slice { normalise }, Some(a)) => {
                        phasma_render::slice(&p, a, normalise, &view, &opts)
                    }
                    (Sum::Project(_), None) => unreachable!("checked above"),
                }
            };
            match &pool {
                Some(pool) => pool.install(work),
                None => work(),
            }
        })
        .map_err(render_error)?;
    let extent = (
        grid.x_range[0],
        grid.x_range[1],
        grid.y_range[0],
        grid.y_range[1],
    );
    let image = Array2::from_shape_vec((grid.height, grid.width), grid.data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((image.into_pyarray(py), extent))
}

/// A publication figure (or the bare map) of a 2-D array as an (height, width, 3) uint8 array.
#[allow(clippy::too_many_arguments)]
pub fn figure<'py>(
    py: Python<'py>,
    image: PyReadonlyArray2<'py, f64>,
    extent: Extent,
    cmap: &str,
    log: bool,
    limits: Option<(f64, f64)>,
    label: &str,
    x_label: &str,
    y_label: &str,
    title: &str,
    time: Option<f64>,
    width: u32,
    style: &str,
    sinks: Vec<(f64, f64, f64)>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let shape = image.shape();
    let (rows, cols) = (shape[0], shape[1]);
    if rows == 0 || cols == 0 {
        return Err(PyValueError::new_err("the image has no pixels"));
    }
    let grid = Grid {
        width: cols,
        height: rows,
        x_range: [extent.0, extent.1],
        y_range: [extent.2, extent.3],
        data: image.as_array().iter().copied().collect(),
    };
    let (x0, x1, y0, y1) = extent;
    if !([x0, x1, y0, y1].iter().all(|v| v.is_finite()) && x0 < x1 && y0 < y1) {
        return Err(PyValueError::new_err(format!(
            "extent = {extent:?}: must be finite with xmin < xmax and ymin < ymax"
        )));
    }
    let colours =
        phasma::output::frames::colour_scale(cmap, log, limits.map(|(a, b)| [a, b]), &grid)
            .map_err(render_error)?;
    let markers: Vec<phasma_render::plot::Marker> = sinks
        .iter()
        .map(|&(x, y, radius)| phasma_render::plot::Marker { x, y, radius })
        .collect();
    let picture = match style {
        "publication" => {
            let mut ann = phasma_render::Annotation::new(x_label, y_label, label);
            ann.time = time;
            ann.title = title.to_string();
            let (mut picture, layout) =
                phasma_render::figure(&grid, &colours, &ann, width).map_err(render_error)?;
            phasma_render::plot::mark(&mut picture, layout.map, &grid, &markers);
            picture
        }
        "bare" => {
            let mut picture = phasma_render::plot::bare(&grid, &colours).map_err(render_error)?;
            let rect = [0, 0, picture.width(), picture.height()];
            phasma_render::plot::mark(&mut picture, rect, &grid, &markers);
            picture
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "style '{other}': expected 'publication' or 'bare'"
            )));
        }
    };
    let (w, h) = (picture.width() as usize, picture.height() as usize);
    let rgb = numpy::ndarray::Array3::from_shape_vec((h, w, 3), picture.into_raw())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(rgb.into_pyarray(py))
}

/// Whether the renderer would read `a` in place (the zero-copy path), for the tests.
pub fn reads_in_place(a: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(column("a", a)?.is_borrowed())
}
