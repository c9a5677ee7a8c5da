//! Scene files: every choice of a run in one TOML file, read with range checks and written back
//! complete and commented (`phasma scenes --write NAME`).
//!
//! A file names the built-in initial conditions it starts from (`scene = "sod"`); every other key
//! has a default, so `scene = "sod"` alone is a valid file. `--set key=value` overrides any key.

use crate::integrate::TimestepOptions;
use crate::options::{self, Options, OptionsError, Range, Source, Visitor};
use crate::output::render_spec::RenderSpec;
use crate::scenes::{
    Scene, dusty, kelvin_helmholtz::KelvinHelmholtz, sedov::Sedov, sod::Sod, visit_physics,
};
use std::path::Path;

/// How often the run writes what.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputOptions {
    /// Simulation time between HDF5 snapshots (0: only the first and the last).
    pub dump_every: f64,
    /// Simulation time between renders (0: none by time).
    pub render_every: f64,
    /// Also render every this many steps (0: off).
    pub render_every_steps: usize,
    /// Make a movie of each render's frames at the end of the run.
    pub movie: bool,
    /// Frames per second of the movies.
    pub fps: usize,
    /// Most particles logged as points to rerun per frame (a random subset above it).
    pub rerun_max_points: usize,
    /// Draw the energies against time from the `.ev` file at the end (`energy.png`).
    pub energy_plot: bool,
    /// The most snapshots and frames a run may plan to write (a cadence that would write more is
    /// refused before the run starts).
    pub max_files: usize,
}

impl OutputOptions {
    fn for_scene(scene: &dyn Scene) -> Self {
        let (dump_every, render_every) = scene.default_cadence();
        OutputOptions {
            dump_every,
            render_every,
            render_every_steps: 0,
            movie: true,
            fps: 10,
            rerun_max_points: 100_000,
            energy_plot: scene.energy_plot(),
            max_files: 100_000,
        }
    }
}

impl Options for OutputOptions {
    fn visit(&mut self, v: &mut Visitor) {
        v.real(
            "dump_every",
            &mut self.dump_every,
            Range::NON_NEGATIVE,
            "simulation time between HDF5 snapshots (0: the first and last only)",
        );
        v.real(
            "render_every",
            &mut self.render_every,
            Range::NON_NEGATIVE,
            "simulation time between frames of every render (0: none by time)",
        );
        v.count(
            "render_every_steps",
            &mut self.render_every_steps,
            0,
            1_000_000_000,
            "also a frame every this many steps (0: off)",
        );
        v.flag(
            "movie",
            &mut self.movie,
            "make a movie of each render at the end (MP4 with ffmpeg, else animated PNG)",
        );
        v.count("fps", &mut self.fps, 1, 120, "movie frames per second");
        v.count(
            "max_files",
            &mut self.max_files,
            1,
            1_000_000_000,
            "the most snapshots and frames the cadences may plan (a run planning more is refused)",
        );
        v.count(
            "rerun_max_points",
            &mut self.rerun_max_points,
            0,
            100_000_000,
            "most particles logged to rerun as points per frame (a fixed random subset above it)",
        );
        v.flag(
            "energy_plot",
            &mut self.energy_plot,
            "draw the kinetic, thermal, potential and total energy against time at the end \
             (energy.png, from the .ev file)",
        );
    }
}

/// A whole scene file.
pub struct SceneFile {
    /// The name outputs are written under (the file's stem, or the built-in name).
    pub name: String,
    pub scene: Box<dyn Scene>,
    pub timestep: TimestepOptions,
    pub output: OutputOptions,
    pub renders: Vec<RenderSpec>,
    /// Multi-panel figures of the renders' maps.
    pub figures: Vec<crate::output::render_spec::FigureSpec>,
    /// Plots of .ev columns drawn at the end of the run.
    pub timeseries: Vec<crate::output::ev_plot::EvPlot>,
    /// Threads for the solver (0: all cores); the command line's `--threads` wins.
    pub threads: usize,
    /// The most steps a run may need, estimated from its first step (a run needing more is
    /// refused: a Courant number or t_end that cannot finish).
    pub max_steps: usize,
}

/// The built-in scenes and their one-line descriptions (`phasma scenes`).
pub fn built_in(name: &str) -> Option<Box<dyn Scene>> {
    match name {
        "sod" => Some(Box::new(Sod::default())),
        "sedov" => Some(Box::new(Sedov::default())),
        "kelvin-helmholtz" | "kh" => Some(Box::new(KelvinHelmholtz::default())),
        "disc" => Some(Box::new(crate::scenes::disc::DiscScene::default())),
        "planet-disc" => Some(Box::new(crate::scenes::disc::DiscScene::planet_disc())),
        "dusty-disc" => Some(Box::new(crate::scenes::disc::DiscScene::dusty_disc())),
        "warp" => Some(Box::new(crate::scenes::disc::DiscScene::warp())),
        "dustybox" => Some(Box::new(dusty::DustyBoxScene::default())),
        "dustywave" => Some(Box::new(dusty::DustyWaveScene::default())),
        "dustyshock" => Some(Box::new(dusty::DustyShockScene::default())),
        "freefall" => Some(Box::new(crate::scenes::freefall::Freefall::default())),
        "evrard" => Some(Box::new(crate::scenes::evrard::Evrard::default())),
        "plummer" => Some(Box::new(crate::scenes::plummer::Plummer::default())),
        "polytrope" => Some(Box::new(crate::scenes::polytrope::PolytropeScene::default())),
        "cloud-collapse" => Some(Box::new(
            crate::scenes::cloud_collapse::CloudCollapse::default(),
        )),
        "cooling-box" => Some(Box::new(crate::scenes::cooling_box::CoolingBox::default())),
        _ => None,
    }
}

fn unknown_scene(name: &str) -> String {
    format!(
        "unknown scene '{name}' (built-in scenes: {})",
        crate::scenes::built_in_names()
    )
}

impl SceneFile {
    /// A built-in scene with every default.
    pub fn built_in(name: &str) -> Result<SceneFile, String> {
        let scene = built_in(name).ok_or_else(|| unknown_scene(name))?;
        Ok(SceneFile::defaults(scene.name().to_string(), scene))
    }

    fn defaults(name: String, scene: Box<dyn Scene>) -> SceneFile {
        SceneFile {
            name,
            output: OutputOptions::for_scene(scene.as_ref()),
            renders: scene.default_renders(),
            timeseries: Vec::new(),
            figures: Vec::new(),
            timestep: TimestepOptions {
                timestepping: scene.default_timestepping(),
                ..TimestepOptions::default()
            },
            scene,
            threads: 0,
            max_steps: 100_000_000,
        }
    }

    /// `what` is a built-in scene name or a path to a TOML file; `sets` are `key=value`
    /// overrides. Every fault is reported, and nothing runs if there is one.
    pub fn load(what: &str, sets: &[String]) -> Result<SceneFile, OptionsError> {
        let path = Path::new(what);
        let looks_like_file = what.ends_with(".toml") || path.is_file();
        let (source, name) = if looks_like_file {
            let text = std::fs::read_to_string(path)
                .map_err(|e| OptionsError(vec![format!("cannot read scene file {what}: {e}")]))?;
            let stem = path
                .file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
            (Source::parse(what, &text)?, stem)
        } else {
            if built_in(what).is_none() {
                return Err(OptionsError(vec![unknown_scene(what)]));
            }
            (
                Source::parse(
                    &format!("built-in scene {what}"),
                    &format!("scene = \"{what}\"\n"),
                )?,
                what.to_string(),
            )
        };
        Self::from_source(source.with_overrides(sets)?, &name)
    }

    /// Reads a scene from TOML text (e.g. the copy stored in a snapshot).
    pub fn from_text(
        label: &str,
        text: &str,
        name: &str,
        sets: &[String],
    ) -> Result<SceneFile, OptionsError> {
        Self::from_source(Source::parse(label, text)?.with_overrides(sets)?, name)
    }

    fn from_source(source: Source, name: &str) -> Result<SceneFile, OptionsError> {
        let scene_name = source.top_level_str("scene").ok_or_else(|| {
            OptionsError(vec![format!(
                "{}: needs a line scene = \"NAME\" naming the built-in initial conditions ({})",
                source.name,
                crate::scenes::built_in_names()
            )])
        })?;
        let mut scene = built_in(&scene_name).ok_or_else(|| {
            OptionsError(vec![format!(
                "{}: {}",
                source.name,
                unknown_scene(&scene_name)
            )])
        })?;
        // The dimension decides the default renders and cadence: read [setup] alone first (its
        // faults are reported by the full read below), then the whole file over those defaults.
        let _ = source.read(&mut SetupOnly(scene.as_mut()));
        let mut file = SceneFile::defaults(name.to_string(), scene);
        source.read(&mut file)?;
        Ok(file)
    }

    /// The complete scene file, every default written out with its comment.
    pub fn to_toml(&mut self) -> String {
        let heading = format!(
            "Phasma scene file: {} (written by phasma {}).\n\
             Every key is optional: a missing key takes the value shown here.\n\
             Run it with: phasma run FILE.toml [--set section.key=value ...]",
            self.scene.name(),
            env!("CARGO_PKG_VERSION")
        );
        options::write(self, &heading)
    }
}

/// Reads only `[setup]` and `time.t_end`, which the default renders and cadence depend on.
struct SetupOnly<'a>(&'a mut dyn Scene);

impl Options for SetupOnly<'_> {
    fn visit(&mut self, v: &mut Visitor) {
        v.section("setup", "", |v| self.0.visit_setup(v));
        let t_end = self.0.physics().t_end;
        v.section("time", "", |v| v.real("t_end", t_end, Range::POSITIVE, ""));
    }
}

impl Options for SceneFile {
    fn visit(&mut self, v: &mut Visitor) {
        let mut scene_name = self.scene.name().to_string();
        v.text(
            "scene",
            &mut scene_name,
            &format!(
                "built-in initial conditions: {}",
                crate::scenes::built_in_names()
            ),
        );
        v.count(
            "threads",
            &mut self.threads,
            0,
            4096,
            "solver threads (0: all cores; --threads overrides)",
        );
        // No renders at all: said here, among the top-level keys (see `Visitor::empty_list`).
        v.empty_list("render", self.renders.is_empty());
        let scene = self.scene.as_mut();
        v.section(
            "setup",
            &format!("Initial conditions of the {} scene", scene.name()),
            |v| scene.visit_setup(v),
        );
        visit_physics(scene.physics(), v);
        for section in scene.sections() {
            v.section(section.name(), section.doc(), |v| section.visit(v));
        }
        let t_end = scene.physics().t_end;
        let ts = &mut self.timestep;
        let max_steps = &mut self.max_steps;
        v.section(
            "time",
            "Time integration (kick-drift-kick leapfrog)",
            |v| {
                v.real("t_end", t_end, Range::POSITIVE, "end time");
                v.choice(
                    "timestepping",
                    &mut ts.timestepping,
                    &[
                        ("global", crate::integrate::Timestepping::Global),
                        ("individual", crate::integrate::Timestepping::Individual),
                    ],
                    "global: one step for all; individual: each particle on its own \
                     power-of-two fraction of the step (faster where few particles need short steps)",
                );
                v.flag(
                    "limiter",
                    &mut ts.limiter,
                    "individual steps: no step longer than twice a neighbour's, and particles woken \
                     when a neighbour's step drops (keep on: off shows what it prevents)",
                );
                v.real(
                    "courant",
                    &mut ts.courant,
                    Range::open_closed(0.0, 1.0),
                    "Courant number C_cour in dt = C_cour h/v_sig",
                );
                v.real(
                    "force",
                    &mut ts.force,
                    Range::open_closed(0.0, 1.0),
                    "force criterion C_force in dt = C_force sqrt(h/|a|)",
                );
                v.real(
                    "dt_max",
                    &mut ts.dt_max,
                    Range::POSITIVE.or_infinite(),
                    "largest step allowed (inf: no limit)",
                );
                v.count(
                    "max_steps",
                    max_steps,
                    1,
                    1_000_000_000_000,
                    "the most steps the run may need, estimated from its first (a run needing more \
                     is refused)",
                );
            },
        );
        let out = &mut self.output;
        v.section("output", "What the run writes, and how often", |v| {
            out.visit(v)
        });
        v.list(
            "render",
            "Renders made during the run, one [[render]] table each (frames NAME_00042.png).\n\
             `render = []` (or --set render=[]) for a run without pictures; with no [[render]]\n\
             tables at all the scene's default renders are made.",
            &mut self.renders,
        );
        if v.is_reading()
            && let Some(twice) = repeated(self.renders.iter().map(|r| r.name.as_str()))
        {
            v.invalid("render", &format!("two renders are called '{twice}'"));
        }
        v.list(
            "figure",
            "Multi-panel figures of the renders' maps with one colour bar (SPLASH's multiplot), one\n\
             [[figure]] table each: panels = [\"gas\", \"dust\"] side by side at every frame, or\n\
             panels = [\"density\"] with times = [0.1, 0.2, 0.3] for a time sequence drawn at the end.",
            &mut self.figures,
        );
        if v.is_reading() {
            for f in &self.figures {
                if let Err(e) = f.check(&self.renders) {
                    v.invalid("figure", &e);
                }
            }
            if let Some(twice) = repeated(self.figures.iter().map(|f| f.name.as_str())) {
                v.invalid("figure", &format!("two figures are called '{twice}'"));
            }
        }
        v.list(
            "timeseries",
            "Plots of .ev columns against time drawn at the end of the run, one [[timeseries]]\n\
             table each (NAME.png): e.g. columns = [\"etot\", \"ekin\"], change = \"relative\".",
            &mut self.timeseries,
        );
        if v.is_reading() {
            let names = || self.timeseries.iter().map(|p| p.name.as_str());
            if let Some(twice) = repeated(names()) {
                v.invalid("timeseries", &format!("two plots are called '{twice}'"));
            }
            // A time sequence is FIGURE.png too.
            let sequences = || self.figures.iter().filter(|f| f.times.is_some());
            if let Some(f) = sequences().find(|f| names().any(|n| n == f.name)) {
                v.invalid(
                    "figure",
                    &format!(
                        "figure '{}' and a [[timeseries]] plot would both write {}.png: rename one",
                        f.name, f.name
                    ),
                );
            }
            if self.output.energy_plot && sequences().any(|f| f.name == "energy") {
                v.invalid(
                    "figure",
                    "a time sequence called 'energy' would be overwritten by energy.png (output.energy_plot): rename it",
                );
            }
            if self.output.energy_plot && names().any(|n| n == "energy") {
                v.invalid(
                    "timeseries",
                    "a plot called 'energy' would overwrite energy.png (output.energy_plot): rename it",
                );
            }
        }
    }
}

/// The first name that comes twice among `names`.
fn repeated<'a>(names: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let mut seen = std::collections::HashSet::new();
    names.into_iter().find(|n| !seen.insert(*n))
}
