# Design targets of the example mount, for `hem check` and the pipeline's spec: block.
spec: hem.spec/1
targets:
  peak-loss-angle-1mm:
    quantity: loss_angle
    statistic: max
    band: "4:15Hz"
    amplitude: 1mm
    min: 25deg
  kd-100hz-0.1mm:
    quantity: K_dyn
    at: 100Hz
    amplitude: 0.1mm
    max: 1100 N/mm
  kd-1hz-1mm:
    quantity: K_dyn
    at: 1Hz
    amplitude: 1mm
    target: 410 N/mm
    tolerance: 10%
