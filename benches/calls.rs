//! Repeated calls of the model for instruction counting (`python benches/instruction_counts.py`
//! runs this under valgrind's callgrind, whose counts the machine's load does not move).
//!
//! `calls CASE LIMBS REPEATS`: CASE is `rhs_new_time` (the right-hand side at a new time each
//! call), `rhs_same_time` (at one time: the limb frame from the cache), `jacobian`, or `run`
//! (REPEATS 10-cycle runs of bdf at its defaults with output at every step); LIMBS 3..=12 (a
//! symmetric robot, a gait of uneven amplitudes; three limbs use the omnidirectional fixture of
//! `benches/simulate.rs`). Other arguments (cargo's `--bench`) are ignored.
use std::hint::black_box;
use tripedal::dynamics::Dynamics;
use tripedal::fixtures;
use tripedal::params::{Gait, Limbs, Robot};
use tripedal::simulate::simulate;
use tripedal::solver::SolverOptions;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let Some(case) = args.first() else {
        return;
    };
    let n: usize = args.get(1).map_or(3, |s| s.parse().expect("LIMBS: 3..=12"));
    let repeats: usize = args
        .get(2)
        .map_or(1, |s| s.parse().expect("REPEATS: a count"));
    let mut p = fixtures::omnidirectional(10.0, 10);
    if n != 3 {
        p.robot = Robot::symmetric(n);
        p.gait = Gait::new(
            Limbs::from_fn(n, |i| (30.0 - 5.0 * i as f64).to_radians()),
            1.0,
        );
    }
    let d = Dynamics::new(&p.robot, &p.gait, None);
    let z = [0.01, -0.02, 0.003, 0.001, 0.3, 0.05];
    let mut acc = 0.0;
    let mut steps = 0;
    match case.as_str() {
        "rhs_new_time" => {
            let mut t = 0.0;
            for _ in 0..repeats {
                t += 1e-6;
                acc += d.derivative(black_box(t), black_box(&z))[2];
            }
        }
        "rhs_same_time" => {
            for _ in 0..repeats {
                acc += d.derivative(black_box(0.37), black_box(&z))[2];
            }
        }
        "jacobian" => {
            for _ in 0..repeats {
                acc += d.jacobian(black_box(0.37), black_box(&z)).1[2][2];
            }
        }
        "run" => {
            for _ in 0..repeats {
                let traj = simulate(&p, &SolverOptions::default()).expect("a valid problem");
                acc += traj.state.last().map_or(0.0, |s| s[0]);
                steps += traj.stats.naccept;
            }
        }
        other => panic!("unknown case {other}: rhs_new_time, rhs_same_time, jacobian or run"),
    }
    println!("{acc} {steps}");
}
