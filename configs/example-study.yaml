# A design study of the example mount: the four parameters that move its targets most (README,
# Design studies), searched for the design with the largest worst margin on example-spec.yaml.
#   hem pipeline configs/example-mount.yaml --out out     # makes out/mount.yaml, the base
#   hem study configs/example-study.yaml --out study
# Paths are relative to this file. The sweeps are the pipeline's (configs/example-mount.yaml).
study: hem.study/1
base: ../out/mount.yaml
sweeps:
  - {freq: "1:50", points: 50, amplitude: 1mm}
  - {freq: "20:200", points: 50, amplitude: 0.1mm}
spec: example-spec.yaml
responses: {kd_at: [100Hz]}
variables:
  rubber.Kr: "330:490 N/mm"
  chamber.Ap: "6.4e-3:9.6e-3 m^2"
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
  decoupler.gap: "0.8:1.2 mm"
# differential evolution (one objective: the worst relative margin), 8 designs x (1 + 2) generations
design: {method: optimise, n: 8, generations: 2, seed: 1}
