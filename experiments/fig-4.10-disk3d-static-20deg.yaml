# Thesis Section 4.3 (4.34-4.35): the 3D flexible disk held at rest on a constant slope
# of 20 deg (an inclined plane: a step of width W = 1e4 m, A = W tan(20 deg) / 2; assumed
# construction, see fig-4.10-disk3d-static.yaml).
name: fig-4.10-disk3d-static-20deg
description: 3D flexible disk held at rest on a constant slope of 20 deg (thesis 4.34-4.35)
extends: fig-4.10-disk3d-static.yaml
terrain: {type: step, z0: -1819.8511713310118, z1: 1819.8511713310118, direction: [1.0, 0.0], position: 0.0, width: 10000.0}
