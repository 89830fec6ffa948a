# ridge2013's variability (recorder/variability.py): a human pushes objects placed at random, watched by a
# Kinect and an electromagnetic tracker. Values are drawn per trial, as offsets and scales of the rig's own
# nominal (recorder/ridge2013.py); ``none`` draws them at 0 and 1: every object at the workspace centre, square to
# the camera, pushed exactly through the region at 0.15 m/s.
values:
  placement.dx_m:
    nominal: 0.0
    distribution: uniform
    low: -0.12
    high: 0.12
    unit: m
    source: "paper §IV: objects 'placed at random start locations within the workspace and within view of the Kinect'; bounds: the table area the camera sees whole [assumed]"
  placement.dy_m:
    nominal: 0.0
    distribution: uniform
    low: -0.15
    high: 0.15
    unit: m
    source: "paper §IV (as placement.dx_m); bounds [assumed]"
  placement.dyaw_deg:
    nominal: 0.0
    distribution: uniform
    low: -180.0
    high: 180.0
    unit: deg
    source: "paper §II-A: objects 'placed at arbitrary locations', pushed 'from various directions'"
  object.mass_scale:
    nominal: 1.0
    distribution: lognormal
    sigma: 0.05
    low: 0.85
    high: 1.15
    source: "assumed: packed goods vary by a few per cent around the label's weight"
  object.friction_scale:
    nominal: 1.0
    distribution: lognormal
    sigma: 0.10
    low: 0.7
    high: 1.4
    source: "assumed: card and plastic on wood, friction varying with the spot on the table and the print"
  push.speed_scale:
    nominal: 1.0
    distribution: lognormal
    sigma: 0.30
    low: 0.4
    high: 2.3
    source: "assumed: a deliberate hand push, 0.1 to 0.3 m/s on average (the rig's 0.15 m/s scaled; 0.06 to 0.35 m/s)"
  push.peak_skew_scale:
    nominal: 1.0
    distribution: lognormal
    sigma: 0.15
    low: 0.7
    high: 1.4
    source: "assumed: the speed peak of a hand's point-to-point move lies near mid-move (Flash & Hogan 1985, minimum jerk), early or late by a little; the exponent warps time before the minimum-jerk profile"
  push.wobble_lateral_m:
    nominal: 0.0
    distribution: normal
    sigma: 0.003
    low: -0.01
    high: 0.01
    unit: m
    source: "assumed: paper §II-B: pushes 'always follow an approximately linear trajectory'; a few mm of sideways sway"
  push.wobble_vertical_m:
    nominal: 0.0
    distribution: normal
    sigma: 0.0015
    low: -0.005
    high: 0.005
    unit: m
    source: "assumed: the hand slides near the table, less sway up and down than sideways"
  push.wobble_cycles_scale:
    nominal: 1.0
    distribution: uniform
    low: 0.5
    high: 1.5
    source: "assumed: about one slow sway over the push (the rig's one cycle scaled)"
  push.wobble_phase_deg:
    nominal: 0.0
    distribution: uniform
    low: 0.0
    high: 360.0
    unit: deg
    source: "assumed: the sway starts anywhere in its cycle"
  push.start_jitter_m:
    nominal: 0.0
    distribution: normal
    sigma: 0.01
    low: -0.025
    high: 0.025
    unit: m
    source: "assumed: where the hand starts, along the push, varies by about a centimetre"
  push.end_jitter_m:
    nominal: 0.0
    distribution: normal
    sigma: 0.015
    low: -0.03
    high: 0.03
    unit: m
    source: "assumed: how far the hand follows through varies by 1 to 2 cm"
  push.aim_lateral_m:
    nominal: 0.0
    distribution: normal
    sigma: 0.008
    low: -0.02
    high: 0.02
    unit: m
    source: "paper §IV: the experimenter attempted 'to keep the pushes within reasonable limits' of the five regions; size [assumed]"
  push.aim_height_m:
    nominal: 0.0
    distribution: normal
    sigma: 0.006
    low: -0.015
    high: 0.015
    unit: m
    source: "paper §IV (as push.aim_lateral_m); size [assumed]"
  push.aim_yaw_deg:
    nominal: 0.0
    distribution: normal
    sigma: 4.0
    low: -10.0
    high: 10.0
    unit: deg
    source: "paper §IV: pushes 'from the direction of the field of view of the Kinect'; the spread [assumed]"
sensors:
  kinect_depth:
    kind: structured_light
    axial_k: 0.0016
    focal_px: 580.0
    baseline_m: 0.075
    subpixel_px: 0.125
    edge_jump_m: 0.02
    edge_hole_probability: 0.5
    min_range_m: 0.5
    max_range_m: 5.0
    source: "Khoshelham & Elberink 2012 (Sensors 12:1437): random depth error grows with z², 4 cm at 5 m; Kinect v1 IR focal ~580 px, baseline 7.5 cm, disparity in 1/8 px; range 0.5 to 5 m; edge holes [assumed]"
  kinect_colour:
    kind: colour
    full_well_e: 6000.0
    read_noise_e: 8.0
    source: "assumed: a small consumer CMOS colour sensor (the Kinect v1's 1.3 MP camera)"
  tracker:
    kind: tracker
    position_m: 0.0015
    orientation_deg: 0.4
    source: "Polhemus Patriot datasheet: static accuracy 0.06 in RMS position, 0.40 deg RMS orientation (sensor within 30 in of the source); update rate 60 Hz per sensor"
