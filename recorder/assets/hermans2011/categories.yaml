# The six object categories of Hermans et al. (2011), section VI (each named as its instances' ids begin): how
# many instances each has, how many of the session's images show them, the paper's shape labels, and the kinds
# of object within each, with the real ranges an instance is drawn from (metres, kilograms). The paper gives 8
# to 12 instances and 55 to 67 images per category and 375 images in all; the split below is assumed within
# those bounds.
# Each kind: geometry (the generator in recorder/hermans2011_objects.py), its dimension ranges, the weight
# range (the instance's mass, spread over its parts in proportion to material density x volume), the
# material of each part, the colour sets an instance picks one of (names of `colours`), and `source` for the
# ranges (or "assumed"); `fill` (containers) draws the share of the capacity filled with water, whose
# weight adds to the empty container's; `pattern` paints a second colour on a one-part object (patches, seams or band). Instances cycle through the kinds in order; the rest is drawn from the ranges.

colours:
  # sRGB base colours of the paper's nine colour attributes; an instance's shade varies around them.
  # Natural wood and kraft cardboard count as orange (the nine have no brown; assumed).
  blue: [0.10, 0.25, 0.70]
  red: [0.75, 0.08, 0.07]
  yellow: [0.92, 0.80, 0.10]
  purple: [0.42, 0.16, 0.58]
  green: [0.13, 0.52, 0.18]
  orange: [0.90, 0.45, 0.08]
  black: [0.06, 0.06, 0.07]
  white: [0.88, 0.88, 0.86]
  gray: [0.48, 0.48, 0.50]

categories:
  ball:
    count: 10
    images: 62
    shape: [spherical]
    kinds:
      tennis:
        geometry: ball
        diameter: [0.0654, 0.0686]
        weight: [0.0560, 0.0594]
        materials: {shell: cloth}
        extra_materials: [rubber]  # the pressurised rubber core under the felt
        colours: [[yellow], [green]]  # optic yellow, labelled either way
        source: "ITF Rules of Tennis 2024, appendix I (diameter 6.54-6.86 cm, mass 56.0-59.4 g)"
      football:
        geometry: ball
        diameter: [0.216, 0.223]
        weight: [0.410, 0.450]
        materials: {shell: plastic}
        colours: [[white, black], [white, blue], [white, red]]
        pattern: patches
        source: "IFAB Laws of the Game 2023/24, law 2 (circumference 68-70 cm, 410-450 g)"
      basketball:
        geometry: ball
        diameter: [0.238, 0.245]
        weight: [0.567, 0.650]
        materials: {shell: rubber}
        colours: [[orange, black]]
        pattern: seams
        source: "FIBA Official Basketball Rules 2022, ball size 7 (circumference 74.9-78.0 cm, 567-650 g)"
      playground:
        geometry: ball
        diameter: [0.13, 0.25]
        weight: [0.15, 0.45]
        materials: {shell: rubber}
        colours: [[red], [blue], [green], [purple], [yellow]]
        source: "assumed (inflated vinyl/rubber play balls of 5-10 inch)"
  book:
    count: 10
    images: 60
    shape: [2D-boxy]  # lying flat
    kinds:
      paperback:
        geometry: book
        length: [0.178, 0.234]
        width: [0.110, 0.156]
        thickness: [0.010, 0.040]
        board: 0.0006  # cover thickness, m
        density: [600, 800]  # bound book, kg/m³: weight follows from it and the size
        materials: {cover: paper, pages: paper}
        colours: [[red], [blue], [white], [yellow], [black], [orange], [green]]
        source: "UK paperback formats A (110x178 mm) to C (135x216 mm) and US trade (152x229 mm); book density assumed"
      hardcover:
        geometry: book
        length: [0.210, 0.305]
        width: [0.140, 0.230]
        thickness: [0.015, 0.050]
        board: 0.0025
        density: [650, 850]
        materials: {cover: paper, pages: paper}
        colours: [[red], [blue], [green], [black], [purple], [gray]]
        source: "common hardcover trim sizes (Royal 156x234 mm to Crown quarto 189x246 mm, coffee-table to ~230x305 mm); density assumed"
  box:
    count: 10
    images: 63
    shape: [3D-boxy]
    kinds:
      cardboard:
        geometry: box
        edges: [0.10, 0.45]
        weight: [0.08, 0.60]
        materials: {walls: paper}
        colours: [[orange], [white], [orange, white]]
        source: "assumed (shipping and shoe boxes, FEFCO 0201 single-wall: 400-600 g/m² board)"
      printed:
        geometry: box
        edges: [0.07, 0.32]
        weight: [0.05, 0.40]
        materials: {walls: paper}
        colours: [[red, white], [blue, white], [green, yellow], [yellow], [purple, white]]
        source: "assumed (cereal, tea and toy cartons)"
      wooden:
        geometry: box
        edges: [0.12, 0.35]
        weight: [0.40, 2.00]
        materials: {walls: wood}
        colours: [[orange]]
        source: "assumed (craft and wine boxes, 8-12 mm pine)"
      storage:
        geometry: box
        edges: [0.15, 0.40]
        weight: [0.25, 1.20]
        materials: {walls: plastic}
        colours: [[blue], [red], [green], [white], [gray]]
        source: "assumed (polypropylene storage boxes)"
  container:
    count: 12
    images: 67
    shape: [cylindrical]
    kinds:
      mug:
        geometry: mug
        diameter: [0.075, 0.095]
        height: [0.085, 0.120]
        weight: [0.28, 0.42]
        materials: {body: ceramic, handle: ceramic}
        colours: [[white], [blue], [red], [yellow], [black], [green]]
        source: "assumed (8-12 oz stoneware mugs, e.g. 8.2 cm x 9.5 cm, 350 g)"
      bottle:
        geometry: bottle
        diameter: [0.060, 0.110]
        height: [0.200, 0.330]
        weight: [0.020, 0.055]
        fill: [0.0, 1.0]  # the share of its capacity filled with water: the weight range is the empty bottle's
        materials: {body: plastic, cap: plastic}
        colours: [[blue], [green], [white], [orange], [blue, white]]
        source: "assumed (PET bottles, 0.5 L 6.5x20 cm 20 g to 2 L 11x31 cm 50 g empty; found anywhere from empty to full)"
      metal_bottle:
        geometry: bottle
        diameter: [0.065, 0.080]
        height: [0.220, 0.280]
        weight: [0.10, 0.20]
        fill: [0.0, 1.0]
        materials: {body: metal, cap: plastic}
        colours: [[gray], [red], [blue], [gray, black]]
        source: "assumed (aluminium drinking bottles, 0.5-0.75 L, 100-200 g empty; empty to full)"
      pitcher:
        geometry: pitcher
        diameter: [0.100, 0.150]
        height: [0.180, 0.260]
        weight: [0.25, 1.20]
        fill: [0.0, 1.0]
        materials: {body: plastic, handle: plastic}
        alternatives: {body: [plastic, ceramic, metal]}  # body and handle share the drawn material
        colours: [[white], [blue], [green], [orange], [gray], [red]]
        source: "assumed (1-2 L jugs: plastic 250 g, stoneware or steel up to 1.2 kg empty; empty to full)"
  shoe:
    count: 9
    images: 65
    shape: [3D-boxy]  # assumed: the paper's four shape labels have none closer
    kinds:
      sneaker:
        geometry: shoe
        length: [0.24, 0.31]
        width: [0.085, 0.115]
        upper_height: [0.070, 0.100]
        heel: [0.015, 0.030]
        weight: [0.25, 0.45]
        materials: {sole: rubber, heel: rubber, upper: cloth}
        colours: [[white], [black, white], [blue, white], [red, white], [gray, white], [green, white]]
        source: "assumed (foot lengths of EU sizes 37-47, 23.5-30 cm, plus 1 cm; one running shoe 250-450 g)"
      child_shoe:
        geometry: shoe
        length: [0.16, 0.22]
        width: [0.060, 0.085]
        upper_height: [0.050, 0.075]
        heel: [0.008, 0.015]
        weight: [0.12, 0.25]
        materials: {sole: rubber, heel: rubber, upper: cloth}
        colours: [[red], [blue], [yellow], [green], [purple, white], [orange, white]]
        source: "assumed (children's EU sizes 24-33: foot length 15-21 cm, plus 1 cm; 120-250 g a shoe)"
      rain_boot:
        geometry: shoe
        length: [0.23, 0.30]
        width: [0.090, 0.115]
        upper_height: [0.090, 0.140]
        heel: [0.020, 0.035]
        weight: [0.40, 0.80]
        materials: {sole: rubber, heel: rubber, upper: rubber}
        colours: [[black], [yellow], [green], [red], [blue]]
        source: "assumed (ankle-height rubber boots)"
      slipper:
        geometry: shoe
        length: [0.23, 0.29]
        width: [0.090, 0.110]
        upper_height: [0.045, 0.065]
        heel: [0.008, 0.015]
        weight: [0.10, 0.20]
        materials: {sole: rubber, heel: rubber, upper: cloth}
        colours: [[gray], [purple], [blue], [red], [orange]]
        source: "assumed (closed house slippers)"
  towel:
    count: 8
    images: 58
    shape: [2D-boxy]
    kinds:
      hand_towel:
        geometry: towel
        unfolded: [[0.40, 0.50], [0.60, 0.80]]  # width, length of the towel before folding
        folds: [2, 3]  # halvings
        gsm: [350, 500]  # g/m² of the terry cloth
        layer_thickness: [0.0035, 0.0055]
        materials: {cloth: cloth}
        colours: [[white], [blue], [red], [green], [yellow], [gray], [purple], [orange]]
        source: "assumed (hand towels 40-50 x 60-80 cm, terry 350-500 g/m², 4-5 mm a layer)"
      bath_towel:
        geometry: towel
        unfolded: [[0.60, 0.80], [1.20, 1.50]]
        folds: [3, 4]
        gsm: [400, 650]
        layer_thickness: [0.0040, 0.0060]
        materials: {cloth: cloth}
        colours: [[white], [blue], [gray], [green], [red], [purple], [yellow]]
        source: "assumed (bath towels 60-80 x 120-150 cm, terry 400-650 g/m²)"
