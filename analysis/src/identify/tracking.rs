//! Mode tracking between two runs (e.g. neighbouring dynamic pressures), so that a
//! flutter search follows one aeroelastic mode and does not take a mode switch for a
//! zero crossing of the damping.
//!
//! Similarity of pole `i` of the previous run and pole `j` of the next one:
//! `S_ij = MAC_ij * exp(-(df_ij / frequency_scale)^2 / 2)`, with
//! `MAC_ij = |phi_i^H phi_j|^2 / (|phi_i|^2 |phi_j|^2)` on the complex residue vectors
//! ([`super::Pole::shape`]; invariant to the complex scale and to the reference time)
//! and `df_ij = |f_i - f_j| / max(f_i, f_j)`. The assignment maximises the sum of
//! `S_ij` over the matched pairs (exact, by dynamic programming over subsets of the next
//! poles, up to 16 of them; greedy above), pairs with `S_ij < min_similarity` are not
//! matched. Confidence of a matched pair: `S_ij` minus the best competing similarity
//! in its row or column, floored at 0 (1 = clear, 0 = ambiguous).

use serde::{Deserialize, Serialize};

use super::Pole;

/// Options of [`track`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackOptions {
    /// Relative frequency change that lowers the similarity to `exp(-1/2)`. Default 0.1.
    pub frequency_scale: f64,
    /// Pairs less similar than this are left unmatched. Default 0.2.
    pub min_similarity: f64,
}

impl Default for TrackOptions {
    fn default() -> Self {
        Self {
            frequency_scale: 0.1,
            min_similarity: 0.2,
        }
    }
}

/// Result of [`track`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    /// For each previous pole, the index of its continuation in the next run.
    pub assignment: Vec<Option<usize>>,
    /// Similarity `S_ij` of each assigned pair (0 if unassigned).
    pub similarity: Vec<f64>,
    /// MAC of each assigned pair (0 if unassigned).
    pub mac: Vec<f64>,
    /// Confidence of each assignment in [0, 1] (0 if unassigned).
    pub confidence: Vec<f64>,
}

/// Modal assurance criterion of two complex vectors `(re, im)`, in [0, 1]; compared
/// over their common length; 0 if either is zero.
pub fn mac(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let (mut re, mut im, mut na, mut nb) = (0.0, 0.0, 0.0, 0.0);
    for (&(ar, ai), &(br, bi)) in a.iter().zip(b) {
        // conj(a) * b
        re += ar * br + ai * bi;
        im += ar * bi - ai * br;
        na += ar * ar + ai * ai;
        nb += br * br + bi * bi;
    }
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    ((re * re + im * im) / (na * nb)).clamp(0.0, 1.0)
}

/// Matches the poles of `prev` to those of `next` (see the module docs).
pub fn track(prev: &[Pole], next: &[Pole], opts: &TrackOptions) -> Tracking {
    let np = prev.len();
    let nn = next.len();
    let fs = if opts.frequency_scale > 0.0 {
        opts.frequency_scale
    } else {
        0.1
    };
    let mut macs = vec![vec![0.0; nn]; np];
    let mut sim = vec![vec![0.0; nn]; np];
    for i in 0..np {
        for j in 0..nn {
            let (fa, fb) = (prev[i].frequency_hz, next[j].frequency_hz);
            let df = (fa - fb).abs() / fa.abs().max(fb.abs()).max(f64::MIN_POSITIVE);
            macs[i][j] = mac(&prev[i].shape, &next[j].shape);
            let s = macs[i][j] * (-0.5 * (df / fs).powi(2)).exp();
            sim[i][j] = if s >= opts.min_similarity { s } else { 0.0 };
        }
    }
    let assignment = assign(&sim, nn);
    let mut out = Tracking {
        assignment: assignment.clone(),
        similarity: vec![0.0; np],
        mac: vec![0.0; np],
        confidence: vec![0.0; np],
    };
    for (i, a) in assignment.iter().enumerate() {
        if let Some(j) = *a {
            let rival_row = (0..nn)
                .filter(|&k| k != j)
                .map(|k| sim[i][k])
                .fold(0.0, f64::max);
            let rival_col = (0..np)
                .filter(|&k| k != i)
                .map(|k| sim[k][j])
                .fold(0.0, f64::max);
            out.similarity[i] = sim[i][j];
            out.mac[i] = macs[i][j];
            out.confidence[i] = (sim[i][j] - rival_row.max(rival_col)).max(0.0);
        }
    }
    out
}

/// Maximum-weight matching of the rows of `sim` (similarities, 0 = not allowed) to its
/// `ncols` columns: exact up to 16 columns, greedy above.
pub(crate) fn assign(sim: &[Vec<f64>], ncols: usize) -> Vec<Option<usize>> {
    if ncols <= 16 {
        assign_exact(sim)
    } else {
        assign_greedy(sim)
    }
}

/// Maximum-weight matching by DP over subsets of the columns (columns <= 16).
fn assign_exact(sim: &[Vec<f64>]) -> Vec<Option<usize>> {
    let np = sim.len();
    if np == 0 {
        return vec![];
    }
    let nn = sim[0].len();
    let states = 1usize << nn;
    // best[mask] after processing rows 0..i; choice[i][mask] = column taken by row i
    // (nn = none) to reach `mask`.
    let mut best = vec![f64::NEG_INFINITY; states];
    best[0] = 0.0;
    let mut choice = vec![vec![u8::MAX; states]; np];
    for i in 0..np {
        let mut nb = vec![f64::NEG_INFINITY; states];
        for mask in 0..states {
            let b = best[mask];
            if b == f64::NEG_INFINITY {
                continue;
            }
            if b > nb[mask] {
                nb[mask] = b;
                choice[i][mask] = nn as u8;
            }
            for j in 0..nn {
                if mask & (1 << j) == 0 && sim[i][j] > 0.0 {
                    let m2 = mask | (1 << j);
                    let v = b + sim[i][j];
                    if v > nb[m2] {
                        nb[m2] = v;
                        choice[i][m2] = j as u8;
                    }
                }
            }
        }
        best = nb;
    }
    let mut mask = (0..states)
        .max_by(|&a, &b| best[a].total_cmp(&best[b]))
        .unwrap_or(0);
    let mut out = vec![None; np];
    for i in (0..np).rev() {
        let j = choice[i][mask] as usize;
        if j < nn {
            out[i] = Some(j);
            mask &= !(1 << j);
        }
    }
    out
}

fn assign_greedy(sim: &[Vec<f64>]) -> Vec<Option<usize>> {
    let np = sim.len();
    let nn = if np > 0 { sim[0].len() } else { 0 };
    let mut pairs: Vec<(usize, usize)> = (0..np)
        .flat_map(|i| (0..nn).map(move |j| (i, j)))
        .filter(|&(i, j)| sim[i][j] > 0.0)
        .collect();
    pairs.sort_by(|a, b| sim[b.0][b.1].total_cmp(&sim[a.0][a.1]));
    let mut out = vec![None; np];
    let mut used = vec![false; nn];
    for (i, j) in pairs {
        if out[i].is_none() && !used[j] {
            out[i] = Some(j);
            used[j] = true;
        }
    }
    out
}
