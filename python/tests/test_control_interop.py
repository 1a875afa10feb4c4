"""python-control interop: its ZOH discretization against ours, and its transfer functions
accepted as plants."""

import numpy as np
import pytest

import nmp

control = pytest.importorskip("control")

TS = 400e-6


def _matched(ours, theirs):
    """Pairs each of `theirs` with the nearest unused one of `ours`."""
    ours = list(ours)
    out = []
    for t in theirs:
        i = int(np.argmin([abs(o - t) for o in ours]))
        out.append(ours.pop(i))
    return np.array(out)


def _modal_ss(num, den):
    """A real modal realization of `num/den` (strictly proper, simple poles) by partial
    fractions: python-control's own realization of a transfer function is ill-conditioned for
    these plants (its ZOH model of case 8 misses the DC gain by 1e-5, see below)."""
    from scipy.linalg import block_diag

    poles = np.roots(den)
    res = np.polyval(num, poles) / np.polyval(np.polyder(den), poles) / den[0]
    blocks, b, c, used = [], [], [], set()
    for i, (p, r) in enumerate(zip(poles, res)):
        if i in used:
            continue
        if abs(p.imag) <= 1e-12 * abs(p):
            blocks.append([[p.real]])
            b += [1.0]
            c += [r.real]
        else:
            used.add(int(np.argmin(np.abs(poles - p.conjugate()))))
            blocks.append([[p.real, -p.imag], [p.imag, p.real]])
            b += [1.0, 0.0]
            c += [2 * r.real, -2 * r.imag]
    a = block_diag(*[np.array(x) for x in blocks])
    return control.ss(a, np.array(b)[:, None], np.array(c)[None, :], 0)


@pytest.mark.parametrize("spec", ["stage-case8", "stage-case3", "stage-case6", "gantry:lm=0.3"])
def test_zoh_poles_match_python_control(spec):
    p = nmp.plant(spec)
    sysd = control.sample_system(control.tf(p.num, p.den), TS, "zoh")
    theirs = np.asarray(control.poles(sysd))
    d = p.c2d(TS)
    assert d["poles"].dtype == np.complex128 and len(d["poles"]) == len(theirs)
    ours = _matched(d["poles"], theirs)
    assert np.all(np.abs(ours - theirs) <= 1e-9 * np.abs(theirs))


@pytest.mark.parametrize("spec", ["stage-case8", "stage-case3"])
def test_zoh_frequency_response_matches_python_control(spec):
    p = nmp.plant(spec)
    sysd = control.sample_system(_modal_ss(p.num, p.den), TS, "zoh")
    w = np.logspace(0, np.log10(np.pi / TS) - 0.01, 60)
    h_theirs = np.asarray(sysd(np.exp(1j * w * TS))).ravel()
    h_ours = p.freqresp(w, ts=TS)
    assert h_ours.dtype == np.complex128 and h_ours.shape == w.shape
    assert np.all(np.abs(h_ours - h_theirs) <= 1e-9 * np.abs(h_theirs))
    # the poles of the well-conditioned route agree too
    assert np.all(
        np.abs(_matched(p.c2d(TS)["poles"], sysd.poles()) - sysd.poles())
        <= 1e-9 * np.abs(sysd.poles())
    )


def test_zoh_keeps_the_dc_gain():
    # ZOH sampling keeps G(0): ours to 1e-12 (python-control's route through its own
    # realization of the transfer function misses it by about 1e-5 on case 8)
    p = nmp.plant("stage-case8")
    dc = np.polyval(p.num, 0) / np.polyval(p.den, 0)
    assert abs(p.freqresp([0.0], ts=TS)[0] - dc) <= 1e-12 * dc


def test_continuous_frequency_response_matches_python_control():
    p = nmp.plant("stage-case8")
    w = np.logspace(0, 4, 40)
    h_theirs = np.asarray(control.tf(p.num, p.den)(1j * w))
    assert np.all(np.abs(p.freqresp(w) - h_theirs) <= 1e-9 * np.abs(h_theirs))


def test_a_control_tf_is_a_plant_and_pptc_is_exact_at_the_frames():
    case8 = nmp.plant("stage-case8")
    G = control.tf(case8.num, case8.den)
    out = nmp.simulate(G, "pptc", ts=TS)
    m, tr = out["metrics"], out["trace"]
    move = 1.6e-3
    assert m["max_error_frames"] <= 1e-10 * move
    n = m["frame_samples"]
    k = np.rint(tr["t"] / TS).astype(int)
    frames = (k % n == 0) & (tr["t"] >= 0)
    assert frames.sum() > 10
    assert np.max(np.abs(tr["error"][frames])) <= 1e-10 * move
    # the same plant from its spec gives the same run
    assert m["max_error_samples"] == pytest.approx(
        nmp.simulate("stage-case8", "pptc", ts=TS)["metrics"]["max_error_samples"], rel=1e-12
    )


def test_a_discrete_control_tf_is_refused():
    G = control.tf([1.0], [1.0, -0.5], 0.01)
    with pytest.raises(ValueError, match="continuous-time"):
        nmp.plant(G)


def test_a_mimo_system_is_refused():
    G = control.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, 2.0]]])
    with pytest.raises(ValueError, match="single-input"):
        nmp.plant(G)
