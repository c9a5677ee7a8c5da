//! `phasma.run`: a scene run as `phasma run` runs it, from Python, returning its summary.
//! Ctrl-C in the interpreter stops it as it stops the CLI (a final snapshot), then raises
//! KeyboardInterrupt.

use crate::errors::must_exist;
use phasma::pipeline::{self, RunRequest};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A Python value as the TOML text of `--set key=value`.
fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            "true"
        } else {
            "false"
        }
        .into());
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(v.extract::<i64>()?.to_string());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return Ok(if x.is_nan() {
            "nan".into()
        } else if x.is_infinite() {
            if x > 0.0 { "inf" } else { "-inf" }.into()
        } else {
            // Rust's shortest round-trip form; TOML needs a digit after the point.
            let s = format!("{x:?}");
            if s.contains(['.', 'e', 'E']) {
                s
            } else {
                format!("{s}.0")
            }
        });
    }
    if v.is_instance_of::<PyString>() {
        let s: String = v.extract()?;
        return serde_json::to_string(&s).map_err(|e| PyValueError::new_err(e.to_string()));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<String>> = v.try_iter()?.map(|x| toml_value(key, &x?)).collect();
        return Ok(format!("[{}]", items?.join(", ")));
    }
    Err(PyTypeError::new_err(format!(
        "set['{key}']: a {} cannot be a scene value (use bool, int, float, str or a list)",
        v.get_type().name()?
    )))
}

/// The `--set` strings of a `set` dict.
fn sets(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    set.iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err("set: keys must be strings such as 'time.t_end'")
            })?;
            Ok(format!("{key}={}", toml_value(&key, &v)?))
        })
        .collect()
}

/// Where a run failed: checking the request (the user's input: ValueError) or running it (an
/// output that cannot be written, a state gone non-finite: RuntimeError).
enum Failure {
    Request(String),
    Run(String),
}

/// run(scene=None, *, set=None, out=None, restart=None, threads=None, backend=None)
///
/// Runs a scene (a built-in name or a scene file) as `phasma run` does, writing its outputs to
/// out (default out/NAME), and returns summary.json's text. set: overrides as {"time.t_end":
/// 0.1, ...}. Ctrl-C stops the run after a final snapshot and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (scene=None, *, set=None, out=None, restart=None, threads=None, backend=None))]
pub fn run(
    py: Python<'_>,
    scene: Option<String>,
    set: Option<&Bound<'_, PyDict>>,
    out: Option<PathBuf>,
    restart: Option<PathBuf>,
    threads: Option<usize>,
    backend: Option<String>,
) -> PyResult<String> {
    crate::init_logging();
    let scene = scene.unwrap_or_default();
    if scene.is_empty() && restart.is_none() {
        return Err(PyValueError::new_err(
            "run: give a scene (a built-in name or a scene file) or restart=SNAPSHOT",
        ));
    }
    if scene.ends_with(".toml") {
        must_exist(std::path::Path::new(&scene), "scene file")?;
    }
    if let Some(r) = &restart {
        must_exist(r, "snapshot")?;
    }
    let render_backend = backend
        .map(|b| b.parse().map_err(crate::errors::render_error))
        .transpose()?;
    let req = RunRequest {
        scene,
        sets: sets(set)?,
        out,
        restart,
        threads,
        progress: false,
        rerun_file: None,
        rerun_connect: None,
        render_backend,
    };
    let stop = AtomicBool::new(false);
    let (result, interrupt) = std::thread::scope(|s| {
        let worker = std::thread::Builder::new()
            .name("phasma-run".into())
            .spawn_scoped(s, || {
                let plan = pipeline::plan(&req).map_err(Failure::Request)?;
                pipeline::execute(&req, plan, &stop).map_err(Failure::Run)
            });
        let worker = match worker {
            Ok(w) => w,
            Err(e) => {
                return (
                    Err(Failure::Run(format!("cannot start the run: {e}"))),
                    None,
                );
            }
        };
        let mut interrupt = None;
        while !worker.is_finished() {
            if interrupt.is_none()
                && let Err(e) = py.check_signals()
            {
                // Stop after a final snapshot, as the CLI does on Ctrl-C.
                stop.store(true, Ordering::SeqCst);
                interrupt = Some(e);
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(20)));
        }
        let result = worker.join().unwrap_or_else(|panic| {
            let why = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            Err(Failure::Run(format!("the run panicked: {why}")))
        });
        (result, interrupt)
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match result {
        Ok(summary) => serde_json::to_string(&summary.json)
            .map_err(|e| PyRuntimeError::new_err(format!("summary: {e}"))),
        Err(Failure::Request(e)) => Err(PyValueError::new_err(e)),
        Err(Failure::Run(e)) => Err(PyRuntimeError::new_err(e)),
    }
}
