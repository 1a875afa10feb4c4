"""nmp: high-precision motion control for nonminimum-phase systems.

The Python face of the nmp library (the compiled ``nmp._nmp``): plants, references,
feedforward design and the 2-DOF simulation with numpy arrays in and out, and the studies
(``compare``, ``advise``, ``sweep``, ``mrff``, ``wave``, ``pneumatic``) returning the same
records as the CLI's ``--json`` as dicts and lists.

A plant argument may be a :class:`Plant`, a library spec (``"stage-case8"``,
``"gantry:lm=0.3"``), the path of a TOML plant file, or a continuous-time transfer function
with ``num`` and ``den`` (a ``control.TransferFunction``, for instance).

Errors: bad input raises ``ValueError`` with the library's message (the CLI's, after
``nmp: ``), constraints no input meets :class:`InfeasibleError` (a ``ValueError``), internal
failures ``RuntimeError``.
"""

from __future__ import annotations

import os

import numpy as _np

from . import _nmp
from ._nmp import (
    DEFAULT_MAX_SECONDS,
    DEFAULT_PHASE_MARGIN_DEG,
    DEFAULT_TRAJ,
    DEFAULT_TS,
    InfeasibleError,
    Plant,
    Reference,
    methods,
    mrff as _mrff,
    pneumatic,
    plants,
    wave,
)

__version__ = _nmp.__version__

__all__ = [
    "DEFAULT_MAX_SECONDS",
    "DEFAULT_PHASE_MARGIN_DEG",
    "DEFAULT_TRAJ",
    "DEFAULT_TS",
    "InfeasibleError",
    "Plant",
    "Reference",
    "advise",
    "robust",
    "compare",
    "design",
    "methods",
    "mrff",
    "plant",
    "plants",
    "pneumatic",
    "simulate",
    "step",
    "sweep",
    "wave",
]


def _coefficients(x) -> list:
    """The coefficients of a SISO transfer function's ``num`` or ``den`` (python-control keeps
    them as a list of lists of arrays, one per output and input)."""
    while isinstance(x, (list, tuple)) or (isinstance(x, _np.ndarray) and x.dtype == object):
        if len(x) != 1:
            raise ValueError(
                "a single-input single-output transfer function is needed, got "
                f"{len(x)} channels"
            )
        x = x[0]
    return [float(c) for c in _np.atleast_1d(_np.asarray(x, dtype=float))]


def plant(x, name: str | None = None) -> Plant:
    """A :class:`Plant` from a spec string or TOML path, a ``Plant`` (returned as is), or a
    continuous-time transfer function object with ``num`` and ``den`` (duck-typed: a
    ``control.TransferFunction``; a discrete one, ``dt`` not 0, is refused)."""
    if isinstance(x, Plant):
        return x
    if isinstance(x, (str, os.PathLike)):
        return Plant.from_spec(os.fspath(x))
    if hasattr(x, "num") and hasattr(x, "den"):
        dt = getattr(x, "dt", 0)
        if dt not in (0, None):
            raise ValueError(
                f"a continuous-time transfer function is needed (this one has dt = {dt}); "
                "nmp discretizes it itself at the ts of the design"
            )
        return Plant.from_tf(_coefficients(x.num), _coefficients(x.den), name or "tf")
    raise TypeError(
        "a plant is a nmp.Plant, a spec string, a TOML path or a transfer function with num "
        f"and den, got {type(x).__name__}"
    )


def _opt_plant(x):
    return None if x is None else plant(x)


def step(height: float = 1.6e-3, duration: float = 0.05, degree: int = 15, start: float = 0.0):
    """The polynomial step reference (:meth:`Reference.step`)."""
    return Reference.step(height, duration, degree, start)


def _traj(x):
    return os.fspath(x) if isinstance(x, os.PathLike) else x


def design(plant_, method, ts=DEFAULT_TS, traj=None, preactuation=None, until=None,
           max_samples=None, **limits):
    """Design the feedforward ``method`` for ``plant_`` and the reference ``traj``.

    Returns a dict: ``t``, ``u``, ``y_nominal`` (float64 arrays), ``u_final``, ``k0``,
    ``method``, ``ts`` and ``diagnostics``. ``limits``: frame_samples, redundancy, mode, umax,
    umin, ymax, ymin, emax, emin, objective (as the CLI's options)."""
    return _nmp.design(plant(plant_), method, ts, _traj(traj), preactuation, until,
                       max_samples, **limits)


def simulate(plant_, method, ts=DEFAULT_TS, traj=None, preactuation=None, until=None,
             feedback=True, controller=None, phase_margin=DEFAULT_PHASE_MARGIN_DEG,
             true_plant=None, wrong_error=False, max_samples=None, **limits):
    """Design ``method`` and simulate the 2-DOF loop (``nmp simulate``).

    Returns a dict: ``metrics`` (the record of ``nmp simulate --json``), ``trace`` and
    ``intersample`` (dicts of float64 arrays). ``feedback=False``: feedforward alone;
    ``controller``: a dict with a controller file's contents or its path (default: the
    automatic PID for ``phase_margin`` degrees)."""
    if isinstance(controller, os.PathLike):
        controller = os.fspath(controller)
    return _nmp.simulate(plant(plant_), method, ts, _traj(traj), preactuation, until,
                         feedback, controller, phase_margin, _opt_plant(true_plant),
                         wrong_error, max_samples, **limits)


def compare(plant_=None, traj=None, ts=DEFAULT_TS, methods=None, controller=None,
            phase_margin=DEFAULT_PHASE_MARGIN_DEG, preactuation=None, **limits):
    """Every method (or ``methods``, a list of names) on one plant and move in the loop: the
    record of ``nmp compare --json`` as a dict (default plant ``stage-case8``)."""
    if isinstance(controller, os.PathLike):
        controller = os.fspath(controller)
    return _nmp.compare(_opt_plant(plant_), _traj(traj), ts, methods, controller,
                        phase_margin, preactuation, **limits)


def advise(plant_, traj=None, ts=DEFAULT_TS, preactuation_budget=None, controller=None,
           **limits):
    """Chapter 9's guide for the preactuation you can afford: the record of ``nmp advise
    --json`` as a dict."""
    if isinstance(controller, os.PathLike):
        controller = os.fspath(controller)
    return _nmp.advise(plant(plant_), _traj(traj), ts, preactuation_budget, controller,
                       **limits)


def sweep(plant_=None, methods=None, preactuation=(0.5, 8.0, 16), in_tau=True, traj=None,
          ts=DEFAULT_TS, controller=None):
    """The largest error against the preactuation time ``(FROM, TO, COUNT)`` (in units of τ
    with ``in_tau``): the record of ``nmp sweep --json`` as a dict."""
    if isinstance(controller, os.PathLike):
        controller = os.fspath(controller)
    return _nmp.sweep(_opt_plant(plant_), methods, tuple(preactuation), in_tau, _traj(traj),
                      ts, controller)


def robust(plant_=None, perturb=None, methods=None, samples=500, seed=1,
           distribution="uniform", quantization=0.0, noise=0.0, sweep=None, traj=None,
           ts=DEFAULT_TS, preactuation=None, controller=None,
           phase_margin=DEFAULT_PHASE_MARGIN_DEG, max_seconds=DEFAULT_MAX_SECONDS, **limits):
    """Every method designed on the nominal plant and run on ``samples`` perturbed plants
    (``perturb="gain=5%,wn=3%,zeta=30%,delay=0:200e-6"``, drawn ``"uniform"`` or ``"normal"``),
    with an encoder step ``quantization`` and white noise ``noise`` (RMS) on the sensor, and/or
    the sensitivity sweep ``sweep="pole2.wn:-10%:10%:21"``: the record of ``nmp robust
    --json`` as a dict (default plant ``stage-case8``). The first runs are timed and a study
    estimated beyond ``max_seconds`` (the time budget, ``DEFAULT_MAX_SECONDS`` = 600 s) is refused with a ``ValueError``
    that gives the estimate."""
    if isinstance(controller, os.PathLike):
        controller = os.fspath(controller)
    return _nmp.robust(_opt_plant(plant_), perturb, methods, samples, seed, distribution,
                       quantization, noise, sweep, _traj(traj), ts, preactuation, controller,
                       phase_margin, max_seconds, **limits)


def mrff(plant_=None, ts=DEFAULT_TS, traj=None):
    """The multirate feedforward realizations and Table 6.1: the record of ``nmp mrff --json``
    as a dict (default plant ``ch6``)."""
    return _mrff(_opt_plant(plant_), ts, _traj(traj))
