"""The file formats hem reads and writes, below the commands (which turn options into calls to
these) and above the core (which holds the models):

- `sweep_grid`: a sweep's grid (frequencies, amplitudes), as options or as a config's `sweeps:` entry;
- `sweep_csv`: the sweep CSV, both ways, and measured sweeps (`read_measured`);
- `protocol`: the stepped test protocol and the CSV's `# protocol: stepped ...` line;
- `targets`: spec files (schema hem.spec/1), their targets evaluated on sweep CSVs;
- `plan`: the pipeline config (schema hem.pipeline/1) read into a `Plan`.
"""
