# ext-dubins-simplified3d-beta with the Riccati-differential-equation (TVLQR) gains.
extends: ext-dubins-simplified3d-beta.yaml
name: ext-dubins-simplified3d-beta-riccati
description: Simplified 3D model, Riccati (TVLQR) gains along the blended Dubins path, beta impulse 0.4 rad (beyond the thesis)
controller: {flavour: riccati}
