//! Doublet-lattice cost on one thread: the Q(ik) table (D(k) for every k, its LU solve
//! for the modes, the generalised forces) at 8 reduced frequencies for the Goland wing
//! (6 beam modes) and AGARD 445.6 (4 tabulated modes) with the default boxes, one p-k
//! flutter search on a built table, and the whole DLM flutter point
//! (`pk_flutter_dlm`: 8-k table, search, 5 more k, search). Medians of 5 runs.
//! Plain `harness = false` bench: `cargo bench -p flutter-engine --bench dlm`.

use flutter_engine::aero::dlm::{dlm_pk_flutter, pk_flutter_dlm, DlmGaf, DlmOptions};
use flutter_engine::aero::strip::pk::PkOptions;
use flutter_engine::structure::modal_model;
use flutter_proto::Case;
use std::path::Path;
use std::time::{Duration, Instant};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (file, mach, velocity) in [
        ("cases/goland.toml", 0.5, None),
        ("cases/agard-445.6.toml", 0.901, Some(296.69)),
    ] {
        let case = Case::from_file(root.join(file)).expect("case");
        let model = modal_model(&case).expect("modes");
        let v = velocity
            .or_else(|| case.flow.velocity_m_s(mach))
            .expect("the case fixes the velocity");
        let opts = DlmOptions::default();
        let pk = PkOptions::default();
        let range = (case.sweep.q_min_pa, case.sweep.q_max_pa);
        let (mut t_table, mut t_pk, mut t_all) = (Vec::new(), Vec::new(), Vec::new());
        let mut boxes = 0;
        for _ in 0..5 {
            let t = Instant::now();
            let gaf = DlmGaf::new(&model, &case.planform, mach, v, &opts).expect("table");
            t_table.push(t.elapsed());
            boxes = gaf.boxes;
            let t = Instant::now();
            dlm_pk_flutter(&gaf, v, range.0, range.1, &pk).expect("p-k");
            t_pk.push(t.elapsed());
            let t = Instant::now();
            pk_flutter_dlm(&model, &case.planform, mach, v, range, &opts, &pk).expect("point");
            t_all.push(t.elapsed());
        }
        println!(
            "{} M {mach}: {boxes} boxes, {} modes: Q(ik) table at 8 k {:.1} ms; one p-k flutter search {:.1} ms; whole DLM flutter point (13 k) {:.1} ms",
            case.name,
            model.mode_count(),
            median(t_table).as_secs_f64() * 1e3,
            median(t_pk).as_secs_f64() * 1e3,
            median(t_all).as_secs_f64() * 1e3,
        );
    }
}
