"""Parse our F06 flutter summaries with pyNastran and compare with our JSON output.

Usage: check.py DIR (the outputs of tests/f06/run.sh). Exits non-zero on any mismatch.
Tolerance: the F06 prints 6 significant figures (1P,E14.5), so every value read back
must equal ours to 6e-6 relative (plus 1e-12 absolute for zeros).
"""
import json
import sys
from pathlib import Path

from pyNastran.f06.parse_flutter import make_flutter_response

REL = 6e-6
failures = []


def close(a, b):
    return abs(a - b) <= REL * max(abs(a), abs(b)) + 1e-12


def check(what, got, want):
    if not close(got, want):
        failures.append(f"{what}: F06 {got!r}, ours {want!r}")


def read(path):
    resp = make_flutter_response(str(path), f06_units="si", out_units="si")
    if not resp:
        failures.append(f"{path}: pyNastran found no flutter summary")
    return resp


def check_pk(f06, js, label):
    """One subcase, one POINT per structural mode, one row per Q of the table."""
    resp = read(f06)
    assert list(resp) == [1], f"{f06}: subcases {list(resp)}"
    fl = resp[1]
    table = js["table"]
    nmodes = len(table[0]["modes"])
    res = fl.results
    assert res.shape[0] == nmodes, f"{label}: {res.shape[0]} points, {nmodes} modes"
    assert res.shape[1] == len(table), f"{label}: {res.shape[1]} rows, {len(table)} Q"
    for i, row in enumerate(table):
        for m, mode in enumerate(row["modes"]):
            w = f"{label} Q={row['q_pa']} mode {m + 1}"
            check(w + " velocity", res[m, i, fl.ivelocity], js["velocity_m_s"])
            check(w + " density", res[m, i, fl.idensity], row["density_kg_m3"])
            check(w + " damping g", res[m, i, fl.idamping], -2.0 * mode["damping_ratio"])
            check(w + " frequency", res[m, i, fl.ifreq], mode["frequency_hz"])
            check(w + " kfreq", res[m, i, fl.ikfreq], round(mode["reduced_frequency"], 4))
    print(f"{label}: {nmodes} modes x {len(table)} rows read back by pyNastran")
    return fl


def main(d):
    d = Path(d)
    pk = {}
    for aero in ["dlm", "strip"]:
        js = json.loads((d / f"pk-{aero}.json").read_text())
        pk[aero] = js
        check_pk(Path(js["f06"]), js, f"pk {aero}")
    # The sweep: per Mach number the time-domain runs, the strip p-k and the DLM p-k.
    sweep = json.loads((d / "sweep.json").read_text())
    resp = read(d / "sweep" / "flutter-summary.f06")
    machs = [e["mach"] for e in sweep["boundary"]]
    if sorted(resp) != list(range(1, 3 * len(machs) + 1)):
        failures.append(f"sweep: subcases {sorted(resp)}, expected 3 per Mach number {machs}")
    for n, e in enumerate(sweep["boundary"]):
        td = resp.get(3 * n + 1)
        runs = sorted(
            (r for r in e["runs"] if r["damping_ratio"] is not None), key=lambda r: r["q_pa"]
        )
        if td is None:
            continue
        res = td.results
        # POINT 1: the least-damped mode of each run; POINT 2..: the tracked modes that
        # the fit resolved at every run (the PKNL layout has every point at every run).
        qs = [r["q_pa"] for r in runs]
        full = [m for m in e.get("tracked_modes", []) if [p["q_pa"] for p in m["runs"]] == qs]
        assert res.shape == (1 + len(full), len(runs), res.shape[2]), f"M {e['mach']}: {res.shape}"
        for i, r in enumerate(runs):
            w = f"sweep M {e['mach']} run Q={r['q_pa']}"
            check(w + " velocity", res[0, i, td.ivelocity], e["velocity_m_s"])
            check(w + " density", res[0, i, td.idensity], r["density_kg_m3"])
            check(w + " mach", res[0, i, td.imach], e["mach"])
            check(w + " damping g", res[0, i, td.idamping], -2.0 * r["damping_ratio"])
            check(w + " frequency", res[0, i, td.ifreq], r["frequency_hz"])
            for k, m in enumerate(full, start=1):
                p = m["runs"][i]
                check(f"{w} tracked mode {m['mode']} damping g", res[k, i, td.idamping],
                      -2.0 * p["damping_ratio"])
                check(f"{w} tracked mode {m['mode']} frequency", res[k, i, td.ifreq],
                      p["frequency_hz"])
        print(f"sweep M {e['mach']}: {len(runs)} time-domain runs and {len(full)} tracked "
              "modes read back")
        # The sweep's DLM p-k block at M 0.5 is the scan of `flutter pk --aero dlm`.
        if abs(e["mach"] - 0.5) < 1e-12:
            dlm = resp[3 * n + 3]
            js = pk["dlm"]
            for i, row in enumerate(js["table"]):
                for m, mode in enumerate(row["modes"]):
                    check(f"sweep DLM M 0.5 Q={row['q_pa']} mode {m + 1} damping g",
                          dlm.results[m, i, dlm.idamping], -2.0 * mode["damping_ratio"])
                    check(f"sweep DLM M 0.5 Q={row['q_pa']} mode {m + 1} frequency",
                          dlm.results[m, i, dlm.ifreq], mode["frequency_hz"])
            print("sweep M 0.5: DLM p-k block equals `flutter pk --aero dlm`")
    if failures:
        print(f"{len(failures)} mismatches:", file=sys.stderr)
        for f in failures[:40]:
            print("  " + f, file=sys.stderr)
        sys.exit(1)
    print("f06 test: pyNastran reads every value back")


if __name__ == "__main__":
    main(sys.argv[1])
