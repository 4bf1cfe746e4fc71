# The main job: every step of the chain on the bundled data, then the two test regimes.
#   hem pipeline configs/example-mount.yaml --out out
# Paths are relative to this file. Step options are the commands' own options, without "--".
pipeline: hem.pipeline/1
params: example-mount-base.yaml
steps:
  - fit-ogden:
      uniaxial: ../data/treloar1944_uniaxial.csv
      biaxial: ../data/treloar1944_equibiaxial.csv
      shear: ../data/treloar1944_pureshear.csv
      terms: 3
  - stiffness:
      fd: ../data/spring_fd.csv
      factor: 1.4
      loss-angle: 4deg
      at-frequency: 10Hz
  - chamber:
      pv: ../data/chamber_pv.csv
      piston: ../data/chamber_piston.csv
      lower-pv: ../data/lower_pv.csv
  - identify inertia-track:
      records: [../data/track_level1.csv, ../data/track_level2.csv, ../data/track_level3.csv]
  - identify decoupler:
      records: [../data/decoupler_level1.csv, ../data/decoupler_level2.csv, ../data/decoupler_level3.csv]
sweeps:
  - {freq: "1:50", points: 50, amplitude: 1mm}
  - {freq: "20:200", points: 50, amplitude: 0.1mm}
spec: example-spec.yaml
