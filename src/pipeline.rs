//! The in-situ pipeline behind `phasma run`: step the scene and, at their cadences, hand copies
//! of the state to an output thread that draws the renders, writes HDF5 snapshots and logs to
//! rerun while the solver goes on; write the .ev time series every step; at the end make the
//! movies and `summary.json`.
//!
//! Stepping lands exactly on snapshot times (as PHANTOM's dumps), and renders are taken at the
//! first step at or after each render time, so renders never change the run. A stop request
//! (Ctrl-C) or a non-finite value ends the run after a final snapshot.

use crate::diagnostics::{Diagnostics, Law, Laws};
use crate::dim::Vector;
use crate::integrate::Simulation;
use crate::options::show;
use crate::output::energy::EnergyHistory;
use crate::output::figures::FigureMaker;
use crate::output::folder;
use crate::output::frames::{self, FrameData};
use crate::output::movie::{self, Movie};
use crate::output::recording::Recording;
use crate::output::render_spec::{Quantity, RenderKind};
use crate::output::snapshot::{self, SnapshotData};
use crate::output::timeseries::{EvFile, ModuleSeries};
use crate::scene_file::SceneFile;
use crate::scenes::{AnySimulation, ExactProfile, Scene};
use crate::with_simulation;
use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Duration, Instant};

/// What `phasma run` was asked for.
#[derive(Clone, Debug, Default)]
pub struct RunRequest {
    /// Built-in scene name or scene file (ignored on restart: the snapshot holds the scene).
    pub scene: String,
    /// `key=value` overrides.
    pub sets: Vec<String>,
    /// Output folder (default `out/NAME`).
    pub out: Option<PathBuf>,
    /// Continue from this snapshot.
    pub restart: Option<PathBuf>,
    pub threads: Option<usize>,
    /// Show the progress bar (when stderr is a terminal).
    pub progress: bool,
    pub rerun_file: Option<PathBuf>,
    /// Stream to a viewer: `Some(None)` for the default address.
    pub rerun_connect: Option<Option<String>>,
    /// The renderer for every map, overriding each render's `backend`.
    pub render_backend: Option<phasma_render::Backend>,
}

/// How the run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    Finished,
    /// Stopped by a request (Ctrl-C) after writing a final snapshot.
    Interrupted,
}

/// What the run did, as written to `summary.json`.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub ending: Ending,
    pub out_dir: PathBuf,
    pub json: serde_json::Value,
    pub snapshots: Vec<PathBuf>,
    pub frames: usize,
    pub movies: Vec<Movie>,
    pub last_snapshot: Option<PathBuf>,
}

/// Work for the output thread.
type Job = Box<dyn FnOnce(&mut OutputThread) + Send>;

/// State of the output thread.
struct OutputThread {
    dir: PathBuf,
    pool: rayon::ThreadPool,
    recording: Option<Arc<Recording>>,
    errors: Vec<String>,
    frames: usize,
    /// Time spent drawing and writing (the thread's busy time).
    busy: Duration,
    /// The L1 error of the last profile frame of each render that had an analytic curve.
    l1: Vec<(String, f64)>,
    snapshots: Vec<PathBuf>,
    /// The multi-panel figures, made from each frame's maps.
    figures: FigureMaker,
}

struct Output {
    sender: Option<SyncSender<Job>>,
    thread: Option<std::thread::JoinHandle<OutputThread>>,
    /// Set when a job failed (a full disk, say), so the run stops instead of going on blind.
    failed: Arc<AtomicBool>,
}

impl Output {
    fn start(state: OutputThread) -> Output {
        // Two jobs in flight at most: if drawing falls behind, the solver waits rather than the
        // queue growing without bound.
        let (sender, receiver): (SyncSender<Job>, Receiver<Job>) = sync_channel(2);
        let failed = Arc::new(AtomicBool::new(false));
        let flag = failed.clone();
        let thread = std::thread::Builder::new()
            .name("phasma-output".into())
            .spawn(move || {
                let mut state = state;
                for job in receiver {
                    let t0 = Instant::now();
                    job(&mut state);
                    state.busy += t0.elapsed();
                    if !state.errors.is_empty() {
                        flag.store(true, Ordering::SeqCst);
                    }
                }
                state
            })
            .expect("cannot start the output thread");
        Output {
            sender: Some(sender),
            thread: Some(thread),
            failed,
        }
    }

    /// True once a frame, snapshot or log entry could not be written.
    fn failed(&self) -> bool {
        self.failed.load(Ordering::SeqCst)
    }

    fn send(&self, job: Job) {
        if let Some(s) = &self.sender
            && s.send(job).is_err()
        {
            // The thread died: stop the run; its panic is reported at `finish`.
            self.failed.store(true, Ordering::SeqCst);
        }
    }

    fn finish(mut self) -> Result<OutputThread, String> {
        drop(self.sender.take());
        self.thread
            .take()
            .expect("finished once")
            .join()
            .map_err(|_| "the output thread panicked".to_string())
    }
}

/// A request checked against everything that can be known before it starts: the scene file and
/// its overrides, the renders, the memory the set-up needs, the threads and the planned outputs.
pub struct Plan {
    config: SceneFile,
    restart_header: Option<(PathBuf, snapshot::SnapshotHeader)>,
    threads: usize,
}

/// Runs a request to its end (or until `stop` is set).
pub fn run(req: &RunRequest, stop: &AtomicBool) -> Result<RunSummary, String> {
    execute(req, plan(req)?, stop)
}

/// Checks a request before anything is written (errors here are the request's, not the disk's).
pub fn plan(req: &RunRequest) -> Result<Plan, String> {
    let (mut config, restart_header) = match &req.restart {
        Some(path) => {
            check_restart_request(req, path)?;
            let header = snapshot::read_header(path)?;
            let label = format!("{} (its stored scene file)", path.display());
            let config =
                SceneFile::from_text(&label, &header.scene_toml, &header.run_name, &req.sets)
                    .map_err(|e| e.to_string())?;
            let t_end = config.scene.t_end();
            if header.time >= t_end {
                return Err(format!(
                    "{}: the snapshot is at t = {}, at or past time.t_end = {}: there is nothing \
                     to run (to go further, --set time.t_end=LATER)",
                    path.display(),
                    show(header.time),
                    show(t_end)
                ));
            }
            (config, Some((path.clone(), header)))
        }
        None => (
            SceneFile::load(&req.scene, &req.sets).map_err(|e| e.to_string())?,
            None,
        ),
    };
    let dim = config.scene.dimension();
    for spec in &mut config.renders {
        if let Some(b) = req.render_backend {
            spec.backend = b;
        }
        frames::check_spec(spec, dim)?;
    }
    // A set-up the machine cannot hold is refused before anything is allocated.
    if restart_header.is_none() {
        let (particles, options) = config.scene.size();
        crate::memory::check_particles(particles, &options, crate::memory::available_bytes())?;
    }
    // Where the scene's set-up puts a method outside its valid range before t_end.
    for w in config.scene.warnings() {
        tracing::warn!("{w}");
    }
    let threads = req.threads.unwrap_or(config.threads);
    check_threads(threads, req.threads.is_some())?;
    check_planned_files(&config)?;
    Ok(Plan {
        config,
        restart_header,
        threads,
    })
}

/// Runs a checked request (see [`plan`]).
pub fn execute(req: &RunRequest, plan: Plan, stop: &AtomicBool) -> Result<RunSummary, String> {
    let Plan {
        mut config,
        restart_header,
        threads,
    } = plan;
    let dim = config.scene.dimension();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("phasma-solver-{i}"))
        .build()
        .map_err(|e| format!("cannot start the solver threads: {e}"))?;
    // A quarter of the solver's threads draw (at least one): drawing competes with the solver
    // for the same cores, and fewer threads contend less (measured: BENCHMARKS.md).
    let render_threads = (threads_used(threads) / 4).max(1);
    let render_pool = rayon::ThreadPoolBuilder::new()
        .num_threads(render_threads)
        .thread_name(|i| format!("phasma-render-{i}"))
        .build()
        .map_err(|e| format!("cannot start the render threads: {e}"))?;
    // A restart continues in the snapshot's folder unless told otherwise.
    let out_dir = req.out.clone().unwrap_or_else(|| match &restart_header {
        Some((path, _)) => path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
        None => Path::new("out").join(&config.name),
    });
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| format!("cannot create the output folder {}: {e}", out_dir.display()))?;
    // The folder is this run's until it ends; what killed processes and earlier runs left in it
    // that would mix with this run's files goes first.
    let _lock = folder::FolderLock::take(&out_dir)?;
    folder::remove_temporaries(&out_dir)?;
    let figures = FigureMaker::new(&config.figures);
    let render_names: Vec<&str> = config
        .renders
        .iter()
        .map(|r| r.name.as_str())
        .chain(figures.per_frame())
        .collect();
    let (first_frame, last_kept_snapshot) = match &restart_header {
        Some((_, h)) => (h.frame_index, Some(h.dump_index)),
        None => (0, None),
    };
    folder::remove_later_frames(&out_dir, &render_names, first_frame)?;
    folder::remove_later_snapshots(&out_dir, &config.name, last_kept_snapshot)?;
    let scene_toml = config.to_toml();
    // The complete scene file beside the outputs; never over the user's own file (a run of
    // DIR/NAME.toml with -o DIR), which then keeps its comments: NAME.run.toml instead.
    let mut full_file = out_dir.join(format!("{}.toml", config.name));
    let theirs = Path::new(&req.scene);
    if req.restart.is_none()
        && let (Ok(a), Ok(b)) = (theirs.canonicalize(), full_file.canonicalize())
        && a == b
    {
        full_file = out_dir.join(format!("{}.run.toml", config.name));
        tracing::info!(
            "the complete scene file goes to {} ({} is yours)",
            full_file.display(),
            theirs.display()
        );
    }
    crate::output::write_text_atomic(&full_file, &scene_toml)?;
    let recording = match (&req.rerun_file, &req.rerun_connect) {
        (Some(f), _) => Some(Arc::new(Recording::save(
            f,
            config.output.rerun_max_points,
        )?)),
        (None, Some(addr)) => Some(Arc::new(Recording::connect(
            addr.as_deref(),
            config.output.rerun_max_points,
        )?)),
        (None, None) => None,
    };
    pool.install(|| {
        let mut sim = config.scene.build()?;
        with_simulation!(&mut sim, s => s.set_timestep(config.timestep))?;
        if let Some((path, header)) = &restart_header {
            if header.dimension != dim {
                return Err(format!(
                    "{}: the snapshot is {}D but its scene builds {dim}D",
                    path.display(),
                    header.dimension
                ));
            }
            with_simulation!(&mut sim, s => {
                let particles = snapshot::read_particles(path)?;
                s.restore(particles, header.state.clone())
                    .map_err(|e| format!("cannot restart from {}: {e}", path.display()))?;
            });
        }
        let output = Output::start(OutputThread {
            dir: out_dir.clone(),
            pool: render_pool,
            recording: recording.clone(),
            errors: Vec::new(),
            frames: 0,
            busy: Duration::ZERO,
            l1: Vec::new(),
            snapshots: Vec::new(),
            figures,
        });
        let ctx = Context {
            config: &config,
            scene_toml: &scene_toml,
            out_dir: &out_dir,
            output: &output,
            recording: recording.as_deref(),
            stop,
            progress: req.progress,
            restart: restart_header
                .as_ref()
                .map(|(_, h)| (h.dump_index, h.frame_index)),
            run_start: restart_header
                .as_ref()
                .and_then(|(_, h)| h.run_start.clone()),
        };
        let wall = Instant::now();
        let driven = with_simulation!(&mut sim, s => drive(s, &ctx));
        let wall = wall.elapsed();
        let mut outputs = output.finish()?;
        outputs.recording = None;
        if !outputs.errors.is_empty() {
            let mut all = Vec::new();
            if let Err(e) = &driven {
                all.push(e.clone());
            }
            all.extend(outputs.errors.iter().cloned());
            return Err(all.join("\n"));
        }
        let mut driven = driven?;
        // Pictures drawn at the end do not undo a finished run: their faults are warnings.
        match outputs.figures.finish(&config.renders, &out_dir) {
            Ok(paths) => paths
                .iter()
                .for_each(|p| tracing::info!("time sequence {}", p.display())),
            Err(e) => tracing::warn!("{e}"),
        }
        let mut movies = Vec::new();
        if config.output.movie && outputs.frames > 0 {
            let names: Vec<&str> = config
                .renders
                .iter()
                .map(|r| r.name.as_str())
                .chain(outputs.figures.per_frame())
                .collect();
            for name in names {
                let m = movie::make(&out_dir, name, config.output.fps, true, driven.frame_end)?;
                tracing::info!(
                    "movie {} ({} frames, {})",
                    m.path.display(),
                    m.frames,
                    m.format
                );
                movies.push(m);
            }
        }
        // The energies against time, from the whole .ev file (a restarted run's too).
        let energy = if config.output.energy_plot {
            let history = EnergyHistory::read(&out_dir.join(format!("{}.ev", config.name)))?;
            let png = out_dir.join("energy.png");
            history.draw(&png)?;
            tracing::info!(
                "energies against time in {} ({} rows); largest change of the total {:.3e}",
                png.display(),
                history.row_count,
                history.largest_total_change
            );
            Some(history)
        } else {
            None
        };
        for plot in &config.timeseries {
            let png = out_dir.join(format!("{}.png", plot.name));
            match plot.draw(&out_dir.join(format!("{}.ev", config.name)), &png) {
                Ok(rows) => tracing::info!(
                    "{} against {} in {} ({rows} rows)",
                    plot.columns.join(", "),
                    plot.x,
                    png.display()
                ),
                Err(e) => tracing::warn!("timeseries '{}': {e}", plot.name),
            }
        }
        // The queued snapshots came first; the final one (written directly) last.
        let queued = std::mem::take(&mut outputs.snapshots);
        driven.snapshots.splice(0..0, queued);
        if let Some(rec) = recording {
            match Arc::try_unwrap(rec) {
                Ok(rec) => rec.finish()?,
                Err(_) => return Err("the rerun recording is still in use".into()),
            }
        }
        let json = summary_json(
            &config,
            &sim,
            &driven,
            &outputs,
            &movies,
            energy.as_ref(),
            wall,
            threads_used(threads),
            req,
        );
        crate::output::write_text_atomic(
            &out_dir.join("summary.json"),
            &serde_json::to_string_pretty(&json).expect("JSON values serialise"),
        )?;
        Ok(RunSummary {
            ending: driven.ending,
            out_dir: out_dir.clone(),
            json,
            last_snapshot: driven.snapshots.last().cloned(),
            snapshots: driven.snapshots,
            frames: outputs.frames,
            movies,
        })
    })
}

fn threads_used(requested: usize) -> usize {
    if requested == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        requested
    }
}

struct Context<'a> {
    config: &'a SceneFile,
    scene_toml: &'a str,
    out_dir: &'a Path,
    output: &'a Output,
    recording: Option<&'a Recording>,
    stop: &'a AtomicBool,
    progress: bool,
    /// (index of the snapshot restarted from, frames written before it).
    restart: Option<(usize, usize)>,
    /// The conserved sums at t = 0 the snapshot restarted from keeps.
    run_start: Option<Diagnostics>,
}

/// Refuses more solver threads than four per core: past the cores they only slow a run (a 36-particle
/// run took minutes at 4096).
fn check_threads(threads: usize, from_command_line: bool) -> Result<(), String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads > 4 * cores {
        let what = if from_command_line {
            format!("--threads {threads}")
        } else {
            format!("threads = {threads}")
        };
        return Err(format!(
            "{what}: more than four per core (this machine has {cores}); more threads than cores \
             only slow a run (0 uses all cores)"
        ));
    }
    Ok(())
}

/// Refuses cadences that would write more snapshots and frames than `output.max_files`.
fn check_planned_files(config: &SceneFile) -> Result<(), String> {
    let out = &config.output;
    let t_end = config.scene.t_end();
    let every = |dt: f64| if dt > 0.0 { t_end / dt } else { 0.0 };
    let snapshots = every(out.dump_every) + 2.0;
    let per_frame = config.figures.iter().filter(|f| f.times.is_none()).count();
    let frames = (config.renders.len() + per_frame) as f64 * (every(out.render_every) + 2.0);
    if snapshots + frames > out.max_files as f64 {
        return Err(format!(
            "output.dump_every = {} and output.render_every = {} over time.t_end = {} plan \
             {snapshots:.3e} snapshots and {frames:.3e} frames ({} renders): more than \
             output.max_files = {} (raise it to allow them)",
            show(out.dump_every),
            show(out.render_every),
            show(t_end),
            config.renders.len(),
            out.max_files
        ));
    }
    Ok(())
}

/// A restart continues the snapshot's own scene from its particles: a scene named beside it, or
/// `--set setup.…` (the initial conditions, already built), would be ignored, so they are refused.
fn check_restart_request(req: &RunRequest, path: &Path) -> Result<(), String> {
    if !req.scene.is_empty() {
        return Err(format!(
            "--restart {} continues the snapshot's own scene: leave out the scene '{}' (or run \
             it afresh without --restart)",
            path.display(),
            req.scene
        ));
    }
    if path.is_file() && !snapshot::is_hdf5(path) {
        return Err(format!(
            "--restart {}: not a Phasma snapshot (not an HDF5 file): a restart continues from a \
             snapshot written by phasma run (PHANTOM dumps can be drawn with phasma render, not \
             continued)",
            path.display()
        ));
    }
    if let Some(set) = req
        .sets
        .iter()
        .find(|s| s.trim_start().starts_with("setup."))
    {
        return Err(format!(
            "--set {set}: the set-up cannot change on a restart (the snapshot {} holds the \
             particles); start a new run to change it",
            path.display()
        ));
    }
    Ok(())
}

/// Refuses a run whose first step says it cannot finish: (t_end − t)/dt steps beyond
/// `time.max_steps` (a Courant number of 1e-300, a t_end of 1e308).
fn check_planned_steps(t: f64, t_end: f64, dt: f64, max_steps: usize) -> Result<(), String> {
    let steps = (t_end - t) / dt;
    if steps.is_nan() || steps > max_steps as f64 {
        return Err(format!(
            "the first step is dt = {dt:e}, so reaching time.t_end = {} from t = {} takes about \
             {steps:.3e} steps: more than time.max_steps = {max_steps} (check time.courant, \
             time.force and time.t_end, or raise time.max_steps)",
            show(t_end),
            show(t)
        ));
    }
    Ok(())
}

/// What the stepping loop did.
struct Driven {
    ending: Ending,
    /// Snapshots written synchronously (final and fault snapshots).
    snapshots: Vec<PathBuf>,
    ev_rows: usize,
    /// Wall time the solver thread spent copying state for the output thread and waiting for it.
    handoff: Duration,
    steps: u64,
    /// Particle updates (active particles per substep, summed), substeps and limiter wake-ups.
    updates: u64,
    substeps: u64,
    woken: u64,
    /// With individual timesteps: particles per bin at the start of each block (the first
    /// [`MAX_BIN_ROWS`]).
    bins: Vec<Vec<u64>>,
    start: Diagnostics,
    /// One past the last frame index of the run.
    frame_end: usize,
}

/// Blocks whose bin histogram goes into summary.json.
const MAX_BIN_ROWS: usize = 1000;

/// The next multiple of `every` strictly after `t` (∞ when `every` is 0).
fn next_multiple(t: f64, every: f64) -> f64 {
    if every > 0.0 {
        ((t / every + 1e-9).floor() + 1.0) * every
    } else {
        f64::INFINITY
    }
}

/// The first particle (by ID) with a non-finite position, velocity, h, ρ or u.
fn first_non_finite<V: Vector>(sim: &Simulation<V>) -> Option<(u32, &'static str, f64)> {
    use rayon::prelude::*;
    let p = &sim.particles;
    let bad = |i: usize| -> Option<(&'static str, f64)> {
        for k in 0..V::DIM {
            if !p.x[i][k].is_finite() {
                return Some(("position", p.x[i][k]));
            }
            if !p.v[i][k].is_finite() {
                return Some(("velocity", p.v[i][k]));
            }
        }
        if !p.h[i].is_finite() {
            return Some(("smoothing length", p.h[i]));
        }
        if !p.rho[i].is_finite() {
            return Some(("density", p.rho[i]));
        }
        if let Some(u) = &p.u
            && !u[i].is_finite()
        {
            return Some(("thermal energy", u[i]));
        }
        None
    };
    (0..p.len())
        .into_par_iter()
        .filter_map(|i| bad(i).map(|(q, v)| (p.id[i], q, v)))
        .min_by_key(|b| b.0)
}

fn drive<V: Vector>(sim: &mut Simulation<V>, ctx: &Context) -> Result<Driven, String> {
    let cfg = ctx.config;
    let out = &cfg.output;
    let t_end = cfg.scene.t_end();
    let name = &cfg.name;
    let quantities: Vec<Quantity> = cfg.renders.iter().flat_map(|r| r.quantities()).collect();
    frames::check_arrays(&cfg.renders, &sim.particles)?;
    let restarted = ctx.restart.is_some();
    let (mut dump_index, mut frame_index) = match ctx.restart {
        Some((d, f)) => (d + 1, f),
        None => (0, 0),
    };
    let ev_path = ctx.out_dir.join(format!("{name}.ev"));
    if restarted {
        // Rows after the snapshot (a later part of the old run) give way to the new ones.
        crate::output::timeseries::truncate_after(&ev_path, sim.time)?;
    }
    // Each step's diagnostics go to the .ev file: the simulation keeps only the first and last.
    sim.keep_history = false;
    sim.initialise();
    check_planned_steps(sim.time, t_end, sim.dt_next, cfg.max_steps)?;
    let now = sim.diagnostics();
    // The plots drawn at the end name .ev columns: a misspelt one is refused before any step.
    let columns: Vec<String> = now
        .header()
        .split_whitespace()
        .map(str::to_string)
        .collect();
    for plot in &cfg.timeseries {
        plot.check_columns(&columns)?;
    }
    let mut ev = EvFile::open(&ev_path, restarted, &now)?;
    // Conservation is measured from t = 0, which a restart's snapshot keeps (one written before
    // it did is measured from the restart, and the summary says so).
    let start = match (&ctx.run_start, restarted) {
        (Some(s), true) => s.clone(),
        (None, true) => {
            tracing::warn!(
                "the snapshot does not keep its run's start: conservation is measured from the \
                 restart at t = {}",
                show(now.time)
            );
            now.clone()
        }
        (_, false) => now.clone(),
    };
    let mut series = ModuleSeries::new(ctx.out_dir, name, restarted.then_some(sim.time));
    if restarted {
        series.open(&sim.series())?;
    }
    let mut handoff = Duration::ZERO;
    let mut snapshots = Vec::new();
    let snapshot_path = |k: usize| ctx.out_dir.join(format!("{name}_{k:05}.h5"));
    let capture = |sim: &Simulation<V>, k: usize, frames: usize| {
        SnapshotData::capture(
            sim,
            cfg.scene.name(),
            name,
            ctx.scene_toml,
            k,
            frames,
            &start,
        )
    };
    // A snapshot written here and now (the final state, or a faulty one), not queued.
    let write_now = |sim: &Simulation<V>, k: usize, frames: usize| {
        let path = snapshot_path(k);
        let written = snapshot::write(&path, &capture(sim, k, frames));
        (path, written)
    };

    let queue_snapshot = |sim: &Simulation<V>, k: usize, frames: usize, handoff: &mut Duration| {
        let t0 = Instant::now();
        let data = capture(sim, k, frames);
        let path = snapshot_path(k);
        ctx.output.send(Box::new(
            move |o: &mut OutputThread| match snapshot::write(&path, &data) {
                Ok(()) => {
                    tracing::debug!("snapshot {}", path.display());
                    o.snapshots.push(path);
                }
                Err(e) => o.errors.push(e),
            },
        ));
        *handoff += t0.elapsed();
    };
    // The analytic profiles, made once (a similarity solution is tabulated when it is made).
    let exact: Vec<Option<ExactProfile>> = cfg
        .renders
        .iter()
        .map(|s| {
            if s.kind == RenderKind::Profile && s.exact {
                cfg.scene.exact_profile(s.quantity)
            } else {
                None
            }
        })
        .collect();
    let queue_frame = |sim: &Simulation<V>, index: usize, handoff: &mut Duration| {
        if cfg.renders.is_empty() {
            return;
        }
        let t0 = Instant::now();
        let data = Arc::new(FrameData::capture(sim, &quantities));
        let specs = cfg.renders.clone();
        let exact = exact.clone();
        ctx.output.send(Box::new(move |o: &mut OutputThread| {
            let dir = o.dir.clone();
            let results: Vec<_> = o.pool.install(|| {
                specs
                    .iter()
                    .zip(&exact)
                    .map(|(spec, ex)| {
                        let t0 = Instant::now();
                        let r = frames::draw(spec, &data, ex.as_ref(), index, &dir);
                        tracing::debug!(
                            "frame {index} of {} in {:.1} ms",
                            spec.name,
                            1e3 * t0.elapsed().as_secs_f64()
                        );
                        (spec, r)
                    })
                    .collect()
            });
            let mut drawn = Vec::new();
            for (spec, r) in results {
                match r {
                    Ok(frame) => {
                        if let Some(l1) = frame.l1 {
                            o.l1.retain(|(n, _)| n != &spec.name);
                            o.l1.push((spec.name.clone(), l1));
                        }
                        if let Some(rec) = &o.recording
                            && let Err(e) =
                                rec.image(&spec.name, data.step, data.time, &frame.image)
                        {
                            o.errors.push(e);
                        }
                        if let Some(panel) = frame.panel {
                            drawn.push((spec, panel));
                        }
                    }
                    Err(e) => o.errors.push(e),
                }
            }
            let drawn: Vec<_> = drawn.iter().map(|(s, p)| (*s, p)).collect();
            for r in o.figures.frame(&drawn, data.time, index, &dir) {
                match r {
                    Ok((name, image)) => {
                        if let Some(rec) = &o.recording
                            && let Err(e) = rec.image(&name, data.step, data.time, &image)
                        {
                            o.errors.push(e);
                        }
                    }
                    Err(e) => o.errors.push(e),
                }
            }
            if let Some(rec) = &o.recording
                && let Err(e) = rec.particles(&data)
            {
                o.errors.push(e);
            }
            o.frames += 1;
        }));
        *handoff += t0.elapsed();
    };

    let mut last_frame_time = f64::NAN;
    if !restarted {
        ev.row(&now)?;
        series.rows(&sim.series())?;
        // The frame first, so the snapshot counts it (a restart from it starts at frame 1).
        if out.render_every > 0.0 || out.render_every_steps > 0 {
            queue_frame(sim, frame_index, &mut handoff);
            frame_index += 1;
            last_frame_time = sim.time;
        }
        queue_snapshot(sim, dump_index, frame_index, &mut handoff);
        dump_index += 1;
    }
    if let Some(rec) = ctx.recording {
        rec.diagnostics(&now)?;
    }
    let bar = progress_bar(ctx.progress, t_end, sim.time);
    let mut next_dump = next_multiple(sim.time, out.dump_every);
    let mut next_render = next_multiple(sim.time, out.render_every);
    let mut last_dump_time = if restarted { sim.time } else { f64::NAN };
    let mut ending = Ending::Finished;
    let steps_at_start = sim.steps;
    let (mut updates, mut substeps, mut woken) = (0u64, 0u64, 0u64);
    let mut bins = Vec::new();
    let individual = sim.timestep.timestepping == crate::integrate::Timestepping::Individual;
    let loop_start = Instant::now();
    let near = |t: f64, target: f64| t >= target * (1.0 - 1e-12) - 1e-300;
    while !near(sim.time, t_end) {
        // Individual timesteps synchronise every particle only at a block's end: blocks end at
        // render times too, so that frames show one time.
        let t_stop = if individual {
            next_dump.min(next_render).min(t_end)
        } else {
            next_dump.min(t_end)
        };
        let report = sim.step(t_stop);
        updates += report.updates;
        substeps += report.substeps as u64;
        woken += report.woken;
        if individual {
            let last = report
                .bins
                .iter()
                .rposition(|&c| c > 0)
                .map_or(0, |b| b + 1);
            tracing::debug!(
                "block {}: t = {:.6e}, Δ = {:.3e}, {} substeps, {} updates, {} woken, particles per bin {:?}",
                sim.steps,
                sim.time,
                report.dt,
                report.substeps,
                report.updates,
                report.woken,
                &report.bins[..last]
            );
            if bins.len() < MAX_BIN_ROWS {
                bins.push(report.bins[..last].to_vec());
            }
        }
        let d = sim
            .history
            .last()
            .expect("every step records its diagnostics")
            .clone();
        ev.row(&d)?;
        series.rows(&sim.series())?;
        if let Some(rec) = ctx.recording {
            rec.diagnostics(&d)?;
        }
        if let Some((id, what, value)) = first_non_finite(sim) {
            let (path, written) = write_now(sim, dump_index, frame_index);
            ev.flush()?;
            bar.abandon();
            return Err(format!(
                "non-finite {what} ({value}) of particle {id} at step {} (t = {:.6e}); {}",
                sim.steps,
                sim.time,
                match written {
                    Ok(()) => format!("the state is in {}", path.display()),
                    Err(e) => format!("and the snapshot could not be written: {e}"),
                }
            ));
        }
        let by_steps =
            out.render_every_steps > 0 && sim.steps.is_multiple_of(out.render_every_steps as u64);
        if near(sim.time, next_render) || by_steps {
            queue_frame(sim, frame_index, &mut handoff);
            frame_index += 1;
            last_frame_time = sim.time;
            next_render = next_multiple(sim.time, out.render_every);
        }
        if near(sim.time, next_dump) && !near(sim.time, t_end) {
            queue_snapshot(sim, dump_index, frame_index, &mut handoff);
            ev.flush()?;
            series.flush()?;
            dump_index += 1;
            last_dump_time = sim.time;
            next_dump = next_multiple(sim.time, out.dump_every);
        }
        bar.set_position((1000.0 * sim.time / t_end).round() as u64);
        let elapsed = loop_start.elapsed().as_secs_f64();
        bar.set_message(format!(
            "t = {:.4e}  dt = {:.3e}  step {}  {:.1} steps/s",
            sim.time,
            d.dt,
            sim.steps,
            (sim.steps - steps_at_start) as f64 / elapsed.max(1e-9)
        ));
        // A stop asked for during the last step comes too late: the run has finished.
        if ctx.stop.load(Ordering::Relaxed) && !near(sim.time, t_end) {
            ending = Ending::Interrupted;
            break;
        }
        if ctx.output.failed() {
            // The output thread's error is reported when it is joined.
            bar.abandon();
            ev.flush()?;
            return Err("an output could not be written (the error follows)".into());
        }
    }
    bar.finish_and_clear();
    // The final state: a last frame (unless one was just drawn) and always a snapshot (unless
    // one was just written).
    let renders_on = out.render_every > 0.0 || out.render_every_steps > 0;
    if ending == Ending::Finished && renders_on && last_frame_time != sim.time {
        queue_frame(sim, frame_index, &mut handoff);
        frame_index += 1;
    }
    if last_dump_time != sim.time {
        let (path, written) = write_now(sim, dump_index, frame_index);
        written?;
        snapshots.push(path);
    }
    ev.flush()?;
    series.flush()?;
    Ok(Driven {
        ending,
        snapshots,
        ev_rows: ev.rows,
        handoff,
        steps: sim.steps - steps_at_start,
        updates,
        substeps,
        woken,
        bins,
        start,
        frame_end: frame_index,
    })
}

fn progress_bar(wanted: bool, t_end: f64, t: f64) -> ProgressBar {
    if !wanted || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {percent:>3}%  {msg}  (eta {eta})",
        )
        .expect("valid progress template"),
    );
    bar.set_position((1000.0 * t / t_end).round() as u64);
    bar
}

/// The `conservation` and `not_conserved` sections of summary.json: for each law the run's
/// equations keep, its change from `start` to `end` over the scale its name gives; for each
/// other one, why it is not kept and its values at both ends.
fn conservation_figures(
    laws: &Laws,
    start: &Diagnostics,
    end: &Diagnostics,
) -> (serde_json::Value, serde_json::Value) {
    use serde_json::json;
    let over = |change: f64, scale: f64| (scale > 0.0).then(|| change / scale);
    let v3 = |v: DVec3| json!([v.x, v.y, v.z]);
    let (mut kept, mut broken) = (serde_json::Map::new(), serde_json::Map::new());
    for law in Law::ALL {
        let (name, figure, values) = match law {
            Law::Mass => (
                "mass_change_over_initial",
                over((end.mass - start.mass).abs(), start.mass.abs()),
                (json!(start.mass), json!(end.mass)),
            ),
            Law::Energy => (
                "energy_change_over_abs_initial",
                over(
                    (end.total_energy - start.total_energy).abs(),
                    start.total_energy.abs(),
                ),
                (json!(start.total_energy), json!(end.total_energy)),
            ),
            Law::Momentum => (
                "momentum_change_over_sum_m_abs_v",
                over(
                    (end.momentum - start.momentum).length(),
                    start.momentum_scale.max(end.momentum_scale),
                ),
                (v3(start.momentum), v3(end.momentum)),
            ),
            Law::AngularMomentum => (
                "angular_momentum_change_over_sum_m_abs_r_cross_v",
                over(
                    (end.angular_momentum - start.angular_momentum).length(),
                    start.angular_momentum_scale.max(end.angular_momentum_scale),
                ),
                (v3(start.angular_momentum), v3(end.angular_momentum)),
            ),
        };
        match laws.why_not(law) {
            None => {
                kept.insert(name.into(), json!(figure));
            }
            Some(why) => {
                broken.insert(
                    law.name().into(),
                    json!({"reason": why, "start": values.0, "end": values.1}),
                );
            }
        }
    }
    (kept.into(), broken.into())
}

#[allow(clippy::too_many_arguments)]
fn summary_json(
    config: &SceneFile,
    sim: &AnySimulation,
    driven: &Driven,
    outputs: &OutputThread,
    movies: &[Movie],
    energy: Option<&EnergyHistory>,
    wall: Duration,
    threads: usize,
    req: &RunRequest,
) -> serde_json::Value {
    use serde_json::json;
    let n = sim.len();
    let end = with_simulation!(sim, s => s.diagnostics());
    let start = &driven.start;
    // |a − b| / |b|; null where b is zero (no scale to judge the change by).
    let rel = |a: f64, b: f64| (b != 0.0).then(|| (a - b).abs() / b.abs());
    let laws = with_simulation!(sim, s => s.laws());
    let (conservation, not_conserved) = conservation_figures(&laws, start, &end);
    let energies = |d: &Diagnostics| {
        json!({
            "kinetic": d.kinetic,
            "thermal": d.thermal,
            "potential": d.potential,
            "total": d.total_energy,
        })
    };
    // Updates of particles, counted as computed: N per global step, the active ones per substep.
    let updates = driven.updates as f64;
    let seconds = wall.as_secs_f64();
    let errors: serde_json::Map<String, serde_json::Value> = config
        .scene
        .errors(sim)
        .into_iter()
        .chain(
            outputs
                .l1
                .iter()
                .map(|(name, v)| (format!("L1_frame_{name}"), *v)),
        )
        .map(|(k, v)| (k, json!(v)))
        .collect();
    let scene: &dyn Scene = config.scene.as_ref();
    // Dust: the dust mass kept, and the method's validity check over the run.
    let dust = with_simulation!(sim, s => s.dust_advice().map(|(last, worst)| json!({
        "method": last.method.name(),
        "dust_mass_change_over_initial": rel(end.dust_mass, start.dust_mass),
        "validity": {
            "criterion": last.criterion(),
            "fraction_outside_at_end": last.fraction(),
            "largest_fraction_outside": worst.fraction(),
            "advice": worst.message(),
        },
    })));
    json!({
        "scene": scene.name(),
        "name": config.name,
        "dimension": sim.dimension(),
        "particles": n,
        "steps": driven.steps,
        "time": end.time,
        "ending": match driven.ending { Ending::Finished => "finished", Ending::Interrupted => "interrupted" },
        "restarted_from": req.restart.as_ref().map(|p| p.display().to_string()),
        "threads": threads,
        "peak_memory_bytes": crate::memory::peak_rss_bytes(),
        "wall_seconds": seconds,
        "particle_updates": driven.updates,
        "particle_updates_per_second": if seconds > 0.0 { updates / seconds } else { 0.0 },
        "ns_per_particle_update": if updates > 0.0 { seconds * 1e9 / updates } else { 0.0 },
        "timestepping": {
            "mode": if driven.bins.is_empty() { "global" } else { "individual" },
            "substeps": driven.substeps,
            "woken_by_limiter": driven.woken,
            "particles_per_bin_each_block": driven.bins,
        },
        // The changes of what the equations keep, each over the scale its name gives; the rest
        // with the reason they are not kept and their values at the start and the end.
        "conservation": conservation,
        // The time the changes are measured from: 0, or a restart's own where its snapshot did
        // not keep its run's start.
        "conservation_from_time": start.time,
        "not_conserved": not_conserved,
        // The energies themselves (code units): kinetic, thermal, potential (the external and sink
        // fields' and self-gravity's) and their sum with what accretion and mergers kept.
        "energy": {
            "start": energies(start),
            "end": energies(&end),
            // From every .ev row (with `[output] energy_plot`): max |E_tot(t) − E_tot(0)|, and
            // that over |E_pot(0)| where the run starts with potential energy.
            "largest_total_change": energy.map(|e| e.largest_total_change),
            "largest_total_change_over_abs_initial_potential":
                energy.filter(|e| e.first[3] != 0.0).map(|e| e.largest_change_relative()),
            "plot": energy.map(|_| "energy.png"),
        },
        "against_analytic": errors,
        "warnings": scene.warnings(),
        "dust": dust,
        "outputs": {
            "directory": outputs.dir.display().to_string(),
            "frames": outputs.frames,
            "snapshots": outputs.snapshots.len() + driven.snapshots.len(),
            "ev_rows": driven.ev_rows,
            "movies": movies.iter().map(|m| json!({"path": m.path.display().to_string(), "frames": m.frames, "format": m.format})).collect::<Vec<_>>(),
            // Which renderer drew each map: the backend asked for and what it came to here.
            "renders": config.renders.iter().map(|r| json!({
                "name": r.name,
                "backend": r.backend.to_string(),
                "drawn_on": if r.kind == crate::output::render_spec::RenderKind::Profile {
                    "CPU (line plot)".to_string()
                } else {
                    phasma_render::resolve(r.backend).map_or_else(|e| e.to_string(), |d| d.to_string())
                },
            })).collect::<Vec<_>>(),
        },
        "output_overhead": {
            "solver_handoff_seconds": driven.handoff.as_secs_f64(),
            "output_thread_busy_seconds": outputs.busy.as_secs_f64(),
            "handoff_fraction_of_wall": if seconds > 0.0 { driven.handoff.as_secs_f64() / seconds } else { 0.0 },
        },
    })
}

/// The signal that stopped the run (2 for Ctrl-C, 15 for SIGTERM), 0 if none did.
static STOPPED_BY: AtomicI32 = AtomicI32::new(0);

/// The exit status of a run a signal stopped: 128 + the signal (130 for Ctrl-C, 143 for SIGTERM).
pub fn interrupted_exit_code() -> u8 {
    match STOPPED_BY.load(Ordering::SeqCst) {
        0 => 130,
        s => (128 + s).clamp(0, 255) as u8,
    }
}

/// Installs the signal handlers: Ctrl-C and SIGTERM (what schedulers such as Slurm send before
/// they kill a job) ask the run to stop after a final snapshot, a second one exits at once;
/// SIGXFSZ (a file past the size limit) no longer kills the process: the write fails and the
/// run reports which file.
pub fn install_interrupt_handler() -> Result<&'static AtomicBool, String> {
    static STOP: AtomicBool = AtomicBool::new(false);
    // The first signal (either kind) asks for the stop; the next exits at once, but without the
    // hidden temporary files of the writes in progress. Both handlers run on threads of their
    // own (ctrlc's and ours), not inside the signal handler, so they may remove files.
    fn on_signal(signal: i32) {
        let _ = STOPPED_BY.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst);
        if STOP.swap(true, Ordering::SeqCst) {
            phasma_render::output::remove_in_flight();
            std::process::exit(128 + signal);
        }
    }
    ctrlc::set_handler(|| on_signal(2))
        .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGTERM, SIGXFSZ};
        let mut terms = signal_hook::iterator::Signals::new([SIGTERM])
            .map_err(|e| format!("cannot install the SIGTERM handler: {e}"))?;
        std::thread::Builder::new()
            .name("phasma-signals".into())
            .spawn(move || terms.forever().for_each(on_signal))
            .map_err(|e| format!("cannot start the signal thread: {e}"))?;
        // SAFETY: the handler does nothing, which is async-signal-safe.
        unsafe {
            signal_hook::low_level::register(SIGXFSZ, || {})
                .map_err(|e| format!("cannot install the SIGXFSZ handler: {e}"))?;
        }
    }
    Ok(&STOP)
}
