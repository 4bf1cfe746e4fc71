"""Seeded generators of SYNTHETIC example data with known truth (not measurements).

`EXAMPLE_MOUNT` is the one ground truth that every generator draws from, so the bundled example
data chain into a consistent mount. Values are SI. Chosen near Shangguan & Lu (2006) where the
paper prints them (Ks, C1, C2, Ii, Ri1, Id, Rd1); the rest are plausible engine-mount values:
- Ap = 8e-3 m^2 (about 100 mm equivalent diameter) gives a loss-angle peak near 7 Hz;
- Ri2, Rd2 are large enough that the quadratic loss changes the flow by tens of percent at the
  test amplitudes (the paper's printed 0.314 and 47.4 would have no effect at all);
- Ad * gap = 1e-6 m^3 is larger than the volume pumped at 0.1 mm (Ap X = 8e-7 m^3) and much
  smaller than at 1 mm, so the decoupler is free at small amplitude and hits its cage at large;
- the rubber is the causal generalized Maxwell chain of a constant 4 deg loss angle with |K*| = Kr
  at 10 Hz (what `hem stiffness --loss-angle 4deg --at-frequency 10Hz` writes:
  `core.rubber.fit_loss_angle`; `synthetic.measured.true_params`), not the paper's viscous Br
  (whose loss angle grows with frequency: 54 deg for the rubber alone at 200 Hz, where rubber
  measures about 4) nor the hysteretic loss factor tan 4 deg (no time-domain form; the example's
  truth before, `synthetic.measured.hysteretic_params`, kept for the tests of that form);
- the cage is the physical stop (contact: stop) with its default constants
  (`lp_model.stop_defaults`: E = 5e7 Pa, gamma = 1).
`RESISTANCE_CONTACT` holds the constants of the paper's contact form (contact: resistance) that
the example mount had before the stop existed; the accuracy tests of that law use them.
"""

EXAMPLE_MOUNT = {
    "Ks": 2.903e5,  # N/m, static stiffness of the rubber spring
    "dynamic_factor": 1.4,  # Kr / Ks
    "Kr": 1.4 * 2.903e5,  # N/m
    "loss_angle_rubber_deg": 4.0,  # rubber loss angle: the chain's over 1-200 Hz (within 0.05 deg)
    "chain_frequency": 10.0,  # Hz: the chain's reference frequency, |K*| = Kr there
    # not the truth: the hysteretic loss factor tan(4 deg), Br = eta Kr / w at each w, for the tests of that form
    "loss_factor": 0.06992681194351041,
    # not the truth: the paper's viscous Br with the same 4 deg at 10 Hz, Kr tan(4 deg) / (2 pi 10 Hz),
    # for the tests of the viscous form
    "Br_viscous": 1.4 * 2.903e5 * 0.06992681194351041 / (2 * 3.141592653589793 * 10.0),  # N*s/m
    "C1": 1.6e-10,  # m^5/N (1.6e5 mm^5/N)
    "C2": 1.6e-7,  # m^5/N (1000 C1)
    "Ap": 8.0e-3,  # m^2
    "Ii": 1.9084e6,  # kg/m^4
    "Ri1": 1.02e8,  # N*s/m^5
    "Ri2": 1.0e11,  # N*s^2/m^8
    "Id": 1.32e4,  # kg/m^4
    "Rd1": 3.8e6,  # N*s/m^5
    "Rd2": 5.0e9,  # N*s^2/m^8
    "Ad": 1.0e-3,  # m^2
    "gap": 1.0e-3,  # m, half free travel
    "contact": "stop",
    "E": 5.0e7,  # Pa, the stop's default: Ap (1 mm) / C1 / 0.001
    "gamma": 1.0,  # the stop's damping ratio (critical)
    "fluid_density": 1070.0,  # kg/m^3, water-glycol
    "fluid_viscosity": 0.005,  # Pa*s
}

RESISTANCE_CONTACT = {
    "E": 1.0e8,  # N*s/m^5; Rinf << Rd1 below 0.8 gap, >> Ri1 above 1.2 gap
    "gamma": 30.0,
}
