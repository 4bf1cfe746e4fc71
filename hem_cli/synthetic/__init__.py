"""Seeded generators of SYNTHETIC example data with known truth (not measurements).

`EXAMPLE_MOUNT` is the one ground truth that every generator draws from, so the bundled example
data chain into a consistent mount. Values are SI. It is the mount that the example drawing
(configs/example-design.yaml) gives: every LP parameter from `hem fe` on the drawing's geometry
files at the medium mesh (the committed configs/example-design-mount.yaml is the coarse-mesh run,
within its discretisation error of these), the fluid water-ethylene glycol (1067 kg/m^3, 3.8 mPa*s):
- Ks, C1, Ap: `hem fe stiffness` and `hem fe chamber --stroke 2mm` of configs/example-design-spring.yaml
  at its 600 N preload; C2 = 1000 C1;
- Ii, Ri1, Ri2: `hem fe track` of configs/example-design-track.yaml (Ri2 from minor losses);
- Id, Rd1, Rd2, Ad, gap: `hem fe decoupler` of configs/example-design-decoupler.yaml;
- the rubber is the causal generalized Maxwell chain of a constant 4 deg loss angle with |K*| = Kr
  = 1.4 Ks at 10 Hz (what `hem stiffness --loss-angle 4deg --at-frequency 10Hz` writes:
  `core.rubber.fit_loss_angle`; `synthetic.measured.true_params`), not the paper's viscous Br
  (whose loss angle grows with frequency) nor the hysteretic loss factor tan 4 deg (no time-domain
  form; kept, `synthetic.measured.hysteretic_params`, for the tests of that form);
- the chamber wall is made of the spring's rubber, so its stiffness 1/C1 relaxes with the rubber's
  spectrum: the wall chain k_wj = k_j / (K_inf C1) at the rubber chain's tau_j, what `hem fe chamber`
  derives from the rubber's chain by default (`core.wall.scaled_chain`; `synthetic.measured.true_wall`),
  key "wall": "rubber" (None: the static C1);
- the cage is the physical stop (contact: stop) with its default constants
  (`lp_model.stop_defaults`: E = Ap (1 mm) / C1 / 0.001, gamma = 1).
`RESISTANCE_CONTACT` holds the constants of the paper's contact form (contact: resistance) that
the example mount had before the stop existed; the accuracy tests of that law use them.
"""

EXAMPLE_MOUNT = {
    "Ks": 1.60476e5,  # N/m, static stiffness of the rubber spring
    "dynamic_factor": 1.4,  # Kr / Ks
    "Kr": 1.4 * 1.60476e5,  # N/m
    "loss_angle_rubber_deg": 4.0,  # rubber loss angle: the chain's over 1-200 Hz (within 0.05 deg)
    "chain_frequency": 10.0,  # Hz: the chain's reference frequency, |K*| = Kr there
    # not the truth: the hysteretic loss factor tan(4 deg), Br = eta Kr / w at each w, for the tests of that form
    "loss_factor": 0.06992681194351041,
    # not the truth: the paper's viscous Br with the same 4 deg at 10 Hz, Kr tan(4 deg) / (2 pi 10 Hz),
    # for the tests of the viscous form
    "Br_viscous": 1.4 * 1.60476e5 * 0.06992681194351041 / (2 * 3.141592653589793 * 10.0),  # N*s/m
    "C1": 4.07939e-11,  # m^5/N (4.08e4 mm^5/N)
    "C2": 4.07939e-08,  # m^5/N (1000 C1)
    "Ap": 4.62859e-3,  # m^2
    "Ii": 1.05085e6,  # kg/m^4
    "Ri1": 7.45379e6,  # N*s/m^5
    "Ri2": 3.80777e11,  # N*s^2/m^8
    "Id": 4.93095e4,  # kg/m^4
    "Rd1": 2.21145e6,  # N*s/m^5
    "Rd2": 4.50457e10,  # N*s^2/m^8
    "Ad": 1.256637e-3,  # m^2
    "gap": 0.75e-3,  # m, half free travel
    "wall": "rubber",  # the chamber wall's chain: the rubber's, scaled to 1/C1 (None: the static C1)
    "contact": "stop",
    "E": 1.13463e8,  # Pa, the stop's default: Ap (1 mm) / C1 / 0.001
    "gamma": 1.0,  # the stop's damping ratio (critical)
    "fluid_density": 1067.0,  # kg/m^3, water-glycol
    "fluid_viscosity": 0.0038,  # Pa*s
}

# The example mount before it became the drawing's: values near Shangguan & Lu (2006) where the paper
# prints them (Ks, C1, C2, Ii, Ri1, Id, Rd1), Ap = 8e-3 m^2 (a loss-angle peak near 7 Hz), Ri2 and Rd2
# large enough to matter at 20-100 kPa, a static wall. For the tests whose premise needs its regime (a track
# resonance, a wall or a quadratic loss that the drawing's mount does not show at the same test).
PAPER_MOUNT = dict(
    EXAMPLE_MOUNT,
    Ks=2.903e5, Kr=1.4 * 2.903e5,
    Br_viscous=1.4 * 2.903e5 * 0.06992681194351041 / (2 * 3.141592653589793 * 10.0),
    C1=1.6e-10, C2=1.6e-7, Ap=8.0e-3, Ii=1.9084e6, Ri1=1.02e8, Ri2=1.0e11,
    Id=1.32e4, Rd1=3.8e6, Rd2=5.0e9, Ad=1.0e-3, gap=1.0e-3, E=5.0e7, wall=None,
    fluid_density=1070.0, fluid_viscosity=0.005,
)

RESISTANCE_CONTACT = {
    "E": 1.0e8,  # N*s/m^5; Rinf << Rd1 below 0.8 gap, >> Ri1 above 1.2 gap (PAPER_MOUNT's Rd1 and Ri1)
    "gamma": 30.0,
}
