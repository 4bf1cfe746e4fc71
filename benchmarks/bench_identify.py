"""Benchmark: `hem identify` core on a 10-million-row CSV against pandas reading that file.

Writes a SYNTHETIC record (time [s], dp [kPa], q [cm^3/s]; 5 kHz, 2000 s, band-limited flow, dp from
the track equation with 1 % noise) to a temporary directory, then times, in the same run:
  baseline  pandas.read_csv(path, skiprows=1, engine="pyarrow")  (comment="#" is refused by pandas 3
            with the pyarrow engine)
  full      the same read + conversion to SI + identify(...)
and prints the medians, the ratio full/baseline (target <= 1.5) and the peak memory (target < 2 GB).
Usage: python benchmarks/bench_identify.py [n_rows] [repeats]
"""

from __future__ import annotations

import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd


def write_csv(path: Path, n: int, fs: float = 5000.0, seed: int = 0) -> None:
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from hem_cli.synthetic import EXAMPLE_MOUNT as m

    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, 1 / fs)
    spec = np.where((f >= 1) & (f <= 50), rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size), 0)
    q = np.fft.irfft(spec, n)
    dq = np.fft.irfft(spec * 2j * np.pi * f, n)
    scale = 2e-4 / np.sqrt(np.mean(q**2))
    q *= scale
    dq *= scale
    dp = m["Ii"] * dq + (m["Ri1"] + m["Ri2"] * np.abs(q)) * q
    dp += 0.01 * dp.std() * rng.standard_normal(n)
    q += 0.01 * q.std() * rng.standard_normal(n)
    table = pa.table({"time [s]": np.round(np.arange(n) / fs, 6), "dp [kPa]": np.round(dp / 1e3, 4),
                      "q [cm^3/s]": np.round(q * 1e6, 3)})
    with open(path, "wb") as fh:
        fh.write(b"# SYNTHETIC benchmarks/bench_identify.py seed=0 Ii=1.9084e6 Ri1=1.02e8 Ri2=1e11\n")
        pacsv.write_csv(table, fh)


def read(path):
    # pandas 3 refuses comment="#" with engine="pyarrow"; the file has one leading comment line
    return pd.read_csv(path, skiprows=1, engine="pyarrow")


def read_and_identify(path):
    from hem_cli.core.identify import Record, identify

    df = read(path)
    t = df["time [s]"].to_numpy()
    dp = df["dp [kPa]"].to_numpy() * 1e3
    q = df["q [cm^3/s]"].to_numpy() * 1e-6
    del df
    return identify([Record(t, dp, q, str(path))], "inertia-track")


def main() -> None:
    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 10_000_000
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.csv"
        t0 = time.perf_counter()
        write_csv(path, n)
        print(f"wrote {n} rows, {path.stat().st_size / 1e6:.0f} MB in {time.perf_counter() - t0:.1f} s")
        base, full = [], []
        for _ in range(repeats):  # interleaved, so drifts in machine load hit both alike
            t0 = time.perf_counter()
            read(path)
            base.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            res = read_and_identify(path)
            full.append(time.perf_counter() - t0)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB -> GB on Linux
    b, f = float(np.median(base)), float(np.median(full))
    print("estimates:", ", ".join(f"{e.name}={e.value:.5g}+-{e.stderr:.2g}" for e in res.estimates))
    print(f"pandas.read_csv(pyarrow) median {b:.3f} s; read + identify median {f:.3f} s; "
          f"identify alone ~{f - b:.3f} s")
    print(f"ratio (read+identify)/read = {f / b:.2f} (target <= 1.5); peak RSS {peak:.2f} GB (target < 2)")


if __name__ == "__main__":
    main()
