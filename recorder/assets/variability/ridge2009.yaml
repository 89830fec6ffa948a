# ridge2009's trial-to-trial variability (recorder/variability.py; docs/variability.md lists every value).
# Each value: nominal, distribution (normal: nominal + N(0, sigma); lognormal: nominal * exp(N(0, sigma));
# uniform: U(low, high)), optional clip bounds low/high, unit, per (trial, or session: one draw per block of
# session_trials consecutive trials) and its source. At level "none" every value is its nominal: the clean rig.
# Offsets add to the rig's own placement (3 mm, 2 degrees), scales multiply an object's nominal values
# (recorder/assets/objects.yaml).

session_trials: 20  # assumed: one sitting of the experiment under one light is about 20 pushes

values:
  placement.dx_m:
    {nominal: 0.0, distribution: normal, sigma: 0.010, low: -0.030, high: 0.030, unit: m,
     source: "paper sec. 6.1: each object 'placed centred at the start position' by hand; the spread is assumed
       (placed by eye on a marked spot, no fixture: about 1 cm)"}
  placement.dy_m:
    {nominal: 0.0, distribution: normal, sigma: 0.010, low: -0.030, high: 0.030, unit: m,
     source: "paper sec. 6.1 (as placement.dx_m); assumed 1 cm"}
  placement.dyaw_deg:
    {nominal: 0.0, distribution: normal, sigma: 10.0, low: -30.0, high: 30.0, unit: deg,
     source: "paper sec. 6.1: 'with a consistent orientation', by hand; assumed 10 degrees by eye"}
  object.mass_scale:
    {nominal: 1.0, distribution: normal, sigma: 0.02, low: 0.94, high: 1.06, unit: "",
     source: "assumed: the same object each push; contents shift and settle (liquid in the carton, wipes in
       the canister), 2 %"}
  object.friction_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.15, low: 0.6, high: 1.6, unit: "",
     source: "published measurement: repeated friction tests of one material pair scatter by 10-20 %
       (Blau 2001, The significance and use of the friction coefficient, Tribology International 34:585-591);
       spot on the table, dust and wear; 15 %"}
  object.rolling_resistance_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.3, low: 0.6, high: 2.0, unit: "",
     source: "assumed: a can's rolling resistance on laminate varies with its seam, dents, label and the spot
       on the table; 30 %, no less than 0.6 of nominal (a can at 0.6 rolls about 0.8 m, the table's length)"}
  object.restitution_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.3, low: 0.3, high: 3.0, unit: "",
     source: "assumed: cardboard, tinplate and plastic against laminate; restitution is poorly known, 30 %"}
  push.line_dy_m:
    {nominal: 0.0, distribution: normal, sigma: 0.004, low: -0.012, high: 0.012, unit: m,
     source: "Katana 6M datasheet: repeatability +-0.1 mm; the push line's error is the arm-to-workspace
       calibration ('swift arm/workspace calibration from within Matlab', paper sec. 3.1); assumed 4 mm"}
  push.height_dz_m:
    {nominal: 0.0, distribution: normal, sigma: 0.002, low: -0.004, high: 0.006, unit: m,
     source: "assumed: the same calibration, vertically (fingertips 8 mm above the table, +-2 mm)"}
  push.speed_scale:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "",
     source: "paper sec. 6.1: 'at a fixed speed' through Golem's linear trajectories; DC motors under their
       controllers, assumed 3 %"}
  arm.stiffness_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.3, low: 0.4, high: 2.5, unit: "",
     source: "assumed: the joint position loops of the Katana's DC motors and gears (PD drives of finite
       stiffness, recorder/arm.py) differ with load, temperature and firmware gains; 30 %"}
  camera.exposure_gain:
    {nominal: 1.0, distribution: lognormal, sigma: 0.10, low: 0.7, high: 1.4, unit: "",
     source: "assumed: the Flea's auto exposure settles differently per scene, 10 %"}
  camera.wb_red_gain:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "",
     source: "assumed: the Flea's auto white balance, 3 % per channel"}
  camera.wb_blue_gain:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "",
     source: "assumed: the Flea's auto white balance, 3 % per channel"}
  stereo.exposure_gain:
    {nominal: 1.0, distribution: lognormal, sigma: 0.10, low: 0.7, high: 1.4, unit: "",
     source: "assumed: the Bumblebee 2's auto exposure, 10 %"}
  light.azimuth_deg:
    {nominal: 0.0, distribution: normal, sigma: 30.0, low: -90.0, high: 90.0, unit: deg, per: session,
     source: "paper sec. 4.2: background subtraction alone fails 'due to changes in lighting'; daylight and
       room light between sittings, assumed 30 degrees"}
  light.elevation_deg:
    {nominal: 0.0, distribution: normal, sigma: 10.0, low: -30.0, high: 20.0, unit: deg, per: session,
     source: "paper sec. 4.2 (as light.azimuth_deg); assumed 10 degrees"}
  light.intensity_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.5, high: 1.8, unit: "", per: session,
     source: "paper sec. 4.2 (as light.azimuth_deg); assumed 20 %"}
  light.ambient_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.5, high: 1.8, unit: "", per: session,
     source: "paper sec. 4.2 (as light.azimuth_deg); assumed 20 %"}

sensors:
  camera:
    kind: colour
    full_well_e: 15000
    read_noise_e: 20
    gamma: 2.2
    source: "Point Grey Flea (paper sec. 3.2; Sony ICX424 CCD, 7.4 um pixels): full well and read noise of
      that sensor class, assumed 15 000 e- and 20 e-"
  stereo_intensity:
    kind: colour
    full_well_e: 15000
    read_noise_e: 20
    gamma: 2.2
    source: "Point Grey Bumblebee 2 grayscale (paper sec. 3.2; Sony ICX204-class CCD): assumed as the Flea"
  stereo:
    kind: stereo
    baseline_m: 0.12
    matching_sigma_px: 0.1
    subpixel_px: 0.0625
    edge_jump_m: 0.01
    edge_width: 1
    edge_hole_probability: 0.7
    max_range_m: 2.5
    source: "Point Grey Bumblebee 2 datasheet: 12 cm baseline; matching noise 0.1 px and disparity steps of
      1/16 px assumed (sub-pixel correlation stereo); holes along depth edges as the rig's earlier model"
