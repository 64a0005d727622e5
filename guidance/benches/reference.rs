//! The reference solve of dispersed flights: cold (from the zero control guess, to the
//! minimum-effort fixed point) against warm (from the nominal reference, to the same fixed
//! point), on the same problems, and the generator's own stop for comparison. Run with
//! `cargo bench -p guidance --bench reference`.

use criterion::{Criterion, criterion_group, criterion_main};
use guidance::reference::{
    Reference, ReferenceProblem, generate_reference, solve_reference, solve_reference_warm,
};
use shared_types::scenario::Scenario;
use std::hint::black_box;

/// Reference problems of dispersed flights, as a campaign draws them: initial-state offsets of
/// about two standard deviations of `scenarios/campaigns/dispersed-1000.toml`, and vehicle
/// thrust and specific-impulse changes.
fn problems() -> Vec<ReferenceProblem> {
    let offsets: [fn(&mut Scenario); 6] = [
        |s| s.initial.h_m += 400.0,
        |s| s.initial.v_mps -= 10.0,
        |s| s.initial.gamma_deg += 0.1,
        |s| s.initial.m_kg += 100.0,
        |s| s.vehicle.thrust_n *= 0.95,
        |s| {
            s.initial.h_m -= 200.0;
            s.initial.v_mps += 5.0;
            s.initial.gamma_deg -= 0.05;
            s.initial.chi_deg -= 0.02;
            s.initial.m_kg -= 50.0;
            s.vehicle.isp_s *= 1.01;
        },
    ];
    offsets
        .iter()
        .map(|f| {
            let mut s = Scenario::default();
            f(&mut s);
            ReferenceProblem::from_scenario(&s)
        })
        .collect()
}

fn bench_reference(c: &mut Criterion) {
    let problems = problems();
    let nominal: Reference =
        solve_reference(&ReferenceProblem::from_scenario(&Scenario::default()))
            .expect("the nominal reference");
    let mut group = c.benchmark_group("reference");
    group.sample_size(20);
    group.bench_function("generate", |b| {
        b.iter(|| {
            for p in &problems {
                black_box(generate_reference(p).expect("generate"));
            }
        })
    });
    group.bench_function("cold", |b| {
        b.iter(|| {
            for p in &problems {
                black_box(solve_reference(p).expect("cold"));
            }
        })
    });
    group.bench_function("warm", |b| {
        b.iter(|| {
            for p in &problems {
                black_box(solve_reference_warm(p, &nominal).expect("warm"));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench_reference);
criterion_main!(benches);
