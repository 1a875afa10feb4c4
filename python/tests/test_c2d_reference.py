"""The sampled ZPK model (`Plant.c2d`, the library's `lti::c2d_zoh_zpk`) against the exact ZOH
response in high-precision arithmetic (scripts/c2d_reference.py: partial fractions, each mode
sampled exactly, at 60 digits and more until two precisions agree): its frequency response is
right to 1e-9 relative on random plants of orders 2-10 (four kinds: general, clustered zeros,
zeros near poles, high relative degree at small ωT; fixed seed) and on two named plants.

CI runs 100 plants; NMP_C2D_PLANTS=1000 runs the long check by hand (about a minute)."""

import importlib.util
import os
import random

import pytest

import nmp
from conftest import ROOT

pytest.importorskip("mpmath")

spec = importlib.util.spec_from_file_location("c2d_reference", ROOT / "scripts" / "c2d_reference.py")
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)

TOLERANCE = 1e-9


def miss(zeros, poles, gain, ts):
    plant = nmp.Plant.from_zpk(
        [complex(*z) for z in zeros], [complex(*p) for p in poles], gain
    )
    d = plant.c2d(ts)
    return ref.worst_miss(zeros, poles, gain, ts, list(d["zeros"]), list(d["poles"]), d["gain"])


def test_clustered_zeros_of_an_order_8_plant():
    """Three continuous zeros -122, -167, -195 rad/s become one real zero 0.982671 and a
    complex pair 0.988764 ± 0.002714j at 81 µs (the library gave three real zeros, 24 % of
    their distance to 1 away, and a response 4.4 % off)."""
    zeros = [-122.27448492747618, 926.3684771402433, -195.32717800937277, 1879.100786409171,
             -167.04517374665667, -94.13401274312328, 17.193276091343105]
    poles = []
    for re, im in [(-1.2314579924425262, 85.5329446890228), (-298.007663972283, 1151.6435105230673),
                   (-65.42645004980105, 647.157748810984), (-605.557794777422, 1238.323131431838)]:
        poles += [[re, im], [re, -im]]
    zeros = [[z, 0.0] for z in zeros]
    ts = 8.106358937343727e-05
    d = nmp.Plant.from_zpk([complex(*z) for z in zeros], [complex(*p) for p in poles],
                           546.4239893367192).c2d(ts)
    pair = [z for z in d["zeros"] if abs(z.imag) > 0]
    assert len(pair) == 2
    assert abs(pair[0].real - 0.988763970017) < 1e-11
    assert abs(abs(pair[0].imag) - 0.00271405655712) < 1e-11
    assert min(abs(z - 0.982670978986) for z in d["zeros"]) < 1e-11
    assert miss(zeros, poles, 546.4239893367192, ts) < TOLERANCE


def test_relative_degree_10_at_small_omega_t():
    """An all-pole plant of order 10 at |p|T up to 0.014: its smallest discretization zeros
    -0.0010356 and -0.026589 (two iterates had met at -0.0138 on the double-precision model)."""
    poles = [[0.030210164798418964, 0.0], [-0.005235413509164187, 0.6445503442231271],
             [-0.005235413509164187, -0.6445503442231271], [-0.07560013906674312, 2.939864705601277],
             [-0.07560013906674312, -2.939864705601277], [-0.010421828430448052, 0.0],
             [-87.42671562215298, 0.0], [8.398394540889232, 7.41567925620231],
             [8.398394540889232, -7.41567925620231], [-53.822427850760434, 0.0]]
    gain = 1.0
    ts = 0.00015842387576958468
    d = nmp.Plant.from_zpk([], [complex(*p) for p in poles], gain).c2d(ts)
    for want in (-0.0010356383954335215, -0.026589344332651559):
        assert min(abs(z - want) for z in d["zeros"]) < 1e-9 * abs(want) + 1e-12
    assert miss([], poles, gain, ts) < TOLERANCE


def test_random_plants_against_the_exact_response():
    count = int(os.environ.get("NMP_C2D_PLANTS", "100"))
    rng = random.Random(20261222)
    misses = []
    for i in range(count):
        p = ref.random_plant(rng)
        misses.append((miss(p["zeros"], p["poles"], p["gain"], p["ts"]), i, p))
    misses.sort(key=lambda m: -m[0])
    worst = misses[0]
    print(f"{count} plants: worst {worst[0]:.2e} (plant {worst[1]}, kind {worst[2]['kind']}), "
          f"median {misses[len(misses) // 2][0]:.2e}")
    assert worst[0] < TOLERANCE, worst
