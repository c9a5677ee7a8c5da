//! Movies from the frames of one render: MP4 through ffmpeg when it is on PATH, otherwise an
//! animated PNG written here (never a silent skip).

use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What was made.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Movie {
    pub path: PathBuf,
    pub frames: usize,
    /// "mp4 (ffmpeg)" or "animated PNG".
    pub format: &'static str,
}

/// The frames `prefix_NNNNN.png` in `dir`, in order.
pub fn frames(dir: &Path, prefix: &str) -> Result<Vec<PathBuf>, String> {
    frames_before(dir, prefix, usize::MAX)
}

/// The frames `prefix_NNNNN.png` with NNNNN < `end`, in order (a run's own frames: an earlier,
/// longer run may have left higher numbers in the same folder).
pub fn frames_before(dir: &Path, prefix: &str, end: usize) -> Result<Vec<PathBuf>, String> {
    Ok(super::folder::numbered(dir, prefix, "png")?
        .into_iter()
        .filter(|&(k, _)| k < end)
        .map(|(_, p)| p)
        .collect())
}

/// True when `ffmpeg` can be run.
pub fn have_ffmpeg() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Makes the movie of the frames `dir/prefix_NNNNN.png` numbered below `end`: `dir/prefix.mp4`
/// with ffmpeg, else `dir/prefix.apng`. `prefer_ffmpeg = false` forces the animated PNG.
pub fn make(
    dir: &Path,
    prefix: &str,
    fps: usize,
    prefer_ffmpeg: bool,
    end: usize,
) -> Result<Movie, String> {
    let frames = frames_before(dir, prefix, end)?;
    if frames.is_empty() {
        return Err(format!(
            "no frames {prefix}_NNNNN.png in {} to make a movie of",
            dir.display()
        ));
    }
    if prefer_ffmpeg && have_ffmpeg() {
        mp4(dir, prefix, &frames, fps)
    } else {
        apng(dir, prefix, &frames, fps)
    }
}

/// Decodes every frame (in parallel, a bounded batch at a time) to check it is a readable PNG of
/// the first frame's size: ffmpeg skips a damaged frame without failing, and the movie would
/// hold fewer frames than it says.
fn check_frames(frames: &[PathBuf]) -> Result<(), String> {
    use rayon::prelude::*;
    let mut first: Option<(u32, u32)> = None;
    for batch in frames.chunks(16) {
        let sizes: Vec<Result<(u32, u32), String>> = batch
            .par_iter()
            .map(|f| read_frame(f).map(|img| img.dimensions()))
            .collect();
        for (f, size) in batch.iter().zip(sizes) {
            let size = size?;
            check_size(f, size, *first.get_or_insert(size))?;
        }
    }
    Ok(())
}

fn read_frame(p: &Path) -> Result<image::RgbImage, String> {
    Ok(image::open(p)
        .map_err(|e| {
            format!(
                "cannot read frame {}: {e} (remove it, or draw it again, to make the movie)",
                p.display()
            )
        })?
        .to_rgb8())
}

fn check_size(frame: &Path, (w, h): (u32, u32), first: (u32, u32)) -> Result<(), String> {
    if (w, h) == first {
        return Ok(());
    }
    Err(format!(
        "frame {} is {w}×{h}, the first frame {}×{}: a movie needs frames of one size",
        frame.display(),
        first.0,
        first.1
    ))
}

fn mp4(dir: &Path, prefix: &str, frames: &[PathBuf], fps: usize) -> Result<Movie, String> {
    check_frames(frames)?;
    let out = dir.join(format!("{prefix}.mp4"));
    let tmp = dir.join(format!(".{prefix}.tmp.mp4"));
    let _in_flight = phasma_render::output::InFlight::new(&tmp);
    // A list file, so gaps in the numbering (a restart) do not matter.
    let list = dir.join(format!(".{prefix}.frames.txt"));
    let _list_in_flight = phasma_render::output::InFlight::new(&list);
    let body: String = frames
        .iter()
        .map(|f| {
            format!(
                "file '{}'\nduration {}\n",
                f.file_name().unwrap_or_default().to_string_lossy(),
                1.0 / fps as f64
            )
        })
        .collect();
    std::fs::write(&list, body).map_err(|e| format!("cannot write {}: {e}", list.display()))?;
    let status = Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "concat",
            "-safe",
            "0",
            "-i",
        ])
        .arg(&list)
        .args([
            "-r",
            &fps.to_string(),
            "-c:v",
            "libx264",
            // Encoding runs after the run: veryfast is ~3× quicker than the default preset at a
            // similar size for these smooth maps.
            "-preset",
            "veryfast",
            "-pix_fmt",
            "yuv420p",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
        ])
        .arg(&tmp)
        .status();
    let _ = std::fs::remove_file(&list);
    match status {
        Ok(s) if s.success() => {
            std::fs::rename(&tmp, &out)
                .map_err(|e| format!("cannot rename to {}: {e}", out.display()))?;
            Ok(Movie {
                path: out,
                frames: frames.len(),
                format: "mp4 (ffmpeg)",
            })
        }
        other => {
            let _ = std::fs::remove_file(&tmp);
            tracing::warn!(
                "ffmpeg failed ({}); writing an animated PNG instead",
                match other {
                    Ok(s) => s.to_string(),
                    Err(e) => e.to_string(),
                }
            );
            apng(dir, prefix, frames, fps)
        }
    }
}

/// An animated PNG of the frames (all must have the first frame's size).
pub fn apng(dir: &Path, prefix: &str, frames: &[PathBuf], fps: usize) -> Result<Movie, String> {
    let out = dir.join(format!("{prefix}.apng"));
    let tmp = dir.join(format!(".{prefix}.apng.tmp"));
    let _in_flight = phasma_render::output::InFlight::new(&tmp);
    let read = read_frame;
    // Decoding is the larger part of the work: all frames in parallel, in order, a bounded
    // batch at a time so a long movie does not sit in memory whole.
    use rayon::prelude::*;
    let first = read(&frames[0])?;
    let (w, h) = first.dimensions();
    let result = (|| -> Result<(), String> {
        let file = std::fs::File::create(&tmp)
            .map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
        let mut enc = png::Encoder::new(BufWriter::new(file), w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // fdeflate: several times faster than the default level at a similar size.
        enc.set_compression(png::Compression::Fast);
        let fail = |e: png::EncodingError| format!("cannot encode {}: {e}", out.display());
        enc.set_animated(frames.len() as u32, 0).map_err(fail)?;
        enc.set_frame_delay(1, fps as u16).map_err(fail)?;
        let mut writer = enc.write_header().map_err(fail)?;
        writer.write_image_data(first.as_raw()).map_err(fail)?;
        for batch in frames[1..].chunks(16) {
            let images: Vec<Result<image::RgbImage, String>> =
                batch.par_iter().map(|f| read(f)).collect();
            for (f, img) in batch.iter().zip(images) {
                let img = img?;
                check_size(f, img.dimensions(), (w, h))?;
                writer.write_image_data(img.as_raw()).map_err(fail)?;
            }
        }
        writer.finish().map_err(fail)?;
        Ok(())
    })();
    match result {
        Ok(()) => {
            std::fs::rename(&tmp, &out)
                .map_err(|e| format!("cannot rename to {}: {e}", out.display()))?;
            Ok(Movie {
                path: out,
                frames: frames.len(),
                format: "animated PNG",
            })
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}
