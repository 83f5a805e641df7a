//! `flutter-validation bench`: the per-step cost of the coupling against the bare flow
//! step of the TSD solver (bench/coupled-step.md).

use crate::paper::{check_mach, load};
use anyhow::Result;
use flutter_engine::aeroelastic::tsd::{CoupledRun, DYNAMIC_SUBITERATIONS};
use flutter_engine::aeroelastic::RunContext;
use flutter_engine::plan::run_spec;
use flutter_proto::AeroModel;
use std::path::Path;
use std::time::Instant;

/// Times `steps` coupled steps (five alternating blocks with bare flow steps, the
/// fastest block of each) and the coupling work alone.
pub fn bench_command(
    case_path: &Path,
    mach: f64,
    q: f64,
    steps: u64,
    threads: usize,
) -> Result<()> {
    let (case, model) = load(case_path)?;
    check_mach(mach)?;
    let spec = run_spec(&case, &model, mach, q, AeroModel::Tsd)?;
    let ctx = RunContext {
        threads: threads.max(1),
        ..RunContext::default()
    };
    let mut run = CoupledRun::new(&case, &model, &spec, &ctx).map_err(anyhow::Error::new)?;
    for _ in 0..20 {
        run.step().map_err(anyhow::Error::new)?;
    }
    // Alternate blocks of coupled and bare flow steps so that load from other
    // processes hits both alike; keep the fastest block of each.
    let block = (steps / 5).max(1);
    let (mut best_c, mut best_f) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..block {
            run.step().map_err(anyhow::Error::new)?;
        }
        best_c = best_c.min(t0.elapsed().as_secs_f64() / block as f64);
        let t0 = Instant::now();
        for _ in 0..block {
            run.solver_mut().step().map_err(anyhow::Error::new)?;
        }
        best_f = best_f.min(t0.elapsed().as_secs_f64() / block as f64);
    }
    // The coupling alone (no flow step), on the same run afterwards.
    let mut best_x = f64::INFINITY;
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..block {
            run.coupling_only_step().map_err(anyhow::Error::new)?;
        }
        best_x = best_x.min(t0.elapsed().as_secs_f64() / block as f64);
    }
    println!(
        "coupling work alone {:.4} ms per step = {:.2} % of the flow step",
        1e3 * best_x,
        100.0 * best_x / best_f
    );
    let (ni, nj, nk) = run.solver().grid().dims();
    println!(
        "{} mesh {ni}x{nj}x{nk}, {} wing points, {} modes, {} subiterations, {threads} thread(s): flow step {:.3} ms, coupled step {:.3} ms, coupling overhead {:+.1} %",
        case.tsd.grid,
        run.solver().wing_points().len(),
        model.mode_count(),
        DYNAMIC_SUBITERATIONS,
        1e3 * best_f,
        1e3 * best_c,
        100.0 * (best_c / best_f - 1.0)
    );
    Ok(())
}
