"""The arrays' shapes and dtypes, plants from every source, references."""

import numpy as np
import pytest

import nmp

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def test_design_returns_float_arrays_of_one_length():
    d = nmp.design("stage-case8", "pptc", ts=400e-6)
    n = len(d["u"])
    for k in ("t", "u", "y_nominal"):
        assert isinstance(d[k], np.ndarray) and d[k].dtype == np.float64 and d[k].shape == (n,)
    assert d["t"][0] == pytest.approx(d["k0"] * 400e-6)
    assert np.all(np.diff(d["t"]) > 0)
    assert d["diagnostics"]["frame_samples"] == 5
    assert d["diagnostics"]["preactuation_time"] > 0
    assert d["y_nominal"][-1] == pytest.approx(1.6e-3, rel=1e-9)


def test_simulate_returns_the_trace_as_arrays():
    out = nmp.simulate("stage-case8", "zpetc")
    tr, fine = out["trace"], out["intersample"]
    n = len(tr["t"])
    for k in ("t", "r", "y", "y_nominal", "u_ff", "u_fb", "u", "error"):
        assert tr[k].dtype == np.float64 and tr[k].shape == (n,)
    assert np.allclose(tr["u"], tr["u_ff"] + tr["u_fb"])
    assert np.max(np.abs(tr["error"])) == pytest.approx(out["metrics"]["max_error_samples"])
    m = len(fine["t"])
    assert m > n
    for k in ("t", "r", "y", "error"):
        assert fine[k].dtype == np.float64 and fine[k].shape == (m,)


def test_plants_from_every_source_agree():
    spec = nmp.plant("stage-case8")
    toml = nmp.plant(ROOT / "examples" / "stage-case8.toml")
    tf = nmp.Plant.from_tf(spec.num, spec.den)
    zpk = nmp.Plant.from_zpk(spec.zeros, spec.poles, spec.gain)
    for p in (toml, tf, zpk):
        assert p.order == 5
        assert np.allclose(np.sort_complex(p.zeros), np.sort_complex(spec.zeros), rtol=1e-9)
        assert np.allclose(np.sort_complex(p.poles), np.sort_complex(spec.poles), rtol=1e-9)
    assert spec.zeros.dtype == np.complex128 and spec.num.dtype == np.float64
    assert nmp.plant("gantry:lm=0.3").name == "gantry:lm=0.3"


def test_discrete_zeros_are_classified():
    z = nmp.plant("stage-case8").discrete_zeros(400e-6)
    kinds = sorted(x["kind"] for x in z)
    assert kinds == ["discretization", "discretization", "intrinsic", "intrinsic"]
    assert all(x["unstable"] for x in z if x["kind"] == "intrinsic")
    d = nmp.plant("stage-case8").c2d(400e-6)
    assert d["zeros"].shape == (4,) and d["poles"].shape == (5,)
    assert d["den"][0] == pytest.approx(1.0)


def test_references():
    r = nmp.step(height=2e-3, duration=0.1, degree=7)
    assert r.final_value == pytest.approx(2e-3) and r.end == pytest.approx(0.1)
    v = r.eval(np.array([0.0, 0.05, 0.1, 0.2]))
    assert v.dtype == np.float64 and v.shape == (4,)
    assert v[1] == pytest.approx(1e-3) and v[3] == pytest.approx(2e-3)
    ramp = nmp.Reference.piecewise([0.0, 1.0], [[0.0, 1.0]])
    assert ramp.eval([0.5])[0] == pytest.approx(0.5)
    # a reference object and its spec design the same input
    a = nmp.design("stage-case8", "zpetc", traj=r)
    b = nmp.design("stage-case8", "zpetc", traj=r.spec)
    assert np.array_equal(a["u"], b["u"])


def test_compare_is_a_table_pandas_can_take():
    c = nmp.compare(methods=["zpetc", "pptc"])
    rows = c["methods"]
    assert all(isinstance(r, dict) and set(r) == set(rows[0]) for r in rows)
    assert isinstance(c["ts"], float) and isinstance(rows[0]["frame_samples"], int)
