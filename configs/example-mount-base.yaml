# Starting set of the example mount for configs/example-mount.yaml: what no test measures.
# The decoupler's plate area and free travel come from the drawing, its cage is the stop (here: the
# SYNTHETIC example mount, hem_cli.synthetic.EXAMPLE_MOUNT); the fluid is water-glycol.
schema: hem.params/1
mount:
  name: example-mount
  description: SYNTHETIC example mount (hem_cli.synthetic.EXAMPLE_MOUNT); rubber from Treloar (1944)
fluid:
  density: {value: 1070, unit: kg/m^3}
  viscosity: {value: 5, unit: mPa*s}
decoupler:
  Ad: {value: 1000, unit: mm^2, note: "design value (drawing)"}
  gap: {value: 1.0, unit: mm, note: "design value (half free travel)"}
  # the cage as a physical stop with its default constants (E and gamma left out: README, "Contact laws")
  contact: stop
