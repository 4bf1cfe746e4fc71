# The example mount's inertia track for `hem fe track` (hem_cli/fe/drawings.py, schema hem.track/1):
# a moulded channel of 10 x 6 mm (60 mm^2) and 110 mm, with two 90-degree turns, as `hem study`'s
# base geometry (configs/example-study.yaml). Every length with its unit.
schema: hem.track/1
name: example-track
section: {shape: rectangle, width: 10 mm, height: 6 mm}
length: 110 mm
bends: [{angle: 90 deg, radius: 0 mm}, {angle: 90 deg, radius: 0 mm}]   # mitred turns into and out of the spiral
entry: sharp
exit: sharp
