//! Cost of one damping identification as the sweep runs it: 6 channels x 400 samples,
//! 3 modes, 1 % noise, with the refits (M +- 2, L = N/3) and the split-record test.
//! `cargo bench -p flutter-analysis --bench identify`. Prints the median and the best
//! of 31 identifications (timings live here, not in the unit tests).

use flutter_analysis::identify::{identify, PencilOptions};
use std::time::Instant;

/// A fixed-seed normal deviate (xorshift64* and Box-Muller): the same record every run.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn main() {
    // (natural frequency rad/s, damping ratio) of the three modes.
    let modes = [(12.0, 0.02), (31.0, 0.01), (55.0, 0.04)];
    let (nch, n, dt, noise) = (6usize, 400usize, 0.008, 0.01);
    let mut rng = Rng(99);
    let channels: Vec<Vec<f64>> = (0..nch)
        .map(|c| {
            let clean: Vec<f64> = (0..n)
                .map(|k| {
                    let t = k as f64 * dt;
                    modes
                        .iter()
                        .enumerate()
                        .map(|(i, &(wn, z))| {
                            let (a, ph) = (1.0 / (1.0 + ((c + i) % 4) as f64), 0.4 * c as f64);
                            let wd = wn * (1.0f64 - z * z).sqrt();
                            a * (-z * wn * t).exp() * (wd * t + ph).cos()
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
        .collect();
    let refs: Vec<&[f64]> = channels.iter().map(|c| c.as_slice()).collect();
    let opts = PencilOptions {
        transient_fraction: 0.0,
        target_samples: 400,
        ..Default::default()
    };
    let mut times: Vec<f64> = (0..31)
        .map(|_| {
            let t = Instant::now();
            let id = identify(dt, &refs, &opts).expect("identification");
            std::hint::black_box(id);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "identify 6 x 400, 3 modes, refits + split: median {:.2} ms, best {:.2} ms (31 runs)",
        times[times.len() / 2] * 1e3,
        times[0] * 1e3
    );
}
