# The example mount as drawn: what `hem pipeline configs/example-design.yaml --out design` writes to
# design/mount.yaml (every LP parameter by hem fe, coarse meshes; tests/test_design_pipeline.py holds
# the two equal), for a pipeline's drawing: key (report.md's table of drawing against the set).
# hem 0.1.0 parameter set (values in SI; see provenance)
schema: hem.params/1
mount:
  name: example-design
  description: The example mount from its drawing (configs/example-design.yaml); every LP parameter by hem fe, rubber from
    Treloar (1944)
  preload: {value: 600.0, unit: N, note: static load the mount carries (an engine mount of a small passenger car)}
rubber:
  damping: chain
  ogden:
    convention: ogden
    mu: {value: [1090.6115379407795, 647150.8989970881, -7111.426584082754], unit: Pa, stderr: [868.6955622082357, 80153.09684437471,
        6993.368235782099], provenance: fit-ogden-1}
    alpha: {value: [5.105724420889666, 1.2432506979475832, -2.1578211619810537], unit: '1', stderr: [0.38825570260386766,
        0.14181675485009818, 0.35030612840432124], provenance: fit-ogden-1}
    mu0: {value: 412742.1777967562, unit: Pa, stderr: 7796.572656377871, provenance: fit-ogden-1}
  Ks: {value: 159844.83609353393, unit: N/m, stderr: 21.08242534647334, provenance: fe-stiffness-1}
  dynamic_factor: {value: 1.4, unit: '1', provenance: fe-stiffness-1}
  Kr: {value: 223782.77053094748, unit: N/m, stderr: 29.515395485062673, provenance: fe-stiffness-1}
  chain:
    K_inf: {value: 154459.75672343298, unit: N/m, stderr: 20.372170723430315, provenance: fe-stiffness-1}
    k: {value: [16032.849004161837, 10692.80939473668, 13409.688106526773, 13577.091436182383, 14838.2644860955, 15937.58639636367,
        16563.20328017903, 19051.58042859607, 16700.41481754075, 31081.916829629015], unit: N/m, stderr: [2.1146215948054303,
        1.4103074038418935, 1.7686448641976387, 1.7907242024263086, 1.9570641813932799, 2.1020571174891907, 2.1845716457709345,
        2.5127713345908766, 2.2026688959780705, 4.099489274727059], provenance: fe-stiffness-1}
    tau: {value: [15.915494309189533, 3.4288893048722975, 0.7387318066696188, 0.15915494309189535, 0.03428889304872297, 0.0073873180666961915,
        0.0015915494309189533, 0.0003428889304872301, 7.387318066696192e-05, 1.5915494309189534e-05], unit: s, provenance: fe-stiffness-1}
    frequency: {value: 10.0, unit: Hz, provenance: fe-stiffness-1}
fluid:
  density: {value: 1067.0, unit: kg/m^3, note: '50 % ethylene glycol by mass, 20 C (ASHRAE Handbook - Fundamentals, ch. 31)'}
  viscosity: {value: 0.0038, unit: Pa*s, note: '50 % ethylene glycol by mass, 20 C (ASHRAE Handbook - Fundamentals, ch. 31)'}
chamber:
  C1: {value: 4.1922211437943485e-11, unit: m^5/N, stderr: 8.998372221350405e-14, provenance: fe-chamber-1}
  C2: {value: 4.1922211437943484e-08, unit: m^5/N, provenance: fe-chamber-1}
  Ap: {value: 0.004611810396612126, unit: m^2, stderr: 3.698211510181745e-06, provenance: fe-chamber-1}
inertia_track:
  Ii: {value: 1051158.0644113026, unit: kg/m^4, stderr: 1471.77021584757, provenance: fe-track-1}
  Ri1: {value: 7406216.637252937, unit: N*s/m^5, stderr: 220425.85483462483, provenance: fe-track-1}
  Ri2: {value: 380777391975.30865, unit: N*s^2/m^8, provenance: fe-track-1}
decoupler:
  Id: {value: 49310.970848932586, unit: kg/m^4, stderr: 201.68132665275076, provenance: fe-decoupler-1}
  Rd1: {value: 2210814.9160127025, unit: N*s/m^5, stderr: 80161.5296741183, provenance: fe-decoupler-1}
  Rd2: {value: 45045709560.98935, unit: N*s^2/m^8, provenance: fe-decoupler-1}
  Ad: {value: 0.0012566370614359172, unit: m^2, provenance: fe-decoupler-1}
  gap: {value: 0.00075, unit: m, provenance: fe-decoupler-1}
  contact: stop
provenance:
  fe-chamber-1:
    command: hem fe chamber configs/example-design-spring.yaml --stroke 2mm --mesh coarse
    hem_version: 0.1.0
    inputs:
    - path: configs/example-design-spring.yaml
      sha256: e18677724c4e7e755f1cb0dfb34526d7b78b6c7f4208ce34fcee28bead8b91dd
    method: 'FE (felupe) of example-design-spring: quad9 Q2/P0 (mean dilatation), axisymmetric, element size 4 mm, 475 nodes,
      108 elements, bulk modulus 2 GPa, from the insert held at its static deflection 3.92308 mm carrying 600 N (the preload);
      values are changes from that state (preload from mount.preload); P-V run 0..50 kPa in 5 steps, insert held; C1 least-squares
      line V = C P + V0 over 0..50 kPa; piston run 0..2 mm in 8 steps at zero pressure; Ap = mean of V_r/x_r over |x_r| >=
      0 mm; C2 = 1000 x C1 of this run'
    quality:
      r2: 0.9999815714346223
      nonlinearity: 0.002000260598583365
      C1:
        source: /tmp/h34_d2.partial/mount-fe-pv.csv
        method: line
        r2: 0.9999815714346223
        nonlinearity: 0.002000260598583365
        n: 6
        window: [0.0, 50000.0]
        line_slope: 4.1922211437943485e-11
        line_intercept: 4.003480442176405e-09
      C2:
        ratio: 1000.0
        C1: 4.1922211437943485e-11
      Ap:
        source: /tmp/h34_d2.partial/mount-fe-piston.csv
        spread: 0.006492376512791139
        scatter: 8.7253624402397e-06
        trend_p: 1.1259483103426162e-13
        slope: 0.004592327206768847
        slope_stderr: 3.73383174649384e-06
        n: 8
        min_displacement: 0.0
        force_route: 0.004639064166482656
      fe:
        pv:
          kind: pressure
          element: quad9 Q2/P0 (mean dilatation), axisymmetric
          element_size: 0.004
          base_size: 0.004
          level: 0
          nodes: 475
          elements: 108
          bulk_modulus: 2000000000.0
          load_steps: 5
          newton_iterations: [3, 3, 3, 3, 3]
          cutbacks: 0
          final_displacement: 0.0
          final_pressure: 50000.0
        piston:
          kind: piston
          element: quad9 Q2/P0 (mean dilatation), axisymmetric
          element_size: 0.004
          base_size: 0.004
          level: 0
          nodes: 475
          elements: 108
          bulk_modulus: 2000000000.0
          load_steps: 8
          newton_iterations: [3, 3, 3, 3, 3, 3, 3, 4]
          cutbacks: 0
          final_displacement: 0.002
          final_pressure: 0.0
      preload:
        force: 600.0
        from: mount.preload
        static_deflection: 0.003923080404802943
        method: static deflection x0 where the FE stiffness curve (p = 0) carries the preload (PCHIP), then the load case
          from the insert held at x0; results are tangents there
    uncertainty:
      chamber.C1: the stderr is the least-squares slope's over the FE P-V curve, not the discretisation error; run with --convergence
      chamber.C2: C2 = 1000 x C1 of this run (--c2-ratio), no uncertainty
      chamber.Ap: the stderr is the spread of V/x over the FE piston steps, not the discretisation error; run with --convergence
    data:
    - path: /tmp/h34_d2.partial/mount-fe-pv.csv
      sha256: 16244b7416c193bfa870adf219be23fbdb1e49e6e4056bb5e629b16edcc8d8fd
    - path: /tmp/h34_d2.partial/mount-fe-piston.csv
      sha256: 3b70c3b16372515c2c762cc122490cee337ee131d641e56eb54132feb949981b
  fe-decoupler-1:
    command: hem fe decoupler configs/example-design-decoupler.yaml --mesh coarse
    hem_version: 0.1.0
    inputs:
    - path: configs/example-design-decoupler.yaml
      sha256: 12475ac161d32096f241acd647986c8fe5a2238270d517ba4d7c3b814e8dcf01
    method: 'Z_d = Z_p + 2 Z_h (1 + Z_p/Z_l): plate i w m/Ad^2, holes and rim leak by FE on their sections (P2, coarse mesh);
      fluid 1067 kg/m^3, 3.8 mPa*s; Id, Rd1 fitted over 20-200 Hz; Rd2 = grids (K_entry + K_exit) rho / (2 (n A_hole)^2);
      Ad, gap from the drawing'
    quality:
      band: [20.0, 200.0]
      fit: relative least squares of R + i w I to Z(w), equal weight per frequency
      misfit: 0.1037308256916348
      kind: decoupler
      plate:
        mass: 0.004523893421169302
        mass_from: density 1200 kg/m^3 x area x thickness
        area: 0.0012566370614359172
        Id_plate: 2864.7889756541163
      holes:
        count: 60
        diameter: 0.002
        grid_thickness: 0.002
        grids: 2
        open_area: 0.00018849555921538757
        K_entry: 0.5
        K_exit: 1.0
        end_correction_per_face: 0.0008216
      leak:
        rim_clearance: 0.00025
        R_leak_steady: 69238746.52496833
        largest_flow_fraction: 0.021375701628729822
        note: the leak while the plate rests on a grid is not in the LP model (its contact law blocks the branch)
      mesh:
        level: coarse
        elements: 388
        element: P2 triangles (scikit-fem)
    warnings: ['constant Id, Rd1 miss Z_d(w) by up to 10.4 % over the band']
    uncertainty:
      decoupler.Id: the spread of the constant-parameter form over the band
      decoupler.Rd1: the spread of the constant-parameter form over the band
      decoupler.Rd2: loss coefficients from handbook tables (about 20 %), no stderr
      decoupler.Ad: from the drawing
      decoupler.gap: from the drawing
  fe-stiffness-1:
    command: hem fe stiffness configs/example-design-spring.yaml --mesh coarse --loss-angle 4deg --at-frequency 10Hz
    hem_version: 0.1.0
    inputs:
    - path: configs/example-design-spring.yaml
      sha256: e18677724c4e7e755f1cb0dfb34526d7b78b6c7f4208ce34fcee28bead8b91dd
    method: 'FE (felupe) of example-design-spring: quad9 Q2/P0 (mean dilatation), axisymmetric, element size 4 mm, 475 nodes,
      108 elements, bulk modulus 2 GPa; stroke 4.48941 mm in 8 steps; preload 600 N (mount.preload) at the static deflection
      3.92308 mm; Ks: tangent at 3.92306 mm from a local cubic least-squares fit within 3.36 mm (8 points; standard error
      with truncation 0.0087 N/mm), loading branch; line over 0..4.48941 mm for R^2 and nonlinearity; Kr = 1.4 Ks; generalized
      Maxwell chain of the constant loss angle 4 deg, |K*| = Kr at 10 Hz: nonnegative least squares on 10 log-spaced tau over
      0.01 Hz - 10 kHz (core.rubber.fit_loss_angle)'
    quality:
      r2: 0.9997610599760103
      nonlinearity: 0.008324036824025298
      n: 8
      method: tangent
      branch: loading
      is_loop: false
      window: [0.0, 0.004489410942398936]
      line_slope: 154021.3478791492
      line_intercept: -5.751193413151327
      secant: 152928.22899412614
      tangent: 159844.83609353393
      at: 0.003923057167585817
      force_at: 599.9741242295332
      loss_angle_deg: 4.0
      damping_form: chain
      at_frequency: 10.0
      chain:
        rms_rel: 0.0014842909894255448
        max_rel: 0.007912706323514903
        n: 241
        branches: 10
      fe:
        kind: stiffness
        element: quad9 Q2/P0 (mean dilatation), axisymmetric
        element_size: 0.004
        base_size: 0.004
        level: 0
        nodes: 475
        elements: 108
        bulk_modulus: 2000000000.0
        load_steps: 8
        newton_iterations: [3, 3, 3, 3, 3, 4, 4, 4]
        cutbacks: 0
        final_displacement: 0.004489410942398936
        final_pressure: 0.0
      preload:
        force: 600.0
        from: mount.preload
        static_deflection: 0.003923080404802943
        method: static deflection x0 where the FE stiffness curve (p = 0) carries the preload (PCHIP), then the load case
          from the insert held at x0; results are tangents there
    uncertainty:
      rubber.dynamic_factor: given by --factor, no uncertainty
      rubber.Kr: 'Kr = --factor x Ks: Ks''s standard error times the factor (the factor has none)'
      rubber.chain: 'the chain of the constant --loss-angle with |K*| = Kr at --at-frequency: each value carries Kr''s relative
        standard error (the angle has none); the fit''s own rms error 0.0015 (relative, over 0.01 Hz - 10 kHz) is in quality'
      rubber.Ks: the stderr is the least-squares slope's over the FE curve (its nonlinearity), not the discretisation error;
        run with --convergence
    data:
    - path: /tmp/h34_d2.partial/mount-fe-stiffness.csv
      sha256: 3f7acaeccece9067198cd8aa76aa00c20ef47b5893afc6b8b8b485b857caabf2
  fe-track-1:
    command: hem fe track configs/example-design-track.yaml --mesh coarse
    hem_version: 0.1.0
    inputs:
    - path: configs/example-design-track.yaml
      sha256: 85ed2cfdc061dc4ccb157021a9b8cd0807b574f468a13956f3e042a743894d0e
    method: oscillating laminar flow on the section (rectangle, 12 x 6 mm) by FE, P2 triangles, coarse mesh; Z = Z' L, L =
      60 mm (length); fluid 1067 kg/m^3, 3.8 mPa*s; Ri1, I_duct fitted over [f_t/2, 2 f_t] around the track resonance f_t
      = 23.96 Hz with C1, C2; Ii = I_duct + 2 end corrections; Ri2 = rho sum(K)/(2 A^2) (K = 3.7) + turbulent wall friction
      where turbulent
    quality:
      band: [11.977623985306577, 47.91049594122631]
      fit: relative least squares of R + i w I to Z(w), equal weight per frequency
      misfit: 0.03294011626307384
      kind: inertia track
      band_from: '[f_t/2, 2 f_t] around the track resonance f_t = 23.96 Hz with C1, C2'
      f_t: 23.955247970613154
      section: rectangle, 12 x 6 mm
      area: 7.2e-05
      hydraulic_diameter: 0.007999999999999998
      length: 0.06
      length_from: length
      I_duct: 934580.8533861255
      I_rho_L_over_A: 889166.6666666666
      end_correction:
        per_end: 0.003933251730933805
        ends: 2
        Ii_added: 116577.21102517693
        rule: 0.8216 sqrt(A/pi) per flanged open end (Norris & Sheng 1989)
      Ri2:
        minor: 380777391975.30865
        friction: 0.0
        K_entry: 0.5
        K_exit: 1.0
        K_bends: [1.1, 1.1]
        K_total: 3.7
      flow:
        velocity: 7.944189467769821
        velocity_from: the LP model's peak track velocity at a 1 mm stroke over the band (harmonic balance, decoupler blocked)
        reynolds: 17845.158236021885
        reynolds_stokes: 485.2490939347011
        turbulent: false
      lp_form_error:
        band: [1.0, 50.0]
        R_over_Ri1: [0.2884038084974947, 1.4977365840703585]
        R_over_Ri1_at: [1.0, 50.0]
        I_over_Iduct: [0.9871762928469118, 1.1822989180860604]
        I_over_Iduct_at: [50.0, 1.0]
      mesh:
        level: coarse
        elements: 960
        dofs: 1833
        wall_size: 7.691115323219354e-05
        element: P2 triangles (scikit-fem)
    uncertainty:
      inertia_track.Ii: the spread of the constant-parameter form over the band (least squares), not a discretisation error
      inertia_track.Ri1: the spread of the constant-parameter form over the band (least squares), not a discretisation error
      inertia_track.Ri2: loss coefficients from handbook tables (about 20 %), no stderr
  fit-ogden-1:
    command: hem fit-ogden --uniaxial data/treloar1944_uniaxial.csv --biaxial data/treloar1944_equibiaxial.csv --shear data/treloar1944_pureshear.csv
    hem_version: 0.1.0
    inputs:
    - path: data/treloar1944_uniaxial.csv
      sha256: ab22041d32fed92cb580773f84aae48b4918936a1a517e48ee7f9c261f1443fd
    - path: data/treloar1944_equibiaxial.csv
      sha256: 99d463635f630389e19ee8aa153d6cb9c1aca17a873bb97043715bc7498e5c1f
    - path: data/treloar1944_pureshear.csv
      sha256: f37c63c91edbd4b92102cc467277bbef9fa60ada84361f629385f25e5ec5f0f2
    method: 3-term Ogden, relative residuals, variable projection from 24 seeded starts, joint polish
    quality:
      r2: 0.9903009444425841
      rms_rel: 0.09001907456627593
      n: 53
      cost: 0.14476501572417053
      condition_number: 4891.809090152935
      cases:
        uniaxial:
          source: data/treloar1944_uniaxial.csv
          n: 24
          r2: 0.9903009444425841
          rms_rel: 0.05095000084231459
          max_rel: 0.12107042862737949
        biaxial:
          source: data/treloar1944_equibiaxial.csv
          n: 16
          r2: 0.9995115807933195
          rms_rel: 0.0872796261210852
          max_rel: 0.3162441614009567
        shear:
          source: data/treloar1944_pureshear.csv
          n: 13
          r2: 0.9954345320077792
          rms_rel: 0.09001907456627593
          max_rel: 0.2895681791465219
      stability:
        uniaxial: stable
        biaxial: stable
        shear: stable
      stability_range: [0.2, 8.0]
