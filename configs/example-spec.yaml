# Design targets of the example design (configs/example-design.yaml), for `hem check` and the
# pipeline's spec: block. A passenger car's mount: the 1 mm loss-angle peak at 8-14 Hz with 40-60 deg,
# soft at small amplitude above it.
spec: hem.spec/1
targets:
  peak-loss-angle-1mm:
    quantity: loss_angle
    statistic: max
    band: "8:14Hz"
    amplitude: 1mm
    min: 40deg
    max: 60deg
  kd-100hz-0.1mm:
    quantity: K_dyn
    at: 100Hz
    amplitude: 0.1mm
    max: 1100 N/mm
  kd-1hz-1mm:
    quantity: K_dyn
    at: 1Hz
    amplitude: 1mm
    target: 205 N/mm
    tolerance: 10%
