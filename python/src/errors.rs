//! Rust errors as Python exceptions: bad input is a ValueError, a file that cannot be read or
//! written an OSError (FileNotFoundError where it does not exist), a missing GPU a RuntimeError.

use phasma_render::RenderError;
use pyo3::PyErr;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use std::path::Path;

pub fn render_error(e: RenderError) -> PyErr {
    match e {
        RenderError::Io { .. } | RenderError::Encode { .. } => PyOSError::new_err(e.to_string()),
        RenderError::NoGpu(_) | RenderError::Gpu(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A file the call must read: FileNotFoundError when it is not there (the message names it).
pub fn must_exist(path: &Path, what: &str) -> Result<(), PyErr> {
    if path.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err(format!(
            "{}: no such {what}",
            path.display()
        )))
    }
}
