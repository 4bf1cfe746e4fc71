# The parameter set of Shangguan & Lu, J. Sound Vib. 2006, as printed, for `hem sweep`.
# Values the paper does not print are plausible assumptions, each flagged with a note.
# The printed Ri2 and Rd2 are far too small to have any effect (probably a unit slip in the
# paper); `hem params validate configs/shangguan2006.yaml` says so.
schema: hem.params/1
mount:
  name: shangguan2006
  description: Shangguan & Lu (2006), printed values; assumptions flagged
rubber:
  Ks: {value: 290.3, unit: N/mm}
  dynamic_factor: {value: 1.4, unit: "1", note: "assumed: not printed (1.2-1.6 typical)"}
  Kr: {value: 406.42, unit: N/mm, note: "assumed: 1.4 Ks"}
  Br: {value: 452.8, unit: N*s/m, note: "assumed: rubber loss angle 4 deg at 10 Hz"}
chamber:
  C1: {value: 1.6e5, unit: mm^5/N}
  C2: {value: 1.6e8, unit: mm^5/N, note: "C2 = 1000 C1 as in the paper"}
  Ap: {value: 8.0e-3, unit: m^2, note: "assumed: not printed"}
inertia_track:
  Ii: {value: 1.9084e6, unit: kg/m^4}
  Ri1: {value: 10.2e7, unit: N*s/m^5}
  Ri2: {value: 0.3140, unit: N*s^2/m^8, note: "as printed; too small to matter"}
decoupler:
  Id: {value: 1.32e4, unit: kg/m^4}
  Rd1: {value: 3.8e6, unit: N*s/m^5}
  Rd2: {value: 47.4, unit: N*s^2/m^8, note: "as printed; too small to matter"}
  Ad: {value: 1.0e-3, unit: m^2, note: "assumed: not printed"}
  gap: {value: 1.0, unit: mm, note: "assumed: not printed (half free travel)"}
  E: {value: 1.0e8, unit: N*s/m^5, note: "assumed: not printed (as the example mount)"}
  gamma: {value: 30, unit: "1", note: "assumed: not printed (as the example mount)"}
  contact: resistance
