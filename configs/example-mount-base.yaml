# Starting set of the example mount for configs/example-mount.yaml: what no test measures. It is the
# drawing's (configs/example-design-base.yaml, configs/example-design-decoupler.yaml): the fluid is
# water-ethylene glycol, 50 % glycol by mass, at 20 C (ASHRAE Handbook - Fundamentals, ch. 31);
# the preload is the static load of an engine mount of a small passenger car; the decoupler's plate
# area and free travel come from its drawing, its cage is the stop (the SYNTHETIC example data come
# from the drawing's mount: hem_cli.synthetic.EXAMPLE_MOUNT).
schema: hem.params/1
mount:
  name: example-mount
  description: SYNTHETIC example mount (hem_cli.synthetic.EXAMPLE_MOUNT, the drawing's mount); rubber from Treloar (1944)
  preload: {value: 600, unit: N, note: "static load the mount carries (an engine mount of a small passenger car)"}
fluid:
  density: {value: 1067, unit: kg/m^3, note: "50 % ethylene glycol by mass, 20 C (ASHRAE Handbook - Fundamentals, ch. 31)"}
  viscosity: {value: 3.8, unit: mPa*s, note: "50 % ethylene glycol by mass, 20 C (ASHRAE Handbook - Fundamentals, ch. 31)"}
decoupler:
  Ad: {value: 1256.637, unit: mm^2, note: "design value (drawing)"}
  gap: {value: 0.75, unit: mm, note: "design value (drawing, half free travel)"}
  # the cage as a physical stop with its default constants (E and gamma left out: README, "Contact laws")
  contact: stop
