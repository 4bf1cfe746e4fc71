"""Peak memory of reading a CSV (hem_cli.tables.read_table, then every recognised column to SI)
against the size of the file, up to and beyond the limits of hem_cli.tables.

Each file is read in a fresh child process (as every `hem` run is), after numpy, pandas and pyarrow
are imported, and the child reports its peak RSS (resource.getrusage, ru_maxrss) and the time.
The files are SYNTHETIC, written by a separate process before the measurement:
  record N     `time [s],p1 [kPa],p2 [kPa],q [cm^3/s]`, N rows (like the identify records)
  text N       the same with a text column `state` (read through pandas, not the arrow fast path)
  zeros N      one column `force [N]` of N rows `0` (the most values per byte)
  bad-cell N   `force [N],displacement [mm]`, N rows of numbers and a last row with text in it
  sparse SIZE  a sparse file of SIZE bytes (truncate), all NUL bytes, no line break
  long-line    a header and one 400 MB data line
The limits (MAX_FILE_BYTES, MAX_VALUES, MAX_LINE_BYTES) must refuse the last ones (exit 3 in
`hem`) at a peak RSS close to the interpreter's own; the accepted files must stay under 2 GB.

    python benchmarks/bench_table_memory.py [--quick]      (--quick: the files up to 10^6 rows)
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def write(kind: str, path: str, n: int) -> None:
    """SYNTHETIC file of one kind (module docstring)."""
    if kind == "sparse":
        with open(path, "wb") as fh:
            fh.truncate(n)
        return
    if kind == "long-line":
        with open(path, "wb") as fh:
            fh.write(b"displacement [mm],force [N]\n")
            block = b"1" * 2**20
            for _ in range(n // len(block)):
                fh.write(block)
        return
    if kind == "bad-cell":
        with open(path, "wb") as fh:
            fh.write(b"force [N],displacement [mm]\n")
            block = b"1,2\n" * 2**20
            for _ in range(n // 2**20):
                fh.write(block)
            fh.write(b"1,2\n" * (n % 2**20) + b"x,3\n")
        return
    if kind == "zeros":
        with open(path, "wb") as fh:
            fh.write(b"force [N]\n")
            block = b"0\n" * 2**20
            for _ in range(n // 2**20):
                fh.write(block)
            fh.write(b"0\n" * (n % 2**20))
        return
    import numpy as np
    import pyarrow as pa
    import pyarrow.csv as pacsv

    rng = np.random.default_rng(0)
    columns = {"time [s]": np.round(np.arange(n) / 5000, 6), "p1 [kPa]": np.round(rng.standard_normal(n), 5),
               "p2 [kPa]": np.round(rng.standard_normal(n), 5), "q [cm^3/s]": np.round(rng.standard_normal(n), 4)}
    if kind == "text":
        columns["state"] = np.where(rng.random(n) < 0.5, "centred", "drifting")
    with open(path, "wb") as fh:
        fh.write(b"# SYNTHETIC benchmarks/bench_table_memory.py\n")
        pacsv.write_csv(pa.table(columns), fh, pacsv.WriteOptions(quoting_style="none"))


def child(path: str) -> dict:
    import numpy  # noqa: F401
    import pandas  # noqa: F401
    import pyarrow  # noqa: F401

    from hem_cli.errors import InputError
    from hem_cli.tables import read_table

    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    try:
        table = read_table(path)
        for name in table.names:
            table.get(name)
        outcome = f"read, {table.n_rows} rows"
    except InputError as exc:
        outcome = f"refused: {exc.what}"
    return {"s": time.perf_counter() - t0, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3,
            "imports_mb": base / 1e3, "outcome": outcome}


def main() -> None:
    from hem_cli.tables import MAX_FILE_BYTES, MAX_LINE_BYTES, MAX_VALUES

    quick = "--quick" in sys.argv
    cases = [("record", 10**5), ("record", 10**6), ("text", 10**6), ("zeros", 10**6)]
    if not quick:
        cases += [("record", 5 * 10**6), ("record", 10**7), ("record", MAX_VALUES // 4), ("text", MAX_VALUES // 5),
                  ("zeros", MAX_VALUES), ("zeros", MAX_VALUES + 1), ("bad-cell", MAX_VALUES // 2 - 1),
                  ("record", 16 * 10**6)]
    cases += [("sparse", 2 * 2**30), ("sparse", MAX_FILE_BYTES), ("long-line", 400 * 2**20)]
    print(f"limits: file {MAX_FILE_BYTES / 2**20:g} MiB, {MAX_VALUES:,} values, lines {MAX_LINE_BYTES / 2**20:g} MiB")
    print(f"{'file':<22}{'size [MB]':>11}{'peak RSS [MB]':>15}{'RSS/size':>10}{'time [s]':>10}  outcome")
    with tempfile.TemporaryDirectory() as tmp:
        for kind, n in cases:
            path = str(Path(tmp) / f"{kind}-{n}.csv")
            subprocess.run([sys.executable, __file__, "--write", kind, path, str(n)], check=True)
            size = os.stat(path).st_size
            out = subprocess.run([sys.executable, __file__, "--child", path], check=True, capture_output=True, text=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{kind + ' ' + format(n, '.3g'):<22}{size / 1e6:>11.1f}{r['peak_mb']:>15.0f}"
                  f"{r['peak_mb'] * 1e6 / max(size, 1):>10.2f}{r['s']:>10.2f}  {r['outcome'][:90]}")
            os.remove(path)
    print("(peak RSS includes the interpreter with numpy, pandas and pyarrow imported, about "
          f"{r['imports_mb']:.0f} MB)")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--write":
        write(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    elif len(sys.argv) > 1 and sys.argv[1] == "--child":
        print(json.dumps(child(sys.argv[2])))
    else:
        main()
