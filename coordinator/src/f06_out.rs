//! NASTRAN-F06-style `FLUTTER  SUMMARY` files of `flutter pk` and `flutter sweep`, so
//! that existing tools (pyNastran's F06 flutter reader, engineers' SOL 145 scripts)
//! read our results: one subcase per Mach number and method (time domain TSD or strip,
//! linear p-k DLM or strip), in the PKNL layout (density and Mach in every row), SI
//! units, damping g = -2 zeta (negative stable), as every block's header says.

use crate::driver::MachOutcome;
use flutter_analysis::report::f06::{FlutterPoint, FlutterRow, FlutterSummary};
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

/// The time-domain runs of one Mach number, PKNL style: POINT n is tracked aeroelastic
/// mode n ([`crate::output::tracked_modes`]), one row per run where the fit resolved it
/// (by increasing Q, at the run's velocity and density), so that an F06 reader plots the
/// nonlinear runs as a V-g diagram. Runs that diverged or failed carry no poles and are
/// left out. `None` if no run has an identified mode.
pub fn time_domain_summary(
    case: &str,
    method: &str,
    subcase: usize,
    b_ref_m: f64,
    o: &MachOutcome,
) -> Option<FlutterSummary> {
    let modes = crate::output::tracked_modes(o);
    let points: Vec<FlutterPoint> = modes
        .iter()
        .map(|m| FlutterPoint {
            rows: m
                .runs
                .iter()
                .filter_map(|p| {
                    let (rec, fit) = o.runs.iter().find(|(r, f)| {
                        r.spec.q_pa.to_bits() == p.q_pa.to_bits()
                            && f.identification.as_ref().is_some_and(|i| {
                                i.poles.get(p.pole).is_some_and(|x| {
                                    x.frequency_hz.to_bits() == p.frequency_hz.to_bits()
                                })
                            })
                    })?;
                    let pole = &fit.identification.as_ref()?.poles[p.pole];
                    let v = rec.spec.velocity_m_s;
                    let w = 2.0 * PI * p.frequency_hz;
                    Some(FlutterRow {
                        reduced_frequency: w * b_ref_m / v,
                        density_kg_m3: rec.spec.density_kg_m3(),
                        mach: o.mach,
                        velocity_m_s: v,
                        damping_ratio: p.damping_ratio,
                        frequency_hz: p.frequency_hz,
                        eigenvalue_rad_s: Some((pole.growth_rate_1_s, w)),
                    })
                })
                .collect(),
        })
        .filter(|p| !p.rows.is_empty())
        .collect();
    if points.is_empty() {
        return None;
    }
    Some(summary(
        case,
        format!(
            "{case}: MACH {:.4} {method} TIME DOMAIN (POINT = TRACKED AEROELASTIC MODE)",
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
