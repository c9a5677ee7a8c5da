//! The renderer's error type: bad input is reported, never a panic.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("array '{name}' has {got} entries but there are {expected} particles")]
    LengthMismatch {
        name: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("dimension must be 1, 2 or 3, not {0}")]
    BadDimension(usize),
    #[error("particle {index}: smoothing length h = {value} must be finite and positive")]
    BadSmoothingLength { index: usize, value: f64 },
    #[error("particle {index}: {name} = {value} is not finite")]
    NotFinite {
        name: &'static str,
        index: usize,
        value: f64,
    },
    #[error("particle {index}: density = {value} must be finite and positive")]
    BadDensity { index: usize, value: f64 },
    #[error("image size {width}×{height} pixels: both must be at least 1")]
    ZeroPixels { width: usize, height: usize },
    #[error("image size {width}×{height} pixels is too large")]
    TooManyPixels { width: usize, height: usize },
    #[error("view extent [{xmin}, {xmax}] × [{ymin}, {ymax}] must be finite with min < max")]
    BadExtent {
        xmin: f64,
        xmax: f64,
        ymin: f64,
        ymax: f64,
    },
    #[error("{0}")]
    BadOption(String),
    #[error("backend = \"gpu\" but there is no usable GPU: {0}")]
    NoGpu(String),
    #[error("GPU renderer: {0}")]
    Gpu(String),
    #[error("this operation needs {0}")]
    Missing(&'static str),
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("encoding PNG {path}: {message}")]
    Encode { path: PathBuf, message: String },
}

pub type Result<T> = std::result::Result<T, RenderError>;
