//! Multi-panel figures (`[[figure]]`) made from the maps a frame's renders drew: side by side at
//! every frame (NAME_00042.png, and a movie of them), or one render's maps at chosen times kept
//! until the end (NAME.png). Shared by runs and `phasma render`.

use crate::output::frames::{MapPanel, compose};
use crate::output::render_spec::{FigureSpec, RenderSpec};
use std::path::{Path, PathBuf};

/// The figures of a run or a `phasma render`, and the panels kept for time sequences.
pub struct FigureMaker {
    figures: Vec<FigureSpec>,
    /// Per figure, per requested time: the earliest frame at or after it seen so far (its time,
    /// the render and its map). Empty for figures drawn at every frame.
    kept: Vec<Vec<Option<(f64, MapPanel)>>>,
}

impl FigureMaker {
    pub fn new(figures: &[FigureSpec]) -> FigureMaker {
        FigureMaker {
            kept: figures
                .iter()
                .map(|f| f.times.as_ref().map_or(Vec::new(), |t| vec![None; t.len()]))
                .collect(),
            figures: figures.to_vec(),
        }
    }

    /// The names of the figures drawn at every frame (their frames make movies).
    pub fn per_frame(&self) -> Vec<&str> {
        self.figures
            .iter()
            .filter(|f| f.times.is_none())
            .map(|f| f.name.as_str())
            .collect()
    }

    /// After frame `index` at `time`, whose renders drew `drawn`: composes each figure drawn at
    /// every frame into `dir/NAME_{index:05}.png` (returning its name and image, for the rerun
    /// log), and keeps the maps the time sequences need.
    pub fn frame(
        &mut self,
        drawn: &[(&RenderSpec, &MapPanel)],
        time: f64,
        index: usize,
        dir: &Path,
    ) -> Vec<Result<(String, image::RgbImage), String>> {
        let mut out = Vec::new();
        for (figure, kept) in self.figures.iter().zip(&mut self.kept) {
            let panels: Vec<(&RenderSpec, &MapPanel)> = figure
                .panels
                .iter()
                .filter_map(|name| drawn.iter().find(|(s, _)| &s.name == name).copied())
                .collect();
            if panels.len() != figure.panels.len() {
                // A render that failed this frame: its own error says why.
                continue;
            }
            match &figure.times {
                None => {
                    let path = dir.join(format!("{}_{index:05}.png", figure.name));
                    out.push(compose(figure, &panels, &path).map(|img| (figure.name.clone(), img)));
                }
                Some(times) => {
                    for (slot, &t) in kept.iter_mut().zip(times) {
                        let later = slot.as_ref().is_none_or(|(seen, _)| time < *seen);
                        if time >= t - 1e-12 * t.abs().max(1.0) && later {
                            *slot = Some((time, panels[0].1.clone()));
                        }
                    }
                }
            }
        }
        out
    }

    /// At the end: each time sequence composed into `dir/NAME.png` from the maps kept (a time
    /// no frame reached is left out, with a warning). Returns the files written.
    pub fn finish(&mut self, renders: &[RenderSpec], dir: &Path) -> Result<Vec<PathBuf>, String> {
        let mut written = Vec::new();
        for (figure, kept) in self.figures.iter().zip(&mut self.kept) {
            let Some(times) = &figure.times else {
                continue;
            };
            let spec = renders
                .iter()
                .find(|r| r.name == figure.panels[0])
                .ok_or_else(|| {
                    format!("figure '{}': no render '{}'", figure.name, figure.panels[0])
                })?;
            let missing: Vec<String> = times
                .iter()
                .zip(kept.iter())
                .filter(|(_, k)| k.is_none())
                .map(|(t, _)| crate::options::show(*t))
                .collect();
            if !missing.is_empty() {
                tracing::warn!(
                    "figure '{}': no frame of this run at or after t = {} (left out; a restarted \
                     run's sequence has only the frames it drew itself)",
                    figure.name,
                    missing.join(", ")
                );
            }
            let panels: Vec<(&RenderSpec, &MapPanel)> =
                kept.iter().flatten().map(|(_, p)| (spec, p)).collect();
            if panels.is_empty() {
                continue;
            }
            // A sequence's panels are one render: titled by their times, not its name.
            let figure = FigureSpec {
                titles: false,
                ..figure.clone()
            };
            let path = dir.join(format!("{}.png", figure.name));
            compose(&figure, &panels, &path)?;
            written.push(path);
            kept.iter_mut().for_each(|k| *k = None);
        }
        Ok(written)
    }
}
