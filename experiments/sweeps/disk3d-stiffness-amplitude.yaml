# Sweep: the 3D flexible disk of thesis Section 4.2 (the fig-4.6 set-up: PD drive
# phi_d = 0.5 t, lambda_dot formulation) over the Gaussian bump 4.33, for five radial
# stiffnesses k and five bump amplitudes (25 runs, about 15 s on 2 cores).
# Figure fig-sweep-disk3d: radius excursion over the bump (max r - static r) against
# k and the amplitude (pipeline/figures/sweeps.py).
#
#   dde sweep experiments/sweeps/disk3d-stiffness-amplitude.yaml      # -> results/disk3d-stiffness-amplitude/
#
# The base spec's own name differs from the sweep's, so running this file as a plain
# spec (dde run) writes results/disk3d-stiffness-amplitude-point/ and
# never touches the sweep folder (make reproduce runs the sweep itself, not this point).
name: disk3d-stiffness-amplitude-point
figure: null
description: one point of the 3D disk stiffness x bump amplitude sweep (fig-sweep-disk3d)
extends: ../fig-4.6-disk3d-gaussian.yaml
initial:
  q: {x: 4.0}          # start 6 m before the bump: the start-up transient of r has died out (decay ~ mu/2m = 5/s) when it is reached
horizon: {t_end: 20.0, dt: 0.02}   # crosses the bump (x = 10 at t ~ 13 s) and leaves it
outputs: {rerun: false}
sweep:
  name: disk3d-stiffness-amplitude
  method: grid
  parameters:
    model.params.k: [100, 180, 350, 600, 1000]          # N/m; thesis value 100
    terrain.amplitude: range(0.2, 1.2, 0.2)             # m: 0.2, 0.4, 0.6, 0.8, 1.0 (thesis: 1)
