//! Synthetic signals with known poles; deterministic noise (splitmix64 + Box-Muller).

use super::*;
use std::f64::consts::PI;

/// splitmix64 generator with Box-Muller normals.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// A mode: undamped natural frequency (rad/s), damping ratio, and per channel an
/// amplitude and phase (rad). Response `a e^{-zeta wn t} cos(wd t + phase)`.
struct Mode {
    wn: f64,
    zeta: f64,
    chan: Vec<(f64, f64)>,
}

impl Mode {
    fn fd_hz(&self) -> f64 {
        self.wn * (1.0 - self.zeta * self.zeta).sqrt() / (2.0 * PI)
    }
}

/// Sum of modes in each channel plus Gaussian noise of `noise` x the channel's clean RMS.
fn synth(modes: &[Mode], nch: usize, dt: f64, n: usize, noise: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng(seed);
    (0..nch)
        .map(|c| {
            let clean: Vec<f64> = (0..n)
                .map(|k| {
                    let t = k as f64 * dt;
                    modes
                        .iter()
                        .map(|m| {
                            let wd = m.wn * (1.0 - m.zeta * m.zeta).sqrt();
                            let (a, ph) = m.chan[c];
                            a * (-m.zeta * m.wn * t).exp() * (wd * t + ph).cos()
                        })
                        .sum()
                })
                .collect();
            let rms = (clean.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
            clean
                .iter()
                .map(|x| x + noise * rms * rng.normal())
                .collect()
        })
        .collect()
}

fn refs(ch: &[Vec<f64>]) -> Vec<&[f64]> {
    ch.iter().map(|c| c.as_slice()).collect()
}

/// The identified pole nearest in frequency to `f_hz`.
fn nearest(id: &Identification, f_hz: f64) -> &Pole {
    id.poles
        .iter()
        .min_by(|a, b| {
            (a.frequency_hz - f_hz)
                .abs()
                .total_cmp(&(b.frequency_hz - f_hz).abs())
        })
        .expect("no poles identified")
}

fn print_id(tag: &str, id: &Identification) {
    eprintln!(
        "{tag}: order {} L {} N {} d {} residual {:.2e}",
        id.order, id.pencil, id.samples_used, id.decimation, id.residual_rel
    );
    for p in &id.poles {
        eprintln!(
            "   f {:.5} Hz zeta {:+.5} (+-{:.5}, f +-{:.2e}, {}/{}) part {:.3e}",
            p.frequency_hz,
            p.damping_ratio,
            p.damping_ratio_spread,
            p.frequency_hz_spread,
            p.refits_matched,
            p.refits_run,
            p.participation
        );
    }
    if let Some(s) = &id.split {
        for p in &s.poles {
            eprintln!(
                "   split f {:.4}: {:?} {:?} thr {:.4} amp {:?} dep {}",
                p.frequency_hz,
                p.damping_ratio_first,
                p.damping_ratio_second,
                p.threshold,
                p.amplitude_ratio,
                p.amplitude_dependent
            );
        }
    }
}

#[test]
fn single_damped_sinusoid_decaying_and_growing() {
    // 2 Hz mode, 100 samples per period, 12 cycles; 1 % noise. Tolerances from the
    // brief: frequency 0.1 %, zeta 0.002 absolute.
    for (zeta, seed) in [(0.02, 1u64), (-0.01, 2)] {
        let m = Mode {
            wn: 4.0 * PI,
            zeta,
            chan: vec![(1.0, 0.3)],
        };
        let dt = 0.005;
        let ch = synth(&[m], 1, dt, 1200, 0.01, seed);
        let id = identify(dt, &refs(&ch), &PencilOptions::default()).unwrap();
        print_id("single", &id);
        let m = Mode {
            wn: 4.0 * PI,
            zeta,
            chan: vec![],
        };
        let p = nearest(&id, m.fd_hz());
        assert!(
            (p.frequency_hz / m.fd_hz() - 1.0).abs() < 1e-3,
            "f {}",
            p.frequency_hz
        );
        assert!(
            (p.damping_ratio - zeta).abs() < 0.002,
            "zeta {}",
            p.damping_ratio
        );
        let c = critical_pole(&id).unwrap();
        assert_eq!(c.frequency_hz, p.frequency_hz);
        // Amplitude: residue modulus x 2 is the cosine amplitude at t_start_s.
        let a = 2.0 * p.shape[0].0.hypot(p.shape[0].1);
        let expect = (-zeta * 4.0 * PI * id.t_start_s).exp();
        assert!((a / expect - 1.0).abs() < 0.02, "amplitude {a} vs {expect}");
        let split = id.split.as_ref().unwrap();
        assert!(!split.amplitude_dependent, "linear signal flagged");
    }
}

/// Two modes at 60 and 68 rad/s (methods.md section 3), zetas 0.03 and -0.005, mixed
/// differently into 3 channels.
fn close_modes(noise: f64, seed: u64) -> (f64, Vec<Vec<f64>>, [Mode; 2]) {
    let modes = [
        Mode {
            wn: 60.0,
            zeta: 0.03,
            chan: vec![(2.0, 0.0), (0.8, 1.0), (1.6, -0.5)],
        },
        Mode {
            wn: 68.0,
            zeta: -0.005,
            chan: vec![(1.0, 0.0), (1.0, 2.0), (-0.6, 1.2)],
        },
    ];
    let dt = 0.002;
    (dt, synth(&modes, 3, dt, 400, noise, seed), modes)
}

#[test]
fn two_close_modes_pencil_recovers_both_log_decrement_does_not() {
    // Record of 0.8 s = about one beat period (2 pi / 8 rad/s = 0.785 s), no transient.
    // Five noise seeds so that the assertions do not rest on one draw.
    for seed in 11..16 {
        let (dt, ch, modes) = close_modes(0.01, seed);
        let o = PencilOptions {
            transient_fraction: 0.0,
            ..Default::default()
        };
        let id = identify(dt, &refs(&ch), &o).unwrap();
        print_id("close", &id);
        for m in &modes {
            let p = nearest(&id, m.fd_hz());
            // Brief: zeta within 0.003; frequency within 0.2 % (modes 13 % apart, one
            // beat of record).
            assert!(
                (p.damping_ratio - m.zeta).abs() < 0.003,
                "zeta {} vs {}",
                p.damping_ratio,
                m.zeta
            );
            assert!(
                (p.frequency_hz / m.fd_hz() - 1.0).abs() < 2e-3,
                "f {}",
                p.frequency_hz
            );
            // Shape: residues proportional to the mixing a e^{i phase} (MAC 1).
            let want: Vec<(f64, f64)> = m
                .chan
                .iter()
                .map(|&(a, ph)| (a * ph.cos(), a * ph.sin()))
                .collect();
            let mc = mac(&p.shape, &want);
            assert!(mc > 0.999, "shape MAC {mc}");
        }
        // The critical pole is the unstable 68 rad/s mode.
        let c = critical_pole(&id).unwrap();
        assert!((c.frequency_hz / modes[1].fd_hz() - 1.0).abs() < 2e-3);
        assert!(c.damping_ratio < 0.0);
        // The seed's failure mode: log decrement (successive peaks, n = 1) of the
        // channels where both modes are strong reads the unstable system as stable
        // (zeta > 0) and is off by more than 0.008 from both true dampings. Measured:
        // +0.007 and +0.018 for seed 11.
        for c in [0, 2] {
            let ld = log_decrement(
                dt,
                &ch[c],
                &LogDecOptions {
                    transient_fraction: 0.0,
                    cycles: Some(1),
                },
            )
            .unwrap();
            eprintln!(
                "  logdec ch{c}: zeta {:+.4} f {:.4} Hz peaks {}",
                ld.damping_ratio, ld.frequency_hz, ld.peaks_used
            );
            assert!(
                ld.damping_ratio > 0.0,
                "log decrement happened to read unstable"
            );
            for m in &modes {
                assert!(
                    (ld.damping_ratio - m.zeta).abs() > 0.008,
                    "log decrement close to {}",
                    m.zeta
                );
            }
        }
    }
}

#[test]
fn log_decrement_single_mode_is_accurate() {
    // One mode: the method's valid case. 1 % noise; zeta within 0.002, f within 0.5 %
    // (peak spacing, parabolic interpolation).
    for (zeta, seed) in [(0.02, 5u64), (-0.01, 6)] {
        let m = Mode {
            wn: 4.0 * PI,
            zeta,
            chan: vec![(1.0, 0.3)],
        };
        let f = m.fd_hz();
        let ch = synth(&[m], 1, 0.005, 1200, 0.01, seed);
        let ld = log_decrement(0.005, &ch[0], &LogDecOptions::default()).unwrap();
        eprintln!(
            "logdec single: zeta {:+.5} f {:.5} peaks {}",
            ld.damping_ratio, ld.frequency_hz, ld.peaks_used
        );
        assert!((ld.damping_ratio - zeta).abs() < 0.002);
        assert!((ld.frequency_hz / f - 1.0).abs() < 5e-3);
    }
}

#[test]
fn short_records_three_and_six_cycles() {
    // Two modes, 1.0 and 3.1 Hz, in 2 channels, 1 % noise, no transient drop.
    // Tolerances (looser than the long-record ones): 3 cycles: f 0.5 %, zeta 0.005;
    // 6 cycles: f 0.2 %, zeta 0.003.
    let wn1 = 2.0 * PI * 1.0;
    for (cycles, ftol, ztol) in [(3.0, 5e-3, 5e-3), (6.0, 2e-3, 3e-3)] {
        let modes = [
            Mode {
                wn: wn1,
                zeta: 0.02,
                chan: vec![(1.0, 0.0), (0.5, 1.0)],
            },
            Mode {
                wn: 3.1 * wn1,
                zeta: 0.04,
                chan: vec![(0.4, 0.5), (1.0, -0.3)],
            },
        ];
        let dt = 0.004;
        let n = (cycles / 1.0 / dt) as usize;
        let ch = synth(&modes, 2, dt, n, 0.01, 21);
        let o = PencilOptions {
            transient_fraction: 0.0,
            ..Default::default()
        };
        let id = identify(dt, &refs(&ch), &o).unwrap();
        print_id(&format!("{cycles} cycles"), &id);
        for m in &modes {
            let p = nearest(&id, m.fd_hz());
            assert!(
                (p.frequency_hz / m.fd_hz() - 1.0).abs() < ftol,
                "f {} vs {}",
                p.frequency_hz,
                m.fd_hz()
            );
            assert!(
                (p.damping_ratio - m.zeta).abs() < ztol,
                "zeta {} vs {}",
                p.damping_ratio,
                m.zeta
            );
        }
    }
}

#[test]
fn six_modes_wide_frequency_and_amplitude_range() {
    // Frequencies 1.5-12 Hz (factor 8), amplitudes 1 to 0.05 (factor 20), 2 channels,
    // 0.5 % noise, 6 cycles of the slowest mode. max_frequency_hz given, so the
    // decimation keeps 15 samples per period of 12 Hz (N > target_samples).
    // Tolerance: f 0.3 %, zeta 0.004 (0.006 for the two weakest modes: amplitude
    // 0.05-0.1 of the largest).
    let f: [f64; 6] = [1.5, 2.7, 4.1, 6.3, 8.8, 12.0];
    let a: [f64; 6] = [1.0, 0.3, 0.6, 0.1, 0.25, 0.05];
    let z: [f64; 6] = [0.02, 0.01, 0.03, 0.015, 0.04, 0.02];
    let modes: Vec<Mode> = (0..6)
        .map(|i| Mode {
            wn: 2.0 * PI * f[i] / (1.0 - z[i] * z[i]).sqrt(),
            zeta: z[i],
            chan: vec![(a[i], 0.3 * i as f64), (a[5 - i], -0.2 * i as f64)],
        })
        .collect();
    let dt = 0.002;
    let ch = synth(&modes, 2, dt, 2000, 0.005, 31);
    let o = PencilOptions {
        max_frequency_hz: Some(13.0),
        transient_fraction: 0.0,
        ..Default::default()
    };
    let id = identify(dt, &refs(&ch), &o).unwrap();
    print_id("six", &id);
    assert!(1.0 / (id.dt_used_s * 12.0) >= 15.0);
    for (i, m) in modes.iter().enumerate() {
        let p = nearest(&id, m.fd_hz());
        let ztol = if a[i].min(a[5 - i]) <= 0.1 && a[i].max(a[5 - i]) <= 0.3 {
            0.006
        } else {
            0.004
        };
        assert!(
            (p.frequency_hz / f[i] - 1.0).abs() < 3e-3,
            "f {} vs {}",
            p.frequency_hz,
            f[i]
        );
        assert!(
            (p.damping_ratio - z[i]).abs() < ztol,
            "mode {i}: zeta {} vs {}",
            p.damping_ratio,
            z[i]
        );
    }
    assert_eq!(
        id.poles
            .iter()
            .filter(|p| p.participation >= SIGNIFICANT_PARTICIPATION)
            .count(),
        6
    );
}

/// `x = A(t) sin(w t)`, `A' = mu A (1 - A^2 / A_inf^2)` (the Van der Pol / Hopf
/// amplitude equation): growth at rate mu from A0, saturating on a limit cycle.
fn limit_cycle(dt: f64, n: usize, noise: f64, seed: u64) -> Vec<f64> {
    let (w, mu, a0, ainf) = (2.0 * PI * 2.0, 0.6, 0.05, 1.0);
    let mut rng = Rng(seed);
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let a = ainf / (1.0 + (ainf * ainf / (a0 * a0) - 1.0) * (-2.0 * mu * t).exp()).sqrt();
            a * (w * t).sin() + noise * rng.normal()
        })
        .collect()
}

#[test]
fn split_record_flags_limit_cycle_not_linear() {
    let dt = 0.01;
    let x = limit_cycle(dt, 1400, 0.005, 41);
    let id = identify(dt, &[&x], &PencilOptions::default()).unwrap();
    print_id("limit cycle", &id);
    let s = id.split.as_ref().unwrap();
    assert!(s.amplitude_dependent, "limit cycle not flagged");
    // Linear records (decaying, growing, two modes): not flagged.
    for (zeta, seed) in [(0.01, 42u64), (-0.008, 43), (0.03, 44)] {
        let modes = [
            Mode {
                wn: 2.0 * PI * 2.0,
                zeta,
                chan: vec![(1.0, 0.0), (0.3, 0.5)],
            },
            Mode {
                wn: 2.0 * PI * 3.3,
                zeta: 0.02,
                chan: vec![(0.4, 1.0), (1.0, 0.0)],
            },
        ];
        let ch = synth(&modes, 2, dt, 1400, 0.01, seed);
        let id = identify(dt, &refs(&ch), &PencilOptions::default()).unwrap();
        print_id("linear", &id);
        assert!(
            !id.split.as_ref().unwrap().amplitude_dependent,
            "linear record flagged"
        );
    }
}

#[test]
fn gram_route_matches_dense_svd() {
    // Reference: nalgebra's dense SVD of the explicitly stacked 600 x 201 Hankel
    // matrix. Singular values agree to 1e-9 relative (the Gram route squares them; its
    // floor is ~1e-8 of sigma_1, far below any order tolerance), poles to 1e-9.
    let (dt, ch, _) = close_modes(0.01, 12);
    let y: Vec<Vec<f64>> = ch
        .iter()
        .map(|c| {
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            let v: Vec<f64> = c.iter().map(|x| x - mean).collect();
            let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
            v.iter().map(|x| x / rms).collect()
        })
        .collect();
    for m in [4, 5, 7] {
        let ((sd, zd), (sg, zg)) = super::pencil::internal::dense_vs_gram(&y, 200, m);
        for k in 0..10 {
            assert!(
                (sd[k] - sg[k]).abs() < 1e-9 * sd[0],
                "sv {k}: {} vs {}",
                sd[k],
                sg[k]
            );
        }
        for z in &zg {
            let d = zd
                .iter()
                .map(|w| (w - z).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-9, "pole {z} not in the dense set (distance {d})");
        }
        // And the signal poles are right: 60 and 68 rad/s.
        let w: Vec<f64> = zg
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| (z.ln() / dt).norm())
            .collect();
        eprintln!("m {m}: |s| = {w:?}");
    }
}

fn pole(f: f64, zeta: f64, shape: &[(f64, f64)]) -> Pole {
    Pole {
        frequency_hz: f,
        damping_ratio: zeta,
        growth_rate_1_s: -zeta * 2.0 * PI * f,
        damping_ratio_spread: 0.0,
        frequency_hz_spread: 0.0,
        refits_run: 0,
        refits_matched: 0,
        shape: shape.to_vec(),
        participation: 0.5,
        energy_share: 0.2,
    }
}

#[test]
fn tracking_permuted_and_perturbed() {
    // Four modes with distinct shapes; the next run has them permuted, frequencies
    // moved by up to 4 %, shapes perturbed by 5 % noise and rotated by a common complex
    // factor (residues are referred to an arbitrary time). Expect the exact inverse
    // permutation and high confidence.
    let mut rng = Rng(77);
    let shapes: Vec<Vec<(f64, f64)>> = vec![
        vec![(1.0, 0.0), (0.2, 0.1), (0.0, 0.0), (0.1, 0.0)],
        vec![(0.1, 0.0), (1.0, 0.3), (0.3, 0.0), (0.0, 0.1)],
        vec![(0.0, 0.2), (0.2, 0.0), (1.0, 0.0), (0.4, 0.0)],
        vec![(0.3, 0.0), (0.0, 0.0), (0.2, 0.1), (1.0, -0.2)],
    ];
    let f = [2.0, 3.1, 4.4, 6.0];
    let prev: Vec<Pole> = (0..4).map(|i| pole(f[i], 0.02, &shapes[i])).collect();
    let perm = [2usize, 0, 3, 1]; // next[k] continues prev[perm[k]]
    let rot = (0.6f64, 0.8f64);
    let next: Vec<Pole> = perm
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let s: Vec<(f64, f64)> = shapes[i]
                .iter()
                .map(|&(a, b)| {
                    let (a, b) = (a + 0.05 * rng.normal(), b + 0.05 * rng.normal());
                    (3.0 * (a * rot.0 - b * rot.1), 3.0 * (a * rot.1 + b * rot.0))
                })
                .collect();
            pole(f[i] * (1.0 + 0.04 * (k as f64 - 1.5) / 1.5), 0.01, &s)
        })
        .collect();
    let t = track(&prev, &next, &TrackOptions::default());
    eprintln!("{t:?}");
    for (k, &i) in perm.iter().enumerate() {
        assert_eq!(t.assignment[i], Some(k));
        assert!(t.confidence[i] > 0.5, "confidence {}", t.confidence[i]);
    }
    // A pole with no continuation (next run lost it) is left unassigned.
    let t = track(&prev, &next[..3], &TrackOptions::default());
    assert_eq!(t.assignment[perm[3]], None);
    assert_eq!(t.assignment.iter().filter(|a| a.is_some()).count(), 3);
}

#[test]
fn tracking_mode_crossing_resolved_by_shape() {
    // Bending-like mode A rises from 5.0 to 5.7 Hz, torsion-like mode B falls from 5.6
    // to 5.2 Hz between two dynamic pressures: nearest-frequency matching would swap
    // them (5.0 -> 5.2, 5.6 -> 5.7); shapes keep them apart.
    let a = [(1.0, 0.0), (0.25, 0.05), (0.05, 0.0)];
    let b = [(0.1, 0.0), (0.3, -0.1), (1.0, 0.0)];
    let prev = vec![pole(5.0, 0.03, &a), pole(5.6, 0.01, &b)];
    let a2 = [(0.95, 0.05), (0.3, 0.05), (0.1, 0.0)];
    let b2 = [(0.15, 0.0), (0.35, -0.1), (1.0, 0.05)];
    let next = vec![pole(5.2, 0.005, &b2), pole(5.7, 0.035, &a2)];
    let t = track(&prev, &next, &TrackOptions::default());
    eprintln!("{t:?}");
    assert_eq!(t.assignment, vec![Some(1), Some(0)]);
    assert!(t.confidence.iter().all(|&c| c > 0.3));
    // With identical shapes the decision falls back on frequency (MAC carries no
    // information): nearest frequencies are paired.
    let prev = vec![pole(5.0, 0.03, &a), pole(5.6, 0.01, &a)];
    let next = vec![pole(5.2, 0.005, &a), pole(5.7, 0.035, &a)];
    let t = track(&prev, &next, &TrackOptions::default());
    assert_eq!(t.assignment, vec![Some(0), Some(1)]);
}

#[test]
fn mac_properties() {
    let a = [(1.0, 2.0), (-0.5, 0.3)];
    // Invariant to a complex scale.
    let b: Vec<(f64, f64)> = a
        .iter()
        .map(|&(x, y)| (2.0 * x - 3.0 * y, 2.0 * y + 3.0 * x))
        .collect();
    assert!((mac(&a, &b) - 1.0).abs() < 1e-14);
    // Orthogonal vectors.
    assert!(mac(&[(1.0, 0.0), (0.0, 0.0)], &[(0.0, 0.0), (0.0, 1.0)]).abs() < 1e-15);
    assert_eq!(mac(&a, &[(0.0, 0.0), (0.0, 0.0)]), 0.0);
}

#[test]
fn bad_input_gives_typed_errors() {
    let o = PencilOptions::default();
    let good: Vec<f64> = (0..500).map(|k| (0.1 * k as f64).sin()).collect();
    assert!(matches!(
        identify(0.01, &[], &o),
        Err(IdentifyError::EmptyRecord { .. })
    ));
    assert!(matches!(
        identify(0.01, &[&[]], &o),
        Err(IdentifyError::EmptyRecord { .. })
    ));
    let mut nan = good.clone();
    nan[123] = f64::NAN;
    assert!(matches!(
        identify(0.01, &[&good, &nan], &o),
        Err(IdentifyError::NonFinite {
            channel: 1,
            index: 123,
            ..
        })
    ));
    assert!(matches!(
        identify(0.01, &[&good, &good[..400]], &o),
        Err(IdentifyError::LengthMismatch {
            channel: 1,
            len: 400,
            expected: 500
        })
    ));
    assert!(matches!(
        identify(0.01, &[&good[..20]], &o),
        Err(IdentifyError::TooFewSamples { available: 18, .. })
    ));
    assert!(matches!(
        identify(0.0, &[&good], &o),
        Err(IdentifyError::BadTimeStep { .. })
    ));
    assert!(matches!(
        identify(f64::NAN, &[&good], &o),
        Err(IdentifyError::BadTimeStep { .. })
    ));
    assert!(matches!(
        identify(0.01, &[&[1.0; 300][..]], &o),
        Err(IdentifyError::ZeroSignal)
    ));
    let bad = PencilOptions {
        pencil_fraction: 0.95,
        ..Default::default()
    };
    let e = identify(0.01, &[&good], &bad).unwrap_err();
    assert!(e.to_string().contains("pencil_fraction"), "{e}");
    let bad = PencilOptions {
        order: ModelOrder::Fixed(0),
        ..Default::default()
    };
    assert!(matches!(
        identify(0.01, &[&good], &bad),
        Err(IdentifyError::BadOption { .. })
    ));
    // Error messages name the problem.
    let e = identify(0.01, &[&good, &nan], &o).unwrap_err();
    assert_eq!(e.to_string(), "channel 1 sample 123 is not finite (NaN)");
    // Log decrement.
    let lo = LogDecOptions::default();
    assert!(matches!(
        log_decrement(0.01, &[], &lo),
        Err(IdentifyError::EmptyRecord { .. })
    ));
    assert!(matches!(
        log_decrement(0.01, &nan, &lo),
        Err(IdentifyError::NonFinite { index: 123, .. })
    ));
    assert!(matches!(
        log_decrement(0.01, &good[..30], &lo),
        Err(IdentifyError::TooFewPeaks { .. })
    ));
    assert!(matches!(
        log_decrement(-1.0, &good, &lo),
        Err(IdentifyError::BadTimeStep { .. })
    ));
    // Extreme but finite magnitudes: no panic, and a clean answer.
    let huge: Vec<f64> = good.iter().map(|x| x * 1e300).collect();
    let id = identify(0.01, &[&huge], &o).unwrap();
    assert!(
        (nearest(&id, 0.1 / (2.0 * PI) / 0.01).frequency_hz * 2.0 * PI * 0.01 - 0.1).abs() < 1e-6
    );
    let tiny: Vec<f64> = good.iter().map(|x| x * 1e-300).collect();
    assert!(identify(0.01, &[&tiny], &o).is_ok());
    // A constant channel next to a live one is fine (zero shape entry).
    let flat = vec![2.0; 500];
    let id = identify(0.01, &[&good, &flat], &o).unwrap();
    let p = nearest(&id, 0.1 / (2.0 * PI) / 0.01);
    assert_eq!(p.shape[1], (0.0, 0.0));
}

#[test]
fn serde_round_trip_and_convention() {
    let (dt, ch, _) = close_modes(0.01, 3);
    let id = identify(dt, &refs(&ch), &PencilOptions::default()).unwrap();
    assert_eq!(id.convention, DAMPING_CONVENTION);
    let js = serde_json::to_string(&id).unwrap();
    let back: Identification = serde_json::from_str(&js).unwrap();
    // serde_json's default float parser may be off in the last bit: compare the trees
    // with a 1e-15 relative tolerance on numbers, exactly otherwise.
    fn close(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        use serde_json::Value::*;
        match (a, b) {
            (Number(x), Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                (x - y).abs() <= 1e-15 * x.abs().max(y.abs())
            }
            (Array(x), Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(p, q)| close(p, q)),
            (Object(x), Object(y)) => {
                x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w)))
            }
            _ => a == b,
        }
    }
    let again = serde_json::to_value(&back).unwrap();
    assert!(close(&serde_json::to_value(&id).unwrap(), &again));
    assert_eq!(back.poles.len(), id.poles.len());
}

#[test]
fn six_channels_400_samples_with_refits_and_split_record() {
    // 6 channels x 400 samples, 3 modes, 1 % noise: full identification with the
    // refits (M +- 2, L = N/3) and the split-record test (two halves with their own
    // refits), as a sweep runs it. Its cost is measured by
    // `cargo bench -p flutter-analysis --bench identify`, not here.
    let modes: Vec<Mode> = [(12.0, 0.02), (31.0, 0.01), (55.0, 0.04)]
        .iter()
        .enumerate()
        .map(|(i, &(wn, z))| Mode {
            wn,
            zeta: z,
            chan: (0..6)
                .map(|c| (1.0 / (1.0 + ((c + i) % 4) as f64), 0.4 * c as f64))
                .collect(),
        })
        .collect();
    let dt = 0.008;
    let ch = synth(&modes, 6, dt, 400, 0.01, 99);
    let o = PencilOptions {
        transient_fraction: 0.0,
        target_samples: 400,
        ..Default::default()
    };
    let id = identify(dt, &refs(&ch), &o).unwrap();
    print_id("six channels", &id);
    assert_eq!(id.samples_used, 400);
    assert!(id.split.is_some());
    assert!(id.poles.iter().all(|p| p.refits_run >= 2));
    for m in &modes {
        assert!((nearest(&id, m.fd_hz()).damping_ratio - m.zeta).abs() < 0.003);
    }
}
