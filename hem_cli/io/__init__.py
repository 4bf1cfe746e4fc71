"""The file formats hem reads and writes, below the commands (which turn options into calls to
these) and above the core (which holds the models):

- `sweep_grid`, `sweep_options`: a sweep's grid (frequencies, amplitudes), and the words of a
  `hem sweep` command line that give it (a config's or a study's `sweeps:` entries);
- `sweep_csv`: the sweep CSV, both ways, and measured sweeps (`read_measured`);
- `protocol`: the stepped test protocol and the CSV's `# protocol: stepped ...` line;
- `targets`: spec files (schema hem.spec/1), their targets evaluated on sweep CSVs;
- `plan`: the pipeline config (schema hem.pipeline/1) read into a `Plan`.
"""
