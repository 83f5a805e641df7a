//! Saving and restoring the flow field (restarts).
//!
//! Format (little endian): magic "TSDSTATE", version u32, then u64 dims
//! (ni, nj, nk, nx_wing, ny_wing, hist_len, step), f64 (mach, dt), u64 grid
//! fingerprint, the f64 arrays phi^n, phi^{n-1}, phi^{n-2}, the four surface-motion
//! levels (upper, lower), the trailing-edge history, and a trailing FNV-1a 64-bit
//! checksum of everything before it. A state is accepted only by a solver with the
//! same mesh and Mach number. A state saved with another time step is restored as a
//! steady past (phi^{n-1} = phi^{n-2} = phi^n, history refilled from phi^n).

use super::solver::Solver;
use super::TsdError;

const MAGIC: &[u8; 8] = b"TSDSTATE";
/// Version of the state format.
pub const STATE_VERSION: u32 = 1;

use flutter_proto::digest::fnv1a64 as fnv;

fn err(s: impl Into<String>) -> TsdError {
    TsdError::State(s.into())
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], TsdError> {
        if self.at + n > self.b.len() {
            return Err(err(format!("truncated at byte {}", self.at)));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, TsdError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, TsdError> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn fill(&mut self, out: &mut [f64], what: &str) -> Result<(), TsdError> {
        for (q, o) in out.iter_mut().enumerate() {
            let v = self.f64()?;
            if !v.is_finite() {
                return Err(err(format!("{what}[{q}] = {v} is not finite")));
            }
            *o = v;
        }
        Ok(())
    }
}

impl Solver {
    /// FNV-1a 64-bit fingerprint of the mesh nodes and the local chords: a state is
    /// restored only by a solver with the same fingerprint.
    pub fn grid_fingerprint(&self) -> u64 {
        let g = &self.grid;
        let mut bytes = Vec::new();
        for a in [&g.xi.nodes, &g.eta.nodes, &g.zeta.nodes, &self.st.chord] {
            for v in a.iter() {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        fnv(&bytes)
    }

    /// Serialises the flow state (see the module documentation for the format).
    pub fn save_state(&self) -> Vec<u8> {
        let (ni, nj, nk) = self.grid.dims();
        let mut b = Vec::with_capacity(
            8 * (3 * self.phi.len() + self.hist.len() + 8 * self.points.len() + 16),
        );
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&STATE_VERSION.to_le_bytes());
        for v in [
            ni,
            nj,
            nk,
            self.grid.nx_wing(),
            self.grid.ny_wing(),
            self.hist_len,
        ] {
            b.extend_from_slice(&(v as u64).to_le_bytes());
        }
        b.extend_from_slice(&self.step_index.to_le_bytes());
        b.extend_from_slice(&self.cfg.mach.to_le_bytes());
        b.extend_from_slice(&self.cfg.dt.to_le_bytes());
        b.extend_from_slice(&self.grid_fingerprint().to_le_bytes());
        let arrays = [&self.phi, &self.phi_m1, &self.phi_m2];
        for a in arrays
            .into_iter()
            .chain(self.mot_up.iter())
            .chain(self.mot_lo.iter())
            .chain(std::iter::once(&self.hist))
        {
            for v in a.iter() {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        let h = fnv(&b);
        b.extend_from_slice(&h.to_le_bytes());
        b
    }

    /// Restores a state written by [`Solver::save_state`]; on error the solver is
    /// unchanged.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<(), TsdError> {
        if bytes.len() < 8 + 4 + 8 {
            return Err(err(format!(
                "{} bytes is too short for a state",
                bytes.len()
            )));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        if &body[..8] != MAGIC {
            return Err(err("not a TSD state (bad magic)"));
        }
        let version = u32::from_le_bytes(body[8..12].try_into().expect("4 bytes"));
        if version != STATE_VERSION {
            return Err(err(format!(
                "format version {version}, this build reads {STATE_VERSION}"
            )));
        }
        let sum = u64::from_le_bytes(tail.try_into().expect("8 bytes"));
        if fnv(body) != sum {
            return Err(err("checksum mismatch (corrupt or truncated state)"));
        }
        let mut r = Reader { b: body, at: 12 };
        let (ni, nj, nk) = self.grid.dims();
        let want = [ni, nj, nk, self.grid.nx_wing(), self.grid.ny_wing()];
        for (q, w) in want.iter().enumerate() {
            let v = r.u64()? as usize;
            if v != *w {
                return Err(err(format!(
                    "mesh dimension {q} is {v}, this solver has {w}"
                )));
            }
        }
        let hist_len = r.u64()? as usize;
        let step = r.u64()?;
        let mach = r.f64()?;
        let dt = r.f64()?;
        let fp = r.u64()?;
        if (mach - self.cfg.mach).abs() > 1e-12 {
            return Err(err(format!(
                "state is at Mach {mach}, solver at {}",
                self.cfg.mach
            )));
        }
        if fp != self.grid_fingerprint() {
            return Err(err(
                "mesh or planform differs from the one the state was saved on",
            ));
        }
        let n = self.phi.len();
        let npts = self.points.len();
        let nyw = self.grid.ny_wing();
        let mut phi = vec![0.0; n];
        let mut m1 = vec![0.0; n];
        let mut m2 = vec![0.0; n];
        r.fill(&mut phi, "phi")?;
        r.fill(&mut m1, "phi_m1")?;
        r.fill(&mut m2, "phi_m2")?;
        let mut mot = vec![0.0; 8 * npts];
        r.fill(&mut mot, "surface")?;
        let mut hist = vec![0.0; hist_len * nyw];
        r.fill(&mut hist, "history")?;
        if r.at != body.len() {
            return Err(err(format!("{} trailing bytes", body.len() - r.at)));
        }
        let same_dt = dt == self.cfg.dt && hist_len == self.hist_len;
        self.phi = phi;
        self.psi_ready = false;
        for l in 0..4 {
            self.mot_up[l].copy_from_slice(&mot[l * npts..(l + 1) * npts]);
            self.mot_lo[l].copy_from_slice(&mot[(4 + l) * npts..(5 + l) * npts]);
        }
        self.step_index = step;
        if same_dt {
            self.phi_m1 = m1;
            self.phi_m2 = m2;
            self.hist = hist;
        } else {
            self.phi_m1.copy_from_slice(&self.phi);
            self.phi_m2.copy_from_slice(&self.phi);
            for l in 0..4 {
                if l != super::solver::LEV_N {
                    let (a, b) = (
                        self.mot_up[super::solver::LEV_N].clone(),
                        self.mot_lo[super::solver::LEV_N].clone(),
                    );
                    self.mot_up[l].copy_from_slice(&a);
                    self.mot_lo[l].copy_from_slice(&b);
                }
            }
            self.reset_history();
        }
        Ok(())
    }
}
