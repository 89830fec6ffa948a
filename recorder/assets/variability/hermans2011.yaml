# hermans2011's variability (recorder/variability.py): a Pioneer 3-DX views each object on the floor from
# several viewpoints with its PTZ camera, localised by an overhead camera. Each value: nominal, distribution
# (normal: nominal + N(0, sigma); lognormal: nominal * exp(N(0, sigma)); uniform: U(low, high)), optional clip
# bounds low/high, unit, per (trial: one object; action: one view of it; session: a block of session_trials
# consecutive objects under one light) and its source. At level "none" every value is its nominal: the
# object at the arena centre, square to the world axes, every view 1.5 m away at evenly spaced bearings.

session_trials: 10  # assumed: about ten objects in one sitting under one light

values:
  placement.x_m:
    {nominal: 0.0, distribution: uniform, low: -0.25, high: 0.25, unit: m,
     source: "paper sec. VI-A and Fig. 5: objects lie on the floor of the robot's arena, found in the overhead
       view; where in it is assumed (within half a metre of its centre)"}
  placement.y_m:
    {nominal: 0.0, distribution: uniform, low: -0.25, high: 0.25, unit: m,
     source: "paper sec. VI-A (as placement.x_m); assumed"}
  placement.yaw_deg:
    {nominal: 0.0, distribution: uniform, low: -180.0, high: 180.0, unit: deg,
     source: "paper sec. VI-A: objects in any pose (an affordance that holds only in one pose counts as absent)"}
  view.start_bearing_deg:
    {nominal: 0.0, distribution: uniform, low: 0.0, high: 360.0, unit: deg,
     source: "assumed: the robot comes to an object from wherever it was"}
  view.bearing_jitter_deg:
    {nominal: 0.0, distribution: normal, sigma: 8.0, low: -20.0, high: 20.0, unit: deg, per: action,
     source: "assumed: viewpoints spread around the object, evenly give or take a few degrees"}
  view.distance_m:
    {nominal: 1.5, distribution: uniform, low: 1.0, high: 2.0, unit: m, per: action,
     source: "assumed: the PTZ's zoom range (Canon VC-C4, 47.5 to 3 degrees across) covers the apparent size
       of recorder/hermans2011.py's magnification from 1.0 m outwards; the arena of Fig. 5 is a few metres"}
  overhead.dx_m:
    {nominal: 0.0, distribution: normal, sigma: 0.01, low: -0.03, high: 0.03, unit: m, per: action,
     source: "assumed: the overhead camera's object position, about one pixel (1 cm) of a 640-pixel view of a
       5 m arena"}
  overhead.dy_m:
    {nominal: 0.0, distribution: normal, sigma: 0.01, low: -0.03, high: 0.03, unit: m, per: action,
     source: "assumed (as overhead.dx_m)"}
  overhead.distance_scale:
    {nominal: 1.0, distribution: normal, sigma: 0.02, low: 0.94, high: 1.06, unit: "", per: action,
     source: "paper sec. VI-A: the robot 'uses the distance estimate to the object to zoom'; its error (and so
       the magnification's) assumed 2 %"}
  camera.exposure_gain:
    {nominal: 1.0, distribution: lognormal, sigma: 0.10, low: 0.7, high: 1.4, unit: "", per: action,
     source: "assumed: the VC-C4's auto exposure settles differently for each view, 10 %"}
  camera.wb_red_gain:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "", per: action,
     source: "assumed: the VC-C4's auto white balance, 3 % per channel"}
  camera.wb_blue_gain:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "", per: action,
     source: "assumed: the VC-C4's auto white balance, 3 % per channel"}
  light.azimuth_deg:
    {nominal: 0.0, distribution: normal, sigma: 40.0, low: -120.0, high: 120.0, unit: deg, per: session,
     source: "assumed: room light and daylight from the windows differ between sittings"}
  light.elevation_deg:
    {nominal: 0.0, distribution: normal, sigma: 10.0, low: -30.0, high: 20.0, unit: deg, per: session,
     source: "assumed (as light.azimuth_deg)"}
  light.intensity_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.5, high: 1.8, unit: "", per: session,
     source: "assumed (as light.azimuth_deg), 20 %"}
  light.ambient_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.5, high: 1.8, unit: "", per: session,
     source: "assumed (as light.azimuth_deg), 20 %"}

sensors:
  camera:
    kind: colour
    full_well_e: 8000.0
    read_noise_e: 12.0
    source: "assumed: the Canon VC-C4's 1/4-inch interline CCD (about 410 000 pixels, NTSC), no published
      EMVA 1288 figures"
