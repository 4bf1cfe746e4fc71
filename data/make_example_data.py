"""Write the SYNTHETIC example data in data/ (seeded: the same files every time).

    python data/make_example_data.py            # writes next to this script

The Treloar (1944) files are real measurements and are not touched. Every other file is
synthetic, made from the ground truth in hem_cli.synthetic.EXAMPLE_MOUNT; data/README.md lists
the true values. Each file's first line says it is synthetic and how it was made.
"""

from __future__ import annotations

import sys
from pathlib import Path


def main(directory: Path) -> list[Path]:
    from hem_cli.synthetic import chamber, identify, measured, rig_record, rubber, spring, wall

    written = []
    for module in (spring, chamber, identify, measured, rubber, wall, rig_record):
        written += [Path(p) for p in module.write_examples(directory) or []]
    return written


if __name__ == "__main__":
    here = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    for path in main(here):
        print(path)
