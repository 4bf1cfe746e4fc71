# The Sobol' study of the example mount: the eight parameters a Morris screening of all thirteen
# ranks first (README, Design studies), each +-20 % of out/mount.yaml; N = 256 (2560 variants).
# The rubber's damping is its chain's loss angle: out/mount.yaml's rubber is a Maxwell chain, so
# rubber.Br or rubber.loss_factor would have no effect (and is refused); the README's table was
# measured when it was viscous.
#   python benchmarks/bench_study.py --sobol      (runs it with seeds 1 and 2 and compares them)
study: hem.study/1
base: ../out/mount.yaml
sweeps:
  - {freq: "1:50", points: 50, amplitude: 1mm}
  - {freq: "20:200", points: 50, amplitude: 0.1mm}
spec: example-spec.yaml
responses: {kd_at: [100Hz]}
variables:
  rubber.Kr: "324857:487285 N/m"
  rubber.chain.loss_angle: "3.2:4.8 deg"
  chamber.C1: "1.28118e-10:1.92177e-10 m^5/N"
  chamber.Ap: "0.00639338:0.00959007 m^2"
  inertia_track.Ri1: "8.16349e+07:1.22452e+08 N*s/m^5"
  decoupler.Rd1: "3.04019e+06:4.56028e+06 N*s/m^5"
  decoupler.Ad: "0.0008:0.0012 m^2"
  decoupler.gap: "0.0008:0.0012 m"
design: {method: saltelli, n: 256, seed: 1}
