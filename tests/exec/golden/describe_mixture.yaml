name: mixture
version: "1.0.0"
cache_version: 2
abi: "1.0"
flags: [deterministic]
summary: "species table of a size+density bidisperse mixture and its particle counts"
parameters:
  d_l:
    type: double
    default: 3.0e-3
    min: 0
    min_exclusive: true
    max: 1
    unit: "m"
    hashed: true
    description: "diameter of the large particles"
  R_d:
    type: double
    required: true
    min: 1
    max: 10
    unit: "1"
    hashed: true
    description: "size ratio d_l/d_s"
  R_rho:
    type: double
    required: true
    min: 0
    min_exclusive: true
    max: 100
    unit: "1"
    hashed: true
    description: "density ratio rho_l/rho_s"
  rho_s:
    type: double
    default: 1000
    min: 0
    min_exclusive: true
    max: 100000
    unit: "kg m-3"
    hashed: true
    description: "density of the small particles"
  c_l:
    type: double
    required: true
    min: 0
    max: 1
    unit: "1"
    hashed: true
    description: "volume concentration of large particles among the solids"
  solid_volume:
    type: double
    default: 7.95e-5
    min: 0
    min_exclusive: true
    max: 10
    unit: "m3"
    hashed: true
    description: "solid volume the particle counts fill (default: the paper's half-full 7.5 cm drum)"
  size_spread:
    type: list
    default: 0.05
    min: 0
    max: 0.5
    max_exclusive: true
    unit: "1"
    hashed: true
    description: "size spread f: each particle's diameter is uniform in d (1 +- f); one value for both species or [large, small] (default: the smallest spread that removes the ordering of a monodisperse heap against flat walls, docs/dem-stages.md)"
ports:
  species:
    dir: out
    type: species
    format: json
    flags: []
    description: "species table: diameters, densities, masses, fractions and counts"
