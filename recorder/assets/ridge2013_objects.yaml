# The objects of Ridge & Ude (2013), Fig. 4, in the format of objects.yaml (metres, kg, linear RGB; object
# frame: origin at the centre of the bounding box, z up as it rests). The paper names the objects and shows
# them but gives no sizes or masses; these are those of the retail items they are [assumed: measured on
# typical packs of each kind]. Four flat-surfaced boxes and one curved object, an upright bottle (a cylinder
# with flat ends, so it stands). Standing boxes topple when pushed high enough: a box of depth d pushed at
# height z tips before it slides when z > d / (2·mu).

book:  # a hardback lying flat
  mass: 0.65
  friction: {static: 0.45, dynamic: 0.38}
  parts:
    - {shape: box, size: [0.170, 0.240, 0.032], colour: [0.10, 0.22, 0.48]}
    - {shape: box, size: [0.171, 0.241, 0.026], offset: [0.0005, 0.0, 0.0], colour: [0.90, 0.88, 0.80], collide: false}

marshmallow_box:  # a carton of marshmallows, standing
  mass: 0.20
  friction: {static: 0.42, dynamic: 0.36}
  parts:
    - {shape: box, size: [0.120, 0.080, 0.160], colour: [0.92, 0.55, 0.70]}
    - {shape: box, size: [0.1205, 0.0805, 0.060], offset: [0.0, 0.0, 0.030], colour: [0.95, 0.95, 0.95], collide: false}

cookie_packet:  # a wrapped packet of cookies, lying
  mass: 0.30
  friction: {static: 0.38, dynamic: 0.32}
  parts:
    - {shape: box, size: [0.210, 0.075, 0.060], colour: [0.78, 0.12, 0.10]}
    - {shape: box, size: [0.080, 0.0755, 0.0605], offset: [0.0, 0.0, 0.0], colour: [0.95, 0.80, 0.25], collide: false}

biscuit_box:  # a tall, thin carton of biscuits, standing
  mass: 0.25
  friction: {static: 0.42, dynamic: 0.36}
  parts:
    - {shape: box, size: [0.140, 0.050, 0.210], colour: [0.20, 0.50, 0.22]}
    - {shape: box, size: [0.1405, 0.0505, 0.070], offset: [0.0, 0.0, -0.040], colour: [0.88, 0.75, 0.40], collide: false}

yoghurt_bottle:  # a 500 ml drinking-yoghurt bottle, full, standing; the cap is visual only
  mass: 0.55
  friction: {static: 0.40, dynamic: 0.34}
  parts:
    - {shape: cylinder, radius: 0.034, length: 0.170, axis: z, flat_ends: true, colour: [0.95, 0.95, 0.93]}
    - {shape: cylinder, radius: 0.0343, length: 0.070, axis: z, offset: [0.0, 0.0, 0.010], colour: [0.30, 0.55, 0.85], collide: false}
    - {shape: cylinder, radius: 0.018, length: 0.015, axis: z, offset: [0.0, 0.0, 0.0925], colour: [0.90, 0.75, 0.10], collide: false}
