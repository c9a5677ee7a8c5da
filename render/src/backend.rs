//! Which renderer draws a map: the CPU (rayon, every mode and option) or the GPU (wgpu compute
//! shaders, see `gpu`), chosen per call by [`RenderOptions::backend`](crate::RenderOptions).

use crate::error::{RenderError, Result};
use crate::job::Job;
use crate::particles::{Particles, RenderOptions};
use crate::tables::Profile;
use crate::view::View;
use std::fmt;
use std::str::FromStr;

/// The renderer a call asks for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// The GPU where a hardware adapter exists, else the CPU (one log line says why). A software
    /// adapter (Mesa's llvmpipe/lavapipe) does not count: on the same cores the CPU renderer is
    /// faster.
    Auto,
    /// The CPU renderer (the library's default: results identical on every machine).
    #[default]
    Cpu,
    /// The GPU, any adapter including software ones; an error if there is none.
    Gpu,
}

pub const BACKENDS: &[(&str, Backend)] = &[
    ("auto", Backend::Auto),
    ("cpu", Backend::Cpu),
    ("gpu", Backend::Gpu),
];

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = BACKENDS.iter().find(|b| b.1 == *self).map_or("?", |b| b.0);
        f.write_str(name)
    }
}

impl FromStr for Backend {
    type Err = RenderError;
    fn from_str(s: &str) -> Result<Backend> {
        BACKENDS
            .iter()
            .find(|b| b.0 == s)
            .map(|b| b.1)
            .ok_or_else(|| {
                RenderError::BadOption(format!("backend '{s}': expected auto, cpu or gpu"))
            })
    }
}

/// What a backend choice comes to on this machine.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Resolved {
    /// The CPU renderer; with `auto`, the reason no GPU was used.
    Cpu { reason: Option<String> },
    /// The GPU renderer on this adapter (its description).
    Gpu { adapter: String },
}

impl fmt::Display for Resolved {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Resolved::Cpu { reason: None } => f.write_str("CPU"),
            Resolved::Cpu { reason: Some(r) } => write!(f, "CPU ({r})"),
            Resolved::Gpu { adapter } => write!(f, "GPU: {adapter}"),
        }
    }
}

/// Which renderer `backend` uses here (creates the GPU device on first use; `gpu` without an
/// adapter is an error).
pub fn resolve(backend: Backend) -> Result<Resolved> {
    match backend {
        Backend::Cpu => Ok(Resolved::Cpu { reason: None }),
        #[cfg(feature = "gpu")]
        Backend::Gpu => crate::gpu::shared(true).map(|g| Resolved::Gpu {
            adapter: g.adapter().to_string(),
        }),
        #[cfg(feature = "gpu")]
        Backend::Auto => Ok(match crate::gpu::shared(false) {
            Ok(g) => Resolved::Gpu {
                adapter: g.adapter().to_string(),
            },
            Err(e) => Resolved::Cpu {
                reason: Some(auto_reason(&e)),
            },
        }),
        #[cfg(not(feature = "gpu"))]
        Backend::Gpu => Err(RenderError::NoGpu(NOT_BUILT.into())),
        #[cfg(not(feature = "gpu"))]
        Backend::Auto => Ok(Resolved::Cpu {
            reason: Some(NOT_BUILT.into()),
        }),
    }
}

#[cfg(not(feature = "gpu"))]
const NOT_BUILT: &str = "phasma-render was built without its `gpu` feature";

#[cfg(feature = "gpu")]
fn auto_reason(e: &RenderError) -> String {
    match e {
        RenderError::NoGpu(why) => why.clone(),
        other => format!("the GPU failed: {other}"),
    }
}

/// Who draws a render: as `opts.backend` says, or a given GPU renderer.
pub(crate) enum Target<'a> {
    Options,
    #[cfg(feature = "gpu")]
    Renderer(&'a mut crate::gpu::GpuRenderer),
    #[cfg(not(feature = "gpu"))]
    #[allow(dead_code)]
    Never(std::marker::PhantomData<&'a ()>),
}

/// Renders on the GPU if the target resolves to it, returning the image; `None` means the CPU
/// draws. With `auto` a missing or failing GPU falls back to the CPU, logged once.
pub(crate) fn on_gpu(
    target: Target,
    p: &Particles,
    a: Option<&[f64]>,
    job: Job,
    view: &View,
    opts: &RenderOptions,
    prof: &'static Profile,
) -> Result<Option<Vec<f64>>> {
    #[cfg(feature = "gpu")]
    if let Target::Renderer(g) = target {
        return g.render(p, a, job, view, opts, prof).map(Some);
    }
    #[cfg(not(feature = "gpu"))]
    let _ = target;
    match opts.backend {
        Backend::Cpu => Ok(None),
        #[cfg(feature = "gpu")]
        Backend::Gpu => {
            let mut g = crate::gpu::shared(true)?;
            g.render(p, a, job, view, opts, prof).map(Some)
        }
        #[cfg(feature = "gpu")]
        Backend::Auto => {
            let attempt = crate::gpu::shared(false).and_then(|mut g| {
                g.render(p, a, job, view, opts, prof)
                    .map_err(|e| RenderError::NoGpu(format!("the GPU failed: {e}")))
            });
            match attempt {
                Ok(img) => Ok(Some(img)),
                Err(e) => {
                    log_fallback(&auto_reason(&e));
                    Ok(None)
                }
            }
        }
        #[cfg(not(feature = "gpu"))]
        Backend::Gpu => {
            let _ = (p, a, job, view, prof);
            Err(RenderError::NoGpu(NOT_BUILT.into()))
        }
        #[cfg(not(feature = "gpu"))]
        Backend::Auto => {
            log_fallback(NOT_BUILT);
            Ok(None)
        }
    }
}

/// The one line that says `auto` renders on the CPU, and why.
fn log_fallback(reason: &str) {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| tracing::info!("render backend auto: using the CPU renderer ({reason})"));
}
