//! The Kelvin–Helmholtz instability in 2D with the smoothed initial conditions of Robertson et
//! al. (2010): a dense strip (ρ = 2) moving at −0.5 between layers of ρ = 1 moving at +0.5, with
//! exponentially smoothed interfaces of width Δ = 0.025 and a single-mode seed vy = 0.01 sin 4πx.
//! Because the initial state is smooth it converges with resolution, so the growth of the mode
//! can be compared between resolutions and with linear theory.
//!
//! Particles sit on a square lattice with masses m = ρ(y) dx², so the smoothing length is uniform.

use crate::boundary::Domain;
use crate::diagnostics::{Column, Diagnostics};
use crate::eos::Eos;
use crate::exact::kelvin_helmholtz as kh;
use crate::hydro::ShockCapturing;
use crate::integrate::Simulation;
use crate::lattice;
use crate::options::Visitor;
use crate::output::render_spec::RenderSpec;
use crate::particles::Particles;
use crate::physics::{Others, Physics, Record, Stage};
use crate::scenes::AnySimulation;
use glam::DVec2;
use phasma_render::Kernel;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct KelvinHelmholtz {
    /// Particles per side of the unit box.
    pub n: usize,
    pub kernel: Kernel,
    pub hfact: Option<f64>,
    pub gamma: f64,
    pub t_end: f64,
    pub shock: ShockCapturing,
}

impl Default for KelvinHelmholtz {
    fn default() -> Self {
        KelvinHelmholtz {
            n: 128,
            kernel: Kernel::QuinticM6,
            hfact: None,
            gamma: 5.0 / 3.0,
            t_end: 2.0,
            shock: ShockCapturing::default(),
        }
    }
}

impl KelvinHelmholtz {
    pub fn eos(&self) -> Eos {
        Eos::Adiabatic { gamma: self.gamma }
    }

    /// The growth rate of the seeded mode (k = 4π) from compressible linear theory for this
    /// profile, in the periodic box with both interfaces.
    pub fn linear_growth_rate(&self) -> f64 {
        kh::KelvinHelmholtz {
            gamma: self.gamma,
            ..kh::KelvinHelmholtz::robertson()
        }
        .compressible_growth_rate(4.0 * PI)
        .map_or(f64::NAN, |m| m.growth_rate)
    }

    pub fn build(&self) -> Result<AnySimulation, String> {
        self.build_2d().map(AnySimulation::Two)
    }

    pub fn build_2d(&self) -> Result<Simulation<DVec2>, String> {
        if self.n < 16 {
            return Err(format!(
                "kelvin-helmholtz.n must be at least 16, got {}",
                self.n
            ));
        }
        let hydro = crate::scenes::hydro_options(self.kernel, self.hfact, self.shock);
        let eos = self.eos();
        let dx = 1.0 / self.n as f64;
        let x = lattice::square(DVec2::ZERO, self.n, self.n, dx);
        let n = x.len();
        let ic = kh::KelvinHelmholtz::robertson();
        let m: Vec<f64> = x.iter().map(|p| ic.density(p.y) * dx * dx).collect();
        let h = vec![hydro.hfact * dx; n];
        let mut p = Particles::new(x, m, h);
        for i in 0..n {
            let (px, py) = (p.x[i].x, p.x[i].y);
            p.v[i] = DVec2::new(ic.velocity_x(py), ic.velocity_y(px, py));
        }
        p.u = Some(
            p.x.iter()
                .map(|q| eos.u_from_pressure(ic.density(q.y), ic.pressure(q.y)))
                .collect(),
        );
        let mut sim = Simulation::new(p, Domain::periodic(DVec2::ZERO, DVec2::ONE), hydro, eos)?;
        sim.add_physics(Box::new(ModeMonitor::default()))?;
        Ok(sim)
    }
}

/// The measured growth of the seeded mode, from its amplitude at every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrowthFit {
    /// The steepest least-squares slope of ln A(t) over any window [`FIT_WINDOW`] long between
    /// the amplitude's minimum (the seed's initial transient) and its maximum (saturation).
    pub rate: f64,
    /// Where that window starts.
    pub window_start: f64,
    /// The largest amplitude and when it came (the end of the run if still growing).
    pub saturation_amplitude: f64,
    pub saturation_time: f64,
}

/// The width in time of the growth-rate fit: a bit more than one e-folding at the linear
/// theory's rate for the default profile (σ = 2.83).
pub const FIT_WINDOW: f64 = 0.4;

/// Fits the growth of `series` (time, amplitude) by the rule of [`GrowthFit::rate`]; `None`
/// when the growing phase is shorter than the window.
pub fn growth_fit(series: &[(f64, f64)]) -> Option<GrowthFit> {
    let peak = series
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.1.total_cmp(&b.1.1))?
        .0;
    let low = series[..=peak]
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.1.total_cmp(&b.1.1))?
        .0;
    let growing = &series[low..=peak];
    let slope = |pts: &[(f64, f64)]| {
        let n = pts.len() as f64;
        let (mt, my) = pts
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1.ln() / n));
        let (num, den) = pts.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + (p.0 - mt) * (p.1.ln() - my), a.1 + (p.0 - mt).powi(2))
        });
        num / den
    };
    let mut best: Option<(f64, f64)> = None;
    for (k, &(t0, _)) in growing.iter().enumerate() {
        let end = growing[k..].partition_point(|&(t, _)| t <= t0 + FIT_WINDOW);
        // The window must lie inside the growing phase (a sample past its end exists).
        if k + end >= growing.len() || end < 4 {
            break;
        }
        let rate = slope(&growing[k..k + end]);
        if best.is_none_or(|(b, _)| rate > b) {
            best = Some((rate, t0));
        }
    }
    best.map(|(rate, window_start)| GrowthFit {
        rate,
        window_start,
        saturation_amplitude: series[peak].1,
        saturation_time: series[peak].0,
    })
}

/// Tracks the seeded mode's amplitude: a column of the .ev file, and every step's value kept
/// (16 bytes a step) for the growth rate measured at the end.
#[derive(Clone, Debug, Default)]
pub struct ModeMonitor {
    pub history: Vec<(f64, f64)>,
}

const MONITOR_GROUP: &str = "Phasma/KelvinHelmholtzMode";

impl Physics<DVec2> for ModeMonitor {
    fn name(&self) -> &'static str {
        "mode monitor"
    }

    fn end_step(&mut self, run: &mut Stage<DVec2>) -> bool {
        self.history.push((run.time, mode_amplitude(run.particles)));
        false
    }

    fn diagnostics(&self, d: &mut Diagnostics, p: &Particles<DVec2>, _others: &Others<DVec2>) {
        d.columns.push(Column {
            name: "mode_amplitude",
            value: mode_amplitude(p),
        });
    }

    fn save(&self) -> Option<Record> {
        let mut r = Record::new("mode monitor", MONITOR_GROUP);
        r.put_reals("History", self.history.iter().flat_map(|&(t, a)| [t, a]));
        Some(r)
    }

    fn load(&mut self, record: Option<&Record>) -> Result<(), String> {
        self.history = match record.and_then(|r| r.rows("History").map(|n| (r, n))) {
            Some((r, n)) => r
                .reals("History", 1, n)?
                .chunks_exact(2)
                .map(|c| (c[0], c[1]))
                .collect(),
            None => Vec::new(),
        };
        Ok(())
    }
}

/// The amplitude of the seeded mode (McNally, Lyra & Passy 2012, eqs. 10–13): the sine and cosine
/// projections of vy onto sin/cos(4πx), weighted by exp(−4π |y − y_interface|) around the nearer
/// interface, with particle volumes m/ρ as quadrature weights.
pub fn mode_amplitude(p: &Particles<DVec2>) -> f64 {
    let k = 4.0 * PI;
    let (mut s, mut c, mut d) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        let (x, y) = (p.x[i].x, p.x[i].y);
        let vol = p.m[i] / p.rho[i];
        let dist = if y < 0.5 {
            (y - 0.25).abs()
        } else {
            (1.0 - y - 0.25).abs()
        };
        let w = (-k * dist).exp() * vol;
        s += p.v[i].y * (k * x).sin() * w;
        c += p.v[i].y * (k * x).cos() * w;
        d += w;
    }
    2.0 * ((s / d).powi(2) + (c / d).powi(2)).sqrt()
}

impl crate::scenes::Scene for KelvinHelmholtz {
    fn name(&self) -> &'static str {
        "kelvin-helmholtz"
    }
    fn size(&self) -> (f64, String) {
        // n² in the light half, twice that in the dense one.
        (
            1.5 * (self.n as f64).powi(2),
            format!("setup.n = {}", self.n),
        )
    }
    fn dimension(&self) -> usize {
        2
    }
    fn visit_setup(&mut self, v: &mut Visitor) {
        let mut dim = 2;
        v.count("dimension", &mut dim, 2, 2, "2 only");
        v.count(
            "n",
            &mut self.n,
            16,
            20_000,
            "particles per side of the unit box",
        );
    }
    crate::scenes::scene_physics!();

    fn default_renders(&self) -> Vec<RenderSpec> {
        let mut density = RenderSpec::column("density");
        density.colour_map = "viridis".into();
        density.extent = Some([0.0, 1.0, 0.0, 1.0]);
        density.limits = Some([0.9, 2.1]);
        vec![density]
    }

    fn default_cadence(&self) -> (f64, f64) {
        (self.t_end / 4.0, self.t_end / 50.0)
    }

    fn errors(&self, sim: &AnySimulation) -> Vec<(String, f64)> {
        match sim {
            AnySimulation::Two(s) => {
                let theory = self.linear_growth_rate();
                let mut e = vec![
                    ("mode_amplitude".into(), mode_amplitude(&s.particles)),
                    ("growth_rate_linear_theory".into(), theory),
                ];
                let history = s.module::<ModeMonitor>().map_or(&[][..], |m| &m.history);
                // Null (NaN) where the mode never grew for a window's length (too coarse, or
                // too short a run).
                let fit = growth_fit(history).unwrap_or(GrowthFit {
                    rate: f64::NAN,
                    window_start: f64::NAN,
                    saturation_amplitude: f64::NAN,
                    saturation_time: f64::NAN,
                });
                e.extend([
                    ("growth_rate_measured".into(), fit.rate),
                    ("growth_rate_measured_over_theory".into(), fit.rate / theory),
                    ("growth_fit_window_start".into(), fit.window_start),
                    ("saturation_amplitude".into(), fit.saturation_amplitude),
                    ("saturation_time".into(), fit.saturation_time),
                ]);
                e
            }
            _ => Vec::new(),
        }
    }
}
