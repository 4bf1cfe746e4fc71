"""Start-up cost of `hem --help` against a bare Python start, in the same run (median of 7).

Heavy libraries (numpy, scipy, pandas, pint, matplotlib, numba) are imported inside commands, so
`hem --help` should cost little more than a bare two-command typer app printing its help (the
baseline: typer and rich render the help either way). Also checks that none of them is imported
by `import hem_cli.cli`.

    python benchmarks/bench_startup.py
"""

import statistics
import subprocess
import sys
import time

TWO_COMMANDS = """import typer
app = typer.Typer()
@app.command()
def a(x: int = 1):
    \"\"\"First.\"\"\"
@app.command()
def b(y: str = "z"):
    \"\"\"Second.\"\"\"
app()
"""


def timed(args, n=7):
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main():
    bare = timed([sys.executable, "-c", "pass"])
    typer_only = timed([sys.executable, "-c", "import typer"])
    two = timed([sys.executable, "-c", TWO_COMMANDS, "--help"])
    hem_help = timed([sys.executable, "-m", "hem_cli", "--help"])
    heavy = subprocess.run(
        [sys.executable, "-c", "import sys, hem_cli.cli; print(sorted(m for m in ('numpy', 'scipy', 'pandas', 'pint', "
         "'matplotlib', 'numba') if m in sys.modules))"], check=True, capture_output=True, text=True).stdout.strip()
    print(f"python -c pass      {bare * 1e3:7.1f} ms")
    print(f"import typer        {typer_only * 1e3:7.1f} ms")
    print(f"two-command typer app --help {two * 1e3:7.1f} ms")
    print(f"hem --help          {hem_help * 1e3:7.1f} ms  ({hem_help / bare:.1f}x bare python, {hem_help / typer_only:.2f}x "
          f"import typer, {hem_help / two:.2f}x the two-command app)")
    print(f"heavy modules imported by hem_cli.cli: {heavy}")


if __name__ == "__main__":
    main()
