//! NASTRAN-F06-style `FLUTTER  SUMMARY` files of `flutter pk` and `flutter sweep`, so
//! that existing tools (pyNastran's F06 flutter reader, engineers' SOL 145 scripts)
//! read our results: one subcase per Mach number and method (time domain TSD or strip,
//! linear p-k DLM or strip), in the PKNL layout (density and Mach in every row), SI
//! units, damping g = -2 zeta (negative stable), as every block's header says.

use crate::driver::MachOutcome;
use flutter_analysis::identify::critical_pole;
use flutter_analysis::report::f06::{FlutterPoint, FlutterRow, FlutterSummary};
use flutter_analysis::search::Evaluation;
use flutter_engine::aero::strip::pk::PkSweep;
use std::f64::consts::PI;

/// One subcase: the summary of one Mach number and one method.
fn summary(case: &str, title: String, subcase: usize, points: Vec<FlutterPoint>) -> FlutterSummary {
    let mut s = FlutterSummary::new(title, case);
    s.subcase = Some(subcase);
    s.points = points;
    s
}

/// The p-k scan of one Mach number (one POINT per structural mode, one row per dynamic
/// pressure: fixed velocity, density rising), titled with the method `method`
/// (`"DLM P-K"`, `"STRIP P-K"`).
pub fn pk_summary(case: &str, method: &str, subcase: usize, scan: &PkSweep) -> FlutterSummary {
    let n = scan.points.first().map_or(0, |p| p.roots.len());
    let points = (0..n)
        .map(|m| FlutterPoint {
            rows: scan
                .points
                .iter()
                .map(|p| {
                    let r = &p.roots[m];
                    FlutterRow {
                        reduced_frequency: r.reduced_frequency,
                        density_kg_m3: p.density_kg_m3,
                        mach: scan.mach,
                        velocity_m_s: scan.velocity_m_s,
                        damping_ratio: r.damping_ratio,
                        frequency_hz: r.frequency_hz,
                        eigenvalue_rad_s: Some((r.p.re, r.p.im)),
                    }
                })
                .collect(),
        })
        .collect();
    summary(
        case,
        format!(
            "{case}: MACH {:.4} {method} (POINT = STRUCTURAL MODE)",
            scan.mach
        ),
        subcase,
        points,
    )
}

/// The time-domain runs of one Mach number, PKNL style, one row per run (by increasing
/// Q, at the run's velocity and density; runs that diverged or failed carry no poles and
/// are left out): POINT 1 is the least-damped identified mode of each run, the quantity
/// the search brackets; POINTs 2, 3, ... are the tracked aeroelastic modes
/// ([`crate::output::tracked_modes`]) that the fit resolved at every one of those runs,
/// so that an F06 reader plots the nonlinear runs as a V-g diagram. The PKNL layout has
/// every POINT at the same velocities, so a mode that appears or vanishes within the
/// Mach number is not in the F06 (boundary-modes.csv has every point). `None` if no run
/// has an identified mode.
pub fn time_domain_summary(
    case: &str,
    method: &str,
    subcase: usize,
    b_ref_m: f64,
    o: &MachOutcome,
) -> Option<FlutterSummary> {
    let mut runs: Vec<_> = o.runs.iter().collect();
    runs.sort_by(|a, b| a.0.spec.q_pa.total_cmp(&b.0.spec.q_pa));
    let row = |rec: &flutter_proto::RunRecord, zeta: f64, f_hz: f64, growth: Option<f64>| {
        let v = rec.spec.velocity_m_s;
        let w = 2.0 * PI * f_hz;
        FlutterRow {
            reduced_frequency: w * b_ref_m / v,
            density_kg_m3: rec.spec.density_kg_m3(),
            mach: o.mach,
            velocity_m_s: v,
            damping_ratio: zeta,
            frequency_hz: f_hz,
            eigenvalue_rad_s: growth.map(|g| (g, w)),
        }
    };
    let damped: Vec<_> = runs
        .iter()
        .filter_map(|(rec, fit)| match fit.evaluation {
            Evaluation::Damped {
                damping_ratio,
                frequency_hz,
                ..
            } => Some((rec, fit, damping_ratio, frequency_hz)),
            _ => None,
        })
        .collect();
    if damped.is_empty() {
        return None;
    }
    let least_damped = FlutterPoint {
        rows: damped
            .iter()
            .map(|(rec, fit, zeta, f_hz)| {
                let growth = fit
                    .identification
                    .as_ref()
                    .and_then(critical_pole)
                    .map(|p| p.growth_rate_1_s);
                row(rec, *zeta, *f_hz, growth)
            })
            .collect(),
    };
    let mut points = vec![least_damped];
    for m in crate::output::tracked_modes(o) {
        let rows: Option<Vec<FlutterRow>> = damped
            .iter()
            .map(|(rec, fit, _, _)| {
                let p = m.at(rec.spec.q_pa)?;
                let pole = fit.identification.as_ref()?.poles.get(p.pole)?;
                Some(row(
                    rec,
                    p.damping_ratio,
                    p.frequency_hz,
                    Some(pole.growth_rate_1_s),
                ))
            })
            .collect();
        if let Some(rows) = rows {
            points.push(FlutterPoint { rows });
        }
    }
    Some(summary(
        case,
        format!(
            "{case}: MACH {:.4} {method} TIME DOMAIN (POINT 1 = LEAST-DAMPED MODE OF EACH RUN, POINT 2.. = TRACKED MODES)",
            o.mach
        ),
        subcase,
        points,
    ))
}

/// The file: the subcases in order.
pub fn f06_text(summaries: &[FlutterSummary]) -> String {
    summaries.iter().map(FlutterSummary::to_f06).collect()
}
