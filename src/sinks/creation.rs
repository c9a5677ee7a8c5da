//! Sinks born from the gas (Bate, Bonnell & Price 1995; PHANTOM's `ptmass_create`).
//!
//! A gas particle becomes a sink when, at its neighbourhood — every particle within the new
//! sinks' accretion radius h_acc of it, itself included —
//! 1. its density exceeds `rho_crit`, and no sink lies within `min_separation` (2 h_acc by
//!    default) or its own accretion radius of it;
//! 2. its kernel lies inside the neighbourhood (2h < h_acc);
//! 3. the gas converges there (∇·v < 0);
//! 4. it sits at the neighbourhood's minimum of the gravitational potential;
//! 5. the neighbourhood is held by its own gravity: thermal over gravitational energy α ≤
//!    `alpha_max` (½), α + β ≤ `alpha_beta_max` (1) with β the rotational over gravitational
//!    energy, and kinetic + thermal + gravitational < 0 (all about its centre of mass).
//!
//! The neighbourhood then becomes one sink at its centre of mass with its mass and momentum,
//! and the angular momentum of its motion about that centre as the sink's spin: mass, momentum
//! and angular momentum are kept exactly. The neighbourhood's internal energy (its kinetic
//! energy about the centre, its thermal energy and its own gravitational binding) leaves the
//! gas and is kept with the energy mergers dissipate. Candidates are taken densest first; a
//! newer sink's accretion radius excludes the candidates inside it.

use super::{CreationOptions, Sink};
use crate::dim::Vector;
use crate::eos::Eos;
use crate::gravity::softening::Softening;
use crate::particles::Particles;
use glam::DVec3;
use std::collections::HashMap;

/// Why a candidate did not become a sink.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refusal {
    /// Within `min_separation` of an existing sink, or inside its accretion radius.
    InsideSink,
    /// 2h ≥ h_acc: its kernel reaches beyond the neighbourhood.
    Wide,
    /// ∇·v ≥ 0.
    NotConverging,
    /// A neighbour has a lower potential.
    NotPotentialMinimum,
    /// α > alpha_max (α given).
    Hot(f64),
    /// α + β > alpha_beta_max (α + β given).
    Spinning(f64),
    /// Kinetic + thermal + gravitational ≥ 0.
    Unbound,
}

/// A neighbourhood's energies about its centre of mass (per unit of nothing: code energy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energies {
    pub kinetic: f64,
    pub rotational: f64,
    pub thermal: f64,
    /// Its own gravitational binding (negative): the kernel-softened pairs summed.
    pub gravitational: f64,
}

/// What the test reads besides the particles.
pub struct Context<'a, V: Vector> {
    pub options: &'a CreationOptions,
    /// The sinks there already are.
    pub sinks: &'a [Sink],
    /// Each particle's gravitational potential per unit mass (self-gravity and the fields).
    pub potential: &'a [f64],
    pub softening: &'a Softening,
    pub g: f64,
    pub eos: &'a Eos,
    /// Each particle's velocity now (the half-step velocity predicted by its acceleration).
    pub velocity: &'a dyn Fn(&Particles<V>, usize) -> DVec3,
    /// The free gas in cells of side h_acc.
    pub cells: &'a Cells,
}

/// The free gas binned in cubic cells of side h_acc, so that a neighbourhood is looked for in
/// the 27 cells around its centre (built once per step, and only when some particle is above
/// the threshold).
pub struct Cells {
    side: f64,
    bins: HashMap<[i64; 3], Vec<usize>>,
}

impl Cells {
    pub fn new<V: Vector>(p: &Particles<V>, side: f64) -> Cells {
        let mut bins: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for j in (0..p.len()).filter(|&j| !p.is_fixed(j) && !p.is_dust(j)) {
            bins.entry(Self::cell(p.x[j].to_dvec3(), side))
                .or_default()
                .push(j);
        }
        Cells { side, bins }
    }

    fn cell(x: DVec3, side: f64) -> [i64; 3] {
        (x / side).floor().as_i64vec3().to_array()
    }

    /// The free gas within `radius` (at most the cells' side) of particle `i`, not `taken`: it
    /// first, then the others in index order.
    pub fn neighbourhood<V: Vector>(
        &self,
        p: &Particles<V>,
        i: usize,
        radius: f64,
        taken: &[bool],
    ) -> Vec<usize> {
        assert!(radius <= self.side, "a neighbourhood wider than the cells");
        let xi = p.x[i].to_dvec3();
        let [cx, cy, cz] = Self::cell(xi, self.side);
        let r2 = radius * radius;
        let mut others: Vec<usize> = (-1..=1)
            .flat_map(|dx| (-1..=1).flat_map(move |dy| (-1..=1).map(move |dz| (dx, dy, dz))))
            .filter_map(|(dx, dy, dz)| self.bins.get(&[cx + dx, cy + dy, cz + dz]))
            .flatten()
            .copied()
            .filter(|&j| j != i && !taken[j] && (p.x[j].to_dvec3() - xi).length_squared() < r2)
            .collect();
        others.sort_unstable();
        std::iter::once(i).chain(others).collect()
    }
}

/// The centre of mass, its velocity and the total mass of `members`.
fn centre<V: Vector>(
    p: &Particles<V>,
    members: &[usize],
    velocity: impl Fn(usize) -> DVec3,
) -> (DVec3, DVec3, f64) {
    let mass: f64 = members.iter().map(|&j| p.m[j]).sum();
    let x = members
        .iter()
        .map(|&j| p.x[j].to_dvec3() * p.m[j])
        .sum::<DVec3>()
        / mass;
    let v = members.iter().map(|&j| velocity(j) * p.m[j]).sum::<DVec3>() / mass;
    (x, v, mass)
}

/// The energies of `members` about their centre of mass: kinetic ½ m |v − V|², rotational
/// ½ m |(x − X) × (v − V)|²/|x − X|², thermal (m u where u is evolved, else (3/2) m P/ρ), and
/// the pairs' kernel-softened gravity −G m_a m_b ½ (ψ(r/h_a)/h_a + ψ(r/h_b)/h_b).
pub fn energies<V: Vector>(p: &Particles<V>, members: &[usize], c: &Context<V>) -> Energies {
    let velocity = |j: usize| (c.velocity)(p, j);
    let (x0, v0, _) = centre(p, members, velocity);
    let (mut kinetic, mut rotational, mut thermal, mut gravitational) = (0.0, 0.0, 0.0, 0.0);
    for (n, &a) in members.iter().enumerate() {
        let (dx, dv) = (p.x[a].to_dvec3() - x0, velocity(a) - v0);
        kinetic += 0.5 * p.m[a] * dv.length_squared();
        let r2 = dx.length_squared();
        if r2 > 0.0 {
            rotational += 0.5 * p.m[a] * dx.cross(dv).length_squared() / r2;
        }
        thermal += p.m[a]
            * match (c.eos.evolves_energy(), p.u.as_deref()) {
                (true, Some(u)) => u[a],
                _ => 1.5 * p.p[a] / p.rho[a],
            };
        let xa = p.x[a].to_dvec3();
        for &b in &members[n + 1..] {
            let r = (xa - p.x[b].to_dvec3()).length();
            let psi = |h: f64| c.softening.mass_and_potential(r / h).1 / h;
            gravitational -= c.g * p.m[a] * p.m[b] * 0.5 * (psi(p.h[a]) + psi(p.h[b]));
        }
    }
    Energies {
        kinetic,
        rotational,
        thermal,
        gravitational,
    }
}

/// Tests particle `i` (above `rho_crit`): its neighbourhood (it first) if it may become a sink.
pub fn test<V: Vector>(
    p: &Particles<V>,
    i: usize,
    taken: &[bool],
    c: &Context<V>,
) -> Result<Vec<usize>, Refusal> {
    let h_acc = c.options.accretion_radius;
    let xi = p.x[i].to_dvec3();
    let apart = c.options.separation();
    if c.sinks
        .iter()
        .any(|s| (xi - s.x).length_squared() < s.accretion_radius.max(apart).powi(2))
    {
        return Err(Refusal::InsideSink);
    }
    if 2.0 * p.h[i] >= h_acc {
        return Err(Refusal::Wide);
    }
    if p.divv[i] >= 0.0 {
        return Err(Refusal::NotConverging);
    }
    let members = c.cells.neighbourhood(p, i, h_acc, taken);
    if members[1..]
        .iter()
        .any(|&j| c.potential[j] < c.potential[i])
    {
        return Err(Refusal::NotPotentialMinimum);
    }
    let e = energies(p, &members, c);
    let binding = -e.gravitational;
    let alpha = e.thermal / binding;
    if alpha.is_nan() || alpha > c.options.alpha_max {
        return Err(Refusal::Hot(alpha));
    }
    let alpha_beta = alpha + e.rotational / binding;
    if alpha_beta.is_nan() || alpha_beta > c.options.alpha_beta_max {
        return Err(Refusal::Spinning(alpha_beta));
    }
    if e.kinetic + e.thermal + e.gravitational >= 0.0 {
        return Err(Refusal::Unbound);
    }
    Ok(members)
}

/// The sink `members` become: their mass at their centre of mass, with their momentum and, as
/// spin, the angular momentum of their motion about that centre (velocities `p.v`, the ones the
/// integrator carries, so that momentum is kept exactly). Also returns their mass-weighted
/// acceleration, the sink's until the next force evaluation.
pub fn form<V: Vector>(
    p: &Particles<V>,
    members: &[usize],
    accretion_radius: f64,
    time: f64,
) -> (Sink, DVec3) {
    let (x, v, mass) = centre(p, members, |j| p.v[j].to_dvec3());
    let spin = members
        .iter()
        .map(|&j| (p.x[j].to_dvec3() - x).cross(p.v[j].to_dvec3() - v) * p.m[j])
        .sum();
    let a = members
        .iter()
        .map(|&j| p.a[j].to_dvec3() * p.m[j])
        .sum::<DVec3>()
        / mass;
    let dust: f64 = members.iter().map(|&j| p.m[j] * p.dust_fraction(j)).sum();
    let sink = Sink {
        spin,
        accreted_mass: mass,
        accreted_dust_mass: dust,
        accreted_count: members.len() as u64,
        formed_at: Some(time),
        ..Sink::new(mass, x, v, accretion_radius, 0.0)
    };
    (sink, a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::plummer::Uniform;
    use phasma_render::CubicM4;

    /// A cloud of particles in random motion: the sink it forms has its mass, momentum and
    /// angular momentum (orbital plus spin) to round-off.
    #[test]
    fn a_sink_formed_from_gas_keeps_its_mass_momentum_and_angular_momentum() {
        let n = 40;
        let mut u = Uniform(7);
        let mut r = || u.sample() - 0.5;
        let x: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(r(), r(), r()) + DVec3::new(3.0, -1.0, 2.0))
            .collect();
        let m = (0..n).map(|_| 1.0 + 0.5 * r()).collect();
        let mut p = Particles::new(x, m, vec![0.1; n]);
        p.v = (0..n)
            .map(|_| DVec3::new(r(), r(), r()) + DVec3::new(0.3, 0.0, -0.2))
            .collect();
        let members: Vec<usize> = (0..n).collect();
        let (sink, _) = form(&p, &members, 0.5, 1.0);
        let mass: f64 = p.m.iter().sum();
        let momentum: DVec3 = (0..n).map(|j| p.v[j] * p.m[j]).sum();
        let angular: DVec3 = (0..n).map(|j| p.x[j].cross(p.v[j]) * p.m[j]).sum();
        assert!((sink.m - mass).abs() < 1e-14 * mass);
        assert!((sink.v * sink.m - momentum).length() < 1e-14 * momentum.length());
        let l = sink.x.cross(sink.v) * sink.m + sink.spin;
        assert!(
            (l - angular).length() < 1e-13 * angular.length(),
            "{l} {angular}"
        );
        assert!(sink.spin.length() > 1e-3 * angular.length());
    }

    /// A cold cloud at rest is bound; the same cloud hot or spinning fast is not.
    #[test]
    fn the_energy_criteria_refuse_hot_and_spinning_clouds() {
        let side = 5;
        let mut x = vec![];
        for i in 0..side {
            for j in 0..side {
                for k in 0..side {
                    x.push(DVec3::new(i as f64, j as f64, k as f64) * 0.1 - DVec3::splat(0.2));
                }
            }
        }
        let n = x.len();
        // The centre first, so that it is the potential minimum.
        let centre = x.iter().position(|x| x.length() < 1e-12).unwrap();
        x.swap(0, centre);
        let mut p = Particles::new(x, vec![1.0 / n as f64; n], vec![0.1; n]);
        p.rho = vec![1.0; n];
        p.divv = vec![-1.0; n];
        let potential: Vec<f64> = p.x.iter().map(|x| x.length_squared() - 1.0).collect();
        let softening = Softening::of::<CubicM4>();
        let options = CreationOptions {
            create: true,
            rho_crit: 0.5,
            accretion_radius: 0.5,
            ..CreationOptions::default()
        };
        let still = |_: &Particles<DVec3>, _: usize| DVec3::ZERO;
        let test_with =
            |p: &Particles<DVec3>,
             cs: f64,
             velocity: &dyn Fn(&Particles<DVec3>, usize) -> DVec3| {
                let mut p = p.clone();
                p.p = vec![cs * cs; n];
                let eos = Eos::Isothermal { cs };
                let cells = Cells::new(&p, options.accretion_radius);
                let c = Context {
                    options: &options,
                    sinks: &[],
                    potential: &potential,
                    softening: &softening,
                    g: 1.0,
                    eos: &eos,
                    velocity,
                    cells: &cells,
                };
                test(&p, 0, &vec![false; n], &c)
            };
        assert!(test_with(&p, 0.01, &still).is_ok());
        assert!(matches!(test_with(&p, 1.0, &still), Err(Refusal::Hot(_))));
        let spin = |p: &Particles<DVec3>, j: usize| DVec3::Z.cross(p.x[j]) * 10.0;
        assert!(matches!(
            test_with(&p, 0.01, &spin),
            Err(Refusal::Spinning(_))
        ));
        // Not converging.
        let mut q = p.clone();
        q.divv[0] = 0.5;
        assert_eq!(test_with(&q, 0.01, &still), Err(Refusal::NotConverging));
        // Inside an existing sink.
        let eos = Eos::Isothermal { cs: 0.01 };
        let sinks = [Sink::new(1.0, DVec3::ZERO, DVec3::ZERO, 0.3, 0.0)];
        let cells = Cells::new(&p, options.accretion_radius);
        let c = Context {
            options: &options,
            sinks: &sinks,
            potential: &potential,
            softening: &softening,
            g: 1.0,
            eos: &eos,
            velocity: &still,
            cells: &cells,
        };
        assert_eq!(test(&p, 0, &vec![false; n], &c), Err(Refusal::InsideSink));
        // Not the potential minimum: a neighbour lies deeper.
        let mut deeper = potential.clone();
        deeper[7] = potential[0] - 1.0;
        let c = Context {
            sinks: &[],
            potential: &deeper,
            ..c
        };
        assert_eq!(
            test(&p, 0, &vec![false; n], &c),
            Err(Refusal::NotPotentialMinimum)
        );
    }

    /// The cells find the same neighbourhoods as a scan over every particle, taken ones left
    /// out, for particles anywhere (negative coordinates included).
    #[test]
    fn the_cells_find_what_a_scan_of_every_particle_finds() {
        let n = 3000;
        let mut u = Uniform(11);
        let x: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(u.sample(), u.sample(), u.sample()) - DVec3::splat(0.5))
            .collect();
        let p = Particles::new(x, vec![1.0; n], vec![0.01; n]);
        let radius = 0.07;
        let cells = Cells::new(&p, radius);
        let taken: Vec<bool> = (0..n).map(|k| k % 7 == 3).collect();
        let mut found = 0;
        for i in (0..n).step_by(37) {
            let got = cells.neighbourhood(&p, i, radius, &taken);
            let want: Vec<usize> = std::iter::once(i)
                .chain((0..n).filter(|&j| {
                    j != i && !taken[j] && (p.x[j] - p.x[i]).length_squared() < radius * radius
                }))
                .collect();
            assert_eq!(got, want, "particle {i}");
            found += got.len();
        }
        assert!(found > 2 * (n / 37), "{found}");
    }
}
