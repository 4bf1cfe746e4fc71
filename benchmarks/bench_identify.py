"""Benchmark: `hem identify inertia-track big.csv` on a 10-million-row CSV against pandas reading it.

A separate process first writes a SYNTHETIC record like the example files
(`time [s],p1 [kPa],p2 [kPa],q [cm^3/s]`, one `# SYNTHETIC` comment line; 5 kHz, band-limited
1-50 Hz flow, dp from the track equation with EXAMPLE_MOUNT's Ii, Ri1, Ri2, 1 % noise), so the
generation is neither timed nor counted in the memory. Then, interleaved, `repeats` times, each in
a fresh child process (as every `hem` run is):
  baseline  pandas.read_csv(path, skiprows=1, engine="pyarrow")   (pandas refuses comment="#"
            with the pyarrow engine; the file has one leading comment line)
  full      exactly what `hem identify inertia-track big.csv` does in-process: the CLI's
            `read_record` (hem_cli.tables.read_table -> get -> SI, dp = p1 - p2) + core `identify`
Imports are done before the clock starts in both children. For reference, pyarrow.csv.read_csv
alone (what hem_cli.tables uses for an all-numeric file, without pandas' frame conversion) is timed too. Prints the medians, the ratio
full/baseline (target <= 1.5), the breakdown of the full run (read, columns, identify), and the peak
RSS of the full child (target < 2 GB).

Usage: python benchmarks/bench_identify.py [n_rows] [repeats]     (default 10_000_000 3)
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FS = 5000.0


def write_csv(path: str, n: int, seed: int = 0) -> None:
    """SYNTHETIC record: q band-limited, dp = Ii dq/dt + (Ri1 + Ri2|q|) q, p2 = V / C2, p1 = p2 + dp."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from hem_cli.synthetic import EXAMPLE_MOUNT as m

    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, 1 / FS)
    band = (f >= 1) & (f <= 50)
    spec = np.zeros(f.size, complex)
    spec[band] = rng.standard_normal(band.sum()) + 1j * rng.standard_normal(band.sum())
    q = np.fft.irfft(spec, n)
    dq = np.fft.irfft(spec * 2j * np.pi * f, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.fft.irfft(np.where(band, spec / (2j * np.pi * np.where(band, f, 1.0)), 0), n)
    scale = 2e-4 / np.sqrt(np.mean(q**2))  # RMS flow 2e-4 m^3/s: Ri2|q| ~ 2 Ri1
    q *= scale
    dq *= scale
    v *= scale
    dp = m["Ii"] * dq + (m["Ri1"] + m["Ri2"] * np.abs(q)) * q
    del dq
    p2 = v / m["C2"]
    del v
    p1 = p2 + dp
    p1 += 0.01 * p1.std() * rng.standard_normal(n)
    p2 += 0.01 * p2.std() * rng.standard_normal(n)
    q += 0.01 * q.std() * rng.standard_normal(n)
    table = pa.table({"time [s]": np.round(np.arange(n) / FS, 6), "p1 [kPa]": np.round(p1 / 1e3, 5),
                      "p2 [kPa]": np.round(p2 / 1e3, 5), "q [cm^3/s]": np.round(q * 1e6, 4)})
    with open(path, "wb") as fh:
        fh.write(f"# SYNTHETIC benchmarks/bench_identify.py seed={seed} fs={FS:g} Hz band=1-50 Hz; truth "
                 f"Ii={m['Ii']:g} Ri1={m['Ri1']:g} Ri2={m['Ri2']:g} (SI)\n".encode())
        pacsv.write_csv(table, fh, pacsv.WriteOptions(quoting_style="none"))


def child_baseline(path: str) -> dict:
    import pandas as pd
    import pyarrow  # noqa: F401  (imported before the clock, as in the full child)

    t0 = time.perf_counter()
    pd.read_csv(path, skiprows=1, engine="pyarrow")
    return {"read": time.perf_counter() - t0}


def child_arrow(path: str) -> dict:
    """Reference only: pyarrow's own CSV reader, without the conversion to a pandas frame."""
    import pyarrow.csv as pacsv

    t0 = time.perf_counter()
    pacsv.read_csv(path, read_options=pacsv.ReadOptions(skip_rows=1))
    return {"read": time.perf_counter() - t0}


def child_full(path: str) -> dict:
    import numpy as np  # noqa: F401
    import pandas as pd  # noqa: F401
    import pyarrow  # noqa: F401
    import scipy.signal  # noqa: F401
    import scipy.stats  # noqa: F401

    import hem_cli.tables as tables
    from hem_cli.steps.identification import read_record
    from hem_cli.core.identify import identify

    # time the pieces of read_record by wrapping read_table (no change to what runs)
    marks = {}
    orig = tables.read_table

    def timed_read_table(*a, **k):
        t = time.perf_counter()
        out = orig(*a, **k)
        marks["read_table"] = time.perf_counter() - t
        return out

    tables.read_table = timed_read_table
    t0 = time.perf_counter()
    rec = read_record(path, {}, flow_from=None, pset=None, resample=False)
    t1 = time.perf_counter()
    res = identify([rec], kind="inertia-track", method="integral", fixed={}, min_frequency=1.0,
                   max_frequency=None, stderr="sandwich")
    t2 = time.perf_counter()
    tables.read_table = orig
    return {"full": t2 - t0, "read_record": t1 - t0, "read_table": marks["read_table"],
            "columns": t1 - t0 - marks["read_table"], "identify": t2 - t1,
            "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,  # kB on Linux
            "estimates": {e.name: [e.value, e.stderr] for e in res.estimates}, "r2": res.r2}


def _child(mode: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, __file__, mode, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    import statistics

    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 10_000_000
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "big.csv")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, __file__, "--generate", path, str(n)], check=True)
        print(f"wrote {n} rows, {Path(path).stat().st_size / 1e6:.0f} MB in {time.perf_counter() - t0:.1f} s "
              f"(separate process)")
        base, full, arrow = [], [], []
        for _ in range(repeats):  # interleaved, so drifts in machine load hit both alike
            base.append(_child("--baseline", path))
            full.append(_child("--full", path))
            arrow.append(_child("--arrow", path))
    med = lambda rows, key: statistics.median(r[key] for r in rows)  # noqa: E731
    b, f = med(base, "read"), med(full, "full")
    est = full[-1]["estimates"]
    print("estimates:", ", ".join(f"{k}={v:.5g}+-{s:.2g}" for k, (v, s) in est.items()), f"R^2={full[-1]['r2']:.5f}")
    print(f"baseline pandas.read_csv(engine='pyarrow'): median {b:.3f} s  (runs {[round(r['read'], 3) for r in base]})")
    print(f"hem identify in-process (read_record + identify): median {f:.3f} s  "
          f"(runs {[round(r['full'], 3) for r in full]})")
    print(f"  breakdown (medians): read_table {med(full, 'read_table'):.3f} s, columns to SI + dp "
          f"{med(full, 'columns'):.3f} s, identify {med(full, 'identify'):.3f} s")
    a = med(arrow, "read")
    print(f"reference pyarrow.csv.read_csv (no pandas frame; hem reads this way): median {a:.3f} s; "
          f"full/pyarrow-read = {f / a:.2f}")
    peak = max(r["peak_rss_gb"] for r in full)
    print(f"ratio full/read = {f / b:.2f} (target <= 1.5); peak RSS of the full child {peak:.2f} GB (target < 2)")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--generate":
        write_csv(sys.argv[2], int(sys.argv[3]))
    elif len(sys.argv) > 1 and sys.argv[1] in ("--baseline", "--full", "--arrow"):
        child = {"--baseline": child_baseline, "--full": child_full, "--arrow": child_arrow}[sys.argv[1]]
        print(json.dumps(child(sys.argv[2])))
    else:
        main()
