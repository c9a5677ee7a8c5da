//! The `phasma` command: the CLI only (parse, dispatch).

use clap::{Parser, Subcommand};
use phasma::commands;
use phasma::pipeline::RunRequest;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "phasma",
    version,
    about = "SPH for astrophysics that renders its own pictures"
)]
struct Cli {
    /// Only warnings and errors, no progress bar.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: a built-in name or a TOML scene file. Writes frames, movies, HDF5
    /// snapshots, NAME.ev and summary.json under out/NAME.
    Run {
        /// Built-in scene (see `phasma scenes`) or scene file [default: planet-disc; none with
        /// --restart, which continues the snapshot's own].
        scene: Option<String>,
        /// Override any key of the scene file, e.g. --set time.t_end=0.1 --set setup.dimension=3.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Output folder (default out/NAME).
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// Continue from a snapshot (its stored scene file is used; --set still applies).
        #[arg(long, value_name = "SNAPSHOT.h5")]
        restart: Option<PathBuf>,
        /// Solver threads (default: the scene file's, else all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Save a rerun recording.
        #[arg(long, value_name = "FILE.rrd")]
        rerun: Option<PathBuf>,
        /// Stream to a running rerun viewer (default 127.0.0.1:9876).
        #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "")]
        rerun_connect: Option<String>,
        /// Renderer for every map: auto (the GPU if a hardware adapter exists), cpu or gpu
        /// (overrides each render's `backend`).
        #[arg(long, value_name = "auto|cpu|gpu")]
        backend: Option<phasma_render::Backend>,
    },
    /// List the built-in scenes, or write one's complete scene file.
    Scenes {
        /// Write the full TOML of this scene, every default filled in and commented.
        #[arg(long, value_name = "NAME")]
        write: Option<String>,
        /// Where to write it (default: standard output).
        #[arg(long, short, requires = "write")]
        out: Option<PathBuf>,
    },
    /// Render PHANTOM dumps or Phasma snapshots (one frame per file and render, then movies).
    Render {
        /// Files to render: PHANTOM dumps (native or HDF5), Phasma snapshots, Gadget, SWIFT,
        /// GIZMO or AREPO snapshots (HDF5 or Gadget binary), tipsy files, CSV/text tables, .npy.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Render options, the keys of a scene file's [[render]] table, e.g. --set type=slice
        /// --set quantity=density --set plane=xz (default: a log column-density map).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// A TOML file of [[render]] tables (several renders per file).
        #[arg(long, value_name = "FILE.toml")]
        renders: Option<PathBuf>,
        /// Output folder.
        #[arg(long, short, default_value = "out/render")]
        out: PathBuf,
        /// Particle types to draw, by the format's names (PHANTOM: gas, dust, boundary, star,
        /// ...; Gadget: gas, dm, disk, bulge, stars, bh; all), default the gas.
        #[arg(long = "type", value_name = "TYPE")]
        types: Vec<String>,
        /// The files' format, where their content is not to decide it: phasma, gadget-hdf5,
        /// gadget-binary, tipsy, text, npy, phantom, phantom-hdf5.
        #[arg(long, value_name = "FORMAT")]
        format: Option<phasma::render_files::Format>,
        /// No movie, even with several files.
        #[arg(long)]
        no_movie: bool,
        #[arg(long, default_value_t = 10)]
        fps: usize,
        /// Print each file's header and arrays instead of rendering.
        #[arg(long)]
        list: bool,
        /// Threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Renderer: auto (the GPU if a hardware adapter exists), cpu or gpu (overrides each
        /// render's `backend`).
        #[arg(long, value_name = "auto|cpu|gpu")]
        backend: Option<phasma_render::Backend>,
    },
    /// Make the movie of a render's frames: DIR/NAME_*.png -> DIR/NAME.mp4 (or .apng).
    Movie {
        /// DIR/NAME, e.g. out/sod/density.
        frames: PathBuf,
        #[arg(long, default_value_t = 10)]
        fps: usize,
        /// Write an animated PNG even when ffmpeg is available.
        #[arg(long)]
        apng: bool,
    },
    /// Plot columns of a .ev file (a run's, or a sink's) against time: FILE.ev -> FILE.png.
    Plot {
        /// The .ev file.
        ev: PathBuf,
        /// The columns drawn, one curve each (the file's header names them).
        #[arg(required = true)]
        columns: Vec<String>,
        /// The column on the horizontal axis.
        #[arg(long, default_value = "time")]
        x: String,
        /// Logarithmic vertical axis.
        #[arg(long)]
        log: bool,
        /// Draw the values (none), X − X(0) (absolute) or (X − X(0))/|X(0)| (relative).
        #[arg(long, default_value = "none", value_name = "none|absolute|relative")]
        change: String,
        /// The PNG written (default: beside the .ev file, with extension .png).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Benchmarks (see BENCHMARKS.md).
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Cost per particle step of the solver on 3D Sod and Sedov, at 1 and 2 threads.
    Solver {
        /// A small matrix that runs in seconds (checks the command works; not for figures).
        #[arg(long)]
        quick: bool,
        /// Run one case only, in this process (used by the parent run).
        #[arg(long)]
        case: Option<String>,
        /// Threads for `--case`.
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// Speed against accuracy: a matrix of solver and renderer runs, results.csv and charts.
    Matrix {
        /// A small matrix that runs in a few minutes (checks the command; not for figures).
        #[arg(long)]
        quick: bool,
        /// Where results.csv, the charts and tables.md go.
        #[arg(short, long, default_value = "bench")]
        out: PathBuf,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Redraw the charts and tables from an earlier results.csv instead of measuring.
        #[arg(long, value_name = "RESULTS.csv")]
        from: Option<PathBuf>,
        /// Also write the summary into this file (BENCHMARKS.md) between its bench-matrix markers.
        #[arg(long, value_name = "FILE.md")]
        benchmarks: Option<PathBuf>,
    },
    /// Dust: the dusty wave's error against stopping time for both methods at two
    /// resolutions, with each method's criterion marked (chart and CSV).
    Dust {
        /// Two stopping times, short runs (checks the command; not for figures).
        #[arg(long)]
        quick: bool,
        /// Where dustywave_error.png and .csv go.
        #[arg(short, long, default_value = "bench/dust")]
        out: PathBuf,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Self-gravity: the tree's force error against direct summation for each opening angle,
    /// and its cost per particle from 10³ to 10⁶ particles (tables, charts and CSV).
    Gravity {
        /// Small sizes (checks the command; not for figures).
        #[arg(long)]
        quick: bool,
        /// Where gravity_error.png, gravity_cost.png and their CSV go.
        #[arg(short, long, default_value = "bench/gravity")]
        out: PathBuf,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// The largest sphere of the cost table.
        #[arg(long, default_value_t = 1_000_000)]
        max_n: usize,
    },
    /// Time per frame of the renderer's backends (CPU, GPU) on the same data, side by side.
    Render {
        /// Small data and images (checks the command works; not for figures).
        #[arg(long)]
        quick: bool,
        /// Frames timed per case (medians are reported).
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// CPU renderer threads.
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// `phasma render` on a multi-file Gadget HDF5 snapshot (written once into --dir): read
    /// time, h from the neighbours where the particles have none, and the frame.
    Files {
        /// Gas particles (and as many dark-matter particles).
        #[arg(long, default_value_t = 10_000_000)]
        n: usize,
        /// Files the snapshot is split into.
        #[arg(long, default_value_t = 8)]
        files: usize,
        /// Map pixels across and up.
        #[arg(long, default_value_t = 2048)]
        pixels: usize,
        /// Times each step is timed (medians are reported).
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Where the snapshot is written (and kept for later runs).
        #[arg(long, default_value = "bench-files")]
        dir: PathBuf,
    },
    /// A scene with the global step against individual timesteps: wall time and accuracy.
    Timesteps {
        #[arg(default_value = "sedov")]
        scene: String,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Runs of each (medians are reported).
        #[arg(long, default_value_t = 1)]
        runs: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Wall time of a scene with its default outputs against the same run without any.
    Pipeline {
        #[arg(default_value = "sedov")]
        scene: String,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Runs of each (medians are reported).
        #[arg(long, default_value_t = 3)]
        runs: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    commands::init_logging(cli.quiet);
    // `phasma` alone runs the default scene (the README's first command).
    let command = cli.command.unwrap_or(Command::Run {
        scene: None,
        sets: Vec::new(),
        out: None,
        restart: None,
        threads: None,
        rerun: None,
        rerun_connect: None,
        backend: None,
    });
    let result = match command {
        Command::Run {
            scene,
            sets,
            out,
            restart,
            threads,
            rerun,
            rerun_connect,
            backend,
        } => commands::run(RunRequest {
            scene: match (scene, &restart) {
                (Some(s), _) => s,
                (None, None) => "planet-disc".into(),
                (None, Some(_)) => String::new(),
            },
            sets,
            out,
            restart,
            threads,
            progress: !cli.quiet,
            rerun_file: rerun,
            rerun_connect: rerun_connect.map(|a| if a.is_empty() { None } else { Some(a) }),
            render_backend: backend,
        }),
        Command::Scenes { write, out } => commands::scenes(write, out).map(|()| ExitCode::SUCCESS),
        Command::Render {
            files,
            sets,
            renders,
            out,
            types,
            no_movie,
            fps,
            list,
            threads,
            backend,
            format,
        } => commands::render(
            phasma::render_files::RenderRequest {
                files,
                sets,
                render_file: renders,
                out,
                types,
                movie: !no_movie,
                fps,
                backend,
                format,
            },
            list,
            threads,
        )
        .map(|()| ExitCode::SUCCESS),
        Command::Movie { frames, fps, apng } => {
            commands::movie(&frames, fps, apng).map(|()| ExitCode::SUCCESS)
        }
        Command::Plot {
            ev,
            columns,
            x,
            log,
            change,
            out,
        } => commands::plot(&ev, columns, x, log, &change, out).map(|()| ExitCode::SUCCESS),
        Command::Bench { what } => match what {
            BenchCommand::Solver {
                quick,
                case,
                threads,
            } => match case {
                Some(name) => phasma::bench::solver::run_case(&name, threads, quick),
                None => phasma::bench::solver::run_all(quick),
            },
            BenchCommand::Pipeline {
                scene,
                sets,
                runs,
                threads,
            } => phasma::bench::runs::pipeline_overhead(&scene, &sets, runs, threads),
            BenchCommand::Matrix {
                quick,
                out,
                threads,
                from,
                benchmarks,
            } => phasma::bench::matrix::run(
                quick,
                threads,
                &out,
                from.as_deref(),
                benchmarks.as_deref(),
            ),
            BenchCommand::Timesteps {
                scene,
                sets,
                runs,
                threads,
            } => phasma::bench::runs::timesteps(&scene, &sets, runs, threads),
            BenchCommand::Render {
                quick,
                runs,
                threads,
            } => phasma::bench::render::render_backends(quick, runs, threads),
            BenchCommand::Files {
                n,
                files,
                pixels,
                runs,
                dir,
            } => phasma::bench::files::gadget_files(n, files, pixels, runs, &dir),
            BenchCommand::Gravity {
                quick,
                out,
                threads,
                max_n,
            } => phasma::bench::gravity::run(quick, threads, max_n, &out),
            BenchCommand::Dust {
                quick,
                out,
                threads,
            } => phasma::bench::dust::run(quick, threads, &out),
        }
        .map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("phasma: {e}");
            ExitCode::FAILURE
        }
    }
}
