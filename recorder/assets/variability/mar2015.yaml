# mar2015's trial-to-trial variability (recorder/variability.py; docs/variability.md lists every value).
# Each value: nominal, distribution (normal: nominal + N(0, sigma); lognormal: nominal * exp(N(0, sigma));
# uniform: U(low, high)), optional clip bounds low/high, unit, per (trial; action: one draw per pull; session:
# one draw per block of session_trials consecutive trials) and its source. At level "none" every value is its
# nominal: the clean rig. Offsets add to the rig's own noises (the cube's 1 cm home jitter, --tracker-noise,
# --grasp-turn), scales multiply the tool set's nominal cube and the hand's drive (recorder/hand.py).
# The reaching error is horizontal: the table's height is known to the robot (iKinGaze projects on the table
# plane, paper sec. II-C), and a tool driven below the table top wedged the cube under it until PhysX flung it
# 40-60 cm (a simulation artefact, not a reach).

session_trials: 21  # assumed: one sitting is one pass over the 21 tool-poses

values:
  cube.mass_scale:
    {nominal: 1.0, distribution: normal, sigma: 0.02, low: 0.94, high: 1.06, unit: "",
     source: "assumed: the same cube every pull; 2 %"}
  cube.friction_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.15, low: 0.6, high: 1.6, unit: "",
     source: "published measurement: repeated friction tests of one material pair scatter by 10-20 %
       (Blau 2001, The significance and use of the friction coefficient, Tribology International 34:585-591);
       15 %"}
  cube.restitution_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.3, low: 0.3, high: 3.0, unit: "",
     source: "assumed: restitution is poorly known, 30 %"}
  reach.bias_x_m:
    {nominal: 0.0, distribution: normal, sigma: 0.010, low: -0.03, high: 0.03, unit: m,
     source: "paper sec. II-C: the cube is located by a particle-filter tracker in the image projected on the
       table plane by iKinGaze from the robot's kinematics, and reached by the Cartesian Interface; the error
       of that eye-hand chain is assumed of the order of the iCub's (centimetres): 1 cm per trial"}
  reach.bias_y_m:
    {nominal: 0.0, distribution: normal, sigma: 0.010, low: -0.03, high: 0.03, unit: m,
     source: "paper sec. II-C (as reach.bias_x_m); assumed 1 cm per trial"}
  reach.dx_m:
    {nominal: 0.0, distribution: normal, sigma: 0.005, low: -0.015, high: 0.015, unit: m, per: action,
     source: "assumed: each reach of the Cartesian Interface ends within its tolerance and each tracker
       reading differs; 5 mm per pull"}
  reach.dy_m:
    {nominal: 0.0, distribution: normal, sigma: 0.005, low: -0.015, high: 0.015, unit: m, per: action,
     source: "assumed (as reach.dx_m): 5 mm per pull"}
  pull.speed_scale:
    {nominal: 1.0, distribution: normal, sigma: 0.05, low: 0.85, high: 1.15, unit: "",
     source: "assumed: the Cartesian Interface's trajectory time is honoured within a few percent; 5 %"}
  grasp.turn_deg:
    {nominal: 0.0, distribution: normal, sigma: 3.0, low: -10.0, high: 10.0, unit: deg,
     source: "paper sec. II-A: 'tools have to be given to the robot in a particular configuration'; a tool
       handed over is not turned in the hand exactly the same each time, assumed 3 degrees about the handle"}
  hand.linear_stiffness_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.3, low: 0.4, high: 2.5, unit: "",
     source: "assumed: compliance of the iCub's tendon-driven arm and of the grasp (recorder/hand.py's drive,
       3000 N/m nominal), 30 %"}
  hand.angular_stiffness_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.4, low: 0.3, high: 3.0, unit: "",
     source: "assumed: the tool turns in the soft, underactuated fingers under load (slip and compliance of
       the grasp; recorder/hand.py's rotational drive, 300 N m/rad nominal), 40 %"}
  eye.exposure_gain:
    {nominal: 1.0, distribution: lognormal, sigma: 0.10, low: 0.7, high: 1.4, unit: "",
     source: "assumed: the eye camera's auto exposure settles differently per scene, 10 %"}
  eye.wb_red_gain:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "",
     source: "assumed: the eye camera's auto white balance, 3 % per channel"}
  eye.wb_blue_gain:
    {nominal: 1.0, distribution: normal, sigma: 0.03, low: 0.9, high: 1.1, unit: "",
     source: "assumed: the eye camera's auto white balance, 3 % per channel"}
  light.azimuth_deg:
    {nominal: 0.0, distribution: normal, sigma: 30.0, low: -90.0, high: 90.0, unit: deg, per: session,
     source: "assumed: room and daylight between sittings (the paper's simulator renders one fixed light),
       30 degrees"}
  light.elevation_deg:
    {nominal: 0.0, distribution: normal, sigma: 10.0, low: -30.0, high: 20.0, unit: deg, per: session,
     source: "assumed (as light.azimuth_deg): 10 degrees"}
  light.intensity_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.5, high: 1.8, unit: "", per: session,
     source: "assumed (as light.azimuth_deg): 20 %"}
  light.ambient_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.5, high: 1.8, unit: "", per: session,
     source: "assumed (as light.azimuth_deg): 20 %"}

sensors:
  eye:
    kind: colour
    full_well_e: 15000
    read_noise_e: 20
    gamma: 2.2
    source: "the iCub's eyes, Point Grey Dragonfly 2 colour cameras (640x480, Sony ICX424-class CCD): full well
      and read noise assumed 15 000 e- and 20 e- (the paper's simulated data came from noise-free renders)"
