//! Criterion benches: one right-hand side, one 10-cycle run, a batch of 100 runs.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use tripedal::fixtures;
use tripedal::model::Dynamics;
use tripedal::ode::SolverOptions;
use tripedal::simulate::{simulate, simulate_batch};

fn tight() -> SolverOptions {
    SolverOptions {
        rtol: 1e-8,
        atol: 1e-10,
        ..Default::default()
    }
}

fn rhs(c: &mut Criterion) {
    let p = fixtures::omnidirectional(10.0, 10);
    let d = Dynamics {
        robot: &p.robot,
        gait: &p.gait,
        wind: None,
    };
    let z = [0.01, -0.02, 0.003, 0.001, 0.3, 0.05];
    c.bench_function("rhs", |b| {
        b.iter(|| d.derivative(black_box(0.37), black_box(&z)))
    });
}

fn ten_cycles(c: &mut Criterion) {
    let mut p = fixtures::omnidirectional(10.0, 10);
    p.t_eval = Some(fixtures::cycle_times(10, 1.0));
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    g.bench_function("rk45_10_cycles", |b| {
        b.iter(|| simulate(black_box(&p), &tight()).unwrap())
    });
    g.finish();
}

fn batch(c: &mut Criterion) {
    let problems: Vec<_> = (0..100)
        .map(|k| {
            let mut p = fixtures::omnidirectional((k % 31) as f64, 2);
            p.t_eval = Some(fixtures::cycle_times(2, 1.0));
            p
        })
        .collect();
    let opts = SolverOptions::default();
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    g.bench_function("rk45_batch_100x2_cycles", |b| {
        b.iter(|| simulate_batch(black_box(&problems), &opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, rhs, ten_cycles, batch);
criterion_main!(benches);
