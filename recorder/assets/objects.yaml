# The object library: household objects with real dimensions (metres), masses (kg), friction against the
# table and colours (linear RGB in 0..1). Each object is a list of parts in the object frame (origin at the
# centre of its bounding box, z up as the object rests, x along the push direction). A part is a box
# (size: [x, y, z]), a cylinder (radius, length, axis x|y|z) or a sphere (radius); `collide: false` marks
# a visual-only detail (a label band, a lid). Mass is spread over the colliding parts by volume.
# friction is the surface's own coefficient (PhysX averages it with the table's); rolling_resistance is the
# dimensionless rolling-resistance coefficient of a round object (PhysX models none).

book:
  mass: 0.55
  friction: {static: 0.45, dynamic: 0.38}
  parts:
    - {shape: box, size: [0.160, 0.235, 0.030], colour: [0.45, 0.06, 0.05]}
    - {shape: box, size: [0.161, 0.236, 0.024], offset: [0.0005, 0.0, 0.0], colour: [0.86, 0.83, 0.74], collide: false}

cd_box:
  mass: 0.17
  friction: {static: 0.35, dynamic: 0.30}
  parts:
    - {shape: box, size: [0.125, 0.142, 0.024], colour: [0.62, 0.66, 0.70]}
    - {shape: box, size: [0.118, 0.120, 0.0245], offset: [0.0, 0.008, 0.0], colour: [0.10, 0.18, 0.45], collide: false}

tea_box:
  mass: 0.12
  friction: {static: 0.42, dynamic: 0.36}
  parts:
    - {shape: box, size: [0.065, 0.150, 0.075], colour: [0.13, 0.42, 0.16]}
    - {shape: box, size: [0.0655, 0.090, 0.040], offset: [0.0, -0.02, 0.005], colour: [0.85, 0.70, 0.18], collide: false}

drink_carton:
  mass: 1.04
  friction: {static: 0.40, dynamic: 0.34}
  parts:
    - {shape: box, size: [0.095, 0.195, 0.065], colour: [0.92, 0.92, 0.90]}
    - {shape: box, size: [0.0955, 0.110, 0.0655], offset: [0.0, 0.02, 0.0], colour: [0.95, 0.45, 0.05], collide: false}

wipes_canister:
  mass: 0.45
  friction: {static: 0.40, dynamic: 0.35}
  rolling_resistance: 0.004
  parts:
    - {shape: cylinder, radius: 0.0425, length: 0.170, axis: y, colour: [0.88, 0.90, 0.92]}
    - {shape: cylinder, radius: 0.0428, length: 0.025, axis: y, offset: [0.0, 0.0725, 0.0], colour: [0.10, 0.45, 0.75], collide: false}
    - {shape: cylinder, radius: 0.0428, length: 0.080, axis: y, offset: [0.0, -0.01, 0.0], colour: [0.20, 0.60, 0.35], collide: false}

pepsi_can:
  mass: 0.36
  friction: {static: 0.35, dynamic: 0.30}
  rolling_resistance: 0.004
  parts:
    - {shape: cylinder, radius: 0.033, length: 0.122, axis: y, colour: [0.03, 0.12, 0.55]}
    - {shape: cylinder, radius: 0.0332, length: 0.030, axis: y, offset: [0.0, 0.005, 0.0], colour: [0.80, 0.05, 0.10], collide: false}
    - {shape: cylinder, radius: 0.0333, length: 0.010, axis: y, offset: [0.0, 0.005, 0.0], colour: [0.95, 0.95, 0.95], collide: false}

sprite_can:
  mass: 0.36
  friction: {static: 0.35, dynamic: 0.30}
  rolling_resistance: 0.004
  parts:
    - {shape: cylinder, radius: 0.033, length: 0.122, axis: y, colour: [0.05, 0.45, 0.15]}
    - {shape: cylinder, radius: 0.0332, length: 0.040, axis: y, offset: [0.0, -0.01, 0.0], colour: [0.95, 0.85, 0.10], collide: false}

tennis_ball_tube:
  mass: 0.23
  friction: {static: 0.40, dynamic: 0.35}
  rolling_resistance: 0.004
  parts:
    - {shape: cylinder, radius: 0.038, length: 0.205, axis: y, colour: [0.85, 0.88, 0.15]}
    - {shape: cylinder, radius: 0.0383, length: 0.018, axis: y, offset: [0.0, 0.0935, 0.0], colour: [0.95, 0.95, 0.95], collide: false}
    - {shape: cylinder, radius: 0.0383, length: 0.010, axis: y, offset: [0.0, -0.0975, 0.0], colour: [0.55, 0.57, 0.60], collide: false}

tennis_ball:
  mass: 0.057
  friction: {static: 0.60, dynamic: 0.50}
  rolling_resistance: 0.010
  parts:
    - {shape: sphere, radius: 0.0335, colour: [0.80, 0.90, 0.10]}
