# The seven materials of Hermans et al. (2011), section IV-B: what each does to an object's physics and looks.
# density: kg/m³ of the solid material (an object's part is `fill` of it, see categories.yaml);
# friction: the surface's own static and dynamic coefficients (PhysX averages them with the floor's);
# texture: the procedural pattern (recorder/hermans2011_objects.py); roughness, metallic, specular: the
# render material. Sources: densities from the Engineering ToolBox tables "Densities of Solids" and
# "Densities of Various Materials" (cotton 1540, porcelain 2300-2500, aluminium 2700, paper 700-1150,
# polyethylene 910-970, natural rubber 920-1100, pine 500-560, oak 600-900); friction coefficients are
# assumed (Engineering ToolBox "Friction and Friction Coefficients" gives only a few of these pairs, on dry
# steel or wood); the render parameters are assumed.
cloth:    {density: 1540, friction: {static: 0.70, dynamic: 0.60}, texture: weave,   roughness: 0.95, metallic: 0.0, specular: 0.1}
ceramic:  {density: 2400, friction: {static: 0.50, dynamic: 0.42}, texture: glaze,   roughness: 0.15, metallic: 0.0, specular: 0.6}
metal:    {density: 2700, friction: {static: 0.40, dynamic: 0.32}, texture: brushed, roughness: 0.30, metallic: 1.0, specular: 0.5}
paper:    {density: 800,  friction: {static: 0.50, dynamic: 0.40}, texture: paper,   roughness: 0.85, metallic: 0.0, specular: 0.2}
plastic:  {density: 950,  friction: {static: 0.35, dynamic: 0.30}, texture: gloss,   roughness: 0.25, metallic: 0.0, specular: 0.5}
rubber:   {density: 1100, friction: {static: 0.90, dynamic: 0.80}, texture: speckle, roughness: 0.80, metallic: 0.0, specular: 0.2}
wood:     {density: 600,  friction: {static: 0.50, dynamic: 0.40}, texture: grain,   roughness: 0.60, metallic: 0.0, specular: 0.3}
