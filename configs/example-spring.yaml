# Meridian section of an engine-mount-size conical rubber spring for `hem fe` (hem_cli/fe/geometry.py).
# (r, z) plane, z up; the insert's bond sits 40 mm above the housing's; the underside is wetted by
# the upper chamber. With Ogden's (1972) natural-rubber constants (mu0 = 0.4225 MPa) the FE gives
# Ks ~ 232 N/mm, Ap ~ 4.8e-3 m^2, C1 ~ 1.7e-11 m^5/N (hem_cli.fe.fe_convergence; README numbers).
schema: hem.spring/1
name: example-spring
conical:
  insert_radius: 30 mm
  insert_height: 50 mm
  housing_radius: 50 mm
  housing_height: 50 mm
  rise: 40 mm
mesh: {size: 5.590 mm}   # coarse element size; "medium" (the default) halves it
