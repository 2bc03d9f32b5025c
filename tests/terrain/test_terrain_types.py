"""Properties of the terrain types, parameters as symbols, specs and heightmaps."""

from __future__ import annotations

import inspect
import json

import casadi as ca
import numpy as np
import pytest

from dde.terrain import (
    TERRAINS,
    FlatTerrain,
    GaussianTerrain,
    HeightmapTerrain,
    StepTerrain,
    SumTerrain,
    Terrain,
    describe_types,
    gradient,
    hessian,
    mesh,
    parameter_values,
    symbolic_parameters,
    terrain_from_spec,
)

from .cases import GAUSS, SAMPLE_SPECS, SINE, STEP, gaussian_grid, heightmap_spec, random_points


# ------------------------------------------------------------------ individual types
def test_flat_is_flat():
    t = FlatTerrain(0.25)
    x, y = random_points(seed=3)
    np.testing.assert_array_equal(t.height(x, y), np.full_like(x, 0.25))
    np.testing.assert_array_equal(gradient(t, x, y), 0.0)
    np.testing.assert_array_equal(hessian(t, x, y), 0.0)
    assert terrain_from_spec(None) == FlatTerrain(0.0)
    assert terrain_from_spec({}).height(3.0, 4.0) == 0.0


def test_gaussian_peak_and_thesis_bumps():
    t = GaussianTerrain(center=[2.0, -1.0], amplitude=0.7, sigma=[0.5, 2.0])
    assert t.height(2.0, -1.0) == pytest.approx(0.7, abs=1e-15)
    np.testing.assert_allclose(gradient(t, 2.0, -1.0), 0.0, atol=1e-15)
    # one sigma away along x the height is A e^{-1/2}
    assert t.height(2.5, -1.0) == pytest.approx(0.7 * np.exp(-0.5))
    assert t.height(2.0, 1.0) == pytest.approx(0.7 * np.exp(-0.5))
    # thesis 4.33 (and 4.18 along y = 0)
    b = terrain_from_spec({"type": "gaussian", "center": [10, 0], "sigma": 1, "amplitude": 1})
    x = np.linspace(5, 15, 11)
    y = np.linspace(-2, 2, 11)
    np.testing.assert_allclose(b.height(x, y), np.exp(-0.5 * (x - 10) ** 2 - 0.5 * y**2))
    np.testing.assert_allclose(b.height(x, 0.0), np.exp(-((x - 10) ** 2) / 2))


def test_step_is_c1_and_reaches_its_levels():
    t = StepTerrain(z0=0.0, z1=0.5, direction=[3.0, 4.0], position=2.0, width=0.8)
    assert t.direction == pytest.approx((0.6, 0.8))
    d = np.array([0.6, 0.8])
    s = np.linspace(-3.0, 3.0, 6001)  # signed distance from the step's midline
    pts = 2.0 * d + s[:, None] * d + 5.0 * np.array([-0.8, 0.6])  # plus a shift along it
    z = t.height(pts[:, 0], pts[:, 1])
    g = gradient(t, pts[:, 0], pts[:, 1])
    # monotone, far levels
    assert np.all(np.diff(z) >= 0)
    far = t.height(*(2.0 * d + 20 * d)), t.height(*(2.0 * d - 20 * d))
    assert far[0] == pytest.approx(0.5, abs=1e-12)
    assert far[1] == pytest.approx(0.0, abs=1e-12)
    # midpoint height and maximal slope (z1-z0)/width there, along the direction
    assert t.height(*(2.0 * d)) == pytest.approx(0.25)
    np.testing.assert_allclose(gradient(t, *(2.0 * d)), 0.5 / 0.8 * d)
    # C1: the gradient changes by O(ds) between neighbouring samples (no jump anywhere)
    ds = s[1] - s[0]
    jumps = np.linalg.norm(np.diff(g, axis=1), axis=0)
    max_curv = np.linalg.norm(hessian(t, pts[:, 0], pts[:, 1]), ord=2, axis=(0, 1)).max()
    assert max_curv == pytest.approx(4 * 0.5 / 0.8**2 * 2 / (3 * np.sqrt(3)), rel=1e-4)
    assert jumps.max() <= 1.0001 * max_curv * ds
    # the gradient is along the direction everywhere, zero far away
    np.testing.assert_allclose(g[0] * 0.8 - g[1] * 0.6, 0.0, atol=1e-15)
    assert np.abs(gradient(t, *(2.0 * d + 20 * d))).max() < 1e-12


def test_sinusoid_period_and_direction():
    t = terrain_from_spec(SINE)
    u = np.array([1.0, -1.0]) / np.sqrt(2)
    x, y = random_points(seed=4)
    np.testing.assert_allclose(t.height(x + 3.0 * u[0], y + 3.0 * u[1]), t.height(x, y))
    np.testing.assert_allclose(t.height(x + 0.7 * u[1], y - 0.7 * u[0]), t.height(x, y))
    z = t.height(np.linspace(0, 10, 2001), 0.0)
    assert z.max() == pytest.approx(0.3, abs=1e-5)
    assert z.min() == pytest.approx(-0.1, abs=1e-5)


def test_sum_is_sum_of_parts():
    parts = [terrain_from_spec(s) for s in (GAUSS, STEP, SINE)]
    t = SumTerrain(parts)
    x, y = random_points(seed=5)
    np.testing.assert_allclose(t.height(x, y), sum(p.height(x, y) for p in parts))
    np.testing.assert_allclose(gradient(t, x, y), sum(gradient(p, x, y) for p in parts))
    np.testing.assert_allclose(hessian(t, x, y), sum(hessian(p, x, y) for p in parts))
    names = t.parameters()
    assert names["t0_amplitude"] == 0.8
    assert names["t1_width"] == 1.5
    assert names["t2_wavelength"] == 3.0
    assert len(names) == sum(len(p.parameters()) for p in parts)
    assert all(k.isidentifier() for k in names)
    # nested sums get nested prefixes
    nested = terrain_from_spec({"type": "sum", "terms": [GAUSS, {"type": "sum", "terms": [STEP]}]})
    assert "t1_t0_width" in nested.parameters()
    assert not t.requires_mx
    assert SumTerrain([FlatTerrain(), terrain_from_spec(heightmap_spec())]).requires_mx


# ------------------------------------------------------------------ parameters as symbols
@pytest.mark.parametrize("name", sorted(SAMPLE_SPECS))
def test_parameters_become_inputs_without_recompiling(name):
    t = terrain_from_spec(SAMPLE_SPECS[name])
    names = t.parameters()
    assert all(isinstance(k, str) and k.isidentifier() for k in names)
    assert all(isinstance(v, float) for v in names.values())
    Sym = ca.MX if t.requires_mx else ca.SX
    x, y = Sym.sym("x"), Sym.sym("y")
    p, pvec, order = symbolic_parameters(t, Sym)
    assert order == list(names)
    F = ca.Function("h", [x, y, pvec], [t.height(x, y, p), gradient(t, x, y, p)])
    xs, ys = random_points(n=6, seed=6)
    # other values for every parameter: scale them, keep sigmas/widths positive
    new_vals = {k: (1.3 * v + 0.2 if "direction" not in k else v) for k, v in names.items()}
    other = {k: v for k, v in new_vals.items()}
    pv = np.array([other[k] for k in order])
    for xi, yi in zip(xs, ys, strict=True):
        h, g = F(xi, yi, pv)
        assert h.full().item() == pytest.approx(t.height(xi, yi, other), abs=1e-10)
        np.testing.assert_allclose(g.full().ravel(), gradient(t, xi, yi, other), atol=1e-8)
    # and the default values reproduce the terrain itself
    h0, _ = F(xs[0], ys[0], parameter_values(t))
    assert h0.full().item() == pytest.approx(t.height(xs[0], ys[0]), abs=1e-10)
    if name != "flat":
        assert h.full().item() != pytest.approx(t.height(xs[-1], ys[-1]), abs=1e-6)


def test_sweep_keeps_structure():
    a = terrain_from_spec({**GAUSS, "amplitude": 0.5})
    b = terrain_from_spec({**GAUSS, "amplitude": 2.0, "center": [1, 2]})
    assert a.structure() == b.structure() == {"type": "gaussian"}
    assert list(a.parameters()) == list(b.parameters())
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    p, pvec, _ = symbolic_parameters(a)
    F = ca.Function("h", [x, y, pvec], [a.height(x, y, p)])  # built from a, evaluated for b
    assert float(F(1.0, 2.3, parameter_values(b))) == pytest.approx(b.height(1.0, 2.3))
    s = terrain_from_spec({"type": "sum", "terms": [GAUSS, STEP]})
    assert s.structure() == {"type": "sum", "terms": [{"type": "gaussian"}, {"type": "step"}]}
    assert (
        terrain_from_spec(heightmap_spec()).structure()
        != terrain_from_spec(heightmap_spec(values=(2 * gaussian_grid()).tolist())).structure()
    )


def test_height_rejects_unknown_parameter_names():
    with pytest.raises(KeyError, match="amplitdue"):
        terrain_from_spec(GAUSS).height(1.0, 2.0, {"amplitdue": 3.0})


# ------------------------------------------------------------------ specs and catalogue
@pytest.mark.parametrize("name", sorted(SAMPLE_SPECS))
def test_to_spec_round_trip(name):
    t = terrain_from_spec(SAMPLE_SPECS[name])
    spec = t.to_spec()
    assert spec["type"] == name
    t2 = terrain_from_spec(spec)
    assert t2 == t
    assert t2.parameters() == t.parameters()
    assert t2.structure() == t.structure()
    assert json.loads(json.dumps(t.structure())) == t.structure()  # usable as a cache key
    assert json.loads(json.dumps(spec)) == spec  # specs serialize (YAML/JSON)
    x, y = random_points(n=5, seed=7)
    np.testing.assert_allclose(t2.height(x, y), t.height(x, y))


def test_registry_and_catalogue():
    assert set(TERRAINS) == {"flat", "gaussian", "step", "sinusoid", "sum", "heightmap",
                             "random_bumps"}
    cat = {d["name"]: d for d in describe_types()}
    assert set(cat) == set(TERRAINS)
    for name, cls in TERRAINS.items():
        assert issubclass(cls, Terrain) and cls.type_name == name
        assert cls.requires_mx is (name == "heightmap")
        doc = cls.__doc__ or ""
        assert "Parameters:" in doc and "thesis" in doc
        entry = cat[name]
        assert entry["equation"] and entry["summary"] and entry["formula"]
        assert entry["description"].endswith(".") and len(entry["description"]) < 40
        assert [f["name"] for f in entry["parameters"]] == cls.spec_keys()
        for f in entry["parameters"]:
            assert set(f) == {"name", "default", "unit", "description"}
        # the documented defaults are the constructor's defaults
        sig = inspect.signature(cls.__init__).parameters
        for f in cls.FIELDS:
            assert f.name in sig
    assert "4.33" in cat["gaussian"]["equation"] and "4.18" in cat["gaussian"]["equation"]
    assert cat["gaussian"]["description"] == "Gaussian bump."
    for name in ("flat", "gaussian", "step", "sinusoid"):
        cls = TERRAINS[name]
        documented = cls(**{f.name: f.default for f in cls.FIELDS})
        assert documented == cls()


# ------------------------------------------------------------------ heightmaps
def _check_reproduces_gaussian(t, scale=1.0, offset=0.0):
    g = terrain_from_spec(GAUSS)
    x, y = random_points(n=40, seed=8)
    np.testing.assert_allclose(t.height(x, y), offset + scale * g.height(x, y), atol=2e-5)
    np.testing.assert_allclose(gradient(t, x, y), scale * gradient(g, x, y), atol=5e-4)
    np.testing.assert_allclose(hessian(t, x, y), scale * hessian(g, x, y), atol=2e-2)
    # symbolic path (MX, casadi bspline) agrees too
    X, Y = ca.MX.sym("x"), ca.MX.sym("y")
    F = ca.Function("hm", [X, Y], [t.height(X, Y), gradient(t, X, Y)])
    for xi, yi in zip(x[:8], y[:8], strict=True):
        h, gr = F(xi, yi)
        assert float(h) == pytest.approx(offset + scale * g.height(xi, yi), abs=2e-5)
        np.testing.assert_allclose(gr.full().ravel(), scale * gradient(g, xi, yi), atol=5e-4)


def test_heightmap_inline_values_reproduce_the_gaussian():
    _check_reproduces_gaussian(terrain_from_spec(heightmap_spec(offset=0.0, scale=1.0)))
    _check_reproduces_gaussian(terrain_from_spec(heightmap_spec()), scale=1.5, offset=0.05)


@pytest.mark.parametrize("fmt", ["npy", "csv"])
@pytest.mark.parametrize("indexing", ["ij", "xy"])
def test_heightmap_file_round_trip(tmp_path, fmt, indexing):
    grid = gaussian_grid()
    stored = grid.T if indexing == "xy" else grid
    f = tmp_path / f"map.{fmt}"
    if fmt == "npy":
        np.save(f, stored)
    else:
        np.savetxt(f, stored, delimiter=",", fmt="%.17g")
    spec = {
        "type": "heightmap",
        "file": f.name,
        "x_extent": [5, 15],
        "y_extent": [-4, 5],
        "indexing": indexing,
    }
    t = terrain_from_spec(spec, base_dir=tmp_path)
    assert isinstance(t, HeightmapTerrain) and t.grid.shape == grid.shape
    _check_reproduces_gaussian(t)
    assert terrain_from_spec(t.to_spec(), base_dir=tmp_path) == t
    assert t.parameters() == {"offset": 0.0, "scale": 1.0}
    assert terrain_from_spec({**spec, "file": str(f)}).structure() == t.structure()


def test_heightmap_clamps_outside_extents():
    t = terrain_from_spec(heightmap_spec(offset=0.0, scale=1.0))
    assert t.height(100.0, 0.5) == pytest.approx(t.height(15.0, 0.5))
    np.testing.assert_array_equal(gradient(t, 100.0, -50.0), 0.0)
    X = ca.MX.sym("x")
    F = ca.Function("f", [X], [t.height(X, 0.5)])
    assert float(F(100.0)) == pytest.approx(t.height(15.0, 0.5), abs=1e-9)


def test_heightmap_does_not_freeze_callers_array():
    grid = gaussian_grid()
    HeightmapTerrain(values=grid, x_extent=[5, 15], y_extent=[-4, 5])
    grid[0, 0] = 1.0  # still writable


# ------------------------------------------------------------------ mesh
def test_mesh_vertices_and_triangles():
    t = terrain_from_spec(GAUSS)
    v, tri = mesh(t, (7, 13), (-2, 3), n=(13, 9))
    assert v.shape == (13 * 9, 3) and tri.shape == (2 * 12 * 8, 3)
    assert tri.dtype.kind == "i" and tri.min() == 0 and tri.max() == 13 * 9 - 1
    np.testing.assert_allclose(v[:, 2], t.height(v[:, 0], v[:, 1]))
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    normals = np.cross(b - a, c - a)
    assert np.all(normals[:, 2] > 0)  # counter-clockwise from above
    area = 0.5 * np.abs(normals[:, 2]).sum()
    assert area == pytest.approx(6 * 5)
    v2, _ = mesh(FlatTerrain(1.0), (0, 1), (0, 1), n=2)
    assert v2.shape == (4, 3) and np.all(v2[:, 2] == 1.0)
    with pytest.raises(ValueError):
        mesh(t, (0, 1), (0, 1), n=1)
