# A passenger-car decoupler for `hem fe decoupler` (hem_cli/fe/drawings.py, schema hem.decoupler/1):
# a 36 mm rubber-coated plate (about 1000 mm^2, the example mount's Ad) floating between two grids,
# each with 12 holes of 5 mm. Every length with its unit.
schema: hem.decoupler/1
name: example-decoupler
plate: {diameter: 36 mm, thickness: 3 mm, density: 1200 kg/m^3}
cage: {holes: 12, hole_diameter: 5 mm, grid_thickness: 2 mm, grids: 2}
rim_clearance: 0.25 mm     # radial, plate rim to cage wall
gap: 0.5 mm                # half the plate's free travel (decoupler.gap)
