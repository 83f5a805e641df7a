//! Multi-channel matrix pencil (Hua & Sarkar 1990, the SVD-based "TLS" variant).
//!
//! Steps, for a record of `C` channels:
//! 1. validate; drop `transient_fraction` of the record;
//! 2. decimate by an integer factor `d` using block means of `d` samples (an FIR filter
//!    followed by down-sampling: an exponential `z0^n` stays an exponential `z0^(d m)`
//!    with a known complex gain `g = mean_k z0^k`, so poles are unchanged and the
//!    residues are divided by `g`); `d` gives about `target_samples` samples but keeps
//!    at least `min_samples_per_period` samples per period of `max_frequency_hz`;
//! 3. normalise each channel: subtract its mean, divide by the RMS of the remainder, so
//!    channels of very different scales weigh equally (a leftover constant is fitted
//!    as a real pole at `s ~ 0`);
//! 4. stack the `C` Hankel matrices `Y_c[r][j] = y_c[r + j]`, `r < N - L`, `j <= L`,
//!    into `Y` (`C (N - L)` x `(L + 1)`); its right singular vectors `V` and singular
//!    values come from the symmetric eigen-decomposition of the Gram matrix `Y^T Y`,
//!    which is assembled in `O(C L^2)` from the Hankel structure (mathematically the
//!    SVD of `Y`; nalgebra's dense SVD of the 1200 x 201 matrix alone takes ~40 ms,
//!    the Gram route a fraction of that; the test `gram_route_matches_dense_svd` checks
//!    the two agree). Singular values are sorted here, descending;
//! 5. keep `M` columns of `V` (rule in [`ModelOrder`]); `V1`/`V2` = `V` without its last
//!    / first row; the poles are the eigenvalues of `A = V1^+ V2` (`M` x `M`, same
//!    non-zero eigenvalues as `V2^T (V1^T)^+`); `s = ln z / dt`;
//! 6. residues by complex least squares on the Vandermonde matrix `z_i^n` (columns
//!    scaled to unit norm), all channels at once; relative RMS residual;
//! 7. per pole: energy share per channel, then the spurious-pole rules: a pole is
//!    reported only if its participation (largest share in any channel) is at least
//!    `min_participation`, `|zeta| <= max_abs_damping` and its frequency is below 0.8
//!    times the decimated Nyquist frequency; negative real `z` (Nyquist) are never
//!    reported; poles that grow or decay by more than `e^40` over the record are
//!    removed before the residue fit (they would ruin its conditioning).

use nalgebra::linalg::{Schur, SymmetricEigen};
use nalgebra::{Complex, DMatrix};

use super::{
    AperiodicPole, Identification, IdentifyError, ModelOrder, PencilOptions, Pole, SplitPole,
    SplitRecord, DAMPING_CONVENTION, SIGNIFICANT_PARTICIPATION,
};

type C64 = Complex<f64>;

/// Fewest samples per channel the pencil accepts (after transient drop and
/// decimation; each half of the split test needs as many).
pub(crate) const MIN_SAMPLES: usize = 24;

/// Relative frequency window for matching poles between fits.
const MATCH_REL: f64 = 0.1;

/// Poles that change by more than `e^MAX_LOG_RANGE` over the record are discarded.
const MAX_LOG_RANGE: f64 = 40.0;

/// Normalised, decimated record.
#[derive(Debug)]
struct Prepared {
    /// Channels, mean removed, unit RMS (zero for constant channels).
    y: Vec<Vec<f64>>,
    /// Sampling interval after decimation, s.
    dt_s: f64,
    /// Original sampling interval, s.
    dt_orig_s: f64,
    decimation: usize,
    t_start_s: f64,
    scales: Vec<f64>,
    /// Channel is non-constant.
    active: Vec<bool>,
}

impl Prepared {
    fn n(&self) -> usize {
        self.y[0].len()
    }
}

/// Right singular subspace of the stacked Hankel matrix.
#[derive(Debug)]
struct Subspace {
    /// Pencil parameter.
    l: usize,
    /// Singular values, descending.
    sv: Vec<f64>,
    /// `(L + 1)` x `k` leading right singular vectors, in the order of `sv`.
    v: DMatrix<f64>,
}

/// One fit at a given `(L, M)`.
#[derive(Debug, Clone)]
struct Fit {
    poles: Vec<Pole>,
    aperiodic: Vec<AperiodicPole>,
    residual_rel: f64,
    order: usize,
}

fn check_options(o: &PencilOptions) -> Result<(), IdentifyError> {
    let bad = |name, value: f64, reason| {
        Err(IdentifyError::BadOption {
            name,
            value,
            reason,
        })
    };
    if !(0.0..0.9).contains(&o.transient_fraction) {
        return bad(
            "transient_fraction",
            o.transient_fraction,
            "must be in [0, 0.9)",
        );
    }
    if o.target_samples < MIN_SAMPLES {
        return bad(
            "target_samples",
            o.target_samples as f64,
            "must be at least 24",
        );
    }
    if let Some(f) = o.max_frequency_hz {
        if !(f.is_finite() && f > 0.0) {
            return bad("max_frequency_hz", f, "must be finite and positive");
        }
    }
    if !(o.min_samples_per_period.is_finite() && o.min_samples_per_period >= 2.5) {
        return bad(
            "min_samples_per_period",
            o.min_samples_per_period,
            "must be >= 2.5",
        );
    }
    if !(0.2..=0.8).contains(&o.pencil_fraction) {
        return bad(
            "pencil_fraction",
            o.pencil_fraction,
            "must be in [0.2, 0.8]",
        );
    }
    if o.max_pencil < 8 {
        return bad("max_pencil", o.max_pencil as f64, "must be at least 8");
    }
    match o.order {
        ModelOrder::RelativeTolerance(t) if !(t > 0.0 && t < 1.0) => {
            return bad("order.RelativeTolerance", t, "must be in (0, 1)");
        }
        ModelOrder::Fixed(0) => return bad("order.Fixed", 0.0, "must be at least 1"),
        _ => {}
    }
    if !(o.noise_floor_factor.is_finite() && o.noise_floor_factor >= 0.0) {
        return bad(
            "noise_floor_factor",
            o.noise_floor_factor,
            "must be finite and >= 0",
        );
    }
    if o.max_order == 0 {
        return bad("max_order", 0.0, "must be at least 1");
    }
    if !(o.min_participation.is_finite() && (0.0..1.0).contains(&o.min_participation)) {
        return bad(
            "min_participation",
            o.min_participation,
            "must be in [0, 1)",
        );
    }
    if !(o.max_abs_damping.is_finite() && o.max_abs_damping > 0.0) {
        return bad("max_abs_damping", o.max_abs_damping, "must be positive");
    }
    Ok(())
}

/// Checks the record: channels present, equal lengths, finite samples, `dt_s > 0`.
pub(crate) fn validate(dt_s: f64, channels: &[&[f64]]) -> Result<usize, IdentifyError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(IdentifyError::BadTimeStep { dt_s });
    }
    let first = channels.first().ok_or(IdentifyError::EmptyRecord {
        what: "no channels",
    })?;
    let n = first.len();
    if n == 0 {
        return Err(IdentifyError::EmptyRecord {
            what: "channels have zero samples",
        });
    }
    for (c, ch) in channels.iter().enumerate() {
        if ch.len() != n {
            return Err(IdentifyError::LengthMismatch {
                channel: c,
                len: ch.len(),
                expected: n,
            });
        }
        if let Some((i, &v)) = ch.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IdentifyError::NonFinite {
                channel: c,
                index: i,
                value: v,
            });
        }
    }
    Ok(n)
}

fn prepare(
    dt_s: f64,
    channels: &[&[f64]],
    o: &PencilOptions,
    max_frequency_hz: Option<f64>,
) -> Result<Prepared, IdentifyError> {
    let n0 = channels[0].len();
    let i0 = (o.transient_fraction * n0 as f64).floor() as usize;
    let n1 = n0 - i0;
    let d_target = (n1 / o.target_samples).max(1);
    let d_max = match max_frequency_hz {
        Some(f) => ((1.0 / (o.min_samples_per_period * f * dt_s)).floor() as usize).max(1),
        None => usize::MAX,
    };
    let d = d_target.min(d_max);
    let n = n1 / d;
    if n < MIN_SAMPLES {
        return Err(IdentifyError::TooFewSamples {
            stage: "matrix pencil (after transient drop and decimation)",
            available: n,
            required: MIN_SAMPLES,
        });
    }
    let mut y = Vec::with_capacity(channels.len());
    let mut scales = Vec::with_capacity(channels.len());
    let mut active = Vec::with_capacity(channels.len());
    for ch in channels {
        let mut v: Vec<f64> = (0..n)
            .map(|m| {
                let b = &ch[i0 + m * d..i0 + (m + 1) * d];
                b.iter().sum::<f64>() / d as f64
            })
            .collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let mean_abs = v.iter().map(|x| x.abs()).sum::<f64>() / n as f64;
        v.iter_mut().for_each(|x| *x -= mean);
        // RMS computed on max-abs-scaled values (no overflow/underflow of the squares).
        let peak = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let rms = if peak > 0.0 && peak.is_finite() {
            peak * (v.iter().map(|x| (x / peak).powi(2)).sum::<f64>() / n as f64).sqrt()
        } else {
            0.0
        };
        if rms > 1e-12 * mean_abs && rms > 0.0 {
            v.iter_mut().for_each(|x| *x /= rms);
            scales.push(rms);
            active.push(true);
        } else {
            v.iter_mut().for_each(|x| *x = 0.0);
            scales.push(1.0);
            active.push(false);
        }
        y.push(v);
    }
    if !active.iter().any(|&a| a) {
        return Err(IdentifyError::ZeroSignal);
    }
    Ok(Prepared {
        y,
        dt_s: dt_s * d as f64,
        dt_orig_s: dt_s,
        decimation: d,
        t_start_s: i0 as f64 * dt_s,
        scales,
        active,
    })
}

/// Gram matrix `Y^T Y` of the stacked Hankel matrices of `y` (pencil `l`), from the
/// Hankel structure: `G[i+1][j+1] = G[i][j] + sum_c (y[R+i] y[R+j] - y[i] y[j])`.
fn hankel_gram(y: &[Vec<f64>], l: usize) -> DMatrix<f64> {
    let n = y[0].len();
    let rows = n - l;
    let p = l + 1;
    let mut g = DMatrix::<f64>::zeros(p, p);
    for j in 0..p {
        let mut s = 0.0;
        for ch in y {
            s += ch[..rows]
                .iter()
                .zip(&ch[j..j + rows])
                .map(|(a, b)| a * b)
                .sum::<f64>();
        }
        g[(0, j)] = s;
    }
    for i in 0..l {
        for j in i..l {
            let mut s = g[(i, j)];
            for ch in y {
                s += ch[rows + i] * ch[rows + j] - ch[i] * ch[j];
            }
            g[(i + 1, j + 1)] = s;
        }
    }
    for i in 0..p {
        for j in 0..i {
            g[(i, j)] = g[(j, i)];
        }
    }
    g
}

fn subspace(y: &[Vec<f64>], l: usize, keep: usize) -> Result<Subspace, IdentifyError> {
    let g = hankel_gram(y, l);
    let eig = SymmetricEigen::try_new(g, 1e-14, 10_000).ok_or(IdentifyError::Numerical {
        stage: "symmetric eigen-decomposition of the Hankel Gram matrix",
    })?;
    let mut idx: Vec<usize> = (0..l + 1).collect();
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let k = keep.min(l + 1);
    let sv: Vec<f64> = idx
        .iter()
        .map(|&i| eig.eigenvalues[i].max(0.0).sqrt())
        .collect();
    let mut v = DMatrix::<f64>::zeros(l + 1, k);
    for (col, &i) in idx.iter().take(k).enumerate() {
        v.set_column(col, &eig.eigenvectors.column(i));
    }
    Ok(Subspace { l, sv, v })
}

fn order_from_rule(sub: &Subspace, o: &PencilOptions) -> usize {
    let cap = o
        .max_order
        .min(sub.v.ncols())
        .min(sub.l.saturating_sub(1))
        .max(1);
    match o.order {
        ModelOrder::Fixed(m) => m.min(cap),
        ModelOrder::RelativeTolerance(tol) => {
            let s0 = sub.sv[0];
            // Noise floor: median of the singular values past `max_order` (those can
            // never be modelled, so they are noise), times `noise_floor_factor`.
            let tail = &sub.sv[o.max_order.min(sub.sv.len())..];
            let floor = if tail.len() >= 5 {
                o.noise_floor_factor * tail[tail.len() / 2]
            } else {
                0.0
            };
            let thr = (tol * s0).max(floor);
            sub.sv
                .iter()
                .take_while(|&&s| s >= thr)
                .count()
                .clamp(1, cap)
        }
    }
}

/// Eigenvalues `z` of `V1^+ V2` for the leading `m` singular vectors.
fn pencil_poles(sub: &Subspace, m: usize) -> Result<Vec<C64>, IdentifyError> {
    let l = sub.l;
    let vm = sub.v.columns(0, m);
    let v1 = vm.rows(0, l).into_owned();
    let v2 = vm.rows(1, l).into_owned();
    // Least squares V1 A = V2 by the normal equations: V1 is V' without one row, so
    // V1^T V1 = I - u u^T (u = the removed row, |u| < 1) is well conditioned.
    // (nalgebra's SVD solve was found to be inaccurate, ~4e-3, for such matrices whose
    // singular values are all ~1.)
    let gram = v1.transpose() * &v1;
    let rhs = v1.transpose() * &v2;
    let chol = gram.cholesky().ok_or(IdentifyError::Numerical {
        stage: "least squares V1 A = V2",
    })?;
    let a = chol.solve(&rhs);
    let schur = Schur::try_new(a, 1e-15, 10_000).ok_or(IdentifyError::Numerical {
        stage: "eigenvalues of the pencil matrix",
    })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Least-squares residues (`m` x `C`) of `y` on `z^n`; relative RMS residual.
fn residues(y: &[Vec<f64>], z: &[C64]) -> Result<(DMatrix<C64>, f64), IdentifyError> {
    let n = y[0].len();
    let m = z.len();
    let c = y.len();
    let mut vdm = DMatrix::<C64>::zeros(n, m);
    let mut norms = vec![0.0; m];
    for (i, &zi) in z.iter().enumerate() {
        let mut p = C64::new(1.0, 0.0);
        for k in 0..n {
            vdm[(k, i)] = p;
            p *= zi;
        }
        let nrm = vdm.column(i).norm();
        norms[i] = nrm;
        vdm.column_mut(i).unscale_mut(nrm);
    }
    let b = DMatrix::<C64>::from_fn(n, c, |k, ch| C64::new(y[ch][k], 0.0));
    // Householder QR of the column-scaled Vandermonde matrix: R h = Q^H b.
    let qr = vdm.clone().qr();
    let qb = qr.q().adjoint() * &b;
    let mut h = qr
        .r()
        .solve_upper_triangular(&qb)
        .ok_or(IdentifyError::Numerical {
            stage: "residue least squares (repeated poles)",
        })?;
    let r = &vdm * &h - &b;
    let num = r.iter().map(|v| v.norm_sqr()).sum::<f64>();
    let den = b.iter().map(|v| v.norm_sqr()).sum::<f64>();
    for i in 0..m {
        h.row_mut(i).unscale_mut(norms[i]);
    }
    Ok((h, (num / den.max(f64::MIN_POSITIVE)).sqrt()))
}

/// One fit at pencil `sub.l`, order `m`; `min_part` is the participation rule.
fn fit(
    prep: &Prepared,
    sub: &Subspace,
    m: usize,
    o: &PencilOptions,
    min_part: f64,
) -> Result<Fit, IdentifyError> {
    let n = prep.n();
    let mut z = pencil_poles(sub, m)?;
    z.retain(|zi| zi.norm() > 0.0 && (zi.norm().ln() * n as f64).abs() <= MAX_LOG_RANGE);
    if z.is_empty() {
        return Ok(Fit {
            poles: vec![],
            aperiodic: vec![],
            residual_rel: 1.0,
            order: m,
        });
    }
    let (h, residual_rel) = residues(&prep.y, &z)?;
    let nch = prep.y.len();
    // Energy of each pole's (real) contribution per channel.
    let is_real = |zi: &C64| zi.im.abs() <= 1e-12 * zi.norm();
    let mut energy = vec![vec![0.0; nch]; z.len()];
    for (i, &zi) in z.iter().enumerate() {
        if zi.im < 0.0 && !is_real(&zi) {
            continue; // counted with its conjugate
        }
        let factor = if is_real(&zi) { 1.0 } else { 2.0 };
        for ch in 0..nch {
            let hc = h[(i, ch)];
            let mut p = C64::new(1.0, 0.0);
            let mut e = 0.0;
            for _ in 0..n {
                let v = factor * (hc * p).re;
                e += v * v;
                p *= zi;
            }
            energy[i][ch] = e;
        }
    }
    let mut chan_total = vec![0.0; nch];
    for e in &energy {
        for ch in 0..nch {
            chan_total[ch] += e[ch];
        }
    }
    let grand: f64 = chan_total.iter().sum();
    let nyq_hz = 0.5 / prep.dt_s;
    let mut poles = Vec::new();
    let mut aperiodic = Vec::new();
    for (i, &zi) in z.iter().enumerate() {
        let real = is_real(&zi);
        if zi.im < 0.0 && !real {
            continue;
        }
        if real && zi.re < 0.0 {
            continue; // Nyquist-frequency artefact
        }
        let participation = (0..nch)
            .filter(|&ch| prep.active[ch] && chan_total[ch] > 0.0)
            .map(|ch| energy[i][ch] / chan_total[ch])
            .fold(0.0, f64::max);
        if participation < min_part {
            continue;
        }
        let s = if real {
            C64::new(zi.re.ln() / prep.dt_s, 0.0)
        } else {
            zi.ln() / prep.dt_s
        };
        // Undo block-mean gain and the normalisation.
        let z0 = (s * prep.dt_orig_s).exp();
        let mut g = C64::new(0.0, 0.0);
        let mut p = C64::new(1.0, 0.0);
        for _ in 0..prep.decimation {
            g += p;
            p *= z0;
        }
        g /= prep.decimation as f64;
        if real {
            let shape = (0..nch)
                .map(|ch| (h[(i, ch)] / g).re * prep.scales[ch])
                .collect();
            aperiodic.push(AperiodicPole {
                growth_rate_1_s: s.re,
                shape,
                participation,
            });
            continue;
        }
        let frequency_hz = s.im / (2.0 * std::f64::consts::PI);
        let damping_ratio = -s.re / s.norm();
        if frequency_hz > 0.8 * nyq_hz || damping_ratio.abs() > o.max_abs_damping {
            continue;
        }
        let shape = (0..nch)
            .map(|ch| {
                let r = h[(i, ch)] / g * prep.scales[ch];
                (r.re, r.im)
            })
            .collect();
        let energy_share = energy[i].iter().sum::<f64>() / grand.max(f64::MIN_POSITIVE);
        poles.push(Pole {
            frequency_hz,
            damping_ratio,
            growth_rate_1_s: s.re,
            damping_ratio_spread: 0.0,
            frequency_hz_spread: 0.0,
            refits_run: 0,
            refits_matched: 0,
            shape,
            participation,
            energy_share,
        });
    }
    poles.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(Fit {
        poles,
        aperiodic,
        residual_rel,
        order: m,
    })
}

/// Index of the pole in `cands` nearest in frequency to `f_hz`, within `MATCH_REL`.
fn match_pole(f_hz: f64, cands: &[Pole]) -> Option<usize> {
    cands
        .iter()
        .enumerate()
        .map(|(i, p)| (i, (p.frequency_hz - f_hz).abs()))
        .filter(|&(_, d)| d <= MATCH_REL * f_hz)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

fn pencil_size(n: usize, frac: f64, o: &PencilOptions) -> usize {
    ((frac * n as f64).round() as usize)
        .clamp(2, n - 2)
        .min(o.max_pencil)
}

/// Fit at `L = pencil_fraction N` plus, if requested, the refits at `M +- 2` and
/// `L = N/3` (precisely `2L/3`, which differs only when `L` is capped by `max_pencil`);
/// fills the spreads. The `M - 2` refit is skipped when it could not hold every
/// reported pole (`M - 2 < 2 (oscillatory) + (aperiodic)`): it would drop a real mode
/// rather than measure the uncertainty. Refits use a participation threshold ten times
/// lower so that a weak mode is still found; poles are matched by nearest frequency
/// within 10 %. Returns the fit, its relative singular values and `L`.
fn fit_with_uncertainty(
    prep: &Prepared,
    o: &PencilOptions,
    fixed_order: Option<usize>,
) -> Result<(Fit, Vec<f64>, usize), IdentifyError> {
    let n = prep.n();
    let l = pencil_size(n, o.pencil_fraction, o);
    let keep = o.max_order + 2;
    let sub = subspace(&prep.y, l, keep)?;
    let m = match fixed_order {
        Some(m) => m.min(sub.v.ncols()).min(l - 1).max(1),
        None => order_from_rule(&sub, o),
    };
    let mut main = fit(prep, &sub, m, o, o.min_participation)?;
    if o.uncertainty {
        let refit_part = o.min_participation * 0.1;
        let needed = 2 * main.poles.len() + main.aperiodic.len();
        let mut refits = Vec::new();
        if m >= needed + 2 && m > 2 {
            refits.push(fit(prep, &sub, m - 2, o, refit_part)?);
        }
        if m + 2 <= sub.v.ncols() && m + 2 < l {
            refits.push(fit(prep, &sub, m + 2, o, refit_part)?);
        }
        // L = N/3 (2/3 of L, the same when L = N/2 is not capped by max_pencil).
        let l3 = ((2.0 * l as f64 / 3.0).round() as usize).max(2);
        if l3 > m + 1 && l3 != l {
            let sub3 = subspace(&prep.y, l3, m + 1)?;
            refits.push(fit(prep, &sub3, m.min(sub3.v.ncols()), o, refit_part)?);
        }
        for p in &mut main.poles {
            p.refits_run = refits.len() as u32;
            for r in &refits {
                if let Some(j) = match_pole(p.frequency_hz, &r.poles) {
                    let q = &r.poles[j];
                    p.refits_matched += 1;
                    p.damping_ratio_spread = p
                        .damping_ratio_spread
                        .max((q.damping_ratio - p.damping_ratio).abs());
                    p.frequency_hz_spread = p
                        .frequency_hz_spread
                        .max((q.frequency_hz - p.frequency_hz).abs());
                }
            }
        }
    }
    let s0 = sub.sv[0].max(f64::MIN_POSITIVE);
    let svr = sub.sv.iter().take(keep).map(|s| s / s0).collect();
    Ok((main, svr, l))
}

fn half(prep: &Prepared, first: bool) -> Prepared {
    let n = prep.n();
    let h = n / 2;
    let start = if first { 0 } else { n - h };
    Prepared {
        y: prep
            .y
            .iter()
            .map(|c| c[start..start + h].to_vec())
            .collect(),
        dt_s: prep.dt_s,
        dt_orig_s: prep.dt_orig_s,
        decimation: prep.decimation,
        t_start_s: prep.t_start_s + start as f64 * prep.dt_s,
        scales: prep.scales.clone(),
        active: prep.active.clone(),
    }
}

fn split_test(
    prep: &Prepared,
    o: &PencilOptions,
    main: &Fit,
) -> Result<Option<SplitRecord>, IdentifyError> {
    if prep.n() / 2 < MIN_SAMPLES {
        return Ok(None);
    }
    // Same model order as the full record; lower participation threshold so that a
    // mode weak in one half is still found there.
    let oh = PencilOptions {
        min_participation: o.min_participation * 0.1,
        uncertainty: true,
        ..o.clone()
    };
    let (f1, _, _) = fit_with_uncertainty(&half(prep, true), &oh, Some(main.order))?;
    let (f2, _, _) = fit_with_uncertainty(&half(prep, false), &oh, Some(main.order))?;
    let amp = |p: &Pole| p.shape.iter().map(|(a, b)| a.hypot(*b)).sum::<f64>();
    let mut poles = Vec::with_capacity(main.poles.len());
    let mut any = false;
    for p in &main.poles {
        let a = match_pole(p.frequency_hz, &f1.poles).map(|i| &f1.poles[i]);
        let b = match_pole(p.frequency_hz, &f2.poles).map(|i| &f2.poles[i]);
        let spread =
            a.map_or(0.0, |q| q.damping_ratio_spread) + b.map_or(0.0, |q| q.damping_ratio_spread);
        let threshold = (3.0 * spread).max(0.003);
        let dependent = match (a, b) {
            (Some(a), Some(b)) => (a.damping_ratio - b.damping_ratio).abs() > threshold,
            _ => false,
        };
        if dependent && p.participation >= SIGNIFICANT_PARTICIPATION {
            any = true;
        }
        poles.push(SplitPole {
            frequency_hz: p.frequency_hz,
            damping_ratio_first: a.map(|q| q.damping_ratio),
            damping_ratio_second: b.map(|q| q.damping_ratio),
            amplitude_ratio: match (a, b) {
                (Some(a), Some(b)) if amp(a) > 0.0 => Some(amp(b) / amp(a)),
                _ => None,
            },
            threshold,
            amplitude_dependent: dependent,
        });
    }
    Ok(Some(SplitRecord {
        poles,
        amplitude_dependent: any,
    }))
}

/// Identifies the poles of a uniformly sampled multi-channel record with the
/// multi-channel matrix pencil (see the module docs for the algorithm and the
/// spurious-pole rules, [`super::DAMPING_CONVENTION`] for the sign convention).
///
/// `dt_s`: sampling interval, s. `channels`: one slice per generalised coordinate, all
/// of equal length.
pub fn identify(
    dt_s: f64,
    channels: &[&[f64]],
    opts: &PencilOptions,
) -> Result<Identification, IdentifyError> {
    check_options(opts)?;
    validate(dt_s, channels)?;
    let mut fmax = opts.max_frequency_hz;
    let mut attempt = 0;
    loop {
        let prep = prepare(dt_s, channels, opts, fmax)?;
        let (main, svr, l) = fit_with_uncertainty(&prep, opts, None)?;
        // Fastest significant pole under-sampled: decimate less and fit again (once).
        let fast = main
            .poles
            .iter()
            .filter(|p| p.participation >= SIGNIFICANT_PARTICIPATION)
            .map(|p| p.frequency_hz)
            .fold(0.0, f64::max);
        if opts.max_frequency_hz.is_none()
            && attempt == 0
            && prep.decimation > 1
            && fast * opts.min_samples_per_period * prep.dt_s > 1.0
        {
            fmax = Some(fast * 1.1);
            attempt += 1;
            continue;
        }
        let split = if opts.split {
            split_test(&prep, opts, &main)?
        } else {
            None
        };
        return Ok(Identification {
            convention: DAMPING_CONVENTION.to_string(),
            poles: main.poles,
            aperiodic: main.aperiodic,
            residual_rel: main.residual_rel,
            order: main.order,
            pencil: l,
            samples_used: prep.n(),
            decimation: prep.decimation,
            dt_used_s: prep.dt_s,
            t_start_s: prep.t_start_s,
            channel_scales: prep.scales,
            singular_values_rel: svr,
            split,
        });
    }
}

#[cfg(test)]
pub(crate) mod internal {
    //! Test hooks: the dense-SVD reference for the Gram route.
    use super::*;

    /// Stacked Hankel matrix of `y` with pencil `l`.
    fn stacked_hankel(y: &[Vec<f64>], l: usize) -> DMatrix<f64> {
        let rows = y[0].len() - l;
        let mut h = DMatrix::<f64>::zeros(rows * y.len(), l + 1);
        for (c, ch) in y.iter().enumerate() {
            for r in 0..rows {
                for j in 0..=l {
                    h[(c * rows + r, j)] = ch[r + j];
                }
            }
        }
        h
    }

    /// (singular values, poles z at order m) by the dense SVD of the explicit stacked
    /// Hankel matrix and by the Gram route used in production.
    #[allow(clippy::type_complexity)]
    pub fn dense_vs_gram(
        y: &[Vec<f64>],
        l: usize,
        m: usize,
    ) -> ((Vec<f64>, Vec<C64>), (Vec<f64>, Vec<C64>)) {
        let svd = stacked_hankel(y, l).svd(false, true);
        let vt = svd.v_t.expect("v requested");
        let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
        idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let mut v = DMatrix::<f64>::zeros(l + 1, m);
        for (c, &i) in idx.iter().take(m).enumerate() {
            v.set_column(c, &vt.row(i).transpose());
        }
        let dense = Subspace {
            l,
            sv: idx.iter().map(|&i| svd.singular_values[i]).collect(),
            v,
        };
        let gram = subspace(y, l, m).expect("gram subspace");
        let zd = pencil_poles(&dense, m).expect("dense poles");
        let zg = pencil_poles(&gram, m).expect("gram poles");
        ((dense.sv, zd), (gram.sv, zg))
    }
}
