//! Cost of one strip-theory flutter point (run + damping fit) and of a full strip
//! sweep of the Goland wing on local threads. `cargo bench -p flutter-coordinator
//! --bench strip_sweep`. Prints medians over repeated runs.

use flutter_analysis::evaluate::evaluate_run;
use flutter_coordinator::driver::{run_sweep, SweepEnd, SweepSetup};
use flutter_coordinator::local::LocalExecutor;
use flutter_engine::aeroelastic::{collect_run, RunCollector, RunContext};
use flutter_engine::plan::run_spec;
use flutter_engine::structure::modal_model;
use flutter_proto::{AeroModel, Case};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let case = Case::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/goland.toml"))
        .expect("goland case");
    let model = modal_model(&case).expect("modes");
    let spec = run_spec(&case, &model, 0.5, 9000.0, AeroModel::Strip).expect("spec");
    let ctx = RunContext::default();
    let mut run_t = Vec::new();
    let mut fit_t = Vec::new();
    for _ in 0..15 {
        let t0 = Instant::now();
        let mut c = RunCollector::new(0, spec.clone(), "bench");
        let rec = collect_run(&case, &spec, &ctx, &mut c);
        let t1 = Instant::now();
        let fit = evaluate_run(&rec);
        let t2 = Instant::now();
        assert!(fit.damping_ratio().is_some());
        run_t.push((t1 - t0).as_secs_f64());
        fit_t.push((t2 - t1).as_secs_f64());
    }
    println!(
        "strip flutter point (Goland, 6 modes, 40 strips, {} steps, {} samples): run {:.2} ms, damping fit {:.2} ms",
        spec.steps,
        spec.steps + 1,
        1e3 * median(run_t),
        1e3 * median(fit_t)
    );
    let machs = case.sweep.mach_numbers();
    let hints = flutter_coordinator::linear::pk_hints(&case, &model, &machs);
    for threads in [1usize, 2] {
        let mut times = Vec::new();
        let mut runs = 0;
        for _ in 0..3 {
            let setup = SweepSetup {
                case: case.clone(),
                aero: AeroModel::Strip,
                machs: machs.clone(),
                hints_q_pa: hints.clone(),
                full_records: false,
            };
            let mut ex = LocalExecutor::new(Arc::new(case.clone()), threads, RunContext::default())
                .expect("executor");
            let t0 = Instant::now();
            let out = run_sweep(
                &setup,
                &model,
                &mut ex,
                None,
                Vec::new(),
                &mut |_| {},
                std::future::pending(),
            )
            .and_then(SweepEnd::into_outcomes)
            .expect("sweep");
            times.push(t0.elapsed().as_secs_f64());
            runs = out.iter().map(|o| o.runs.len()).sum();
        }
        println!(
            "strip sweep (Goland, {} Mach numbers, {runs} runs) on {threads} thread(s): {:.3} s",
            machs.len(),
            median(times)
        );
    }
    let t0 = Instant::now();
    let _ = flutter_coordinator::linear::pk_hints(&case, &model, &machs);
    println!(
        "linear p-k at {} Mach numbers: {:.1} ms",
        machs.len(),
        1e3 * t0.elapsed().as_secs_f64()
    );
}
