# ext-dubins-simplified3d with the Riccati-differential-equation (true TVLQR, 3.47) gains.
extends: ext-dubins-simplified3d.yaml
name: ext-dubins-simplified3d-riccati
description: Simplified 3D model, Riccati (TVLQR) gains along the blended Dubins path (beyond the thesis)
controller: {flavour: riccati}
