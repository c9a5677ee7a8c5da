//! The GPU backend: the CPU renderer's sums (`splat`) as wgpu compute shaders, headless.
//!
//! - One device per process ([`shared`]), its pipelines and buffers created once and reused from
//!   frame to frame; particle arrays stay on the device and only those that changed since the
//!   last render are uploaded (`store`: each array chunk is fingerprinted).
//! - Particles go up in chunks of at most one storage binding's worth, each chunk drawn into the
//!   same image, so the count is limited by device memory rather than by a buffer's size.
//! - One thread per particle normalises and deposits its footprint (S = Σ raw weights over it,
//!   off-image pixels included, as on the CPU); footprints of more than 1024 pixels are passed to
//!   a pass with a workgroup per particle. The fast mode samples pixel centres from the CPU's own
//!   f32 table, always on the image itself (the CPU's `multilevel` grids, a device against the h²
//!   cost of large particles on few cores, are not used); the exact mode integrates each pixel
//!   by 2 × 2 Gauss–Legendre on pieces of at most h/4 clipped to the support (the CPU's scheme for
//!   particles smaller than a pixel; the CPU uses a cumulative table for some of those).
//! - Pixel values are sums of 64-bit fixed-point integers, scaled so that no pixel can overflow
//!   (2^60 / Σ|weights|), added with 32-bit atomics and a carry: exact, and independent of the
//!   order of the additions, so an image is the same bit for bit whatever the chunking.
//! - Positions are uploaded as f32 pairs (hi + lo) about the data's centre and turned into pixel
//!   coordinates in f64 where the device has SHADER_F64 (lavapipe and NVIDIA do), so that the
//!   per-pixel offsets keep f32's relative precision however large the image.

mod store;

use crate::error::{RenderError, Result};
use crate::job::Job;
use crate::kernel::Kernel;
use crate::particles::{Particles, RenderOptions};
use crate::splat::Mode;
use crate::tables::{Profile, ProfileKind, TABLE_SIZE};
use crate::view::View;
use std::collections::HashMap;
use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use store::Store;

/// How the device is chosen.
#[derive(Clone, Debug, Default)]
pub struct GpuConfig {
    /// Pretend there is no adapter (as `PHASMA_HIDE_GPU=1` does): for testing the fallback.
    pub hide_adapters: bool,
    /// At most this many particles per chunk (`PHASMA_GPU_CHUNK`; default: what one storage
    /// binding holds). Smaller chunks change nothing in the image.
    pub max_chunk: Option<usize>,
    /// Use f32 for the positions even where the device has f64 (`PHASMA_GPU_F32=1`).
    pub force_f32: bool,
}

impl GpuConfig {
    /// The configuration the environment asks for.
    pub fn from_env() -> GpuConfig {
        let on = |k: &str| std::env::var(k).is_ok_and(|v| !v.is_empty() && v != "0");
        GpuConfig {
            hide_adapters: on("PHASMA_HIDE_GPU"),
            max_chunk: std::env::var("PHASMA_GPU_CHUNK")
                .ok()
                .and_then(|v| v.parse().ok())
                .filter(|&n: &usize| n > 0),
            force_f32: on("PHASMA_GPU_F32"),
        }
    }
}

/// The adapter a renderer runs on.
#[derive(Clone, Debug)]
pub struct AdapterDescription {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    /// A CPU implementation (llvmpipe/lavapipe, SwiftShader).
    pub software: bool,
    /// Positions are turned into pixels in f64.
    pub f64: bool,
}

impl fmt::Display for AdapterDescription {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        f.write_str(if self.f64 {
            ", f64 positions)"
        } else {
            ", f32 positions)"
        })
    }
}

/// Counters (for tests and logs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuStats {
    /// Renders done.
    pub renders: u64,
    /// Bytes of particle data uploaded so far.
    pub uploaded_bytes: u64,
    /// Chunks the last render was drawn in.
    pub last_chunks: usize,
}

/// The GPU renderer: device, pipelines, tables, particle store and image buffers.
pub struct GpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: AdapterDescription,
    layout: wgpu::BindGroupLayout,
    args_layout: wgpu::BindGroupLayout,
    pipelines: Pipelines,
    tables: HashMap<(Kernel, ProfileKind), TableBuffer>,
    store: Store,
    image: Option<ImageBuffers>,
    work: Option<WorkBuffers>,
    max_binding: u64,
    stats: GpuStats,
}

struct TableBuffer {
    buf: wgpu::Buffer,
    fine_offset: u32,
    tail_offset: u32,
}

struct ImageBuffers {
    img: wgpu::Buffer,
    readback: wgpu::Buffer,
    size: u64,
}

/// Fixed-point scale: the whole weight of all particles is 2^60 units (below i64's 2^63).
const FIXED_BITS: i32 = 60;

fn gpu_err(what: &str, e: impl fmt::Display) -> RenderError {
    RenderError::Gpu(format!("{what}: {e}"))
}

/// The process's GPU renderer, created on first use. With `allow_software` false a software
/// adapter is refused (for `auto`).
pub fn shared(allow_software: bool) -> Result<MutexGuard<'static, GpuRenderer>> {
    static SHARED: OnceLock<std::result::Result<Mutex<GpuRenderer>, String>> = OnceLock::new();
    let refuse = |name: &str| {
        RenderError::NoGpu(format!(
            "the only adapter, {name}, is a software one; the CPU renderer is faster on the same \
             cores (backend = \"gpu\" uses it anyway)"
        ))
    };
    if !allow_software && SHARED.get().is_none() {
        // Look before opening a device that `auto` would not use.
        static PROBE: OnceLock<std::result::Result<(String, bool), String>> = OnceLock::new();
        let probe = PROBE.get_or_init(|| {
            let config = GpuConfig::from_env();
            best_adapter(&config)
                .map(|a| {
                    let i = a.get_info();
                    (i.name, i.device_type == wgpu::DeviceType::Cpu)
                })
                .map_err(|e| e.to_string())
        });
        match probe {
            Err(why) => return Err(RenderError::NoGpu(why.clone())),
            Ok((name, true)) => return Err(refuse(name)),
            Ok(_) => {}
        }
    }
    let made = SHARED.get_or_init(|| {
        GpuRenderer::new(&GpuConfig::from_env())
            .map(|g| {
                tracing::info!("GPU renderer: {}", g.adapter());
                Mutex::new(g)
            })
            .map_err(|e| match e {
                RenderError::NoGpu(why) => why,
                other => other.to_string(),
            })
    });
    let m = made
        .as_ref()
        .map_err(|why| RenderError::NoGpu(why.clone()))?;
    let g = m
        .lock()
        .map_err(|_| RenderError::Gpu("an earlier GPU render panicked".into()))?;
    if g.info.software && !allow_software {
        return Err(refuse(&g.info.name));
    }
    Ok(g)
}

/// The best adapter with compute shaders: discrete, integrated, virtual, other, then software.
fn best_adapter(config: &GpuConfig) -> Result<wgpu::Adapter> {
    if config.hide_adapters {
        return Err(RenderError::NoGpu(
            "GPU adapters hidden (PHASMA_HIDE_GPU or GpuConfig::hide_adapters)".into(),
        ));
    }
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    adapters.retain(|a| {
        a.get_downlevel_capabilities()
            .flags
            .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
    });
    adapters.sort_by_key(|a| type_rank(a.get_info().device_type));
    adapters
        .into_iter()
        .next()
        .ok_or_else(|| RenderError::NoGpu("no GPU adapter with compute shaders was found".into()))
}

fn type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

impl GpuRenderer {
    /// Opens the best adapter (discrete, integrated, virtual, then software) and builds the
    /// pipelines. `RenderError::NoGpu` if there is none.
    pub fn new(config: &GpuConfig) -> Result<GpuRenderer> {
        let adapter = best_adapter(config)?;
        let ai = adapter.get_info();
        let f64 = !config.force_f32 && adapter.features().contains(wgpu::Features::SHADER_F64);
        let limits = adapter.limits();
        let features = if f64 {
            wgpu::Features::SHADER_F64
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("phasma-render"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| gpu_err("opening the GPU device", e))?;
        device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            tracing::error!("GPU error outside a render: {e}");
        }));
        let info = AdapterDescription {
            name: ai.name.clone(),
            backend: format!("{:?}", ai.backend),
            device_type: format!("{:?}", ai.device_type),
            driver: [ai.driver.as_str(), ai.driver_info.as_str()]
                .iter()
                .filter(|s| !s.is_empty())
                .copied()
                .collect::<Vec<_>>()
                .join(" "),
            software: ai.device_type == wgpu::DeviceType::Cpu,
            f64,
        };
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let source =
            include_str!("deposit.wgsl").replace("REAL_TYPE", if f64 { "f64" } else { "f32" });
        let desc = wgpu::ShaderModuleDescriptor {
            label: Some("deposit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        };
        let module = device.create_shader_module(desc);
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("deposit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, false),
                storage(4, false),
                storage(5, false),
                storage(6, false),
            ],
        });
        let args_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("dispatch sizes"),
            entries: &[storage(0, false)],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("deposit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pl_sizes = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("dispatch sizes"),
            bind_group_layouts: &[Some(&layout), Some(&args_layout)],
            immediate_size: 0,
        });
        let pipeline = |entry: &str| {
            let layout = if entry.starts_with("size_") {
                &pl_sizes
            } else {
                &pl
            };
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let pipelines = Pipelines {
            small: pipeline("small"),
            size_sums: pipeline("size_sums"),
            big_sum: pipeline("big_sum"),
            size_tasks: pipeline("size_tasks"),
            big_deposit: pipeline("big_deposit"),
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(gpu_err("building the deposit shader", e));
        }
        let max_binding =
            (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size);
        let chunk = store::chunk_capacity(max_binding, config.max_chunk);
        Ok(GpuRenderer {
            device,
            queue,
            info,
            layout,
            args_layout,
            pipelines,
            tables: HashMap::new(),
            store: Store::new(chunk),
            image: None,
            work: None,
            max_binding,
            stats: GpuStats::default(),
        })
    }

    pub fn adapter(&self) -> &AdapterDescription {
        &self.info
    }

    pub fn stats(&self) -> GpuStats {
        self.stats
    }

    fn table(&mut self, kernel: Kernel, prof: &Profile) -> &TableBuffer {
        let device = &self.device;
        self.tables.entry((kernel, prof.kind)).or_insert_with(|| {
            let mut data: Vec<f32> = prof.pairs32.iter().flatten().copied().collect();
            let fine_offset = data.len() as u32;
            data.extend(prof.values.iter().map(|&v| v as f32));
            let tail_offset = data.len() as u32;
            data.extend(prof.tail.iter().map(|&v| v as f32));
            let buf = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("kernel table"),
                size: (data.len() * 4) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.queue
                .write_buffer(&buf, 0, bytemuck::cast_slice(&data));
            TableBuffer {
                buf,
                fine_offset,
                tail_offset,
            }
        })
    }

    /// The image of `job` (one value per pixel, row 0 at the bottom; two channels divided).
    pub(crate) fn render(
        &mut self,
        p: &Particles,
        a: Option<&[f64]>,
        job: Job,
        view: &View,
        opts: &RenderOptions,
        prof: &'static Profile,
    ) -> Result<Vec<f64>> {
        if let (true, Some(a)) = (job.quantity, a)
            && let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite())
        {
            return Err(RenderError::BadOption(format!(
                "quantity of particle {i} is {v}: the GPU renders finite values only"
            )));
        }
        // Every device error of this render (buffers, uploads, passes) is caught here; after any
        // failure the cached buffers are dropped, so that the next render starts clean.
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let result = self.render_inner(p, a, job, view, opts, prof);
        let oom = pollster::block_on(oom.pop());
        let validation = pollster::block_on(validation.pop());
        let result = match (result, oom, validation) {
            (Err(e), ..) => Err(e),
            (_, Some(e), _) => Err(gpu_err("out of GPU memory", e)),
            (_, _, Some(e)) => Err(gpu_err("render", e)),
            (ok, None, None) => ok,
        };
        if result.is_err() {
            self.image = None;
            self.work = None;
            self.store = Store::new(self.store.chunk_capacity());
        }
        result
    }

    fn render_inner(
        &mut self,
        p: &Particles,
        a: Option<&[f64]>,
        job: Job,
        view: &View,
        opts: &RenderOptions,
        prof: &'static Profile,
    ) -> Result<Vec<f64>> {
        let g = view.geom();
        let channels: u64 = if job.two { 2 } else { 1 };
        let npix = (g.nx * g.ny) as u64;
        let size = npix * channels * 8;
        if size > self.max_binding {
            return Err(RenderError::Gpu(format!(
                "a {}×{} image of {channels} channel(s) needs {size} bytes, more than this GPU's \
                 largest storage binding ({} bytes)",
                g.nx, g.ny, self.max_binding
            )));
        }
        let slice3d = job.slice && p.dim == 3;
        // What each channel's weight is: m (/ρ) (× plane/h) (× a).
        let want = store::Wanted {
            z: p.dim == 3,
            rho: job.volume,
            a: job.quantity,
        };
        let up = self
            .store
            .sync(&self.device, &self.queue, p, a, want)
            .map_err(|e| gpu_err("uploading particles", e))?;
        self.stats.uploaded_bytes += up;
        let plane0 = prof.plane_integral(0.0);
        let sums = channel_sums(p, a, job, slice3d, plane0);
        let inv_area = 1.0 / (g.dx * g.dy);
        self.stats.renders += 1;
        if sums.iter().take(channels as usize).all(|&s| s == 0.0) {
            return Ok(vec![0.0; npix as usize]);
        }
        let ex = self.store.exponents();
        // Channel c's weight as stored is the true one × 2^-E_c.
        let e_w = ex.m - if job.volume { ex.rho } else { 0 } - if slice3d { ex.h } else { 0 };
        let e_ch = [e_w + if job.quantity { ex.a } else { 0 }, e_w];
        let mut chan = [0f32; 4];
        let mut chan_e = [0i32; 4];
        for c in 0..channels as usize {
            // K = 2^60 / Σ|stored weight| = 2^(60 + E_c) / Σ|true weight|.
            let k = if sums[c] > 0.0 {
                2f64.powi(FIXED_BITS + e_ch[c]) / sums[c]
            } else {
                0.0
            };
            let (m, e) = frexp(k);
            chan[c] = m as f32;
            chan_e[c] = e;
        }
        let mut flags = 0u32;
        if slice3d {
            flags |= 1;
        }
        if job.volume {
            flags |= 2;
        }
        if job.quantity {
            flags |= 4;
        }
        if job.two {
            flags |= 8;
        }
        if opts.mode == Mode::Exact {
            flags |= 16;
        }
        if p.dim == 3 {
            flags |= 32;
        }
        let centre = self.store.centre();
        let rot = |k: usize| {
            let mut e = glam::DVec3::ZERO;
            e[k] = 1.0;
            view.rotation * e
        };
        let cols = [rot(0), rot(1), rot(2)];
        let t = view.rotation * (glam::DVec3::from_array(centre) - view.origin);
        let hs = 2f64.powi(-ex.h);
        let tu = [
            cols[0].x / g.dx,
            cols[1].x / g.dx,
            cols[2].x / g.dx,
            (t.x - g.xmin) / g.dx,
        ];
        let tv = [
            cols[0].y / g.dy,
            cols[1].y / g.dy,
            cols[2].y / g.dy,
            (t.y - g.ymin) / g.dy,
        ];
        let tz = [
            cols[0].z * hs,
            cols[1].z * hs,
            cols[2].z * hs,
            (t.z - view.slice_z) * hs,
        ];
        let (tu, tu_lo) = split4(tu);
        let (tv, tv_lo) = split4(tv);
        let (tz, tz_lo) = split4(tz);
        let fast_top = (prof.values32.len() - 2) as f32;
        let kernel = opts.kernel;
        let (tab_fine, tab_tail) = {
            let t = self.table(kernel, prof);
            (t.fine_offset, t.tail_offset)
        };
        let base = Params {
            tu,
            tu_lo,
            tv,
            tv_lo,
            tz,
            tz_lo,
            geo: [
                (g.dx * hs) as f32,
                (g.dy * hs) as f32,
                prof.radius2 as f32,
                crate::splat::PIECE as f32,
            ],
            tabs: [prof.scale32, fast_top, prof.scale as f32, TABLE_SIZE as f32],
            chan,
            chan_e,
            dims: [g.nx as u32, g.ny as u32, 0, flags],
            offs: [0, tab_fine, tab_tail, 0],
            range: [0; 4],
        };
        self.ensure_image(size);
        // Ranges of particles drawn one after the other: the chunks, each cut in `split` parts
        // (more parts when the large particles of one range need more tile tasks than fit).
        let mut split = 1usize;
        let view_bytes = loop {
            let ranges: Vec<(usize, usize, usize)> = self
                .store
                .chunks()
                .iter()
                .enumerate()
                .flat_map(|(k, ch)| {
                    let step = ch.len.div_ceil(split).max(1);
                    (0..ch.len)
                        .step_by(step)
                        .map(move |f| (k, f, step.min(ch.len - f)))
                })
                .collect();
            let longest = ranges.iter().map(|r| r.2).max().unwrap_or(0) as u64;
            self.ensure_work(longest, ranges.len() as u64);
            self.dispatch(&base, &ranges, size, kernel, prof.kind)?;
            let work = self.work.as_ref().expect("made above");
            let counts: Vec<u32> = {
                let view = read_back(&work.counts_read, 8 * ranges.len() as u64)?;
                bytemuck::cast_slice(&view[..]).to_vec()
            };
            work.counts_read.unmap();
            // (count, overflow flag) per range.
            if counts
                .chunks(2)
                .all(|c| c[1] == 0 && (c[0] as u64) <= work.task_cap)
            {
                self.stats.last_chunks = self.store.chunks().len();
                let img = self.image.as_ref().expect("made above");
                break read_back(&img.readback, size)?;
            }
            self.image.as_ref().expect("made above").readback.unmap();
            if longest <= 1 {
                return Err(RenderError::Gpu(
                    "one particle needs more tile tasks than the task list holds".into(),
                ));
            }
            split *= 2;
        };
        let words: &[u32] = bytemuck::cast_slice(&view_bytes[..]);
        // Pixel value = integer × Σ|true weight| / (pixel area · 2^60).
        let unit = [
            sums[0] * inv_area * 2f64.powi(-FIXED_BITS),
            sums[1] * inv_area * 2f64.powi(-FIXED_BITS),
        ];
        let fixed = |k: usize| ((words[k + 1] as u64) << 32 | words[k] as u64) as i64 as f64;
        let mut out = vec![0.0; npix as usize];
        in_threads_mut(&mut out, 1 << 16, |first, block| {
            for (q, o) in block.iter_mut().enumerate() {
                let p = first + q;
                *o = if job.two {
                    let (n, d) = (fixed(4 * p) * unit[0], fixed(4 * p + 2) * unit[1]);
                    if d > 0.0 { n / d } else { 0.0 }
                } else {
                    fixed(2 * p) * unit[0]
                };
            }
        });
        drop(view_bytes);
        self.image.as_ref().expect("made above").readback.unmap();
        Ok(out)
    }

    fn ensure_image(&mut self, size: u64) {
        if self.image.as_ref().is_some_and(|i| i.size >= size) {
            return;
        }
        let make = |label, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        self.image = Some(ImageBuffers {
            img: make(
                "image",
                wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            ),
            readback: make(
                "readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            size,
        });
    }

    /// Work buffers for ranges of up to `longest` particles, `ranges` of them.
    fn ensure_work(&mut self, longest: u64, ranges: u64) {
        let need = (longest.max(1), ranges.max(1));
        if self
            .work
            .as_ref()
            .is_some_and(|w| w.longest >= need.0 && w.ranges >= need.1)
        {
            return;
        }
        let (longest, ranges) = need;
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let make = |label, size: u64, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let task_cap = ((self.max_binding / 8).saturating_sub(1)).min(1 << 24);
        self.work = Some(WorkBuffers {
            big: make("large particles", (longest + 1) * 4, storage),
            sums: make("large sums", longest * 4, storage),
            tasks: make(
                "tile tasks",
                (2 * task_cap + 2) * 4,
                storage | wgpu::BufferUsages::COPY_SRC,
            ),
            args: make(
                "dispatch sizes",
                6 * 4,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
            ),
            counts: make(
                "task counts",
                ranges * 8,
                wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            ),
            counts_read: make(
                "task counts read",
                ranges * 8,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            task_cap,
            longest,
            ranges,
        });
    }

    /// Records and submits every range's passes into the (cleared) image, then the copies back.
    fn dispatch(
        &self,
        base: &Params,
        ranges: &[(usize, usize, usize)],
        size: u64,
        kernel: Kernel,
        kind: ProfileKind,
    ) -> Result<()> {
        use wgpu::util::DeviceExt;
        let img = self.image.as_ref().expect("made before");
        let work = self.work.as_ref().expect("made before");
        let tab = &self.tables[&(kernel, kind)].buf;
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("deposit"),
            });
        enc.clear_buffer(&img.img, 0, Some(size));
        for (r, &(k, first, count)) in ranges.iter().enumerate() {
            let ch = &self.store.chunks()[k];
            let mut prm = *base;
            prm.offs[0] = ch.cap as u32;
            prm.range = [first as u32, count as u32, work.task_cap as u32, 0];
            let params = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("params"),
                    contents: bytemuck::bytes_of(&prm),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("deposit"),
                layout: &self.layout,
                entries: &[
                    entry(0, &params),
                    entry(1, &ch.buf),
                    entry(2, tab),
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &img.img,
                            offset: 0,
                            size: std::num::NonZeroU64::new(size),
                        }),
                    },
                    entry(4, &work.big),
                    entry(5, &work.sums),
                    entry(6, &work.tasks),
                ],
            });
            let bind_args = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("dispatch sizes"),
                layout: &self.args_layout,
                entries: &[entry(0, &work.args)],
            });
            enc.clear_buffer(&work.big, 0, Some(4));
            enc.clear_buffer(&work.tasks, 0, Some(8));
            let groups = (count as u32).div_ceil(256).max(1);
            let gx = groups.min(65535);
            let gy = groups.div_ceil(gx);
            // Five passes: a buffer written as storage in one is read as indirect sizes in the next.
            let steps: [(&wgpu::ComputePipeline, Dispatch); 5] = [
                (&self.pipelines.small, Dispatch::Direct(gx, gy)),
                (&self.pipelines.size_sums, Dispatch::Sizes),
                (&self.pipelines.big_sum, Dispatch::Indirect(0)),
                (&self.pipelines.size_tasks, Dispatch::Sizes),
                (&self.pipelines.big_deposit, Dispatch::Indirect(12)),
            ];
            for (pipeline, how) in steps {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("deposit"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &bind, &[]);
                match how {
                    Dispatch::Direct(x, y) => pass.dispatch_workgroups(x, y, 1),
                    Dispatch::Sizes => {
                        pass.set_bind_group(1, &bind_args, &[]);
                        pass.dispatch_workgroups(1, 1, 1);
                    }
                    Dispatch::Indirect(at) => pass.dispatch_workgroups_indirect(&work.args, at),
                }
            }
            enc.copy_buffer_to_buffer(&work.tasks, 0, &work.counts, 8 * r as u64, 8);
        }
        let nr = 8 * ranges.len() as u64;
        enc.copy_buffer_to_buffer(&work.counts, 0, &work.counts_read, 0, nr);
        enc.copy_buffer_to_buffer(&img.img, 0, &img.readback, 0, size);
        self.queue.submit([enc.finish()]);
        let pending = [&work.counts_read.slice(0..nr), &img.readback.slice(0..size)];
        let (tx, rx) = std::sync::mpsc::channel();
        for sl in pending {
            let tx = tx.clone();
            sl.map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        }
        drop(tx);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err("waiting for the render", e))?;
        for _ in 0..2 {
            rx.recv()
                .map_err(|e| gpu_err("reading the image back", e))?
                .map_err(|e| gpu_err("reading the image back", e))?;
        }
        Ok(())
    }
}

/// The first `size` bytes of a mapped buffer.
fn read_back(buf: &wgpu::Buffer, size: u64) -> Result<wgpu::BufferView> {
    buf.slice(0..size)
        .get_mapped_range()
        .map_err(|e| gpu_err("reading the image back", e))
}

enum Dispatch {
    Direct(u32, u32),
    Sizes,
    Indirect(u64),
}

struct WorkBuffers {
    big: wgpu::Buffer,
    sums: wgpu::Buffer,
    tasks: wgpu::Buffer,
    args: wgpu::Buffer,
    counts: wgpu::Buffer,
    counts_read: wgpu::Buffer,
    task_cap: u64,
    longest: u64,
    ranges: u64,
}

struct Pipelines {
    small: wgpu::ComputePipeline,
    size_sums: wgpu::ComputePipeline,
    big_sum: wgpu::ComputePipeline,
    size_tasks: wgpu::ComputePipeline,
    big_deposit: wgpu::ComputePipeline,
}

fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

/// The uniform block of deposit.wgsl (same layout).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    tu: [f32; 4],
    tu_lo: [f32; 4],
    tv: [f32; 4],
    tv_lo: [f32; 4],
    tz: [f32; 4],
    tz_lo: [f32; 4],
    geo: [f32; 4],
    tabs: [f32; 4],
    chan: [f32; 4],
    chan_e: [i32; 4],
    dims: [u32; 4],
    offs: [u32; 4],
    range: [u32; 4],
}

/// Each coefficient as an f32 pair whose sum is it to ~48 bits.
fn split4(v: [f64; 4]) -> ([f32; 4], [f32; 4]) {
    let hi = v.map(|x| x as f32);
    let mut lo = [0f32; 4];
    for k in 0..4 {
        lo[k] = (v[k] - hi[k] as f64) as f32;
    }
    (hi, lo)
}

/// x = m · 2^e with m in [0.5, 1) (0 gives (0, 0)).
fn frexp(x: f64) -> (f64, i32) {
    if x == 0.0 || !x.is_finite() {
        return (0.0, 0);
    }
    let e = x.abs().log2().floor() as i32 + 1;
    let m = x * 2f64.powi(-e);
    // log2 may be off by one near powers of two.
    if m.abs() >= 1.0 {
        (m * 0.5, e + 1)
    } else if m.abs() < 0.5 {
        (m * 2.0, e - 1)
    } else {
        (m, e)
    }
}

/// Σ over particles of |each channel's weight| (its largest value for slices: the plane integral
/// at the centre), an upper bound of what any pixel times its area can hold.
fn channel_sums(
    p: &Particles,
    a: Option<&[f64]>,
    job: Job,
    slice3d: bool,
    plane0: f64,
) -> [f64; 2] {
    // Fixed blocks summed in order: the same scale (and image) for any number of threads.
    let blocks = in_threads(p.len(), 1 << 14, |range| {
        let mut s = [0.0, 0.0];
        for b in range {
            let mut w = p.mass[b].abs();
            if job.volume {
                w /= p.rho[b];
            }
            if slice3d {
                w *= plane0 / p.h[b];
            }
            s[0] += match (job.quantity, a) {
                (true, Some(a)) => w * a[b].abs(),
                _ => w,
            };
            s[1] += w;
        }
        s
    });
    blocks
        .iter()
        .fold([0.0, 0.0], |x, y| [x[0] + y[0], x[1] + y[1]])
}

/// The number of OS threads the GPU's host-side work uses.
fn host_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f` over `n` items in blocks of `block`, results in block order, on scoped OS threads. Not
/// rayon: the GPU lock is held here, and a rayon worker waiting for its own jobs may pick up
/// another render that wants the same lock (a deadlock).
pub(super) fn in_threads<T: Send>(
    n: usize,
    block: usize,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<T> {
    let blocks = n.div_ceil(block);
    let range = |b: usize| b * block..((b + 1) * block).min(n);
    let threads = host_threads().min(blocks);
    if threads <= 1 {
        return (0..blocks).map(range).map(&f).collect();
    }
    let per = blocks.div_ceil(threads);
    std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                s.spawn(move || {
                    (t * per..((t + 1) * per).min(blocks))
                        .map(range)
                        .map(f)
                        .collect::<Vec<T>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("GPU host thread"))
            .collect()
    })
}

/// `f(first index, block)` over `out` in blocks of `block`, on scoped OS threads (see
/// [`in_threads`]).
pub(super) fn in_threads_mut<T: Send>(
    out: &mut [T],
    block: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    let blocks: Vec<(usize, &mut [T])> = out
        .chunks_mut(block)
        .enumerate()
        .map(|(k, b)| (k * block, b))
        .collect();
    let threads = host_threads().min(blocks.len());
    if threads <= 1 {
        blocks.into_iter().for_each(|(first, b)| f(first, b));
        return;
    }
    let per = blocks.len().div_ceil(threads);
    let mut groups: Vec<Vec<(usize, &mut [T])>> = Vec::new();
    let mut it = blocks.into_iter().peekable();
    while it.peek().is_some() {
        groups.push(it.by_ref().take(per).collect());
    }
    std::thread::scope(|s| {
        let f = &f;
        for g in groups {
            s.spawn(move || g.into_iter().for_each(|(first, b)| f(first, b)));
        }
    });
}
