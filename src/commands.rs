//! The glue of the `phasma` subcommands: each takes what the command line parsed, calls the
//! library, and prints what the user reads. `main.rs` is only the argument parser.

use crate::pipeline::{Ending, RunRequest};
use std::path::PathBuf;
use std::process::ExitCode;

/// Log lines on standard error: warnings only with `quiet`, else info; `RUST_LOG` overrides.
pub fn init_logging(quiet: bool) {
    let default = if quiet { "warn" } else { "info" };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .without_time()
        .init();
}

/// `phasma run`: the run, then its summary lines.
pub fn run(req: RunRequest) -> Result<ExitCode, String> {
    let stop = crate::pipeline::install_interrupt_handler()?;
    let summary = crate::pipeline::run(&req, stop)?;
    let j = &summary.json;
    println!(
        "{} in {}D: {} particles, {} steps to t = {:.6}, {:.2} s ({:.0} ns per particle update, {} threads)",
        j["name"].as_str().unwrap_or("?"),
        j["dimension"],
        j["particles"],
        j["steps"],
        j["time"].as_f64().unwrap_or(f64::NAN),
        j["wall_seconds"].as_f64().unwrap_or(f64::NAN),
        j["ns_per_particle_update"].as_f64().unwrap_or(f64::NAN),
        j["threads"]
    );
    let figure = |v: &serde_json::Value| v.as_f64().map_or("n/a".into(), |x| format!("{x:.3e}"));
    if let Some(kept) = j["conservation"].as_object() {
        let figures: Vec<String> = kept
            .iter()
            .map(|(k, v)| format!("{k} {}", figure(v)))
            .collect();
        println!("conservation: {}", figures.join(", "));
    }
    if let Some(broken) = j["not_conserved"].as_object() {
        for (law, v) in broken {
            println!(
                "not conserved by these equations: {law} ({})",
                v["reason"].as_str().unwrap_or("?")
            );
        }
    }
    if let Some(errors) = j["against_analytic"].as_object() {
        for (k, v) in errors {
            println!("{k}: {v}");
        }
    }
    println!(
        "wrote {} frames, {} snapshots, {} movies and summary.json in {}",
        summary.frames,
        j["outputs"]["snapshots"],
        summary.movies.len(),
        summary.out_dir.display()
    );
    Ok(match summary.ending {
        Ending::Finished => ExitCode::SUCCESS,
        Ending::Interrupted => {
            eprintln!(
                "phasma: interrupted; final snapshot {}",
                summary
                    .last_snapshot
                    .map_or("(none)".into(), |p| p.display().to_string())
            );
            ExitCode::from(crate::pipeline::interrupted_exit_code())
        }
    })
}

/// `phasma scenes`: the list, or one scene's complete file.
pub fn scenes(write: Option<String>, out: Option<PathBuf>) -> Result<(), String> {
    match write {
        None => {
            for (name, what) in crate::scenes::BUILT_IN {
                println!("{name:18} {what}");
            }
            Ok(())
        }
        Some(name) => {
            let mut file = crate::scene_file::SceneFile::built_in(&name)?;
            let text = file.to_toml();
            match out {
                Some(path) => crate::output::write_text_atomic(&path, &text),
                None => {
                    print!("{text}");
                    Ok(())
                }
            }
        }
    }
}

/// `phasma render`: frames and movies of dumps and snapshots, or `--list`.
pub fn render(
    req: crate::render_files::RenderRequest,
    list: bool,
    threads: Option<usize>,
) -> Result<(), String> {
    if list {
        for f in &req.files {
            print!("{}", crate::render_files::list_as(f, req.format)?);
        }
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| format!("cannot start the threads: {e}"))?;
    let done = pool.install(|| crate::render_files::run(&req))?;
    println!(
        "wrote {} frames in {}",
        done.frames.len(),
        req.out.display()
    );
    for m in done.movies {
        println!("{} ({} frames, {})", m.path.display(), m.frames, m.format);
    }
    Ok(())
}

/// `phasma plot FILE.ev COLUMNS…`: the columns against `x` as FILE.png (or `out`).
pub fn plot(
    ev: &std::path::Path,
    columns: Vec<String>,
    x: String,
    log: bool,
    change: &str,
    out: Option<std::path::PathBuf>,
) -> Result<(), String> {
    use crate::output::ev_plot::{CHANGES, EvPlot};
    let change = CHANGES
        .iter()
        .find(|(n, _)| *n == change)
        .map(|c| c.1)
        .ok_or_else(|| format!("--change {change}: must be none, absolute or relative"))?;
    let png = out.unwrap_or_else(|| ev.with_extension("png"));
    if png == ev {
        return Err(format!(
            "{}: the plot would overwrite its .ev file",
            png.display()
        ));
    }
    let plot = EvPlot {
        name: ev
            .file_stem()
            .map_or("plot".into(), |s| s.to_string_lossy().into()),
        columns,
        x,
        log,
        change,
        ..EvPlot::default()
    };
    let rows = plot.draw(ev, &png)?;
    println!("{} ({rows} rows)", png.display());
    Ok(())
}

/// `phasma movie`: the movie of a render's frames.
pub fn movie(frames: &std::path::Path, fps: usize, apng: bool) -> Result<(), String> {
    let dir = frames
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let prefix = frames
        .file_name()
        .ok_or_else(|| format!("{}: expected DIR/NAME", frames.display()))?
        .to_string_lossy();
    if !(1..=120).contains(&fps) {
        return Err(format!("--fps {fps}: must be 1 to 120"));
    }
    // Not while a run writes the frames (nor would its start take our temporary files).
    let _lock = crate::output::folder::FolderLock::take(dir)?;
    let m = crate::output::movie::make(dir, &prefix, fps, !apng, usize::MAX)?;
    println!("{} ({} frames, {})", m.path.display(), m.frames, m.format);
    Ok(())
}
