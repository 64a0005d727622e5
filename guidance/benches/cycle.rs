//! One guidance cycle (predict + linearise + solve) in linear and QP mode at N = 10, 20, 40,
//! and the parts alone; one PEG cycle beside them. Run with `cargo bench -p guidance`.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use guidance::bench_case::thrust_loss_case;
use guidance::correction::{NC, SensitivityWorkspace, miss, sensitivity, solve_condensed};
use guidance::driver::mission;
use guidance::linearize::{LinearModel, linearize};
use guidance::peg::{Peg, PegSettings};
use guidance::pmpc::{Measurement, Pmpc};
use guidance::predict::{Prediction, predict};
use guidance::qp::{QpBounds, QpEnds, QpProblem, QpSolverSettings, QpWorkspace};
use guidance::scaling::Scaling;
use guidance::settings::PmpcSettings;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ClockMode, Scenario};
use std::hint::black_box;

/// The benchmarked case (`guidance::bench_case`).
fn setup(n: usize, mode: GuidanceMode) -> (Pmpc, Measurement) {
    thrust_loss_case(n, mode).expect("the benchmark case")
}

fn bench_cycles(c: &mut Criterion) {
    for n in [10usize, 20, 40] {
        for (name, mode) in [("linear", GuidanceMode::Linear), ("qp", GuidanceMode::Qp)] {
            let (pmpc, meas) = setup(n, mode);
            c.bench_function(&format!("cycle/{name}/N{n}"), |b| {
                b.iter_batched(
                    || pmpc.clone(),
                    |mut p| black_box(p.cycle(&meas).expect("cycle")),
                    BatchSize::SmallInput,
                )
            });
        }
    }
}

/// PEG on the same measurement: `cycle/peg/cold/N10` is a first cycle (the passes from the
/// initial guess to convergence), `cycle/peg/N10` a cycle with the memory of one before it
/// on the same state (the passes of a settled cycle, and the node sampling).
fn bench_peg(c: &mut Criterion) {
    let (pmpc, meas) = setup(10, GuidanceMode::Linear);
    let s = Scenario::default();
    let m = mission(&s).expect("the reference");
    let cold = Peg::new(
        PegSettings::from_scenario(&s),
        &m.target,
        pmpc.grid().clone(),
        pmpc.profile().clone(),
    );
    c.bench_function("cycle/peg/cold/N10", |b| {
        b.iter_batched(
            || cold.clone(),
            |mut p| black_box(p.cycle(&meas).expect("cycle")),
            BatchSize::SmallInput,
        )
    });
    let mut warm = cold.clone();
    warm.cycle(&meas).expect("cycle");
    c.bench_function("cycle/peg/N10", |b| {
        b.iter_batched(
            || warm.clone(),
            |mut p| black_box(p.cycle(&meas).expect("cycle")),
            BatchSize::SmallInput,
        )
    });
}

fn bench_parts(c: &mut Criterion) {
    for n in [10usize, 20, 40] {
        let (pmpc, meas) = setup(n, GuidanceMode::Linear);
        let grid = pmpc.grid().clone();
        let model = pmpc.model();
        let profile = pmpc
            .profile()
            .remapped(&grid, meas.t_s, pmpc.profile().tf_s);
        let mut pred = Prediction::with_nodes(n);
        c.bench_function(&format!("part/predict/N{n}"), |b| {
            b.iter(|| {
                predict(&grid, &model, &meas.x, black_box(&profile), &mut pred).expect("predict")
            })
        });
        predict(&grid, &model, &meas.x, &profile, &mut pred).expect("predict");
        let scaling = Scaling::at(pmpc.target());
        let h = 0.5 * (profile.tf_s - profile.t0_s);
        let mut lin = LinearModel::with_nodes(n);
        c.bench_function(&format!("part/linearize/N{n}"), |b| {
            b.iter(|| linearize(&model, black_box(&pred), &scaling, h, &mut lin))
        });
        let mut ws = SensitivityWorkspace::with_nodes(n);
        c.bench_function(&format!("part/sensitivity/N{n}"), |b| {
            b.iter(|| sensitivity(&grid, black_box(&lin), &mut ws).expect("sensitivity"))
        });
        let spec =
            PmpcSettings::from_scenario(&Scenario::default(), ClockMode::Lockstep).correction;
        let (w, z0) = spec.weights(&grid, &profile.u, lin.t_ref_s);
        let d = miss(pmpc.target(), &pred.xf);
        let mut dpsi = [0.0; NC];
        for c in 0..NC {
            dpsi[c] = d[c] / scaling.sx[c];
        }
        c.bench_function(&format!("part/solve_linear/N{n}"), |b| {
            b.iter(|| solve_condensed(&spec, black_box(&ws.g), &w, &z0, &dpsi).expect("solve"))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench_cycles, bench_peg, bench_parts, bench_qp_ratio, bench_qp_ab
}
criterion_main!(benches);

/// The QP cycle against its Clarabel calls alone, measured inside the same cycles: prints
/// medians and the ratio (`cargo bench -p guidance --bench cycle -- qp_ratio`).
fn bench_qp_ratio(c: &mut Criterion) {
    let _ = c;
    for n in [10usize, 20, 40] {
        let (pmpc, meas) = setup(n, GuidanceMode::Qp);
        let mut cycle = Vec::new();
        let mut qp = Vec::new();
        let reps = if n == 40 { 200 } else { 1000 };
        for _ in 0..reps {
            let mut p = pmpc.clone();
            let t = std::time::Instant::now();
            let o = p.cycle(&meas).expect("cycle");
            cycle.push(t.elapsed().as_nanos() as f64 / 1e3);
            qp.push(o.timings.qp_ns as f64 / 1e3);
        }
        let med = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (mc, mq) = (med(&mut cycle), med(&mut qp));
        println!(
            "qp_ratio/N{n}: cycle median {mc:.1} us, Clarabel calls median {mq:.1} us, ratio {:.3}",
            mc / mq
        );
        // Every cycle above starts from a clone of a Pmpc that has not solved yet, so each of
        // its QPs sets up a solver: a guidance in flight reuses them. One QP alone, both ways.
        let (fresh, reused) = qp_alone(&pmpc, &meas, reps);
        println!(
            "qp_ratio/N{n}: one QP median: fresh solver {fresh:.1} us, reused solver {reused:.1} us"
        );
    }
}

/// Medians (us) of one QP of the cycle's problem with a new Clarabel solver per call
/// (a new `QpWorkspace` per call) and with one reused `QpWorkspace`.
fn qp_alone(pmpc: &Pmpc, meas: &Measurement, reps: usize) -> (f64, f64) {
    let grid = pmpc.grid().clone();
    // With the thrust the measurement shows (the setup's 10 % loss), as the cycle estimates.
    let mut model = pmpc.model();
    model.propulsion = pmpc.settings().vehicle.nominal().scaled(0.9);
    let profile = pmpc
        .profile()
        .remapped(&grid, meas.t_s, pmpc.profile().tf_s);
    let n = grid.n;
    let mut pred = Prediction::with_nodes(n);
    predict(&grid, &model, &meas.x, &profile, &mut pred).expect("predict");
    let scaling = Scaling::at(pmpc.target());
    let mut lin = LinearModel::with_nodes(n);
    linearize(
        &model,
        &pred,
        &scaling,
        0.5 * (profile.tf_s - profile.t0_s),
        &mut lin,
    );
    let mut ws = SensitivityWorkspace::with_nodes(n);
    sensitivity(&grid, &lin, &mut ws).expect("sensitivity");
    let spec = pmpc.settings().correction.clone();
    let (w, z0) = spec.weights(&grid, &profile.u, lin.t_ref_s);
    // The thrust loss the cycle sees, as a scaled miss: a real correction.
    let d = miss(pmpc.target(), &pred.xf);
    let dpsi: [f64; NC] = std::array::from_fn(|c| d[c] / scaling.sx[c]);
    let node_t = profile.node_times(&grid);
    let bounds = QpBounds::default();
    let ends = QpEnds::of(&grid, profile.t0_s, profile.tf_s);
    let time = |f: &mut dyn FnMut()| {
        let mut v: Vec<f64> = (0..reps)
            .map(|_| {
                let t = std::time::Instant::now();
                f();
                t.elapsed().as_nanos() as f64 / 1e3
            })
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let problem = QpProblem {
        spec: &spec,
        g_all: &ws.g,
        w: &w,
        z0: &z0,
        dpsi: &dpsi,
        u: &profile.u,
        node_t_s: &node_t,
        t_ref_s: lin.t_ref_s,
        bounds: &bounds,
        ends: Some(&ends),
    };
    let fresh = time(&mut || {
        black_box(QpWorkspace::new().solve(&problem).expect("qp"));
    });
    let mut qp = QpWorkspace::new();
    let reused = time(&mut || {
        black_box(qp.solve(&problem).expect("qp"));
    });
    (fresh, reused)
}

/// The QP solver's options A/B (BENCHMARKS.md, "QP solver settings"): the benchmarked cycle
/// with each variant of [`QpSolverSettings`], the variants interleaved repetition by
/// repetition so that the machine's load falls on all alike. Prints per variant the median
/// cycle, its ratio to the first variant (the baseline: the solver without the options the A/B kept), the median
/// Clarabel iterations per cycle and the largest change of the cycle's predicted misses
/// against the first variant (`cargo bench -p guidance --bench cycle -- qp_ab`).
fn bench_qp_ab(c: &mut Criterion) {
    let _ = c;
    let def = QpSolverSettings::default();
    // The default before the end unknowns (dense end rows).
    let dense_ends = QpSolverSettings {
        end_unknowns: false,
        ..def
    };
    // The baseline: two Clarabel QPs, the dense secondary term,
    // gap 1e-10, ten refinement steps, dense end rows.
    let old = QpSolverSettings {
        tol_gap: 1e-10,
        refine_max_iter: 10,
        ..dense_ends
    };
    let before = QpSolverSettings {
        linear_first: false,
        sparse_secondary: false,
        ..old
    };
    let with = |f: fn(&mut QpSolverSettings)| {
        let mut t = def;
        f(&mut t);
        Some(t)
    };
    let variants: Vec<(&str, Option<QpSolverSettings>)> = vec![
        ("before (two Clarabel QPs)", Some(before)),
        ("linear mode", None),
        (
            "linear step first",
            Some(QpSolverSettings {
                sparse_secondary: false,
                ..old
            }),
        ),
        ("+ sparse secondary", Some(old)),
        (
            "+ tol_gap 1e-8",
            Some(QpSolverSettings {
                refine_max_iter: 10,
                ..dense_ends
            }),
        ),
        ("+ refinement 1 step", Some(dense_ends)),
        ("+ end unknowns (default)", Some(def)),
        ("default, no refinement", with(|t| t.refine_max_iter = 0)),
        (
            "default, refine abstol 1e-12",
            with(|t| t.refine_abstol = 1e-12),
        ),
        ("default, tol_gap 1e-6", with(|t| t.tol_gap = 1e-6)),
        ("default, tol_feas 1e-6", with(|t| t.tol_feas = 1e-6)),
        ("default, no equilibration", with(|t| t.equilibrate = false)),
        ("default, static reg 1e-11", with(|t| t.static_reg = 1e-11)),
    ];
    for n in [10usize, 20, 40] {
        let reps = match n {
            10 => 200,
            20 => 80,
            _ => 25,
        };
        qp_ab_at(n, reps, &variants);
    }
}

/// One N of [`bench_qp_ab`].
fn qp_ab_at(n: usize, reps: usize, variants: &[(&str, Option<QpSolverSettings>)]) {
    let (qp, meas) = setup(n, GuidanceMode::Qp);
    let (lin, _) = setup(n, GuidanceMode::Linear);
    let k = variants.len();
    let mut time = vec![Vec::new(); k];
    let mut iters = vec![Vec::new(); k];
    // Per repetition: predict, linearise + sensitivity, QP calls (ns).
    let mut parts = vec![Vec::new(); k];
    let mut misses = vec![[0.0; NC]; k];
    for _ in 0..reps {
        for (v, (_, tuning)) in variants.iter().enumerate() {
            let mut p = match tuning {
                Some(t) => {
                    let mut p = qp.clone();
                    p.set_qp_solver_settings(*t);
                    p
                }
                None => lin.clone(),
            };
            let t = std::time::Instant::now();
            let o = black_box(p.cycle(&meas).expect("cycle"));
            time[v].push(t.elapsed().as_nanos() as f64 / 1e3);
            iters[v].push(f64::from(o.qp_iterations));
            let t = o.timings;
            parts[v].push([t.predict_ns, t.linearize_ns, t.qp_ns].map(|x| x as f64 / 1e3));
            misses[v] = o.miss_after;
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let base = med(&mut time[0].clone());
    for (v, (name, _)) in variants.iter().enumerate() {
        let m = med(&mut time[v]);
        let it = med(&mut iters[v]);
        let dmiss = (0..NC)
            .map(|c| (misses[v][c] - misses[0][c]).abs() / misses[0][c].abs().max(1e-9))
            .fold(0.0, f64::max);
        let part = |i: usize| med(&mut parts[v].iter().map(|p| p[i]).collect());
        let (pr, li, qp) = (part(0), part(1), part(2));
        let per_it = if it > 0.0 { qp / it } else { 0.0 };
        println!(
            "qp_ab/N{n}: {name:<28} median {m:9.1} us  x{:.3}  iterations {it:4.0}  max rel miss change {dmiss:.1e}  (predict {pr:.0}, linearise {li:.0}, QP {qp:.0} us: {per_it:.1} us/iteration)",
            m / base
        );
    }
}
