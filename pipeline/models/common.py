"""Pieces several model files share."""

from __future__ import annotations

import casadi as ca

from pipeline.mechanics.system import SystemBuilder

TERRAIN_PREFIX = "terrain_"


def terrain_height(b: SystemBuilder, terrain, x: ca.SX, y: ca.SX | float = 0.0) -> ca.SX:
    """Height f(x, y) of ``terrain`` with its numbers declared as model parameters.

    Every terrain parameter becomes a parameter ``terrain_<name>`` of the compiled
    model, so one compiled model serves every amplitude, centre or width.
    """
    if terrain is None:
        return ca.SX(0)
    symbols = {}
    for name, value in terrain.parameters().items():
        symbols[name] = b.parameter(
            TERRAIN_PREFIX + name, value, "", f"terrain {name}", "terrain spec"
        )
    return terrain.height(x, y, symbols)


def rotation_z(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rotation_y(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rotation_x(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
