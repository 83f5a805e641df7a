//! The `flutter` subcommands `modes`, `point` and `sweep`. Each loads its inputs, calls
//! the engine or the driver, and prints a readable table, or one JSON object with
//! `--json`. Progress goes to standard error.

use crate::args::{AeroArg, BusArgs, HttpArgs, LinearArg};
use crate::progress::Progress;
use anyhow::{bail, Context, Result};
use flutter_analysis::evaluate::evaluate_run;
use flutter_analysis::search::{Evaluation, SearchStatus};
use flutter_coordinator::driver::{run_sweep, SweepEvent, SweepSetup};
use flutter_coordinator::exec::Executor;
use flutter_coordinator::journal::Journal;
use flutter_coordinator::linear::{LinearAero, LinearSolutions};
use flutter_coordinator::local::LocalExecutor;
use flutter_coordinator::output::{self, DAMPING_CONVENTION};
use flutter_engine::aeroelastic::{collect_run_observed, RunCollector, RunContext};
use flutter_engine::plan::run_spec;
use flutter_engine::structure::{modal_model, ModalModel};
use flutter_proto::{AeroModel, Case};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn load_case(path: &Path) -> Result<Case> {
    Case::from_file(path).map_err(anyhow::Error::new)
}

fn load_model(case: &Case) -> Result<ModalModel> {
    modal_model(case)
        .with_context(|| format!("building the structural model of case {:?}", case.name))
}

fn check_mach(mach: f64, aero: AeroModel) -> Result<()> {
    flutter_proto::Mach::check("--mach", mach)
        .map_err(|e| anyhow::anyhow!("--mach {mach}: {}", e.reason))?;
    flutter_engine::plan::check_mach(aero, mach)
        .map_err(|reason| anyhow::anyhow!("--mach {mach} with --aero {}: {reason}", aero.name()))
}

fn check_q(q_pa: f64) -> Result<()> {
    let max = flutter_proto::limits::MAX_Q_PA;
    if !(q_pa.is_finite() && q_pa > 0.0 && q_pa <= max) {
        bail!("--q {q_pa:e}: the dynamic pressure must lie in (0, {max:e}] Pa");
    }
    Ok(())
}

/// `flutter modes CASE`.
pub fn modes(case_path: &Path, json: bool) -> Result<()> {
    let case = load_case(case_path)?;
    let model = load_model(&case)?;
    let pf = &case.planform;
    // Shapes along three chordwise lines (leading edge, mid-chord, trailing edge) at
    // span fractions 0, 0.25, 0.5, 0.75, 1.
    let etas = [0.0, 0.25, 0.5, 0.75, 1.0];
    let mut modes_json = Vec::new();
    for m in 0..model.mode_count() {
        let stations: Vec<_> = etas
            .iter()
            .map(|eta| {
                let y = eta * pf.semispan_m;
                let (x0, c) = (pf.leading_edge_x_m(y), pf.chord_m(y));
                let le = model.shapes.eval(m, x0, y);
                let mid = model.shapes.eval(m, x0 + 0.5 * c, y);
                let te = model.shapes.eval(m, x0 + c, y);
                json!({"y_m": y, "w_le_m": le.w, "w_mid_m": mid.w, "w_te_m": te.w, "slope_mid": mid.dw_dx})
            })
            .collect();
        modes_json.push(json!({
            "mode": m + 1,
            "frequency_hz": model.omega_rad_s[m] / (2.0 * std::f64::consts::PI),
            "frequency_rad_s": model.omega_rad_s[m],
            "generalized_mass": model.generalized_mass[m],
            "structural_damping_g": model.damping_g[m],
            "shape": stations,
        }));
    }
    if json {
        let v = json!({
            "case": case.name,
            "generalized_mass_unit": "SI: kg for beam modes (q in m of deflection at the tip elastic axis), kg m^2 for tabulated modes (phi in m per unit q)",
            "modes": modes_json,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("Case {}: {} modes", case.name, model.mode_count());
    println!(
        "{:>4} {:>12} {:>12} {:>14} {:>10} {:>10} {:>10}",
        "mode", "freq (Hz)", "freq (rad/s)", "gen. mass", "w_LE tip", "w_mid tip", "w_TE tip"
    );
    for (m, mj) in modes_json.iter().enumerate() {
        let tip = &mj["shape"][etas.len() - 1];
        println!(
            "{:>4} {:>12.4} {:>12.4} {:>14.6e} {:>10.4} {:>10.4} {:>10.4}",
            m + 1,
            mj["frequency_hz"].as_f64().unwrap_or(f64::NAN),
            mj["frequency_rad_s"].as_f64().unwrap_or(f64::NAN),
            mj["generalized_mass"].as_f64().unwrap_or(f64::NAN),
            tip["w_le_m"].as_f64().unwrap_or(f64::NAN),
            tip["w_mid_m"].as_f64().unwrap_or(f64::NAN),
            tip["w_te_m"].as_f64().unwrap_or(f64::NAN),
        );
    }
    println!("(tip deflections in m per unit generalised coordinate; w positive up)");
    Ok(())
}

/// Arguments of `flutter point`.
#[derive(Debug, Clone, clap::Args)]
pub struct PointArgs {
    pub case: PathBuf,
    #[arg(long, allow_negative_numbers = true)]
    pub mach: f64,
    /// Dynamic pressure, Pa.
    #[arg(long = "q", value_name = "Q", allow_negative_numbers = true)]
    pub q_pa: f64,
    /// Aerodynamic model.
    #[arg(long, value_enum, default_value = "strip")]
    pub aero: AeroArg,
    /// Number of time steps (default from the case's [run] table).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Run all steps: no early stop once the damping is known (TSD runs end early
    /// by default).
    #[arg(long)]
    pub full_records: bool,
    /// Output directory for the time history and plot.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
    /// Threads of the flow solver within the run (TSD runs; default: the machine's
    /// cores). The results do not depend on the thread count, bit for bit.
    #[arg(long, value_name = "M")]
    pub solver_threads: Option<usize>,
}

/// `flutter point CASE --mach M --q Q`.
pub fn point(a: &PointArgs) -> Result<()> {
    let case = load_case(&a.case)?;
    let aero = AeroModel::from(a.aero);
    check_mach(a.mach, aero)?;
    check_q(a.q_pa)?;
    let solver_threads = match a.solver_threads {
        Some(n @ 1..=1024) => n,
        Some(n) => bail!("--solver-threads {n}: must be from 1 to 1024"),
        // A point is one run: nothing else wants the cores.
        None => std::thread::available_parallelism().map_or(1, |n| n.get().min(1024)),
    };
    let model = load_model(&case)?;
    let mut spec = run_spec(&case, &model, a.mach, a.q_pa, aero).context("planning the run")?;
    if let Some(s) = a.steps {
        if s == 0 || s > flutter_proto::limits::MAX_STEPS {
            bail!(
                "--steps {s}: must be from 1 to {}",
                flutter_proto::limits::MAX_STEPS
            );
        }
        spec.steps = s;
    }
    if a.full_records {
        spec.early_stop = None;
    }
    eprintln!(
        "running Mach {} Q = {} Pa ({} aerodynamics): {} steps of {:.3e} s{}",
        spec.mach,
        spec.q_pa,
        aero.name(),
        spec.steps,
        spec.dt_s,
        if spec.early_stop.is_some() {
            " at most (ends early once the damping is known)"
        } else {
            ""
        }
    );
    let mut progress = Progress::new(a.json);
    if aero == AeroModel::Tsd {
        progress.status("steady flow and static aeroelastic state ...", true);
    }
    let total = spec.steps;
    let mut collector = RunCollector::new(0, spec.clone(), "local");
    let rec = collect_run_observed(
        &case,
        &spec,
        &RunContext {
            threads: solver_threads,
            ..RunContext::default()
        },
        &mut collector,
        &mut |s| {
            progress.status(
                &format!(
                    "step {}/{total}  t = {:.4} s  q1 = {:+.4e}",
                    s.step,
                    s.t_s,
                    s.q.first().copied().unwrap_or(0.0)
                ),
                false,
            );
        },
    );
    progress.clear();
    let fit = evaluate_run(&rec);
    let mach = spec.mach;
    if let Some(dir) = &a.out {
        output::write_file(
            dir,
            &output::time_history_name(mach, &rec),
            &output::time_history_csv(&rec),
        )?;
        let title = format!(
            "{}: Mach {} Q = {} Pa ({} aerodynamics)",
            case.name,
            mach,
            spec.q_pa,
            aero.name()
        );
        let pair = (rec.clone(), fit.clone());
        output::write_file(
            dir,
            "history.svg",
            &flutter_coordinator::plots::history_figure(&title, &[&pair]),
        )?;
        eprintln!(
            "wrote the time history and history.svg in {}",
            dir.display()
        );
    }
    let poles: Vec<_> = fit
        .identification
        .as_ref()
        .map(|id| {
            id.poles
                .iter()
                .map(|p| {
                    json!({
                        "frequency_hz": p.frequency_hz,
                        "damping_ratio": p.damping_ratio,
                        "damping_ratio_spread": p.damping_ratio_spread,
                        "growth_rate_1_s": p.growth_rate_1_s,
                        "participation": p.participation,
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    let outcome = format!("{:?}", rec.outcome);
    if a.json {
        let v = json!({
            "case": case.name,
            "mach": spec.mach,
            "q_pa": spec.q_pa,
            "velocity_m_s": spec.velocity_m_s,
            "density_kg_m3": spec.density_kg_m3(),
            "aero": aero.name(),
            "steps": spec.steps,
            "steps_run": rec.step.last().copied().unwrap_or(0),
            "dt_s": spec.dt_s,
            "outcome": outcome,
            "damping_convention": DAMPING_CONVENTION,
            "modes": poles,
            "critical": match &fit.evaluation {
                Evaluation::Damped { damping_ratio, frequency_hz, mode } => json!({"damping_ratio": damping_ratio, "frequency_hz": frequency_hz, "dominant_coordinate": mode + 1}),
                other => json!({"unusable": format!("{other:?}")}),
            },
            "log_decrement": fit.log_decrement.as_ref().map(|l| json!({"damping_ratio": l.damping_ratio, "frequency_hz": l.frequency_hz, "cycles": l.cycles})),
            "fit_residual": fit.identification.as_ref().map(|i| i.residual_rel),
            "amplitude_dependent": fit.amplitude_dependent(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "Mach {}  Q = {} Pa  V = {:.3} m/s  rho = {:.5} kg/m^3  ({} aerodynamics, {} of {} steps, outcome {})",
        spec.mach,
        spec.q_pa,
        spec.velocity_m_s,
        spec.density_kg_m3(),
        aero.name(),
        rec.step.last().copied().unwrap_or(0),
        spec.steps,
        outcome
    );
    println!(
        "{:>4} {:>12} {:>14} {:>12} {:>14}",
        "mode", "freq (Hz)", "damping ratio", "+-", "growth (1/s)"
    );
    for (i, p) in poles.iter().enumerate() {
        println!(
            "{:>4} {:>12.4} {:>14.5} {:>12.5} {:>14.5}",
            i + 1,
            p["frequency_hz"].as_f64().unwrap_or(f64::NAN),
            p["damping_ratio"].as_f64().unwrap_or(f64::NAN),
            p["damping_ratio_spread"].as_f64().unwrap_or(f64::NAN),
            p["growth_rate_1_s"].as_f64().unwrap_or(f64::NAN)
        );
    }
    if let Some(l) = &fit.log_decrement {
        println!(
            "log decrement (dominant coordinate): damping ratio {:.5} at {:.4} Hz over {} cycles",
            l.damping_ratio, l.frequency_hz, l.cycles
        );
    }
    if fit.amplitude_dependent() {
        println!(
            "note: the two halves of the record give different damping (amplitude dependence)"
        );
    }
    if let Some(e) = &fit.error {
        println!("note: {e}");
    }
    println!("({DAMPING_CONVENTION})");
    Ok(())
}

/// Arguments of `flutter sweep`.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    pub case: PathBuf,
    /// Mach numbers, comma separated (default: the case's [sweep] machs).
    #[arg(
        long = "mach",
        value_name = "MACH",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub machs: Option<Vec<f64>>,
    /// Aerodynamic model.
    #[arg(long, value_enum, default_value = "strip")]
    pub aero: AeroArg,
    /// Linear p-k method of the boundary's linear curve.
    #[arg(long, value_enum, default_value = "strip")]
    pub linear: LinearArg,
    /// Output directory (default out/<case name>); holds the journal for resuming.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run on local threads without the bus.
    #[arg(long)]
    pub local: bool,
    /// Local workers (embedded default) or local threads (--local).
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    #[command(flatten)]
    pub bus: BusArgs,
    /// Start each Mach number's search from these flutter Q estimates, Pa, one per
    /// Mach number, comma separated (default: the linear p-k flutter Q, doublet
    /// lattice for --aero tsd, strip theory for --aero strip).
    #[arg(long = "hint-q", value_name = "HINT_Q", value_delimiter = ',')]
    pub hints_q_pa: Option<Vec<f64>>,
    /// Run every TSD run to its last step (full-length records for amplitude
    /// dependence and limit-cycle studies; by default a run ends once its damping
    /// is known well enough for the search).
    #[arg(long)]
    pub full_records: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub http: HttpArgs,
    /// After the sweep, keep serving the dashboard until SIGINT/SIGTERM.
    #[arg(long, requires = "http")]
    pub http_hold: bool,
}

/// `flutter sweep CASE`.
pub fn sweep(a: &SweepArgs) -> Result<()> {
    let case = load_case(&a.case)?;
    let aero = AeroModel::from(a.aero);
    let linear = LinearAero::from(a.linear);
    let machs = a.machs.clone().unwrap_or_else(|| case.sweep.mach_numbers());
    if machs.is_empty() {
        bail!("--mach: give at least one Mach number");
    }
    for (i, &m) in machs.iter().enumerate() {
        check_mach(m, aero)?;
        if machs[..i].iter().any(|&p| p.to_bits() == m.to_bits()) {
            bail!("--mach: {m} is given twice");
        }
    }
    if a.local
        && (!a.bus.listen.is_empty() || !a.bus.connect.is_empty() || a.bus.zenoh_config.is_some())
    {
        bail!("--local runs on local threads without the bus: drop --listen, --connect and --zenoh-config, or --local");
    }
    if a.workers == 0 || a.workers > 256 {
        bail!("--workers {}: must be from 1 to 256", a.workers);
    }
    let http = a.http.options()?;
    if a.local && http.is_some() {
        bail!("--http: a --local sweep has no bus for the dashboard to watch; drop --local");
    }
    if a.http_hold && http.is_none() {
        bail!("--http-hold: give --http ADDR too");
    }
    if case.flow.velocity_m_s(machs[0]).is_none() {
        // Standard atmosphere: the whole Q range must have a matched point.
        for &m in &machs {
            for (field, q) in [
                ("sweep.q_min_pa", case.sweep.q_min_pa),
                ("sweep.q_max_pa", case.sweep.q_max_pa),
            ] {
                flutter_engine::plan::flight_condition(&case, m, q).with_context(|| {
                    format!(
                        "case {:?}: {field} = {q} Pa at Mach {m}: narrow the case's Q range or its Mach numbers",
                        case.name
                    )
                })?;
            }
        }
    }
    let model = load_model(&case)?;
    let given_hints: Option<Vec<Option<f64>>> = match &a.hints_q_pa {
        None => None,
        Some(h) => {
            if h.len() != machs.len() {
                bail!(
                    "--hint-q: {} values for {} Mach numbers; give one flutter Q (Pa) per Mach number",
                    h.len(),
                    machs.len()
                );
            }
            if let Some(bad) = h.iter().find(|q| !(q.is_finite() && **q > 0.0)) {
                bail!("--hint-q {bad}: a flutter Q hint must be positive, Pa");
            }
            Some(h.iter().map(|q| Some(*q)).collect())
        }
    };
    // The linear p-k solutions this sweep reads (strip p-k: the F06 summary and the
    // dashboard; the hints' methods unless --hint-q; the --linear curve), each solved
    // once, while the bus and its workers start.
    let mut methods = vec![LinearAero::Strip];
    if given_hints.is_none() {
        methods.extend(flutter_coordinator::linear::hint_methods(aero));
    }
    methods.push(linear);
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&case.name));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("creating output directory {}", out.display()))?;
    if let Some(t) = a.bus.connect_timeout {
        if !(t.is_finite() && t > 0.0) {
            bail!("--connect-timeout {t}: must be a positive number of seconds");
        }
    }
    let (mut journal, resumed) = Journal::open(&out.join("journal.bin"))?;
    crate::wiring::exit_on_signal(out.join("journal.bin"))?;
    if let Some(r) = journal.repair() {
        eprintln!(
            "journal {}: {}; {} frame(s) lost, {} intact run(s) kept{}",
            out.join("journal.bin").display(),
            r.first,
            r.frames_lost,
            r.kept,
            r.backup
                .as_ref()
                .map(|b| format!(" (the original is kept as {})", b.display()))
                .unwrap_or_default()
        );
    }
    // Runs an earlier build journalled as failed although the infrastructure lost them
    // (workers gone, stalls) are re-run, not replayed (see README, "Resuming").
    let (lost, resumed): (Vec<_>, Vec<_>) = resumed
        .into_iter()
        .partition(|e| e.record.outcome.is_infrastructure_loss());
    if !lost.is_empty() {
        eprintln!(
            "resuming: re-running {} run(s) journalled as lost to the infrastructure",
            lost.len()
        );
    }
    let mut setup = SweepSetup {
        case: case.clone(),
        aero,
        machs: machs.clone(),
        // Set below, once the linear solutions are there (the sweep's key and id do
        // not depend on them).
        hints_q_pa: Vec::new(),
        full_records: a.full_records,
    };
    let key = setup.sweep_key();
    let n_resumed = resumed.iter().filter(|e| e.sweep_key == key).count();
    let ours = resumed.iter().chain(&lost).any(|e| e.sweep_key == key);
    let journalled = !resumed.is_empty() || !lost.is_empty();
    if journalled && !ours {
        bail!(
            "{} holds the journal of another sweep ({} runs of another case, aerodynamic model \
             or Mach list); its results would be overwritten. Give another --out, or move \
             the directory away",
            out.join("journal.bin").display(),
            resumed.len() + lost.len()
        );
    }
    if n_resumed > 0 {
        eprintln!(
            "resuming: {n_resumed} finished runs in {}",
            out.join("journal.bin").display()
        );
    }
    let case_arc = Arc::new(case.clone());
    let sweep_id = setup.sweep_id();
    let (started, solutions) = std::thread::scope(|sc| {
        let solving = sc.spawn(|| LinearSolutions::solve(&case, &model, &machs, &methods));
        let started: Result<(Box<dyn Executor>, _)> = if a.local {
            LocalExecutor::new(case_arc, a.workers, RunContext::default())
                .map(|ex| (Box::new(ex) as Box<dyn Executor>, None))
        } else {
            crate::wiring::executor(case_arc, a.workers, &a.bus, &sweep_id, &out, http.as_ref())
        };
        (started, solving.join())
    });
    let solutions = solutions.map_err(|_| anyhow::anyhow!("the linear p-k thread panicked"))?;
    let (mut executor, dash) = started?;
    setup.hints_q_pa =
        given_hints.unwrap_or_else(|| flutter_coordinator::linear::search_hints(&solutions, aero));
    let pk_strip = solutions.curve(LinearAero::Strip);
    if let Some(d) = &dash {
        d.set_linear(&sweep_id, &machs, &pk_strip);
    }
    // Runs done per Mach number and whether its search ended, for the status line.
    let mut progress = Progress::new(a.json);
    let mut per_mach: Vec<(f64, usize, bool)> = machs.iter().map(|&m| (m, 0, false)).collect();
    let mut running = 0usize;
    let histories = output::HistoryWriter::start(out.clone())?;
    let mut observe = |e: SweepEvent<'_>| {
        progress.clear();
        match e {
            SweepEvent::Submitted { mach, job_id, q_pa } => {
                running += 1;
                eprintln!("  M {mach:.3}  job {job_id:>5}  Q {q_pa:>10.1} Pa  submitted");
            }
            SweepEvent::Finished {
                mach,
                job_id,
                q_pa,
                fit,
                replayed,
                worker,
                record,
            } => {
                if let Some(d) = &dash {
                    d.on_record(&sweep_id, record, fit);
                }
                histories.write(mach, record);
                let d = match &fit.evaluation {
                    Evaluation::Damped {
                        damping_ratio,
                        frequency_hz,
                        ..
                    } => format!("damping ratio {damping_ratio:+.5} at {frequency_hz:.3} Hz"),
                    Evaluation::Diverged { step, .. } => format!("diverged at step {step:?}"),
                    Evaluation::Failed { reason } => format!("failed: {reason}"),
                    Evaluation::FlowFailed { step, node, cause } => format!(
                        "FLOW SOLUTION FAILED at step {step}{} (numerical, not flutter): {cause}",
                        output::node_text(*node)
                    ),
                };
                let from = if replayed {
                    "journal".to_string()
                } else {
                    running = running.saturating_sub(1);
                    worker.to_string()
                };
                if let Some(p) = per_mach.iter_mut().find(|p| p.0 == mach) {
                    p.1 += 1;
                }
                eprintln!("  M {mach:.3}  job {job_id:>5}  Q {q_pa:>10.1} Pa  {d}  [{from}]");
            }
            SweepEvent::MachDone { mach, status } => {
                if let Some(p) = per_mach.iter_mut().find(|p| p.0 == mach) {
                    p.2 = true;
                }
                eprintln!("  M {mach:.3}  done: {}", status_line(status));
            }
        }
        if progress.enabled() {
            let done: usize = per_mach.iter().map(|p| p.1).sum();
            let machs_done = per_mach.iter().filter(|p| p.2).count();
            let each: Vec<String> = per_mach
                .iter()
                .map(|(m, n, fin)| format!("{m}:{n}{}", if *fin { "*" } else { "" }))
                .collect();
            progress.status(
                &format!(
                    "{done} runs done, {running} running, {machs_done}/{} Mach numbers done; runs per Mach (* done) {}",
                    per_mach.len(),
                    each.join(" ")
                ),
                true,
            );
        }
    };
    let outcomes = run_sweep(
        &setup,
        &model,
        executor.as_mut(),
        Some(&mut journal),
        resumed,
        &mut observe,
    )?;
    let curve = solutions.curve(linear);
    if let Some(d) = &dash {
        d.set_linear(&sweep_id, &machs, &curve);
        d.set_status(flutter_coordinator::driver::sweep_status(
            &setup, &outcomes, true,
        ));
    }
    let b = output::boundary(
        &case,
        aero.name(),
        &outcomes,
        &curve,
        linear.name(),
        &model.omega_rad_s,
    )?;
    if let Some(d) = &dash {
        d.set_flight(&sweep_id, output::flight_rows(&b));
    }
    // The outputs are written while the bus and its workers shut down.
    let written = std::thread::scope(|sc| {
        let plots =
            sc.spawn(|| flutter_coordinator::plots::write_sweep_plots(&out, &case, &b, &outcomes));
        let files = (|| -> Result<()> {
            output::write_file(&out, "boundary.json", &serde_json::to_string_pretty(&b)?)?;
            output::write_file(&out, "boundary.csv", &output::boundary_csv(&b))?;
            write_sweep_f06(&out, &case, aero, linear, &solutions, &outcomes)
        })();
        drop(executor);
        let plots = plots
            .join()
            .map_err(|_| anyhow::anyhow!("the plot writer panicked"))?;
        files.and(plots)
    });
    histories.finish()?;
    written?;
    print_boundary(a, &case, aero, &out, &b)?;
    if let Some(d) = &dash {
        if a.http_hold {
            eprintln!(
                "sweep finished; the dashboard stays on {} until interrupted (SIGINT/SIGTERM)",
                d.url()
            );
            flutter_coordinator::dashboard::wait_for_interrupt()?;
        }
    }
    Ok(())
}

fn print_boundary(
    a: &SweepArgs,
    case: &Case,
    aero: AeroModel,
    out: &Path,
    b: &output::Boundary,
) -> Result<()> {
    if a.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
        return Ok(());
    }
    println!(
        "Flutter boundary of {} ({} aerodynamics); results in {}",
        case.name,
        aero.name(),
        out.display()
    );
    println!(
        "{:>6} {:>14} {:>10} {:>12} {:>10} {:>8} {:>6} {:>14} {:>5}  status",
        "Mach", "Q_f (Pa)", "V (m/s)", "rho (kg/m3)", "f (Hz)", "k", "mode", "p-k Q_f (Pa)", "runs"
    );
    let f = |x: Option<f64>, p: usize| x.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
    for e in &b.boundary {
        println!(
            "{:>6.3} {:>14} {:>10} {:>12} {:>10} {:>8} {:>6} {:>14} {:>5}  {}{}",
            e.mach,
            f(e.q_flutter_pa, 1),
            f(e.velocity_m_s, 2),
            f(e.density_kg_m3, 5),
            f(e.frequency_hz, 3),
            f(e.reduced_frequency, 4),
            e.critical_mode
                .map(|m| (m + 1).to_string())
                .unwrap_or_else(|| "-".into()),
            f(e.linear_pk_q_flutter_pa, 1),
            e.runs.len(),
            e.status,
            e.note
                .as_ref()
                .map(|n| format!(" ({n})"))
                .unwrap_or_default()
        );
    }
    let fl = |e: &output::BoundaryEntry| {
        let c = &e.flight;
        c.flutter_altitude_m.is_some()
            || c.envelope_q_pa.is_some()
            || c.flutter_speed_index.is_some()
    };
    if b.boundary.iter().any(fl) {
        println!(
            "{:>6} {:>10} {:>10} {:>10} {:>12} {:>11} {:>8} {:>8} {:>8}",
            "Mach",
            "h_f (m)",
            "TAS (m/s)",
            "EAS (m/s)",
            "env Q (Pa)",
            "margin EAS",
            "mu",
            "FSI",
            "w/w_a"
        );
        for e in b.boundary.iter().filter(|e| fl(e)) {
            let c = &e.flight;
            println!(
                "{:>6.3} {:>10} {:>10} {:>10} {:>12} {:>11} {:>8} {:>8} {:>8}",
                e.mach,
                f(c.flutter_altitude_m, 0),
                f(c.flutter_true_airspeed_m_s, 2),
                f(c.flutter_equivalent_airspeed_m_s, 2),
                f(c.envelope_q_pa, 1),
                c.flutter_margin_eas
                    .map(|m| format!("{:+.1} %", 100.0 * m))
                    .unwrap_or_else(|| "-".into()),
                f(c.mass_ratio, 2),
                f(c.flutter_speed_index, 4),
                f(c.frequency_ratio, 4),
            );
        }
        println!("(h_f: matched altitude, ISO 2533 standard atmosphere; EAS = sqrt(2 Q_f / 1.225 kg/m3); margin EAS = EAS_f / EAS_envelope - 1)");
    }
    println!("({DAMPING_CONVENTION})");
    Ok(())
}

/// `flutter-summary.f06` of a sweep: per Mach number the time-domain runs, the strip
/// p-k scan (the search's bracket) and, with `--linear dlm`, the doublet-lattice scan
/// (from the sweep's `linear` solutions).
fn write_sweep_f06(
    out: &Path,
    case: &Case,
    aero: AeroModel,
    linear: LinearAero,
    solutions: &LinearSolutions,
    outcomes: &[flutter_coordinator::driver::MachOutcome],
) -> Result<()> {
    let b_ref = 0.5 * case.planform.root_chord_m;
    let mut methods = vec![LinearAero::Strip];
    if linear != LinearAero::Strip {
        methods.push(linear);
    }
    let td_label = aero.name().to_uppercase();
    let mut blocks = Vec::new();
    for (i, o) in outcomes.iter().enumerate() {
        if let Some(s) = flutter_coordinator::f06_out::time_domain_summary(
            &case.name,
            &td_label,
            blocks.len() + 1,
            b_ref,
            o,
        ) {
            blocks.push(s);
        }
        for &m in &methods {
            // A failed solution was logged when it was solved.
            if let Some(r) = solutions.result(m, i) {
                blocks.push(flutter_coordinator::f06_out::pk_summary(
                    &case.name,
                    m.f06_label(),
                    blocks.len() + 1,
                    &r.scan,
                ));
            }
        }
    }
    output::write_file(
        out,
        "flutter-summary.f06",
        &flutter_coordinator::f06_out::f06_text(&blocks),
    )
}

fn status_line(s: &SearchStatus) -> String {
    match s {
        SearchStatus::Converged(fp) => format!(
            "Q_f = {:.1} Pa (bracket {:.1} .. {:.1} Pa){}",
            fp.q_flutter_pa,
            fp.q_stable_pa,
            fp.q_unstable_pa,
            fp.frequency_hz
                .map(|f| format!(", {f:.3} Hz"))
                .unwrap_or_default()
        ),
        SearchStatus::NoFlutterInRange { q_max_pa, .. } => {
            format!("no flutter up to {q_max_pa} Pa")
        }
        SearchStatus::UnstableAtMinimum { q_min_pa } => {
            format!("unstable already at {q_min_pa} Pa")
        }
        SearchStatus::GaveUp { reason } => format!("gave up: {reason}"),
        SearchStatus::FlowFailed {
            q_pa,
            step,
            node,
            cause,
        } => format!(
            "FAILED: the flow solution broke down at Q = {q_pa:.1} Pa, step {step}{} \
             (a numerical failure, not flutter): {cause}",
            output::node_text(*node)
        ),
        SearchStatus::Searching => "searching".into(),
    }
}
