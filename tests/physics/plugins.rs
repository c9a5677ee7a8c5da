//! The plug-in interface: modules run in the order of their ranks, whatever order a scene adds
//! them in (so that the sums they add to are formed alike), and a run holds one module of a type.

use glam::DVec3;
use phasma::boundary::Domain;
use phasma::eos::Eos;
use phasma::external::{ExternalForces, ExternalRun};
use phasma::hydro::HydroOptions;
use phasma::integrate::Simulation;
use phasma::particles::Particles;
use phasma::sinks::{Sink, SinkOptions, SinkRun};
use phasma_render::Kernel;

/// A ring of gas around a central mass, a planet sink outside it: the gas feels its pressure,
/// the mass and the planet, so each particle's acceleration is a sum of three parts.
fn ring(external_first: bool) -> Simulation<DVec3> {
    ring_with(external_first, true)
}

fn ring_with(external_first: bool, planet: bool) -> Simulation<DVec3> {
    let n = 96;
    let x: Vec<DVec3> = (0..n)
        .map(|i| {
            let phi = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let r = 1.0 + 0.02 * ((7 * i) % 5) as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), 0.01 * ((3 * i) % 4) as f64)
        })
        .collect();
    let mut p = Particles::new(x.clone(), vec![1e-6; n], vec![0.15; n]);
    p.v = x
        .iter()
        .map(|x| DVec3::new(-x.y, x.x, 0.0) / x.length().powf(1.5))
        .collect();
    let mut sim = Simulation::new(
        p,
        Domain::open(),
        HydroOptions::new(Kernel::CubicM4),
        Eos::Isothermal { cs: 0.05 },
    )
    .unwrap();
    let star = || {
        Box::new(ExternalRun::new(ExternalForces {
            gm: 1.0,
            ..ExternalForces::default()
        }))
    };
    let with_planet = planet;
    let planet = || {
        let a: f64 = 2.0;
        let sink = Sink::new(
            1e-3,
            DVec3::new(a, 0.0, 0.0),
            DVec3::new(0.0, a.powf(-0.5), 0.0),
            0.0,
            0.1,
        );
        Box::new(SinkRun::new(vec![sink], SinkOptions::default()))
    };
    if !with_planet {
        sim.add_physics(star()).unwrap();
    } else if external_first {
        sim.add_physics(star()).unwrap();
        sim.add_physics(planet()).unwrap();
    } else {
        sim.add_physics(planet()).unwrap();
        sim.add_physics(star()).unwrap();
    }
    sim
}

#[test]
fn modules_run_in_rank_order_whatever_order_a_scene_adds_them_in() {
    let (mut a, mut b) = (ring(true), ring(false));
    for _ in 0..40 {
        a.step(f64::INFINITY);
        b.step(f64::INFINITY);
    }
    assert!(a.steps == 40 && a.time > 0.0);
    let differ = differing(&a, &b);
    assert_eq!(
        differ,
        0,
        "{differ} of {} particles differ",
        a.particles.len()
    );
    assert_eq!(a.sinks().unwrap().list, b.sinks().unwrap().list);
    assert_eq!(a.history, b.history);
}

#[test]
fn a_second_module_of_a_type_is_refused_naming_it() {
    let mut sim = ring(true);
    let err = sim
        .add_physics(Box::new(ExternalRun::new(ExternalForces::default())))
        .unwrap_err();
    assert!(err.contains("already has external forces"), "{err}");
    // Nor after the first step, whatever it is.
    sim.step(f64::INFINITY);
    let err = sim
        .add_physics(Box::new(SinkRun::new(
            vec![Sink::new(1.0, DVec3::X, DVec3::ZERO, 0.0, 0.0)],
            SinkOptions::default(),
        )))
        .unwrap_err();
    assert!(err.contains("before the first step"), "{err}");
}

/// Particles whose positions or velocities differ between two runs.
fn differing(a: &Simulation<DVec3>, b: &Simulation<DVec3>) -> usize {
    let (pa, pb) = (&a.particles, &b.particles);
    (0..pa.len())
        .filter(|&i| pa.x[i] != pb.x[i] || pa.v[i] != pb.v[i])
        .count()
}

#[test]
fn each_module_restores_its_own_record_and_a_restart_refuses_records_that_do_not_match() {
    let mut a = ring(true);
    for _ in 0..5 {
        a.step(f64::INFINITY);
    }
    let state = a.step_state();
    let (sinks, star) = (state.record("sinks"), state.record("external forces"));
    assert!(sinks.is_some_and(|r| r.group == "PartType3") && star.is_some());
    // A scene without the planet cannot take the stored sinks; a stored state without the
    // sinks' record cannot restart a scene with them.
    let err = ring_with(true, false)
        .restore(a.particles.clone(), state.clone())
        .unwrap_err();
    assert!(
        err.contains("the stored state has sinks but the scene has none"),
        "{err}"
    );
    let mut bare = state.clone();
    bare.records.retain(|r| r.module != "sinks");
    let err = ring(true).restore(a.particles.clone(), bare).unwrap_err();
    assert!(
        err.contains("the scene has sinks, which the stored state lacks"),
        "{err}"
    );
    // With both, the restarted run goes on exactly as the original (added in the other order).
    let mut b = ring(false);
    b.restore(a.particles.clone(), state).unwrap();
    assert_eq!(b.sinks().unwrap(), a.sinks().unwrap());
    for _ in 0..5 {
        a.step(f64::INFINITY);
        b.step(f64::INFINITY);
    }
    assert_eq!(differing(&a, &b), 0);
    assert_eq!(a.sinks().unwrap().list, b.sinks().unwrap().list);
}

/// A module of the test's own: an array of two values per particle (its set-up index, twice
/// it), a column of their sum, and a time series of its own.
struct Tracer {
    array: Option<phasma::particles::ArrayId>,
    width: usize,
}

impl Tracer {
    fn new(width: usize) -> Box<Tracer> {
        Box::new(Tracer { array: None, width })
    }
}

impl phasma::physics::Physics<DVec3> for Tracer {
    fn name(&self) -> &'static str {
        "tracer"
    }

    fn attach(&mut self, run: &mut phasma::physics::Stage<DVec3>) -> Result<(), String> {
        let p = &mut *run.particles;
        let id = p.arrays.add("Tracer", self.width, p.len())?;
        let ids = p.id.clone();
        for (row, i) in p.arrays.get_mut(id).chunks_mut(self.width).zip(ids) {
            for (k, v) in row.iter_mut().enumerate() {
                *v = ((k + 1) * i as usize) as f64;
            }
        }
        self.array = Some(id);
        Ok(())
    }

    fn diagnostics(
        &self,
        d: &mut phasma::diagnostics::Diagnostics,
        _p: &Particles<DVec3>,
        _others: &phasma::physics::Others<DVec3>,
    ) {
        d.columns.push(phasma::diagnostics::Column {
            name: "tracer_columns",
            value: self.width as f64,
        });
    }

    fn series(&self, time: f64) -> Vec<phasma::physics::SeriesRow> {
        vec![phasma::physics::SeriesRow {
            file: "tracer".into(),
            header: "time width",
            row: format!("{time:.10e} {}", self.width),
        }]
    }
}

#[test]
fn a_modules_array_follows_its_particles_through_the_tree_and_a_restart_checks_it() {
    let with_tracer = |width| {
        let mut sim = ring_with(true, false);
        sim.add_physics(Tracer::new(width)).unwrap();
        sim
    };
    let mut a = with_tracer(2);
    for _ in 0..5 {
        a.step(f64::INFINITY);
    }
    // The tree build reordered the particles: each row still holds its own particle's values.
    let p = &a.particles;
    assert!(
        (0..p.len()).any(|i| p.id[i] as usize != i),
        "never reordered"
    );
    let id = p.arrays.find("Tracer").unwrap();
    for i in 0..p.len() {
        let want = [p.id[i] as f64, 2.0 * p.id[i] as f64];
        assert_eq!(p.arrays.row(id, i), &want[..], "particle {i}");
    }
    // The module's column comes after the fixed ones, in the header and in every row.
    let d = a.diagnostics();
    assert!(
        d.header().ends_with("epot tracer_columns"),
        "{}",
        d.header()
    );
    let values = d.row().split_whitespace().count();
    assert_eq!(values, d.header().split_whitespace().count());
    // A restart needs the same arrays with the same widths, whatever their stored order.
    let state = a.step_state();
    let err = ring_with(true, false)
        .restore(a.particles.clone(), state.clone())
        .unwrap_err();
    assert!(
        err.contains("the stored state has the array Tracer but the scene's physics do not use it"),
        "{err}"
    );
    let err = with_tracer(3)
        .restore(a.particles.clone(), state.clone())
        .unwrap_err();
    assert!(
        err.contains("the stored array Tracer has 2 values per particle"),
        "{err}"
    );
    let mut bare = a.particles.clone();
    bare.arrays = Default::default();
    let err = with_tracer(2).restore(bare, state.clone()).unwrap_err();
    assert!(
        err.contains("need the array Tracer, which the stored state lacks"),
        "{err}"
    );
    let mut b = with_tracer(2);
    b.restore(a.particles.clone(), state).unwrap();
    for _ in 0..3 {
        a.step(f64::INFINITY);
        b.step(f64::INFINITY);
    }
    assert_eq!(differing(&a, &b), 0);
    assert_eq!(a.particles.arrays, b.particles.arrays);
}

#[test]
fn a_second_array_of_one_name_is_refused() {
    let mut sim = ring_with(true, false);
    sim.add_physics(Tracer::new(1)).unwrap();
    let err = sim.add_physics(Box::new(TracerTwin)).unwrap_err();
    assert!(
        err.contains("two physics modules register the array Tracer"),
        "{err}"
    );
}

/// Another module that wants the name `Tracer`.
struct TracerTwin;

impl phasma::physics::Physics<DVec3> for TracerTwin {
    fn name(&self) -> &'static str {
        "tracer twin"
    }

    fn attach(&mut self, run: &mut phasma::physics::Stage<DVec3>) -> Result<(), String> {
        let n = run.particles.len();
        run.particles.arrays.add("Tracer", 1, n).map(|_| ())
    }
}

#[test]
fn renders_of_a_modules_array_are_checked_against_the_arrays_the_run_has() {
    use phasma::output::render_spec::{Quantity, RenderSpec};
    let mut sim = ring_with(true, false);
    sim.add_physics(Tracer::new(2)).unwrap();
    let spec = |q: &str| RenderSpec::slice("map", Quantity::parse(q).unwrap());
    let check = |q: &str| phasma::output::frames::check_arrays(&[spec(q)], &sim.particles);
    assert!(check("Tracer").is_ok() && check("Tracer[1]").is_ok() && check("density").is_ok());
    let err = check("Tracer[2]").unwrap_err();
    assert!(err.contains("the arrays Tracer (2 components)"), "{err}");
    let err = check("Tracr").unwrap_err();
    assert!(
        err.contains("quantity Tracr is no built-in quantity"),
        "{err}"
    );
    assert!(Quantity::parse("Tracer[x]").is_none() && Quantity::parse("2d").is_none());
    // The frame holds the component asked for, particle by particle.
    sim.initialise();
    let q = Quantity::parse("Tracer[1]").unwrap();
    let frame = phasma::output::frames::FrameData::capture(&sim, &[q]);
    let values = frame.quantity(q).unwrap();
    let p = &sim.particles;
    for (k, v) in values.iter().enumerate() {
        assert_eq!(*v, 2.0 * p.id[k] as f64);
    }
}

/// Sums of the density pass's module terms: Σ m W (the density again) and Σ m F x_ij/r (zero on
/// a symmetric lattice), stored per particle.
struct KernelSums {
    rho: Vec<std::sync::atomic::AtomicU64>,
    gradient: Vec<std::sync::atomic::AtomicU64>,
}

impl phasma::hydro::terms::DensityTerms for KernelSums {
    type Sums = (f64, DVec3);

    fn add<V: phasma::dim::Vector>(
        &self,
        sums: &mut Self::Sums,
        pair: &phasma::hydro::terms::DensityPair<V>,
    ) {
        sums.0 += pair.m * pair.w;
        if pair.r > 0.0 {
            sums.1 += pair.dx.to_dvec3() * (pair.m * pair.f / pair.r);
        }
    }

    unsafe fn finish(&self, sums: &Self::Sums, i: usize, _h: f64, _rho: f64, _omega: f64) {
        use std::sync::atomic::Ordering::Relaxed;
        self.rho[i].store(sums.0.to_bits(), Relaxed);
        self.gradient[i].store(sums.1.length().to_bits(), Relaxed);
    }
}

#[test]
fn a_modules_density_terms_see_every_neighbour_with_the_kernel_at_the_converged_h() {
    use phasma::hydro::density::{self, DensityScratch};
    use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
    let n = 10;
    let dx = 1.0 / n as f64;
    let x = phasma::lattice::cubic(DVec3::splat(0.5 * dx), [n; 3], dx);
    let count = x.len();
    let m = 1.0 / count as f64;
    let mut p = Particles::new(x, vec![m; count], vec![1.2 * dx; count]);
    let domain = Domain::periodic(DVec3::ZERO, DVec3::ONE);
    let mut tree = phasma::tree::Tree::new(8);
    let order = tree.build(&p.x).to_vec();
    p.permute(&order, &mut Default::default());
    tree.refit_hmax(&p.h);
    let mut scratch = phasma::parallel::PerThread::<DensityScratch<DVec3>>::new();
    scratch.ensure();
    let terms = KernelSums {
        rho: (0..count).map(|_| AtomicU64::new(0)).collect(),
        gradient: (0..count).map(|_| AtomicU64::new(0)).collect(),
    };
    let tolerance = 1e-8;
    density::compute::<DVec3, phasma_render::CubicM4, false, _>(
        &mut p, &tree, &domain, 1.2, tolerance, &scratch, None, false, &terms,
    );
    for i in 0..count {
        let rho = f64::from_bits(terms.rho[i].load(Relaxed));
        let gradient = f64::from_bits(terms.gradient[i].load(Relaxed));
        // ρ = m (hfact/h)^d is the kernel sum at the converged h, to the h tolerance; and on a
        // uniform lattice the kernel gradient sums to zero.
        assert!(
            (rho / p.rho[i] - 1.0).abs() < 1e-6,
            "particle {i}: {rho} vs {}",
            p.rho[i]
        );
        assert!(
            gradient < 1e-9 * p.rho[i] / p.h[i],
            "particle {i}: |Σ m ∇W| = {gradient}"
        );
        assert!(
            (p.rho[i] - 1.0).abs() < 1e-3,
            "particle {i}: ρ = {}",
            p.rho[i]
        );
    }
}
