//! Criterion benches: one right-hand side (at a repeated and at a new time) and its dual-number
//! Jacobian, without and with a surface (friction by position), and for 3 to 12 limbs; 10-cycle
//! runs with each method (eps 1e-4 and 1e-6), a batch of 100 rk45 runs (eps 1e-4); a BDF run
//! with 0 to 18 forward sensitivities.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use tripedal::dynamics::Dynamics;
use tripedal::fixtures;
use tripedal::params::{Gait, Limbs, Robot};
use tripedal::sensitivity::Parameter;
use tripedal::simulate::{simulate, simulate_batch};
use tripedal::solver::{Method, SolverOptions};
use tripedal::surface::{Surface, SurfaceKind};

fn tight() -> SolverOptions {
    tight_with(Method::Rk45)
}

fn tight_with(method: Method) -> SolverOptions {
    SolverOptions {
        method,
        rtol: 1e-8,
        atol: 1e-10,
        ..Default::default()
    }
}

fn rhs(c: &mut Criterion) {
    let p = fixtures::omnidirectional(10.0, 10);
    let d = Dynamics::new(&p.robot, &p.gait, None);
    let z = [0.01, -0.02, 0.003, 0.001, 0.3, 0.05];
    // At one time the limb frame comes from the cache (as in a step's Newton iterations).
    c.bench_function("rhs_same_time", |b| {
        b.iter(|| d.derivative(black_box(0.37), black_box(&z)))
    });
    let mut t = 0.0;
    c.bench_function("rhs_new_time", |b| {
        b.iter(|| {
            t += 1e-6;
            d.derivative(black_box(t), black_box(&z))
        })
    });
    c.bench_function("jacobian", |b| {
        b.iter(|| d.jacobian(black_box(0.37), black_box(&z)))
    });
    // The paper's two materials either side of a line through the robot, and a 64 x 64 grid.
    let boundary = Surface::new(SurfaceKind::Boundary {
        point: [0.01, 0.0],
        normal: [1.0, 0.0],
        mu_before: 0.33,
        mu_after: 0.88,
        width: 0.01,
    });
    let grid = Surface::new(SurfaceKind::Grid {
        mu: (0..64 * 64)
            .map(|k| 0.3 + 0.5 * ((k % 7) as f64 / 7.0))
            .collect(),
        nx: 64,
        ny: 64,
        extent: [-0.5, 0.5, -0.5, 0.5],
    });
    // The cost per limb: symmetric robots of n limbs, a gait of n uneven amplitudes.
    for n in [3, 4, 5, 6, 8, 12] {
        let robot = Robot::symmetric(n);
        let gait = Gait::new(
            Limbs::from_fn(n, |i| (30.0 - 11.0 * i as f64).to_radians()),
            1.0,
        );
        let d = Dynamics::new(&robot, &gait, None);
        c.bench_function(&format!("limbs_{n}_rhs_same_time"), |b| {
            b.iter(|| d.derivative(black_box(0.37), black_box(&z)))
        });
        c.bench_function(&format!("limbs_{n}_jacobian"), |b| {
            b.iter(|| d.jacobian(black_box(0.37), black_box(&z)))
        });
    }
    for (name, surface) in [("boundary", &boundary), ("grid", &grid)] {
        let d = Dynamics::new(&p.robot, &p.gait, None).with_surface(Some(surface));
        c.bench_function(&format!("rhs_same_time_{name}"), |b| {
            b.iter(|| d.derivative(black_box(0.37), black_box(&z)))
        });
        c.bench_function(&format!("jacobian_{name}"), |b| {
            b.iter(|| d.jacobian(black_box(0.37), black_box(&z)))
        });
    }
}

fn ten_cycles(c: &mut Criterion) {
    let mut p = fixtures::omnidirectional(10.0, 10);
    p.t_eval = Some(fixtures::cycle_times(10, 1.0));
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    g.bench_function("rk45_10_cycles", |b| {
        b.iter(|| simulate(black_box(&p), &tight()).unwrap())
    });
    for eps in [1e-4, 1e-6] {
        let mut p = fixtures::omnidirectional_eps(10.0, eps, 10);
        p.t_eval = Some(fixtures::cycle_times(10, 1.0));
        for m in [Method::Rodas5P, Method::Bdf, Method::Auto] {
            g.bench_function(format!("{}_10_cycles_eps_{eps:e}", m.name()), |b| {
                b.iter(|| simulate(black_box(&p), &tight_with(m)).unwrap())
            });
        }
    }
    g.finish();
}

fn batch(c: &mut Criterion) {
    let problems: Vec<_> = (0..100)
        .map(|k| {
            // eps 1e-4: at the default 1e-6 an explicit method needs minutes per batch
            let mut p = fixtures::omnidirectional_eps((k % 31) as f64, 1e-4, 2);
            p.t_eval = Some(fixtures::cycle_times(2, 1.0));
            p
        })
        .collect();
    let opts = SolverOptions {
        method: Method::Rk45,
        ..Default::default()
    };
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    g.bench_function("rk45_batch_100x2_cycles_eps_1e-4", |b| {
        b.iter(|| simulate_batch(black_box(&problems), &opts, None).unwrap())
    });
    g.finish();
}

/// A 10-cycle BDF run (eps 1e-6, default tolerances) plain and with k sensitivities: the cost
/// of k sensitivities against k + 1 plain runs.
fn sensitivities(c: &mut Criterion) {
    let mut p = fixtures::omnidirectional_eps(10.0, 1e-6, 10);
    p.t_eval = Some(fixtures::cycle_times(10, 1.0));
    p.robot.com_offset = [0.002, -0.001];
    let options = SolverOptions {
        method: Method::Bdf,
        ..Default::default()
    };
    let mut g = c.benchmark_group("sensitivities");
    g.sample_size(10);
    for k in [0, 1, 3, 9, 18] {
        let mut q = p.clone();
        q.sensitivities.parameters = fixtures::THREE_LIMB_PARAMETERS[..k]
            .iter()
            .map(|n| Parameter::from_name(n).unwrap())
            .collect();
        g.bench_function(format!("bdf_10_cycles_k_{k}"), |b| {
            b.iter(|| simulate(black_box(&q), &options).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, rhs, ten_cycles, batch, sensitivities);
criterion_main!(benches);
