//! Logging a run to rerun: a recording file (`--rerun FILE.rrd`) or a running viewer
//! (`--rerun-connect [ADDR]`), on the timelines `step` and `sim_time`:
//! - `renders/NAME`: every frame of every render, as the image written to disk;
//! - `particles`: positions coloured by density (a fixed subset above `max_points`);
//! - `diagnostics/*`: the time series of the .ev file, one scalar per column.

use crate::diagnostics::Diagnostics;
use crate::output::frames::FrameData;

/// The diagnostics logged as scalars, with their entity names.
pub const SCALARS: &[&str] = &[
    "dt",
    "mass",
    "ekin",
    "etherm",
    "etot",
    "momentum",
    "angular_momentum",
    "alpha_max",
];

#[cfg(feature = "rerun")]
fn scalar_values(d: &Diagnostics) -> [f64; 8] {
    [
        d.dt,
        d.mass,
        d.kinetic,
        d.thermal,
        d.total_energy,
        d.momentum.length(),
        d.angular_momentum.length(),
        d.max_alpha,
    ]
}

/// Whether particle `id` belongs to the logged subset when `n` particles exceed `cap`: a hash of
/// the ID, so the same particles are shown in every frame.
#[cfg(any(feature = "rerun", test))]
fn in_subset(id: u32, n: usize, cap: usize) -> bool {
    if n <= cap {
        return true;
    }
    let mut x = id as u64 ^ 0x9E37_79B9_7F4A_7C15;
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^= x >> 31;
    (x as f64 / u64::MAX as f64) < cap as f64 / n as f64
}

#[cfg(feature = "rerun")]
mod enabled {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};

    /// An open recording stream.
    pub struct Recording {
        rec: rerun::RecordingStream,
        max_points: usize,
        /// Streaming to a viewer (not a file).
        streaming: Option<Streaming>,
    }

    /// A stream to a viewer: where, and whether it was lost.
    struct Streaming {
        at: String,
        lost: AtomicBool,
    }

    impl Streaming {
        fn lost(&self, e: &dyn std::fmt::Display) {
            if !self.lost.swap(true, Ordering::Relaxed) {
                tracing::warn!(
                    "the rerun viewer at {} stopped taking the stream ({e}); the run goes on, \
                     and its files are complete",
                    self.at
                );
            }
        }
    }

    /// Checks that `host_port` names a listening viewer; `given` is what the user wrote.
    fn check_viewer(given: &str, host_port: &str) -> Result<(), String> {
        let expected = "expected HOST:PORT, e.g. 127.0.0.1:9876";
        let Some((host, port)) = host_port.rsplit_once(':') else {
            return Err(format!(
                "rerun viewer address '{given}': no port ({expected})"
            ));
        };
        if port.parse::<u16>().is_err() {
            return Err(format!(
                "rerun viewer address '{given}': '{port}' is not a port number ({expected})"
            ));
        }
        let addresses: Vec<std::net::SocketAddr> =
            std::net::ToSocketAddrs::to_socket_addrs(host_port)
                .map_err(|e| {
                    format!("rerun viewer address '{given}': cannot resolve the host '{host}': {e}")
                })?
                .collect();
        let timeout = std::time::Duration::from_secs(3);
        if !addresses
            .iter()
            .any(|a| std::net::TcpStream::connect_timeout(a, timeout).is_ok())
        {
            return Err(format!(
                "no rerun viewer is listening at {host_port} (start one with `rerun`, or \
                 record to a file with --rerun FILE.rrd)"
            ));
        }
        Ok(())
    }

    /// How long the end of a run waits for a viewer to take the rest of the stream.
    const FLUSH_SECONDS: u64 = 20;

    fn fail(e: impl std::fmt::Display) -> String {
        format!("rerun: {e}")
    }

    impl Recording {
        /// Records to a file.
        pub fn save(path: &std::path::Path, max_points: usize) -> Result<Recording, String> {
            let rec = rerun::RecordingStreamBuilder::new("phasma")
                .save(path)
                .map_err(|e| format!("cannot record to {}: {e}", path.display()))?;
            Ok(Recording {
                rec,
                max_points,
                streaming: None,
            })
        }

        /// Streams to a viewer at `addr` (host:port, default 127.0.0.1:9876).
        pub fn connect(addr: Option<&str>, max_points: usize) -> Result<Recording, String> {
            let url = match addr {
                None => rerun::DEFAULT_CONNECT_URL.to_string(),
                Some(a) if a.contains("://") => a.to_string(),
                Some(a) => format!("rerun+http://{a}/proxy"),
            };
            let host_port = url
                .split("://")
                .nth(1)
                .and_then(|rest| rest.split('/').next())
                .unwrap_or_default()
                .to_string();
            // The stream would block the run once its buffers fill if nobody listens: check
            // that a viewer is there first.
            check_viewer(addr.unwrap_or(&host_port), &host_port)?;
            let rec = rerun::RecordingStreamBuilder::new("phasma")
                .connect_grpc_opts(url.clone())
                .map_err(|e| format!("cannot connect to a rerun viewer at {url}: {e}"))?;
            Ok(Recording {
                rec,
                max_points,
                streaming: Some(Streaming {
                    at: host_port,
                    lost: AtomicBool::new(false),
                }),
            })
        }

        /// A logging call's result: an error of a file recording is the run's; a viewer's is
        /// not (one that went away loses the rest of the stream, and the run its files
        /// nothing), so it is a warning, once.
        fn checked<T, E: std::fmt::Display>(&self, r: Result<T, E>) -> Result<(), String> {
            match (r, &self.streaming) {
                (Ok(_), _) => Ok(()),
                (Err(e), None) => Err(fail(e)),
                (Err(e), Some(s)) => {
                    s.lost(&e);
                    Ok(())
                }
            }
        }

        fn at(&self, step: u64, time: f64) {
            self.rec.set_time_sequence("step", step as i64);
            self.rec.set_duration_secs("sim_time", time);
        }

        pub fn diagnostics(&self, d: &Diagnostics) -> Result<(), String> {
            self.at(d.step, d.time);
            for (name, v) in SCALARS.iter().zip(scalar_values(d)) {
                self.checked(
                    self.rec
                        .log(format!("diagnostics/{name}"), &rerun::Scalars::single(v)),
                )?;
            }
            Ok(())
        }

        pub fn image(
            &self,
            name: &str,
            step: u64,
            time: f64,
            image: &image::RgbImage,
        ) -> Result<(), String> {
            self.at(step, time);
            self.checked(self.rec.log(
                format!("renders/{name}"),
                &rerun::Image::from_rgb24(image.as_raw().clone(), [image.width(), image.height()]),
            ))
        }

        /// Particle positions, coloured by log density on viridis, and the sinks.
        pub fn particles(&self, data: &FrameData) -> Result<(), String> {
            self.at(data.step, data.time);
            if !data.sinks.is_empty() {
                // Sinks as white spheres of their accretion radius (a fixed size where none).
                let positions: Vec<[f32; 3]> = data
                    .sinks
                    .iter()
                    .map(|s| [s[0] as f32, s[1] as f32, s[2] as f32])
                    .collect();
                let radii: Vec<f32> = data
                    .sinks
                    .iter()
                    .map(|s| if s[3] > 0.0 { s[3] as f32 } else { 0.01 })
                    .collect();
                self.checked(
                    self.rec.log(
                        "sinks",
                        &rerun::Points3D::new(positions)
                            .with_colors([[255u8, 255, 255]])
                            .with_radii(radii),
                    ),
                )?;
            }
            let n = data.real();
            let chosen: Vec<usize> = (0..n)
                .filter(|&i| in_subset(data.id[i], n, self.max_points))
                .collect();
            if chosen.is_empty() {
                return Ok(());
            }
            let logs: Vec<f64> = chosen
                .iter()
                .map(|&i| data.rho[i].max(1e-300).log10())
                .collect();
            let (lo, hi) = logs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let map = phasma_colormaps::Colormap::by_name("viridis").expect("viridis is built in");
            let colours: Vec<[u8; 3]> = logs
                .iter()
                .map(|&l| map.rgb8(if hi > lo { (l - lo) / (hi - lo) } else { 0.5 }, false))
                .collect();
            let positions: Vec<[f32; 3]> = chosen
                .iter()
                .map(|&i| {
                    [
                        data.x[i] as f32,
                        data.y.get(i).copied().unwrap_or(0.0) as f32,
                        data.z.get(i).copied().unwrap_or(0.0) as f32,
                    ]
                })
                .collect();
            let radii: Vec<f32> = chosen.iter().map(|&i| (0.25 * data.h[i]) as f32).collect();
            self.checked(
                self.rec.log(
                    "particles",
                    &rerun::Points3D::new(positions)
                        .with_colors(colours)
                        .with_radii(radii),
                ),
            )
        }

        /// Waits until everything logged has been written or sent.
        pub fn finish(self) -> Result<(), String> {
            if self.streaming.is_some() {
                // A viewer that went away must neither hang the end of the run nor fail it.
                let flushed = self
                    .rec
                    .flush_with_timeout(std::time::Duration::from_secs(FLUSH_SECONDS));
                self.checked(flushed)
            } else {
                self.rec.flush_blocking().map_err(fail)
            }
        }
    }
}

#[cfg(feature = "rerun")]
pub use enabled::Recording;

/// Without the `rerun` feature a recording cannot be opened: asking for one is an error that
/// says how to get it.
#[cfg(not(feature = "rerun"))]
pub struct Recording(());

#[cfg(not(feature = "rerun"))]
impl Recording {
    const MISSING: &'static str =
        "this phasma was built without rerun support (rebuild with the default features)";
    pub fn save(_path: &std::path::Path, _max_points: usize) -> Result<Recording, String> {
        Err(Self::MISSING.into())
    }
    pub fn connect(_addr: Option<&str>, _max_points: usize) -> Result<Recording, String> {
        Err(Self::MISSING.into())
    }
    pub fn diagnostics(&self, _d: &Diagnostics) -> Result<(), String> {
        Ok(())
    }
    pub fn image(
        &self,
        _name: &str,
        _step: u64,
        _time: f64,
        _image: &image::RgbImage,
    ) -> Result<(), String> {
        Ok(())
    }
    pub fn particles(&self, _data: &FrameData) -> Result<(), String> {
        Ok(())
    }
    pub fn finish(self) -> Result<(), String> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::in_subset;

    #[test]
    fn subset_keeps_about_the_cap_and_is_stable() {
        let n = 100_000;
        let kept = (0..n as u32).filter(|&i| in_subset(i, n, 10_000)).count();
        assert!((9_500..10_500).contains(&kept), "kept {kept}");
        assert!((0..1000u32).all(|i| in_subset(i, 1000, 1000)));
    }
}
