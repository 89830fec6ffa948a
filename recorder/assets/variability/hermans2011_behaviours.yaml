# hermans2011's behaviour attempts' variability (recorder/variability.py, recorder/hermans2011_behaviours.py): the
# Pioneer 3-DX tries each behaviour on an object on the arena floor, both found by the overhead camera. Each
# value: nominal, distribution (normal: nominal + N(0, sigma); lognormal: nominal * exp(N(0, sigma))), clip bounds
# low/high, unit, and its source; every value is drawn once an attempt (per: trial). At level "none" every value is
# its nominal: the object square to the approach at the origin, the robot driving exactly on the approach line,
# the floor, gripper and wheels as recorder/hermans2011.py sets them (the rig of the first behaviour sessions).
# The paper (sec. VI-A) had a person place the object and record each attempt's success, with an affordance that
# succeeded "in only a constrained situation" counted absent: these draws are that situation's spread.

values:
  approach.lateral_m:
    {nominal: 0.0, distribution: normal, sigma: 0.014, low: -0.04, high: 0.04, unit: m,
     source: "paper sec. VI-A: the overhead camera localises both the robot and the object; about 1 cm each
       (recorder/assets/variability/hermans2011.yaml, overhead.dx_m), so sqrt(2) cm between them across the drive"}
  approach.heading_deg:
    {nominal: 0.0, distribution: normal, sigma: 3.0, low: -8.0, high: 8.0, unit: deg,
     source: "assumed: the base's heading from the overhead camera over its 45 cm length (1 cm at each end: about
       2.5 degrees) and the wheel controller's drift on the way in"}
  placement.yaw_deg:
    {nominal: 0.0, distribution: normal, sigma: 10.0, low: -25.0, high: 25.0, unit: deg,
     source: "assumed: a person sets the object down for each attempt, facing the approach only roughly (the
       paper counts an affordance that needs one pose as absent)"}
  floor.friction_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.2, low: 0.6, high: 1.6, unit: "",
     source: "assumed: the arena floor's friction from patch to patch (dust, wear, seams), 20 %; it scales the
       floor's coefficients, which PhysX averages with the object's and the tyres'"}
  gripper.force_scale:
    {nominal: 1.0, distribution: lognormal, sigma: 0.15, low: 0.7, high: 1.4, unit: "",
     source: "assumed: the Pioneer gripper's paddle motor squeezes to a current limit that moves with the battery's
       charge (12 V lead-acid: about 15 % over a run)"}
  drive.speed_scale:
    {nominal: 1.0, distribution: normal, sigma: 0.05, low: 0.85, high: 1.15, unit: "",
     source: "assumed: the wheels' speed control under load and battery charge, 5 %"}
