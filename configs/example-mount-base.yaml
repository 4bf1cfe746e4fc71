# Starting set of the example mount for configs/example-mount.yaml: what no test measures.
# The decoupler's plate area, free travel and contact law come from the drawing (here: the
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
  E: {value: 1.0e8, unit: N*s/m^5, note: "contact law (DESIGN 4.2)"}
  gamma: {value: 30, unit: "1", note: "contact law (DESIGN 4.2)"}
  contact: resistance
